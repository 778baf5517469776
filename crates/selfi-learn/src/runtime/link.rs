//! The robot and learner roles talk through a `Link` (SPEC S12): a trait
//! pair, one per role, that knows nothing about what runs on either side.
//!
//! - [`RobotLink`]: the robot sends [`Transition`]s and [`RobotStatus`]
//!   messages and receives [`LearnerMessage`]s (versioned actor weights,
//!   learner status).
//! - [`LearnerLink`]: the learner receives [`RobotMessage`]s and publishes
//!   weights and its status.
//!
//! **Validation on receipt.** Every implementation checks each message it
//! receives with [`crate::runtime::message_validation`] (schema version,
//! lengths, finite values, bounds, sizes, stale weights) before handing it
//! out. A bad message is counted in [`LinkStats`], logged with
//! `tracing::warn!` and dropped; receiving never panics on message content.
//!
//! **Implementations.** [`crate::runtime::in_process`] is the embedded
//! default (std channels, both roles in one process). The networked one is
//! in its own crate so that `selfi-learn` stays free of it:
//! `selfi_transport::zenoh_link` publishes [`crate::runtime::messages`]
//! values as safetensors buffers on key expressions namespaced by fleet
//! (`selfi/<fleet>/<robot_id>/transitions`, `.../status`,
//! `selfi/<fleet>/policy/actor`, `selfi/<fleet>/learner/status`), checks
//! a size limit before deserialising, runs the same validation on receipt,
//! and watches liveliness tokens; its robot end keeps every transition in a
//! bounded, crash-safe spool until the learner acknowledges it durable, and
//! sends again what a learner that was away or restarted lacks.
//! [`crate::runtime::robot_run`] and [`crate::runtime::learner_run`] run
//! each role alone over any link; the delivery methods
//! ([`RobotLink::deliver_all`], [`LearnerLink::acknowledge_durable`],
//! [`LearnerLink::resume_delivery`], [`LearnerLink::finish`]) do nothing
//! on a link that cannot lose messages, such as the in-process one.

use std::collections::BTreeMap;
use std::time::Duration;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::online::Transition;
use crate::runtime::message_validation::Rejection;
use crate::runtime::messages::{
    LearnerMessage, LearnerStatus, RobotMessage, RobotStatus, WeightsMessage,
};

/// A link that can no longer carry messages.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum LinkError {
    /// The other side is gone (its end was dropped, or the connection lost).
    #[error("the {peer} is disconnected")]
    Disconnected {
        /// `"robot"` or `"learner"`.
        peer: &'static str,
    },
}

/// Message counters of one end of a link.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkStats {
    /// Messages sent.
    pub sent: u64,
    /// Messages received and accepted.
    pub received: u64,
    /// Messages received and dropped.
    pub dropped: u64,
    /// Dropped messages by [`Rejection::kind`].
    pub dropped_by_kind: BTreeMap<String, u64>,
}

impl LinkStats {
    /// Counts, and logs with `tracing::warn!`, a message dropped on receipt.
    pub fn drop_message(&mut self, role: &'static str, what: &str, rejection: &Rejection) {
        self.dropped += 1;
        *self
            .dropped_by_kind
            .entry(rejection.kind().to_string())
            .or_default() += 1;
        tracing::warn!(
            "{role}: dropped a bad {what} message ({rejection}); {} dropped so far",
            self.dropped
        );
    }
}

/// The robot's end of a link.
pub trait RobotLink: Send {
    /// Sends a transition to the learner.
    ///
    /// # Errors
    ///
    /// [`LinkError::Disconnected`] if the learner is gone.
    fn send_transition(&mut self, transition: Transition) -> Result<(), LinkError>;

    /// Sends a status (and schedule tick) to the learner.
    ///
    /// # Errors
    ///
    /// [`LinkError::Disconnected`] if the learner is gone.
    fn send_status(&mut self, status: RobotStatus) -> Result<(), LinkError>;

    /// The next valid message from the learner, waiting at most `timeout`
    /// (`None` on timeout). Invalid messages are dropped and counted.
    ///
    /// # Errors
    ///
    /// [`LinkError::Disconnected`] if the learner is gone and nothing is queued.
    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<LearnerMessage>, LinkError>;

    /// Every valid message already received, without waiting.
    ///
    /// # Errors
    ///
    /// [`LinkError::Disconnected`] if the learner is gone and nothing is queued.
    fn poll(&mut self) -> Result<Vec<LearnerMessage>, LinkError>;

    /// Waits, at most `timeout`, until the learner has everything this
    /// robot sent; returns how many transitions it still lacks (default:
    /// `0`, a link that cannot lose messages).
    fn deliver_all(&mut self, timeout: Duration) -> u64 {
        let _ = timeout;
        0
    }

    /// Message counters.
    fn stats(&self) -> &LinkStats;
}

/// The learner's end of a link.
pub trait LearnerLink: Send {
    /// The next valid message from any robot, waiting at most `timeout`
    /// (`None` on timeout). Invalid messages are dropped and counted.
    ///
    /// # Errors
    ///
    /// [`LinkError::Disconnected`] if every robot is gone and nothing is queued.
    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<RobotMessage>, LinkError>;

    /// Publishes actor weights to the robots.
    ///
    /// # Errors
    ///
    /// [`LinkError::Disconnected`] if no robot can receive them.
    fn publish_weights(&mut self, weights: WeightsMessage) -> Result<(), LinkError>;

    /// Publishes the learner's progress.
    ///
    /// # Errors
    ///
    /// [`LinkError::Disconnected`] if no robot can receive it.
    fn publish_status(&mut self, status: LearnerStatus) -> Result<(), LinkError>;

    /// Tells the robots that their first `transitions[robot_id]`
    /// transitions are durable (in a checkpoint, or in the buffer of a
    /// learner that keeps none), so they may forget them (default: nothing).
    fn acknowledge_durable(&mut self, transitions: &BTreeMap<u32, u64>) {
        let _ = transitions;
    }

    /// A resumed learner holds the first `transitions[robot_id]`
    /// transitions of each robot: expect the next ones (default: nothing).
    fn resume_delivery(&mut self, transitions: &BTreeMap<u32, u64>) {
        let _ = transitions;
    }

    /// The learner is done: tell every robot what it has (default: nothing).
    fn finish(&mut self) {}

    /// Message counters.
    fn stats(&self) -> &LinkStats;
}
