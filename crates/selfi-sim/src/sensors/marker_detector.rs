//! AR-marker detector on the robot's front camera (SPEC S2.3, S3.2).

use nalgebra::{Point2, Vector2};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use selfi_core::{MarkerDetection, Pose2, pose_from_xyt};
use serde::{Deserialize, Serialize};

use super::SensorConfigError;
use crate::world::{ObstacleKind, StaticWorld};

/// Largest angle between the marker's normal and the direction to the
/// camera at which the marker still decodes (rad, 75 degrees).
pub const MAX_VIEWING_ANGLE: f32 = 75.0 * std::f32::consts::PI / 180.0;

/// Obstacles closer than this to a marker carry it (it is mounted on them)
/// and do not occlude it (m).
pub const MOUNT_DISTANCE: f32 = 0.2;

/// AR-marker detector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerDetectorConfig {
    /// Largest distance from the robot at which a marker is detected (default: `3.5` m).
    pub range: f32,
    /// Half field of view of the front camera around the heading (default: `60` degrees = `1.047` rad).
    pub half_fov: f32,
    /// Standard deviation of the marker position error per axis (default: `0.03` m).
    pub position_noise: f32,
    /// Standard deviation of the marker orientation error (default: `0.03` rad).
    pub angle_noise: f32,
}

impl Default for MarkerDetectorConfig {
    fn default() -> Self {
        Self {
            range: 3.5,
            half_fov: 60f32.to_radians(),
            position_noise: 0.03,
            angle_noise: 0.03,
        }
    }
}

impl MarkerDetectorConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        SensorConfigError::check_positive(
            "marker_detector.range",
            self.range,
            100.0,
            "in (0, 100] m",
        )?;
        SensorConfigError::check_positive(
            "marker_detector.half_fov",
            self.half_fov,
            std::f32::consts::PI,
            "in (0, pi] rad",
        )?;
        SensorConfigError::check_range(
            "marker_detector.position_noise",
            self.position_noise,
            0.0,
            1.0,
            "in [0, 1] m",
        )?;
        SensorConfigError::check_range(
            "marker_detector.angle_noise",
            self.angle_noise,
            0.0,
            1.0,
            "in [0, 1] rad",
        )
    }
}

/// Detects the scenario's AR markers.
#[derive(Debug, Clone)]
pub struct MarkerDetector {
    config: MarkerDetectorConfig,
}

impl MarkerDetector {
    /// A detector with `config`.
    pub fn new(config: MarkerDetectorConfig) -> Self {
        Self { config }
    }

    /// The configuration.
    pub fn config(&self) -> &MarkerDetectorConfig {
        &self.config
    }

