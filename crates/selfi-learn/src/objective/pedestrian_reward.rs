//! `r^ped`: socially unobtrusive behaviour, SACSoN's counterfactual
//! perturbation (SPEC S6).
//!
//! PedNet predicts each tracked pedestrian's next positions twice: with the
//! robot's plan (`q^plan`, the virtual poses) and with the robot's future
//! removed (`q^none`, an all-zero future). Per step `t` and pedestrian `k`:
//!
//! ```text
//! perturbation_{t,k} = |q^plan_{t,k} - q^none_{t,k}|^2
//! intrusion_{t,k}    = max(0, d_int - |p_{t+1} - q^plan_{t,k}|)^2
//! r^ped_t = -sum_k mask_k (w_cf * perturbation_{t,k} + w_int * intrusion_{t,k})
//! ```
//!
//! The first term is how much the plan *makes pedestrians change their
//! path*; the second a squared hinge on the intimate distance
//! `d_int = 0.5 + r_r` to where they are predicted to be given the plan.
//! Both PedNet passes run as one batch of `2 B K` rows.

use burn::tensor::Tensor;
use selfi_core::constants::{HORIZON, INTIMATE_DISTANCE, TRACK_LENGTH};
use serde::{Deserialize, Serialize};

use crate::objective::objective_error::{ObjectiveError, check_config};
use crate::pednet::PedNet;

/// Squared-distance floor inside the square root (m^2), see `r^geom`.
const DISTANCE_EPSILON_SQ: f32 = 1e-8;

/// Parameters of `r^ped`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PedestrianRewardConfig {
    /// Weight of the counterfactual perturbation `w_cf` (default: `1.0` per m^2).
    pub perturbation_weight: f32,
    /// Weight of the intimate-distance hinge `w_int` (default: `10.0` per m^2).
    pub intrusion_weight: f32,
    /// Intimate distance `d_int = 0.5 + r_r` between robot and pedestrian
    /// centres (default: [`INTIMATE_DISTANCE`] = `1.0` m).
    pub intimate_distance: f32,
}

impl Default for PedestrianRewardConfig {
    fn default() -> Self {
        Self {
            perturbation_weight: 1.0,
            intrusion_weight: 10.0,
            intimate_distance: INTIMATE_DISTANCE,
        }
    }
}

impl PedestrianRewardConfig {
    /// Check that the weights are finite and non-negative and the distance positive.
    pub fn validate(&self) -> Result<(), ObjectiveError> {
        check_config(
            self.perturbation_weight.is_finite() && self.perturbation_weight >= 0.0,
            "PedestrianRewardConfig.perturbation_weight",
            self.perturbation_weight,
            "must be finite and >= 0",
        )?;
        check_config(
            self.intrusion_weight.is_finite() && self.intrusion_weight >= 0.0,
            "PedestrianRewardConfig.intrusion_weight",
            self.intrusion_weight,
            "must be finite and >= 0",
        )?;
        check_config(
            self.intimate_distance.is_finite() && self.intimate_distance > 0.0,
            "PedestrianRewardConfig.intimate_distance",
            self.intimate_distance,
            "must be a positive distance (m)",
        )
    }
}

/// Both PedNet predictions for every pedestrian slot.
#[derive(Debug, Clone)]
pub struct CounterfactualPrediction {
    /// With the robot's plan, `[B, K, 8, 2]` (m, robot frame).
    pub with_plan: Tensor<4>,
    /// With the robot's future removed (presence flag `0`), `[B, K, 8, 2]`.
    pub without_robot: Tensor<4>,
}

/// Run PedNet with the plan and with the robot removed, in one batch.
///
/// # Shapes
///
/// - `virtual_poses`: `[B, 8, 3]` the plan's poses `p_1..p_8`.
/// - `ped_past`: `[B, K, 8, 2]` pedestrian tracks `t-7..t`, `K >= 1`.
/// - `robot_past`: `[B, 8, 3]` robot poses `t-7..t`.
pub fn counterfactual_prediction(
    pednet: &PedNet,
    virtual_poses: Tensor<3>,
    ped_past: Tensor<4>,
    robot_past: Tensor<3>,
) -> CounterfactualPrediction {
    let [batch, peds, _, _] = ped_past.dims();
    let rows = batch * peds;
    let per_ped = |t: Tensor<3>| -> Tensor<3> {
        t.unsqueeze_dim::<4>(1)
            .repeat_dim(1, peds)
            .reshape([rows, HORIZON, 3])
    };
    let plan = per_ped(virtual_poses);
    let past = per_ped(robot_past);
    let ped = ped_past.reshape([rows, TRACK_LENGTH, 2]);
    let device = plan.device();
    let futures = Tensor::cat(vec![plan.clone(), plan.zeros_like()], 0);
    let present = Tensor::cat(
        vec![
            Tensor::<2>::ones([rows, 1], &device),
            Tensor::<2>::zeros([rows, 1], &device),
        ],
        0,
    );
    let pasts = Tensor::cat(vec![past.clone(), past], 0);
    let peds_twice = Tensor::cat(vec![ped.clone(), ped], 0);
    let predicted = pednet.forward_with_presence(peds_twice, pasts, futures, present);
    let with_plan = predicted
        .clone()
        .narrow(0, 0, rows)
        .reshape([batch, peds, HORIZON, 2]);
    let without_robot = predicted
        .narrow(0, rows, rows)
        .reshape([batch, peds, HORIZON, 2]);
    CounterfactualPrediction {
        with_plan,
        without_robot,
    }
}

/// `r^ped_t` for every step (unweighted by the term weight and discount).
///
/// # Shapes
///
/// - `virtual_poses`: `[B, 8, 3]`.
/// - `prediction`: from [`counterfactual_prediction`], `[B, K, 8, 2]` each.
/// - `ped_mask`: `[B, K]`, `1.0` for a tracked pedestrian, `0.0` for padding.
/// - returns: `[B, 8]`, `<= 0`.
pub fn pedestrian_reward(
    virtual_poses: Tensor<3>,
    prediction: &CounterfactualPrediction,
    ped_mask: Tensor<2>,
    config: &PedestrianRewardConfig,
) -> Tensor<2> {
    let [batch, steps, _] = virtual_poses.dims();
    let perturbation = (prediction.with_plan.clone() - prediction.without_robot.clone())
        .square()
        .sum_dim(3);
    // [B, 1, T, 2] - [B, K, T, 2]
    let positions = virtual_poses.narrow(2, 0, 2).unsqueeze_dim::<4>(1);
    let dist = (positions - prediction.with_plan.clone())
        .square()
        .sum_dim(3)
        .add_scalar(DISTANCE_EPSILON_SQ)
        .sqrt();
    let intrusion = dist
        .neg()
        .add_scalar(config.intimate_distance)
        .clamp_min(0.0)
        .square();
    let penalty = perturbation.mul_scalar(config.perturbation_weight)
        + intrusion.mul_scalar(config.intrusion_weight);
    let peds = ped_mask.dims()[1];
    let masked = penalty.reshape([batch, peds, steps]) * ped_mask.unsqueeze_dim::<3>(2);
    masked.sum_dim(1).reshape([batch, steps]).neg()
}
