//! A chunk opens in Python with numpy + safetensors: `scripts/read_dataset.py`
//! and the snippet in `docs/formats/dataset.md` run on a small dataset.
//!
//! Uses the interpreter in `SELFI_PYTHON`, else `python3`; skips (with the
//! reason printed) when it cannot import numpy and safetensors.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{Scratch, write_synthetic};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The interpreter, or why there is none.
fn python() -> Result<String, String> {
    let python = std::env::var("SELFI_PYTHON").unwrap_or_else(|_| "python3".into());
    match Command::new(&python)
        .args(["-c", "import numpy, safetensors"])
        .output()
    {
        Ok(o) if o.status.success() => Ok(python),
        Ok(o) => Err(format!(
            "`{python}` cannot import numpy and safetensors: {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
                .trim()
        )),
        Err(e) => Err(format!("cannot run `{python}`: {e}")),
    }
}

#[test]
fn read_dataset_script_prints_every_tensor() {
    let python = match python() {
        Ok(p) => p,
        Err(why) => {
            println!("skipped: {why} (set SELFI_PYTHON to a Python with numpy + safetensors)");
            return;
        }
    };
    let dir = Scratch::new("python");
    write_synthetic(dir.path(), 2, 5, 4);
    let o = Command::new(&python)
        .arg(repo_root().join("scripts/read_dataset.py"))
        .arg(dir.path())
        .arg("1")
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "stdout: {out}\nstderr: {err}");
    assert!(out.contains("10 steps"), "{out}");
    assert!(
        out.contains("chunk-000001.safetensors: 4 steps, chunk 1"),
        "{out}"
    );
    for line in [
        "frame                uint8    [4, 6, 4, 4]",
        "cloud                float32  [4, 256, 2]",
        "ped_tracks           float32  [4, 8, 8, 2]",
        "ped_track_valid      uint8    [4, 8, 8]",
        "gt_pedestrians       float32  [4, 32, 4]",
        "episode              int32    [4]",
    ] {
        assert!(out.contains(line), "missing `{line}` in:\n{out}");
    }
    for spec in selfi_data::TENSORS {
        assert!(
            out.contains(&format!("  {} ", spec.name)),
            "{} missing",
            spec.name
        );
    }
}

#[test]
fn the_documented_snippet_runs() {
    let python = match python() {
        Ok(p) => p,
        Err(why) => {
            println!("skipped: {why} (set SELFI_PYTHON to a Python with numpy + safetensors)");
            return;
        }
    };
    let doc = std::fs::read_to_string(repo_root().join("docs/formats/dataset.md")).unwrap();
    let start = doc
        .find("```python\n")
        .expect("a python block in dataset.md")
        + 10;
    let snippet = &doc[start..start + doc[start..].find("```").unwrap()];
    assert!(snippet.contains("load_file"), "{snippet}");
    let dir = Scratch::new("python-doc");
    write_synthetic(dir.path(), 1, 3, 8);
    let snippet = snippet.replace("data/NAME", &dir.path().display().to_string());
    let o = Command::new(&python)
        .args(["-c", &snippet])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "stdout: {out}\nstderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("(3, 6, 4, 4) uint8"), "{out}");
}
