//! `selfi collect`: a tiny collection prints its summary (and plain progress
//! lines off a terminal); a foreign
//! directory and a dataset of another seed are refused without changes.

use std::path::PathBuf;
use std::process::Command;

fn selfi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_selfi"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("selfi-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn collect_tiny_then_refuse_foreign_and_mismatched_directories() {
    let out = tmp("collect");
    let o = selfi()
        .args(["collect", "--preset", "tiny", "--seed", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "stdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    for needle in [
        "steps:          300",
        "robot time:",
        "buildings",
        "interventions:",
        "wall time:",
    ] {
        assert!(stdout.contains(needle), "missing `{needle}` in:\n{stdout}");
    }
    assert!(out.join("manifest.json").is_file());
    assert!(out.join("chunk-000004.safetensors").is_file());
    // stderr is a pipe, not a terminal: progress comes as plain lines.
    let stderr = String::from_utf8_lossy(&o.stderr);
    let progress: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains("/300 steps)"))
        .collect();
    assert!(
        progress.len() >= 10 && progress.iter().any(|l| l.contains(" 0 % (0/300")),
        "expected a progress line every 5 %, got:\n{stderr}"
    );

    // Same command again: nothing left to do.
    let again = selfi()
        .args(["collect", "--preset", "tiny", "--seed", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(again.status.success());
    assert!(String::from_utf8_lossy(&again.stdout).contains("0 new steps"));

    // Another seed on the same directory: refused, naming the field.
    let other = selfi()
        .args(["collect", "--preset", "tiny", "--seed", "4", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!other.status.success());
    let err = String::from_utf8_lossy(&other.stderr);
    assert!(err.contains("dataset.seed"), "stderr: {err}");

    // A directory with other files: refused, nothing written.
    let foreign = tmp("collect-foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "keep me").unwrap();
    let o = selfi()
        .args(["collect", "--preset", "tiny", "--out"])
        .arg(&foreign)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("not empty"), "stderr: {err}");
    assert!(!foreign.join("manifest.json").exists());

    // An unknown preset is refused before anything runs.
    let bad = tmp("collect-bad");
    let o = selfi()
        .args(["collect", "--preset", "huge", "--out"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("huge"));
    assert!(!bad.exists());
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&foreign);
}
