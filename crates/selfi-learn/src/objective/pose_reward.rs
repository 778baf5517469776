//! `r^pose`: goal reaching (SPEC S6) — the negative, smoothed distance
//! between the virtual poses and the local goal pose, heading included.
//!
//! Per step `t` (pose `p_{t+1}`, goal `g`):
//!
//! ```text
//! d_t^2 = |xy_t - xy_g|^2 + L^2 * 2 (1 - cos(theta_t - theta_g))
//! r^pose_t = -w_t * (sqrt(d_t^2 + delta^2) - delta)
//! ```
//!
//! `2 (1 - cos)` is the squared chord between the two headings on the unit
//! circle (`~ dtheta^2` for small errors, `4` for opposite headings), so the
//! heading error counts as `L` metres per radian and needs no angle wrapping.
//! The pseudo-Huber smoothing `delta` keeps the reward differentiable at the
//! goal (quadratic within `~delta`, linear — a distance — beyond).
//! `w_t` is `final_weight` for the last pose and `intermediate_weight` for the
//! others: the final pose is what the hindsight goal constrains, the small
//! intermediate weight rewards getting there early.

use burn::tensor::{Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::objective::objective_error::{ObjectiveError, check_config};

/// Parameters of `r^pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseRewardConfig {
    /// Weight of the final virtual pose `p_H` (default: `1.0`).
    pub final_weight: f32,
    /// Weight of each intermediate pose `p_1..p_{H-1}` (default: `0.1`).
    pub intermediate_weight: f32,
    /// Length that one radian of heading error is worth, `L` (default:
    /// `0.5` m/rad; `0` ignores the heading).
    pub heading_length: f32,
    /// Pseudo-Huber smoothing `delta` of the distance (default: `0.05` m).
    pub smoothing: f32,
}

impl Default for PoseRewardConfig {
    fn default() -> Self {
        Self {
            final_weight: 1.0,
            intermediate_weight: 0.1,
            heading_length: 0.5,
            smoothing: 0.05,
        }
    }
}

impl PoseRewardConfig {
    /// Check that every value is finite and non-negative and `smoothing > 0`.
    pub fn validate(&self) -> Result<(), ObjectiveError> {
        check_config(
            self.final_weight.is_finite() && self.final_weight >= 0.0,
            "PoseRewardConfig.final_weight",
            self.final_weight,
            "must be finite and >= 0",
        )?;
        check_config(
            self.intermediate_weight.is_finite() && self.intermediate_weight >= 0.0,
            "PoseRewardConfig.intermediate_weight",
            self.intermediate_weight,
            "must be finite and >= 0",
        )?;
        check_config(
            self.heading_length.is_finite() && self.heading_length >= 0.0,
            "PoseRewardConfig.heading_length",
            self.heading_length,
            "must be a finite length >= 0 (m/rad)",
        )?;
        check_config(
            self.smoothing.is_finite() && self.smoothing > 0.0,
            "PoseRewardConfig.smoothing",
            self.smoothing,
            "must be a positive length (m)",
        )
    }

    /// Per-step weights `w_t`, `t = 0..steps`.
    pub fn step_weights(&self, steps: usize) -> Vec<f32> {
        (0..steps)
            .map(|t| {
                if t + 1 == steps {
                    self.final_weight
                } else {
                    self.intermediate_weight
                }
            })
            .collect()
    }
}

