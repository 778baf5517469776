//! The robot's crash-safe on-disk spool of transitions (SPEC S12, issue 12
//! item 5): every transition a robot produces is appended here before it is
//! published, and stays until the learner reports it durable (in a learner
//! checkpoint), so that nothing is lost while the learner is unreachable,
//! restarting, or killed, and a restarted robot resends what it had.
//!
//! **Layout** (`docs/formats/spool.md`): a directory of segment files
//! `seg-<first index, 20 digits>.spool`, each a sequence of records
//!
//! ```text
//! "SPR1" | index: u64 LE | len: u32 LE | crc32: u32 LE | payload (len bytes)
//! ```
//!
//! where `crc32` (IEEE) covers `index`, `len` and the payload, and the
//! payload is the message's wire buffer (`docs/formats/messages.md`).
//! Indices increase by one across records and segments.
//!
//! **Durability.** Each record is written with one `write_all` to the
//! segment (so it is in the operating system's cache, and survives the
//! robot process being killed, as soon as [`TransitionSpool::append`]
//! returns); the segment is `fsync`ed every [`SpoolConfig::fsync_every`]
//! records and when it is closed, so a power loss loses at most that many
//! of the newest records. On open, each segment is read back record by
//! record; the first record that is short, has a bad magic, a bad checksum
//! or an index out of order ends that segment, which is truncated there
//! (a torn write), and what follows is counted in [`SpoolRecovery`].
//!
//! **Bound.** When the spool holds more than [`SpoolConfig::max_bytes`], whole
//! segments are removed, oldest first (never the one being written), and
//! their unreleased records are counted in
//! [`TransitionSpool::dropped_past_bound`]; those transitions are lost.

use std::collections::VecDeque;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Magic at the start of every record.
pub const RECORD_MAGIC: [u8; 4] = *b"SPR1";
/// Bytes of a record before its payload.
pub const RECORD_HEADER_BYTES: usize = 20;
/// Extension of a segment file.
pub const SEGMENT_EXTENSION: &str = "spool";

/// Where and how much a spool keeps.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpoolConfig {
    /// Directory of the segment files (created if missing).
    pub dir: PathBuf,
    /// Most bytes kept on disk (default: 512 MiB, about 8 hours at 3 Hz
    /// of the default preset's transitions); past it the oldest segments go.
    pub max_bytes: u64,
    /// Records per segment file (default: `256`).
    pub records_per_segment: u32,
    /// `fsync` after this many records (default: `32`, about 10 s at 3 Hz).
    pub fsync_every: u32,
}

impl SpoolConfig {
    /// The defaults in `dir`.
    pub fn in_dir(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: dir.into(),
            max_bytes: 512 << 20,
            records_per_segment: 256,
            fsync_every: 32,
        }
    }
}

