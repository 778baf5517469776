//! `selfi eval` as a library function: record the map, run the episode,
//! run the counterfactual crowd, score from the logs, write the run directory.
//!
//! Run directory layout (all files written atomically):
//! - `config.toml` — the resolved [`EvalConfig`];
//! - `trajectory.jsonl` — ground-truth log of the robot run
//!   (`docs/formats/trajectory-log.md`);
//! - `counterfactual.jsonl` — the same pedestrian seed without the robot;
//! - `laps.csv`, `summary.json` — the metrics (`docs/formats/run-report.md`);
//! - `map.svg` — top-down figure of the run.

use std::path::{Path, PathBuf};

use selfi_core::{Action, Robot};
use selfi_nav::{Controller, MapRecorderConfig, NavigationStackConfig, SamplingPlannerConfig};
use selfi_sim::scenario::{ObstacleSet, Scenario};
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;
use serde::{Deserialize, Serialize};

use crate::episode::{
    EpisodeConfig, EpisodeOutcome, EpisodeProgress, EpisodeStart, NoObserver, run_episode,
    start_episode,
};
use crate::figures::{TrajectoryFigureConfig, render_trajectory_svg};
use crate::harness_error::HarnessError;
use crate::logged_world::world_of_log;
use crate::trajectory_log::PedestrianRecord;
use crate::world_map::map_drawing;
use crate::{
    CounterfactualLog, LapMetrics, MetricsConfig, PedestrianFrame, RobotLog, RunSummary,
    ShortestPathConfig, StepRecord, TrajectoryHeader, TrajectoryWriter, atomic_write, lap_metrics,
    read_trajectory, shortest_lap_length, write_laps_csv, write_summary_json,
};

/// File names inside a run directory.
pub mod files {
    /// Resolved configuration.
    pub const CONFIG: &str = "config.toml";
    /// Robot trajectory log.
    pub const TRAJECTORY: &str = "trajectory.jsonl";
    /// Counterfactual pedestrian log.
    pub const COUNTERFACTUAL: &str = "counterfactual.jsonl";
    /// Per-lap metrics.
    pub const LAPS: &str = "laps.csv";
    /// Run summary.
    pub const SUMMARY: &str = "summary.json";
    /// Top-down figure.
    pub const MAP_SVG: &str = "map.svg";
}

/// Everything `selfi eval` needs, with documented defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Built-in scenario name or scenario file path (default: `env1`).
    pub scenario: String,
    /// Controller name (default: `sampling`, the paper's sampling planner `*`).
    pub controller: String,
    /// Episode seed (default: `0`).
    pub seed: u64,
    /// Also run the counterfactual crowd without the robot (default: `true`).
    pub counterfactual: bool,
    /// Laps, time limit, interventions, teleoperator.
    pub episode: EpisodeConfig,
    /// Simulator (default: CPU preset, `unseen` small obstacles).
    pub sim: SimConfig,
    /// Navigation stack.
    pub navigation: NavigationStackConfig,
    /// Topological-map recording.
    pub map_recorder: MapRecorderConfig,
    /// The sampling-based motion planner (controller `sampling`).
    pub sampling_planner: SamplingPlannerConfig,
    /// Metric thresholds.
    pub metrics: MetricsConfig,
    /// Shortest-path reference of SPL/STL.
    pub shortest_path: ShortestPathConfig,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            scenario: "env1".into(),
            controller: "sampling".into(),
            seed: 0,
            counterfactual: true,
            episode: EpisodeConfig::default(),
            sim: SimConfig {
                obstacle_set: ObstacleSet::Unseen,
                ..SimConfig::default()
            },
            navigation: NavigationStackConfig::default(),
            map_recorder: MapRecorderConfig::default(),
            sampling_planner: SamplingPlannerConfig::default(),
            metrics: MetricsConfig::default(),
            shortest_path: ShortestPathConfig::default(),
        }
    }
}

impl EvalConfig {
    /// Check every part; the error names the field.
    pub fn validate(&self) -> Result<(), HarnessError> {
        self.episode.validate()?;
        self.sim
            .validate()
            .map_err(|e| HarnessError::Config(format!("sim: {e}")))?;
        self.navigation
            .validate()
            .map_err(|e| HarnessError::Config(format!("navigation: {e}")))?;
        self.map_recorder
            .validate()
            .map_err(|e| HarnessError::Config(format!("map_recorder: {e}")))?;
        self.metrics
            .validate()
            .map_err(|e| HarnessError::Config(format!("metrics: {e}")))?;
        self.shortest_path
            .validate()
            .map_err(|e| HarnessError::Config(format!("shortest_path: {e}")))?;
        Ok(())
    }

    /// The resolved configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the configuration serialises to TOML")
    }
}

/// Progress of a whole evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EvalProgress {
    /// Recording the topological map.
    Mapping,
    /// Driving the episode.
    Episode(EpisodeProgress),
    /// Running the crowd without the robot (step, of steps).
    Counterfactual(u64, u64),
    /// Scoring and writing reports.
    Scoring,
}

/// A scored run.
#[derive(Debug, Clone)]
pub struct ScoredRun {
    /// Log header.
    pub header: TrajectoryHeader,
    /// Per-lap metrics.
    pub laps: Vec<LapMetrics>,
    /// Summary over laps.
    pub summary: RunSummary,
}

