//! Every TD3 baseline through the one training loop on the tiny presets
//! (SPEC S9.2–5): each trains for a few dozen robot steps, publishes actors
//! the robot drives (Residual RL's a residual policy over its base), writes
//! a final policy that `selfi eval` can run, and a run halted after a
//! checkpoint and resumed is bit-for-bit the uninterrupted run. A
//! checkpoint of the wrong kind as `--init` is refused, naming what it is,
//! and writes nothing.

mod runtime_support;

use std::path::Path;

use runtime_support::{scratch, weight_values};
use selfi_learn::backend::cpu_device;
use selfi_learn::pretrain::{PolicyTrainer, PretrainConfig, PretrainMethod, Td3BcTrainer};
use selfi_learn::runtime::{
    FinalEvaluation, OnlineConfig, OnlineMethod, OnlinePaths, RunControl, RuntimeError,
    UpdateSchedule, read_run_checkpoint, run_online_training, run_online_training_with,
};
use selfi_learn::{ActorOutput, Checkpoint, CheckpointWriter, NetworkPreset, Policy, PolicyConfig};
use selfi_sim::scenario::ObstacleSet;
use selfi_sim::sim_config::SimConfig;

fn config(method: OnlineMethod) -> OnlineConfig {
    let mut c = OnlineConfig {
        method,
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
    c.episode.max_time = 20.0;
    c.td3.online_batch = 8;
    c.td3.offline_batch = 0;
    c
}

/// A tiny TD3+BC checkpoint, as `selfi pretrain --method td3bc` writes it.
fn write_td3bc(path: &Path) {
    let mut config = PretrainConfig::new(PretrainMethod::Td3bc, NetworkPreset::Tiny);
    config.seed = 3;
    let trainer = Td3BcTrainer::new(&config, &cpu_device()).unwrap();
    let mut writer = CheckpointWriter::new(PolicyTrainer::checkpoint_meta(&trainer, "td3bc"));
    trainer.add_to_checkpoint(&mut writer).unwrap();
    writer.write(path).unwrap();
}

/// A tiny sequence policy written as `method` (`pose-only`, `sacson`).
fn write_policy(path: &Path, method: &str) {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let policy = config.init_seeded(&cpu_device(), 21);
    policy.save(path, config.checkpoint_meta(method)).unwrap();
}

/// The `--init` each method starts from, written into `dir`.
fn init_for(method: OnlineMethod, dir: &Path) -> std::path::PathBuf {
    let path = dir.join(format!("init-{}.safetensors", method.name()));
    match method {
        OnlineMethod::Td3 | OnlineMethod::Fastrlap => write_td3bc(&path),
        OnlineMethod::ResidualRl => write_policy(&path, "pose-only"),
        OnlineMethod::ResidualRlSacson => write_policy(&path, "sacson"),
        other => panic!("not a TD3 baseline: {other}"),
    }
    path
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

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every tensor of a checkpoint by bit pattern, but the byte blobs that
/// embed burn parameter ids (optimizer states, actor blobs).
fn tensors(path: &Path) -> Vec<(String, Vec<usize>, Vec<u32>)> {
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

#[test]
fn every_td3_baseline_trains_and_resumes_bit_for_bit() {
    let dir = scratch("td3-baselines");
    std::fs::create_dir_all(&dir).unwrap();
    for method in [
        OnlineMethod::Td3,
        OnlineMethod::Fastrlap,
        OnlineMethod::ResidualRl,
        OnlineMethod::ResidualRlSacson,
    ] {
        let init = init_for(method, &dir);
        let config = config(method);
        let a = dir.join(format!("{method}-a"));
        let full = run_online_training(&config, &paths(&init, &a, false), &mut |_| {}).unwrap();
        assert_eq!(full.steps, 60, "{method}");
        assert_eq!(full.updates, config.schedule.updates_due(60), "{method}");
        assert_eq!(full.final_version, full.updates, "{method}");
        assert!(
            !full.swaps.is_empty(),
            "{method}: the robot never swapped actors"
        );
        // The learner's update log has the TD3 columns, finite critic losses.
        let updates = String::from_utf8(read(&a.join("updates.csv"))).unwrap();
        assert!(
            updates.lines().next().unwrap().contains("critic_loss"),
            "{method}: {updates}"
        );
        assert!(updates.lines().count() as u64 > full.updates, "{method}");
        // The final policy is a policy `selfi eval` runs: a residual one
        // carries its base.
        let (policy, policy_config) =
            Policy::load(&a.join("policy.safetensors"), &cpu_device()).unwrap();
        assert_eq!(policy_config.actor.output, ActorOutput::Single, "{method}");
        let residual = matches!(
            method,
            OnlineMethod::ResidualRl | OnlineMethod::ResidualRlSacson
        );
        assert_eq!(policy.base.is_some(), residual, "{method}");
        assert_eq!(policy_config.base.is_some(), residual, "{method}");

        let b = dir.join(format!("{method}-b"));
        let halted = run_online_training_with(
            &config,
            &paths(&init, &b, false),
            RunControl {
                halt_after_checkpoint: Some(30),
                ..RunControl::default()
            },
            &mut |_| {},
        )
        .unwrap_err();
        assert!(
            matches!(halted, RuntimeError::Halted { step: 30 }),
            "{method}: {halted}"
        );
        let resumed = run_online_training(&config, &paths(&init, &b, true), &mut |_| {}).unwrap();
        assert_eq!(resumed.resumed_from, Some(30), "{method}");
        assert_eq!(resumed.updates, full.updates, "{method}");
        assert_eq!(resumed.swaps, full.swaps, "{method}");
        assert_eq!(resumed.robot, full.robot, "{method}");
        for file in [
            "trajectory.jsonl",
            "laps.csv",
            "updates.csv",
            "eval/trajectory.jsonl",
            "qbar_map.csv",
        ] {
            assert_eq!(read(&a.join(file)), read(&b.join(file)), "{method}: {file}");
        }
        for file in ["checkpoint.safetensors", "policy.safetensors"] {
            assert_eq!(
                tensors(&a.join(file)),
                tensors(&b.join(file)),
                "{method}: {file}"
            );
        }
        let robot_actor = |d: &Path| weight_values(&read_run_checkpoint(d).unwrap().robot.actor);
        assert!(robot_actor(&a) == robot_actor(&b), "{method}: robot actor");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_init_checkpoint_of_the_wrong_kind_is_refused_naming_it_and_writes_nothing() {
    let dir = scratch("td3-wrong-init");
    std::fs::create_dir_all(&dir).unwrap();
    let sacson = dir.join("sacson.safetensors");
    write_policy(&sacson, "sacson");
    let td3bc = dir.join("td3bc.safetensors");
    write_td3bc(&td3bc);
    for (method, init, says) in [
        (OnlineMethod::Td3, &sacson, "`sacson` checkpoint"),
        (OnlineMethod::Fastrlap, &sacson, "`sacson` checkpoint"),
        (OnlineMethod::ResidualRl, &td3bc, "`td3bc` checkpoint"),
        (OnlineMethod::ResidualRlSacson, &td3bc, "`td3bc` checkpoint"),
        (OnlineMethod::Selfi, &td3bc, "single-step actor"),
    ] {
        let out = dir.join(format!("{method}-out"));
        let err = run_online_training(&config(method), &paths(init, &out, false), &mut |_| {})
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("--init") && err.contains(says),
            "{method}: {err}"
        );
        assert!(!out.exists(), "{method}: {} was written", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
