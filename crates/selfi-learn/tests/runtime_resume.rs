//! The one training loop with the real SELFI method on the tiny presets:
//! a run stopped after a checkpoint and resumed is bit-for-bit the run that
//! was never stopped; resuming with another configuration is refused; bad
//! inputs write nothing.

mod runtime_support;

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use runtime_support::{TensorValues, scratch, weight_values, write_tiny_checkpoint};
use selfi_learn::Checkpoint;
use selfi_learn::online::read_transitions;
use selfi_learn::runtime::{
    FinalEvaluation, OnlineConfig, OnlinePaths, OnlineProgress, RunControl, RuntimeError,
    UpdateSchedule, read_run_checkpoint, run_online_training, run_online_training_with,
};
use selfi_sim::scenario::ObstacleSet;
use selfi_sim::sim_config::SimConfig;

fn config() -> OnlineConfig {
    let mut c = OnlineConfig {
        seed: 2,
        sim: SimConfig::tiny().with_obstacle_set(ObstacleSet::Train),
        schedule: UpdateSchedule {
            updates: 1,
            per_robot_steps: 3,
            learning_starts: 12,
            publish_every: 4,
            weight_latency_steps: 2,
        },
        checkpoint_every_steps: 30,
        evaluation: FinalEvaluation {
            laps: 1,
            max_time: 8.0,
            counterfactual: false,
            ..FinalEvaluation::default()
        },
        ..OnlineConfig::default()
    };
    c.episode.max_time = 30.0;
    c.selfi.seed = 2;
    c.selfi.online_batch = 8;
    c.selfi.offline_batch = 0;
    // No PedNet in this test: J without its pedestrian term.
    c.selfi.objective.pedestrian_weight = 0.0;
    c
}

fn paths(init: &Path, out: &Path, resume: bool) -> OnlinePaths {
    OnlinePaths {
        init: init.to_path_buf(),
        pednet: None,
        data: None,
        out: out.to_path_buf(),
        resume,
    }
}