/// What `run_evaluation` produced.
#[derive(Debug, Clone)]
pub struct EvalReport {
    /// The episode.
    pub outcome: EpisodeOutcome,
    /// The scored run.
    pub scored: ScoredRun,
    /// Run directory.
    pub out_dir: PathBuf,
}

/// Run a full evaluation of `controller` in `scenario` into `out_dir`
/// (created if missing; the caller decides about existing content).
pub fn run_evaluation(
    config: &EvalConfig,
    scenario: &Scenario,
    controller: &mut dyn Controller,
    out_dir: &Path,
    progress: &mut dyn FnMut(EvalProgress),
) -> Result<EvalReport, HarnessError> {
    config.validate()?;
    std::fs::create_dir_all(out_dir).map_err(|source| HarnessError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;
    atomic_write(out_dir.join(files::CONFIG), config.to_toml().as_bytes())?;

    progress(EvalProgress::Mapping);
    let EpisodeStart {
        mut sim,
        first_observation,
        mut nav,
        header,
    } = start_episode(
        scenario,
        &config.sim,
        config.seed,
        &config.episode.teleop,
        config.map_recorder,
        config.navigation,
        controller.name().to_string(),
    )?;
    let mut writer =
        TrajectoryWriter::<StepRecord>::create(out_dir.join(files::TRAJECTORY), &header)?;
    let outcome = run_episode(
        &mut sim,
        first_observation,
        &mut nav,
        controller,
        &config.episode,
        &mut writer,
        &mut NoObserver,
        &mut |p| progress(EvalProgress::Episode(p)),
    )?;
    writer.finish()?;

    if config.counterfactual {
        run_counterfactual(scenario, config, &header, outcome.steps, out_dir, progress)?;
    }
    progress(EvalProgress::Scoring);
    let scored = score_run(out_dir, &config.metrics, &config.shortest_path)?;
    write_run_reports(out_dir, &scored)?;
    Ok(EvalReport {
        outcome,
        scored,
        out_dir: out_dir.to_path_buf(),
    })
}

/// Step the same crowd seed without the robot for `steps` control steps and
/// log the pedestrians.
fn run_counterfactual(
    scenario: &Scenario,
    config: &EvalConfig,
    header: &TrajectoryHeader,
    steps: u64,
    out_dir: &Path,
    progress: &mut dyn FnMut(EvalProgress),
) -> Result<(), HarnessError> {
    let mut cf_config = config.sim.clone();
    cf_config.robot_present = false;
    cf_config.render = false;
    let mut sim = Simulator::new(scenario.clone(), cf_config)?;
    sim.reset(config.seed)?;
    let mut writer = TrajectoryWriter::<PedestrianFrame>::create(
        out_dir.join(files::COUNTERFACTUAL),
        &header.counterfactual(),
    )?;
    for step in 0..steps {
        sim.step(Action::STOP)?;
        let gt = sim.truth();
        writer.write(&PedestrianFrame {
            step,
            time: gt.time,
            pedestrians: gt.pedestrians.iter().map(PedestrianRecord::from).collect(),
        })?;
        if step % 64 == 0 {
            progress(EvalProgress::Counterfactual(step, steps));
        }
    }
    writer.finish()?;
    Ok(())
}

/// Recompute the metrics of a run directory from its logs alone: the world
/// is the header's scenario text with its placed small objects
/// ([`world_of_log`]; a version-1 log's from the obstacle set and seed).
pub fn score_run(
    run_dir: &Path,
    metrics: &MetricsConfig,
    shortest: &ShortestPathConfig,
) -> Result<ScoredRun, HarnessError> {
    let log: RobotLog = read_trajectory(run_dir.join(files::TRAJECTORY))?;
    let cf_path = run_dir.join(files::COUNTERFACTUAL);
    let cf: Option<CounterfactualLog> = if cf_path.exists() {
        Some(read_trajectory(&cf_path)?)
    } else {
        None
    };
    let header = log.header.clone();
    let (_, world) = world_of_log(&header, files::TRAJECTORY)?;
    let l = shortest_lap_length(&world, &header.route, shortest)?;
    let laps = lap_metrics(&log, &world, l, cf.as_ref(), metrics)?;
    let summary = RunSummary::new(&header, &laps);
    Ok(ScoredRun {
        header,
        laps,
        summary,
    })
}

/// Write `laps.csv`, `summary.json` and `map.svg` of a scored run.
pub fn write_run_reports(run_dir: &Path, scored: &ScoredRun) -> Result<(), HarnessError> {
    write_laps_csv(run_dir.join(files::LAPS), &scored.laps)?;
    write_summary_json(run_dir.join(files::SUMMARY), &scored.summary)?;
    let log: RobotLog = read_trajectory(run_dir.join(files::TRAJECTORY))?;
    let (scenario, world) = world_of_log(&scored.header, files::TRAJECTORY)?;
    let drawing = map_drawing(&scenario, &world);
    let fig = TrajectoryFigureConfig {
        title: Some(format!(
            "{} — {} — seed {} — {} obstacles",
            scored.header.scenario,
            scored.header.controller,
            scored.header.seed,
            scored.header.obstacle_set
        )),
        ..TrajectoryFigureConfig::default()
    };
    render_trajectory_svg(
        run_dir.join(files::MAP_SVG),
        &drawing,
        &log.header,
        &log.records,
        &fig,
    )?;
    Ok(())
}
