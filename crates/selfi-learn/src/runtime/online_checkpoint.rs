//! The checkpoint of an online training run (SPEC S11): everything needed to
//! continue bit-for-bit, written atomically.
//!
//! Two files in the run directory:
//! - `replay-<steps>.safetensors`: the replay buffer's online part
//!   ([`crate::online::ReplayBuffer::save_online`], format
//!   [`crate::online::replay_file`]), written first;
//! - `checkpoint.safetensors`, written last (temp + fsync + rename), which
//!   names the replay file it belongs to. Older replay files are removed
//!   after the rename, so a crash at any point leaves a checkpoint whose
//!   replay file exists.
//!
//! `checkpoint.safetensors` holds: the method's networks, target networks,
//! optimizer state and update counter ([`crate::online::Method::save`],
//! under the method's prefix); `runtime.learner.*` (the learner's progress:
//! last tick, published versions, deferred ticks, the update log); and
//! `runtime.robot.*` (the robot's snapshot: executed actions, actor in use,
//! weights received but not yet due, counters). Byte blobs (JSON state,
//! actor weights) are packed four bytes to an `f32` word, bit-exact, after
//! a two-word length. The header is a policy checkpoint header (the robot's
//! architecture) with counters `steps` and `updates`, and the resolved run
//! configuration plus the input paths as `config`. The offline part of the
//! buffer is rebuilt from the dataset; RNGs need no state (every draw is a
//! function of the seed and a step or update index).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::checkpoint::{Checkpoint, CheckpointWriter, StoredTensor};
use crate::online::{ActorWeights, Method, ReplayBuffer};
use crate::policy::PolicyConfig;
use crate::runtime::fleet_learner::FleetProgress;
use crate::runtime::learner_role::{LearnerProgress, UpdateRow};
use crate::runtime::messages::WeightsMessage;
use crate::runtime::robot_role::{RobotSnapshot, RobotStats, VersionSwap};
use crate::runtime::runtime_error::RuntimeError;

/// File name of the run checkpoint in the run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.safetensors";

/// Counter: robot control steps done.
pub const STEPS_COUNTER: &str = "steps";
/// Counter: learner updates done.
pub const UPDATES_COUNTER: &str = "updates";

/// `replay-<steps>.safetensors`.
pub fn replay_file_name(steps: u64) -> String {
    format!("replay-{steps:010}.safetensors")
}

/// What identifies a run besides its configuration: the input files.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunInputs {
    /// The initial policy checkpoint.
    pub init: PathBuf,
    /// The PedNet checkpoint, if any.
    pub pednet: Option<PathBuf>,
    /// The offline dataset, if any.
    pub data: Option<PathBuf>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct LearnerState {
    processed: Option<u64>,
    latest_version: u64,
    deferred_ticks: u64,
    columns: Vec<String>,
    published: Vec<(u64, u64)>,
    replay_file: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct RobotState {
    steps: u64,
    finished: bool,
    actor_version: u64,
    /// `(learner_step, version)` of each queued weights blob, in order.
    queued: Vec<(u64, u64)>,
    learner_processed: Option<u64>,
    stats: RobotStats,
    swaps: Vec<VersionSwap>,
}

/// A checkpoint read back.
#[derive(Debug)]
pub struct RunCheckpoint {
    /// The checkpoint file (for [`Method::load`]).
    pub checkpoint: Checkpoint,
    /// The resolved configuration and inputs it was written with.
    pub config: serde_json::Value,
    /// The robot's snapshot.
    pub robot: RobotSnapshot,
    /// The learner's progress.
    pub learner: LearnerProgress,
    /// The replay file of the buffer's online part.
    pub replay_file: PathBuf,
}

/// Adds `bytes` as tensor `name`: two words of length, then the bytes four to a word.
fn add_bytes(writer: &mut CheckpointWriter, name: &str, bytes: &[u8]) {
    let len = bytes.len() as u64;
    let mut words = vec![
        f32::from_bits(len as u32),
        f32::from_bits((len >> 32) as u32),
    ];
    words.extend(bytes.chunks(4).map(|c| {
        let mut w = [0u8; 4];
        w[..c.len()].copy_from_slice(c);
        f32::from_bits(u32::from_le_bytes(w))
    }));
    let n = words.len();
    writer.add_tensor(name, vec![n], words);
}

fn read_bytes(checkpoint: &Checkpoint, name: &str) -> Result<Vec<u8>, RuntimeError> {
    let t = tensor(checkpoint, name)?;
    let corrupt = || resume_error(checkpoint, format!("tensor `{name}` is not a byte blob"));
    let (head, body) = t.values.split_at_checked(2).ok_or_else(corrupt)?;
    let len = u64::from(head[0].to_bits()) | (u64::from(head[1].to_bits()) << 32);
    let mut bytes: Vec<u8> = body
        .iter()
        .flat_map(|w| w.to_bits().to_le_bytes())
        .collect();
    let len = usize::try_from(len).map_err(|_| corrupt())?;
    if bytes.len() < len || bytes.len() >= len + 4 {
        return Err(corrupt());
    }
    bytes.truncate(len);
    Ok(bytes)
}

fn tensor<'a>(checkpoint: &'a Checkpoint, name: &str) -> Result<&'a StoredTensor, RuntimeError> {
    checkpoint
        .tensor(name)
        .ok_or_else(|| resume_error(checkpoint, format!("no tensor `{name}`")))
}

