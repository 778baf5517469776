//! `r^reg`: smooth motion (SPEC S6).
//!
//! Per step `t`, with `a_{-1}` the previous *executed* action:
//!
//! ```text
//! r^reg_t = -( w_v (v_t - v_{t-1})^2 + w_omega (omega_t - omega_{t-1})^2
//!            + w_exc max(0, |omega_t| - omega_soft)^2 )
//! ```
//!
//! The first two terms penalise jerky command changes, including the jump
//! from what the robot is doing now to the plan's first action; the last
//! penalises turning faster than `omega_soft`.

use burn::tensor::Tensor;
use serde::{Deserialize, Serialize};

use crate::objective::objective_error::{ObjectiveError, check_config};

/// Parameters of `r^reg`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegularizationConfig {
    /// Weight of consecutive linear-velocity differences `w_v` (default:
    /// `1.0` per (m/s)^2).
    pub linear_change_weight: f32,
    /// Weight of consecutive angular-velocity differences `w_omega` (default:
    /// `0.5` per (rad/s)^2).
    pub angular_change_weight: f32,
    /// Angular speed above which turning is penalised, `omega_soft` (default:
    /// `0.7` rad/s; the action bound is 1.0 rad/s).
    pub angular_soft_limit: f32,
    /// Weight of the excess angular speed `w_exc` (default: `1.0` per (rad/s)^2).
    pub angular_excess_weight: f32,
}

impl Default for RegularizationConfig {
    fn default() -> Self {
        Self {
            linear_change_weight: 1.0,
            angular_change_weight: 0.5,
            angular_soft_limit: 0.7,
            angular_excess_weight: 1.0,
        }
    }
}

impl RegularizationConfig {
    /// Check that every value is finite and non-negative.
    pub fn validate(&self) -> Result<(), ObjectiveError> {
        for (field, value) in [
            (
                "RegularizationConfig.linear_change_weight",
                self.linear_change_weight,
            ),
            (
                "RegularizationConfig.angular_change_weight",
                self.angular_change_weight,
            ),
            (
                "RegularizationConfig.angular_soft_limit",
                self.angular_soft_limit,
            ),
            (
                "RegularizationConfig.angular_excess_weight",
                self.angular_excess_weight,
            ),
        ] {
            check_config(
                value.is_finite() && value >= 0.0,
                field,
                value,
                "must be finite and >= 0",
            )?;
        }
        Ok(())
    }
}

/// `r^reg_t` for every step (unweighted by the term weight and discount).
///
/// # Shapes
///
/// - `tau`: `[B, T, 2]` planned `(v, omega)` (m/s, rad/s).
/// - `prev_action`: `[B, 2]` the previous executed `(v, omega)`.
/// - returns: `[B, T]`, `<= 0`.
pub fn regularization_reward(
    tau: Tensor<3>,
    prev_action: Tensor<2>,
    config: &RegularizationConfig,
) -> Tensor<2> {
    let [batch, steps, _] = tau.dims();
    let mut previous = vec![prev_action.unsqueeze_dim::<3>(1)];
    if steps > 1 {
        previous.push(tau.clone().narrow(1, 0, steps - 1));
    }
    let change = (tau.clone() - Tensor::cat(previous, 1)).square();
    let smooth = change
        .clone()
        .narrow(2, 0, 1)
        .mul_scalar(config.linear_change_weight)
        + change
            .narrow(2, 1, 1)
            .mul_scalar(config.angular_change_weight);
    let excess = tau
        .narrow(2, 1, 1)
        .abs()
        .sub_scalar(config.angular_soft_limit)
        .clamp_min(0.0)
        .square()
        .mul_scalar(config.angular_excess_weight);
    (smooth + excess).reshape([batch, steps]).neg()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::cpu_device;
    use burn::tensor::TensorData;

    #[test]
    fn hand_computed_penalties() {
        let device = cpu_device();
        let cfg = RegularizationConfig::default();
        // prev (0.2, 0.0); plan (0.5, 0.0), (0.5, 1.0).
        let tau = Tensor::<3>::from_data(
            TensorData::new(vec![0.5f32, 0.0, 0.5, 1.0], [1, 2, 2]),
            &device,
        );
        let prev = Tensor::<2>::from_data(TensorData::new(vec![0.2f32, 0.0], [1, 2]), &device);
        let r = regularization_reward(tau, prev, &cfg)
            .try_into_vec_as::<f32>()
            .unwrap();
        // Step 0: 1.0 * 0.3^2 = 0.09. Step 1: 0.5 * 1^2 + 1.0 * 0.3^2 = 0.59.
        assert!((r[0] + 0.09).abs() < 1e-6, "{r:?}");
        assert!((r[1] + 0.59).abs() < 1e-6, "{r:?}");
    }

    #[test]
    fn constant_plan_matching_the_previous_action_is_free() {
        let device = cpu_device();
        let tau = Tensor::<3>::from_data(
            TensorData::new([0.4f32, -0.3].repeat(8), [1, 8, 2]),
            &device,
        );
        let prev = Tensor::<2>::from_data(TensorData::new(vec![0.4f32, -0.3], [1, 2]), &device);
        let r = regularization_reward(tau, prev, &RegularizationConfig::default());
        assert!(
            r.try_into_vec_as::<f32>()
                .unwrap()
                .iter()
                .all(|x| *x == 0.0)
        );
    }

    #[test]
    fn validate_names_the_field() {
        let cfg = RegularizationConfig {
            angular_soft_limit: f32::NAN,
            ..RegularizationConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(ObjectiveError::InvalidConfig {
                field: "RegularizationConfig.angular_soft_limit",
                ..
            })
        ));
    }
}