/// A spool that cannot be used.
#[derive(Debug, Error)]
pub enum SpoolError {
    /// A file or directory of the spool could not be read or written.
    #[error("spool {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// A setting that cannot work.
    #[error("spool setting {field}: {reason}")]
    Config {
        /// The setting.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// An append out of order (a bug in the caller).
    #[error("spool: appended index {got}, expected {expected}")]
    OutOfOrder {
        /// The index given.
        got: u64,
        /// The next index.
        expected: u64,
    },
}

fn io(path: &Path, source: std::io::Error) -> SpoolError {
    SpoolError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What [`TransitionSpool::open`] found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SpoolRecovery {
    /// Records read back.
    pub records: u64,
    /// Segments truncated at a torn or damaged record.
    pub truncated_segments: u64,
    /// Bytes cut off by those truncations.
    pub truncated_bytes: u64,
}

#[derive(Debug)]
struct Segment {
    first: u64,
    path: PathBuf,
    bytes: u64,
    /// Records in the file (released or not).
    count: u64,
}

#[derive(Debug, Clone, Copy)]
struct RecordRef {
    index: u64,
    /// `first` of its segment.
    segment: u64,
    /// Offset of the payload in the segment file.
    offset: u64,
    len: u32,
}

/// The spool (see the module docs).
#[derive(Debug)]
pub struct TransitionSpool {
    config: SpoolConfig,
    segments: VecDeque<Segment>,
    records: VecDeque<RecordRef>,
    writer: Option<File>,
    next_index: Option<u64>,
    bytes: u64,
    since_sync: u32,
    dropped_past_bound: u64,
}

fn segment_name(first: u64) -> String {
    format!("seg-{first:020}.{SEGMENT_EXTENSION}")
}

fn segment_first(name: &str) -> Option<u64> {
    let digits = name
        .strip_prefix("seg-")?
        .strip_suffix(&format!(".{SEGMENT_EXTENSION}"))?;
    (digits.len() == 20 && digits.bytes().all(|b| b.is_ascii_digit()))
        .then(|| digits.parse().ok())
        .flatten()
}

fn record_crc(index: u64, len: u32, payload: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(&index.to_le_bytes());
    h.update(&len.to_le_bytes());
    h.update(payload);
    h.finalize()
}

/// The valid records at the start of `bytes`: `(index, payload offset,
/// len)` each, and where the valid part ends.
fn scan(bytes: &[u8], mut expected: Option<u64>, max_len: u64) -> (Vec<(u64, u64, u32)>, usize) {
    let mut out = Vec::new();
    let mut at = 0usize;
    while let Some(head) = bytes.get(at..at + RECORD_HEADER_BYTES) {
        if head[..4] != RECORD_MAGIC {
            break;
        }
        let index = u64::from_le_bytes(head[4..12].try_into().expect("8 bytes"));
        let len = u32::from_le_bytes(head[12..16].try_into().expect("4 bytes"));
        let crc = u32::from_le_bytes(head[16..20].try_into().expect("4 bytes"));
        if expected.is_some_and(|e| e != index) || u64::from(len) > max_len {
            break;
        }
        let start = at + RECORD_HEADER_BYTES;
        let Some(payload) = bytes.get(start..start + len as usize) else {
            break;
        };
        if record_crc(index, len, payload) != crc {
            break;
        }
        out.push((index, start as u64, len));
        expected = Some(index + 1);
        at = start + len as usize;
    }
    (out, at)
}

impl TransitionSpool {
    /// Opens (or creates) the spool in `config.dir`, reading back what a
    /// previous process left (see the module docs on torn records).
    ///
    /// # Errors
    ///
    /// [`SpoolError::Config`] for a zero setting, [`SpoolError::Io`] naming
    /// the file that cannot be read, truncated or created.
    pub fn open(config: SpoolConfig) -> Result<(Self, SpoolRecovery), SpoolError> {
        for (field, v) in [
            ("max_bytes", config.max_bytes),
            ("records_per_segment", u64::from(config.records_per_segment)),
            ("fsync_every", u64::from(config.fsync_every)),
        ] {
            if v == 0 {
                return Err(SpoolError::Config {
                    field,
                    reason: "must be at least 1".into(),
                });
            }
        }
        let dir = config.dir.clone();
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
        let mut firsts: Vec<u64> = std::fs::read_dir(&dir)
            .map_err(|e| io(&dir, e))?
            .filter_map(|e| e.ok())
            .filter_map(|e| segment_first(&e.file_name().to_string_lossy()))
            .collect();
        firsts.sort_unstable();
        let mut spool = Self {
            config,
            segments: VecDeque::new(),
            records: VecDeque::new(),
            writer: None,
            next_index: None,
            bytes: 0,
            since_sync: 0,
            dropped_past_bound: 0,
        };
        let mut recovery = SpoolRecovery::default();
        for first in firsts {
            let path = dir.join(segment_name(first));
            let mut bytes = Vec::new();
            File::open(&path)
                .and_then(|mut f| f.read_to_end(&mut bytes))
                .map_err(|e| io(&path, e))?;
            let expected = spool.next_index.or(Some(first));
            let (found, valid) = scan(&bytes, expected, spool.config.max_bytes);
            if valid < bytes.len() {
                tracing::warn!(
                    "spool {}: a torn or damaged record at byte {valid}: {} byte(s) cut off",
                    path.display(),
                    bytes.len() - valid
                );
                OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .and_then(|f| {
                        f.set_len(valid as u64)?;
                        f.sync_all()
                    })
                    .map_err(|e| io(&path, e))?;
                recovery.truncated_segments += 1;
                recovery.truncated_bytes += (bytes.len() - valid) as u64;
            }
            if found.is_empty() {
                std::fs::remove_file(&path).map_err(|e| io(&path, e))?;
                continue;
            }
            recovery.records += found.len() as u64;
            spool.next_index = found.last().map(|r| r.0 + 1);
            spool
                .records
                .extend(found.iter().map(|&(index, offset, len)| RecordRef {
                    index,
                    segment: first,
                    offset,
                    len,
                }));
            spool.bytes += valid as u64;
            spool.segments.push_back(Segment {
                first,
                path,
                bytes: valid as u64,
                count: found.len() as u64,
            });
        }
        Ok((spool, recovery))
    }

    /// The index the next [`append`](Self::append) must carry (`None` for
    /// a spool that never held a record: the caller chooses).
    pub fn next_index(&self) -> Option<u64> {
        self.next_index
    }

    /// Index of the oldest record kept.
    pub fn first_index(&self) -> Option<u64> {
        self.records.front().map(|r| r.index)
    }

    /// Records kept.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether it keeps nothing.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Bytes on disk.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// Records removed past [`SpoolConfig::max_bytes`] before they were released.
    pub fn dropped_past_bound(&self) -> u64 {
        self.dropped_past_bound
    }

    /// Appends record `index` (the first append of an empty spool sets the
    /// numbering; then each index is the previous plus one).
    ///
    /// # Errors
    ///
    /// [`SpoolError::OutOfOrder`], or [`SpoolError::Io`] if the segment
    /// cannot be written (the record is then not kept).
    pub fn append(&mut self, index: u64, payload: &[u8]) -> Result<(), SpoolError> {
        if let Some(expected) = self.next_index
            && index != expected
        {
            return Err(SpoolError::OutOfOrder {
                got: index,
                expected,
            });
        }
        let len = u32::try_from(payload.len()).map_err(|_| SpoolError::Config {
            field: "record",
            reason: format!("a {}-byte record does not fit a u32 length", payload.len()),
        })?;
        let roll = self
            .segments
            .back()
            .is_none_or(|s| s.count >= u64::from(self.config.records_per_segment))
            || self.writer.is_none();
        if roll {
            self.start_segment(index)?;
        }
        let segment = self.segments.back_mut().expect("a segment is open");
        let mut record = Vec::with_capacity(RECORD_HEADER_BYTES + payload.len());
        record.extend_from_slice(&RECORD_MAGIC);
        record.extend_from_slice(&index.to_le_bytes());
        record.extend_from_slice(&len.to_le_bytes());
        record.extend_from_slice(&record_crc(index, len, payload).to_le_bytes());
        record.extend_from_slice(payload);
        let writer = self.writer.as_mut().expect("a segment is open");
        if let Err(e) = writer.write_all(&record) {
            // Cut a partial write off so the file stays a run of records.
            let _ = writer.set_len(segment.bytes);
            let _ = writer.seek(SeekFrom::Start(segment.bytes));
            return Err(io(&segment.path, e));
        }
        self.records.push_back(RecordRef {
            index,
            segment: segment.first,
            offset: segment.bytes + RECORD_HEADER_BYTES as u64,
            len,
        });
        segment.bytes += record.len() as u64;
        segment.count += 1;
        self.bytes += record.len() as u64;
        self.next_index = Some(index + 1);
        self.since_sync += 1;
        if self.since_sync >= self.config.fsync_every {
            self.sync()?;
        }
        self.enforce_bound()?;
        Ok(())
    }

    /// `fsync`s the segment being written.
    ///
    /// # Errors
    ///
    /// [`SpoolError::Io`].
    pub fn sync(&mut self) -> Result<(), SpoolError> {
        self.since_sync = 0;
        match (&self.writer, self.segments.back()) {
            (Some(w), Some(s)) => w.sync_data().map_err(|e| io(&s.path, e)),
            _ => Ok(()),
        }
    }

    /// The payload of record `index`, if it is kept.
    ///
    /// # Errors
    ///
    /// [`SpoolError::Io`] if its segment cannot be read.
    pub fn read(&self, index: u64) -> Result<Option<Vec<u8>>, SpoolError> {
        let Some(first) = self.first_index() else {
            return Ok(None);
        };
        let Some(r) = index
            .checked_sub(first)
            .and_then(|i| usize::try_from(i).ok())
            .and_then(|i| self.records.get(i))
        else {
            return Ok(None);
        };
        let segment = self
            .segments
            .iter()
            .find(|s| s.first == r.segment)
            .expect("every kept record has its segment");
        let mut bytes = vec![0u8; r.len as usize];
        File::open(&segment.path)
            .and_then(|mut f| {
                f.seek(SeekFrom::Start(r.offset))?;
                f.read_exact(&mut bytes)
            })
            .map_err(|e| io(&segment.path, e))?;
        Ok(Some(bytes))
    }

    /// Forgets every record below `index` (the learner has them durably),
    /// removing segments that hold nothing else.
    ///
    /// # Errors
    ///
    /// [`SpoolError::Io`] if a segment cannot be removed.
    pub fn release_below(&mut self, index: u64) -> Result<(), SpoolError> {
        while self.records.front().is_some_and(|r| r.index < index) {
            self.records.pop_front();
        }
        while self.segments.len() > 1 {
            let next_first = self.segments[1].first;
            if next_first > index {
                break;
            }
            self.remove_oldest_segment()?;
        }
        if self.records.is_empty() && self.next_index.is_some_and(|n| n <= index) {
            // Everything is released: the open segment can go too.
            while !self.segments.is_empty() {
                self.remove_oldest_segment()?;
            }
            self.writer = None;
        }
        Ok(())
    }

    fn start_segment(&mut self, first: u64) -> Result<(), SpoolError> {
        if self.writer.is_some() {
            self.sync()?;
        }
        let path = self.config.dir.join(segment_name(first));
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| io(&path, e))?;
        let bytes = file.metadata().map_err(|e| io(&path, e))?.len();
        if bytes != 0 {
            return Err(io(
                &path,
                std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "a segment with this first index already holds records",
                ),
            ));
        }
        self.writer = Some(file);
        self.segments.push_back(Segment {
            first,
            path,
            bytes: 0,
            count: 0,
        });
        Ok(())
    }

