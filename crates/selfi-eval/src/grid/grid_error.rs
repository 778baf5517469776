//! Errors of grids and their reports.

use std::path::PathBuf;

use thiserror::Error;

/// What went wrong reading a grid file or a grid directory.
#[derive(Debug, Error)]
pub enum GridError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The grid file is not valid TOML or has an unknown field.
    #[error("{}: {message}", path.display())]
    Parse {
        /// The grid file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A field of the grid file is out of range.
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The grid file.
        path: PathBuf,
        /// Which field and why.
        reason: String,
    },
    /// A run directory of the grid holds something unreadable.
    #[error("{}: {reason}", path.display())]
    Run {
        /// The file of the run.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// Writing a figure failed.
    #[error(transparent)]
    Figure(#[from] crate::figures::FigureError),
    /// Writing a file atomically failed.
    #[error(transparent)]
    Write(#[from] crate::AtomicWriteError),
}
