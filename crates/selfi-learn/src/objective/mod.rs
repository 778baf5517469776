//! The differentiable model-based objective `J_sacson(s, tau)` (SPEC S6):
//! virtual poses from the tensor unicycle, the four reward terms, their
//! configuration and the batched inputs.

pub mod geometry_reward;
pub mod objective_config;
pub mod objective_error;
pub mod objective_inputs;
pub mod pedestrian_reward;
pub mod pose_reward;
pub mod regularization;
pub mod sacson_objective;
pub mod unicycle;

pub use geometry_reward::{GeometryRewardConfig, geometry_reward};
pub use objective_config::SacsonObjectiveConfig;
pub use objective_error::ObjectiveError;
pub use objective_inputs::{ObjectiveInputs, ObjectiveSample};
pub use pedestrian_reward::{
    CounterfactualPrediction, PedestrianRewardConfig, counterfactual_prediction, pedestrian_reward,
};
pub use pose_reward::{PoseRewardConfig, pose_reward};
pub use regularization::{RegularizationConfig, regularization_reward};
pub use sacson_objective::{SacsonObjective, SacsonTerms};
pub use unicycle::DifferentiableUnicycle;
