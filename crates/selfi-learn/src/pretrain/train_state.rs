//! Resumable training state inside a checkpoint (SPEC S11).
//!
//! A pre-training checkpoint is one safetensors file written atomically by
//! [`crate::checkpoint::CheckpointWriter`]: the networks (`encoder.*`,
//! `actor.*`, `critic.*`, ...), the optimizer state of each optimizer as a
//! tensor `optimizer.<name>` (burn's burnpack bytes, packed little-endian four
//! to an `f32` word, bit-exact; the byte length in counter
//! `optimizer.<name>.bytes`), the counters `step` and `samples`, and the
//! resolved [`PretrainConfig`] in the `config` header. The batch RNG needs no
//! state: the batch of step `s` is a function of `(seed, s)`
//! ([`crate::pretrain::batch_sampler::step_rng`]). Together this makes
//! `--resume` continue bit-for-bit.

use std::path::{Path, PathBuf};

use burn::optim::ModuleOptimizer;
use burn::tensor::Bytes;

use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::pretrain::pretrain_config::PretrainConfig;
use crate::pretrain::pretrain_error::PretrainError;

/// Counter name of the optimiser steps taken.
pub const STEP_COUNTER: &str = "step";
/// Counter name of the samples seen.
pub const SAMPLES_COUNTER: &str = "samples";
/// File name of the latest checkpoint in a checkpoint directory.
pub const LATEST_CHECKPOINT: &str = "latest.safetensors";
/// File name of the resolved config in a checkpoint directory.
pub const CONFIG_FILE: &str = "config.json";

/// `CKPT_DIR/latest.safetensors`.
pub fn latest_checkpoint(out_dir: &Path) -> PathBuf {
    out_dir.join(LATEST_CHECKPOINT)
}

/// Adds the state of `optimizer` as tensor `optimizer.<name>`.
///
/// # Errors
///
/// [`PretrainError::InvalidConfig`] if burn cannot serialise the state.
pub fn add_optimizer(
    writer: &mut CheckpointWriter,
    name: &str,
    optimizer: &ModuleOptimizer,
) -> Result<(), PretrainError> {
    let bytes = optimizer.into_bytes().map_err(|e| {
        PretrainError::config("optimizer", format!("cannot serialise `{name}`: {e:?}"))
    })?;
    let bytes: &[u8] = &bytes;
    let len = (bytes.len() as u64).to_le_bytes();
    let words: Vec<f32> = len
        .chunks(4)
        .chain(bytes.chunks(4))
        .map(|c| {
            let mut w = [0u8; 4];
            w[..c.len()].copy_from_slice(c);
            f32::from_bits(u32::from_le_bytes(w))
        })
        .collect();
    let n = words.len();
    writer.add_tensor(&format!("optimizer.{name}"), vec![n], words);
    Ok(())
}

/// Restores optimizer `name` from `checkpoint` into `optimizer`.
///
/// # Errors
///
/// [`PretrainError::Resume`] if the tensor or its length is missing or burn
/// cannot read the bytes.
pub fn load_optimizer(
    checkpoint: &Checkpoint,
    name: &str,
    optimizer: ModuleOptimizer,
) -> Result<ModuleOptimizer, PretrainError> {
    let resume = |reason: String| PretrainError::Resume {
        path: checkpoint.path().to_path_buf(),
        reason,
    };
    let tensor = checkpoint
        .tensor(&format!("optimizer.{name}"))
        .ok_or_else(|| resume(format!("no optimizer state `optimizer.{name}`")))?;
    let all: Vec<u8> = tensor
        .values
        .iter()
        .flat_map(|w| w.to_bits().to_le_bytes())
        .collect();
    if all.len() < 8 {
        return Err(resume(format!(
            "optimizer state `{name}` has no length header"
        )));
    }
    let mut head = [0u8; 8];
    head.copy_from_slice(&all[..8]);
    let len = usize::try_from(u64::from_le_bytes(head)).unwrap_or(usize::MAX);
    let mut bytes = all[8..].to_vec();
    if bytes.len() < len {
        return Err(resume(format!(
            "optimizer state `{name}` has {} bytes, the header says {len}",
            bytes.len()
        )));
    }
    bytes.truncate(len);
    optimizer
        .from_bytes(Bytes::from_bytes_vec(bytes))
        .map_err(|e| resume(format!("optimizer state `{name}`: {e:?}")))
}

/// Checks that `checkpoint` was written by a run of `config` (everything but
/// `steps` and `learning_rate_decay` equal: they only shape the steps still
/// to come) and returns its step counter.
///
/// # Errors
///
/// [`PretrainError::Resume`] naming the first differing field.
pub fn resume_step(checkpoint: &Checkpoint, config: &PretrainConfig) -> Result<u64, PretrainError> {
    let resume = |reason: String| PretrainError::Resume {
        path: checkpoint.path().to_path_buf(),
        reason,
    };
    let mut stored = checkpoint.meta().config.clone();
    let mut wanted = config.to_json();
    for v in [&mut stored, &mut wanted] {
        if let Some(o) = v.as_object_mut() {
            o.remove("steps");
            o.remove("learning_rate_decay");
            o.remove("max_nonfinite_steps");
        }
    }
    if let Some(field) = first_difference("config", &stored, &wanted) {
        return Err(resume(format!(
            "it was written with another config: `{field}` differs (stored {}, requested {})",
            lookup(&stored, &field),
            lookup(&wanted, &field)
        )));
    }
    checkpoint
        .meta()
        .counters
        .get(STEP_COUNTER)
        .copied()
        .ok_or_else(|| resume(format!("no `{STEP_COUNTER}` counter")))
}

/// The dotted path (`objective.pose_weight`) of the first place, keys in
/// sorted order, where the JSON values `a` and `b` differ: a key on one side
/// only, or unequal values; `root` when the roots themselves differ (not
/// both objects). `None` when they are equal.
pub(crate) fn first_difference(
    root: &str,
    a: &serde_json::Value,
    b: &serde_json::Value,
) -> Option<String> {
    difference_below("", root, a, b)
}

fn difference_below(
    prefix: &str,
    root: &str,
    a: &serde_json::Value,
    b: &serde_json::Value,
) -> Option<String> {
    match (a, b) {
        (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let path = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => difference_below(&path, root, u, v),
                    _ => Some(path),
                }
            })
        }
        _ if a == b => None,
        _ if prefix.is_empty() => Some(root.into()),
        _ => Some(prefix.into()),
    }
}

/// The value at dotted `path` in `v` as JSON text, `nothing` where there is none.
pub(crate) fn lookup(v: &serde_json::Value, path: &str) -> String {
    path.split('.')
        .try_fold(v, |v, k| v.get(k))
        .map_or_else(|| "nothing".into(), ToString::to_string)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_are_named_by_path() {
        let a = serde_json::json!({"x": 1, "o": {"a": 1.0, "b": 2}});
        let b = serde_json::json!({"x": 1, "o": {"a": 1.5, "b": 2}});
        assert_eq!(first_difference("config", &a, &b).as_deref(), Some("o.a"));
        assert_eq!(first_difference("config", &a, &a), None);
        let absent = serde_json::Value::Null;
        assert_eq!(
            first_difference("config", &absent, &a).as_deref(),
            Some("config")
        );
        assert_eq!(first_difference("", &absent, &a).as_deref(), Some(""));
        assert_eq!(lookup(&b, "o.a"), "1.5");
    }
}
