//! Navigation stack of SELFI-rs: topological map, AR-marker localization,
//! goal selection, perception estimates (point cloud, pedestrian tracks and
//! prediction), the online reward, the controller interface and the
//! sampling-planner baseline.
//!
//! Written against `selfi-core` only, so a real robot can replace the
//! simulator underneath.

pub mod bumper_memory;
pub mod controller;
pub mod error;
pub mod goal_selection;
pub mod localization;
pub mod map_recorder;
pub mod navigation_stack;
pub mod online_reward;
pub mod pedestrian_prediction;
pub mod pedestrian_tracks;
pub mod point_cloud;
pub mod sampling_planner;
#[cfg(test)]
mod test_fixtures;
pub mod topological_map;
pub mod unicycle;

pub use bumper_memory::{BumperMemory, BumperMemoryConfig};
pub use controller::{ControlInput, Controller, Privileged};
pub use error::NavError;
pub use goal_selection::{GoalTracker, GoalTrackerConfig};
pub use localization::{MarkerLocalizer, MarkerLocalizerConfig};
pub use map_recorder::{MapRecorder, MapRecorderConfig};
pub use navigation_stack::{NavigationStack, NavigationStackConfig};
pub use online_reward::{OnlineReward, OnlineRewardConfig, RewardTerms};
pub use pedestrian_prediction::{ConstantVelocity, ConstantVelocityConfig, PedestrianPredictor};
pub use pedestrian_tracks::{PedestrianTrack, TrackBuffer, TrackBufferConfig};
pub use point_cloud::{PointCloudEstimator, PointCloudEstimatorConfig, min_distance};
pub use sampling_planner::{
    PrimitiveEvaluation, SamplingPlanner, SamplingPlannerConfig, paper_primitives,
};
pub use topological_map::{MapNode, MarkerRecord, TopologicalMap};
pub use unicycle::{UnicycleConfig, UnicycleModel};
