//! Configuration of a data collection, with the `tiny`, `default` and
//! `large` presets (SPEC S7.1).
//!
//! | preset | `H` | steps | robot time | chunk | size | use |
//! |---|---|---|---|---|---|---|
//! | `tiny` | 16 | 300 | 100 s | 64 | 2.1 MB | tests |
//! | `default` | 64 | 30 000 | 2.8 h | 1024 | 0.9 GB | the demo (about 10 s on 2 cores) |
//! | `large` | 64 | 540 000 | 50 h | 1024 | 16 GB | real runs |
//!
//! Every episode drives laps of a fresh procedurally generated building
//! (never `env1`–`env3`) with the `train` small-object set.

use selfi_eval::EpisodeConfig;
use selfi_nav::{
    BumperMemoryConfig, MapRecorderConfig, NavigationStackConfig, OnlineRewardConfig,
    SamplingPlannerConfig,
};
use selfi_sim::procedural::{Interval, ProceduralConfig};
use selfi_sim::scenario::ObstacleSet;
use selfi_sim::sim_config::SimConfig;
use serde::{Deserialize, Serialize};

use crate::dataset_error::DatasetError;
use crate::dataset_format::{CLOUD_CAPACITY, row_bytes};
use crate::exploration::ExplorationConfig;

/// Named size of a collection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollectPreset {
    /// A few hundred steps at `H = 16`, for tests.
    Tiny,
    /// About 3 hours of robot time at `H = 64`, produced in minutes.
    Default,
    /// Tens of hours of robot time at `H = 64`.
    Large,
}

impl CollectPreset {
    /// Name as on the command line and in the manifest.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Tiny => "tiny",
            Self::Default => "default",
            Self::Large => "large",
        }
    }
}

impl std::str::FromStr for CollectPreset {
    type Err = DatasetError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "tiny" => Ok(Self::Tiny),
            "default" => Ok(Self::Default),
            "large" => Ok(Self::Large),
            other => Err(DatasetError::config(
                "preset",
                format!("unknown preset `{other}` (expected tiny, default or large)"),
            )),
        }
    }
}

impl std::fmt::Display for CollectPreset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Most rows a collection may target: `10_000_000`, 926 h of robot time
/// (18 times the `large` preset; about 250 GB at `H = 64`).
pub const MAX_TARGET_STEPS: u64 = 10_000_000;

/// Most bytes of one chunk, which the writer buffers in memory before
/// writing it: 1 GiB (`chunk_steps` times the row size of the camera size).
pub const MAX_CHUNK_BYTES: usize = 1 << 30;

/// Everything a collection needs; see the module docs for the presets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CollectConfig {
    /// Preset the values come from (recorded in the manifest; default: `default`).
    pub preset: CollectPreset,
    /// Seed of everything: buildings, pedestrians, sensor noise, exploration
    /// (default: `0`).
    pub seed: u64,
    /// Rows to collect in total (default: `30_000`, 2.8 h of robot time), at
    /// most [`MAX_TARGET_STEPS`]. The last episode is cut by its time limit
    /// so the dataset has exactly this many rows.
    pub target_steps: u64,
    /// Rows per chunk file; at most this many are lost in a crash, and they
    /// are held in memory until written (default: `1024`, about 30 MB at
    /// `H = 64`); `1..=65_536` and at most [`MAX_CHUNK_BYTES`] per chunk.
    pub chunk_steps: usize,
    /// Simulator (default: CPU preset `H = 64`, `train` small objects).
    pub sim: SimConfig,
    /// Procedural buildings (default: the generator's defaults with at least
    /// 4 pedestrian streams, so that the robot meets people).
    pub building: ProceduralConfig,
    /// Laps, time limit, interventions and teleoperator of one episode
    /// (default: 2 laps, at most 900 s, teleoperator clearance 0.5 m).
    pub episode: EpisodeConfig,
    /// Buildings tried for an episode before giving up, when a map cannot be
    /// recorded (default: `4`).
    pub building_attempts: u32,
    /// Navigation stack (localization, goal, point cloud, tracks).
    pub navigation: NavigationStackConfig,
    /// Topological-map recording.
    pub map_recorder: MapRecorderConfig,
    /// The sampling planner under the exploration (default: the paper's,
    /// with the ground-truth goal `*`: the driver only has to produce data;
    /// without the evaluation baseline's bumper memory, as the shipped
    /// dataset was made).
    pub planner: SamplingPlannerConfig,
    /// Exploration perturbations.
    pub exploration: ExplorationConfig,
    /// Online reward constants.
    pub reward: OnlineRewardConfig,
}

