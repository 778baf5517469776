//! `selfi grid` and `selfi report` end to end on a tiny grid (tiny preset,
//! short episodes, 2 methods, 2 seeds): every cell becomes an ordinary run
//! directory, a rerun skips finished cells and resumes an unfinished one,
//! another grid is refused in the same directory, bad grid files name the
//! field, and the report holds the tables, the claim verdicts and the
//! training curves.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig, cpu_device};

fn selfi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_selfi"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("selfi-grid-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// 20 s of training and one 8 s evaluation lap per cell, no PedNet term.
const TINY_RUN: &str = r#"
checkpoint_every_steps = 30
[episode]
max_time = 20.0
[schedule]
updates = 1
per_robot_steps = 3
learning_starts = 12
publish_every = 4
weight_latency_steps = 2
[selfi]
online_batch = 8
offline_batch = 0
[selfi.objective]
pedestrian_weight = 0.0
[sacson_ft.objective]
pedestrian_weight = 0.0
[sacson_ft_batch]
online = 8
offline = 0
[evaluation]
max_time = 8.0
"#;

/// A tiny SACSoN-shaped policy, the run config and a 2 x 1 x 2 grid file.
fn setup(dir: &Path) -> PathBuf {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let policy = config.init_seeded(&cpu_device(), 5);
    policy
        .save(
            &dir.join("tiny.safetensors"),
            config.checkpoint_meta("sacson"),
        )
        .unwrap();
    std::fs::write(dir.join("run.toml"), TINY_RUN).unwrap();
    let grid = dir.join("grid.toml");
    std::fs::write(
        &grid,
        format!(
            r#"name = "tiny"
seeds = [0, 1]
scenarios = ["env1"]
train_laps = 1
eval_laps = 1
init = "{init}"

[[methods]]
name = "ft"
run = "sacson-ft"
config = "{cfg}"

[[methods]]
name = "selfi"
run = "selfi"
config = "{cfg}"
"#,
            init = dir.join("tiny.safetensors").display(),
            cfg = dir.join("run.toml").display()
        ),
    )
    .unwrap();
    grid
}

#[test]
fn a_tiny_grid_runs_resumes_and_reports() {
    let dir = tmp("e2e");
    let grid = setup(&dir);
    let out = dir.join("G");

    // Dry run: the four commands, nothing started.
    let o = selfi()
        .arg("grid")
        .arg(&grid)
        .arg("--out")
        .arg(&out)
        .arg("--dry-run")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let listed = String::from_utf8_lossy(&o.stdout);
    assert_eq!(listed.lines().count(), 4, "{listed}");
    assert!(
        listed.contains("env1/selfi/s1: selfi train --scenario env1 --method selfi"),
        "{listed}"
    );
    assert!(!out.join("env1").exists(), "a dry run starts nothing");

    let o = selfi()
        .arg("grid")
        .arg(&grid)
        .arg("--out")
        .arg(&out)
        .args(["--jobs", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    for m in ["ft", "selfi"] {
        for s in ["s0", "s1"] {
            let run = out.join("env1").join(m).join(s);
            assert!(
                run.join("report.json").is_file(),
                "{} finished",
                run.display()
            );
            assert!(out.join("env1").join(m).join(format!("{s}.log")).is_file());
        }
    }

    // A cell that did not finish (its report gone, as if killed at the end)
    // is resumed; the other three are skipped.
    let cell = out.join("env1/selfi/s1");
    std::fs::remove_file(cell.join("report.json")).unwrap();
    let o = selfi()
        .arg("grid")
        .arg(&grid)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("3 already done, 1 to run"),
        "{}",
        text(&o)
    );
    assert!(cell.join("report.json").is_file());
    let log = std::fs::read_to_string(out.join("env1/selfi/s1.log")).unwrap();
    assert!(log.contains("--resume"), "the rerun resumed the run: {log}");

    // Everything done: nothing to run.
    let o = selfi()
        .arg("grid")
        .arg(&grid)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success() && text(&o).contains("nothing to do"),
        "{}",
        text(&o)
    );

    // Another grid in the same directory is refused, and nothing changes.
    let other = dir.join("other.toml");
    std::fs::write(
        &other,
        std::fs::read_to_string(&grid)
            .unwrap()
            .replace("seeds = [0, 1]", "seeds = [0, 1, 2]"),
    )
    .unwrap();
    let o = selfi()
        .arg("grid")
        .arg(&other)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(text(&o).contains("holds another grid"), "{}", text(&o));
    assert!(!out.join("env1/selfi/s2").exists());

    // The report, from the run directories alone.
    let o = selfi().arg("report").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let report = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    assert!(
        report.contains("## Table I") && report.contains("## Table II (env1)"),
        "{report}"
    );
    assert!(
        report.contains("| selfi | 2 |") && report.contains("| ft | 2 |"),
        "{report}"
    );
    assert!(
        report.contains("*paper: Ours (SELFI)*"),
        "the paper's row is shown: {report}"
    );
    assert!(
        report.contains(
            "SELFI needs fewer interventions than SACSoN with fine-tuning (env1: `selfi` vs `ft`"
        ),
        "{report}"
    );
    let table = std::fs::read_to_string(out.join("report/table1.csv")).unwrap();
    assert_eq!(table.lines().count(), 3, "header + 2 methods: {table}");
    assert!(
        table.starts_with("block,method,seeds,IDV_mean,IDV_ci95,IDV_paper"),
        "{table}"
    );
    let seeds = std::fs::read_to_string(out.join("report/seeds.csv")).unwrap();
    assert_eq!(seeds.lines().count(), 5, "one row per run: {seeds}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_grids_and_directories_are_refused_naming_what_is_wrong() {
    let dir = tmp("bad");
    let grid = setup(&dir);
    let good = std::fs::read_to_string(&grid).unwrap();
    let cases = [
        (
            good.replace("seeds = [0, 1]", "seeds = []"),
            "seeds is empty",
        ),
        (
            good.replace("run = \"selfi\"", "run = \"selfi\"\nbogus = 1"),
            "unknown field",
        ),
        (
            good.replace("tiny.safetensors", "missing.safetensors"),
            "grid field `init`",
        ),
        (
            good.replace("[\"env1\"]", "[\"env9\"]"),
            "neither a built-in scenario nor a file",
        ),
        (
            good.replace("[\"env1\"]", "[\"nope/b0.toml\"]"),
            "nope/b0.toml does not exist",
        ),
    ];
    for (i, (text_, expected)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(&path, text_).unwrap();
        let out = dir.join(format!("out{i}"));
        let o = selfi()
            .arg("grid")
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(!o.status.success(), "case {i} refused");
        assert!(
            text(&o).contains(expected),
            "case {i}: {expected:?} in {}",
            text(&o)
        );
        assert!(!out.join("env1").exists(), "case {i} started nothing");
    }
    // A non-empty directory that is not a grid.
    let used = dir.join("used");
    std::fs::create_dir_all(&used).unwrap();
    std::fs::write(used.join("notes.txt"), "mine").unwrap();
    let o = selfi()
        .arg("grid")
        .arg(&grid)
        .arg("--out")
        .arg(&used)
        .output()
        .unwrap();
    assert!(
        !o.status.success() && text(&o).contains("holds no grid.toml"),
        "{}",
        text(&o)
    );
    assert_eq!(
        std::fs::read_to_string(used.join("notes.txt")).unwrap(),
        "mine"
    );
    // A report of a directory that is no grid.
    let o = selfi().arg("report").arg(&used).output().unwrap();
    assert!(
        !o.status.success() && text(&o).contains("not a directory written by `selfi grid`"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
