//! The single-step TD3 baselines on the tiny preset (SPEC S9.2–5): every
//! one updates on a synthetic replay without NaN and moves its actor; the
//! TD3 critic ranks a penalised action below an unpenalised one on a
//! synthetic chain; Residual RL's residual starts near zero, so its first
//! action is the base policy's, and its exported policy survives a save and
//! load; a checkpoint of the wrong kind is refused, naming what it is.

mod online_support;

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::constants::HORIZON;
use selfi_learn::backend::cpu_device;
use selfi_learn::online::{
    Fastrlap, Method, ResidualBase, ResidualRl, TD3_COLUMNS, Td3, Td3Config, Transition,
    method_policy,
};
use selfi_learn::pretrain::{PolicyTrainer, PretrainConfig, PretrainMethod, Td3BcTrainer};
use selfi_learn::{
    ActorOutput, Checkpoint, CheckpointWriter, LearnError, NetworkPreset, Policy, PolicyConfig,
};

use online_support::{F, transitions, weights};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("selfi-td3-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A fresh tiny TD3+BC checkpoint, as `selfi pretrain --method td3bc` writes it.
fn td3bc_checkpoint(path: &Path) -> Checkpoint {
    let mut config = PretrainConfig::new(PretrainMethod::Td3bc, NetworkPreset::Tiny);
    config.seed = 3;
    let trainer = Td3BcTrainer::new(&config, &cpu_device()).unwrap();
    let mut writer = CheckpointWriter::new(PolicyTrainer::checkpoint_meta(&trainer, "td3bc"));
    trainer.add_to_checkpoint(&mut writer).unwrap();
    writer.write(path).unwrap();
    Checkpoint::read(path).unwrap()
}

/// A fresh tiny sequence policy saved as `method` (`pose-only`, `sacson`).
fn policy_checkpoint(path: &Path, method: &str, seed: u64) -> Checkpoint {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let policy = config.init_seeded(&cpu_device(), seed);
    policy.save(path, config.checkpoint_meta(method)).unwrap();
    Checkpoint::read(path).unwrap()
}

fn config() -> Td3Config {
    Td3Config {
        actor_learning_rate: 1e-3,
        ..Td3Config::default()
    }
}

/// Every TD3 baseline, each from the checkpoint it starts from.
fn methods(dir: &Path) -> Vec<Box<dyn Method>> {
    let d = cpu_device();
    let td3bc = td3bc_checkpoint(&dir.join("td3bc.safetensors"));
    let pose = policy_checkpoint(&dir.join("pose.safetensors"), "pose-only", 4);
    let sacson = policy_checkpoint(&dir.join("sacson.safetensors"), "sacson", 5);
    vec![
        Box::new(Td3::from_td3bc_checkpoint(config(), 1, &td3bc, &d).unwrap()),
        Box::new(Fastrlap::from_td3bc_checkpoint(config(), 1, &td3bc, &d).unwrap()),
        Box::new(
            ResidualRl::from_base_checkpoint(ResidualBase::PoseOnly, config(), 1, &pose, &d)
                .unwrap(),
        ),
        Box::new(
            ResidualRl::from_base_checkpoint(ResidualBase::Sacson, config(), 1, &sacson, &d)
                .unwrap(),
        ),
    ]
}

fn exported_weights(m: &dyn Method) -> Vec<f32> {
    let (actor, _) = m.export_actor().unwrap().load_actor(&cpu_device()).unwrap();
    weights(&actor)
}

#[test]
fn every_baseline_updates_without_nan_and_moves_its_actor() {
    let dir = scratch("updates");
    let data = transitions(48, 7);
    let batch: Vec<&Transition> = data.iter().collect();
    let methods = methods(&dir);
    let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
    assert_eq!(
        names,
        ["td3", "fastrlap", "residual-rl", "residual-rl-sacson"]
    );
    for mut m in methods {
        let before = exported_weights(&*m);
        for k in 0..6 {
            let stats = m.update(&batch).unwrap();
            assert!(stats.skipped.is_none(), "{}: {:?}", m.name(), stats.skipped);
            let columns: Vec<&str> = stats.values.iter().map(|(c, _)| *c).collect();
            assert_eq!(columns, TD3_COLUMNS);
            // Critic columns every update, actor columns on every 2nd.
            let finite = stats.values.iter().filter(|(_, v)| v.is_finite()).count();
            assert_eq!(
                finite,
                if k % 2 == 1 { 5 } else { 3 },
                "{}: {stats:?}",
                m.name()
            );
        }
        assert_eq!(m.updates(), 6);
        let after = exported_weights(&*m);
        assert!(after.iter().all(|v| v.is_finite()), "{}", m.name());
        let moved = before
            .iter()
            .zip(&after)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert!(
            moved > after.len() / 4,
            "{}: {moved} of {} moved",
            m.name(),
            after.len()
        );
        let q = m.critic_values(&batch).unwrap().unwrap();
        assert_eq!(q.len(), batch.len());
        assert!(q.iter().all(|v| v.is_finite()));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `n` transitions of one state `s -> s` (same features before and after),
/// action and reward from `kind(i)`.
fn chain(n: usize, seed: u64, kind: impl Fn(usize) -> ([f32; 2], f32)) -> Vec<Transition> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = transitions(n, seed);
    let features: Vec<f32> = (0..F).map(|_| rng.random_range(-1.0..1.0)).collect();
    for (i, t) in data.iter_mut().enumerate() {
        t.features = features.clone();
        t.next_features = features.clone();
        let (action, reward) = kind(i);
        t.plan = [action; HORIZON];
        t.reward = reward;
    }
    data
}

#[test]
fn on_a_synthetic_chain_the_td3_critic_ranks_a_penalised_action_below_an_unpenalised_one() {
    let dir = scratch("chain");
    let td3bc = td3bc_checkpoint(&dir.join("td3bc.safetensors"));
    // Slow (r = 0.1) or fast into a contact (r = -0.2), same successor.
    let data = chain(32, 9, |i| {
        if i % 2 == 0 {
            ([0.1, 0.0], 0.1)
        } else {
            ([0.45, 0.0], -0.2)
        }
    });
    let batch: Vec<&Transition> = data.iter().collect();
    let mut td3 = Td3::from_td3bc_checkpoint(
        Td3Config {
            gamma: 0.8,
            ..Td3Config::default()
        },
        2,
        &td3bc,
        &cpu_device(),
    )
    .unwrap();
    for _ in 0..2000 {
        td3.update(&batch).unwrap();
    }
    let critic = td3.agent().critic().q1.valid();
    let d = cpu_device();
    let b = data.len();
    let features: Vec<f32> = data.iter().flat_map(|t| t.features.clone()).collect();
    let prev: Vec<f32> = data.iter().flat_map(|t| t.prev_action).collect();
    let action: Vec<f32> = data.iter().flat_map(|t| t.action()).collect();
    let q = critic
        .forward(
            Tensor::from_data(TensorData::new(features, [b, F]), &d),
            Tensor::from_data(TensorData::new(prev, [b, 2]), &d),
            Tensor::from_data(TensorData::new(action, [b, 1, 2]), &d),
        )
        .try_into_vec_as::<f32>()
        .unwrap();
    let mean = |v: Vec<f32>| v.iter().sum::<f32>() / v.len() as f32;
    let slow = mean(q.iter().step_by(2).copied().collect());
    let fast = mean(q.iter().skip(1).step_by(2).copied().collect());
    // Same successor, so the gap is the reward gap, 0.3.
    assert!(
        (slow - fast - 0.3).abs() < 0.1,
        "Q slow {slow}, fast {fast}: gap {}",
        slow - fast
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `n` random stacked-image inputs `[n, 48, 16, 16]` and previous actions.
fn inputs(n: usize, seed: u64) -> (Tensor<4>, Tensor<2>, Tensor<2>) {
    let d = cpu_device();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let images: Vec<f32> = (0..n * 48 * 16 * 16).map(|_| rng.random()).collect();
    let prev: Vec<f32> = (0..n)
        .flat_map(|_| [rng.random_range(0.0..0.5), rng.random_range(-1.0..1.0)])
        .collect();
    (
        Tensor::from_data(TensorData::new(images, [n, 48, 16, 16]), &d),
        Tensor::from_data(TensorData::new(prev, [n, 2]), &d),
        Tensor::<2>::ones([n, 1], &d).mul_scalar(0.5),
    )
}

#[test]
fn the_residual_starts_near_zero_so_the_first_actions_are_the_base_policys() {
    let dir = scratch("residual");
    let d = cpu_device();
    let base_checkpoint = policy_checkpoint(&dir.join("pose.safetensors"), "pose-only", 4);
    let (base, _) = Policy::from_checkpoint(&base_checkpoint, &d).unwrap();
    let method = ResidualRl::from_base_checkpoint(
        ResidualBase::PoseOnly,
        Td3Config::default(),
        1,
        &base_checkpoint,
        &d,
    )
    .unwrap();
    let (policy, config) = method_policy(&method, base.encoder.clone(), &d).unwrap();
    assert!(config.base.is_some() && policy.base.is_some());
    assert_eq!(config.actor.output, ActorOutput::Single);
    assert_eq!(config.action_bounds(), base_checkpoint_bounds(&base));

    let (images, prev, radius) = inputs(16, 3);
    let residual = policy
        .forward(images.clone(), prev.clone(), radius.clone())
        .try_into_vec_as::<f32>()
        .unwrap();
    let plans = base
        .forward(images.clone(), prev.clone(), radius.clone())
        .try_into_vec_as::<f32>()
        .unwrap();
    assert_eq!(residual.len(), 16 * 2);
    let mut largest = 0.0f32;
    for (i, pair) in residual.chunks_exact(2).enumerate() {
        let first = &plans[i * 2 * HORIZON..i * 2 * HORIZON + 2];
        for k in 0..2 {
            largest = largest.max((pair[k] - first[k]).abs());
        }
    }
    assert!(largest < 0.02, "residual policy vs base: {largest}");

    // The exported policy is a policy like any other: saved with its base,
    // loaded back, the same actions.
    let path = dir.join("policy.safetensors");
    policy
        .save(&path, config.checkpoint_meta("residual-rl"))
        .unwrap();
    let (loaded, loaded_config) =
        Policy::from_checkpoint(&Checkpoint::read(&path).unwrap(), &d).unwrap();
    assert_eq!(loaded_config, config);
    let again = loaded
        .forward(images, prev, radius)
        .try_into_vec_as::<f32>()
        .unwrap();
    assert_eq!(again, residual);
    let _ = std::fs::remove_dir_all(&dir);
}

fn base_checkpoint_bounds(base: &Policy) -> selfi_core::ActionBounds {
    let a = &base.actor;
    selfi_core::ActionBounds {
        v_min: a.low[0],
        v_max: a.high[0],
        omega_max: a.high[1],
    }
}

#[test]
fn a_checkpoint_of_the_wrong_kind_is_refused_naming_what_it_is() {
    let dir = scratch("wrong-kind");
    let d = cpu_device();
    let sacson = policy_checkpoint(&dir.join("sacson.safetensors"), "sacson", 5);
    let td3bc = td3bc_checkpoint(&dir.join("td3bc.safetensors"));
    let mismatch = |e: LearnError| match e {
        e @ LearnError::CheckpointMismatch { .. } => e.to_string(),
        other => panic!("not a mismatch: {other}"),
    };
    let err = mismatch(Td3::from_td3bc_checkpoint(config(), 0, &sacson, &d).unwrap_err());
    assert!(
        err.contains("`sacson` checkpoint") && err.contains("no critic"),
        "{err}"
    );
    assert!(err.contains("selfi pretrain --method td3bc"), "{err}");
    let err = mismatch(Fastrlap::from_td3bc_checkpoint(config(), 0, &sacson, &d).unwrap_err());
    assert!(err.contains("--method td3bc"), "{err}");
    let err = mismatch(
        ResidualRl::from_base_checkpoint(ResidualBase::PoseOnly, config(), 0, &td3bc, &d)
            .unwrap_err(),
    );
    assert!(
        err.contains("`td3bc` checkpoint") && err.contains("with twin critics"),
        "{err}"
    );
    assert!(err.contains("--method pose-only"), "{err}");
    let err = mismatch(
        ResidualRl::from_base_checkpoint(ResidualBase::Sacson, config(), 0, &td3bc, &d)
            .unwrap_err(),
    );
    assert!(err.contains("--method sacson"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
