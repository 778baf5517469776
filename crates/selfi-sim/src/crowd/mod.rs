//! Pedestrians (SPEC S2.4): scripted routes, ORCA avoidance (`dodgy_2d`) of
//! each other, of static geometry and of the robot (seen with a reaction
//! time, by some only once it is close), bounded acceleration, with hard
//! non-overlap constraints at every physics sub-step.

mod crowd_config;
mod crowd_sim;
mod orca_obstacles;
mod pedestrian;
mod robot_agent;
mod route_follower;
mod spawn_schedule;

pub use crowd_config::CrowdConfig;
pub use crowd_sim::{ATTENTION_RNG_STREAM, CROWD_RNG_STREAM, Crowd};
pub use orca_obstacles::{OrcaObstacles, push_out_of_static};
pub use pedestrian::{Pedestrian, YieldState};
pub use robot_agent::RobotAgent;
pub use route_follower::RouteFollower;
pub use spawn_schedule::{PedestrianPlan, spawn_schedule};
