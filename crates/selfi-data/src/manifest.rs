//! `manifest.json`: what a dataset directory holds.
//!
//! Rewritten atomically after every chunk, so it always lists exactly the
//! complete chunks: a chunk file that is not listed (a crash between the
//! chunk's rename and the manifest's) is ignored and later overwritten. The
//! manifest has no wall-clock times, so the same collection gives the same
//! bytes.

use std::path::Path;

use selfi_sim::parse_excerpt::{MESSAGE_CHARS, cap_message, json_error_message};
use serde::{Deserialize, Serialize};

use crate::dataset_error::DatasetError;
use crate::dataset_format::{
    CLOUD_CAPACITY, FORMAT_NAME, FORMAT_VERSION, PEDESTRIAN_CAPACITY, TRACK_CAPACITY, TRACK_LENGTH,
    chunk_file_name,
};

/// What the data is and how it was made: must match for a dataset to be
/// appended to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetHeader {
    /// Collection preset (`"tiny"`, `"default"`, `"large"`).
    pub preset: String,
    /// Collection seed.
    pub seed: u64,
    /// Camera size `H` (px): frames are `6 x H x H`.
    pub camera_size: usize,
    /// `P`, points per cloud ([`CLOUD_CAPACITY`]).
    pub cloud_capacity: usize,
    /// `K`, tracks per row ([`TRACK_CAPACITY`]).
    pub track_capacity: usize,
    /// Steps per track and robot past ([`TRACK_LENGTH`]).
    pub track_length: usize,
    /// `M`, ground-truth pedestrians per row ([`PEDESTRIAN_CAPACITY`]).
    pub pedestrian_capacity: usize,
    /// Control period (s).
    pub dt: f32,
    /// The resolved configuration that produced the data (the collector's
    /// `CollectConfig`, as JSON).
    pub config: serde_json::Value,
}

impl DatasetHeader {
    /// A header with this crate's capacities and the control period of
    /// `selfi-core`. `config` is normalised by a round trip through JSON
    /// text, so that it compares equal to the same config read back from a
    /// manifest (`serde_json` parses some floats to a neighbouring `f64`).
    pub fn new(
        preset: impl Into<String>,
        seed: u64,
        camera_size: usize,
        config: serde_json::Value,
    ) -> Self {
        Self {
            preset: preset.into(),
            seed,
            camera_size,
            cloud_capacity: CLOUD_CAPACITY,
            track_capacity: TRACK_CAPACITY,
            track_length: TRACK_LENGTH,
            pedestrian_capacity: PEDESTRIAN_CAPACITY,
            dt: selfi_core::constants::CONTROL_DT,
            config: normalise(config),
        }
    }

    /// The first field where `self` (requested) and `other` (on disk)
    /// differ, as `(field, requested, on disk)`.
    pub fn first_difference(&self, other: &Self) -> Option<(String, String, String)> {
        let scalar = [
            ("dataset.preset", self.preset.clone(), other.preset.clone()),
            (
                "dataset.seed",
                self.seed.to_string(),
                other.seed.to_string(),
            ),
            (
                "dataset.camera_size",
                self.camera_size.to_string(),
                other.camera_size.to_string(),
            ),
            (
                "dataset.cloud_capacity",
                self.cloud_capacity.to_string(),
                other.cloud_capacity.to_string(),
            ),
            (
                "dataset.track_capacity",
                self.track_capacity.to_string(),
                other.track_capacity.to_string(),
            ),
            (
                "dataset.track_length",
                self.track_length.to_string(),
                other.track_length.to_string(),
            ),
            (
                "dataset.pedestrian_capacity",
                self.pedestrian_capacity.to_string(),
                other.pedestrian_capacity.to_string(),
            ),
            ("dataset.dt", self.dt.to_string(), other.dt.to_string()),
        ];
        if let Some((f, a, b)) = scalar.into_iter().find(|(_, a, b)| a != b) {
            return Some((f.to_string(), a, b));
        }
        json_difference("dataset.config", &self.config, &other.config)
    }
}

/// `value` as it reads back from its JSON text.
fn normalise(value: serde_json::Value) -> serde_json::Value {
    serde_json::to_string(&value)
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok())
        .unwrap_or(value)
}

/// Path and values of the first difference between two JSON values.
fn json_difference(
    path: &str,
    a: &serde_json::Value,
    b: &serde_json::Value,
) -> Option<(String, String, String)> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                (Some(u), Some(v)) => json_difference(&format!("{path}.{k}"), u, v),
                (u, v) => Some((format!("{path}.{k}"), show(u), show(v))),
            })
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (u, v))| json_difference(&format!("{path}[{i}]"), u, v)),
        _ if a == b => None,
        _ => Some((path.to_string(), a.to_string(), b.to_string())),
    }
}

fn show(v: Option<&serde_json::Value>) -> String {
    v.map_or_else(|| "<absent>".to_string(), |v| v.to_string())
}

