//! What the pedestrians know about the robot during one sub-step.

use nalgebra::{Point2, Vector2};

/// The robot as the crowd sees it: a non-cooperating ORCA agent (the
/// pedestrians take full responsibility for avoiding it) and a hard disc of
/// radius [`selfi_core::constants::ROBOT_BODY_RADIUS`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotAgent {
    /// Centre of the robot body in the world frame (m).
    pub position: Point2<f32>,
    /// Velocity of the centre in the world frame (m/s).
    pub velocity: Vector2<f32>,
}
