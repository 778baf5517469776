//! `r^geom`: static-obstacle avoidance against a point cloud (SPEC S6, S4.1).
//!
//! Per step `t`, with `d_t` the distance from the virtual position `p_{t+1}`
//! to the nearest valid point of the cloud:
//!
//! ```text
//! r^geom_t = -max(0, r_r - d_t)^2
//! ```
//!
//! a squared hinge: zero outside the footprint radius `r_r`, smooth at the
//! boundary, growing quadratically with penetration. Taking the nearest point
//! (rather than summing over points) makes the penalty independent of how
//! densely the cloud samples a surface — a reconstruction cloud and the live
//! estimate give the same value for the same wall — and its gradient is the
//! gradient of the point-cloud distance (SACSoN/ExAug's "signed point-cloud
//! distance").

use burn::tensor::Tensor;
use selfi_core::constants::FOOTPRINT_RADIUS;
use serde::{Deserialize, Serialize};

use crate::objective::objective_error::{ObjectiveError, check_config};

/// Squared-distance floor inside the square root, so that the gradient stays
/// finite when a virtual position sits exactly on a point (m^2).
const DISTANCE_EPSILON_SQ: f32 = 1e-8;

/// Parameters of `r^geom`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeometryRewardConfig {
    /// Footprint radius with margin `r_r`: points closer than this to a
    /// virtual position are penalised (default: [`FOOTPRINT_RADIUS`] = `0.5` m).
    pub robot_radius: f32,
}

impl Default for GeometryRewardConfig {
    fn default() -> Self {
        Self {
            robot_radius: FOOTPRINT_RADIUS,
        }
    }
}

impl GeometryRewardConfig {
    /// Check that `robot_radius` is positive and finite.
    pub fn validate(&self) -> Result<(), ObjectiveError> {
        check_config(
            self.robot_radius.is_finite() && self.robot_radius > 0.0,
            "GeometryRewardConfig.robot_radius",
            self.robot_radius,
            "must be a positive radius (m)",
        )
    }
}

/// `r^geom_t` for every step (unweighted by the term weight and discount).
///
/// # Shapes
///
/// - `positions`: `[B, T, 2]` virtual positions in the robot frame (m).
/// - `cloud`: `[B, P, 2]` points in the robot frame (m); `P` may be `0`.
/// - `mask`: `[B, P]`, `1.0` for a real point, `0.0` for padding.
/// - returns: `[B, T]`, `<= 0`.
///
/// Shapes are checked by [`crate::objective::SacsonObjective::evaluate`].
pub fn geometry_reward(
    positions: Tensor<3>,
    cloud: Tensor<3>,
    mask: Tensor<2>,
    config: &GeometryRewardConfig,
) -> Tensor<2> {
    let [batch, steps, _] = positions.dims();
    let points = cloud.dims()[1];
    if points == 0 {
        return positions
            .narrow(2, 0, 1)
            .reshape([batch, steps])
            .zeros_like();
    }
    // [B, T, 1, 2] - [B, 1, P, 2] -> [B, T, P, 2]
    let diff = positions.unsqueeze_dim::<4>(2) - cloud.unsqueeze_dim::<4>(1);
    let dist = diff
        .square()
        .sum_dim(3)
        .add_scalar(DISTANCE_EPSILON_SQ)
        .sqrt()
        .reshape([batch, steps, points]);
    let hinge = dist
        .neg()
        .add_scalar(config.robot_radius)
        .clamp_min(0.0)
        .square();
    // Padding contributes 0, which never beats a real (>= 0) penalty.
    let masked = hinge * mask.unsqueeze_dim::<3>(1);
    masked.max_dim(2).reshape([batch, steps]).neg()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::cpu_device;
    use burn::tensor::TensorData;

    fn t3(v: Vec<f32>, shape: [usize; 3]) -> Tensor<3> {
        Tensor::from_data(TensorData::new(v, shape), &cpu_device())
    }

    #[test]
    fn squared_hinge_of_the_nearest_point() {
        let cfg = GeometryRewardConfig::default();
        // Two steps: (0, 0) and (2, 0). Points at (0.3, 0) and (0, 0.4).
        let pos = t3(vec![0.0, 0.0, 2.0, 0.0], [1, 2, 2]);
        let cloud = t3(vec![0.3, 0.0, 0.0, 0.4], [1, 2, 2]);
        let mask = Tensor::<2>::ones([1, 2], &cpu_device());
        let r = geometry_reward(pos, cloud, mask, &cfg)
            .try_into_vec_as::<f32>()
            .unwrap();
        // Nearest at 0.3 m: -(0.5 - 0.3)^2 = -0.04; far step: 0.
        assert!((r[0] + 0.04).abs() < 1e-5, "{r:?}");
        assert_eq!(r[1], 0.0);
    }

    #[test]
    fn padded_points_are_ignored() {
        let cfg = GeometryRewardConfig::default();
        let pos = t3(vec![0.0, 0.0], [1, 1, 2]);
        // The padded point sits on the robot; the real one is 0.4 m away.
        let cloud = t3(vec![0.0, 0.0, 0.4, 0.0], [1, 2, 2]);
        let mask =
            Tensor::<2>::from_data(TensorData::new(vec![0.0f32, 1.0], [1, 2]), &cpu_device());
        let r = geometry_reward(pos, cloud, mask, &cfg).into_scalar::<f32>();
        assert!((r + 0.01).abs() < 1e-5, "{r}");
    }

    #[test]
    fn empty_cloud_is_free_space() {
        let cfg = GeometryRewardConfig::default();
        let pos = t3(vec![0.0; 6], [1, 3, 2]);
        let cloud = t3(vec![], [1, 0, 2]);
        let mask = Tensor::<2>::zeros([1, 0], &cpu_device());
        let r = geometry_reward(pos, cloud, mask, &cfg);
        assert_eq!(r.dims(), [1, 3]);
        assert_eq!(r.try_into_vec_as::<f32>().unwrap(), vec![0.0; 3]);
    }
}
