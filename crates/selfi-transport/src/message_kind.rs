//! The `kind` of a wire message: which of the four runtime messages it
//! carries, and so which way it flows.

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
}

impl MessageKind {
    /// Every kind.
    pub const ALL: [MessageKind; 4] = [
        MessageKind::Transition,
        MessageKind::RobotStatus,
        MessageKind::ActorWeights,
        MessageKind::LearnerStatus,
    ];

    /// The metadata value.
    pub fn name(self) -> &'static str {
        match self {
            MessageKind::Transition => "transition",
            MessageKind::RobotStatus => "robot_status",
            MessageKind::ActorWeights => "actor_weights",
            MessageKind::LearnerStatus => "learner_status",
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