/// One complete chunk.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChunkEntry {
    /// Chunk index (from 0, consecutive).
    pub index: u32,
    /// File name ([`chunk_file_name`] of `index`).
    pub file: String,
    /// Dataset row of the chunk's first row.
    pub first_row: u64,
    /// Rows in the chunk.
    pub steps: u64,
    /// Episode ids with rows in the chunk, ascending.
    pub episodes: Vec<u32>,
    /// File size (bytes).
    pub bytes: u64,
    /// CRC-32 (IEEE, `zlib.crc32`) of the whole file.
    pub crc32: u32,
}

/// One episode (a drive in one building).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeEntry {
    /// Episode id.
    pub id: u32,
    /// Building (scenario) name, e.g. `procedural-123`.
    pub building: String,
    /// Seed the building was generated from.
    pub building_seed: u64,
    /// Seed of the episode (pedestrians, sensor noise, object jitter).
    pub episode_seed: u64,
    /// Rows of the episode in complete chunks.
    pub steps: u64,
    /// Of those, rows driven by the teleoperator.
    pub teleoperated_steps: u64,
    /// Of those, rows where an intervention was triggered.
    pub interventions: u64,
    /// Whether every row of the episode is in a complete chunk.
    pub complete: bool,
}

/// The manifest of a dataset directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always [`FORMAT_NAME`].
    pub format: String,
    /// Always [`FORMAT_VERSION`].
    pub version: u32,
    /// What the data is.
    pub dataset: DatasetHeader,
    /// Complete chunks, by index.
    pub chunks: Vec<ChunkEntry>,
    /// Episodes with rows in complete chunks, by id.
    pub episodes: Vec<EpisodeEntry>,
}

impl Manifest {
    /// An empty manifest for `dataset`.
    pub fn new(dataset: DatasetHeader) -> Self {
        Self {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            dataset,
            chunks: Vec::new(),
            episodes: Vec::new(),
        }
    }

    /// Rows in complete chunks.
    pub fn steps(&self) -> u64 {
        self.chunks.iter().map(|c| c.steps).sum()
    }

    /// The entry of episode `id`.
    pub fn episode(&self, id: u32) -> Option<&EpisodeEntry> {
        self.episodes.iter().find(|e| e.id == id)
    }

    /// Read and validate `path`.
    pub fn load(path: &Path) -> Result<Self, DatasetError> {
        let text = std::fs::read(path).map_err(|e| DatasetError::io(path, e))?;
        // Check format and version first, so another file or a newer
        // version is refused with a message that says so.
        let probe: serde_json::Value =
            serde_json::from_slice(&text).map_err(|e| DatasetError::ManifestJson {
                path: path.to_path_buf(),
                message: json_error_message(&String::from_utf8_lossy(&text), &e),
            })?;
        let invalid = |field: &str, reason: String| DatasetError::ManifestInvalid {
            path: path.to_path_buf(),
            field: field.to_string(),
            reason,
        };
        // Both report the value as the file has it (`2`, `"x"`, missing),
        // never Rust's `Some(2)`.
        let found = |key: &str| {
            probe.get(key).map_or_else(
                || "missing".to_string(),
                |v| cap_message(&v.to_string(), MESSAGE_CHARS),
            )
        };
        if probe.get("format").and_then(|f| f.as_str()) != Some(FORMAT_NAME) {
            return Err(invalid(
                "format",
                format!("is {}, expected \"{FORMAT_NAME}\"", found("format")),
            ));
        }
        match probe.get("version") {
            Some(v) if v.as_u64() == Some(u64::from(FORMAT_VERSION)) => {}
            _ => {
                return Err(invalid(
                    "version",
                    format!(
                        "is {}, this reader reads version {FORMAT_VERSION}",
                        found("version")
                    ),
                ));
            }
        }
        let manifest: Manifest =
            serde_json::from_value(probe).map_err(|e| DatasetError::ManifestJson {
                path: path.to_path_buf(),
                message: cap_message(&e.to_string(), MESSAGE_CHARS),
            })?;
        manifest.validate(path)?;
        Ok(manifest)
    }

    /// Write atomically to `path`.
    pub fn save(&self, path: &Path) -> Result<(), DatasetError> {
        let mut text = serde_json::to_vec_pretty(self).map_err(|e| DatasetError::ManifestJson {
            path: path.to_path_buf(),
            message: cap_message(&e.to_string(), MESSAGE_CHARS),
        })?;
        text.push(b'\n');
        selfi_eval::atomic_write(path, &text)?;
        Ok(())
    }