fn resume_error(checkpoint: &Checkpoint, reason: String) -> RuntimeError {
    RuntimeError::Resume(format!("{}: {reason}", checkpoint.path().display()))
}

fn u64_words(values: impl Iterator<Item = u64>) -> Vec<f32> {
    values
        .flat_map(|v| [f32::from_bits(v as u32), f32::from_bits((v >> 32) as u32)])
        .collect()
}

fn words_u64(words: &[f32]) -> Vec<u64> {
    words
        .chunks_exact(2)
        .map(|c| u64::from(c[0].to_bits()) | (u64::from(c[1].to_bits()) << 32))
        .collect()
}

fn json_bytes<T: Serialize>(value: &T) -> Vec<u8> {
    serde_json::to_vec(value).expect("runtime state serialises to JSON")
}

/// Writes the checkpoint of step `robot.steps` into `dir` (see the module docs).
///
/// # Errors
///
/// [`RuntimeError::Learn`] if a file cannot be written or a tensor read.
#[allow(clippy::too_many_arguments)]
pub fn write_run_checkpoint(
    dir: &Path,
    policy_config: &PolicyConfig,
    run_config: serde_json::Value,
    method: &dyn Method,
    buffer: &ReplayBuffer,
    learner: &LearnerProgress,
    robot: &RobotSnapshot,
) -> Result<PathBuf, RuntimeError> {
    let learner_side = LearnerSide {
        policy_config,
        run_config,
        method,
        buffer,
        learner,
    };
    write_checkpoint(dir, learner_side, robot.steps, |writer| {
        add_robot_state(writer, robot)
    })
}

/// What every checkpoint holds of the learner.
struct LearnerSide<'a> {
    policy_config: &'a PolicyConfig,
    run_config: serde_json::Value,
    method: &'a dyn Method,
    buffer: &'a ReplayBuffer,
    learner: &'a LearnerProgress,
}

/// Writes the replay file of step `steps`, then the checkpoint: the
/// learner's side and what `add_side` adds (the robot's snapshot, or the
/// fleet's state); then removes older replay files.
fn write_checkpoint(
    dir: &Path,
    side: LearnerSide<'_>,
    steps: u64,
    add_side: impl FnOnce(&mut CheckpointWriter),
) -> Result<PathBuf, RuntimeError> {
    let replay_name = replay_file_name(steps);
    side.buffer.save_online(&dir.join(&replay_name))?;
    let meta = side
        .policy_config
        .checkpoint_meta(side.method.name())
        .with_counter(STEPS_COUNTER, steps)
        .with_counter(UPDATES_COUNTER, side.method.updates())
        .with_config(side.run_config);
    let mut writer = CheckpointWriter::new(meta);
    side.method.save(&mut writer)?;
    add_learner_state(&mut writer, side.learner, &replay_name);
    add_side(&mut writer);
    let path = dir.join(CHECKPOINT_FILE);
    writer.write(&path)?;
    remove_other_replays(dir, &replay_name);
    Ok(path)
}

