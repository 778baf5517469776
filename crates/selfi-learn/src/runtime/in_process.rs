//! The embedded default [`crate::runtime::link`]: both roles in one
//! process, connected by std channels (one command runs both).
//!
//! Messages are moved, not serialised; each end validates what it receives
//! exactly as a networked link would. Channels are FIFO, so the order in
//! which one side sends is the order in which the other receives — what the
//! deterministic schedule of [`crate::runtime::update_schedule`] builds on.
//! Several robots may share one learner ([`in_process_fleet`]):
//! their transitions interleave on one queue and weights go to every robot.

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::time::Duration;

use crate::online::Transition;
use crate::runtime::link::{LearnerLink, LinkError, LinkStats, RobotLink};
use crate::runtime::message_validation::{
    MessageLimits, validate_learner_message, validate_robot_message,
};
use crate::runtime::messages::{
    LearnerMessage, LearnerStatus, RobotMessage, RobotStatus, TransitionMessage, WeightsMessage,
};

/// The robot's end of an in-process link.
#[derive(Debug)]
pub struct InProcessRobotLink {
    to_learner: Sender<RobotMessage>,
    from_learner: Receiver<LearnerMessage>,
    limits: MessageLimits,
    newest_weights: Option<u64>,
    stats: LinkStats,
}

/// The learner's end of an in-process link.
#[derive(Debug)]
pub struct InProcessLearnerLink {
    from_robots: Receiver<RobotMessage>,
    to_robots: Vec<Sender<LearnerMessage>>,
    limits: MessageLimits,
    stats: LinkStats,
}

/// A learner end with one robot connected.
pub fn in_process_link(limits: MessageLimits) -> (InProcessRobotLink, InProcessLearnerLink) {
    let (mut robots, learner) = in_process_fleet(limits, 1);
    (robots.pop().expect("one robot"), learner)
}

/// A learner end with `robots` robots connected. When every robot end is
/// dropped, the learner's `recv_timeout` reports [`LinkError::Disconnected`].
pub fn in_process_fleet(
    limits: MessageLimits,
    robots: usize,
) -> (Vec<InProcessRobotLink>, InProcessLearnerLink) {
    let (to_learner, from_robots) = mpsc::channel();
    let mut to_robots = Vec::with_capacity(robots);
    let robot_ends = (0..robots)
        .map(|_| {
            let (to_robot, from_learner) = mpsc::channel();
            to_robots.push(to_robot);
            InProcessRobotLink {
                to_learner: to_learner.clone(),
                from_learner,
                limits,
                newest_weights: None,
                stats: LinkStats::default(),
            }
        })
        .collect();
    let learner = InProcessLearnerLink {
        from_robots,
        to_robots,
        limits,
        stats: LinkStats::default(),
    };
    (robot_ends, learner)
}

impl InProcessLearnerLink {
    /// Hangs up on every robot: their next receive reports
    /// [`LinkError::Disconnected`] at once instead of waiting out a timeout
    /// (what a learner role that failed does, so the run ends with its error).
    pub fn close(&mut self) {
        self.to_robots.clear();
    }

    /// Sends `message` to every robot as is (no check on this side): for
    /// bridges and for tests of the robot's validation.
    ///
    /// # Errors
    ///
    /// [`LinkError::Disconnected`] if no robot is connected.
    pub fn publish_raw(&mut self, message: LearnerMessage) -> Result<(), LinkError> {
        self.to_robots.retain(|tx| tx.send(message.clone()).is_ok());
        if self.to_robots.is_empty() {
            return Err(LinkError::Disconnected { peer: "robot" });
        }
        self.stats.sent += 1;
        Ok(())
    }

    /// Validates a received message; `None` if it was dropped.
    fn accept(&mut self, message: RobotMessage) -> Option<RobotMessage> {
        match validate_robot_message(&message, &self.limits) {
            Ok(()) => {
                self.stats.received += 1;
                Some(message)
            }
            Err(rejection) => {
                let what = match message {
                    RobotMessage::Transition(_) => "transition",
                    RobotMessage::Status(_) => "robot status",
                };
                self.stats.drop_message("learner", what, &rejection);
                None
            }
        }
    }
}

impl LearnerLink for InProcessLearnerLink {
    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<RobotMessage>, LinkError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.from_robots.recv_timeout(left) {
                Ok(m) => {
                    if let Some(m) = self.accept(m) {
                        return Ok(Some(m));
                    }
                }
                Err(RecvTimeoutError::Timeout) => return Ok(None),
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(LinkError::Disconnected { peer: "robot" });
                }
            }
        }
    }

    fn publish_weights(&mut self, weights: WeightsMessage) -> Result<(), LinkError> {
        self.publish_raw(LearnerMessage::Weights(weights))
    }

    fn publish_status(&mut self, status: LearnerStatus) -> Result<(), LinkError> {
        self.publish_raw(LearnerMessage::Status(status))
    }

    fn stats(&self) -> &LinkStats {
        &self.stats
    }
}

impl InProcessRobotLink {
    /// Sends `message` as is (no check on this side): for bridges and for
    /// tests of the learner's validation.
    ///
    /// # Errors
    ///
    /// [`LinkError::Disconnected`] if the learner is gone.
    pub fn send_raw(&mut self, message: RobotMessage) -> Result<(), LinkError> {
        self.to_learner
            .send(message)
            .map_err(|_| LinkError::Disconnected { peer: "learner" })?;
        self.stats.sent += 1;
        Ok(())
    }

    /// Treats weights of `version` and older as already received (the
    /// robot's initial actor), so that they are dropped as stale.
    pub fn with_initial_version(mut self, version: u64) -> Self {
        self.newest_weights = Some(version);
        self
    }

    fn accept(&mut self, message: LearnerMessage) -> Option<LearnerMessage> {
        match validate_learner_message(&message, self.newest_weights, &self.limits) {
            Ok(()) => {
                if let LearnerMessage::Weights(w) = &message {
                    self.newest_weights = Some(w.weights.version);
                }
                self.stats.received += 1;
                Some(message)
            }
            Err(rejection) => {
                let what = match message {
                    LearnerMessage::Weights(_) => "weights",
                    LearnerMessage::Status(_) => "learner status",
                };
                self.stats.drop_message("robot", what, &rejection);
                None
            }
        }
    }
}

impl RobotLink for InProcessRobotLink {
    fn send_transition(&mut self, transition: Transition) -> Result<(), LinkError> {
        self.send_raw(RobotMessage::Transition(Box::new(TransitionMessage::new(
            transition,
        ))))
    }

    fn send_status(&mut self, status: RobotStatus) -> Result<(), LinkError> {
        self.send_raw(RobotMessage::Status(status))
    }

    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<LearnerMessage>, LinkError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.from_learner.recv_timeout(left) {
                Ok(m) => {
                    if let Some(m) = self.accept(m) {
                        return Ok(Some(m));
                    }
                }
                Err(RecvTimeoutError::Timeout) => return Ok(None),
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(LinkError::Disconnected { peer: "learner" });
                }
            }
        }
    }

    fn poll(&mut self) -> Result<Vec<LearnerMessage>, LinkError> {
        let mut out = Vec::new();
        loop {
            match self.from_learner.try_recv() {
                Ok(m) => out.extend(self.accept(m)),
                Err(TryRecvError::Empty) => return Ok(out),
                Err(TryRecvError::Disconnected) if !out.is_empty() => return Ok(out),
                Err(TryRecvError::Disconnected) => {
                    return Err(LinkError::Disconnected { peer: "learner" });
                }
            }
        }
    }

    fn stats(&self) -> &LinkStats {
        &self.stats
    }
}
