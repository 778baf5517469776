//! Atomic file writes: write to a temporary sibling, fsync, rename.
//!
//! A reader of `path` sees either the previous content or the complete new
//! content, never a torn file: a crash while writing leaves at most a stale
//! `<path>.tmp` next to it. The temporary file is `<path>.tmp` (the full file
//! name with `.tmp` appended, e.g. `laps.csv.tmp`), in the same directory so
//! the final `rename` never crosses file systems. Two writers of the same
//! path at the same time are not supported (they share the temporary name).
//!
//! [`atomic_write`] writes a whole buffer at once; [`AtomicFile`] streams
//! into a buffered writer and publishes on [`AtomicFile::commit`]. An
//! `AtomicFile` dropped without `commit` removes its temporary file, so a
//! failed write changes nothing on disk.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// What went wrong while writing a file atomically.
#[derive(Debug, thiserror::Error)]
#[error("cannot {stage} `{}`: {source}", path.display())]
pub struct AtomicWriteError {
    /// The file being written or renamed (the temporary file while writing).
    pub path: PathBuf,
    /// The stage that failed ("create", "write", "fsync", "rename", ...).
    pub stage: &'static str,
    /// The I/O error.
    #[source]
    pub source: std::io::Error,
}

impl AtomicWriteError {
    fn new(path: &Path, stage: &'static str, source: std::io::Error) -> Self {
        Self {
            path: path.to_path_buf(),
            stage,
            source,
        }
    }
}

/// Temporary sibling used while `path` is written: `<path>.tmp`.
pub fn temp_path_for(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Write `bytes` to `path` atomically (temp file + fsync + rename + directory fsync).
///
/// Parent directories are not created; a missing directory is an error.
pub fn atomic_write(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), AtomicWriteError> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(bytes)
        .map_err(|e| AtomicWriteError::new(&file.temp, "write", e))?;
    file.commit()
}

/// A file being written atomically; appears at its final path on [`AtomicFile::commit`].
///
/// Implements [`Write`] through an internal [`BufWriter`].
#[derive(Debug)]
pub struct AtomicFile {
    writer: Option<BufWriter<File>>,
    temp: PathBuf,
    target: PathBuf,
}

impl AtomicFile {
    /// Create (truncate) `<path>.tmp` for writing.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, AtomicWriteError> {
        let target = path.as_ref().to_path_buf();
        let temp = temp_path_for(&target);
        let file = OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(&temp)
            .map_err(|e| AtomicWriteError::new(&temp, "create", e))?;
        Ok(Self {
            writer: Some(BufWriter::new(file)),
            temp,
            target,
        })
    }

    /// Final path of the file.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Path of the temporary file being written.
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// Flush, fsync, rename onto the final path and fsync the directory.
    pub fn commit(mut self) -> Result<(), AtomicWriteError> {
        let writer = self
            .writer
            .take()
            .expect("an AtomicFile owns its writer until commit");
        let file = writer
            .into_inner()
            .map_err(|e| AtomicWriteError::new(&self.temp, "flush", e.into_error()))?;
        file.sync_all()
            .map_err(|e| AtomicWriteError::new(&self.temp, "fsync", e))?;
        drop(file);
        std::fs::rename(&self.temp, &self.target)
            .map_err(|e| AtomicWriteError::new(&self.target, "rename onto", e))?;
        sync_parent_dir(&self.target);
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer_mut().write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.writer_mut().flush()
    }
}

impl AtomicFile {
    fn writer_mut(&mut self) -> &mut BufWriter<File> {
        self.writer
            .as_mut()
            .expect("an AtomicFile owns its writer until commit")
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.take().is_some() {
            // Not committed: leave the previous content of the target untouched.
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Make the rename durable. Best effort: directories cannot be opened for
/// fsync on every platform, and the data itself is already synced.
fn sync_parent_dir(path: &Path) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

#[cfg(test)]
pub(crate) mod test_dir {
    //! Unique scratch directories for tests (no `tempfile` in the workspace list).

    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicU32, Ordering};

    static COUNTER: AtomicU32 = AtomicU32::new(0);

    /// A fresh, empty directory, removed when dropped.
    #[derive(Debug)]
    pub(crate) struct ScratchDir(PathBuf);

    impl std::ops::Deref for ScratchDir {
        type Target = Path;
        fn deref(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for ScratchDir {
        fn drop(&mut self) {
            if std::env::var_os("SELFI_KEEP_TEST_FILES").is_none() {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    /// A fresh, empty directory under the system temp dir, unique per call;
    /// kept after the test when `SELFI_KEEP_TEST_FILES` is set.
    pub(crate) fn scratch_dir(name: &str) -> ScratchDir {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "selfi-eval-test-{}-{}-{}",
            std::process::id(),
            name,
            n
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create scratch dir");
        ScratchDir(dir)
    }
}

#[cfg(test)]
mod tests {
    use super::test_dir::scratch_dir;
    use super::*;

    #[test]
    fn write_replaces_content_and_leaves_no_temp() {
        let dir = scratch_dir("atomic");
        let path = dir.join("a.txt");
        atomic_write(&path, b"first").unwrap();
        atomic_write(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert!(!temp_path_for(&path).exists());
    }

    #[test]
    fn temp_name_appends_tmp() {
        assert_eq!(
            temp_path_for(Path::new("/x/run.jsonl")),
            PathBuf::from("/x/run.jsonl.tmp")
        );
    }

    #[test]
    fn dropped_file_changes_nothing() {
        let dir = scratch_dir("atomic-drop");
        let path = dir.join("b.txt");
        atomic_write(&path, b"old").unwrap();
        {
            let mut f = AtomicFile::create(&path).unwrap();
            f.write_all(b"half-written").unwrap();
            assert!(f.temp_path().exists());
        }
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert!(!temp_path_for(&path).exists());
    }

    #[test]
    fn missing_directory_is_an_error_naming_the_file() {
        let dir = scratch_dir("atomic-missing");
        let path = dir.join("no-such-dir").join("c.txt");
        let err = atomic_write(&path, b"x").unwrap_err();
        assert_eq!(err.stage, "create");
        assert!(err.to_string().contains("c.txt.tmp"), "{err}");
    }
}
