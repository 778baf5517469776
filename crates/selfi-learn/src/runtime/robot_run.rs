//! The robot role alone (SPEC S12): one robot's online episode over any
//! [`RobotLink`], for a robot process whose learner runs elsewhere
//! (`selfi robot`). It is the robot half of
//! [`crate::runtime::online_run`]: the same episode setup, episode loop,
//! robot role and trajectory log, so that a lock-step run over a network
//! drives exactly as the in-process one of the same seed.
//!
//! Run directory: `config.toml`, `trajectory.jsonl`, `laps.csv`,
//! `summary.json`, `map.svg` and `robot.json` (counters, weight swaps,
//! link counters). No checkpoint: a robot that stops is started again.

use std::cell::RefCell;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};

use selfi_eval::evaluation::write_run_reports;
use selfi_eval::{
    EpisodeOutcome, EpisodeStart, HarnessError, ScoredRun, StepRecord, TrajectoryWriter,
    atomic_write, run_episode, score_run, start_episode,
};
use selfi_sim::scenario::Scenario;
use serde::Serialize;

use crate::backend::cpu_device;
use crate::checkpoint::Checkpoint;
use crate::policy::{Policy, PolicyConfig};
use crate::runtime::link::{LinkStats, RobotLink};
use crate::runtime::online_config::OnlineConfig;
use crate::runtime::online_run::files;
use crate::runtime::robot_role::{
    EpisodeAborted, RobotController, RobotObserver, RobotRole, RobotStats, VersionSwap, WeightSync,
};
use crate::runtime::runtime_error::RuntimeError;

/// The robot's report in its run directory.
pub const ROBOT_REPORT: &str = "robot.json";

/// Where a robot reads and writes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RobotPaths {
    /// Policy checkpoint to start from (frozen encoder + initial actor).
    pub init: PathBuf,
    /// Run directory (created; must be new or empty).
    pub out: PathBuf,
}

/// What the robot is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RobotProgress {
    /// Recording the topological map.
    Mapping,
    /// Driving.
    Driving {
        /// Control steps done.
        step: u64,
        /// Completed laps.
        laps: usize,
        /// Laps to drive.
        of_laps: usize,
        /// Fraction of the current lap.
        lap_fraction: f32,
        /// Interventions so far.
        interventions: usize,
        /// Version of the actor it drives with.
        actor_version: u64,
        /// Updates the learner reported.
        updates: u64,
    },
    /// Scoring the laps.
    Scoring,
}

/// What a robot run did.
#[derive(Debug, Clone)]
pub struct RobotReport {
    /// Run directory.
    pub out_dir: PathBuf,
    /// The episode.
    pub outcome: EpisodeOutcome,
    /// The scored laps.
    pub laps: ScoredRun,
    /// Robot counters.
    pub stats: RobotStats,
    /// Every change of the actor.
    pub swaps: Vec<VersionSwap>,
    /// The link's counters.
    pub link: LinkStats,
}

#[derive(Serialize)]
struct RobotJson<'a> {
    robot_id: u32,
    steps: u64,
    laps: usize,
    interventions: Vec<u32>,
    robot: &'a RobotStats,
    swaps: &'a [VersionSwap],
    link: &'a LinkStats,
}

/// Checks and loads `--init` and the scenario; nothing is written.
///
/// # Errors
///
/// [`RuntimeError::Config`] or [`RuntimeError::Input`] naming the problem.
pub fn load_robot_policy(
    config: &OnlineConfig,
    init: &Path,
) -> Result<(Scenario, Policy, PolicyConfig), RuntimeError> {
    config.validate()?;
    let input = |reason: String| RuntimeError::Input {
        what: "--init",
        path: init.to_path_buf(),
        reason,
    };
    if !init.is_file() {
        return Err(input("no such checkpoint file".into()));
    }
    let scenario = Scenario::resolve(&config.scenario).map_err(HarnessError::from)?;
    let checkpoint = Checkpoint::read(init).map_err(|e| input(e.to_string()))?;
    let (policy, policy_config) =
        Policy::from_checkpoint(&checkpoint, &cpu_device()).map_err(|e| input(e.to_string()))?;
    let h = policy_config.input_size();
    if h != config.sim.camera.size {
        return Err(input(format!(
            "the policy takes {h}x{h} frames but the camera renders {c}x{c} (use the camera preset `{p}`)",
            c = config.sim.camera.size,
            p = policy_config.preset_name(),
        )));
    }
    Ok((scenario, policy, policy_config))
}