    /// Markers seen from `pose`: within range and the front field of view,
    /// facing the robot (within [`MAX_VIEWING_ANGLE`]) and not hidden by an
    /// opaque wall or furniture (glass, chairs and small objects do not
    /// hide them). The pose is `T^{AR_r}`: the marker frame (`x` = the
    /// marker's outward normal) in the robot frame, with noise. Markers are
    /// reported in scenario order.
    pub fn detect(
        &self,
        world: &StaticWorld,
        pose: &Pose2,
        rng: &mut ChaCha8Rng,
    ) -> Vec<MarkerDetection> {
        let origin = Point2::from(pose.translation.vector);
        let cos_view = MAX_VIEWING_ANGLE.cos();
        let mut out = Vec::new();
        for m in &world.markers {
            let marker = pose_from_xyt(m.position[0], m.position[1], m.heading);
            let rel = pose.inv_mul(&marker);
            let t = rel.translation.vector;
            let dist = t.norm();
            if dist > self.config.range || dist < 1e-3 {
                continue;
            }
            if t.y.atan2(t.x).abs() > self.config.half_fov {
                continue;
            }
            // The marker's normal must point back at the camera.
            let normal = rel.rotation * Vector2::x();
            if normal.dot(&(-t / dist)) < cos_view {
                continue;
            }
            let mount = Point2::new(m.position[0], m.position[1]);
            let world_dir = (mount - origin) / dist;
            let occluded = world
                .cast_ray(origin, world_dir, dist, |o| {
                    matches!(o.kind, ObstacleKind::Wall | ObstacleKind::Furniture)
                        && o.collider.distance(&mount) > MOUNT_DISTANCE
                })
                .is_some();
            if occluded {
                continue;
            }
            let nx: f32 = StandardNormal.sample(rng);
            let ny: f32 = StandardNormal.sample(rng);
            let na: f32 = StandardNormal.sample(rng);
            let noisy = Pose2::new(
                t + Vector2::new(nx, ny) * self.config.position_noise,
                rel.rotation.angle() + na * self.config.angle_noise,
            );
            out.push(MarkerDetection {
                id: m.id,
                pose_in_robot: noisy,
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::test_scene::{wall_toml, world_from_toml};
    use rand::SeedableRng;
    use selfi_core::pose_theta;

    /// A wall at x = 3 carrying marker 7 on its west face, facing west.
    fn scene(extra: &str) -> StaticWorld {
        let mut body = wall_toml("walls", 3.0, 5.0, [200, 200, 200]);
        body.push_str(extra);
        body.push_str("[[markers]]\nid = 7\nposition = [2.92, 0.0]\nheading = 3.14159265\n");
        world_from_toml(&body)
    }

    fn detect(world: &StaticWorld, pose: Pose2) -> Vec<MarkerDetection> {
        let d = MarkerDetector::new(MarkerDetectorConfig::default());
        d.detect(world, &pose, &mut ChaCha8Rng::seed_from_u64(1))
    }

    #[test]
    fn detected_in_range_and_fov_with_its_relative_pose() {
        let world = scene("");
        let seen = detect(&world, pose_from_xyt(0.0, 0.0, 0.0));
        assert_eq!(seen.len(), 1);
        assert_eq!(seen[0].id, 7);
        let p = seen[0].pose_in_robot;
        assert!(
            (p.translation.x - 2.92).abs() < 0.15 && p.translation.y.abs() < 0.15,
            "{p}"
        );
        assert!(
            (pose_theta(&p).abs() - std::f32::consts::PI).abs() < 0.15,
            "{p}"
        );
        // Turned by 90 degrees the marker is at -90 degrees: outside the 60 degree half FOV.
        assert!(detect(&world, pose_from_xyt(0.0, 0.0, std::f32::consts::FRAC_PI_2)).is_empty());
        // Too far.
        assert!(detect(&world, pose_from_xyt(-1.0, 0.0, 0.0)).is_empty());
    }

    #[test]
    fn not_detected_from_behind_or_at_grazing_angles() {
        let world = scene("");
        // Behind the wall, looking at its back.
        assert!(detect(&world, pose_from_xyt(5.0, 0.0, std::f32::consts::PI)).is_empty());
        // 80 degrees off the marker normal.
        let grazing = pose_from_xyt(2.92 - 0.5, 2.9, -1.4);
        assert!(detect(&world, grazing).is_empty());
    }

    #[test]
    fn walls_hide_markers_but_glass_does_not() {
        let walled = scene(&wall_toml("walls", 1.5, 1.0, [100, 100, 100]));
        assert!(detect(&walled, Pose2::identity()).is_empty());
        let glazed = scene(&wall_toml("glass", 1.5, 1.0, [170, 205, 215]));
        assert_eq!(detect(&glazed, Pose2::identity()).len(), 1);
    }

    #[test]
    fn noise_has_the_configured_spread() {
        let world = scene("");
        let d = MarkerDetector::new(MarkerDetectorConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let xs: Vec<f32> = (0..2000)
            .map(|_| {
                d.detect(&world, &Pose2::identity(), &mut rng)[0]
                    .pose_in_robot
                    .translation
                    .y
            })
            .collect();
        let std = (xs.iter().map(|y| y * y).sum::<f32>() / xs.len() as f32).sqrt();
        assert!((0.025..0.035).contains(&std), "{std}");
    }
}
