//! The ground-truth channel: what only metrics, the scripted teleoperator
//! and privileged (`*`) baselines may read.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::{Action, Pose2};

/// What the robot touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ContactKind {
    /// A static obstacle (wall, glass, furniture, small object).
    Static,
    /// A pedestrian.
    Pedestrian,
}

/// Ground-truth state of one pedestrian.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PedestrianState {
    /// Stable identity within the scenario.
    pub id: u32,
    /// Centre position in the world frame (m).
    pub position: Vector2<f32>,
    /// Velocity in the world frame (m/s).
    pub velocity: Vector2<f32>,
}

/// Ground truth after a control step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Time since reset (s).
    pub time: f32,
    /// Robot pose in the world frame.
    pub robot_pose: Pose2,
    /// Measured (lagged) body velocity of the robot.
    pub robot_velocity: Action,
    /// Command actually applied to the motors this step (after delay).
    pub applied_command: Action,
    /// Pedestrians present in the scene.
    pub pedestrians: Vec<PedestrianState>,
    /// Contacts that were active at any sub-step of this step.
    pub contacts: Vec<ContactKind>,
    /// Whether the robot centre is on uneven floor.
    pub on_uneven_floor: bool,
    /// Distance from the robot centre to the nearest pedestrian centre (m), if any.
    pub nearest_pedestrian: Option<f32>,
    /// Distance from the robot centre to the nearest static obstacle surface (m).
    pub nearest_static: f32,
}
