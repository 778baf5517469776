//! Pedestrian detector + monocular depth on the omnidirectional camera (SPEC S2.3).

use nalgebra::{Point2, Vector2};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use selfi_core::constants::PEDESTRIAN_RADIUS;
use selfi_core::{PedestrianDetection, PedestrianState, Pose2};
use serde::{Deserialize, Serialize};

use super::SensorConfigError;
use crate::world::{ObstacleKind, StaticWorld};

/// Standard deviation of the bearing error of a detection (rad): the image
/// position of a person is precise, its monocular depth is not.
pub const BEARING_NOISE: f32 = 0.02;

/// Pedestrian detector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PedestrianDetectorConfig {
    /// Largest distance (robot centre to person centre) at which people are
    /// detected; the camera is omnidirectional (default: `8.0` m).
    pub range: f32,
    /// Probability that a visible person is missed in a step (default: `0.1`).
    pub miss_rate: f32,
    /// Standard deviation of the range error as a fraction of the range
    /// (monocular depth) (default: `0.05`, i.e. 0.25 m at 5 m).
    pub position_noise_fraction: f32,
}

impl Default for PedestrianDetectorConfig {
    fn default() -> Self {
        Self {
            range: 8.0,
            miss_rate: 0.1,
            position_noise_fraction: 0.05,
        }
    }
}

impl PedestrianDetectorConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        SensorConfigError::check_positive(
            "pedestrian_detector.range",
            self.range,
            100.0,
            "in (0, 100] m",
        )?;
        SensorConfigError::check_range(
            "pedestrian_detector.miss_rate",
            self.miss_rate,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        SensorConfigError::check_range(
            "pedestrian_detector.position_noise_fraction",
            self.position_noise_fraction,
            0.0,
            1.0,
            "in [0, 1]",
        )
    }
}

/// Detects pedestrians around the robot.
#[derive(Debug, Clone)]
pub struct PedestrianDetector {
    config: PedestrianDetectorConfig,
}

impl PedestrianDetector {
    /// A detector with `config`.
    pub fn new(config: PedestrianDetectorConfig) -> Self {
        Self { config }
    }

    /// The configuration.
    pub fn config(&self) -> &PedestrianDetectorConfig {
        &self.config
    }

    /// People seen from `pose`: within range, not hidden behind an opaque
    /// wall or piece of furniture (glass, chairs and small objects do not
    /// hide them; neither do other people), each missed with probability
    /// `miss_rate`. Positions are in the robot frame with range noise
    /// growing with distance; `track_id` is the pedestrian's id. Reported in
    /// the order of `pedestrians`.
    pub fn detect(
        &self,
        world: &StaticWorld,
        pose: &Pose2,
        pedestrians: &[PedestrianState],
        rng: &mut ChaCha8Rng,
    ) -> Vec<PedestrianDetection> {
        let origin = Point2::from(pose.translation.vector);
        let mut out = Vec::new();
        for p in pedestrians {
            let to = p.position - origin.coords;
            let dist = to.norm();
            if dist > self.config.range || dist < 1e-3 {
                continue;
            }
            let occluded = world
                .cast_ray(
                    origin,
                    to / dist,
                    (dist - PEDESTRIAN_RADIUS).max(0.0),
                    |o| matches!(o.kind, ObstacleKind::Wall | ObstacleKind::Furniture),
                )
                .is_some();
            if occluded {
                continue;
            }
            let missed = rng.random::<f32>() < self.config.miss_rate;
            let nr: f32 = StandardNormal.sample(rng);
            let nb: f32 = StandardNormal.sample(rng);
            if missed {
                continue;
            }
            let local = pose.inverse_transform_vector(&to);
            let range = (dist * (1.0 + self.config.position_noise_fraction * nr)).max(0.0);
            let bearing = local.y.atan2(local.x) + BEARING_NOISE * nb;
            out.push(PedestrianDetection {
                track_id: p.id,
                position: Vector2::new(range * bearing.cos(), range * bearing.sin()),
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

    fn person(id: u32, x: f32, y: f32) -> PedestrianState {
        PedestrianState {
            id,
            position: Vector2::new(x, y),
            velocity: Vector2::zeros(),
        }
    }

    fn sure() -> PedestrianDetector {
        PedestrianDetector::new(PedestrianDetectorConfig {
            miss_rate: 0.0,
            ..PedestrianDetectorConfig::default()
        })
    }

    #[test]
    fn range_limited_all_around() {
        let world = world_from_toml("");
        let people = [
            person(1, 5.0, 0.0),
            person(2, -3.0, -3.0),
            person(3, 9.0, 0.0),
        ];
        let seen = sure().detect(
            &world,
            &Pose2::identity(),
            &people,
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        let ids: Vec<u32> = seen.iter().map(|d| d.track_id).collect();
        assert_eq!(ids, vec![1, 2]);
        assert!((seen[0].position - Vector2::new(5.0, 0.0)).norm() < 1.0);
        // Positions are in the robot frame.
        let turned = selfi_core::pose_from_xyt(0.0, 0.0, std::f32::consts::FRAC_PI_2);
        let seen = sure().detect(
            &world,
            &turned,
            &people[..1],
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert!(
            (seen[0].position - Vector2::new(0.0, -5.0)).norm() < 1.0,
            "{:?}",
            seen[0]
        );
    }

    #[test]
    fn hidden_by_walls_not_by_glass() {
        let mut body = wall_toml("walls", 2.0, 1.0, [100, 100, 100]);
        body.push_str(&wall_toml("glass", -2.0, 1.0, [170, 205, 215]));
        let world = world_from_toml(&body);
        let people = [person(1, 4.0, 0.0), person(2, -4.0, 0.0)];
        let seen = sure().detect(
            &world,
            &Pose2::identity(),
            &people,
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert_eq!(seen.len(), 1);
        assert_eq!(seen[0].track_id, 2);
    }

    #[test]
    fn misses_with_the_configured_rate_and_noise_grows_with_range() {
        let world = world_from_toml("");
        let det = PedestrianDetector::new(PedestrianDetectorConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let people = [person(1, 1.0, 0.0), person(2, 0.0, 6.0)];
        let trials = 5000;
        let (mut hits, mut err_near, mut err_far) = (0, 0.0, 0.0);
        for _ in 0..trials {
            for d in det.detect(&world, &Pose2::identity(), &people, &mut rng) {
                hits += 1;
                if d.track_id == 1 {
                    err_near += (d.position - Vector2::new(1.0, 0.0)).norm_squared();
                } else {
                    err_far += (d.position - Vector2::new(0.0, 6.0)).norm_squared();
                }
            }
        }
        let miss = 1.0 - hits as f32 / (2 * trials) as f32;
        assert!((0.09..0.11).contains(&miss), "miss rate {miss}");
        let rms_near = (err_near / (0.9 * trials as f32)).sqrt();
        let rms_far = (err_far / (0.9 * trials as f32)).sqrt();
        // 5 % of range (radial) plus the bearing error.
        assert!((0.04..0.07).contains(&rms_near), "{rms_near}");
        assert!((0.25..0.4).contains(&rms_far), "{rms_far}");
    }

    #[test]
    fn validate_names_the_field() {
        let c = PedestrianDetectorConfig {
            miss_rate: 1.5,
            ..PedestrianDetectorConfig::default()
        };
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("pedestrian_detector.miss_rate"), "{e}");
    }
}
