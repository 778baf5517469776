//! Errors of the dataset format, its reader and writer, and the collector.
//!
//! Every error about a file names it (chunk errors by their file name, e.g.
//! `chunk-000003.safetensors`), and configuration errors name the field.

use std::path::PathBuf;

/// Everything that can go wrong with a HuRoN-sim dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// I/O error on a path.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// An atomic write failed.
    #[error(transparent)]
    Write(#[from] selfi_eval::AtomicWriteError),
    /// The directory has files but no dataset manifest.
    #[error(
        "{} is not empty and holds no HuRoN-sim dataset (no manifest.json); refusing to write into it",
        path.display()
    )]
    ForeignDirectory {
        /// The directory.
        path: PathBuf,
    },
    /// The manifest is not valid JSON of the expected shape.
    #[error("{}: invalid manifest: {message}", path.display())]
    ManifestJson {
        /// The manifest file.
        path: PathBuf,
        /// The parse error: position, the parser's message and at most 200
        /// characters of the line around the error
        /// ([`selfi_sim::parse_excerpt`]), never the whole line.
        message: String,
    },
    /// The manifest parses but is inconsistent.
    #[error("{}: invalid manifest: `{field}`: {reason}", path.display())]
    ManifestInvalid {
        /// The manifest file.
        path: PathBuf,
        /// Field path, e.g. `chunks[3].first_row`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// An existing dataset was written with another format or configuration.
    #[error(
        "{}: the dataset there does not match: `{field}` is {found} on disk, {expected} requested",
        path.display()
    )]
    ManifestMismatch {
        /// The manifest file.
        path: PathBuf,
        /// Field path of the first difference.
        field: String,
        /// Requested value.
        expected: String,
        /// Value on disk.
        found: String,
    },
    /// A chunk listed in the manifest is missing.
    #[error("chunk {file} is listed in the manifest but missing")]
    ChunkMissing {
        /// Chunk file name.
        file: String,
    },
    /// A chunk has the wrong size (truncated or appended to).
    #[error(
        "chunk {file} is {found} bytes, the manifest says {expected} (truncated or overwritten)"
    )]
    ChunkSize {
        /// Chunk file name.
        file: String,
        /// Size in the manifest (bytes).
        expected: u64,
        /// Size on disk (bytes).
        found: u64,
    },
    /// A chunk's content does not match its checksum (corrupted).
    #[error("chunk {file} is corrupted: CRC-32 {found:#010x}, the manifest says {expected:#010x}")]
    ChunkChecksum {
        /// Chunk file name.
        file: String,
        /// CRC-32 in the manifest.
        expected: u32,
        /// CRC-32 of the file.
        found: u32,
    },
    /// A chunk is not a valid safetensors file.
    #[error("chunk {file} is not a valid safetensors file: {reason}")]
    ChunkFormat {
        /// Chunk file name.
        file: String,
        /// The parser's message.
        reason: String,
    },
    /// A chunk's `__metadata__` does not match the manifest.
    #[error("chunk {file}: metadata `{key}` is {found}, expected {expected}")]
    ChunkMetadata {
        /// Chunk file name.
        file: String,
        /// Metadata key.
        key: String,
        /// Expected value.
        expected: String,
        /// Value in the file (`<missing>` if absent).
        found: String,
    },
    /// A tensor is missing or has the wrong type or shape.
    #[error("chunk {file}: tensor `{tensor}`: {reason}")]
    ChunkTensor {
        /// Chunk file name.
        file: String,
        /// Tensor name.
        tensor: String,
        /// What is wrong.
        reason: String,
    },
    /// A value in a chunk is out of its valid range.
    #[error("chunk {file}: tensor `{tensor}` row {row}: {reason}")]
    ChunkValue {
        /// Chunk file name.
        file: String,
        /// Tensor name.
        tensor: String,
        /// Row (step within the chunk).
        row: usize,
        /// What is wrong.
        reason: String,
    },
    /// A step handed to the writer does not fit the format.
    #[error("invalid step (episode {episode}, step {step}): `{field}`: {reason}")]
    InvalidStep {
        /// Episode id.
        episode: u32,
        /// Step index.
        step: u32,
        /// Field of [`crate::DatasetStep`].
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A configuration value is invalid.
    #[error("invalid configuration: `{field}`: {reason}")]
    Config {
        /// Field path, e.g. `CollectConfig.chunk_steps`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The evaluation harness failed (map recording, episode).
    #[error(transparent)]
    Harness(#[from] selfi_eval::HarnessError),
    /// The navigation stack refused its configuration or map.
    #[error(transparent)]
    Nav(#[from] selfi_nav::NavError),
    /// The simulator refused its configuration or scenario.
    #[error(transparent)]
    Sim(#[from] selfi_sim::sim_error::SimError),
    /// The robot failed.
    #[error(transparent)]
    Robot(#[from] selfi_core::RobotError),
    /// No usable building for an episode.
    #[error(
        "episode {episode}: no usable procedural building in {attempts} attempt(s); last error: {last_error}"
    )]
    NoBuilding {
        /// Episode id.
        episode: u32,
        /// Buildings tried.
        attempts: u32,
        /// Why the last one failed.
        last_error: String,
    },
}

impl DatasetError {
    /// An I/O error on `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// A configuration error on `field`.
    pub(crate) fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Config {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
