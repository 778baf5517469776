//! Opening a dataset directory and reading its chunks, with validation.
//!
//! [`Dataset::open`] validates the manifest and checks that every listed
//! chunk exists with its recorded size (cheap: a truncated chunk is found
//! here, by name). [`Dataset::read_chunk`] reads one chunk and checks its
//! checksum, structure, metadata, shapes and values, and that the step
//! indices of every episode in it are contiguous (starting at 0 where the
//! episode starts, ending where the manifest says it ends);
//! [`Dataset::chunks`] and [`Dataset::verify`] also check that every
//! episode's step indices run `0, 1, 2, ...` across chunks. A checksum
//! proves only that a file is the one the manifest lists, so a step gap
//! under a valid (even a forged) checksum is still refused. Files the manifest does not list (temporary
//! files of an interrupted write, a chunk written just before a crash) are
//! ignored and listed in [`Dataset::ignored_files`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::chunk::Chunk;
use crate::chunk_file::{
    ChunkExpectation, ChunkFileInfo, ChunkPlace, check_chunk_size, read_chunk_file,
};
use crate::dataset_error::DatasetError;
use crate::dataset_format::MANIFEST_FILE;
use crate::dataset_summary::DatasetSummary;
use crate::manifest::{ChunkEntry, Manifest};

/// An opened dataset directory.
#[derive(Debug, Clone)]
pub struct Dataset {
    dir: PathBuf,
    manifest: Manifest,
    ignored: Vec<String>,
}

/// What [`Dataset::verify`] checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VerifyReport {
    /// Chunks read.
    pub chunks: usize,
    /// Rows read.
    pub steps: u64,
    /// Bytes read.
    pub bytes: u64,
}