impl Default for CollectConfig {
    fn default() -> Self {
        Self::preset(CollectPreset::Default)
    }
}

impl CollectConfig {
    /// The values of `preset` with seed `0`.
    pub fn preset(preset: CollectPreset) -> Self {
        // Teleoperator planning clearance 0.5 m (harness default 0.4 m): in
        // the generated buildings' tight spots the scripted teleoperator
        // otherwise grinds along obstacles during recoveries.
        let mut episode = EpisodeConfig {
            laps: 2,
            max_time: 900.0,
            teleop_clearance: 0.5,
            ..EpisodeConfig::default()
        };
        let mut building = ProceduralConfig {
            pedestrians: Interval::new(4, 20),
            ..ProceduralConfig::default()
        };
        let (sim, target_steps, chunk_steps) = match preset {
            CollectPreset::Tiny => {
                episode.laps = 1;
                episode.max_time = 40.0;
                building = ProceduralConfig {
                    columns: Interval::new(2, 2),
                    rows: Interval::new(2, 2),
                    room_size: Interval::new(6.0, 8.0),
                    lap_length: Interval::new(24.0, 40.0),
                    pedestrians: Interval::new(3, 6),
                    ..ProceduralConfig::default()
                };
                (SimConfig::tiny(), 300, 64)
            }
            CollectPreset::Default => (SimConfig::cpu(), 30_000, 1024),
            CollectPreset::Large => (SimConfig::cpu(), 540_000, 1024),
        };
        Self {
            preset,
            seed: 0,
            target_steps,
            chunk_steps,
            sim: sim.with_obstacle_set(ObstacleSet::Train),
            building,
            episode,
            building_attempts: 4,
            navigation: NavigationStackConfig::default(),
            map_recorder: MapRecorderConfig::default(),
            // Without the bumper memory (the planner as the paper describes
            // it): the driver that made the shipped dataset, so `collect`
            // still writes it byte for byte.
            planner: SamplingPlannerConfig {
                bumper_memory: BumperMemoryConfig {
                    enabled: false,
                    ..BumperMemoryConfig::default()
                },
                ..SamplingPlannerConfig::default()
            },
            exploration: ExplorationConfig::default(),
            reward: OnlineRewardConfig::default(),
        }
    }

    /// The same configuration with seed `seed`.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Camera size `H` of the collected frames (px).
    pub fn camera_size(&self) -> usize {
        self.sim.camera.size
    }

