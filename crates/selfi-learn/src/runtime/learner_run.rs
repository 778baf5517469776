//! The learner role alone (SPEC S12): the learner of a fleet over any
//! [`LearnerLink`], for a learner process whose robots run elsewhere
//! (`selfi learner`). It is the learner half of
//! [`crate::runtime::online_run`] (same inputs, method, replay buffer,
//! schedule and batch draws), driven by [`crate::runtime::fleet_learner`].
//!
//! Run directory: `config.toml`, `updates.csv`, `replay.safetensors` (the
//! online transitions, in buffer order), `policy.safetensors` (the frozen
//! encoder of `--init` + the final actor, loadable by `selfi eval
//! --controller checkpoint:PATH`) and `learner.json`.
//!
//! **Checkpoints and resume** (free running): every
//! `checkpoint_every_steps` fleet steps the learner writes
//! `checkpoint.safetensors` and its `replay-<steps>.safetensors`
//! ([`crate::runtime::online_checkpoint::write_learner_checkpoint`]:
//! method, buffer, update log and where each robot was), then tells the
//! robots that what it holds is durable, so they release it from their
//! spools. A learner killed at any point (even `kill -9`) continues with
//! `resume` from its last checkpoint; the robots send it again what came
//! after. A lock-step learner keeps no checkpoint (its run is reproduced by
//! starting the fleet again) and refuses `resume`.

use std::collections::BTreeMap;
use std::path::Path;

use selfi_eval::{HarnessError, atomic_write};
use serde::Serialize;

use crate::backend::cpu_device;
use crate::runtime::fleet_learner::{FleetConfig, FleetMode, FleetProgress, resume_fleet_learner};
use crate::runtime::learner_role::{LearnerConfig, LearnerRole};
use crate::runtime::link::{LearnerLink, LinkStats};
use crate::runtime::message_validation::MessageLimits;
use crate::runtime::online_checkpoint::{
    CHECKPOINT_FILE, LearnerCheckpoint, read_learner_checkpoint, write_learner_checkpoint,
};
use crate::runtime::online_config::OnlineConfig;
use crate::runtime::online_run::{
    Inputs, OnlinePaths, OnlineProgress, check_resumable, files, load_inputs, run_json,
    write_updates_csv,
};
use crate::runtime::robot_run::refuse_used_dir;
use crate::runtime::runtime_error::RuntimeError;

/// The learner's report in its run directory.
pub const LEARNER_REPORT: &str = "learner.json";
/// The online transitions at the end, in buffer order.
pub const REPLAY: &str = "replay.safetensors";

/// What the learner is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum LearnerRunProgress {
    /// Encoding the offline dataset (transitions done, of).
    OfflineTransitions(usize, usize),
    /// Waiting for, or learning from, the fleet.
    Fleet {
        /// Where the fleet is.
        fleet: FleetProgress,
        /// Updates done.
        updates: u64,
        /// Online transitions in the buffer.
        online: usize,
        /// Offline transitions in the buffer.
        offline: usize,
        /// Version of the newest weights published.
        latest_version: u64,
    },
    /// Writing the run directory.
    Saving,
}

/// What a learner run did.
#[derive(Debug, Clone)]
pub struct LearnerReport {
    /// Where the fleet ended.
    pub fleet: FleetProgress,
    /// Updates done.
    pub updates: u64,
    /// Version of the final actor.
    pub final_version: u64,
    /// Online transitions in the buffer.
    pub online: usize,
    /// The link's counters.
    pub link: LinkStats,
}

#[derive(Serialize)]
struct LearnerJson<'a> {
    mode: &'static str,
    robots: &'a BTreeMap<u32, u64>,
    fleet_steps: u64,
    updates: u64,
    final_version: u64,
    online_transitions: usize,
    ignored: u64,
    link: &'a LinkStats,
}

/// Loads and checks every input (nothing is written), with the limits a
/// link needs to validate this policy's messages.
///
/// # Errors
///
/// [`RuntimeError::Input`] or [`RuntimeError::Config`] naming the problem,
/// [`RuntimeError::OutDirInUse`] for a used `--out`.
pub fn load_learner_inputs(
    config: &OnlineConfig,
    paths: &OnlinePaths,
    progress: &mut dyn FnMut(LearnerRunProgress),
) -> Result<(LearnerInputs, MessageLimits), RuntimeError> {
    let resumed = if paths.resume {
        if !paths.out.join(CHECKPOINT_FILE).is_file() {
            return Err(RuntimeError::Resume(format!(
                "{} holds no {CHECKPOINT_FILE} to resume from (a learner writes its first one after checkpoint_every_steps = {} fleet steps; before that, start it again in a new --out)",
                paths.out.display(),
                config.checkpoint_every_steps
            )));
        }
        let state = read_learner_checkpoint(&paths.out)?;
        check_resumable(&state.config, &run_json(config, paths))?;
        Some(state)
    } else {
        refuse_used_dir(&paths.out)?;
        None
    };
    let mut inputs = load_inputs(config, paths, &mut |p| {
        if let OnlineProgress::OfflineTransitions(done, of) = p {
            progress(LearnerRunProgress::OfflineTransitions(done, of));
        }
    })?;
    if let Some(state) = &resumed {
        inputs.method.load(&state.checkpoint)?;
        inputs.buffer.load_online(&state.replay_file)?;
    }
    let limits = MessageLimits::for_policy(&inputs.policy_config);
    Ok((LearnerInputs(inputs, resumed), limits))
}