/// `r^pose_t` for every step (unweighted by the term weight and discount).
///
/// # Shapes
///
/// - `poses`: `[B, T, 3]` virtual poses `(x, y, theta)` in the robot frame.
/// - `goal`: `[B, 3]` local goal pose `(x, y, theta)` in the robot frame.
/// - returns: `[B, T]`, `<= 0`, `0` only at the goal.
///
/// Shapes are checked by [`crate::objective::SacsonObjective::evaluate`].
pub fn pose_reward(poses: Tensor<3>, goal: Tensor<2>, config: &PoseRewardConfig) -> Tensor<2> {
    let [batch, steps, _] = poses.dims();
    let device = poses.device();
    let goal = goal.unsqueeze_dim::<3>(1);
    let delta_xy = poses.clone().narrow(2, 0, 2) - goal.clone().narrow(2, 0, 2);
    let dtheta = poses.narrow(2, 2, 1) - goal.narrow(2, 2, 1);
    let chord_sq = (dtheta.cos().neg().add_scalar(1.0)).mul_scalar(2.0);
    let l_sq = config.heading_length * config.heading_length;
    let dist_sq = delta_xy.square().sum_dim(2) + chord_sq.mul_scalar(l_sq);
    let delta = config.smoothing;
    let dist = dist_sq.add_scalar(delta * delta).sqrt().sub_scalar(delta);
    let weights = Tensor::<1>::from_data(
        TensorData::new(config.step_weights(steps), [steps]),
        &device,
    )
    .reshape([1, steps]);
    dist.reshape([batch, steps]).mul(weights).neg()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::cpu_device;

    fn poses_at(points: &[[f32; 3]]) -> Tensor<3> {
        let flat: Vec<f32> = points.iter().flatten().copied().collect();
        Tensor::from_data(TensorData::new(flat, [1, points.len(), 3]), &cpu_device())
    }

    fn goal(g: [f32; 3]) -> Tensor<2> {
        Tensor::from_data(TensorData::new(g.to_vec(), [1, 3]), &cpu_device())
    }

    #[test]
    fn zero_at_the_goal_and_distance_far_away() {
        let cfg = PoseRewardConfig::default();
        let g = [1.0, 0.5, 0.3];
        let r = pose_reward(poses_at(&[g, [4.0, 4.5, 0.3]]), goal(g), &cfg)
            .try_into_vec_as::<f32>()
            .unwrap();
        assert!(r[0].abs() < 1e-6, "{r:?}");
        // Final pose 5 m away with the right heading: -(sqrt(25 + d^2) - d).
        let expected = -((25.0f32 + 0.0025).sqrt() - 0.05);
        assert!((r[1] - expected).abs() < 1e-5, "{r:?}");
    }

    #[test]
    fn heading_error_counts_as_chord_times_length() {
        let cfg = PoseRewardConfig {
            intermediate_weight: 1.0,
            ..PoseRewardConfig::default()
        };
        // Same position, heading off by pi: chord^2 = 4, d = 2 L = 1 m.
        let r = pose_reward(
            poses_at(&[[0.0, 0.0, std::f32::consts::PI]]),
            goal([0.0, 0.0, 0.0]),
            &cfg,
        )
        .into_scalar::<f32>();
        let expected = -((1.0f32 + 0.0025).sqrt() - 0.05);
        assert!((r - expected).abs() < 1e-5, "{r}");
        // A full turn is no heading error at all.
        let r = pose_reward(
            poses_at(&[[0.0, 0.0, 2.0 * std::f32::consts::PI]]),
            goal([0.0, 0.0, 0.0]),
            &cfg,
        )
        .into_scalar::<f32>();
        assert!(r.abs() < 1e-5, "{r}");
    }

    #[test]
    fn final_pose_is_weighted_more() {
        let cfg = PoseRewardConfig::default();
        assert_eq!(cfg.step_weights(3), vec![0.1, 0.1, 1.0]);
        let far = [3.0, 0.0, 0.0];
        let r = pose_reward(poses_at(&[far, far]), goal([0.0, 0.0, 0.0]), &cfg)
            .try_into_vec_as::<f32>()
            .unwrap();
        assert!((r[1] / r[0] - 10.0).abs() < 1e-4, "{r:?}");
    }

    #[test]
    fn validate_names_the_field() {
        let cfg = PoseRewardConfig {
            smoothing: 0.0,
            ..PoseRewardConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(ObjectiveError::InvalidConfig {
                field: "PoseRewardConfig.smoothing",
                ..
            })
        ));
        assert!(PoseRewardConfig::default().validate().is_ok());
    }
}