    /// Check every part; the error names the field.
    pub fn validate(&self) -> Result<(), DatasetError> {
        let field = |f: &str| format!("CollectConfig.{f}");
        if !(1..=MAX_TARGET_STEPS).contains(&self.target_steps) {
            return Err(DatasetError::config(
                field("target_steps"),
                format!(
                    "is {}, must be in 1..={MAX_TARGET_STEPS}",
                    self.target_steps
                ),
            ));
        }
        if !(1..=65_536).contains(&self.chunk_steps) {
            return Err(DatasetError::config(
                field("chunk_steps"),
                format!("is {}, must be in 1..=65536", self.chunk_steps),
            ));
        }
        let chunk_bytes = self.chunk_steps * row_bytes(self.camera_size());
        if chunk_bytes > MAX_CHUNK_BYTES {
            return Err(DatasetError::config(
                field("chunk_steps"),
                format!(
                    "is {}: a chunk of that many rows at H = {} holds {} MiB in memory, at most {} MiB are allowed",
                    self.chunk_steps,
                    self.camera_size(),
                    chunk_bytes >> 20,
                    MAX_CHUNK_BYTES >> 20
                ),
            ));
        }
        if self.building_attempts == 0 {
            return Err(DatasetError::config(
                field("building_attempts"),
                "must be at least 1",
            ));
        }
        self.sim
            .validate()
            .map_err(|e| DatasetError::config(field("sim"), e.to_string()))?;
        if self.sim.obstacle_set == ObstacleSet::Unseen {
            return Err(DatasetError::config(
                field("sim.obstacle_set"),
                "`unseen` is held out for evaluation; collect with `train` (or `none`)",
            ));
        }
        if !self.sim.render {
            return Err(DatasetError::config(
                field("sim.render"),
                "must be true: the dataset stores camera frames",
            ));
        }
        self.building
            .validate()
            .map_err(|e| DatasetError::config(field("building"), e.to_string()))?;
        self.episode
            .validate()
            .map_err(|e| DatasetError::config(field("episode"), e.to_string()))?;
        self.navigation
            .validate()
            .map_err(|e| DatasetError::config(field("navigation"), e.to_string()))?;
        if self.navigation.point_cloud.max_points > CLOUD_CAPACITY {
            return Err(DatasetError::config(
                field("navigation.point_cloud.max_points"),
                format!(
                    "is {}, the format stores at most {CLOUD_CAPACITY} points",
                    self.navigation.point_cloud.max_points
                ),
            ));
        }
        self.map_recorder
            .validate()
            .map_err(|e| DatasetError::config(field("map_recorder"), e.to_string()))?;
        self.planner
            .validate()
            .map_err(|e| DatasetError::config(field("planner"), e.to_string()))?;
        self.exploration.validate()?;
        self.reward
            .validate()
            .map_err(|e| DatasetError::config(field("reward"), e.to_string()))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_sized() {
        for p in [
            CollectPreset::Tiny,
            CollectPreset::Default,
            CollectPreset::Large,
        ] {
            let c = CollectConfig::preset(p);
            c.validate().unwrap_or_else(|e| panic!("{p}: {e}"));
            assert_eq!(c.preset, p);
            assert_eq!(c.sim.obstacle_set, ObstacleSet::Train);
        }
        assert_eq!(CollectConfig::preset(CollectPreset::Tiny).camera_size(), 16);
        assert_eq!(CollectConfig::default().camera_size(), 64);
        // Large: tens of hours of robot time.
        let hours = CollectConfig::preset(CollectPreset::Large).target_steps as f32
            * selfi_core::constants::CONTROL_DT
            / 3600.0;
        assert!((20.0..=100.0).contains(&hours), "{hours} h");
    }

    #[test]
    fn preset_names_parse() {
        assert_eq!(
            "tiny".parse::<CollectPreset>().unwrap(),
            CollectPreset::Tiny
        );
        let e = "huge".parse::<CollectPreset>().unwrap_err();
        assert!(e.to_string().contains("huge"), "{e}");
    }

    #[test]
    fn unseen_obstacles_and_zero_chunks_are_refused() {
        let mut c = CollectConfig::preset(CollectPreset::Tiny);
        c.sim.obstacle_set = ObstacleSet::Unseen;
        let e = c.validate().unwrap_err();
        assert!(e.to_string().contains("sim.obstacle_set"), "{e}");
        let mut c = CollectConfig::preset(CollectPreset::Tiny);
        c.chunk_steps = 0;
        let e = c.validate().unwrap_err();
        assert!(e.to_string().contains("chunk_steps"), "{e}");
    }

    #[test]
    fn sizes_beyond_their_bounds_are_refused_naming_field_and_bound() {
        let mut c = CollectConfig::preset(CollectPreset::Default);
        c.target_steps = 1_000_000_000;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("CollectConfig.target_steps"), "{e}");
        assert!(e.contains("10000000"), "{e}");
        c.target_steps = MAX_TARGET_STEPS;
        c.validate().expect("at the bound");

        // 65,536 rows of 64 px frames are 1.6 GB of memory.
        let mut c = CollectConfig::preset(CollectPreset::Default);
        c.chunk_steps = 65_536;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("CollectConfig.chunk_steps"), "{e}");
        assert!(e.contains("1024 MiB"), "{e}");
        c.chunk_steps = 16_384;
        c.validate().expect("400 MB chunks");

        let mut c = CollectConfig::preset(CollectPreset::Default);
        c.episode.laps = 1_000_000;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("episode.laps"), "{e}");
    }

    #[test]
    fn config_round_trips_through_json() {
        let c = CollectConfig::preset(CollectPreset::Default).with_seed(9);
        let json = serde_json::to_value(&c).unwrap();
        let back: CollectConfig = serde_json::from_value(json).unwrap();
        assert_eq!(back, c);
    }
}
