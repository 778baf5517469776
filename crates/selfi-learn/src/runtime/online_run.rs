//! The one online training loop every method runs (SPEC S1.2, S8, S10.3):
//! robot and learner roles in one process over the in-process link, then
//! the evaluation laps of the final policy.
//!
//! 1. Check every input (config, `--init`, `--pednet`, `--data`, the run
//!    directory) and load them; nothing is written before all of them are
//!    usable.
//! 2. Record the topological map (the harness's map pass) and build the
//!    training simulator: the scenario with its *train* small-obstacle set,
//!    reset with the run seed (the evaluation's episode setup,
//!    [`selfi_eval::start_episode`]).
//! 3. Run the learner ([`LearnerRole`]) on a thread and the robot
//!    ([`RobotRole`]) on this one, inside the harness's episode loop
//!    ([`selfi_eval::run_episode`]: laps, interventions, scripted
//!    teleoperator, trajectory log), synchronised by the deterministic
//!    schedule of [`crate::runtime::update_schedule`]. Every
//!    `checkpoint_every_steps` robot steps and at the end both roles' state
//!    goes into one atomic checkpoint ([`crate::runtime::online_checkpoint`]).
//! 4. Score the training laps from the log (`laps.csv` with the S10
//!    metrics and interventions per lap, `summary.json`, `map.svg`), write
//!    `updates.csv` and `interventions.svg`.
//! 5. Freeze the final actor (`policy.safetensors`: the frozen encoder + the
//!    learner's last actor) and evaluate it without exploration noise on the
//!    *unseen* obstacle set ([`selfi_eval::run_evaluation`] into `eval/`),
//!    with a time-lapse of the closest robot–pedestrian encounter
//!    (`eval/encounter.svg`).
//!
//! **Resume.** With `resume`, the run continues from `checkpoint.safetensors`
//! if it was written with the same configuration and inputs: the learner
//! restores its method, buffer and progress; the robot replays the logged
//! actions up to the checkpoint through the same (deterministic) episode
//! loop and continues live, so the finished run is bit-for-bit the one an
//! uninterrupted run gives. A run whose training had finished goes straight
//! to the evaluation.
//!
//! Run directory: `config.toml`, `trajectory.jsonl`, `laps.csv`,
//! `summary.json`, `map.svg`, `updates.csv`, `interventions.svg`,
//! `checkpoint.safetensors` + `replay-<steps>.safetensors`,
//! `policy.safetensors`, `report.json`, `eval/` (see
//! [`selfi_eval::evaluation`]) and `eval/encounter.svg`.

use std::cell::RefCell;
use std::fmt::Write as _;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::time::Duration;

use selfi_eval::evaluation::write_run_reports;
use selfi_eval::{
    EpisodeConfig, EpisodeOutcome, EpisodeStart, EvalConfig, EvalProgress, EvalReport,
    HarnessError, ScoredRun, StepRecord, TrajectoryWriter, atomic_write, run_episode,
    run_evaluation, score_run, start_episode,
};
use selfi_nav::{OnlineReward, SamplingPlannerConfig};
use selfi_sim::scenario::Scenario;
use serde::Serialize;

use crate::backend::cpu_device;
use crate::checkpoint::Checkpoint;
use crate::online::{Method, ReplayBuffer, Transition, method_policy, offline_transitions};
use crate::policy::{Policy, PolicyConfig};
use crate::policy_controller::PolicyController;
use crate::pretrain::train_state::{first_difference, lookup};
use crate::pretrain::{LoadedDataset, load_pednet};
use crate::runtime::in_process::{InProcessLearnerLink, InProcessRobotLink, in_process_link};
use crate::runtime::learner_role::{LearnerConfig, LearnerRole};
use crate::runtime::link::{LearnerLink, RobotLink};
use crate::runtime::message_validation::MessageLimits;
use crate::runtime::messages::RobotStatus;
use crate::runtime::method_factory::build_method;
use crate::runtime::online_checkpoint::{
    CHECKPOINT_FILE, RunInputs, read_run_checkpoint, write_run_checkpoint,
};
use crate::runtime::online_config::{OnlineConfig, OnlineMethod};
use crate::runtime::qbar_map::write_qbar_map;
use crate::runtime::robot_role::{
    EpisodeAborted, Interrupt, RobotController, RobotObserver, RobotRole, RobotSnapshot,
    RobotStats, VersionSwap, WeightSync,
};
use crate::runtime::runtime_error::RuntimeError;
use crate::runtime::training_figures::{
    Encounter, render_closest_encounter, render_training_interventions,
};

