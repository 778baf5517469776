//! Shared vocabulary of SELFI-rs.
//!
//! Everything above the simulator (navigation, learning, evaluation) is
//! written against the types and traits of this crate, so that a real robot
//! can replace the embedded simulator (`selfi-sim`) without touching them.
//!
//! Conventions: SI units and radians everywhere; the robot frame has `x`
//! forward, `y` to the left, `theta` counter-clockwise.

pub mod action;
pub mod constants;
pub mod ground_truth;
pub mod observation;
pub mod pose;
pub mod robot;

pub use action::{Action, ActionBounds};
pub use ground_truth::{ContactKind, GroundTruth, PedestrianState};
pub use observation::{
    CameraFrame, DepthScan, Events, ImuReading, MarkerDetection, Observation, OdometryReading,
    PedestrianDetection,
};
pub use pose::{Pose2, pose_from_xyt, pose_theta, pose_xyt, relative_pose};
pub use robot::{Robot, RobotError};
