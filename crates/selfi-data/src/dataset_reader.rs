//! Opening a dataset directory and reading its chunks, with validation.
//!
//! [`Dataset::open`] validates the manifest and checks that every listed
//! chunk exists with its recorded size (cheap: a truncated chunk is found
//! here, by name). [`Dataset::read_chunk`] reads one chunk and checks its
//! checksum, structure, metadata, shapes and values; [`Dataset::verify`]
//! reads them all and also checks that every episode's step indices run
//! `0, 1, 2, ...` across chunks. Files the manifest does not list (temporary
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
        Ok(chunk)
    }

    /// Every chunk in order.
    pub fn chunks(&self) -> impl Iterator<Item = Result<Chunk, DatasetError>> + '_ {
        (0..self.chunk_count()).map(|i| self.read_chunk(i))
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
        for (index, entry) in self.manifest.chunks.iter().enumerate() {
            let chunk = self.read_chunk(index)?;
            for i in 0..chunk.len() {
                let counts = next.entry(chunk.episode[i] as u32).or_insert((0, 0, 0));
                if chunk.step[i] != counts.0 {
                    return Err(DatasetError::ChunkValue {
                        file: entry.file.clone(),
                        tensor: "step".into(),
                        row: i,
                        reason: format!(
                            "episode {} continues with step {}, expected {}",
                            chunk.episode[i], chunk.step[i], counts.0
                        ),
                    });
                }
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
