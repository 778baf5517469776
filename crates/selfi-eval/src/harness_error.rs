//! Errors of the evaluation harness.

use std::path::PathBuf;

/// Something went wrong while running or scoring an episode.
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    /// The configuration is invalid (names the field).
    #[error("invalid configuration: {0}")]
    Config(String),
    /// The scenario could not be loaded.
    #[error(transparent)]
    Scenario(#[from] selfi_sim::scenario::ScenarioError),
    /// The simulator refused its configuration.
    #[error(transparent)]
    Sim(#[from] selfi_sim::sim_error::SimError),
    /// The robot failed.
    #[error(transparent)]
    Robot(#[from] selfi_core::RobotError),
    /// Navigation stack error.
    #[error(transparent)]
    Nav(#[from] selfi_nav::NavError),
    /// No collision-free route.
    #[error(transparent)]
    ShortestPath(#[from] crate::ShortestPathError),
    /// Trajectory log error.
    #[error(transparent)]
    Log(#[from] crate::TrajectoryLogError),
    /// Metrics error.
    #[error(transparent)]
    Metrics(#[from] crate::MetricsError),
    /// Report writing error.
    #[error(transparent)]
    Report(#[from] crate::ReportError),
    /// Figure error.
    #[error(transparent)]
    Figure(#[from] crate::figures::FigureError),
    /// Atomic write error.
    #[error(transparent)]
    Write(#[from] crate::AtomicWriteError),
    /// The map-recording pass did not close the loop in time.
    #[error("map recording did not finish the route within {0} s (blocked?)")]
    MappingTimeout(f32),
    /// The run directory exists already.
    #[error("output directory {0} exists and is not empty (use --force to replace it)")]
    OutputExists(PathBuf),
    /// I/O error on a path.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}
