//! The offline dataset of SELFI-rs, "HuRoN-sim" (SPEC S7.1, S11).
//!
//! - The **format** (`docs/formats/dataset.md`): a directory of append-only
//!   safetensors chunks, each written atomically, and a `manifest.json`
//!   rewritten atomically after every chunk ([`dataset_format`], [`chunk`],
//!   [`chunk_file`], [`manifest`]).
//! - **Writing** ([`DatasetWriter`]) and **reading** ([`Dataset`]): a crash
//!   loses at most the chunk in progress; a truncated or corrupted chunk is
//!   reported by file name.
//! - **Collection** ([`collect`]): the sampling planner with exploration
//!   perturbations drives laps of procedurally generated buildings through
//!   the evaluation harness, and every step becomes a row.

pub mod chunk;
pub mod chunk_file;
pub mod collect_config;
pub mod collector;
pub mod dataset_error;
pub mod dataset_format;
pub mod dataset_reader;
pub mod dataset_step;
pub mod dataset_summary;
pub mod dataset_writer;
pub mod exploration;
pub mod manifest;
pub mod step_recorder;

pub use chunk::{Chunk, Column, ColumnRef};
pub use collect_config::{CollectConfig, CollectPreset, MAX_CHUNK_BYTES, MAX_TARGET_STEPS};
pub use collector::{CollectPhase, CollectProgress, CollectReport, collect, dataset_header};
pub use dataset_error::DatasetError;
pub use dataset_format::{
    CLOUD_CAPACITY, FORMAT_NAME, FORMAT_VERSION, MANIFEST_FILE, PEDESTRIAN_CAPACITY, TENSORS,
    TRACK_CAPACITY, TRACK_LENGTH, TensorSpec, chunk_file_name, row_bytes, tensor_spec,
};
pub use dataset_reader::{Dataset, VerifyReport};
pub use dataset_step::{DatasetStep, GroundTruthRow, TrackRow};
pub use dataset_summary::DatasetSummary;
pub use dataset_writer::{DatasetWriter, EpisodeInfo};
pub use exploration::{ExplorationConfig, ExplorationController};
pub use manifest::{ChunkEntry, DatasetHeader, EpisodeEntry, Manifest};
pub use step_recorder::StepRecorder;
