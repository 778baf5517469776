//! The one interface every online learning method implements (SPEC S9:
//! "a new method is a new file").
//!
//! The learner owns a `Box<dyn Method>`: it draws batches from the replay
//! buffer, calls [`Method::update`], and every `publish_every` updates sends
//! [`Method::export_actor`] to the robot. The robot never sees a `Method`: it
//! runs the frozen encoder and the exported actor.

use std::path::Path;

use burn::tensor::Device;

use crate::actor::Actor;
use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::encoder::Encoder;
use crate::learn_error::LearnError;
use crate::online::transition::Transition;
use crate::policy::{Policy, PolicyConfig};

/// Header counter of [`ActorWeights`] holding the version.
pub const ACTOR_VERSION_COUNTER: &str = "version";

/// Versioned actor weights, as published to the robot (SPEC S8 "weight
/// sync", S12 `selfi/policy/actor`).
#[derive(Debug, Clone, PartialEq)]
pub struct ActorWeights {
    /// Monotonic version: the number of updates the learner had done.
    pub version: u64,
    /// A safetensors blob (see [`CheckpointWriter::to_bytes`]) whose tensors
    /// are the actor's, named `actor.*`, with the policy's checkpoint header.
    pub bytes: Vec<u8>,
}

impl ActorWeights {
    /// Serialises `actor` (eval-mode batch-norm statistics included) with
    /// the header of a `policy_config` checkpoint for `method` and the
    /// counter [`ACTOR_VERSION_COUNTER`] `= version`.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] if serialisation fails.
    pub fn from_actor(
        actor: &Actor,
        policy_config: &PolicyConfig,
        method: &str,
        version: u64,
    ) -> Result<Self, LearnError> {
        let meta = policy_config
            .checkpoint_meta(method)
            .with_counter(ACTOR_VERSION_COUNTER, version);
        let mut writer = CheckpointWriter::new(meta);
        writer.add_module("actor", actor);
        Ok(Self {
            version,
            bytes: writer.to_bytes()?,
        })
    }

    /// The actor these bytes hold, built on `device` with the architecture
    /// recorded in the header (on a plain device it runs in eval mode, as on
    /// the robot), and that architecture.
    ///
    /// # Errors
    ///
    /// [`LearnError::CorruptCheckpoint`] if the bytes are damaged, the header
    /// holds no policy architecture or its version differs from
    /// `self.version`; [`LearnError::CheckpointMismatch`] if the tensors do
    /// not fit it.
    pub fn load_actor(&self, device: &Device) -> Result<(Actor, PolicyConfig), LearnError> {
        let name = format!("<actor weights v{}>", self.version);
        let checkpoint = Checkpoint::from_bytes(Path::new(&name), &self.bytes)?;
        let corrupt = |reason: String| LearnError::CorruptCheckpoint {
            path: name.clone().into(),
            reason,
        };
        let config: PolicyConfig =
            serde_json::from_value(checkpoint.meta().architecture.clone())
                .map_err(|e| corrupt(format!("the header holds no policy architecture: {e}")))?;
        let stored = checkpoint
            .meta()
            .counters
            .get(ACTOR_VERSION_COUNTER)
            .copied();
        if stored != Some(self.version) {
            return Err(corrupt(format!(
                "header version {stored:?}, published as {}",
                self.version
            )));
        }
        config.actor.validate()?;
        let actor = checkpoint.load_module("actor", config.actor.init(device))?;
        Ok((actor, config))
    }
}

/// What one update measured, as named columns (written to the learner's
/// `updates.csv`). Columns are the same, in the same order, for every update
/// of one method; a value that was not computed this update (e.g. the actor
/// loss on a critic-only step) is `NaN`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UpdateStats {
    /// `(column, value)` pairs.
    pub values: Vec<(&'static str, f32)>,
    /// `Some(why)` when a loss was not finite and its optimizer step was
    /// skipped (the networks it would have changed are unchanged); the
    /// update still counts in [`Method::updates`].
    pub skipped: Option<String>,
}

/// An online learning method (SELFI, SACSoN fine-tuning, the TD3 baselines).
pub trait Method: Send {
    /// Stable name used in configs, checkpoints and tables (`"selfi"`, `"sacson-ft"`).
    fn name(&self) -> &'static str;

    /// Gradient updates done so far (restored by [`Method::load`]).
    fn updates(&self) -> u64;

    /// One update on `batch` (already composed by the replay buffer: the
    /// online half first, then the offline half).
    ///
    /// # Errors
    ///
    /// A [`LearnError`] naming what is wrong with the batch (shapes, empty).
    fn update(&mut self, batch: &[&Transition]) -> Result<UpdateStats, LearnError>;

    /// The current actor for the robot, eval-mode batch norm statistics
    /// included, stamped with `version = self.updates()`.
    ///
    /// # Errors
    ///
    /// A [`LearnError`] if serialisation fails.
    fn export_actor(&self) -> Result<ActorWeights, LearnError>;

    /// The frozen base policy's actor the exported actor's output is added to
    /// (Residual RL, [`crate::residual_policy`]; plain device, eval mode):
    /// the robot gets it once with the encoder. `None` (the default) for every
    /// method whose exported actor drives alone.
    fn base_actor(&self) -> Option<Actor> {
        None
    }

    /// Adds every network, target network, optimizer state and counter to
    /// `writer` (all tensors under this method's own prefixes).
    ///
    /// # Errors
    ///
    /// A [`LearnError`] if a tensor cannot be read.
    fn save(&self, writer: &mut CheckpointWriter) -> Result<(), LearnError>;

    /// The learned critic's value of the current policy's plan at each
    /// transition's state, `Qbar_1(s, a_{t-1}, pi(s))`, with eval-mode
    /// networks (running batch-norm statistics), for figures; `None` for a
    /// method without a critic (the default).
    ///
    /// # Errors
    ///
    /// A [`LearnError`] naming what is wrong with the transitions.
    fn critic_values(&self, transitions: &[&Transition]) -> Result<Option<Vec<f32>>, LearnError> {
        let _ = transitions;
        Ok(None)
    }

    /// Restores what [`Method::save`] wrote, so that the next update is
    /// bit-for-bit the one an uninterrupted run would have done.
    ///
    /// # Errors
    ///
    /// A [`LearnError`] naming the missing or mismatched tensor.
    fn load(&mut self, checkpoint: &Checkpoint) -> Result<(), LearnError>;
}

/// The policy the robot drives with `method`'s current actor: the frozen
/// `encoder`, the exported actor and the method's residual base (if any),
/// on `device` in eval mode, with its architecture (the exported header's).
/// The robot starts with it (FastRLAP's fresh actor and Residual RL's
/// residual policy are not `--init`'s policy) and the final
/// `policy.safetensors` is it.
///
/// # Errors
///
/// As [`Method::export_actor`] and [`ActorWeights::load_actor`].
pub fn method_policy(
    method: &dyn Method,
    encoder: Encoder,
    device: &Device,
) -> Result<(Policy, PolicyConfig), LearnError> {
    let (actor, config) = method.export_actor()?.load_actor(device)?;
    let policy = Policy {
        encoder,
        actor,
        base: method.base_actor(),
    };
    Ok((policy, config))
}
