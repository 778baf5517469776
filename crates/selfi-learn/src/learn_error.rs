//! Errors of the learning crate.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong in `selfi-learn` outside of programming errors.
#[derive(Debug, Error)]
pub enum LearnError {
    /// A device name that [`crate::DeviceKind`] does not know.
    #[error("unknown device `{0}` (expected cpu, cuda, cuda:N or wgpu)")]
    UnknownDevice(String),
    /// The backend exists but this build does not include it.
    #[error(
        "device `{requested}` is not compiled in: rebuild selfi-learn with `--features {feature}`"
    )]
    BackendUnavailable {
        /// The requested device.
        requested: String,
        /// The cargo feature that enables it.
        feature: &'static str,
    },
    /// A network or training configuration that cannot be built.
    #[error("invalid config: {0}")]
    InvalidConfig(String),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A checkpoint file that is not a valid safetensors file, or lacks what we need.
    #[error("checkpoint {path}: {reason}")]
    CorruptCheckpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A checkpoint written for another architecture than the one requested.
    #[error("checkpoint {path} is for {found}, but {expected} was requested")]
    CheckpointMismatch {
        /// The file.
        path: PathBuf,
        /// What the caller asked for (e.g. preset `cpu`, H = 64).
        expected: String,
        /// What the file holds.
        found: String,
    },
    /// An observation that does not fit the network input.
    #[error("invalid observation: {0}")]
    InvalidObservation(String),
    /// Training produced NaN or infinite values where weights must be finite.
    #[error("{what}: {problem}")]
    NonFinite {
        /// What was refused or stopped (e.g. `refusing to save ...`).
        what: String,
        /// Which values are not finite.
        problem: String,
    },
}

impl LearnError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        LearnError::Io {
            path: path.into(),
            source,
        }
    }
}
