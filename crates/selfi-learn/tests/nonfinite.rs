//! Non-finite learning never makes a result: a run whose loss turns NaN stops
//! with an error naming the step, saves nothing non-finite, and a checkpoint
//! holding NaN weights is refused on load even with a valid checksum.

mod pretrain_support;

use burn::module::{Module, ModuleMapper, Param};
use burn::tensor::Tensor;
use selfi_learn::NetworkPreset;
use selfi_learn::backend::cpu_device;
use selfi_learn::checkpoint::{Checkpoint, CheckpointWriter};
use selfi_learn::pretrain::{PretrainConfig, PretrainError, PretrainMethod, run_pretrain};
use selfi_learn::{ActorOutput, LearnError, PolicyConfig};

fn diverging_config(method: PretrainMethod) -> PretrainConfig {
    let mut config = PretrainConfig::new(method, NetworkPreset::Tiny);
    config.steps = 60;
    config.batch_size = 8;
    config.log_every = 1;
    config.checkpoint_every = 5;
    config.learning_rate = 1e30;
    config.critic_learning_rate = 1e30;
    config.max_nonfinite_steps = 3;
    config.objective.pedestrian_weight = 0.0;
    config
}

fn assert_diverges(method: PretrainMethod, name: &str) {
    let dir = pretrain_support::scratch(&format!("nonfinite-data-{name}"));
    pretrain_support::write_dataset(&dir, 2, 40);
    let out = pretrain_support::scratch(&format!("nonfinite-run-{name}"));
    let config = diverging_config(method);
    let err = run_pretrain(&config, &dir, &out, false, &mut |_| {}).unwrap_err();
    let text = err.to_string();
    match &err {
        PretrainError::Diverged { skipped, limit, .. } => {
            assert_eq!((*skipped, *limit), (3, 3), "{text}");
        }
        // Weights that overflow without a non-finite loss first are refused
        // at the save.
        PretrainError::Learn(LearnError::NonFinite { .. }) => {}
        other => panic!("expected a divergence error, got {other}"),
    }
    assert!(
        text.contains("NaN") || text.contains("non-finite"),
        "{text}"
    );
    // Whatever checkpoint is on disk holds only finite weights (the
    // `optimizer.*` tensors are packed bytes, not numbers).
    let latest = out.join("latest.safetensors");
    if latest.exists() {
        let checkpoint = Checkpoint::read(&latest).unwrap();
        for name in checkpoint.tensor_names() {
            if !name.starts_with("optimizer.") {
                let t = checkpoint.tensor(name).unwrap();
                assert!(t.values.iter().all(|v| v.is_finite()), "{name}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_sacson_run_at_an_absurd_learning_rate_stops_with_an_error() {
    assert_diverges(PretrainMethod::Sacson, "sacson");
}

#[test]
fn a_td3bc_run_at_an_absurd_learning_rate_stops_with_an_error() {
    assert_diverges(PretrainMethod::Td3bc, "td3bc");
}

#[test]
fn nan_weights_are_neither_saved_nor_loaded() {
    let device = cpu_device();
    let policy = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let actor = policy.actor.init(&device);
    let dir = pretrain_support::scratch("nonfinite-weights");
    std::fs::create_dir_all(&dir).unwrap();

    // A good checkpoint, then the same tensors with one weight set to NaN and
    // the checksum recomputed (as a diverged run, or a hand edit, would).
    let meta = policy.checkpoint_meta("sacson");
    let mut writer = CheckpointWriter::new(meta.clone());
    writer.add_module("actor", &actor);
    let good = dir.join("good.safetensors");
    writer.write(&good).unwrap();
    let read = Checkpoint::read(&good).unwrap();
    let mut forged = CheckpointWriter::new(meta);
    for name in read.tensor_names() {
        let t = read.tensor(name).unwrap();
        let mut values = t.values.clone();
        if name.ends_with("weight") && values.len() > 3 {
            values[3] = f32::NAN;
        }
        forged.add_tensor(name, t.shape.clone(), values);
    }
    let bad = dir.join("nan.safetensors");
    forged.write(&bad).unwrap();
    let err = Checkpoint::read(&bad)
        .unwrap()
        .load_module("actor", policy.actor.init(&device))
        .unwrap_err();
    let text = err.to_string();
    assert!(text.contains("non-finite weights"), "{text}");
    assert!(text.contains("nan.safetensors"), "{text}");

    // A module holding NaN is refused at the save, and nothing is written.
    let nan_actor = policy.actor.init(&device).map(&mut Poison);
    let mut writer = CheckpointWriter::new(policy.checkpoint_meta("sacson"));
    writer.add_module("actor", &nan_actor);
    let target = dir.join("out.safetensors");
    let err = writer.write(&target).unwrap_err();
    assert!(matches!(err, LearnError::NonFinite { .. }), "{err}");
    assert!(err.to_string().contains("refusing to save"), "{err}");
    assert!(!target.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Multiplies every float parameter by NaN.
struct Poison;

impl ModuleMapper for Poison {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        param.map(|t| t.mul_scalar(f32::NAN))
    }
}
