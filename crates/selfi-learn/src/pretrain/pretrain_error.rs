//! Errors of offline pre-training.

use std::path::PathBuf;

use selfi_data::DatasetError;
use thiserror::Error;

use crate::learn_error::LearnError;
use crate::objective::ObjectiveError;

/// Everything that can go wrong in `selfi pretrain` outside of programming errors.
#[derive(Debug, Error)]
pub enum PretrainError {
    /// A configuration value outside its valid range.
    #[error("invalid pretrain config: `{field}`: {reason}")]
    InvalidConfig {
        /// Dotted path of the offending field, e.g. `batch_size`.
        field: &'static str,
        /// What a valid value looks like.
        reason: String,
    },
    /// The dataset cannot be read.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// Networks, checkpoints or devices.
    #[error(transparent)]
    Learn(#[from] LearnError),
    /// The objective or PedNet.
    #[error(transparent)]
    Objective(#[from] ObjectiveError),
    /// The dataset does not hold what the method needs.
    #[error("dataset {dir}: {reason}")]
    NotEnoughData {
        /// The dataset directory.
        dir: PathBuf,
        /// What is missing.
        reason: String,
    },
    /// `--resume` was asked for but the checkpoint directory cannot continue this run.
    #[error("cannot resume from {path}: {reason}")]
    Resume {
        /// The train-state file.
        path: PathBuf,
        /// Why not.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// One step's loss was NaN or infinite: the step was not applied (the
    /// driver counts these and stops after `max_nonfinite_steps`).
    #[error("step {step}: the {column} is {value}; the step was skipped")]
    NonFiniteLoss {
        /// The optimiser step (0-based).
        step: u64,
        /// Which loss (`loss`, `critic loss`, `actor loss`).
        column: &'static str,
        /// The value.
        value: f32,
    },
    /// Too many steps had a non-finite loss: the run was stopped.
    #[error(
        "training diverged: {skipped} steps had a NaN or infinite loss (the last at step {step}; \
         `max_nonfinite_steps` = {limit}); nothing non-finite was saved, the last good checkpoint \
         is {checkpoint} (if any). Lower `learning_rate` (or `critic_learning_rate`) and start again"
    )]
    Diverged {
        /// The step of the last non-finite loss (0-based).
        step: u64,
        /// Steps skipped in this process.
        skipped: u64,
        /// The configured limit.
        limit: u64,
        /// The checkpoint file of the run.
        checkpoint: PathBuf,
    },
    /// Drawing the loss figure failed.
    #[error("loss figure {path}: {reason}")]
    Figure {
        /// The SVG file.
        path: PathBuf,
        /// What plotters reported.
        reason: String,
    },
}

impl PretrainError {
    /// An [`PretrainError::InvalidConfig`] for `field`.
    pub fn config(field: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidConfig {
            field,
            reason: reason.into(),
        }
    }

    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