/// Every tensor of a checkpoint by value, but byte blobs that embed burn
/// parameter ids (random per process: optimizer state keyed by id, actor
/// blobs with their headers); `updates.csv` and the networks pin those.
fn tensors(path: &Path) -> TensorValues {
    let c = Checkpoint::read(path).unwrap();
    c.tensor_names()
        .into_iter()
        .filter(|n| {
            !n.starts_with("optimizer.")
                && !n.starts_with("runtime.robot.actor")
                && !n.starts_with("runtime.robot.queued.")
        })
        .map(|n| {
            let t = c.tensor(n).unwrap();
            (
                n.to_string(),
                t.shape.clone(),
                t.values.iter().map(|v| v.to_bits()).collect(),
            )
        })
        .collect()
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn resumed_run_is_bit_for_bit_the_uninterrupted_run() {
    let dir = scratch("resume");
    std::fs::create_dir_all(&dir).unwrap();
    let init = dir.join("sacson.safetensors");
    write_tiny_checkpoint(&init, 21);
    let config = config();

    let a = dir.join("a");
    let full = run_online_training(&config, &paths(&init, &a, false), &mut |_| {}).unwrap();
    assert_eq!(full.steps, 90);
    assert_eq!(full.updates, config.schedule.updates_due(90));
    assert_eq!(full.final_version, full.updates);
    assert!(!full.swaps.is_empty());

    let b = dir.join("b");
    let halted = run_online_training_with(
        &config,
        &paths(&init, &b, false),
        RunControl {
            halt_after_checkpoint: Some(60),
            ..RunControl::default()
        },
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(halted, RuntimeError::Halted { step: 60 }),
        "{halted}"
    );
    let state = read_run_checkpoint(&b).unwrap();
    assert_eq!(state.robot.steps, 60);
    assert_eq!(state.learner.processed, Some(60));
    assert!(!state.robot.finished);
    let checkpoint_bytes = read(&b.join("checkpoint.safetensors"));

    // Another configuration is refused, naming the field; nothing changes.
    let mut other = config.clone();
    other.robot.exploration_std_omega = 0.2;
    let err = run_online_training(&other, &paths(&init, &b, true), &mut |_| {}).unwrap_err();
    assert!(
        err.to_string().contains("robot.exploration_std_omega"),
        "{err}"
    );
    assert_eq!(read(&b.join("checkpoint.safetensors")), checkpoint_bytes);
    // So is a fresh run into a directory that holds one.
    let err = run_online_training(&config, &paths(&init, &b, false), &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("--resume"), "{err}");

    let resumed = run_online_training(&config, &paths(&init, &b, true), &mut |_| {}).unwrap();
    assert_eq!(resumed.resumed_from, Some(60));
    assert_eq!(resumed.steps, full.steps);
    assert_eq!(resumed.updates, full.updates);
    assert_eq!(resumed.swaps, full.swaps);
    assert_eq!(resumed.robot, full.robot);

    for file in [
        "trajectory.jsonl",
        "laps.csv",
        "updates.csv",
        "eval/trajectory.jsonl",
        "eval/laps.csv",
        "qbar_map.csv",
        "qbar_map.svg",
    ] {
        assert_eq!(read(&a.join(file)), read(&b.join(file)), "{file}");
    }
    // What the critic learned: one row per streamed online state (the first
    // step has no earlier pose), finite values, and the hazard script reads it.
    let map = String::from_utf8(read(&b.join("qbar_map.csv"))).unwrap();
    let rows: Vec<&str> = map.lines().skip(1).collect();
    assert!(rows.len() >= 20, "{} rows", rows.len());
    assert!(rows.iter().all(|r| {
        r.split(',')
            .all(|v| v.parse::<f64>().is_ok_and(f64::is_finite))
    }));
    let python = std::env::var("SELFI_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/qbar_by_hazard.py");
    match std::process::Command::new(&python)
        .arg(&script)
        .arg(&b)
        .output()
    {
        Ok(out) => {
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let total: usize = text
                .lines()
                .nth(2)
                .unwrap()
                .split('(')
                .skip(1)
                .map(|c| c.split(')').next().unwrap().parse::<usize>().unwrap())
                .sum();
            assert_eq!(total, rows.len(), "every state in one group: {text}");
        }
        Err(e) => eprintln!("skipping scripts/qbar_by_hazard.py ({python}: {e})"),
    }
    assert_eq!(
        tensors(&a.join("checkpoint.safetensors")),
        tensors(&b.join("checkpoint.safetensors"))
    );
    assert_eq!(
        tensors(&a.join("policy.safetensors")),
        tensors(&b.join("policy.safetensors"))
    );
    let robot_actor = |d: &Path| weight_values(&read_run_checkpoint(d).unwrap().robot.actor);
    assert!(
        robot_actor(&a) == robot_actor(&b),
        "the robot's actor differs"
    );
    let replay = |d: &Path| {
        let state = read_run_checkpoint(d).unwrap();
        read_transitions(&state.replay_file).unwrap().0
    };
    let (ra, rb) = (replay(&a), replay(&b));
    assert!(ra.len() >= 20, "{}", ra.len());
    assert_eq!(ra, rb);
    // One replay file per run directory: older ones are removed.
    let replays = std::fs::read_dir(&b)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with("replay-")
        })
        .count();
    assert_eq!(replays, 1);
    for file in [
        "config.toml",
        "summary.json",
        "interventions.svg",
        "report.json",
        "eval/summary.json",
    ] {
        assert!(b.join(file).is_file(), "{file}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_killed_before_its_first_checkpoint_is_started_again_with_resume() {
    let dir = scratch("killed-early");
    std::fs::create_dir_all(&dir).unwrap();
    let init = dir.join("sacson.safetensors");
    write_tiny_checkpoint(&init, 21);
    let config = config();
    let fresh = dir.join("fresh");
    let full = run_online_training(&config, &paths(&init, &fresh, false), &mut |_| {}).unwrap();

    // What `kill -9` leaves before the first checkpoint: the run's config
    // and a half-written log.
    let killed = dir.join("killed");
    std::fs::create_dir_all(&killed).unwrap();
    std::fs::copy(fresh.join("config.toml"), killed.join("config.toml")).unwrap();
    std::fs::write(killed.join("trajectory.jsonl"), b"{\"header\": tru").unwrap();

    // A plain rerun says what happened and what to do.
    let err = run_online_training(&config, &paths(&init, &killed, false), &mut |_| {}).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("stopped before its first checkpoint"),
        "{text}"
    );
    assert!(text.contains("--resume"), "{text}");
    assert!(!text.starts_with("cannot resume"), "{text}");
    // `--resume` starts it from the beginning: the same run as a fresh one.
    let again = run_online_training(&config, &paths(&init, &killed, true), &mut |_| {}).unwrap();
    assert_eq!(again.resumed_from, None);
    assert_eq!(again.steps, full.steps);
    assert_eq!(again.updates, full.updates);
    assert_eq!(again.robot, full.robot);
    assert_eq!(
        read(&killed.join("updates.csv")),
        read(&fresh.join("updates.csv"))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_learner_that_cannot_write_its_checkpoint_ends_the_run_at_once() {
    let dir = scratch("learner-fails");
    std::fs::create_dir_all(&dir).unwrap();
    let init = dir.join("sacson.safetensors");
    write_tiny_checkpoint(&init, 21);
    let mut config = config();
    // With the old behaviour the robot would wait this long for weights.
    config.robot.sync_timeout_s = 300.0;
    let out = dir.join("run");
    // A real file-system error in the learner's first checkpoint (step 30):
    // its target path is taken by a directory, so the rename fails.
    let blocker = out.join("checkpoint.safetensors");
    let started = std::time::Instant::now();
    let err = run_online_training(&config, &paths(&init, &out, false), &mut |_| {
        if out.is_dir() && !blocker.exists() {
            std::fs::create_dir_all(blocker.join("in-the-way")).unwrap();
        }
    })
    .unwrap_err();
    let waited = started.elapsed();
    let text = err.to_string();
    assert!(text.contains("checkpoint.safetensors"), "{text}");
    assert!(
        !matches!(err, RuntimeError::LearnerSilent { .. }),
        "the robot waited for a dead learner: {text}"
    );
    // The tiny run takes seconds; 300 s would mean the robot waited out its
    // timeout.
    assert!(waited.as_secs() < 120, "took {waited:?}: {text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_diverging_learner_skips_non_finite_updates_then_stops_with_a_good_checkpoint() {
    let dir = scratch("diverges");
    std::fs::create_dir_all(&dir).unwrap();
    let init = dir.join("sacson.safetensors");
    write_tiny_checkpoint(&init, 21);
    let mut config = config();
    // Adam moves each weight by about the learning rate: 1e30 makes the
    // next forward pass overflow, so every loss after the first is inf/NaN.
    config.selfi.critic_learning_rate = 1e30;
    config.selfi.actor_learning_rate = 1e30;
    config.max_nonfinite_updates = 3;
    // One checkpoint before the learning starts, none after.
    config.checkpoint_every_steps = 6;
    config.schedule.learning_starts = 12;
    let out = dir.join("run");
    let err = run_online_training(&config, &paths(&init, &out, false), &mut |_| {}).unwrap_err();
    let text = err.to_string();
    eprintln!("the diverging run ended with: {text}");
    match &err {
        RuntimeError::Diverged {
            update, skipped, ..
        } => {
            assert_eq!(*skipped, 3, "{text}");
            assert!(*update >= 3, "{text}");
            assert!(text.contains("max_nonfinite_updates"), "{text}");
        }
        // Batch-norm running statistics are updated by the forward pass
        // even of a skipped update; if they overflow first, the weights are
        // refused at the next publish or checkpoint instead.
        RuntimeError::Learn(selfi_learn::LearnError::NonFinite { .. }) => {}
        other => panic!("expected a divergence error, got: {other}"),
    }
    assert!(
        text.contains("non-finite") || text.contains("NaN"),
        "{text}"
    );
    // The checkpoint on disk loads: every weight in it is finite.
    let checkpoint = out.join("checkpoint.safetensors");
    assert!(checkpoint.is_file());
    let mut weights = 0;
    for (name, _, bits) in tensors(&checkpoint) {
        if name.starts_with("selfi.") {
            weights += bits.len();
            assert!(
                bits.iter().all(|b| f32::from_bits(*b).is_finite()),
                "{name}"
            );
        }
    }
    assert!(weights > 0, "no SELFI networks in the checkpoint");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_interrupted_run_checkpoints_its_next_step_and_resumes_bit_for_bit() {
    let dir = scratch("interrupted");
    std::fs::create_dir_all(&dir).unwrap();
    let init = dir.join("sacson.safetensors");
    write_tiny_checkpoint(&init, 21);
    let config = config();
    let full_dir = dir.join("full");
    let full = run_online_training(&config, &paths(&init, &full_dir, false), &mut |_| {}).unwrap();

    // Ctrl-C at robot step 40 (not a multiple of checkpoint_every_steps = 30).
    let out = dir.join("run");
    let flag = Arc::new(AtomicBool::new(false));
    let raise = flag.clone();
    let err = run_online_training_with(
        &config,
        &paths(&init, &out, false),
        RunControl {
            interrupt: Some(flag),
            ..RunControl::default()
        },
        &mut |p| {
            if let OnlineProgress::Training { step, .. } = p
                && step >= 40
            {
                raise.store(true, Ordering::SeqCst);
            }
        },
    )
    .unwrap_err();
    let RuntimeError::Interrupted { step } = err else {
        panic!("expected an interruption, got {err}");
    };
    assert!((40..=42).contains(&step), "stopped at {step}");
    let state = read_run_checkpoint(&out).unwrap();
    assert_eq!(state.robot.steps, step);
    assert_eq!(state.learner.processed, Some(step));

    let resumed = run_online_training(&config, &paths(&init, &out, true), &mut |_| {}).unwrap();
    assert_eq!(resumed.resumed_from, Some(step));
    assert_eq!(resumed.steps, full.steps);
    assert_eq!(resumed.updates, full.updates);
    assert_eq!(resumed.robot, full.robot);
    assert_eq!(
        read(&out.join("updates.csv")),
        read(&full_dir.join("updates.csv"))
    );
    assert_eq!(
        tensors(&out.join("policy.safetensors")),
        tensors(&full_dir.join("policy.safetensors"))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_inputs_are_refused_naming_them_and_write_nothing() {
    let dir = scratch("bad-inputs");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("run");
    let missing = dir.join("nope.safetensors");
    let err =
        run_online_training(&config(), &paths(&missing, &out, false), &mut |_| {}).unwrap_err();
    assert!(
        err.to_string().contains("--init") && err.to_string().contains("nope.safetensors"),
        "{err}"
    );
    assert!(!out.exists());

    let init = dir.join("sacson.safetensors");
    write_tiny_checkpoint(&init, 3);
    let mut p = paths(&init, &out, false);
    p.pednet = Some(dir.join("pednet.safetensors"));
    let err = run_online_training(&config(), &p, &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("--pednet"), "{err}");
    assert!(!out.exists());

    // J's pedestrian term needs a PedNet.
    let mut c = config();
    c.selfi.objective.pedestrian_weight = 1.0;
    let err = run_online_training(&c, &paths(&init, &out, false), &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("PedNet"), "{err}");
    assert!(!out.exists());

    // The camera must render what the policy takes.
    let mut c = config();
    c.sim = SimConfig::cpu();
    let err = run_online_training(&c, &paths(&init, &out, false), &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("16x16"), "{err}");
    assert!(!out.exists());

    let err = run_online_training(&config(), &paths(&init, &out, true), &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("checkpoint.safetensors"), "{err}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
