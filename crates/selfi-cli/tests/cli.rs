//! The binary's user-facing behaviour: bad input is refused with a message
//! naming the field, and nothing is written; a small eval and score work.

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

const BAD_RADIUS: &str = r#"
name = "bad"
[[walls]]
points = [[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]]
closed = true
[[small_objects]]
shape = { type = "circle", center = [5.0, 5.0], radius = -0.3 }
[route]
waypoints = [[3.0, 3.0], [17.0, 3.0], [17.0, 17.0], [3.0, 17.0], [3.0, 3.0]]
"#;

#[test]
fn bad_scenario_is_refused_naming_the_field_and_writes_nothing() {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, BAD_RADIUS).unwrap();
    let out = dir.join("run");
    let o = selfi()
        .args(["eval", "--laps", "1", "--scenario"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("small_objects[0].shape.radius"),
        "stderr: {err}"
    );
    assert!(err.contains("bad.toml"), "names the file: {err}");
    assert!(!out.exists(), "nothing may be written for a bad scenario");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unknown_config_field_is_refused() {
    let dir = tmp("cfg");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "seed = 1\n[episode]\nlapz = 3\n").unwrap();
    let o = selfi()
        .args(["eval", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("run"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("lapz"), "stderr: {err}");
    assert!(!dir.join("run").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn existing_run_directory_is_not_overwritten_without_force() {
    let dir = tmp("exists");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("keep.txt"), "precious").unwrap();
    let o = selfi()
        .args(["eval", "--laps", "1", "--preset", "tiny", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert_eq!(
        std::fs::read_to_string(dir.join("keep.txt")).unwrap(),
        "precious"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn eval_then_score_print_the_same_table() {
    let dir = tmp("score");
    let o = selfi()
        .args([
            "eval",
            "--scenario",
            "env2",
            "--laps",
            "1",
            "--preset",
            "tiny",
            "--seed",
            "1",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let eval_out = String::from_utf8_lossy(&o.stdout).to_string();
    let s = selfi().arg("score").arg(&dir).output().unwrap();
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let score_out = String::from_utf8_lossy(&s.stdout).to_string();
    // The Table I row printed by eval appears verbatim in score's output.
    let row = eval_out
        .lines()
        .find(|l| l.starts_with("| env2"))
        .expect("eval prints a table row")
        .to_string();
    assert!(score_out.contains(&row), "score:\n{score_out}\nrow:\n{row}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn demo_without_its_shipped_checkpoints_names_them_and_writes_nothing() {
    let dir = tmp("demo-assets");
    let assets = dir.join("no-assets");
    let out = dir.join("demo");
    let o = selfi()
        .args(["demo", "--assets"])
        .arg(&assets)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("sacson-cpu-f16.safetensors") && err.contains("--from-scratch"),
        "{err}"
    );
    assert!(
        !out.exists(),
        "the demo wrote {} before failing",
        out.display()
    );
}

#[test]
fn export_refuses_to_overwrite_its_input() {
    let dir = tmp("export-self");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("x.safetensors");
    std::fs::write(&file, b"not a checkpoint").unwrap();
    let o = selfi()
        .arg("export")
        .arg(&file)
        .arg(&file)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("is the input checkpoint"), "{err}");
    assert_eq!(std::fs::read(&file).unwrap(), b"not a checkpoint");
}
