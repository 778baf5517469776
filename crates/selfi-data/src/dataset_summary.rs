//! What a dataset holds, in numbers a user asks for first.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use crate::manifest::Manifest;

/// Totals of a dataset, from its manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetSummary {
    /// Complete chunks.
    pub chunks: usize,
    /// Rows (control steps).
    pub steps: u64,
    /// Robot time, `steps * dt` (h).
    pub robot_hours: f64,
    /// Episodes with at least one row.
    pub episodes: usize,
    /// Of those, episodes whose every row is stored.
    pub complete_episodes: usize,
    /// Distinct buildings.
    pub buildings: usize,
    /// Interventions triggered.
    pub interventions: u64,
    /// Rows driven by the teleoperator.
    pub teleoperated_steps: u64,
    /// Size of the chunk files (bytes).
    pub bytes: u64,
    /// Camera size `H` (px).
    pub camera_size: usize,
}

impl DatasetSummary {
    /// The totals of `manifest`.
    pub fn from_manifest(manifest: &Manifest) -> Self {
        let steps = manifest.steps();
        let buildings: BTreeSet<(&str, u64)> = manifest
            .episodes
            .iter()
            .map(|e| (e.building.as_str(), e.building_seed))
            .collect();
        Self {
            chunks: manifest.chunks.len(),
            steps,
            robot_hours: steps as f64 * f64::from(manifest.dataset.dt) / 3600.0,
            episodes: manifest.episodes.len(),
            complete_episodes: manifest.episodes.iter().filter(|e| e.complete).count(),
            buildings: buildings.len(),
            interventions: manifest.episodes.iter().map(|e| e.interventions).sum(),
            teleoperated_steps: manifest.episodes.iter().map(|e| e.teleoperated_steps).sum(),
            bytes: manifest.chunks.iter().map(|c| c.bytes).sum(),
            camera_size: manifest.dataset.camera_size,
        }
    }
}

impl std::fmt::Display for DatasetSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} steps ({:.2} h of robot time) in {} chunks ({:.1} MB, H = {}); {} episodes ({} complete) in {} buildings; {} interventions, {} teleoperated steps",
            self.steps,
            self.robot_hours,
            self.chunks,
            self.bytes as f64 / 1e6,
            self.camera_size,
            self.episodes,
            self.complete_episodes,
            self.buildings,
            self.interventions,
            self.teleoperated_steps
        )
    }
}
