//! What every [`crate::online::Method`] writes besides its networks: exact
//! `u64` counters and optimizer states, with [`LearnError`]s that name the
//! checkpoint.
//!
//! - A counter `name` is the tensor `name` of two `f32` words holding the
//!   bit pattern of the low and high 32 bits (exact for every `u64`; an
//!   `f32` value would round above 2^24).
//! - An optimizer `name` is the tensor `optimizer.<name>`, written by
//!   [`crate::pretrain::train_state::add_optimizer`] (burn's bytes, packed
//!   bit-exact).

use burn::optim::ModuleOptimizer;

use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::learn_error::LearnError;
use crate::pretrain::PretrainError;
use crate::pretrain::train_state::{add_optimizer, load_optimizer};

/// Adds the counter `name = value` (see the module docs).
pub fn add_counter(writer: &mut CheckpointWriter, name: &str, value: u64) {
    let words = [value as u32, (value >> 32) as u32].map(f32::from_bits);
    writer.add_tensor(name, vec![2], words.to_vec());
}

/// Reads the counter `name`.
///
/// # Errors
///
/// [`LearnError::CorruptCheckpoint`] if it is missing or has another shape.
pub fn load_counter(checkpoint: &Checkpoint, name: &str) -> Result<u64, LearnError> {
    let corrupt = |reason: String| LearnError::CorruptCheckpoint {
        path: checkpoint.path().to_path_buf(),
        reason,
    };
    let t = checkpoint
        .tensor(name)
        .ok_or_else(|| corrupt(format!("no counter tensor `{name}`")))?;
    match t.values.as_slice() {
        [lo, hi] if t.shape == [2] => Ok(u64::from(lo.to_bits()) | (u64::from(hi.to_bits()) << 32)),
        _ => Err(corrupt(format!(
            "counter `{name}` has shape {:?}, expected [2]",
            t.shape
        ))),
    }
}

/// Adds the state of `optimizer` as `optimizer.<name>`.
///
/// # Errors
///
/// [`LearnError::InvalidConfig`] if burn cannot serialise it.
pub fn add_optimizer_state(
    writer: &mut CheckpointWriter,
    name: &str,
    optimizer: &ModuleOptimizer,
) -> Result<(), LearnError> {
    add_optimizer(writer, name, optimizer).map_err(|e| match e {
        PretrainError::Learn(e) => e,
        other => LearnError::InvalidConfig(other.to_string()),
    })
}

/// Restores `optimizer.<name>` into `optimizer`.
///
/// # Errors
///
/// [`LearnError::CorruptCheckpoint`] naming the file and the optimizer.
pub fn load_optimizer_state(
    checkpoint: &Checkpoint,
    name: &str,
    optimizer: ModuleOptimizer,
) -> Result<ModuleOptimizer, LearnError> {
    load_optimizer(checkpoint, name, optimizer).map_err(|e| match e {
        PretrainError::Learn(e) => e,
        PretrainError::Resume { path, reason } => LearnError::CorruptCheckpoint { path, reason },
        other => LearnError::CorruptCheckpoint {
            path: checkpoint.path().to_path_buf(),
            reason: other.to_string(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actor::ActorOutput;
    use crate::checkpoint::CheckpointMeta;
    use std::path::Path;

    #[test]
    fn counters_are_exact_for_every_u64() {
        let meta = CheckpointMeta::new(
            "tiny",
            16,
            "test",
            ActorOutput::Sequence,
            serde_json::Value::Null,
        );
        let mut w = CheckpointWriter::new(meta);
        let values = [0u64, 1, (1 << 24) + 1, u64::from(u32::MAX) + 7, u64::MAX];
        for (i, v) in values.iter().enumerate() {
            add_counter(&mut w, &format!("c{i}"), *v);
        }
        let c = Checkpoint::from_bytes(Path::new("mem"), &w.to_bytes().unwrap()).unwrap();
        for (i, v) in values.iter().enumerate() {
            assert_eq!(load_counter(&c, &format!("c{i}")).unwrap(), *v);
        }
        let err = load_counter(&c, "nope").unwrap_err().to_string();
        assert!(err.contains("nope") && err.contains("mem"), "{err}");
    }
}
