//! Physical constants shared by every part of the system (paper values).

/// Control period of the policy, `dt` (default: `1/3` s, i.e. 3 Hz as on the paper's robot).
pub const CONTROL_DT: f32 = 1.0 / 3.0;

/// Physics sub-steps inside one control step (default: `10`, i.e. 1/30 s each).
pub const PHYSICS_SUBSTEPS: usize = 10;

/// Radius of the robot's physical body used for contacts (default: `0.3` m).
pub const ROBOT_BODY_RADIUS: f32 = 0.3;

/// Footprint radius with margin `r_r` used by rewards and metrics (default: `0.5` m).
pub const FOOTPRINT_RADIUS: f32 = 0.5;

/// Intimate-distance threshold `0.5 + r_r` between robot and pedestrian centres (m).
pub const INTIMATE_DISTANCE: f32 = 0.5 + FOOTPRINT_RADIUS;

/// Near-collision threshold: robot centre to static obstacle surface, body radius + 0.1 m (m).
pub const NEAR_COLLISION_DISTANCE: f32 = ROBOT_BODY_RADIUS + 0.1;

/// Radius of a pedestrian's body (default: `0.25` m).
pub const PEDESTRIAN_RADIUS: f32 = 0.25;

/// Height of a pedestrian (default: `1.7` m).
pub const PEDESTRIAN_HEIGHT: f32 = 1.7;

/// Length of the action sequence `tau` and of the prediction horizon `H` (default: `8`).
pub const HORIZON: usize = 8;

/// Length of the pedestrian and robot track history (default: `8` steps).
pub const TRACK_LENGTH: usize = 8;

/// Reference speed used for `t* = l / 0.5` in STL (m/s).
pub const REFERENCE_SPEED: f32 = 0.5;