/// `runtime.robot.*`: the robot's snapshot.
fn add_robot_state(writer: &mut CheckpointWriter, robot: &RobotSnapshot) {
    let robot_state = RobotState {
        steps: robot.steps,
        finished: robot.finished,
        actor_version: robot.actor.version,
        queued: robot
            .queued
            .iter()
            .map(|w| (w.learner_step, w.weights.version))
            .collect(),
        learner_processed: robot.learner_processed,
        stats: robot.stats.clone(),
        swaps: robot.swaps.clone(),
    };
    add_bytes(writer, "runtime.robot.state", &json_bytes(&robot_state));
    writer.add_tensor(
        "runtime.robot.actions",
        vec![robot.actions.len(), 2],
        robot.actions.iter().flatten().copied().collect(),
    );
    add_bytes(writer, "runtime.robot.actor", &robot.actor.bytes);
    for (i, w) in robot.queued.iter().enumerate() {
        add_bytes(
            writer,
            &format!("runtime.robot.queued.{i}"),
            &w.weights.bytes,
        );
    }
}

/// The checkpoint now names `replay_name`: older replay files may go.
fn remove_other_replays(dir: &Path, replay_name: &str) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with("replay-") && name.ends_with(".safetensors") && name != replay_name
            {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

/// `runtime.learner.*`: the learner's progress and its replay file's name.
fn add_learner_state(writer: &mut CheckpointWriter, learner: &LearnerProgress, replay_name: &str) {
    let state = LearnerState {
        processed: learner.processed,
        latest_version: learner.latest_version,
        deferred_ticks: learner.deferred_ticks,
        columns: learner.columns.clone(),
        published: learner.published.clone(),
        replay_file: replay_name.to_string(),
    };
    add_bytes(writer, "runtime.learner.state", &json_bytes(&state));
    let cols = learner.columns.len();
    let rows = learner.log.len();
    let values: Vec<f32> = learner
        .log
        .iter()
        .flat_map(|r| (0..cols).map(|c| r.values.get(c).copied().unwrap_or(f32::NAN)))
        .collect();
    writer.add_tensor("runtime.learner.log_values", vec![rows, cols], values);
    writer.add_tensor(
        "runtime.learner.log_index",
        vec![rows, 4],
        u64_words(learner.log.iter().flat_map(|r| [r.update, r.tick])),
    );
}

/// Reads `runtime.learner.*` back: the progress and the replay file (which must exist).
fn read_learner_state(
    checkpoint: &Checkpoint,
    dir: &Path,
) -> Result<(LearnerProgress, PathBuf), RuntimeError> {
    let learner_state: LearnerState =
        serde_json::from_slice(&read_bytes(checkpoint, "runtime.learner.state")?)
            .map_err(|e| resume_error(checkpoint, format!("runtime.learner.state: {e}")))?;
    let values = tensor(checkpoint, "runtime.learner.log_values")?;
    let index = tensor(checkpoint, "runtime.learner.log_index")?;
    let cols = learner_state.columns.len();
    let index = words_u64(&index.values);
    let rows = index.len() / 2;
    if values.values.len() != rows * cols {
        return Err(resume_error(
            checkpoint,
            "the update log's values and indices disagree".into(),
        ));
    }
    let log = (0..rows)
        .map(|r| UpdateRow {
            update: index[2 * r],
            tick: index[2 * r + 1],
            values: values.values[r * cols..(r + 1) * cols].to_vec(),
        })
        .collect();
    let learner = LearnerProgress {
        processed: learner_state.processed,
        latest_version: learner_state.latest_version,
        deferred_ticks: learner_state.deferred_ticks,
        columns: learner_state.columns,
        log,
        published: learner_state.published,
    };
    let replay_file = dir.join(&learner_state.replay_file);
    if !replay_file.exists() {
        return Err(resume_error(
            checkpoint,
            format!("its replay file {} is missing", replay_file.display()),
        ));
    }
    Ok((learner, replay_file))
}

/// The checkpoint of a networked learner (`selfi learner`), read back.
#[derive(Debug)]
pub struct LearnerCheckpoint {
    /// The checkpoint file (for [`Method::load`]).
    pub checkpoint: Checkpoint,
    /// The resolved configuration and inputs it was written with.
    pub config: serde_json::Value,
    /// The learner's progress.
    pub learner: LearnerProgress,
    /// Where the fleet was.
    pub fleet: FleetProgress,
    /// The replay file of the buffer's online part.
    pub replay_file: PathBuf,
}

/// Writes a networked learner's checkpoint into `dir`: as
/// [`write_run_checkpoint`], with `runtime.fleet.state` (the
/// [`FleetProgress`] as JSON: each robot's steps, finished status and
/// transitions in the buffer) in place of the robot's snapshot.
///
/// # Errors
///
/// [`RuntimeError::Learn`] if a file cannot be written or a tensor read.
pub fn write_learner_checkpoint(
    dir: &Path,
    policy_config: &PolicyConfig,
    run_config: serde_json::Value,
    method: &dyn Method,
    buffer: &ReplayBuffer,
    learner: &LearnerProgress,
    fleet: &FleetProgress,
) -> Result<PathBuf, RuntimeError> {
    let learner_side = LearnerSide {
        policy_config,
        run_config,
        method,
        buffer,
        learner,
    };
    write_checkpoint(dir, learner_side, fleet.fleet_steps, |writer| {
        add_bytes(writer, "runtime.fleet.state", &json_bytes(fleet));
    })
}

/// Reads the checkpoint of the networked learner in `dir`.
///
/// # Errors
///
/// [`RuntimeError::Learn`] if the file is missing or damaged,
/// [`RuntimeError::Resume`] if its runtime state is (e.g. the checkpoint of
/// an in-process run, which has no `runtime.fleet.state`).
pub fn read_learner_checkpoint(dir: &Path) -> Result<LearnerCheckpoint, RuntimeError> {
    let checkpoint = Checkpoint::read(&dir.join(CHECKPOINT_FILE))?;
    let fleet: FleetProgress =
        serde_json::from_slice(&read_bytes(&checkpoint, "runtime.fleet.state")?)
            .map_err(|e| resume_error(&checkpoint, format!("runtime.fleet.state: {e}")))?;
    let (learner, replay_file) = read_learner_state(&checkpoint, dir)?;
    Ok(LearnerCheckpoint {
        config: checkpoint.meta().config.clone(),
        checkpoint,
        learner,
        fleet,
        replay_file,
    })
}

/// Reads the checkpoint of the run in `dir`.
///
/// # Errors
///
/// [`RuntimeError::Learn`] if the file is missing or damaged,
/// [`RuntimeError::Resume`] if its runtime state is.
pub fn read_run_checkpoint(dir: &Path) -> Result<RunCheckpoint, RuntimeError> {
    let checkpoint = Checkpoint::read(&dir.join(CHECKPOINT_FILE))?;
    let parse = |name: &str| -> Result<Vec<u8>, RuntimeError> { read_bytes(&checkpoint, name) };
    let robot_state: RobotState = serde_json::from_slice(&parse("runtime.robot.state")?)
        .map_err(|e| resume_error(&checkpoint, format!("runtime.robot.state: {e}")))?;
    let (learner, replay_file) = read_learner_state(&checkpoint, dir)?;

    let actions = tensor(&checkpoint, "runtime.robot.actions")?;
    let actions = actions
        .values
        .chunks_exact(2)
        .map(|c| [c[0], c[1]])
        .collect();
    let queued = robot_state
        .queued
        .iter()
        .enumerate()
        .map(|(i, &(learner_step, version))| {
            Ok(WeightsMessage::new(
                ActorWeights {
                    version,
                    bytes: parse(&format!("runtime.robot.queued.{i}"))?,
                },
                learner_step,
            ))
        })
        .collect::<Result<Vec<_>, RuntimeError>>()?;
    let robot = RobotSnapshot {
        steps: robot_state.steps,
        finished: robot_state.finished,
        actor: ActorWeights {
            version: robot_state.actor_version,
            bytes: parse("runtime.robot.actor")?,
        },
        queued,
        learner_processed: robot_state.learner_processed,
        actions,
        stats: robot_state.stats,
        swaps: robot_state.swaps,
    };
    Ok(RunCheckpoint {
        config: checkpoint.meta().config.clone(),
        checkpoint,
        robot,
        learner,
        replay_file,
    })
}
