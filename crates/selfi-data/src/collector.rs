//! Collecting HuRoN-sim (SPEC S7.1): episodes of the exploring sampling
//! planner in procedurally generated buildings, through the evaluation
//! harness (topological map, interventions, scripted teleoperator), recorded
//! row by row into a dataset directory.
//!
//! Per episode `e`: generate building `e` ([`selfi_sim::procedural`]), record
//! its topological map ([`selfi_eval::map_recording::record_map`]), reset the
//! simulator with the episode seed, and run the episode
//! ([`selfi_eval::run_episode_with_log`]) with the
//! [`ExplorationController`] and a [`StepRecorder`]. A building whose map
//! cannot be recorded is replaced by the next attempt's.
//!
//! **Determinism.** Every seed derives from `(CollectConfig::seed, episode,
//! purpose, attempt)`, so each episode depends on nothing but the config and
//! its index, and the same config gives byte-identical chunks and manifest.
//!
//! **Resuming.** Re-running on a dataset directory made with the same config
//! (`target_steps` may differ: a larger target grows the dataset) continues
//! where it stopped: an episode cut by a crash is replayed from its
//! start (it is deterministic), its stored rows are skipped, and recording
//! continues with its next row, so the finished dataset has the same bytes
//! as one collected without interruption. Stopping (a crash, Ctrl-C, or the
//! progress callback returning `Break`) loses at most the chunk in progress.

use std::ops::ControlFlow;
use std::path::Path;
use std::time::{Duration, Instant};

use selfi_core::Robot;
use selfi_core::constants::CONTROL_DT;
use selfi_eval::map_recording::record_map;
use selfi_eval::run_episode_with_log;
use selfi_nav::{NavigationStack, OnlineReward, PointCloudEstimator, TopologicalMap};
use selfi_sim::procedural::try_generate_building;
use selfi_sim::scenario::Scenario;
use selfi_sim::simulator::Simulator;

use crate::collect_config::CollectConfig;
use crate::dataset_error::DatasetError;
use crate::dataset_format::MANIFEST_FILE;
use crate::dataset_summary::DatasetSummary;
use crate::dataset_writer::{DatasetWriter, EpisodeInfo};
use crate::exploration::ExplorationController;
use crate::manifest::DatasetHeader;
use crate::step_recorder::StepRecorder;

/// Seed purposes (see [`derive_seed`]).
const BUILDING_SEED: u64 = 1;
const EPISODE_SEED: u64 = 2;
const EXPLORATION_SEED: u64 = 3;

/// What the collector is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CollectPhase {
    /// Generating a building and recording its topological map.
    Mapping,
    /// Driving and recording.
    Driving,
}

/// Progress of a collection, reported after every recorded row and before
/// every building.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollectProgress<'a> {
    /// What is happening.
    pub phase: CollectPhase,
    /// Current episode id.
    pub episode: u32,
    /// Current building name (empty while mapping).
    pub building: &'a str,
    /// Rows in the dataset, stored or buffered.
    pub steps: u64,
    /// Rows the dataset will have.
    pub target_steps: u64,
    /// Rows recorded by this run.
    pub new_steps: u64,
    /// Rows recorded by this run per wall-clock second (mapping included).
    pub steps_per_second: f64,
}

/// What a collection did.
#[derive(Debug, Clone, PartialEq)]
pub struct CollectReport {
    /// Totals of the dataset on disk.
    pub summary: DatasetSummary,
    /// Rows the dataset had before this run.
    pub resumed_from: u64,
    /// Rows recorded by this run (buffered rows dropped by a stop included).
    pub new_steps: u64,
    /// Buildings generated but unusable (their map could not be recorded).
    pub buildings_skipped: u32,
    /// Whether the progress callback stopped the run.
    pub stopped: bool,
    /// Wall-clock time of this run.
    pub wall_time: Duration,
}

