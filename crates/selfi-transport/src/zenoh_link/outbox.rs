//! Where a robot's link keeps the transitions the learner has not yet made
//! durable: the crash-safe on-disk [`TransitionSpool`] (`selfi robot
//! --spool DIR`), or memory (a link opened without a spool, e.g. in
//! tests), both bounded, both numbered by the link's transition index.

use std::collections::VecDeque;

use crate::spool::{SpoolError, TransitionSpool};

/// Default bound of the in-memory outbox (bytes).
pub const MEMORY_OUTBOX_BYTES: u64 = 256 << 20;

/// Transitions kept until they are durable at the learner.
#[derive(Debug)]
pub enum Outbox {
    /// In memory: lost with the process.
    Memory {
        /// `(index, wire buffer)`, oldest first.
        records: VecDeque<(u64, Vec<u8>)>,
        /// Index of the next record.
        next: Option<u64>,
        /// Bytes kept.
        bytes: u64,
        /// Most bytes kept.
        max_bytes: u64,
        /// Records dropped past `max_bytes`.
        dropped: u64,
    },
    /// On disk.
    Disk(TransitionSpool),
}

impl Outbox {
    /// An in-memory outbox of at most `max_bytes`.
    pub fn memory(max_bytes: u64) -> Self {
        Outbox::Memory {
            records: VecDeque::new(),
            next: None,
            bytes: 0,
            max_bytes,
            dropped: 0,
        }
    }

    /// Index of the next record (`None` before the first).
    pub fn next_index(&self) -> Option<u64> {
        match self {
            Outbox::Memory { next, .. } => *next,
            Outbox::Disk(s) => s.next_index(),
        }
    }

    /// Index of the oldest record kept.
    pub fn first_index(&self) -> Option<u64> {
        match self {
            Outbox::Memory { records, .. } => records.front().map(|r| r.0),
            Outbox::Disk(s) => s.first_index(),
        }
    }

    /// Records kept.
    pub fn len(&self) -> usize {
        match self {
            Outbox::Memory { records, .. } => records.len(),
            Outbox::Disk(s) => s.len(),
        }
    }

    /// Whether nothing is kept.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Records dropped past the bound (lost).
    pub fn dropped_past_bound(&self) -> u64 {
        match self {
            Outbox::Memory { dropped, .. } => *dropped,
            Outbox::Disk(s) => s.dropped_past_bound(),
        }
    }

    /// Appends record `index`.
    ///
    /// # Errors
    ///
    /// The spool's [`SpoolError`].
    pub fn append(&mut self, index: u64, bytes: Vec<u8>) -> Result<(), SpoolError> {
        match self {
            Outbox::Memory {
                records,
                next,
                bytes: total,
                max_bytes,
                dropped,
            } => {
                if let Some(expected) = *next
                    && expected != index
                {
                    return Err(SpoolError::OutOfOrder {
                        got: index,
                        expected,
                    });
                }
                *total += bytes.len() as u64;
                records.push_back((index, bytes));
                *next = Some(index + 1);
                while *total > *max_bytes && records.len() > 1 {
                    let (_, old) = records.pop_front().expect("more than one record");
                    *total -= old.len() as u64;
                    *dropped += 1;
                }
                Ok(())
            }
            Outbox::Disk(s) => s.append(index, &bytes),
        }
    }

    /// The buffer of record `index`, if kept.
    ///
    /// # Errors
    ///
    /// The spool's [`SpoolError`].
    pub fn read(&self, index: u64) -> Result<Option<Vec<u8>>, SpoolError> {
        match self {
            Outbox::Memory { records, .. } => {
                let Some(first) = records.front().map(|r| r.0) else {
                    return Ok(None);
                };
                Ok(index
                    .checked_sub(first)
                    .and_then(|i| usize::try_from(i).ok())
                    .and_then(|i| records.get(i))
                    .map(|r| r.1.clone()))
            }
            Outbox::Disk(s) => s.read(index),
        }
    }

    /// Forgets the records below `index`.
    ///
    /// # Errors
    ///
    /// The spool's [`SpoolError`].
    pub fn release_below(&mut self, index: u64) -> Result<(), SpoolError> {
        match self {
            Outbox::Memory {
                records,
                bytes: total,
                ..
            } => {
                while records.front().is_some_and(|r| r.0 < index) {
                    let (_, old) = records.pop_front().expect("a record");
                    *total -= old.len() as u64;
                }
                Ok(())
            }
            Outbox::Disk(s) => s.release_below(index),
        }
    }

    /// `fsync`s a spool (nothing for memory).
    ///
    /// # Errors
    ///
    /// The spool's [`SpoolError`].
    pub fn sync(&mut self) -> Result<(), SpoolError> {
        match self {
            Outbox::Memory { .. } => Ok(()),
            Outbox::Disk(s) => s.sync(),
        }
    }
}
