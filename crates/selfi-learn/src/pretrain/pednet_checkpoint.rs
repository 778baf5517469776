//! Saving and loading a trained PedNet as a checkpoint: tensors
//! `pednet.encoder_1.weight`, ..., header `method = "pednet"`, architecture
//! `{"pednet": PedNetConfig}`, and the held-out ADE/FDE in the run config.

use std::path::Path;

use burn::tensor::Device;

use crate::actor::ActorOutput;
use crate::checkpoint::{Checkpoint, CheckpointMeta, CheckpointWriter};
use crate::learn_error::LearnError;
use crate::pednet::{PedNet, PedNetConfig};
use crate::pretrain::pretrain_error::PretrainError;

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
    let meta = CheckpointMeta::new(
        "pednet",
        0,
        "pednet",
        ActorOutput::Sequence,
        serde_json::json!({ "pednet": config }),
    )
    .with_counter("step", steps)
    .with_config(extra);
    let mut writer = CheckpointWriter::new(meta);
    writer.add_module("pednet", net);
    writer.write(path)?;
    Ok(())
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
    if checkpoint.meta().method != "pednet" {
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
        .get("pednet")
        .cloned()
        .and_then(|v| serde_json::from_value(v).ok())
        .ok_or_else(|| corrupt("the `architecture` header holds no PedNet config".into()))?;
    let net = config.init(device, 0)?;
    let net = checkpoint.load_module("pednet", net)?;
    Ok((net, config))
}