/// Refuses a run directory that exists and is not empty.
///
/// # Errors
///
/// [`RuntimeError::OutDirInUse`].
pub fn refuse_used_dir(out: &Path) -> Result<(), RuntimeError> {
    match std::fs::read_dir(out) {
        Ok(mut entries) => match entries.next() {
            Some(_) => Err(RuntimeError::OutDirInUse(format!(
                "run directory {} exists and is not empty: choose another --out",
                out.display()
            ))),
            None => Ok(()),
        },
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(RuntimeError::io(out, e)),
    }
}

/// Drives one robot's training episode over `link` (already connected):
/// `config.robot.robot_id` names it, `config.seed` seeds its episode and
/// exploration, `sync` says whether it waits for the learner's schedule
/// ([`WeightSync::Scheduled`], lock step) or uses whatever weights arrive
/// ([`WeightSync::Newest`]). `progress` also sees the link, for its counters.
///
/// # Errors
///
/// Any [`RuntimeError`]: bad input (nothing written), a link that failed
/// (in lock step, a learner that went away), the harness.
pub fn run_robot<L: RobotLink>(
    config: &OnlineConfig,
    paths: &RobotPaths,
    loaded: (Scenario, Policy, PolicyConfig),
    link: L,
    sync: WeightSync,
    progress: &mut dyn FnMut(RobotProgress, &L),
) -> Result<RobotReport, RuntimeError> {
    let out = paths.out.as_path();
    refuse_used_dir(out)?;
    let (scenario, policy, policy_config) = loaded;
    let role = RobotRole::new(
        policy,
        policy_config,
        config.robot,
        sync,
        config.seed,
        link,
        &cpu_device(),
    )?;
    std::fs::create_dir_all(out).map_err(|e| RuntimeError::io(out, e))?;
    atomic_write(out.join(files::CONFIG), config.to_toml().as_bytes())
        .map_err(HarnessError::from)?;

    progress(RobotProgress::Mapping, role.link());
    let EpisodeStart {
        mut sim,
        first_observation,
        mut nav,
        header,
    } = start_episode(
        &scenario,
        &config.sim,
        config.seed,
        &config.episode.teleop,
        config.map_recorder,
        config.navigation,
        format!("{} (training)", config.method.name()),
    )?;
    let header = header.with_label("phase", "training");
    let mut writer = TrajectoryWriter::<StepRecord>::create(out.join(files::TRAJECTORY), &header)
        .map_err(HarnessError::from)?;
    let of_laps = config.episode.laps;
    let role = RefCell::new(role);
    let episode = std::panic::catch_unwind(AssertUnwindSafe(|| {
        let mut controller = RobotController::new(&role, config.method.name());
        let mut observer = RobotObserver::new(&role);
        run_episode(
            &mut sim,
            first_observation,
            &mut nav,
            &mut controller,
            &config.episode,
            &mut writer,
            &mut observer,
            &mut |p| {
                let r = role.borrow();
                progress(
                    RobotProgress::Driving {
                        step: r.steps(),
                        laps: p.laps,
                        of_laps,
                        lap_fraction: p.lap_fraction,
                        interventions: p.interventions,
                        actor_version: r.actor_version(),
                        updates: r.learner_updates(),
                    },
                    r.link(),
                );
            },
        )
    }));
    let mut role = role.into_inner();
    let outcome = match episode {
        Ok(r) => r?,
        Err(payload) if payload.is::<EpisodeAborted>() => {
            return Err(role
                .take_failure()
                .unwrap_or_else(|| RuntimeError::Config("the robot role aborted".into())));
        }
        Err(payload) => std::panic::resume_unwind(payload),
    };
    writer.finish().map_err(HarnessError::from)?;
    role.finish()?;

    progress(RobotProgress::Scoring, role.link());
    let laps = score_run(out, &config.metrics, &config.shortest_path)?;
    write_run_reports(out, &laps)?;
    let report = RobotReport {
        out_dir: out.to_path_buf(),
        outcome,
        laps,
        stats: role.stats().clone(),
        swaps: role.swaps().to_vec(),
        link: role.link().stats().clone(),
    };
    let json = RobotJson {
        robot_id: config.robot.robot_id,
        steps: report.outcome.steps,
        laps: report.laps.laps.len(),
        interventions: report.laps.laps.iter().map(|l| l.int).collect(),
        robot: &report.stats,
        swaps: &report.swaps,
        link: &report.link,
    };
    let text = serde_json::to_string_pretty(&json).expect("the report serialises") + "\n";
    atomic_write(out.join(ROBOT_REPORT), text.as_bytes()).map_err(HarnessError::from)?;
    Ok(report)
}