/// File names inside a training run directory.
pub mod files {
    /// The resolved configuration and the ground-truth log of the training
    /// laps have the names (and formats) of an evaluation run's.
    pub use selfi_eval::evaluation::files::{CONFIG, TRAJECTORY};
    /// One row per learner update.
    pub const UPDATES: &str = "updates.csv";
    /// Interventions per training lap.
    pub const INTERVENTIONS_SVG: &str = "interventions.svg";
    /// The final policy (frozen encoder + final actor), loadable by
    /// `selfi eval --controller checkpoint:PATH`.
    pub const POLICY: &str = "policy.safetensors";
    /// The run report.
    pub const REPORT: &str = "report.json";
    /// Evaluation run directory.
    pub const EVAL_DIR: &str = "eval";
    /// Time-lapse of the closest encounter, inside `eval/`.
    pub const ENCOUNTER_SVG: &str = "encounter.svg";
}

/// Where a run reads and writes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OnlinePaths {
    /// Policy checkpoint to start from (the SACSoN policy: encoder + actor).
    pub init: PathBuf,
    /// PedNet checkpoint of `J`'s pedestrian term (required unless its weight is 0).
    pub pednet: Option<PathBuf>,
    /// HuRoN-sim dataset for the offline half of each batch (none: online only).
    pub data: Option<PathBuf>,
    /// Run directory (created; must be new or empty unless `resume`).
    pub out: PathBuf,
    /// Continue the run in `out` from its checkpoint.
    pub resume: bool,
}

/// Extra control over a run.
#[derive(Debug, Clone, Default)]
pub struct RunControl {
    /// Stop right after the checkpoint of this robot step, as if the process
    /// had died there (the run returns [`RuntimeError::Halted`]); for
    /// testing `--resume` and for splitting a run into sessions.
    pub halt_after_checkpoint: Option<u64>,
    /// Raised by a signal handler (Ctrl-C, SIGTERM): the robot finishes its
    /// step, both roles write the checkpoint of the next step, and the run
    /// returns [`RuntimeError::Interrupted`]; `--resume` continues it.
    pub interrupt: Option<Arc<AtomicBool>>,
}

/// What the run is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OnlineProgress {
    /// Encoding the offline dataset (transitions done, of).
    OfflineTransitions(usize, usize),
    /// Recording the topological map.
    Mapping,
    /// Replaying the logged steps before the checkpoint (step, of).
    Replaying(u64, u64),
    /// Online training.
    Training {
        /// Robot control steps done.
        step: u64,
        /// Completed laps.
        laps: usize,
        /// Laps to drive.
        of_laps: usize,
        /// Fraction of the current lap.
        lap_fraction: f32,
        /// Robot time (s).
        robot_time: f32,
        /// Interventions so far.
        interventions: usize,
        /// Version of the actor the robot drives with.
        actor_version: u64,
        /// Updates the learner reported.
        updates: u64,
    },
    /// Scoring the training laps and writing figures.
    Scoring,
    /// The evaluation laps.
    Evaluation(EvalProgress),
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct OnlineReport {
    /// The method.
    pub method: OnlineMethod,
    /// Run directory.
    pub out_dir: PathBuf,
    /// Robot step the run was resumed from, if it was.
    pub resumed_from: Option<u64>,
    /// Robot control steps of the training episode.
    pub steps: u64,
    /// Learner updates.
    pub updates: u64,
    /// Version of the final actor.
    pub final_version: u64,
    /// The training episode (`None` when resumed after training had finished).
    pub outcome: Option<EpisodeOutcome>,
    /// The scored training laps.
    pub training: ScoredRun,
    /// Robot counters.
    pub robot: RobotStats,
    /// Every change of the robot's actor.
    pub swaps: Vec<VersionSwap>,
    /// Messages dropped as invalid on receipt (both ends).
    pub dropped_messages: u64,
    /// The evaluation of the final policy.
    pub evaluation: EvalReport,
    /// The closest robot–pedestrian encounter of the evaluation.
    pub encounter: Option<Encounter>,
}

#[derive(Serialize)]
struct ReportJson<'a> {
    method: &'a str,
    resumed_from: Option<u64>,
    steps: u64,
    updates: u64,
    final_version: u64,
    training_laps: usize,
    training_interventions: Vec<u32>,
    robot: &'a RobotStats,
    swaps: &'a [VersionSwap],
    dropped_messages: u64,
    evaluation_laps: usize,
    encounter: Option<Encounter>,
}

