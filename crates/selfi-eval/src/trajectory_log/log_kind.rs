//! The two kinds of trajectory log, named by the header and implemented by
//! the record types.

use serde::{Deserialize, Serialize};

/// What the records of a log are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogKind {
    /// One [`super::StepRecord`] per control step of a robot run.
    Robot,
    /// One [`super::PedestrianFrame`] per control step of the run without the robot.
    Counterfactual,
}

impl std::fmt::Display for LogKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LogKind::Robot => "robot",
            LogKind::Counterfactual => "counterfactual",
        })
    }
}
