//! The unicycle model in tensors: virtual poses `p_1..p_H` from an action
//! sequence `tau`, differentiable in `tau` (SPEC S6).
//!
//! Same scheme as [`selfi_nav::UnicycleModel::step`] (explicit Euler with
//! `substeps` sub-steps of `h = dt / substeps` per action; per sub-step
//! `x += v h cos(theta); y += v h sin(theta); theta += omega h`), written with
//! cumulative sums so that the whole batch integrates in a handful of tensor
//! operations: with `theta_k` the heading *before* sub-step `k`,
//! `theta_k = sum_{j<k} omega_j h`, `x_n = sum_{k<=n} v_k h cos(theta_k)`.

use burn::tensor::Tensor;
use selfi_nav::UnicycleConfig;

use crate::objective::objective_error::{ObjectiveError, check_config, check_shape};

/// Integrates action sequences from the robot's current pose (the origin of
/// the robot frame, heading `+x`). Default: [`UnicycleConfig::default`]
/// (`dt = 1/3` s, `3` sub-steps).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DifferentiableUnicycle {
    config: UnicycleConfig,
}

impl DifferentiableUnicycle {
    /// Build the model; `dt` must be positive and `substeps >= 1`.
    pub fn new(config: UnicycleConfig) -> Result<Self, ObjectiveError> {
        validate_unicycle(&config, "UnicycleConfig.dt", "UnicycleConfig.substeps")?;
        Ok(Self { config })
    }

    /// The configuration (`dt` s per action, `substeps` per action).
    pub fn config(&self) -> &UnicycleConfig {
        &self.config
    }

    /// Virtual poses after each action of `tau`, in the robot frame.
    ///
    /// # Shapes
    ///
    /// - `tau`: `[B, T, 2]`, per step `(v, omega)` in m/s and rad/s.
    /// - returns: `[B, T, 3]`, pose `p_{t+1}` as `(x, y, theta)` in m, m, rad
    ///   (theta not wrapped: the accumulated turn).
    ///
    /// # Errors
    ///
    /// [`ObjectiveError::Shape`] if `tau` is not `[B, T, 2]` with `T >= 1`.
    pub fn integrate(&self, tau: Tensor<3>) -> Result<Tensor<3>, ObjectiveError> {
        let [batch, steps, channels] = tau.dims();
        if channels != 2 || steps == 0 {
            return Err(ObjectiveError::Shape {
                tensor: "tau",
                expected: "[B, T, 2] with T >= 1".to_string(),
                found: vec![batch, steps, channels],
            });
        }
        let substeps = self.config.substeps;
        let h = self.config.dt / substeps as f32;
        let n = steps * substeps;
        // Each action repeated for its sub-steps: [B, T * S, 2].
        let fine = tau
            .unsqueeze_dim::<4>(2)
            .repeat_dim(2, substeps)
            .reshape([batch, n, 2]);
        let v = fine.clone().narrow(2, 0, 1);
        let dtheta = fine.narrow(2, 1, 1).mul_scalar(h);
        let theta_after = dtheta.clone().cumsum(1);
        let theta_before = theta_after.clone() - dtheta;
        let advance = v.mul_scalar(h);
        let x = (advance.clone() * theta_before.clone().cos()).cumsum(1);
        let y = (advance * theta_before.sin()).cumsum(1);
        let fine_poses = Tensor::cat(vec![x, y, theta_after], 2);
        // Keep the pose at the end of each action: sub-step S-1 of every block.
        let poses = fine_poses
            .reshape([batch, steps, substeps, 3])
            .narrow(2, substeps - 1, 1)
            .reshape([batch, steps, 3]);
        debug_assert!(
            check_shape(
                "virtual poses",
                &poses.dims(),
                &[Some(batch), Some(steps), Some(3)]
            )
            .is_ok()
        );
        Ok(poses)
    }
}

/// Range checks of a [`UnicycleConfig`], naming the fields as given.
pub(crate) fn validate_unicycle(
    config: &UnicycleConfig,
    dt_field: &'static str,
    substeps_field: &'static str,
) -> Result<(), ObjectiveError> {
    check_config(
        config.dt.is_finite() && config.dt > 0.0,
        dt_field,
        config.dt,
        "must be a positive number of seconds",
    )?;
    check_config(
        config.substeps >= 1,
        substeps_field,
        config.substeps,
        "must be at least 1",
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::cpu_device;
    use burn::tensor::TensorData;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use selfi_core::{Action, Pose2, pose_theta};
    use selfi_nav::UnicycleModel;

    #[test]
    fn agrees_with_selfi_nav_unicycle_to_1e_5() {
        let device = cpu_device();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (batch, steps) = (16, 8);
        let mut data = Vec::with_capacity(batch * steps * 2);
        let mut actions = Vec::new();
        for _ in 0..batch {
            let seq: Vec<Action> = (0..steps)
                .map(|_| Action::new(rng.random_range(0.0..0.5), rng.random_range(-1.0..1.0)))
                .collect();
            for a in &seq {
                data.extend([a.v, a.omega]);
            }
            actions.push(seq);
        }
        let tau = Tensor::<3>::from_data(TensorData::new(data, [batch, steps, 2]), &device);
        let poses = DifferentiableUnicycle::default().integrate(tau).unwrap();
        let got = poses.try_into_vec_as::<f32>().unwrap();
        let reference = UnicycleModel::default();
        for (b, seq) in actions.iter().enumerate() {
            let expected = reference.integrate(&Pose2::identity(), seq);
            for (t, p) in expected.iter().enumerate() {
                let o = (b * steps + t) * 3;
                assert!((got[o] - p.translation.x).abs() < 1e-5, "x at b={b} t={t}");
                assert!(
                    (got[o + 1] - p.translation.y).abs() < 1e-5,
                    "y at b={b} t={t}"
                );
                // Accumulated theta stays within (-pi, pi] for |omega| <= 1, T = 8.
                assert!(
                    (got[o + 2] - pose_theta(p)).abs() < 1e-5,
                    "theta at b={b} t={t}"
                );
            }
        }
    }

    #[test]
    fn straight_line_and_pure_rotation() {
        let device = cpu_device();
        let tau = Tensor::<3>::from_data(
            TensorData::new(vec![0.3f32, 0.0, 0.3, 0.0, 0.0, 0.9, 0.0, 0.9], [2, 2, 2]),
            &device,
        );
        let p = DifferentiableUnicycle::default()
            .integrate(tau)
            .unwrap()
            .try_into_vec_as::<f32>()
            .unwrap();
        // 0.3 m/s for 1/3 s per step: 0.1 m, then 0.2 m along x.
        let expected = [0.1, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.6];
        for (g, e) in p.iter().zip(expected) {
            assert!((g - e).abs() < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn bad_shapes_and_configs_are_errors() {
        let device = cpu_device();
        let tau = Tensor::<3>::zeros([2, 8, 3], &device);
        assert!(matches!(
            DifferentiableUnicycle::default().integrate(tau),
            Err(ObjectiveError::Shape { tensor: "tau", .. })
        ));
        let bad = UnicycleConfig {
            substeps: 0,
            ..UnicycleConfig::default()
        };
        assert!(matches!(
            DifferentiableUnicycle::new(bad),
            Err(ObjectiveError::InvalidConfig {
                field: "UnicycleConfig.substeps",
                ..
            })
        ));
    }
}
