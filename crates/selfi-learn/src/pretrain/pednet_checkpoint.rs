//! Saving and loading PedNet checkpoints. Both kinds hold tensors
//! `pednet.encoder_1.weight`, ..., header `method = "pednet"`, architecture
//! `{"pednet": PedNetConfig}`, and load with [`load_pednet`]:
//!
//! - the **trained network** ([`save_pednet`], `pednet.safetensors`): the
//!   run config and the held-out ADE/FDE in the `config` header;
//! - the **training state** ([`save_pednet_state`], `latest.safetensors`,
//!   written every `checkpoint_every` steps): additionally Adam's state as
//!   tensor `optimizer.pednet` (see [`crate::pretrain::train_state`]), the
//!   counters `step`, `samples` and `batch_rng_word_pos` (the position of
//!   the trainer's batch RNG), and the resolved [`PretrainConfig`] as the
//!   `config` header. [`restore_pednet_state`] continues from it bit-for-bit.

use std::path::Path;

use burn::optim::AdamConfig;
use burn::tensor::Device;

use crate::actor::ActorOutput;
use crate::checkpoint::{Checkpoint, CheckpointMeta, CheckpointWriter};
use crate::learn_error::LearnError;
use crate::pednet::{PedNet, PedNetConfig};
use crate::pednet_training::PedNetTrainer;
use crate::pretrain::pretrain_config::PretrainConfig;
use crate::pretrain::pretrain_error::PretrainError;
use crate::pretrain::train_state::{
    SAMPLES_COUNTER, STEP_COUNTER, add_optimizer, load_optimizer, resume_step,
};

/// Method name, tensor prefix and optimizer name of PedNet checkpoints.
const PEDNET: &str = "pednet";

/// Counter of the training state: words drawn from the batch RNG so far.
pub const BATCH_RNG_COUNTER: &str = "batch_rng_word_pos";

/// The header of a PedNet checkpoint of architecture `config`.
fn pednet_meta(config: &PedNetConfig) -> CheckpointMeta {
    CheckpointMeta::new(
        PEDNET,
        0,
        PEDNET,
        ActorOutput::Sequence,
        serde_json::json!({ PEDNET: config }),
    )
}

/// Writes `net` (architecture `config`) to `path` atomically; `extra` goes to
/// the `config` header (resolved run config, evaluation).
///
/// # Errors
///
/// [`PretrainError::Learn`] on I/O errors.
pub fn save_pednet(
    path: &Path,
    net: &PedNet,
    config: &PedNetConfig,
    extra: serde_json::Value,
    steps: u64,
) -> Result<(), PretrainError> {
    let meta = pednet_meta(config)
        .with_counter(STEP_COUNTER, steps)
        .with_config(extra);
    let mut writer = CheckpointWriter::new(meta);
    writer.add_module(PEDNET, net);
    writer.write(path)?;
    Ok(())
}

/// Writes the resumable state of `trainer` (a run of `run`) to `path`
/// atomically: weights, Adam's state, counters `step`, `samples`
/// (`step * batch_size`) and `batch_rng_word_pos`, and `run` as the `config`
/// header.
///
/// # Errors
///
/// [`PretrainError::Learn`] on I/O errors; [`PretrainError::InvalidConfig`]
/// if burn cannot serialise the optimizer state or the RNG position does not
/// fit a counter.
pub fn save_pednet_state(
    path: &Path,
    trainer: &PedNetTrainer,
    run: &PretrainConfig,
) -> Result<(), PretrainError> {
    let step = trainer.steps_done() as u64;
    let word_pos = u64::try_from(trainer.batch_rng_word_pos())
        .map_err(|_| PretrainError::config("steps", "the PedNet batch RNG ran past 2^64 words"))?;
    let meta = pednet_meta(&run.pednet.net)
        .with_counter(STEP_COUNTER, step)
        .with_counter(SAMPLES_COUNTER, step * run.batch_size as u64)
        .with_counter(BATCH_RNG_COUNTER, word_pos)
        .with_config(run.to_json());
    let mut writer = CheckpointWriter::new(meta);
    writer.add_module(PEDNET, trainer.net());
    add_optimizer(&mut writer, PEDNET, trainer.optimizer())?;
    writer.write(path)?;
    Ok(())
}

/// Restores `trainer` (built for `run`) from a training state written by
/// [`save_pednet_state`] and returns the step it continues from. Nothing is
/// changed unless every check passes.
///
/// # Errors
///
/// [`PretrainError::Resume`] if `checkpoint` is not a PedNet training state,
/// was written with another config (all but `steps`; the error names the
/// field) or lacks a counter; [`PretrainError::Learn`] for another PedNet
/// architecture.
pub fn restore_pednet_state(
    checkpoint: &Checkpoint,
    run: &PretrainConfig,
    trainer: &mut PedNetTrainer,
) -> Result<u64, PretrainError> {
    let resume = |reason: String| PretrainError::Resume {
        path: checkpoint.path().to_path_buf(),
        reason,
    };
    if checkpoint.meta().method != PEDNET {
        return Err(resume(format!(
            "it holds a `{}` checkpoint ({}), not a PedNet training state",
            checkpoint.meta().method,
            checkpoint.meta().describe()
        )));
    }
    checkpoint.expect_architecture(&pednet_meta(&run.pednet.net))?;
    let step = resume_step(checkpoint, run)?;
    let word_pos = checkpoint
        .meta()
        .counters
        .get(BATCH_RNG_COUNTER)
        .copied()
        .ok_or_else(|| resume(format!("no `{BATCH_RNG_COUNTER}` counter")))?;
    let steps_done = usize::try_from(step)
        .map_err(|_| resume(format!("step counter {step} does not fit this machine")))?;
    let net = checkpoint.load_module(PEDNET, trainer.net().clone())?;
    let optimizer = load_optimizer(checkpoint, PEDNET, AdamConfig::new().init())?;
    trainer.restore(net, optimizer, steps_done, u128::from(word_pos));
    Ok(step)
}

/// Loads a PedNet checkpoint onto `device` (use a plain device: it is frozen).
///
/// # Errors
///
/// [`PretrainError::Learn`]: unreadable file, or not a PedNet checkpoint
/// (the error names what the file holds).
pub fn load_pednet(path: &Path, device: &Device) -> Result<(PedNet, PedNetConfig), PretrainError> {
    let checkpoint = Checkpoint::read(path)?;
    let corrupt = |reason: String| LearnError::CorruptCheckpoint {
        path: path.to_path_buf(),
        reason,
    };
    if checkpoint.meta().method != PEDNET {
        return Err(corrupt(format!(
            "holds a `{}` checkpoint ({}), not a PedNet (train one with `selfi pretrain --method pednet`)",
            checkpoint.meta().method,
            checkpoint.meta().describe()
        ))
        .into());
    }
    let config: PedNetConfig = checkpoint
        .meta()
        .architecture
        .get(PEDNET)
        .cloned()
        .and_then(|v| serde_json::from_value(v).ok())
        .ok_or_else(|| corrupt("the `architecture` header holds no PedNet config".into()))?;
    let net = config.init(device, 0)?;
    let net = checkpoint.load_module(PEDNET, net)?;
    Ok((net, config))
}
