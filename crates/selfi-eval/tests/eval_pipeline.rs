//! End-to-end evaluation on a built-in scenario with the tiny camera preset:
//! the run directory, the interventions, score-from-logs, determinism.

use std::path::Path;
use std::process::Command;

use selfi_eval::evaluation::files;
use selfi_eval::intervention::InterventionTrigger;
use selfi_eval::{
    EvalConfig, MetricsConfig, RobotLog, ShortestPathConfig, read_trajectory, run_evaluation,
    score_run,
};
use selfi_nav::SamplingPlanner;
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_config::SimConfig;

fn config(seed: u64) -> EvalConfig {
    let mut c = EvalConfig {
        seed,
        ..EvalConfig::default()
    };
    c.sim = SimConfig {
        obstacle_set: c.sim.obstacle_set,
        ..SimConfig::tiny()
    };
    c.episode.laps = 1;
    c
}

fn run(dir: &Path, seed: u64) -> selfi_eval::EvalReport {
    let c = config(seed);
    let scenario = Scenario::resolve("env1").unwrap();
    let mut planner = SamplingPlanner::new(c.sampling_planner.clone()).unwrap();
    run_evaluation(&c, &scenario, &mut planner, dir, &mut |_| {}).unwrap()
}

#[test]
fn eval_writes_the_run_directory_and_score_reproduces_it() {
    let tmp = tempdir("eval_pipeline_a");
    let report = run(&tmp, 0);
    for f in [
        files::CONFIG,
        files::TRAJECTORY,
        files::COUNTERFACTUAL,
        files::LAPS,
        files::SUMMARY,
        files::MAP_SVG,
    ] {
        assert!(tmp.join(f).is_file(), "{f} missing");
    }
    // One lap was completed.
    assert_eq!(report.outcome.laps, 1);
    assert_eq!(report.scored.laps.len(), 1);
    assert!(report.scored.laps[0].completed);
    let lap = &report.scored.laps[0];
    assert!(lap.spl > 0.0 && lap.spl <= 1.0, "SPL {}", lap.spl);
    assert!(lap.stl > 0.0 && lap.stl <= 1.0, "STL {}", lap.stl);
    // The counted interventions are exactly the triggers logged.
    let log: RobotLog = read_trajectory(tmp.join(files::TRAJECTORY)).unwrap();
    let triggers = log
        .records
        .iter()
        .filter(|r| r.intervention.is_some())
        .count();
    assert_eq!(triggers, report.outcome.interventions.len());
    assert_eq!(lap.int as usize, triggers);
    // Score from the logs alone gives the same numbers.
    let rescored = score_run(
        &tmp,
        &MetricsConfig::default(),
        &ShortestPathConfig::default(),
    )
    .unwrap();
    assert_eq!(rescored.laps, report.scored.laps);
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn interventions_truncate_and_hand_over_to_the_teleoperator() {
    let tmp = tempdir("eval_pipeline_b");
    run(&tmp, 3);
    let log: RobotLog = read_trajectory(tmp.join(files::TRAJECTORY)).unwrap();
    let recs = &log.records;
    assert!(
        recs.iter().all(|r| !r.terminated),
        "a continuing task never terminates"
    );
    let mut saw = 0;
    for (i, r) in recs.iter().enumerate() {
        if r.intervention.is_some() {
            saw += 1;
            // The trigger step is the last autonomous one: truncated, not teleoperated.
            assert!(r.truncated && !r.teleoperated, "step {}", r.step);
            // The next step is teleoperated (or the robot was carried at once).
            if let Some(next) = recs.get(i + 1) {
                assert!(next.teleoperated || next.intervention.is_none());
            }
        }
        if r.teleoperated {
            assert!(
                r.intervention.is_none(),
                "no trigger counts during teleoperation"
            );
        }
    }
    // The last record ends the episode: truncated.
    assert!(recs.last().unwrap().truncated);
    // The planner misses small objects and glass in env1: it needs help.
    assert!(saw > 0, "expected at least one intervention in env1");
    let _ = std::fs::remove_dir_all(&tmp);
}

/// `$SELFI_PYTHON` (default `python3`) if it is Python >= 3.11 (has
/// `tomllib`), else `None` after saying why the test is skipped.
fn python_311() -> Option<String> {
    let python = std::env::var("SELFI_PYTHON").unwrap_or_else(|_| "python3".into());
    match Command::new(&python)
        .args(["-c", "import tomllib"])
        .output()
    {
        Ok(o) if o.status.success() => Some(python),
        Ok(_) => {
            eprintln!("skipping: `{python}` has no tomllib (needs Python >= 3.11)");
            None
        }
        Err(e) => {
            eprintln!("skipping: cannot run `{python}`: {e}");
            None
        }
    }
}

/// `scripts/autonomy.py` reads a run directory: its intervention counts by
/// cause are the logged triggers, and one lap is about one route length of
/// net progress. Skipped (with the reason) without Python >= 3.11.
#[test]
fn autonomy_script_reads_the_run() {
    let Some(python) = python_311() else { return };
    let tmp = tempdir("eval_pipeline_autonomy");
    let report = run(&tmp, 3);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/autonomy.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg("--json")
        .arg(&tmp)
        .output()
        .expect("run the autonomy script");
    assert!(
        out.status.success(),
        "autonomy.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let parsed: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let run = &parsed[0];
    let by_cause = run["interventions"].as_object().unwrap();
    for trigger in InterventionTrigger::ALL {
        let logged = report
            .outcome
            .interventions
            .iter()
            .filter(|(_, t)| *t == trigger)
            .count() as u64;
        let counted = by_cause
            .get(trigger.as_str())
            .map_or(0, |v| v.as_u64().unwrap());
        assert_eq!(counted, logged, "{}", trigger.as_str());
    }
    assert!(
        !report.outcome.interventions.is_empty(),
        "seed 3 needs help"
    );
    let lap = &report.scored.laps[0];
    let progress = run["route_progress_m"].as_f64().unwrap() as f32;
    assert!(
        progress > 0.8 * lap.shortest_length && progress < 1.2 * lap.path_length,
        "net route progress {progress} m for a lap of {} m (driven {} m)",
        lap.shortest_length,
        lap.path_length
    );
    let share = run["driven_progress_share"].as_f64().unwrap();
    assert!(
        share > 0.0 && share < 1.0,
        "driven share {share} with interventions"
    );
    // The harness's own per-lap `driven_share` agrees with the script's
    // (which projects on a 5 cm resampling of the route, the harness on its
    // segments); the run is one lap.
    assert_eq!(report.scored.laps.len(), 1);
    let harness = f64::from(lap.driven_share.expect("a lap with progress has a share"));
    assert!(
        (harness - share).abs() < 0.03,
        "harness driven_share {harness} vs autonomy.py {share}"
    );
    // Its static contacts by kind add up to the metrics' CO.
    let kinds = run["static_contacts"].as_object().unwrap();
    let by_kind: u64 = kinds.values().map(|v| v.as_u64().unwrap()).sum();
    let co: u64 = report.scored.laps.iter().map(|l| u64::from(l.co)).sum();
    assert_eq!(by_kind, co, "contacts by kind {kinds:?}");
    // Its teleoperated contacts: none (the teleoperator never touches anything).
    assert_eq!(run["teleoperated_static_contacts"].as_u64(), Some(0));
    let known = ["wall", "glass", "furniture", "thin_legged", "small_object"];
    assert!(
        kinds.keys().all(|k| known.contains(&k.as_str())),
        "{kinds:?}"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn same_seed_gives_byte_identical_logs() {
    let a = tempdir("eval_pipeline_c");
    let b = tempdir("eval_pipeline_d");
    run(&a, 5);
    run(&b, 5);
    for f in [files::TRAJECTORY, files::COUNTERFACTUAL, files::LAPS] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(x == y, "{f} differs between two runs with the same seed");
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

fn tempdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("selfi-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `scripts/online_grid.py report` over evaluation run directories
/// (`GRID/CELL/sS`) gives each seed's lap means, and its `seeds.csv` read
/// back with `--saved` (no run directories) gives the same table; with
/// `--reference`, a copy of the cell shifted by hand in the saved file
/// differs from it by exactly the shift. Skipped without Python >= 3.11.
#[test]
fn online_grid_report_round_trips_through_its_saved_seeds() {
    let Some(python) = python_311() else { return };
    let tmp = tempdir("eval_pipeline_grid");
    let grid = tmp.join("grid");
    let mut ints = Vec::new();
    for seed in [0u64, 3] {
        let report = run(&grid.join("planner").join(format!("s{seed}")), seed);
        let lap = &report.scored.laps[0];
        ints.push(f64::from(lap.int));
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/online_grid.py");
    let report = |args: &[&std::ffi::OsStr]| {
        let out = Command::new(&python)
            .arg(&script)
            .arg("report")
            .args(args)
            .output()
            .expect("run online_grid.py");
        assert!(
            out.status.success(),
            "online_grid.py failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let from_runs = tmp.join("from-runs");
    report(&[grid.as_os_str(), "--out".as_ref(), from_runs.as_os_str()]);
    let saved = std::fs::read_to_string(from_runs.join("seeds.csv")).unwrap();
    let mut lines = saved.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let int_col = header.iter().position(|h| *h == "Int").unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2, "{saved}");
    for (row, int) in rows.iter().zip(&ints) {
        assert_eq!(row[0], "planner");
        let value: f64 = row[int_col].parse().unwrap();
        assert!((value - int).abs() < 1e-4, "{value} vs {int}");
    }
    // The same rows under a second cell name, with Int raised by 2.
    let mut shifted = saved.clone();
    for row in &rows {
        let mut r = row.clone();
        let raised = format!("{}", r[int_col].parse::<f64>().unwrap() + 2.0);
        r[0] = "raised";
        r[int_col] = &raised;
        shifted.push_str(&r.join(","));
        shifted.push('\n');
    }
    let saved_path = tmp.join("seeds.csv");
    std::fs::write(&saved_path, &shifted).unwrap();
    let from_saved = tmp.join("from-saved");
    report(&[
        "--saved".as_ref(),
        saved_path.as_os_str(),
        "--reference".as_ref(),
        "planner".as_ref(),
        "--out".as_ref(),
        from_saved.as_os_str(),
    ]);
    let table = |dir: &Path| std::fs::read_to_string(dir.join("table.md")).unwrap();
    let (runs_table, saved_table) = (table(&from_runs), table(&from_saved));
    let planner_row = |t: &str| {
        t.lines()
            .find(|l| l.starts_with("| planner |"))
            .unwrap()
            .to_string()
    };
    assert_eq!(planner_row(&runs_table), planner_row(&saved_table));
    // Paired: raised - planner = +2.0 on Int with zero spread.
    let paired = saved_table
        .lines()
        .skip_while(|l| !l.starts_with("Paired by seed"))
        .find(|l| l.starts_with("| raised | 2 |"))
        .unwrap_or_else(|| panic!("no paired row in:\n{saved_table}"));
    let cells: Vec<&str> = paired.split('|').map(str::trim).collect();
    let int_at = 3 + 5; // "", cell, n, IDV, NCO, UFS, CP, CO, Int
    assert_eq!(cells[int_at], "2.0 ± 0.0", "{paired}");
    let _ = std::fs::remove_dir_all(&tmp);
}