    /// Check internal consistency; `path` names the file in errors.
    pub fn validate(&self, path: &Path) -> Result<(), DatasetError> {
        let invalid = |field: String, reason: String| DatasetError::ManifestInvalid {
            path: path.to_path_buf(),
            field,
            reason,
        };
        let d = &self.dataset;
        for (field, found, expected) in [
            ("dataset.cloud_capacity", d.cloud_capacity, CLOUD_CAPACITY),
            ("dataset.track_capacity", d.track_capacity, TRACK_CAPACITY),
            ("dataset.track_length", d.track_length, TRACK_LENGTH),
            (
                "dataset.pedestrian_capacity",
                d.pedestrian_capacity,
                PEDESTRIAN_CAPACITY,
            ),
        ] {
            if found != expected {
                return Err(invalid(
                    field.into(),
                    format!("is {found}, format version {FORMAT_VERSION} has {expected}"),
                ));
            }
        }
        if !(1..=4096).contains(&d.camera_size) {
            return Err(invalid(
                "dataset.camera_size".into(),
                format!("is {}, must be in 1..=4096", d.camera_size),
            ));
        }
        if !(d.dt.is_finite() && d.dt > 0.0) {
            return Err(invalid(
                "dataset.dt".into(),
                format!("is {}, must be > 0 s", d.dt),
            ));
        }
        for (i, e) in self.episodes.iter().enumerate() {
            if self.episodes[..i].iter().any(|f| f.id == e.id) {
                return Err(invalid(
                    format!("episodes[{i}].id"),
                    format!("episode {} is listed twice", e.id),
                ));
            }
            if e.teleoperated_steps > e.steps || e.interventions > e.steps {
                return Err(invalid(
                    format!("episodes[{i}]"),
                    "teleoperated_steps and interventions cannot exceed steps".into(),
                ));
            }
        }
        let mut row = 0u64;
        let mut per_episode_rows = 0u64;
        for (i, c) in self.chunks.iter().enumerate() {
            let field = |name: &str| format!("chunks[{i}].{name}");
            if c.index as usize != i {
                return Err(invalid(
                    field("index"),
                    format!("is {}, expected {i}", c.index),
                ));
            }
            if c.file != chunk_file_name(c.index) {
                return Err(invalid(
                    field("file"),
                    format!("is {:?}, expected {:?}", c.file, chunk_file_name(c.index)),
                ));
            }
            if c.first_row != row {
                return Err(invalid(
                    field("first_row"),
                    format!("is {}, expected {row}", c.first_row),
                ));
            }
            if c.steps == 0 {
                return Err(invalid(
                    field("steps"),
                    "a chunk has at least one row".into(),
                ));
            }
            if c.episodes.is_empty() || c.episodes.windows(2).any(|w| w[0] >= w[1]) {
                return Err(invalid(
                    field("episodes"),
                    "must be non-empty and strictly ascending".into(),
                ));
            }
            if let Some(id) = c.episodes.iter().find(|&&id| self.episode(id).is_none()) {
                return Err(invalid(
                    field("episodes"),
                    format!("episode {id} is not in `episodes`"),
                ));
            }
            row += c.steps;
        }
        for e in &self.episodes {
            per_episode_rows += e.steps;
        }
        if per_episode_rows != row {
            return Err(invalid(
                "episodes".into(),
                format!("their steps add up to {per_episode_rows}, the chunks hold {row}"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> DatasetHeader {
        DatasetHeader::new(
            "tiny",
            3,
            16,
            serde_json::json!({"a": {"b": 1, "c": [1, 2]}}),
        )
    }

    #[test]
    fn first_difference_names_the_nested_field() {
        let a = header();
        assert_eq!(a.first_difference(&a.clone()), None);
        let mut b = header();
        b.config = serde_json::json!({"a": {"b": 1, "c": [1, 3]}});
        assert_eq!(
            a.first_difference(&b),
            Some(("dataset.config.a.c[1]".into(), "2".into(), "3".into()))
        );
        let mut c = header();
        c.seed = 4;
        assert_eq!(
            a.first_difference(&c).unwrap().0,
            "dataset.seed".to_string()
        );
    }

    #[test]
    fn validate_checks_rows_and_names() {
        let mut m = Manifest::new(header());
        m.episodes.push(EpisodeEntry {
            id: 0,
            building: "procedural-1".into(),
            building_seed: 1,
            episode_seed: 2,
            steps: 10,
            teleoperated_steps: 0,
            interventions: 0,
            complete: true,
        });
        m.chunks.push(ChunkEntry {
            index: 0,
            file: chunk_file_name(0),
            first_row: 0,
            steps: 10,
            episodes: vec![0],
            bytes: 100,
            crc32: 7,
        });
        m.validate(Path::new("manifest.json")).unwrap();
        let mut bad = m.clone();
        bad.chunks[0].file = "chunk-0.safetensors".into();
        let e = bad.validate(Path::new("manifest.json")).unwrap_err();
        assert!(e.to_string().contains("chunks[0].file"), "{e}");
        let mut bad = m.clone();
        bad.episodes[0].steps = 9;
        assert!(bad.validate(Path::new("manifest.json")).is_err());
    }
}