/// Runs [`run_online_training_with`] with no [`RunControl`].
///
/// # Errors
///
/// As [`run_online_training_with`].
pub fn run_online_training(
    config: &OnlineConfig,
    paths: &OnlinePaths,
    progress: &mut dyn FnMut(OnlineProgress),
) -> Result<OnlineReport, RuntimeError> {
    run_online_training_with(config, paths, RunControl::default(), progress)
}

/// Everything loaded before the run directory is touched.
pub(crate) struct Inputs {
    pub(crate) scenario: Scenario,
    pub(crate) policy: Policy,
    pub(crate) policy_config: PolicyConfig,
    pub(crate) method: Box<dyn Method>,
    pub(crate) buffer: ReplayBuffer,
}

fn input_error(what: &'static str, path: &Path, reason: impl ToString) -> RuntimeError {
    RuntimeError::Input {
        what,
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

/// Step 1 of the module docs.
pub(crate) fn load_inputs(
    config: &OnlineConfig,
    paths: &OnlinePaths,
    progress: &mut dyn FnMut(OnlineProgress),
) -> Result<Inputs, RuntimeError> {
    config.validate()?;
    if !paths.init.is_file() {
        return Err(input_error(
            "--init",
            &paths.init,
            "no such checkpoint file",
        ));
    }
    if let Some(p) = &paths.pednet
        && !p.is_file()
    {
        return Err(input_error("--pednet", p, "no such checkpoint file"));
    }
    if let Some(d) = &paths.data
        && !d.is_dir()
    {
        return Err(input_error("--data", d, "no such dataset directory"));
    }
    let scenario = Scenario::resolve(&config.scenario).map_err(HarnessError::from)?;
    let cpu = cpu_device();
    let device = config.device.inference_device()?;
    let init = Checkpoint::read(&paths.init).map_err(|e| input_error("--init", &paths.init, e))?;
    let (policy, policy_config) =
        Policy::from_checkpoint(&init, &cpu).map_err(|e| input_error("--init", &paths.init, e))?;
    let h = policy_config.input_size();
    if h != config.sim.camera.size {
        return Err(input_error(
            "--init",
            &paths.init,
            format!(
                "the policy takes {h}x{h} frames but the camera renders {c}x{c} (use the camera preset `{p}`, or set sim.camera.size = {h})",
                c = config.sim.camera.size,
                p = policy_config.preset_name(),
            ),
        ));
    }
    let pednet = match &paths.pednet {
        Some(p) => Some(
            load_pednet(p, &device)
                .map_err(|e| input_error("--pednet", p, e))?
                .0,
        ),
        None => None,
    };
    let method = build_method(config, &init, pednet, &device)
        .map_err(|e| input_error("--init", &paths.init, e))?;
    // The robot starts with the method's own actor (FastRLAP's fresh one,
    // Residual RL's residual policy over its base), not --init's.
    let (policy, policy_config) = method_policy(&*method, policy.encoder, &cpu)?;
    let offline = match &paths.data {
        Some(dir) => {
            let data = LoadedDataset::load(dir).map_err(|e| input_error("--data", dir, e))?;
            let reward = OnlineReward::new(config.robot.reward)
                .map_err(|e| RuntimeError::Config(format!("robot.reward: {e}")))?;
            offline_transitions(
                &data,
                &policy.encoder,
                &config.offline,
                &reward,
                &cpu,
                &mut |done, total| progress(OnlineProgress::OfflineTransitions(done, total)),
            )
            .map_err(|e| input_error("--data", dir, e))?
        }
        None => Vec::new(),
    };
    let buffer = ReplayBuffer::new(config.replay_capacity, offline);
    Ok(Inputs {
        scenario,
        policy,
        policy_config,
        method,
        buffer,
    })
}

/// The `config` header of the run's checkpoints.
pub(crate) fn run_json(config: &OnlineConfig, paths: &OnlinePaths) -> serde_json::Value {
    let inputs = RunInputs {
        init: paths.init.clone(),
        pednet: paths.pednet.clone(),
        data: paths.data.clone(),
    };
    serde_json::json!({ "config": config.to_json(), "inputs": inputs })
}

/// Fields that may change between the sessions of one run: they do not
/// affect what the run computes.
const RESUMABLE_FIELDS: [&str; 4] = [
    "robot_timeout_s",
    "robot.sync_timeout_s",
    "evaluation",
    "max_nonfinite_updates",
];

fn strip(value: &mut serde_json::Value, dotted: &str) {
    let mut parts = dotted.split('.').peekable();
    let mut v = value;
    while let Some(p) = parts.next() {
        let Some(o) = v.as_object_mut() else { return };
        if parts.peek().is_none() {
            o.remove(p);
            return;
        }
        match o.get_mut(p) {
            Some(next) => v = next,
            None => return,
        }
    }
}

/// Refuses a checkpoint written by another configuration or other inputs.
pub(crate) fn check_resumable(
    stored: &serde_json::Value,
    wanted: &serde_json::Value,
) -> Result<(), RuntimeError> {
    let (mut stored, mut wanted) = (stored.clone(), wanted.clone());
    for v in [&mut stored, &mut wanted] {
        if let Some(c) = v.get_mut("config") {
            // Through the typed config: the header's JSON text may not
            // round-trip an f32 to the same f64 (1 ulp), the f32 does.
            if let Ok(typed) = serde_json::from_value::<OnlineConfig>(c.clone()) {
                *c = typed.to_json();
            }
            for f in RESUMABLE_FIELDS {
                strip(c, f);
            }
        }
    }
    match first_difference("", &stored, &wanted) {
        None => Ok(()),
        Some(field) => Err(RuntimeError::Resume(format!(
            "the checkpoint was written with another configuration: `{field}` is {} there, {} now",
            lookup(&stored, &field),
            lookup(&wanted, &field)
        ))),
    }
}

/// Whether `dir` is missing or empty.
/// Removes everything inside `dir` (best effort; `dir` itself stays).
fn clear_dir(dir: &Path) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            let _ = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
        }
    }
}

