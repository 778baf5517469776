//! Every message between the robot and the learner (SPEC S12), in one place.
//!
//! Transitions and robot status flow robot → learner; versioned actor
//! weights and learner status flow learner → robot. Every message carries
//! [`SCHEMA_VERSION`]; a receiver refuses any other version (see
//! [`crate::runtime::message_validation`]).
//!
//! **Key expressions** (for a networked [`crate::runtime::link`]
//! implementation such as Zenoh): [`keys::transitions`] =
//! `selfi/<robot_id>/transitions`, [`keys::status`] = `selfi/<robot_id>/status`,
//! [`keys::ACTOR`] = `selfi/policy/actor`, [`keys::LEARNER_STATUS`] =
//! `selfi/learner/status`. The in-process link passes the values themselves.

use serde::{Deserialize, Serialize};

use crate::online::{ActorWeights, Transition};

/// Version of the message schema. Bump it whenever a message type or the
/// meaning of a field changes; receivers drop messages of another version.
pub const SCHEMA_VERSION: u32 = 1;

/// Key expressions of a networked transport (SPEC S12).
pub mod keys {
    /// Actor weights published by the learner, for every robot.
    pub const ACTOR: &str = "selfi/policy/actor";
    /// Progress of the learner (which robot step it has processed).
    pub const LEARNER_STATUS: &str = "selfi/learner/status";

    /// Transitions streamed by robot `robot_id`.
    pub fn transitions(robot_id: u32) -> String {
        format!("selfi/{robot_id}/transitions")
    }

    /// Status of robot `robot_id`.
    pub fn status(robot_id: u32) -> String {
        format!("selfi/{robot_id}/status")
    }
}

/// One online transition, robot → learner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransitionMessage {
    /// [`SCHEMA_VERSION`] of the sender.
    pub schema_version: u32,
    /// The transition (its `robot_id` names the sender).
    pub transition: Transition,
}

impl TransitionMessage {
    /// Wraps `transition` with this build's schema version.
    pub fn new(transition: Transition) -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            transition,
        }
    }
}

/// Where a robot is, robot → learner, sent once per control step.
///
/// `steps` is also the clock of the deterministic schedule: a status with
/// `steps = n` says that the robot has completed `n` control steps and that
/// every transition of steps `< n - 1` it will ever send has been sent
/// before this message (the transition of step `n - 1` waits for the
/// feature of step `n`, and precedes the status of step `n` too).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotStatus {
    /// [`SCHEMA_VERSION`] of the sender.
    pub schema_version: u32,
    /// The robot.
    pub robot_id: u32,
    /// Control steps completed.
    pub steps: u64,
    /// Version of the actor the robot drives with.
    pub actor_version: u64,
    /// Completed laps.
    pub laps: u32,
    /// Interventions so far.
    pub interventions: u32,
    /// Robot time since the start of the run (s).
    pub robot_time: f32,
    /// The run is over: no more transitions will come from this robot.
    pub finished: bool,
}

/// Robot → learner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RobotMessage {
    /// A transition for the replay buffer (boxed: it is much larger than a status).
    Transition(Box<TransitionMessage>),
    /// A status (and schedule tick).
    Status(RobotStatus),
}

impl RobotMessage {
    /// Schema version the sender stamped.
    pub fn schema_version(&self) -> u32 {
        match self {
            RobotMessage::Transition(t) => t.schema_version,
            RobotMessage::Status(s) => s.schema_version,
        }
    }
}

/// Actor weights, learner → robot.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightsMessage {
    /// [`SCHEMA_VERSION`] of the sender.
    pub schema_version: u32,
    /// The robot step (status `steps`) the learner was processing when it
    /// published these weights: the deterministic schedule uses it to decide
    /// from which robot step on they may be used.
    pub learner_step: u64,
    /// Versioned safetensors blob of the actor.
    pub weights: ActorWeights,
}

impl WeightsMessage {
    /// Wraps `weights` published while processing robot step `learner_step`.
    pub fn new(weights: ActorWeights, learner_step: u64) -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            learner_step,
            weights,
        }
    }
}

/// Where the learner is, learner → robot, sent after each robot status it
/// has processed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct LearnerStatus {
    /// [`SCHEMA_VERSION`] of the sender.
    pub schema_version: u32,
    /// The robot `steps` of the last status processed (all updates it
    /// prescribes are done and their weights published before this message).
    pub processed_steps: u64,
    /// Gradient updates done.
    pub updates: u64,
    /// Version of the newest weights published.
    pub latest_version: u64,
}

impl LearnerStatus {
    /// A status with this build's schema version.
    pub fn new(processed_steps: u64, updates: u64, latest_version: u64) -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            processed_steps,
            updates,
            latest_version,
        }
    }
}

/// Learner → robot.
#[derive(Debug, Clone, PartialEq)]
pub enum LearnerMessage {
    /// New actor weights.
    Weights(WeightsMessage),
    /// Learner progress.
    Status(LearnerStatus),
}

impl LearnerMessage {
    /// Schema version the sender stamped.
    pub fn schema_version(&self) -> u32 {
        match self {
            LearnerMessage::Weights(w) => w.schema_version,
            LearnerMessage::Status(s) => s.schema_version,
        }
    }
}
