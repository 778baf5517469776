//! The interface every robot (simulated or real) offers to the layers above.

use crate::{Action, GroundTruth, Observation, Pose2};

/// Errors a robot can report.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// The command contained a non-finite value.
    #[error("invalid command: {0}")]
    InvalidCommand(String),
    /// The requested placement is not free space.
    #[error("cannot place the robot at ({x:.2}, {y:.2}): {reason}")]
    InvalidPlacement {
        /// x (m)
        x: f32,
        /// y (m)
        y: f32,
        /// why
        reason: String,
    },
    /// The robot's hardware or link failed.
    #[error("robot failure: {0}")]
    Hardware(String),
}

/// A differential-drive robot stepped at the control rate.
///
/// One call to [`Robot::step`] executes a command for one control period
/// ([`crate::constants::CONTROL_DT`]) and returns the sensor observation.
pub trait Robot {
    /// Start a new episode from `seed` with the robot at its start pose.
    fn reset(&mut self, seed: u64) -> Result<Observation, RobotError>;

    /// Execute `action` for one control period.
    fn step(&mut self, action: Action) -> Result<Observation, RobotError>;

    /// Ground truth of the last step, if this robot has it (simulator,
    /// motion capture). Real robots without external tracking return `None`.
    fn ground_truth(&self) -> Option<&GroundTruth>;

    /// Render the camera image the robot would see at a given world pose,
    /// without changing the state (used to record topological-map goal
    /// images). `None` if the robot cannot do that (real robots record goal
    /// images while driving instead).
    fn render_at(&self, _pose: &Pose2) -> Option<crate::CameraFrame> {
        None
    }
}