impl Dataset {
    /// Open `dir`: validate `manifest.json` and the size of every listed chunk.
    pub fn open(dir: impl AsRef<Path>) -> Result<Self, DatasetError> {
        let dir = dir.as_ref().to_path_buf();
        let manifest = Manifest::load(&dir.join(MANIFEST_FILE))?;
        for c in &manifest.chunks {
            check_chunk_size(&dir.join(&c.file), c.bytes)?;
        }
        let listed: Vec<&str> = manifest.chunks.iter().map(|c| c.file.as_str()).collect();
        let mut ignored = Vec::new();
        for entry in std::fs::read_dir(&dir).map_err(|e| DatasetError::io(&dir, e))? {
            let entry = entry.map_err(|e| DatasetError::io(&dir, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if name != MANIFEST_FILE && !listed.contains(&name.as_str()) {
                ignored.push(name);
            }
        }
        ignored.sort();
        Ok(Self {
            dir,
            manifest,
            ignored,
        })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// Camera size `H` (px).
    pub fn camera_size(&self) -> usize {
        self.manifest.dataset.camera_size
    }

    /// Number of complete chunks.
    pub fn chunk_count(&self) -> usize {
        self.manifest.chunks.len()
    }

    /// Rows in the dataset.
    pub fn steps(&self) -> u64 {
        self.manifest.steps()
    }

    /// Files in the directory that the manifest does not list, sorted.
    pub fn ignored_files(&self) -> &[String] {
        &self.ignored
    }

    /// Read and validate chunk `index`.
    pub fn read_chunk(&self, index: usize) -> Result<Chunk, DatasetError> {
        let entry = self
            .manifest
            .chunks
            .get(index)
            .ok_or_else(|| DatasetError::ChunkMissing {
                file: format!("#{index} (the dataset has {} chunks)", self.chunk_count()),
            })?;
        let chunk = read_chunk_file(
            &self.dir.join(&entry.file),
            &expectation(entry, self.camera_size()),
        )?;
        let mut ids: Vec<u32> = chunk.episode.iter().map(|&e| e as u32).collect();
        ids.sort_unstable();
        ids.dedup();
        if ids != entry.episodes {
            return Err(DatasetError::ChunkValue {
                file: entry.file.clone(),
                tensor: "episode".into(),
                row: 0,
                reason: format!(
                    "holds episodes {ids:?}, the manifest lists {:?}",
                    entry.episodes
                ),
            });
        }
        self.check_steps(index, &chunk)?;
        Ok(chunk)
    }

    /// Refuse chunk `index` when an episode's step indices are not
    /// contiguous in it: a gap or a repeat between two of its rows, a first
    /// row other than step 0 for an episode no earlier chunk holds, or a
    /// last row other than the manifest's last step for an episode no later
    /// chunk holds. Needs only this chunk and the manifest, so that a step
    /// gap under a valid (or forged) checksum is found by every reader, not
    /// only by [`Dataset::verify`].
    fn check_steps(&self, index: usize, chunk: &Chunk) -> Result<(), DatasetError> {
        let chunks = &self.manifest.chunks;
        let entry = &chunks[index];
        let held = |range: &[ChunkEntry], episode: u32| {
            range.iter().any(|c| c.episodes.contains(&episode))
        };
        let gap = |row: usize, reason: String| DatasetError::ChunkValue {
            file: entry.file.clone(),
            tensor: "step".into(),
            row,
            reason,
        };
        // Episode -> (its last step so far in this chunk, that row).
        let mut last: BTreeMap<u32, (i64, usize)> = BTreeMap::new();
        for (row, (&episode, &step)) in chunk.episode.iter().zip(&chunk.step).enumerate() {
            let (episode, step) = (episode as u32, i64::from(step));
            match last.get(&episode) {
                Some(&(previous, _)) if step != previous + 1 => {
                    return Err(gap(
                        row,
                        if step > previous + 1 {
                            format!(
                                "episode {episode} jumps from step {previous} to step {step}: a gap of {} steps ({}..={} missing)",
                                step - previous - 1,
                                previous + 1,
                                step - 1
                            )
                        } else {
                            format!(
                                "episode {episode} goes from step {previous} to step {step}, expected {}",
                                previous + 1
                            )
                        },
                    ));
                }
                None if step != 0 && !held(&chunks[..index], episode) => {
                    return Err(gap(
                        row,
                        format!(
                            "episode {episode} starts in this chunk at step {step}, expected 0: a gap of {step} steps"
                        ),
                    ));
                }
                _ => {}
            }
            last.insert(episode, (step, row));
        }
        for (&episode, &(step, row)) in &last {
            let Some(listed) = self.manifest.episode(episode).map(|e| e.steps) else {
                continue;
            };
            let ends_here = !held(&chunks[index + 1..], episode);
            let expected_last = listed as i64 - 1;
            if step > expected_last || (ends_here && step != expected_last) {
                return Err(gap(
                    row,
                    format!(
                        "episode {episode} ends in this chunk at step {step}, the manifest lists {listed} steps (last step {expected_last})"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Every chunk in order, each checked as by [`Dataset::read_chunk`] and
    /// also checked to continue every episode's steps from the chunks
    /// before it (a gap at a chunk boundary is an error naming the chunk).
    pub fn chunks(&self) -> impl Iterator<Item = Result<Chunk, DatasetError>> + '_ {
        let mut cursor = StepCursor::default();
        (0..self.chunk_count()).map(move |i| {
            let chunk = self.read_chunk(i)?;
            cursor.advance(&self.manifest.chunks[i].file, &chunk)?;
            Ok(chunk)
        })
    }

    /// Read every chunk; also check that each episode's steps run 0, 1, 2, ...
    /// and that the manifest's per-episode counts match the rows.
    pub fn verify(&self) -> Result<VerifyReport, DatasetError> {
        let mut next: BTreeMap<u32, (i32, u64, u64)> = BTreeMap::new();
        let mut report = VerifyReport {
            chunks: 0,
            steps: 0,
            bytes: 0,
        };
        for (entry, chunk) in self.manifest.chunks.iter().zip(self.chunks()) {
            let chunk = chunk?;
            for i in 0..chunk.len() {
                let counts = next.entry(chunk.episode[i] as u32).or_insert((0, 0, 0));
                counts.0 += 1;
                counts.1 += u64::from(chunk.teleoperated[i]);
                counts.2 += u64::from(chunk.intervention[i] != 0);
            }
            report.chunks += 1;
            report.steps += chunk.len() as u64;
            report.bytes += entry.bytes;
        }
        let manifest_path = self.dir.join(MANIFEST_FILE);
        for e in &self.manifest.episodes {
            let (steps, teleop, interventions) = next.get(&e.id).copied().unwrap_or((0, 0, 0));
            if (steps as u64, teleop, interventions)
                != (e.steps, e.teleoperated_steps, e.interventions)
            {
                return Err(DatasetError::ManifestInvalid {
                    path: manifest_path,
                    field: format!("episodes[id = {}]", e.id),
                    reason: format!(
                        "lists {} steps / {} teleoperated / {} interventions, the chunks hold {steps} / {teleop} / {interventions}",
                        e.steps, e.teleoperated_steps, e.interventions
                    ),
                });
            }
        }
        Ok(report)
    }

    /// Steps, robot hours, episodes, buildings, interventions.
    pub fn summary(&self) -> DatasetSummary {
        DatasetSummary::from_manifest(&self.manifest)
    }
}

/// The next step of every episode met so far, while reading the chunks in
/// order.
#[derive(Debug, Default)]
struct StepCursor {
    next: BTreeMap<u32, i64>,
}

impl StepCursor {
    /// Check that `chunk` (file `file`) continues every episode's steps
    /// `0, 1, 2, ...` from the chunks before it, and move past it.
    fn advance(&mut self, file: &str, chunk: &Chunk) -> Result<(), DatasetError> {
        for (row, (&episode, &step)) in chunk.episode.iter().zip(&chunk.step).enumerate() {
            let next = self.next.entry(episode as u32).or_insert(0);
            let step = i64::from(step);
            if step != *next {
                let what = if step > *next {
                    format!(
                        "a gap of {} steps ({}..={} missing)",
                        step - *next,
                        *next,
                        step - 1
                    )
                } else {
                    "a repeated or earlier step".to_string()
                };
                return Err(DatasetError::ChunkValue {
                    file: file.to_string(),
                    tensor: "step".into(),
                    row,
                    reason: format!(
                        "episode {episode} continues with step {step}, expected {}: {what}",
                        *next
                    ),
                });
            }
            *next = step + 1;
        }
        Ok(())
    }
}

/// What the manifest entry says the chunk file is.
fn expectation(entry: &ChunkEntry, camera_size: usize) -> ChunkExpectation {
    ChunkExpectation {
        place: ChunkPlace {
            index: entry.index,
            first_row: entry.first_row,
        },
        steps: entry.steps as usize,
        camera_size,
        file: ChunkFileInfo {
            bytes: entry.bytes,
            crc32: entry.crc32,
        },
    }
}
