//! The robot role alone (SPEC S12): one robot's online episode over any
//! [`RobotLink`], for a robot process whose learner runs elsewhere
//! (`selfi robot`). It is the robot half of
//! [`crate::runtime::online_run`]: the same episode setup, episode loop,
//! robot role and trajectory log, so that a lock-step run over a network
//! drives exactly as the in-process one of the same seed.
//!
//! Run directory: `config.toml`, `trajectory.jsonl`, `laps.csv`,
//! `summary.json`, `map.svg` and `robot.json` (counters, weight swaps,
//! link counters, transitions the learner still lacked at the end), and
//! the link's spool in `spool/` if it keeps one there. No checkpoint: a
//! robot that stops is started again (with the same spool, it first sends
//! what the learner lacks).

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
use crate::online::method_policy;
use crate::policy::{Policy, PolicyConfig};
use crate::runtime::link::{LinkStats, RobotLink};
use crate::runtime::method_factory::build_method;
use crate::runtime::online_config::{OnlineConfig, OnlineMethod};
use crate::runtime::online_run::files;
use crate::runtime::robot_role::{
    EpisodeAborted, RobotController, RobotObserver, RobotRole, RobotStats, VersionSwap, WeightSync,
};
use crate::runtime::runtime_error::RuntimeError;

/// The robot's report in its run directory.
pub const ROBOT_REPORT: &str = "robot.json";
/// The default spool directory inside the run directory (the only entry a
/// new run directory may already hold).
pub const SPOOL_DIR: &str = "spool";

/// Where a robot reads and writes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RobotPaths {
    /// Policy checkpoint to start from (frozen encoder + initial actor).
    pub init: PathBuf,
    /// Run directory (created; must be new, empty, or hold only [`SPOOL_DIR`]).
    pub out: PathBuf,
    /// After the last lap, how long to wait for the learner to have every
    /// transition ([`RobotLink::deliver_all`]).
    pub deliver_timeout: std::time::Duration,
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
    /// Transitions the learner still lacked when the robot stopped waiting.
    pub undelivered: u64,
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
    undelivered: u64,
}

/// Checks and loads `--init` and the scenario; nothing is written. The
/// robot starts with the method's own actor, as in the in-process run:
/// `--init`'s for SELFI and SACSoN fine-tuning, the method's export for the
/// TD3-family baselines (FastRLAP's actor, Residual RL's residual policy
/// over its base; their fresh parts drawn from `config.seed`, so a robot
/// given the learner's seed starts with exactly the learner's actor, and
/// any other robot with one that differs only until the first weights).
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
    let (policy, policy_config) = match config.method {
        OnlineMethod::Selfi | OnlineMethod::SacsonFt | OnlineMethod::SacsonFtMatched => {
            (policy, policy_config)
        }
        OnlineMethod::Td3
        | OnlineMethod::Fastrlap
        | OnlineMethod::ResidualRl
        | OnlineMethod::ResidualRlSacson => {
            let device = cpu_device();
            let method = build_method(config, &checkpoint, None, &device)
                .map_err(|e| input(e.to_string()))?;
            method_policy(&*method, policy.encoder, &device).map_err(|e| input(e.to_string()))?
        }
    };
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
    refuse_used_dir_but(out, None)
}

/// [`refuse_used_dir`], letting `allowed` (one entry name) be there.
fn refuse_used_dir_but(out: &Path, allowed: Option<&str>) -> Result<(), RuntimeError> {
    match std::fs::read_dir(out) {
        Ok(entries) => {
            let used = entries
                .flatten()
                .any(|e| Some(e.file_name().to_string_lossy().as_ref()) != allowed);
            if used {
                Err(RuntimeError::OutDirInUse(format!(
                    "run directory {} exists and is not empty: choose another --out",
                    out.display()
                )))
            } else {
                Ok(())
            }
        }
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
    refuse_used_dir_but(out, Some(SPOOL_DIR))?;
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
    let undelivered = role.link_mut().deliver_all(paths.deliver_timeout);
    if undelivered > 0 {
        tracing::warn!(
            "robot {}: the learner still lacks {undelivered} transition(s) after {:.0} s; they stay in the spool",
            config.robot.robot_id,
            paths.deliver_timeout.as_secs_f32()
        );
    }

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
        undelivered,
    };
    let json = RobotJson {
        robot_id: config.robot.robot_id,
        steps: report.outcome.steps,
        laps: report.laps.laps.len(),
        interventions: report.laps.laps.iter().map(|l| l.int).collect(),
        robot: &report.stats,
        swaps: &report.swaps,
        link: &report.link,
        undelivered: report.undelivered,
    };
    let text = serde_json::to_string_pretty(&json).expect("the report serialises") + "\n";
    atomic_write(out.join(ROBOT_REPORT), text.as_bytes()).map_err(HarnessError::from)?;
    Ok(report)
}
