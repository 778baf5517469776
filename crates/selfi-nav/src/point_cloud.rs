//! Estimated static-obstacle point cloud in the robot frame (SPEC S4.1).
//!
//! The depth estimate ([`DepthScan`]) already carries the estimator's model
//! error (noisy ranges, glass and thin objects missing); this module only
//! turns it into points and bounds their number, so that every consumer (the
//! objective `J`, the sampling planner) sees the same fixed-size cloud.

use nalgebra::Vector2;
use selfi_core::DepthScan;
use serde::{Deserialize, Serialize};

use crate::error::{NavError, check};

/// Parameters of the point-cloud estimator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PointCloudEstimatorConfig {
    /// Maximum number of points returned (default: `256`).
    pub max_points: usize,
    /// Rays with an estimated range beyond this are dropped; `None` keeps
    /// everything the depth estimate reports (default: `None`, m).
    pub max_range: Option<f32>,
}

impl Default for PointCloudEstimatorConfig {
    fn default() -> Self {
        Self {
            max_points: 256,
            max_range: None,
        }
    }
}

impl PointCloudEstimatorConfig {
    /// Check that at least one point is allowed and `max_range` is positive.
    pub fn validate(&self) -> Result<(), NavError> {
        check(
            self.max_points >= 1,
            "PointCloudEstimatorConfig.max_points",
            self.max_points,
            "must be at least 1",
        )?;
        if let Some(r) = self.max_range {
            check(
                r > 0.0 && !r.is_nan(),
                "PointCloudEstimatorConfig.max_range",
                r,
                "must be a positive distance in metres",
            )?;
        }
        Ok(())
    }
}

/// Turns a depth scan into at most `max_points` obstacle points.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointCloudEstimator {
    config: PointCloudEstimatorConfig,
}

impl PointCloudEstimator {
    /// Build the estimator, validating the configuration.
    pub fn new(config: PointCloudEstimatorConfig) -> Result<Self, NavError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &PointCloudEstimatorConfig {
        &self.config
    }

    /// Obstacle points `(r cos(phi), r sin(phi))` in the robot frame (m).
    ///
    /// Rays with no range (`None`), a non-finite or non-positive range, or a
    /// range beyond `max_range` are dropped. If more than `max_points` rays
    /// remain, `max_points` of them are kept, evenly spaced in ray order
    /// (`k * n / max_points` for `k = 0..max_points`), so that the cloud stays
    /// spread over all azimuths and the result is deterministic.
    pub fn estimate(&self, scan: &DepthScan) -> Vec<Vector2<f32>> {
        let valid: Vec<Vector2<f32>> = scan
            .azimuths
            .iter()
            .zip(&scan.ranges)
            .filter_map(|(&phi, &r)| {
                let r = r?;
                let in_range = r.is_finite()
                    && r > 0.0
                    && phi.is_finite()
                    && self.config.max_range.is_none_or(|m| r <= m);
                in_range.then(|| Vector2::new(r * phi.cos(), r * phi.sin()))
            })
            .collect();
        let n = valid.len();
        let cap = self.config.max_points;
        if n <= cap {
            return valid;
        }
        (0..cap).map(|k| valid[k * n / cap]).collect()
    }
}

/// Distance from `p` to the closest of `points` (m); `None` if there are none.
pub fn min_distance(points: &[Vector2<f32>], p: &Vector2<f32>) -> Option<f32> {
    points
        .iter()
        .map(|q| (q - p).norm_squared())
        .min_by(f32::total_cmp)
        .map(f32::sqrt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f32::consts::{FRAC_PI_2, PI};

    #[test]
    fn rays_become_points_and_none_is_dropped() {
        let scan = DepthScan {
            azimuths: vec![0.0, FRAC_PI_2, PI, -FRAC_PI_2],
            ranges: vec![Some(2.0), None, Some(1.5), Some(3.0)],
        };
        let pts = PointCloudEstimator::default().estimate(&scan);
        assert_eq!(pts.len(), 3);
        assert_relative_eq!(pts[0], Vector2::new(2.0, 0.0), epsilon = 1e-6);
        assert_relative_eq!(pts[1], Vector2::new(-1.5, 0.0), epsilon = 1e-6);
        assert_relative_eq!(pts[2], Vector2::new(0.0, -3.0), epsilon = 1e-6);
    }

    #[test]
    fn max_range_drops_far_rays() {
        let scan = DepthScan {
            azimuths: vec![0.0, 0.1],
            ranges: vec![Some(2.0), Some(8.0)],
        };
        let est = PointCloudEstimator::new(PointCloudEstimatorConfig {
            max_range: Some(5.0),
            ..PointCloudEstimatorConfig::default()
        })
        .unwrap();
        assert_eq!(est.estimate(&scan).len(), 1);
    }

    #[test]
    fn cap_keeps_evenly_spaced_rays() {
        // 1024 rays at range 1: keep rays 0, 4, 8, ... (every 4th).
        let n = 1024;
        let scan = DepthScan {
            azimuths: (0..n)
                .map(|i| -PI + i as f32 * std::f32::consts::TAU / n as f32)
                .collect(),
            ranges: vec![Some(1.0); n],
        };
        let pts = PointCloudEstimator::default().estimate(&scan);
        assert_eq!(pts.len(), 256);
        for (k, p) in pts.iter().enumerate() {
            let phi = scan.azimuths[4 * k];
            assert_relative_eq!(*p, Vector2::new(phi.cos(), phi.sin()), epsilon = 1e-6);
        }
    }

    #[test]
    fn min_distance_is_the_closest_point() {
        let pts = [Vector2::new(3.0, 4.0), Vector2::new(1.0, 1.0)];
        assert_relative_eq!(
            min_distance(&pts, &Vector2::zeros()).unwrap(),
            2.0f32.sqrt()
        );
        assert_relative_eq!(
            min_distance(&pts, &Vector2::new(3.0, 0.0)).unwrap(),
            5.0f32.sqrt()
        );
        assert_eq!(min_distance(&[], &Vector2::zeros()), None);
    }

    #[test]
    fn validate_names_the_field() {
        let cfg = PointCloudEstimatorConfig {
            max_points: 0,
            ..PointCloudEstimatorConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(NavError::InvalidConfig {
                field: "PointCloudEstimatorConfig.max_points",
                ..
            })
        ));
    }
}
