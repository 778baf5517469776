//! One row of the dataset as typed Rust values (unpadded).
//!
//! The writer pads a [`DatasetStep`] into the fixed-size tensors of a chunk
//! ([`crate::Chunk::push`]); the reader gives it back ([`crate::Chunk::row`]).
//! Frames are the robot's, in the robot frame unless a field says otherwise;
//! see `docs/formats/dataset.md` for which instant each field describes.

use selfi_core::{Action, Events};
use selfi_eval::intervention::InterventionTrigger;
use selfi_nav::RewardTerms;

use crate::dataset_format::TRACK_LENGTH;

/// One pedestrian track (see [`selfi_nav::PedestrianTrack`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackRow {
    /// Detector track id.
    pub id: u32,
    /// Positions at `t-7 .. t` in the current robot frame, oldest first (m).
    pub positions: [[f32; 2]; TRACK_LENGTH],
    /// Whether each slot holds a detection.
    pub valid: [bool; TRACK_LENGTH],
}

/// Ground truth at `s_t`, for analysis only (never a policy input).
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruthRow {
    /// Robot pose `(x, y, theta)` in the world frame (m, m, rad).
    pub pose: [f32; 3],
    /// Measured body velocity `(v, omega)` (m/s, rad/s).
    pub velocity: [f32; 2],
    /// Pedestrians `(x, y, vx, vy)` in the world frame, nearest first (m, m/s).
    pub pedestrians: Vec<[f32; 4]>,
    /// Robot centre to the nearest static surface (m, capped by the simulator).
    pub nearest_static: f32,
}

/// One control step of one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetStep {
    /// Episode id.
    pub episode: u32,
    /// Step index within the episode.
    pub step: u32,
    /// Camera frame of `s_t`, `6 x H x H` bytes (CHW, see [`selfi_core::CameraFrame`]).
    pub frame: Vec<u8>,
    /// Executed command `a_t`.
    pub action: Action,
    /// Command executed at `t - 1`.
    pub prev_action: Action,
    /// Visual-odometry pose `(x, y, theta)` in the odometry frame (m, m, rad).
    pub odom_pose: [f32; 3],
    /// Visual-odometry session.
    pub odom_session: u32,
    /// Localized pose estimate `(x, y, theta)` in the map frame (m, m, rad).
    pub pose_estimate: [f32; 3],
    /// Estimated local goal `(x, y, theta)` in the robot frame (m, m, rad).
    pub local_goal: [f32; 3],
    /// Goal node index.
    pub goal_index: u32,
    /// Ground-truth local goal `(x, y, theta)` (m, m, rad).
    pub local_goal_gt: [f32; 3],
    /// Live point-cloud estimate (m), at most [`crate::CLOUD_CAPACITY`] points.
    pub cloud: Vec<[f32; 2]>,
    /// Reconstruction point cloud (m), at most [`crate::CLOUD_CAPACITY`] points.
    pub recon_cloud: Vec<[f32; 2]>,
    /// Pedestrian tracks, nearest first, at most [`crate::TRACK_CAPACITY`].
    pub tracks: Vec<TrackRow>,
    /// Robot poses at `t-7 .. t` in the current robot frame (m, m, rad).
    pub robot_past: [[f32; 3]; TRACK_LENGTH],
    /// Online reward of the transition, with `d_h`.
    pub reward: RewardTerms,
    /// Events of the step.
    pub events: Events,
    /// MDP termination (never, in a continuing task).
    pub terminated: bool,
    /// Truncation: do not bootstrap from the next row.
    pub truncated: bool,
    /// Driven by the teleoperator.
    pub teleoperated: bool,
    /// Intervention triggered at this step.
    pub intervention: Option<InterventionTrigger>,
    /// Ground truth at `s_t`.
    pub ground_truth: GroundTruthRow,
}

/// Code of an intervention trigger in the `intervention` tensor.
pub fn intervention_code(trigger: Option<InterventionTrigger>) -> u8 {
    match trigger {
        None => 0,
        Some(InterventionTrigger::Collision) => 1,
        Some(InterventionTrigger::Stuck) => 2,
        Some(InterventionTrigger::OffRoute) => 3,
        Some(InterventionTrigger::PedestrianContact) => 4,
        Some(InterventionTrigger::StuckInContact) => 5,
    }
}

/// The trigger of an `intervention` code; `Err` for an unknown code.
pub fn intervention_from_code(code: u8) -> Result<Option<InterventionTrigger>, u8> {
    match code {
        0 => Ok(None),
        1 => Ok(Some(InterventionTrigger::Collision)),
        2 => Ok(Some(InterventionTrigger::Stuck)),
        3 => Ok(Some(InterventionTrigger::OffRoute)),
        4 => Ok(Some(InterventionTrigger::PedestrianContact)),
        5 => Ok(Some(InterventionTrigger::StuckInContact)),
        other => Err(other),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervention_codes_round_trip() {
        for t in [
            None,
            Some(InterventionTrigger::Collision),
            Some(InterventionTrigger::Stuck),
            Some(InterventionTrigger::OffRoute),
            Some(InterventionTrigger::PedestrianContact),
            Some(InterventionTrigger::StuckInContact),
        ] {
            assert_eq!(intervention_from_code(intervention_code(t)), Ok(t));
        }
        assert_eq!(intervention_from_code(6), Err(6));
    }
}