/// `splitmix64`'s finaliser: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A seed for `purpose` of episode `episode` (attempt `attempt`) of a
/// collection with seed `seed`.
pub fn derive_seed(seed: u64, purpose: u64, episode: u32, attempt: u32) -> u64 {
    let mut h = mix(seed);
    for part in [purpose, u64::from(episode), u64::from(attempt)] {
        h = mix(h ^ part);
    }
    h
}

/// The dataset header of `config`: its identity is the whole configuration
/// except `target_steps`, so that a dataset can be grown by collecting again
/// with a larger target (the new rows continue with the next episode).
pub fn dataset_header(config: &CollectConfig) -> DatasetHeader {
    // Through JSON text, so that f32 values read `0.55` and not `0.550000011920929`.
    let text = serde_json::to_string(config).expect("the collect config serialises to JSON");
    let mut config_json: serde_json::Value =
        serde_json::from_str(&text).expect("serde_json reads its own output");
    if let Some(fields) = config_json.as_object_mut() {
        fields.remove("target_steps");
    }
    DatasetHeader::new(
        config.preset.as_str(),
        config.seed,
        config.camera_size(),
        config_json,
    )
}

/// A building ready to drive: simulator reset, map recorded, stack reset.
struct PreparedEpisode {
    scenario: Scenario,
    building_seed: u64,
    sim: Simulator,
    first: selfi_core::Observation,
    nav: NavigationStack,
}

/// Generate the building of episode `episode` and record its map, trying
/// the next attempt's building when one is unusable.
fn prepare_episode(
    config: &CollectConfig,
    episode: u32,
    episode_seed: u64,
    skipped: &mut u32,
) -> Result<PreparedEpisode, DatasetError> {
    let mut last_error = String::new();
    for attempt in 0..config.building_attempts {
        let building_seed = derive_seed(config.seed, BUILDING_SEED, episode, attempt);
        let scenario = try_generate_building(&config.building, building_seed)
            .map_err(|e| DatasetError::config("CollectConfig.building", e.to_string()))?;
        let prepared = (|| -> Result<PreparedEpisode, DatasetError> {
            let map: TopologicalMap = record_map(
                &scenario,
                &config.sim,
                episode_seed,
                &config.episode.teleop,
                config.map_recorder,
            )?;
            let mut sim = Simulator::new(scenario.clone(), config.sim.clone())?;
            let first = sim.reset(episode_seed)?;
            let mut nav = NavigationStack::new(map, config.navigation)?;
            nav.reset();
            Ok(PreparedEpisode {
                scenario: scenario.clone(),
                building_seed,
                sim,
                first,
                nav,
            })
        })();
        match prepared {
            Ok(p) => return Ok(p),
            Err(e) => {
                *skipped += 1;
                last_error = format!("{} (seed {building_seed}): {e}", scenario.name);
            }
        }
    }
    Err(DatasetError::NoBuilding {
        episode,
        attempts: config.building_attempts,
        last_error,
    })
}

/// Where a (re-)opened dataset continues: the episode to run next and the
/// rows stored before it.
fn resume_point(writer: &DatasetWriter) -> Result<(u32, u64), DatasetError> {
    let m = writer.manifest();
    let total = m.steps();
    match m.episodes.iter().position(|e| !e.complete) {
        Some(i) if i + 1 == m.episodes.len() => {
            let e = &m.episodes[i];
            Ok((e.id, total - e.steps))
        }
        Some(i) => Err(DatasetError::ManifestInvalid {
            path: writer.dir().join(MANIFEST_FILE),
            field: format!("episodes[{i}].complete"),
            reason: "only the last episode of a collection can be incomplete".into(),
        }),
        None => Ok((m.episodes.last().map_or(0, |e| e.id + 1), total)),
    }
}