    /// Removes every segment but the one being written while the spool is
    /// over its bound, counting the records lost.
    fn enforce_bound(&mut self) -> Result<(), SpoolError> {
        while self.bytes > self.config.max_bytes && self.segments.len() > 1 {
            let lost = self.remove_oldest_segment()?;
            if lost > 0 {
                tracing::warn!(
                    "spool {}: over its bound of {} bytes: {lost} unreleased transition(s) dropped",
                    self.config.dir.display(),
                    self.config.max_bytes
                );
            }
            self.dropped_past_bound += lost;
        }
        Ok(())
    }

    /// Removes the oldest segment; returns how many of its records were
    /// still kept (not released).
    fn remove_oldest_segment(&mut self) -> Result<u64, SpoolError> {
        let Some(s) = self.segments.pop_front() else {
            return Ok(0);
        };
        let kept = self
            .records
            .iter()
            .take_while(|r| r.segment == s.first)
            .count();
        self.records.drain(..kept);
        self.bytes -= s.bytes;
        if self.segments.is_empty() {
            self.writer = None;
        }
        std::fs::remove_file(&s.path).map_err(|e| io(&s.path, e))?;
        Ok(kept as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("selfi-spool-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn config(name: &str) -> SpoolConfig {
        SpoolConfig {
            records_per_segment: 4,
            fsync_every: 3,
            ..SpoolConfig::in_dir(dir(name))
        }
    }

    fn payload(i: u64) -> Vec<u8> {
        (0..(10 + i % 7)).map(|b| (b as u8) ^ (i as u8)).collect()
    }

    fn segments(d: &Path) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn appended_records_read_back_and_survive_a_reopen() {
        let c = config("reopen");
        let (mut s, rec) = TransitionSpool::open(c.clone()).unwrap();
        assert_eq!(rec, SpoolRecovery::default());
        assert_eq!(s.next_index(), None);
        for i in 5..15 {
            s.append(i, &payload(i)).unwrap();
        }
        assert_eq!(
            (s.first_index(), s.next_index(), s.len()),
            (Some(5), Some(15), 10)
        );
        assert_eq!(s.read(9).unwrap(), Some(payload(9)));
        assert_eq!(s.read(4).unwrap(), None);
        assert_eq!(s.read(15).unwrap(), None);
        assert_eq!(segments(&c.dir).len(), 3, "4 records per segment");
        drop(s);
        let (s, rec) = TransitionSpool::open(c.clone()).unwrap();
        assert_eq!(rec.records, 10);
        assert_eq!(rec.truncated_segments, 0);
        assert_eq!((s.first_index(), s.next_index()), (Some(5), Some(15)));
        for i in 5..15 {
            assert_eq!(s.read(i).unwrap(), Some(payload(i)), "record {i}");
        }
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn out_of_order_appends_are_refused() {
        let c = config("order");
        let (mut s, _) = TransitionSpool::open(c.clone()).unwrap();
        s.append(0, b"a").unwrap();
        assert!(matches!(
            s.append(2, b"b"),
            Err(SpoolError::OutOfOrder {
                got: 2,
                expected: 1
            })
        ));
        s.append(1, b"b").unwrap();
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn a_torn_or_flipped_tail_is_cut_off_and_the_rest_kept() {
        let c = config("torn");
        let (mut s, _) = TransitionSpool::open(c.clone()).unwrap();
        for i in 0..7 {
            s.append(i, &payload(i)).unwrap();
        }
        drop(s);
        let last = segments(&c.dir).pop().unwrap();
        let mut bytes = std::fs::read(&last).unwrap();
        let full = bytes.len();
        // Records 4, 5, 6 are in the last segment: tear record 6 in half.
        bytes.truncate(full - 5);
        std::fs::write(&last, &bytes).unwrap();
        let (s, rec) = TransitionSpool::open(c.clone()).unwrap();
        assert_eq!(rec.records, 6);
        assert_eq!(rec.truncated_segments, 1);
        assert_eq!(s.next_index(), Some(6));
        drop(s);
        // A bit flipped in record 5's payload: 5 goes, 0..=4 stay.
        let mut bytes = std::fs::read(&last).unwrap();
        let n = bytes.len();
        bytes[n - 1] ^= 0x10;
        std::fs::write(&last, &bytes).unwrap();
        let (mut s, rec) = TransitionSpool::open(c.clone()).unwrap();
        assert_eq!((rec.records, rec.truncated_segments), (5, 1));
        assert_eq!(s.next_index(), Some(5));
        assert_eq!(s.read(4).unwrap(), Some(payload(4)));
        // The spool goes on from there.
        s.append(5, &payload(5)).unwrap();
        assert_eq!(s.read(5).unwrap(), Some(payload(5)));
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn released_records_free_their_segments() {
        let c = config("release");
        let (mut s, _) = TransitionSpool::open(c.clone()).unwrap();
        for i in 0..10 {
            s.append(i, &payload(i)).unwrap();
        }
        s.release_below(6).unwrap();
        assert_eq!(s.first_index(), Some(6));
        assert_eq!(s.read(5).unwrap(), None);
        assert_eq!(segments(&c.dir).len(), 2, "segment 0..4 removed, 4..8 kept");
        s.release_below(10).unwrap();
        assert!(s.is_empty());
        assert!(segments(&c.dir).is_empty());
        assert_eq!(s.bytes(), 0);
        s.append(10, &payload(10)).unwrap();
        assert_eq!(s.read(10).unwrap(), Some(payload(10)));
        assert_eq!(s.dropped_past_bound(), 0);
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn past_the_bound_the_oldest_segments_go_and_are_counted() {
        let mut c = config("bound");
        c.max_bytes = 3 * 4 * (RECORD_HEADER_BYTES as u64 + 12);
        let (mut s, _) = TransitionSpool::open(c.clone()).unwrap();
        for i in 0..40 {
            s.append(i, &[i as u8; 12]).unwrap();
        }
        assert!(s.bytes() <= c.max_bytes, "{} bytes", s.bytes());
        assert_eq!(s.next_index(), Some(40));
        let first = s.first_index().unwrap();
        assert_eq!(s.dropped_past_bound(), first);
        assert_eq!(first % 4, 0, "whole segments go");
        assert_eq!(s.read(39).unwrap(), Some(vec![39u8; 12]));
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn zero_settings_are_refused_by_name() {
        let mut c = config("zero");
        c.fsync_every = 0;
        let e = TransitionSpool::open(c).unwrap_err().to_string();
        assert!(e.contains("fsync_every"), "{e}");
    }
}
