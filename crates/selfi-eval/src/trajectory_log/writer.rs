//! Streaming, atomic writer of trajectory logs.

use std::io::Write;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use selfi_sim::parse_excerpt::{MESSAGE_CHARS, cap_message};
use serde::Serialize;

use super::error::TrajectoryLogError;
use super::header::TrajectoryHeader;
use super::record::{LogRecord, RecordIssue};
use crate::atomic::{AtomicFile, AtomicWriteError};

/// Writes a log of records `R` to `<path>.tmp` and publishes it at `path` on
/// [`TrajectoryWriter::finish`]. Dropping the writer without `finish`
/// removes the temporary file and leaves `path` unchanged.
#[derive(Debug)]
pub struct TrajectoryWriter<R: LogRecord> {
    file: AtomicFile,
    path: PathBuf,
    /// Lines written so far, header included.
    lines: usize,
    last_step: Option<u64>,
    last_lap: Option<u32>,
    _record: PhantomData<fn(R)>,
}

impl<R: LogRecord> TrajectoryWriter<R> {
    /// Validate `header` (its `kind` must be `R::KIND`) and write it as line 1.
    pub fn create(
        path: impl AsRef<Path>,
        header: &TrajectoryHeader,
    ) -> Result<Self, TrajectoryLogError> {
        let path = path.as_ref().to_path_buf();
        header
            .validate()
            .map_err(|issue| invalid(&path, 1, issue))?;
        if header.kind != R::KIND {
            return Err(TrajectoryLogError::WrongKind {
                path,
                expected: R::KIND,
                found: header.kind,
            });
        }
        let file = AtomicFile::create(&path)?;
        let mut writer = Self {
            file,
            path,
            lines: 0,
            last_step: None,
            last_lap: None,
            _record: PhantomData,
        };
        writer.write_line(header)?;
        Ok(writer)
    }

    /// Append one record. Rejects non-finite values, a step index that does
    /// not increase and a lap index that decreases, naming the field.
    pub fn write(&mut self, record: &R) -> Result<(), TrajectoryLogError> {
        let line = self.lines + 1;
        record
            .validate()
            .map_err(|issue| invalid(&self.path, line, issue))?;
        if let Some(last) = self.last_step
            && record.step() <= last
        {
            return Err(invalid(
                &self.path,
                line,
                RecordIssue::new(
                    "step",
                    format!("must increase: {} after {last}", record.step()),
                ),
            ));
        }
        if let (Some(last), Some(lap)) = (self.last_lap, record.lap())
            && lap < last
        {
            return Err(invalid(
                &self.path,
                line,
                RecordIssue::new("lap", format!("must not decrease: {lap} after {last}")),
            ));
        }
        self.write_line(record)?;
        self.last_step = Some(record.step());
        self.last_lap = record.lap().or(self.last_lap);
        Ok(())
    }

    /// Number of records written (header excluded).
    pub fn records_written(&self) -> usize {
        self.lines.saturating_sub(1)
    }

    /// Flush, fsync and rename the log onto its final path; returns that path.
    pub fn finish(self) -> Result<PathBuf, TrajectoryLogError> {
        let path = self.path.clone();
        self.file.commit()?;
        Ok(path)
    }

    fn write_line<T: Serialize>(&mut self, value: &T) -> Result<(), TrajectoryLogError> {
        let line = self.lines + 1;
        serde_json::to_writer(&mut self.file, value).map_err(|source| {
            if source.is_io() {
                TrajectoryLogError::Write(AtomicWriteError {
                    path: self.file.temp_path().to_path_buf(),
                    stage: "write",
                    source: source.into(),
                })
            } else {
                TrajectoryLogError::Json {
                    path: self.path.clone(),
                    line,
                    message: cap_message(&source.to_string(), MESSAGE_CHARS),
                }
            }
        })?;
        self.file
            .write_all(b"\n")
            .map_err(|source| AtomicWriteError {
                path: self.file.temp_path().to_path_buf(),
                stage: "write",
                source,
            })?;
        self.lines += 1;
        Ok(())
    }
}

fn invalid(path: &Path, line: usize, issue: RecordIssue) -> TrajectoryLogError {
    TrajectoryLogError::InvalidField {
        path: path.to_path_buf(),
        line,
        field: issue.field,
        reason: issue.reason,
    }
}