fn is_empty_dir(dir: &Path) -> Result<bool, RuntimeError> {
    match std::fs::read_dir(dir) {
        Ok(mut entries) => Ok(entries.next().is_none()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(true),
        Err(e) => Err(RuntimeError::io(dir, e)),
    }
}

/// The training run, then the evaluation (see the module docs).
///
/// # Errors
///
/// Any [`RuntimeError`]. Invalid input changes nothing on disk; a fresh run
/// that fails before its first checkpoint removes what it wrote; a later
/// failure leaves the last checkpoint for `resume`.
pub fn run_online_training_with(
    config: &OnlineConfig,
    paths: &OnlinePaths,
    control: RunControl,
    progress: &mut dyn FnMut(OnlineProgress),
) -> Result<OnlineReport, RuntimeError> {
    let out = paths.out.as_path();
    let checkpoint_path = out.join(CHECKPOINT_FILE);
    // A directory with the run's config but no checkpoint: a run that was
    // killed (or lost power) before its first checkpoint.
    let stopped_early = out.join(files::CONFIG).is_file() && !checkpoint_path.is_file();
    if paths.resume {
        if stopped_early {
            tracing::warn!(
                "{} holds a run that stopped before its first checkpoint: starting it again from the beginning",
                out.display()
            );
            clear_dir(out);
        } else if !checkpoint_path.is_file() {
            return Err(RuntimeError::Resume(format!(
                "{} holds no {CHECKPOINT_FILE} to resume from",
                out.display()
            )));
        }
    } else if !is_empty_dir(out)? {
        return Err(RuntimeError::OutDirInUse(if stopped_early {
            format!(
                "run directory {} holds a run that stopped before its first checkpoint: pass --resume to start it again from the beginning (what it wrote is replaced), or choose another --out",
                out.display()
            )
        } else {
            format!(
                "run directory {} exists and is not empty: pass --resume to continue its run, or choose another --out",
                out.display()
            )
        }));
    }
    let resume = paths.resume && !stopped_early;
    let run_config = run_json(config, paths);
    let mut inputs = load_inputs(config, paths, progress)?;
    let resumed = if resume {
        let state = read_run_checkpoint(out)?;
        check_resumable(&state.config, &run_config)?;
        inputs.method.load(&state.checkpoint)?;
        inputs.buffer.load_online(&state.replay_file)?;
        Some(state)
    } else {
        None
    };

    let existed = out.exists();
    let result = run_loaded(
        config, paths, control, progress, inputs, resumed, run_config,
    );
    if result.is_err() && !resume && !checkpoint_path.exists() {
        // Failed before its first checkpoint: leave the directory as it was
        // (missing or empty), so the same command can simply be rerun.
        if existed {
            clear_dir(out);
        } else {
            let _ = std::fs::remove_dir_all(out);
        }
    }
    result
}

/// Steps 2–5 of the module docs, with every input loaded.
fn run_loaded(
    config: &OnlineConfig,
    paths: &OnlinePaths,
    control: RunControl,
    progress: &mut dyn FnMut(OnlineProgress),
    inputs: Inputs,
    resumed: Option<crate::runtime::online_checkpoint::RunCheckpoint>,
    run_config: serde_json::Value,
) -> Result<OnlineReport, RuntimeError> {
    let out = paths.out.as_path();
    std::fs::create_dir_all(out).map_err(|e| RuntimeError::io(out, e))?;
    atomic_write(out.join(files::CONFIG), config.to_toml().as_bytes())
        .map_err(HarnessError::from)?;

    let Inputs {
        scenario,
        policy,
        policy_config,
        method,
        buffer,
    } = inputs;
    let encoder = policy.encoder.clone();
    let resumed_from = resumed.as_ref().map(|s| s.robot.steps);
    let batch = config.batch();
    let learner_config = LearnerConfig {
        online_batch: batch.online,
        offline_batch: batch.offline,
        seed: config.seed,
        robot_timeout_s: config.robot_timeout_s,
        max_nonfinite_updates: config.max_nonfinite_updates,
    };
    let limits = MessageLimits::for_policy(&policy_config);
    let (robot_link, learner_link) = in_process_link(limits);
    let mut learner = LearnerRole::new(
        learner_link,
        method,
        buffer,
        config.schedule,
        learner_config,
    )?;
    let mut snapshot = None;
    if let Some(state) = resumed {
        learner = learner.with_progress(state.learner);
        snapshot = Some(state.robot);
    }

    let (outcome, robot_stats, swaps, dropped, learner) = match snapshot {
        Some(s) if s.finished => {
            let dropped = learner.link().stats().dropped;
            (None, s.stats, s.swaps, dropped, learner)
        }
        snapshot => {
            let robot = RobotRole::new(
                policy,
                policy_config.clone(),
                config.robot,
                WeightSync::Scheduled(config.schedule),
                config.seed,
                robot_link.with_initial_version(0),
                &cpu_device(),
            )?;
            let trained = train(
                config,
                &scenario,
                &policy_config,
                &run_config,
                out,
                robot,
                snapshot,
                learner,
                control,
                progress,
            )?;
            (
                Some(trained.outcome),
                trained.robot_stats,
                trained.swaps,
                trained.dropped,
                trained.learner,
            )
        }
    };
    let (method, buffer, learner_progress) = learner.into_parts();

    // 4. Training laps, update log, figures.
    progress(OnlineProgress::Scoring);
    let training =
        score_run(out, &config.metrics, &config.shortest_path).map_err(RuntimeError::from)?;
    write_run_reports(out, &training)?;
    write_updates_csv(&out.join(files::UPDATES), &learner_progress)?;
    render_training_interventions(
        &out.join(files::INTERVENTIONS_SVG),
        config.method.name(),
        &training.laps,
    )?;
    let online: Vec<&Transition> = buffer.online().collect();
    write_qbar_map(out, files::TRAJECTORY, &*method, &online)?;

    // 5. The final policy and its evaluation.
    let weights = method.export_actor()?;
    let final_version = weights.version;
    let cpu = cpu_device();
    let (actor, _) = weights.load_actor(&cpu)?;
    let final_policy = Policy {
        encoder,
        actor,
        base: method.base_actor(),
    };
    final_policy.save(
        &out.join(files::POLICY),
        policy_config
            .checkpoint_meta(config.method.name())
            .with_counter("updates", method.updates())
            .with_config(run_config.clone()),
    )?;
    let mut controller = PolicyController::new(
        config.method.name(),
        final_policy,
        policy_config.clone(),
        &cpu,
    )
    .with_robot_radius(config.robot.robot_radius);
    let eval_config = evaluation_config(config);
    let eval_dir = out.join(files::EVAL_DIR);
    let evaluation = run_evaluation(
        &eval_config,
        &scenario,
        &mut controller,
        &eval_dir,
        &mut |p| progress(OnlineProgress::Evaluation(p)),
    )?;
    let encounter = render_closest_encounter(
        &eval_dir.join(selfi_eval::evaluation::files::TRAJECTORY),
        &eval_dir.join(files::ENCOUNTER_SVG),
    )?;

    let steps = outcome
        .as_ref()
        .map_or_else(|| resumed_from.unwrap_or_default(), |o| o.steps);
    let report = OnlineReport {
        method: config.method,
        out_dir: out.to_path_buf(),
        resumed_from,
        steps,
        updates: method.updates(),
        final_version,
        outcome,
        training,
        robot: robot_stats,
        swaps,
        dropped_messages: dropped,
        evaluation,
        encounter,
    };
    let json = ReportJson {
        method: config.method.name(),
        resumed_from,
        steps: report.steps,
        updates: report.updates,
        final_version,
        training_laps: report.training.laps.len(),
        training_interventions: report.training.laps.iter().map(|l| l.int).collect(),
        robot: &report.robot,
        swaps: &report.swaps,
        dropped_messages: report.dropped_messages,
        evaluation_laps: report.evaluation.scored.laps.len(),
        encounter,
    };
    let text = serde_json::to_string_pretty(&json).expect("the report serialises") + "\n";
    atomic_write(out.join(files::REPORT), text.as_bytes()).map_err(HarnessError::from)?;
    Ok(report)
}

/// The evaluation configuration of the final policy: the training
/// environment, its interventions and teleoperator, the evaluation laps,
/// seed and obstacle set.
pub fn evaluation_config(config: &OnlineConfig) -> EvalConfig {
    let e = &config.evaluation;
    EvalConfig {
        scenario: config.scenario.clone(),
        controller: config.method.name().to_string(),
        seed: e.seed.unwrap_or(config.seed),
        counterfactual: e.counterfactual,
        episode: EpisodeConfig {
            laps: e.laps,
            max_time: e.max_time,
            intervention: e.intervention.unwrap_or(config.episode.intervention),
            ..config.episode
        },
        sim: config.sim.clone().with_obstacle_set(e.obstacle_set),
        navigation: config.navigation,
        map_recorder: config.map_recorder,
        sampling_planner: SamplingPlannerConfig::default(),
        metrics: config.metrics,
        shortest_path: config.shortest_path,
    }
}

/// Writes `updates.csv`: `update,tick` then the method's columns.
pub(crate) fn write_updates_csv(
    path: &Path,
    progress: &crate::runtime::learner_role::LearnerProgress,
) -> Result<(), RuntimeError> {
    let mut text = String::from("update,tick");
    for c in &progress.columns {
        let _ = write!(text, ",{c}");
    }
    text.push('\n');
    for row in &progress.log {
        let _ = write!(text, "{},{}", row.update, row.tick);
        for v in &row.values {
            if v.is_finite() {
                let _ = write!(text, ",{v}");
            } else {
                text.push(',');
            }
        }
        text.push('\n');
    }
    atomic_write(path, text.as_bytes()).map_err(HarnessError::from)?;
    Ok(())
}

/// What the training phase hands back.
struct Trained {
    outcome: EpisodeOutcome,
    robot_stats: RobotStats,
    swaps: Vec<VersionSwap>,
    dropped: u64,
    learner: LearnerRole<InProcessLearnerLink>,
}

/// Step 2 and 3 of the module docs.
#[allow(clippy::too_many_arguments)]
fn train(
    config: &OnlineConfig,
    scenario: &Scenario,
    policy_config: &PolicyConfig,
    run_config: &serde_json::Value,
    out: &Path,
    robot: RobotRole<InProcessRobotLink>,
    snapshot: Option<RobotSnapshot>,
    mut learner: LearnerRole<InProcessLearnerLink>,
    control: RunControl,
    progress: &mut dyn FnMut(OnlineProgress),
) -> Result<Trained, RuntimeError> {
    progress(OnlineProgress::Mapping);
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
        format!("{} (training)", config.method.name()),
    )?;
    let header = header.with_label("phase", "training");
    let mut writer = TrajectoryWriter::<StepRecord>::create(out.join(files::TRAJECTORY), &header)
        .map_err(HarnessError::from)?;

    let interrupt = control.interrupt.as_ref().map(|requested| Interrupt {
        requested: requested.clone(),
        stop_at: Arc::new(AtomicU64::new(u64::MAX)),
    });
    let (snapshot_tx, snapshot_rx) = mpsc::channel::<RobotSnapshot>();
    let mut robot = robot
        .with_checkpoints(config.checkpoint_every_steps, snapshot_tx.clone())
        .with_halt_after(control.halt_after_checkpoint)
        .with_interrupt(interrupt.clone());
    let resume_step = snapshot.as_ref().map(|s| s.steps);
    if let Some(s) = snapshot {
        robot.resume_from(s)?;
    }
    let every = config.checkpoint_every_steps;
    let stop_at = interrupt.as_ref().map(|i| i.stop_at.clone());
    let timeout = Duration::from_secs_f32(config.robot_timeout_s);
    let of_laps = config.episode.laps;

    std::thread::scope(|scope| {
        let learner_thread = scope.spawn(move || {
            let mut checkpoint = |l: &LearnerRole<InProcessLearnerLink>,
                                  s: &RobotStatus|
             -> Result<(), RuntimeError> {
                let interrupted = stop_at
                    .as_ref()
                    .is_some_and(|a| a.load(Ordering::SeqCst) == s.steps);
                if !(s.finished || interrupted || (s.steps > 0 && s.steps.is_multiple_of(every))) {
                    return Ok(());
                }
                let snap =
                    snapshot_rx
                        .recv_timeout(timeout)
                        .map_err(|_| RuntimeError::RobotSilent {
                            last_tick: Some(s.steps),
                            seconds: timeout.as_secs_f32(),
                        })?;
                if snap.steps != s.steps {
                    return Err(RuntimeError::Resume(format!(
                        "the robot's snapshot of step {} arrived for the learner's tick {}",
                        snap.steps, s.steps
                    )));
                }
                write_run_checkpoint(
                    out,
                    policy_config,
                    run_config.clone(),
                    l.method(),
                    l.buffer(),
                    l.progress(),
                    &snap,
                )?;
                Ok(())
            };
            let result = learner.run(&mut checkpoint);
            if result.is_err() {
                // A failed learner (a full disk, a dead method) ends the run
                // now: the robot sees the hang-up instead of waiting
                // `robot.sync_timeout_s` for weights that will not come.
                learner.link_mut().close();
            }
            (learner, result)
        });

        let role = RefCell::new(robot);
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
                    let step = r.steps();
                    if r.is_replaying() {
                        progress(OnlineProgress::Replaying(step, resume_step.unwrap_or(step)));
                    } else {
                        progress(OnlineProgress::Training {
                            step,
                            laps: p.laps,
                            of_laps,
                            lap_fraction: p.lap_fraction,
                            robot_time: p.time,
                            interventions: p.interventions,
                            actor_version: r.actor_version(),
                            updates: r.learner_updates(),
                        });
                    }
                },
            )
        }));
        let mut role = role.into_inner();
        let robot_result = match episode {
            Ok(r) => r.map_err(RuntimeError::from),
            Err(payload) if payload.is::<EpisodeAborted>() => Err(role
                .take_failure()
                .unwrap_or_else(|| RuntimeError::Config("the robot role aborted".into()))),
            Err(payload) => std::panic::resume_unwind(payload),
        };
        let robot_result = robot_result.and_then(|outcome| {
            writer.finish().map_err(HarnessError::from)?;
            let last = role.finish()?;
            snapshot_tx
                .send(last)
                .map_err(|_| RuntimeError::LearnerPanicked("the learner stopped early".into()))?;
            Ok(outcome)
        });
        let robot_stats = role.stats().clone();
        let swaps = role.swaps().to_vec();
        let robot_dropped = role.link().stats().dropped;
        // Dropping the robot's end lets a learner that waits for it stop.
        drop(role);
        drop(snapshot_tx);
        let (learner, learner_result) = learner_thread.join().map_err(|p| {
            RuntimeError::LearnerPanicked(
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(ToString::to_string))
                    .unwrap_or_default(),
            )
        })?;
        // The robot's own error first (a halt, a bad scenario); a learner
        // error explains a robot that lost its learner.
        let outcome = match (robot_result, learner_result) {
            (Ok(outcome), Ok(())) => outcome,
            (Err(RuntimeError::Link(_) | RuntimeError::LearnerSilent { .. }), Err(e)) => {
                return Err(e);
            }
            (Err(e), _) | (Ok(_), Err(e)) => return Err(e),
        };
        Ok(Trained {
            outcome,
            robot_stats,
            swaps,
            dropped: robot_dropped + learner.link().stats().dropped,
            learner,
        })
    })
}
