//! The `kind` of a wire message: which of the four runtime messages it
//! carries, or the link's own acknowledgement, and so which way it flows.

use std::fmt;

/// Which message a buffer carries (metadata `kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MessageKind {
    /// A transition, robot → learner (`transition`).
    Transition,
    /// A robot status, robot → learner (`robot_status`).
    RobotStatus,
    /// Actor weights, learner → robot (`actor_weights`).
    ActorWeights,
    /// A learner status, learner → robot (`learner_status`).
    LearnerStatus,
    /// The learner's acknowledgement of one robot's transitions, learner →
    /// robot (`transition_ack`; a link message, not a runtime one: see
    /// [`crate::TransitionAck`]).
    TransitionAck,
}

impl MessageKind {
    /// Every kind.
    pub const ALL: [MessageKind; 5] = [
        MessageKind::Transition,
        MessageKind::RobotStatus,
        MessageKind::ActorWeights,
        MessageKind::LearnerStatus,
        MessageKind::TransitionAck,
    ];

    /// The metadata value.
    pub fn name(self) -> &'static str {
        match self {
            MessageKind::Transition => "transition",
            MessageKind::RobotStatus => "robot_status",
            MessageKind::ActorWeights => "actor_weights",
            MessageKind::LearnerStatus => "learner_status",
            MessageKind::TransitionAck => "transition_ack",
        }
    }

    /// The kind whose metadata value is `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether a robot sends it (and so its metadata names the robot).
    pub fn from_robot(self) -> bool {
        matches!(self, MessageKind::Transition | MessageKind::RobotStatus)
    }

    /// Whether its metadata carries `robot_id`: the sender for a robot's
    /// messages, the robot addressed for a `transition_ack`.
    pub fn names_robot(self) -> bool {
        self.from_robot() || self == MessageKind::TransitionAck
    }
}

impl fmt::Display for MessageKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for k in MessageKind::ALL {
            assert_eq!(MessageKind::from_name(k.name()), Some(k));
        }
        assert_eq!(MessageKind::from_name("Transition"), None);
    }
}
