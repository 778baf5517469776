//! The one replay buffer of every online method (SPEC S8, S9): an **online**
//! part, a bounded FIFO of what the robots streamed (the oldest transition
//! is dropped when it is full), and a fixed **offline** part (the HuRoN-sim
//! transitions, [`crate::online::offline_transitions()`]).
//!
//! **Batches** ([`ReplayBuffer::sample`]) are the online rows first, then the
//! offline rows (SPEC S8: 38 + 38). Within each part rows are drawn
//! uniformly *without* replacement, so a batch never holds a transition
//! twice. When a part has fewer rows than asked for, all of them are taken
//! and the shortfall is drawn from the other part's remaining rows (early in
//! online training the batch is mostly offline, instead of 38 copies of a
//! handful of online rows); a buffer with fewer rows than the batch size
//! returns all its rows. A draw depends only on the buffer's contents and
//! the RNG state.
//!
//! **Resume**: [`ReplayBuffer::save_online`] writes the online part, in FIFO
//! order, with the buffer's counters ([`crate::online::replay_file`]);
//! [`ReplayBuffer::load_online`] restores it exactly, so sampling after a
//! resume draws the batches an uninterrupted run would have. The offline part
//! is rebuilt from the dataset.

use std::collections::VecDeque;
use std::num::NonZeroUsize;
use std::path::Path;

use rand_chacha::ChaCha8Rng;

use crate::learn_error::LearnError;
use crate::online::replay_file::{ReplayFileHeader, read_transitions, write_transitions};
use crate::online::transition::Transition;

/// Default capacity of the online part (transitions; default: `100_000`,
/// about 9 h of one robot at 3 Hz).
pub const DEFAULT_REPLAY_CAPACITY: NonZeroUsize = NonZeroUsize::new(100_000).unwrap();

/// Online FIFO + fixed offline part (see the module docs).
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    capacity: NonZeroUsize,
    online: VecDeque<Transition>,
    offline: Vec<Transition>,
    pushed: u64,
}

impl ReplayBuffer {
    /// An empty online part of `capacity` transitions and the fixed `offline` part.
    pub fn new(capacity: NonZeroUsize, offline: Vec<Transition>) -> Self {
        Self {
            capacity,
            online: VecDeque::new(),
            offline,
            pushed: 0,
        }
    }

    /// Appends `transition` to the online part, dropping the oldest one when
    /// it is full.
    pub fn push(&mut self, transition: Transition) {
        if self.online.len() == self.capacity.get() {
            self.online.pop_front();
        }
        self.online.push_back(transition);
        self.pushed += 1;
    }

    /// Capacity of the online part.
    pub fn capacity(&self) -> NonZeroUsize {
        self.capacity
    }

    /// Transitions in the online part.
    pub fn online_len(&self) -> usize {
        self.online.len()
    }

    /// Transitions in the offline part.
    pub fn offline_len(&self) -> usize {
        self.offline.len()
    }

    /// Transitions pushed over the buffer's life (dropped ones included).
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// The online part, oldest first.
    pub fn online(&self) -> impl ExactSizeIterator<Item = &Transition> {
        self.online.iter()
    }

    /// The offline part.
    pub fn offline(&self) -> &[Transition] {
        &self.offline
    }

    /// How many rows a batch of `online + offline` takes from each part:
    /// each part gives what it has up to its share, then covers the other's
    /// shortfall from its remaining rows.
    pub fn composition(&self, online: usize, offline: usize) -> (usize, usize) {
        let (have_on, have_off) = (self.online.len(), self.offline.len());
        let (on, off) = (online.min(have_on), offline.min(have_off));
        let on_extra = (offline - off).min(have_on - on);
        let off_extra = (online - on).min(have_off - off);
        (on + on_extra, off + off_extra)
    }

    /// A batch: `online` online rows first, then `offline` offline rows,
    /// with the fallback of [`ReplayBuffer::composition`] (module docs).
    pub fn sample(&self, rng: &mut ChaCha8Rng, online: usize, offline: usize) -> Vec<&Transition> {
        let (on, off) = self.composition(online, offline);
        let mut batch = Vec::with_capacity(on + off);
        batch.extend(
            rand::seq::index::sample(rng, self.online.len(), on)
                .into_iter()
                .map(|i| &self.online[i]),
        );
        batch.extend(
            rand::seq::index::sample(rng, self.offline.len(), off)
                .into_iter()
                .map(|i| &self.offline[i]),
        );
        batch
    }

    /// Writes the online part (FIFO order) and the counters to `path`, atomically.
    ///
    /// # Errors
    ///
    /// [`LearnError::Io`] (the file is untouched), or
    /// [`LearnError::InvalidObservation`] if feature widths differ.
    pub fn save_online(&self, path: &Path) -> Result<(), LearnError> {
        let rows: Vec<&Transition> = self.online.iter().collect();
        write_transitions(
            path,
            &rows,
            ReplayFileHeader {
                capacity: self.capacity.get() as u64,
                pushed: self.pushed,
            },
        )
    }

    /// Replaces the online part and the counters with what
    /// [`ReplayBuffer::save_online`] wrote to `path`. On error the buffer is
    /// unchanged.
    ///
    /// # Errors
    ///
    /// [`LearnError::Io`]; [`LearnError::CorruptCheckpoint`] naming the file
    /// if it is truncated, damaged, holds more rows than this buffer's
    /// capacity, or features of another width than the offline part's.
    pub fn load_online(&mut self, path: &Path) -> Result<(), LearnError> {
        let (rows, header) = read_transitions(path)?;
        let corrupt = |reason: String| LearnError::CorruptCheckpoint {
            path: path.to_path_buf(),
            reason,
        };
        if rows.len() > self.capacity.get() {
            return Err(corrupt(format!(
                "holds {} online transitions, more than this buffer's capacity {}",
                rows.len(),
                self.capacity
            )));
        }
        if let (Some(a), Some(b)) = (rows.first(), self.offline.first())
            && a.features.len() != b.features.len()
        {
            return Err(corrupt(format!(
                "online features have {} values, the offline part's {}",
                a.features.len(),
                b.features.len()
            )));
        }
        self.online = rows.into();
        self.pushed = header.pushed.max(self.online.len() as u64);
        Ok(())
    }
}