/// Collect (or continue collecting) `config` into `dir`; see the module
/// docs. `progress` is called before every building and after every row;
/// returning `Break` stops at the end of the current episode, dropping the
/// rows not yet in a complete chunk (as a crash would).
pub fn collect(
    config: &CollectConfig,
    dir: &Path,
    progress: &mut dyn FnMut(&CollectProgress<'_>) -> ControlFlow<()>,
) -> Result<CollectReport, DatasetError> {
    config.validate()?;
    let started = Instant::now();
    let mut writer = DatasetWriter::open(dir, dataset_header(config), config.chunk_steps)?;
    let resumed_from = writer.persisted_rows();
    let (mut episode, mut rows_before) = resume_point(&writer)?;
    let reward = OnlineReward::new(config.reward)?;
    let cloud = PointCloudEstimator::new(config.navigation.point_cloud)?;
    let mut new_steps = 0u64;
    let mut skipped = 0u32;
    let mut stop = false;
    let rate = |n: u64| n as f64 / started.elapsed().as_secs_f64().max(1e-9);

    while rows_before < config.target_steps && !stop {
        let flow = progress(&CollectProgress {
            phase: CollectPhase::Mapping,
            episode,
            building: "",
            steps: writer.rows(),
            target_steps: config.target_steps,
            new_steps,
            steps_per_second: rate(new_steps),
        });
        if flow.is_break() {
            stop = true;
            break;
        }
        let episode_seed = derive_seed(config.seed, EPISODE_SEED, episode, 0);
        let mut prepared = prepare_episode(config, episode, episode_seed, &mut skipped)?;
        // The last episode ends exactly at the target (its time limit).
        let remaining = config.target_steps - rows_before;
        let mut episode_config = config.episode;
        episode_config.max_time = episode_config.max_time.min(remaining as f32 * CONTROL_DT);
        let mut controller = ExplorationController::new(
            config.planner.clone(),
            config.exploration,
            derive_seed(config.seed, EXPLORATION_SEED, episode, 0),
        )?;
        let building = prepared.scenario.name.clone();
        let skip = writer.begin_episode(EpisodeInfo {
            id: episode,
            building: building.clone(),
            building_seed: prepared.building_seed,
            episode_seed,
        })?;
        let mut on_row = |steps: u64| {
            new_steps += 1;
            let flow = progress(&CollectProgress {
                phase: CollectPhase::Driving,
                episode,
                building: &building,
                steps,
                target_steps: config.target_steps,
                new_steps,
                steps_per_second: rate(new_steps),
            });
            stop |= flow.is_break();
        };
        let mut recorder = StepRecorder::new(
            &mut writer,
            episode,
            u64::from(skip),
            reward,
            cloud,
            &mut on_row,
        );
        let outcome = run_episode_with_log(
            &mut prepared.sim,
            prepared.first,
            &mut prepared.nav,
            &mut controller,
            &episode_config,
            None,
            &mut recorder,
            &mut |_| {},
        )?;
        recorder.finish()?;
        writer.end_episode(episode);
        rows_before += outcome.steps;
        episode += 1;
    }

    let manifest = if stop {
        // As a crash: the buffered rows are dropped.
        writer.manifest().clone()
    } else {
        writer.finish()?
    };
    Ok(CollectReport {
        summary: DatasetSummary::from_manifest(&manifest),
        resumed_from,
        new_steps,
        buildings_skipped: skipped,
        stopped: stop,
        wall_time: started.elapsed(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_seeds_differ_by_every_part() {
        let base = derive_seed(7, BUILDING_SEED, 3, 0);
        assert_eq!(base, derive_seed(7, BUILDING_SEED, 3, 0));
        for other in [
            derive_seed(8, BUILDING_SEED, 3, 0),
            derive_seed(7, EPISODE_SEED, 3, 0),
            derive_seed(7, BUILDING_SEED, 4, 0),
            derive_seed(7, BUILDING_SEED, 3, 1),
        ] {
            assert_ne!(base, other);
        }
    }
}
