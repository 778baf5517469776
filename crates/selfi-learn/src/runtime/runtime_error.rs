//! Errors of the online runtime (robot and learner roles, the training loop).

use std::path::PathBuf;

use selfi_eval::HarnessError;
use thiserror::Error;

use crate::learn_error::LearnError;
use crate::pretrain::PretrainError;
use crate::runtime::link::LinkError;

/// Everything that can go wrong in online training outside of programming errors.
#[derive(Debug, Error)]
pub enum RuntimeError {
    /// A configuration value outside its valid range (the message names the field).
    #[error("invalid online config: {0}")]
    Config(String),
    /// An input file or directory that is missing or unusable.
    #[error("{what} {}: {reason}", path.display())]
    Input {
        /// What the path is (`--init`, `--pednet`, `--data`, ...).
        what: &'static str,
        /// The path.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The link between the roles broke.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The learner did not answer in time.
    #[error("the learner did not process robot step {tick} within {seconds} s")]
    LearnerSilent {
        /// The tick the robot waited for.
        tick: u64,
        /// How long it waited (s).
        seconds: f32,
    },
    /// The robot sent nothing in time.
    #[error("no message from the robot for {seconds} s (last tick {last_tick:?})")]
    RobotSilent {
        /// Last tick processed.
        last_tick: Option<u64>,
        /// How long the learner waited (s).
        seconds: f32,
    },
    /// `--resume` was asked for, but the run directory cannot be continued.
    #[error("cannot resume: {0}")]
    Resume(String),
    /// A fresh run was asked for in a directory that is in use.
    #[error("{0}")]
    OutDirInUse(String),
    /// Networks, checkpoints, methods.
    #[error(transparent)]
    Learn(#[from] LearnError),
    /// Dataset or PedNet loading.
    #[error(transparent)]
    Pretrain(#[from] PretrainError),
    /// The simulator, the episode loop, the evaluation harness.
    #[error(transparent)]
    Harness(#[from] HarnessError),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Writing a report or a figure failed.
    #[error("{0}")]
    Report(String),
    /// The run stopped on request after the checkpoint of this robot step
    /// ([`crate::runtime::online_run::RunControl`]); `--resume` continues it.
    #[error("stopped after the checkpoint of robot step {step} (as requested); resume to continue")]
    Halted {
        /// The robot step.
        step: u64,
    },
    /// The run was interrupted (Ctrl-C, SIGTERM) and stopped after writing
    /// the checkpoint of this robot step; `--resume` continues it.
    #[error("interrupted: the checkpoint of robot step {step} was written; resume to continue")]
    Interrupted {
        /// The robot step.
        step: u64,
    },
    /// Too many consecutive updates had a non-finite loss (each was
    /// skipped, nothing non-finite was published or saved).
    #[error(
        "learning diverged: {skipped} consecutive updates up to update {update} had a non-finite \
         loss ({last}); each was skipped, and the run stops at max_nonfinite_updates = {skipped}. \
         Nothing non-finite was published or saved: the last checkpoint is good. Lower the \
         learning rates in the config"
    )]
    Diverged {
        /// The last update (1-based).
        update: u64,
        /// How many in a row.
        skipped: u64,
        /// The last reason, e.g. `critic loss is NaN`.
        last: String,
    },
    /// The learner thread panicked.
    #[error("the learner thread panicked: {0}")]
    LearnerPanicked(String),
}

impl RuntimeError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
