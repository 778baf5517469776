//! Errors of reading and writing trajectory logs.

use std::path::PathBuf;

use super::log_kind::LogKind;
use crate::AtomicWriteError;

/// What went wrong with a trajectory log. Every variant names the file;
/// line numbers are 1-based (line 1 is the header).
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryLogError {
    /// The file could not be read.
    #[error("cannot read trajectory log `{}`: {source}", path.display())]
    Read {
        /// The log file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] AtomicWriteError),
    /// The file has no header line.
    #[error("trajectory log `{}` is empty: line 1 must be the header", path.display())]
    MissingHeader {
        /// The log file.
        path: PathBuf,
    },
    /// Line 1 is not a `selfi-trajectory` header.
    #[error("`{}` is not a selfi-trajectory log: line 1 has format {found}", path.display())]
    NotATrajectoryLog {
        /// The log file.
        path: PathBuf,
        /// The `format` value found (or a description of what was found).
        found: String,
    },
    /// The header's version is not one this reader supports.
    #[error(
        "trajectory log `{}` has version {found}; this build reads versions 1 to {supported}",
        path.display()
    )]
    UnsupportedVersion {
        /// The log file.
        path: PathBuf,
        /// The version found.
        found: String,
        /// The version this reader supports.
        supported: u32,
    },
    /// A line is not valid JSON or does not match the schema.
    #[error("`{}` line {line}: {message}", path.display())]
    Json {
        /// The log file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The parse error (names the field): the column, the parser's
        /// message and at most 200 characters of the line around the error
        /// ([`selfi_sim::parse_excerpt`]), never the whole line.
        message: String,
    },
    /// A line parsed but one of its values is invalid.
    #[error("`{}` line {line}: field `{field}`: {reason}", path.display())]
    InvalidField {
        /// The log file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Dotted field path.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The log holds a different kind of record than requested.
    #[error("`{}`: expected a {expected} log, found a {found} log", path.display())]
    WrongKind {
        /// The log file.
        path: PathBuf,
        /// The kind asked for.
        expected: LogKind,
        /// The kind in the header.
        found: LogKind,
    },
}
