//! The interface every controller (learned policy or baseline) implements,
//! and what it is given each control step.

use nalgebra::Vector2;
use selfi_core::constants::TRACK_LENGTH;
use selfi_core::{Action, CameraFrame, Observation, Pose2};
use serde::{Deserialize, Serialize};

use crate::pedestrian_tracks::PedestrianTrack;

/// Ground-truth quantities only the `*` baselines may use (SPEC S2.6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Privileged {
    /// Ground-truth goal-node pose in the ground-truth robot frame.
    pub local_goal_gt: Pose2,
}

/// Everything a controller sees at one control step.
///
/// Built by [`crate::NavigationStack::update`]; poses are estimates from the
/// localizer unless stated otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlInput {
    /// The robot's observation of this step.
    pub observation: Observation,
    /// Estimated robot pose `T` in the map frame.
    pub pose: Pose2,
    /// Current node `i_c`.
    pub current_node: usize,
    /// Goal node index `i_c + 1 (mod L)`.
    pub goal_index: usize,
    /// Goal image `I^g` of the goal node.
    pub goal_image: CameraFrame,
    /// Estimated local goal pose `g = T^{-1} T_g` (goal node in the robot frame).
    pub local_goal: Pose2,
    /// Estimated static-obstacle points in the robot frame (m).
    pub point_cloud: Vec<Vector2<f32>>,
    /// Pedestrian tracks in the robot frame (see [`crate::TrackBuffer::tracks`]).
    pub pedestrian_tracks: Vec<PedestrianTrack>,
    /// The robot's poses at steps `t-7 .. t` in the robot frame, oldest first.
    pub robot_past: [Pose2; TRACK_LENGTH],
    /// The command executed at the previous step.
    pub previous_action: Action,
    /// Ground-truth data, present only where ground truth exists (simulator);
    /// for `*` baselines only.
    pub privileged: Option<Privileged>,
}

/// A policy that turns a [`ControlInput`] into a velocity command.
pub trait Controller {
    /// Short name for logs and tables (e.g. `"sampling-planner*"`).
    fn name(&self) -> &str;

    /// Forget any per-episode state.
    fn reset(&mut self);

    /// The command for this step.
    fn act(&mut self, input: &ControlInput) -> Action;
}