/// Inputs loaded by [`load_learner_inputs`] (and the checkpoint to resume from).
pub struct LearnerInputs(Inputs, Option<LearnerCheckpoint>);

impl LearnerInputs {
    /// Fleet steps of the checkpoint it resumes from (`None`: a new run).
    pub fn resumed_from(&self) -> Option<u64> {
        self.1.as_ref().map(|s| s.fleet.fleet_steps)
    }
}

impl std::fmt::Debug for LearnerInputs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LearnerInputs")
            .field("method", &self.0.method.name())
            .field("offline", &self.0.buffer.offline_len())
            .finish_non_exhaustive()
    }
}

/// Runs the learner of a fleet over `link` until `fleet.robots` robots
/// have finished, then writes its run directory.
///
/// # Errors
///
/// Any [`RuntimeError`]: the method, the link, a fleet silent for
/// `robot_timeout_s`, the run directory.
pub fn run_learner<L: LearnerLink>(
    config: &OnlineConfig,
    paths: &OnlinePaths,
    inputs: LearnerInputs,
    link: L,
    fleet: FleetConfig,
    progress: &mut dyn FnMut(LearnerRunProgress, &mut L),
) -> Result<LearnerReport, RuntimeError> {
    let LearnerInputs(inputs, resumed) = inputs;
    let Inputs {
        mut policy,
        policy_config,
        method,
        buffer,
        ..
    } = inputs;
    let out = paths.out.as_path();
    let batch = config.batch();
    let learner_config = LearnerConfig {
        online_batch: batch.online,
        offline_batch: batch.offline,
        seed: config.seed,
        robot_timeout_s: config.robot_timeout_s,
        max_nonfinite_updates: config.max_nonfinite_updates,
    };
    let learner = LearnerRole::new(link, method, buffer, config.schedule, learner_config)?;
    let (mut learner, resumed_fleet) = match resumed {
        Some(state) => (learner.with_progress(state.learner), Some(state.fleet)),
        None => (learner, None),
    };
    std::fs::create_dir_all(out).map_err(|e| RuntimeError::io(out, e))?;
    atomic_write(out.join(files::CONFIG), config.to_toml().as_bytes())
        .map_err(HarnessError::from)?;
    let run_config = run_json(config, paths);
    let every = config.checkpoint_every_steps;
    let checkpoints = fleet.mode == FleetMode::FreeRunning;
    let mut next_checkpoint = resumed_fleet
        .as_ref()
        .map_or(every, |f| f.fleet_steps + every);
    let mut checkpoint_error: Option<RuntimeError> = None;
    let fleet_run = resume_fleet_learner(
        &mut learner,
        fleet,
        config.robot_timeout_s,
        resumed_fleet,
        &mut |l, f| {
            if checkpoints && f.fleet_steps >= next_checkpoint && checkpoint_error.is_none() {
                next_checkpoint = f.fleet_steps + every;
                match write_learner_checkpoint(
                    out,
                    &policy_config,
                    run_config.clone(),
                    l.method(),
                    l.buffer(),
                    l.progress(),
                    f,
                ) {
                    Ok(_) => l.link_mut().acknowledge_durable(&f.transitions),
                    Err(e) => checkpoint_error = Some(e),
                }
            }
            let (updates, online, offline) = (
                l.method().updates(),
                l.buffer().online_len(),
                l.buffer().offline_len(),
            );
            let latest_version = l.progress().latest_version;
            progress(
                LearnerRunProgress::Fleet {
                    fleet: f.clone(),
                    updates,
                    online,
                    offline,
                    latest_version,
                },
                l.link_mut(),
            );
        },
    );
    if let Some(e) = checkpoint_error {
        return Err(e);
    }
    let fleet_end = fleet_run?;
    progress(LearnerRunProgress::Saving, learner.link_mut());
    let link_stats = learner.link().stats().clone();
    let (method, buffer, learner_progress) = learner.into_parts();
    write_updates_csv(&out.join(files::UPDATES), &learner_progress)?;
    buffer.save_online(&out.join(REPLAY))?;
    let weights = method.export_actor()?;
    let (actor, _) = weights.load_actor(&cpu_device())?;
    policy.actor = actor;
    policy.save(
        &out.join(files::POLICY),
        policy_config
            .checkpoint_meta(config.method.name())
            .with_counter("updates", method.updates()),
    )?;
    let report = LearnerReport {
        fleet: fleet_end,
        updates: method.updates(),
        final_version: weights.version,
        online: buffer.online_len(),
        link: link_stats,
    };
    write_learner_json(out, fleet.mode, &report)?;
    Ok(report)
}

fn write_learner_json(
    out: &Path,
    mode: FleetMode,
    report: &LearnerReport,
) -> Result<(), RuntimeError> {
    let json = LearnerJson {
        mode: match mode {
            FleetMode::LockStep => "lock-step",
            FleetMode::FreeRunning => "free-running",
        },
        robots: &report.fleet.robots,
        fleet_steps: report.fleet.fleet_steps,
        updates: report.updates,
        final_version: report.final_version,
        online_transitions: report.online,
        ignored: report.fleet.ignored,
        link: &report.link,
    };
    let text = serde_json::to_string_pretty(&json).expect("the report serialises") + "\n";
    atomic_write(out.join(LEARNER_REPORT), text.as_bytes()).map_err(HarnessError::from)?;
    Ok(())
}
