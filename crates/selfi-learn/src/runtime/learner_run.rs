//! The learner role alone (SPEC S12): the learner of a fleet over any
//! [`LearnerLink`], for a learner process whose robots run elsewhere
//! (`selfi learner`). It is the learner half of
//! [`crate::runtime::online_run`] (same inputs, method, replay buffer,
//! schedule and batch draws), driven by [`crate::runtime::fleet_learner`].
//!
//! Run directory: `config.toml`, `updates.csv`, `replay.safetensors` (the
//! online transitions, in buffer order), `policy.safetensors` (the frozen
//! encoder of `--init` + the final actor, loadable by `selfi eval
//! --controller checkpoint:PATH`) and `learner.json`. No checkpoint yet: a
//! learner that stops is started again.

use std::collections::BTreeMap;
use std::path::Path;

use selfi_eval::{HarnessError, atomic_write};
use serde::Serialize;

use crate::backend::cpu_device;
use crate::runtime::fleet_learner::{FleetConfig, FleetMode, FleetProgress, run_fleet_learner};
use crate::runtime::learner_role::{LearnerConfig, LearnerRole};
use crate::runtime::link::{LearnerLink, LinkStats};
use crate::runtime::message_validation::MessageLimits;
use crate::runtime::online_config::OnlineConfig;
use crate::runtime::online_run::{
    Inputs, OnlinePaths, OnlineProgress, files, load_inputs, write_updates_csv,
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
    if paths.resume {
        return Err(RuntimeError::Resume(
            "a networked learner cannot resume yet: start it in a new --out".into(),
        ));
    }
    refuse_used_dir(&paths.out)?;
    let inputs = load_inputs(config, paths, &mut |p| {
        if let OnlineProgress::OfflineTransitions(done, of) = p {
            progress(LearnerRunProgress::OfflineTransitions(done, of));
        }
    })?;
    let limits = MessageLimits::for_policy(&inputs.policy_config);
    Ok((LearnerInputs(inputs), limits))
}

/// Inputs loaded by [`load_learner_inputs`].
pub struct LearnerInputs(Inputs);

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
    let Inputs {
        mut policy,
        policy_config,
        method,
        buffer,
        ..
    } = inputs.0;
    let out = paths.out.as_path();
    let batch = config.batch();
    let learner_config = LearnerConfig {
        online_batch: batch.online,
        offline_batch: batch.offline,
        seed: config.seed,
        robot_timeout_s: config.robot_timeout_s,
        max_nonfinite_updates: config.max_nonfinite_updates,
    };
    let mut learner = LearnerRole::new(link, method, buffer, config.schedule, learner_config)?;
    std::fs::create_dir_all(out).map_err(|e| RuntimeError::io(out, e))?;
    atomic_write(out.join(files::CONFIG), config.to_toml().as_bytes())
        .map_err(HarnessError::from)?;
    let fleet_end = run_fleet_learner(&mut learner, fleet, config.robot_timeout_s, &mut |l, f| {
        let (updates, online, offline) = (
            l.method().updates(),
            l.buffer().online_len(),
            l.buffer().offline_len(),
        );
        progress(
            LearnerRunProgress::Fleet {
                fleet: f.clone(),
                updates,
                online,
                offline,
            },
            l.link_mut(),
        );
    })?;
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
