//! Appending rows to a dataset directory, one atomic chunk at a time.
//!
//! Rows are buffered in memory; every `chunk_steps` rows the buffer is
//! written as the next chunk file (atomically) and the manifest is rewritten
//! (atomically). A crash or an abandoned writer (dropped without
//! [`DatasetWriter::finish`]) loses only the buffered rows. Re-opening the
//! directory with the same [`DatasetHeader`] appends after the last complete
//! chunk; an episode that was cut continues at its next step.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::chunk::Chunk;
use crate::chunk_file::{ChunkPlace, check_chunk_size, write_chunk_file};
use crate::dataset_error::DatasetError;
use crate::dataset_format::{MANIFEST_FILE, chunk_file_name, parse_chunk_file_name};
use crate::dataset_step::DatasetStep;
use crate::manifest::{ChunkEntry, DatasetHeader, EpisodeEntry, Manifest};

/// Where an episode's rows come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EpisodeInfo {
    /// Episode id.
    pub id: u32,
    /// Building (scenario) name.
    pub building: String,
    /// Seed the building was generated from.
    pub building_seed: u64,
    /// Seed of the episode.
    pub episode_seed: u64,
}

/// An episode begun in this session.
#[derive(Debug, Clone)]
struct OpenEpisode {
    info: EpisodeInfo,
    /// Step index the next row must have.
    next_step: u32,
    /// Buffered rows, teleoperated rows and interventions.
    pending: [u64; 3],
    ended: bool,
}

/// Appends rows to a HuRoN-sim dataset directory.
#[derive(Debug)]
pub struct DatasetWriter {
    dir: PathBuf,
    manifest: Manifest,
    chunk_steps: usize,
    pending: Chunk,
    open: BTreeMap<u32, OpenEpisode>,
}

impl DatasetWriter {
    /// Open `dir` for appending: create the dataset if the directory is
    /// missing or empty (or holds only leftovers of a crash before the first
    /// manifest: `*.tmp` and chunk files), or re-open the dataset there if
    /// its header equals `header`. Refuses a directory with other content
    /// ([`DatasetError::ForeignDirectory`]), another dataset
    /// ([`DatasetError::ManifestMismatch`]), and a listed chunk that is
    /// missing or has the wrong size.
    pub fn open(
        dir: &Path,
        header: DatasetHeader,
        chunk_steps: usize,
    ) -> Result<Self, DatasetError> {
        if chunk_steps == 0 {
            return Err(DatasetError::config("chunk_steps", "must be at least 1"));
        }
        let manifest_path = dir.join(MANIFEST_FILE);
        // A bad header is refused before anything is created.
        Manifest::new(header.clone()).validate(&manifest_path)?;
        std::fs::create_dir_all(dir).map_err(|e| DatasetError::io(dir, e))?;
        let manifest = if manifest_path.exists() {
            let m = Manifest::load(&manifest_path)?;
            if let Some((field, expected, found)) = header.first_difference(&m.dataset) {
                return Err(DatasetError::ManifestMismatch {
                    path: manifest_path,
                    field,
                    expected,
                    found,
                });
            }
            for c in &m.chunks {
                check_chunk_size(&dir.join(&c.file), c.bytes)?;
            }
            m
        } else {
            let entries = std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))?;
            for entry in entries {
                let entry = entry.map_err(|e| DatasetError::io(dir, e))?;
                let name = entry.file_name().to_string_lossy().into_owned();
                let leftover = name.ends_with(".tmp") || parse_chunk_file_name(&name).is_some();
                if !leftover {
                    return Err(DatasetError::ForeignDirectory {
                        path: dir.to_path_buf(),
                    });
                }
            }
            let m = Manifest::new(header);
            m.save(&manifest_path)?;
            m
        };
        let camera = manifest.dataset.camera_size;
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest,
            chunk_steps,
            pending: Chunk::new(camera),
            open: BTreeMap::new(),
        })
    }

    /// The dataset directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The manifest as last written.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// Rows written or buffered.
    pub fn rows(&self) -> u64 {
        self.manifest.steps() + self.pending.len() as u64
    }

    /// Rows in complete chunks.
    pub fn persisted_rows(&self) -> u64 {
        self.manifest.steps()
    }

    /// Start (or continue) episode `info.id`; returns the step index its
    /// next row must have (the rows already in complete chunks). Refuses an
    /// episode that is complete or was recorded with another building.
    pub fn begin_episode(&mut self, info: EpisodeInfo) -> Result<u32, DatasetError> {
        let manifest_path = self.dir.join(MANIFEST_FILE);
        let next_step = match self.manifest.episode(info.id) {
            Some(e) if e.complete => {
                return Err(DatasetError::ManifestInvalid {
                    path: manifest_path,
                    field: format!("episodes[id = {}]", info.id),
                    reason: "the episode is complete; it cannot be continued".into(),
                });
            }
            Some(e)
                if (&e.building, e.building_seed, e.episode_seed)
                    != (&info.building, info.building_seed, info.episode_seed) =>
            {
                return Err(DatasetError::ManifestMismatch {
                    path: manifest_path,
                    field: format!("episodes[id = {}].building", info.id),
                    expected: format!("{} (seed {})", info.building, info.building_seed),
                    found: format!("{} (seed {})", e.building, e.building_seed),
                });
            }
            Some(e) => e.steps as u32,
            None => 0,
        };
        self.open.insert(
            info.id,
            OpenEpisode {
                info,
                next_step,
                pending: [0; 3],
                ended: false,
            },
        );
        Ok(next_step)
    }

    /// Append one row of a begun episode; its step index must follow the
    /// previous row's. Writes a chunk when `chunk_steps` rows are buffered.
    pub fn push(&mut self, step: &DatasetStep) -> Result<(), DatasetError> {
        let bad = |reason: String| DatasetError::InvalidStep {
            episode: step.episode,
            step: step.step,
            field: "step",
            reason,
        };
        let open = self
            .open
            .get_mut(&step.episode)
            .filter(|o| !o.ended)
            .ok_or_else(|| bad("the episode was not begun, or has ended".into()))?;
        if step.step != open.next_step {
            return Err(bad(format!("expected step {}", open.next_step)));
        }
        self.pending.push(step)?;
        open.next_step += 1;
        open.pending[0] += 1;
        open.pending[1] += u64::from(step.teleoperated);
        open.pending[2] += u64::from(step.intervention.is_some());
        if self.pending.len() >= self.chunk_steps {
            self.flush()?;
        }
        Ok(())
    }

    /// Mark episode `id` as ended: it becomes `complete` in the manifest once
    /// its last row is in a complete chunk.
    pub fn end_episode(&mut self, id: u32) {
        if let Some(o) = self.open.get_mut(&id) {
            o.ended = true;
        }
    }

    /// Write the buffered rows as a (possibly short) last chunk and the
    /// final manifest; returns the manifest.
    pub fn finish(mut self) -> Result<Manifest, DatasetError> {
        self.flush()?;
        Ok(self.manifest)
    }

    /// Write the buffer as the next chunk (if not empty) and the manifest.
    fn flush(&mut self) -> Result<(), DatasetError> {
        let mut chunk_entry = None;
        if !self.pending.is_empty() {
            let index = self.manifest.chunks.len() as u32;
            let file = chunk_file_name(index);
            let place = ChunkPlace {
                index,
                first_row: self.manifest.steps(),
            };
            let info = write_chunk_file(&self.dir.join(&file), &self.pending, place)?;
            let mut episodes: Vec<u32> = self.pending.episode.iter().map(|&e| e as u32).collect();
            episodes.sort_unstable();
            episodes.dedup();
            chunk_entry = Some(ChunkEntry {
                index,
                file,
                first_row: place.first_row,
                steps: self.pending.len() as u64,
                episodes,
                bytes: info.bytes,
                crc32: info.crc32,
            });
        }
        let mut changed = chunk_entry.is_some();
        for open in self.open.values_mut() {
            let [rows, teleop, interventions] = std::mem::take(&mut open.pending);
            if rows > 0 {
                match self
                    .manifest
                    .episodes
                    .iter_mut()
                    .find(|e| e.id == open.info.id)
                {
                    Some(e) => {
                        e.steps += rows;
                        e.teleoperated_steps += teleop;
                        e.interventions += interventions;
                    }
                    None => self.manifest.episodes.push(EpisodeEntry {
                        id: open.info.id,
                        building: open.info.building.clone(),
                        building_seed: open.info.building_seed,
                        episode_seed: open.info.episode_seed,
                        steps: rows,
                        teleoperated_steps: teleop,
                        interventions,
                        complete: false,
                    }),
                }
            }
            if open.ended
                && let Some(e) = self
                    .manifest
                    .episodes
                    .iter_mut()
                    .find(|e| e.id == open.info.id && !e.complete)
            {
                e.complete = true;
                changed = true;
            }
        }
        self.open.retain(|_, o| !o.ended);
        if let Some(entry) = chunk_entry {
            self.manifest.chunks.push(entry);
        }
        if changed {
            self.manifest.save(&self.dir.join(MANIFEST_FILE))?;
        }
        self.pending.clear();
        Ok(())
    }
}
