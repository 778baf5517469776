//! Monocular depth on the camera image, as the simulator models it: the
//! range to the first static surface the estimator can see, per azimuth
//! (SPEC S4.1). Glass is invisible, chairs and small objects are mostly
//! missed; pedestrians are not in the scan (they are tracked instead).

use nalgebra::{Point2, Vector2};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use selfi_core::{DepthScan, Pose2};
use serde::{Deserialize, Serialize};

use super::SensorConfigError;
use crate::render::ray_interval;
use crate::world::StaticWorld;

/// Which estimate to produce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthSource {
    /// The live monocular estimate used online
    /// ([`crate::world::ObstacleKind::live_depth_visibility`]).
    Live,
    /// The offline 3D reconstruction of the building: denser, less noisy
    /// ([`crate::world::ObstacleKind::reconstruction_visibility`]).
    Reconstruction,
}

/// Depth estimator model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthEstimatorConfig {
    /// Largest range reported; farther surfaces give `None` (default: `8.0` m).
    pub max_range: f32,
    /// Standard deviation of the live range error as a fraction of the range
    /// (default: `0.05`).
    pub noise_fraction: f32,
    /// Number of azimuth samples, spread like the panorama columns (default:
    /// `128` = 2H at H = 64).
    pub rays: usize,
    /// Factor on `noise_fraction` for [`DepthSource::Reconstruction`]
    /// (default: `1/3`).
    pub reconstruction_noise_scale: f32,
    /// Number of azimuth samples of [`DepthSource::Reconstruction`]: the
    /// offline reconstruction is denser than the live estimate (SPEC S4.1;
    /// default: `256`, twice the live rays — the dataset's point-cloud
    /// capacity).
    #[serde(default = "default_reconstruction_rays")]
    pub reconstruction_rays: usize,
    /// Smallest range reported (m); nearer estimates are clamped to it
    /// (default: `0.05` m).
    pub min_range: f32,
}

fn default_reconstruction_rays() -> usize {
    256
}

impl Default for DepthEstimatorConfig {
    fn default() -> Self {
        Self {
            max_range: 8.0,
            noise_fraction: 0.05,
            rays: 128,
            reconstruction_noise_scale: 1.0 / 3.0,
            reconstruction_rays: default_reconstruction_rays(),
            min_range: 0.05,
        }
    }
}

impl DepthEstimatorConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        SensorConfigError::check_positive(
            "depth_estimator.max_range",
            self.max_range,
            100.0,
            "in (0, 100] m",
        )?;
        SensorConfigError::check_range(
            "depth_estimator.noise_fraction",
            self.noise_fraction,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        if !(1..=4096).contains(&self.rays) {
            return Err(SensorConfigError::BadCount {
                field: "depth_estimator.rays",
                value: self.rays,
                expected: "in 1..=4096",
            });
        }
        if !(1..=4096).contains(&self.reconstruction_rays) {
            return Err(SensorConfigError::BadCount {
                field: "depth_estimator.reconstruction_rays",
                value: self.reconstruction_rays,
                expected: "in 1..=4096",
            });
        }
        SensorConfigError::check_range(
            "depth_estimator.reconstruction_noise_scale",
            self.reconstruction_noise_scale,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        SensorConfigError::check_range(
            "depth_estimator.min_range",
            self.min_range,
            0.0,
            self.max_range,
            "in [0, max_range] m",
        )
    }
}

/// Produces [`DepthScan`]s.
#[derive(Debug, Clone)]
pub struct DepthEstimator {
    config: DepthEstimatorConfig,
    live: RayFan,
    reconstruction: RayFan,
}

/// Azimuths and unit directions of `n` rays spread like panorama columns.
#[derive(Debug, Clone)]
struct RayFan {
    azimuths: Vec<f32>,
    directions: Vec<Vector2<f32>>,
}

impl RayFan {
    fn new(n: usize) -> Self {
        let azimuths: Vec<f32> = (0..n)
            .map(|i| std::f32::consts::PI - (i as f32 + 0.5) * std::f32::consts::TAU / n as f32)
            .collect();
        let directions = azimuths
            .iter()
            .map(|a| Vector2::new(a.cos(), a.sin()))
            .collect();
        Self {
            azimuths,
            directions,
        }
    }
}

impl DepthEstimator {
    /// An estimator with `config`. Ray `i` looks at azimuth
    /// `pi - (i + 0.5) * 2 pi / rays` in the robot frame, the panorama
    /// column convention of [`selfi_core::CameraFrame`] (`reconstruction_rays`
    /// of them for [`DepthSource::Reconstruction`]).
    pub fn new(config: DepthEstimatorConfig) -> Self {
        Self {
            live: RayFan::new(config.rays),
            reconstruction: RayFan::new(config.reconstruction_rays),
            config,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &DepthEstimatorConfig {
        &self.config
    }

    /// Azimuth of each live ray (rad, robot frame).
    pub fn azimuths(&self) -> &[f32] {
        &self.live.azimuths
    }

    /// Estimate the depth scan seen from `pose`.
    ///
    /// Along each ray, every obstacle is seen with its kind's visibility
    /// probability for `source` (walls and furniture always, glass never,
    /// chairs and small objects rarely); the first one seen gives the range,
    /// with Gaussian noise proportional to it. Deterministic given `rng`.
    pub fn estimate(
        &self,
        world: &StaticWorld,
        pose: &Pose2,
        source: DepthSource,
        rng: &mut ChaCha8Rng,
    ) -> DepthScan {
        let origin = Point2::from(pose.translation.vector);
        let noise_fraction = match source {
            DepthSource::Live => self.config.noise_fraction,
            DepthSource::Reconstruction => {
                self.config.noise_fraction * self.config.reconstruction_noise_scale
            }
        };
        let visibility = |o: &crate::world::Obstacle| match source {
            DepthSource::Live => o.kind.live_depth_visibility(),
            DepthSource::Reconstruction => o.kind.reconstruction_visibility(),
        };
        let max = self.config.max_range;
        let fan = match source {
            DepthSource::Live => &self.live,
            DepthSource::Reconstruction => &self.reconstruction,
        };
        let ranges = fan
            .directions
            .iter()
            .map(|d| {
                let dir = pose.rotation * d;
                // Walk the ray: stop at the first obstacle the estimator sees,
                // restart behind any it misses.
                let mut start = 0.0;
                loop {
                    let from = origin + dir * start;
                    let hit = world.cast_ray(from, dir, max - start, |o| visibility(o) > 0.0)?;
                    let obstacle = &world.obstacles()[hit.obstacle];
                    let p = visibility(obstacle);
                    let range = start + hit.distance;
                    if p >= 1.0 || rng.random::<f32>() < p {
                        let n: f32 = StandardNormal.sample(rng);
                        let noisy = range * (1.0 + noise_fraction * n);
                        return Some(noisy.clamp(self.config.min_range, max));
                    }
                    let exit = ray_interval(&obstacle.collider, from, dir)
                        .map_or(hit.distance, |(_, t_out)| t_out);
                    start += exit.max(hit.distance) + 1e-3;
                    if start >= max {
                        return None;
                    }
                }
            })
            .collect();
        DepthScan {
            azimuths: fan.azimuths.clone(),
            ranges,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::test_scene::{wall_toml, world_from_toml};
    use rand::SeedableRng;

    fn scan(world: &StaticWorld, source: DepthSource, seed: u64) -> DepthScan {
        let est = DepthEstimator::new(DepthEstimatorConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        est.estimate(world, &Pose2::identity(), source, &mut rng)
    }

    /// Rays within `half_angle` of straight ahead.
    fn ahead(s: &DepthScan, half_angle: f32) -> impl Iterator<Item = (f32, Option<f32>)> + '_ {
        s.azimuths
            .iter()
            .zip(&s.ranges)
            .filter(move |(a, _)| a.abs() < half_angle)
            .map(|(a, r)| (*a, *r))
    }

    #[test]
    fn sees_a_wall_at_the_right_range_within_noise() {
        let world = world_from_toml(&wall_toml("walls", 5.0, 20.0, [200, 200, 200]));
        for source in [DepthSource::Live, DepthSource::Reconstruction] {
            let s = scan(&world, source, 1);
            let mut rel = Vec::new();
            for (a, r) in ahead(&s, 0.8) {
                let truth = 4.925 / a.cos();
                let r = r.expect("wall within range");
                rel.push(r / truth - 1.0);
            }
            // 0.8 rad either side of ahead is 16.3 live ray spacings (2 pi /
            // 128) and 32.6 reconstruction spacings (2 pi / 256), rays at
            // half-spacing offsets: 2 x 16 and 2 x 33 rays.
            let expected = match source {
                DepthSource::Live => 32,
                DepthSource::Reconstruction => 66,
            };
            assert_eq!(rel.len(), expected);
            let mean = rel.iter().sum::<f32>() / rel.len() as f32;
            let std =
                (rel.iter().map(|e| (e - mean).powi(2)).sum::<f32>() / rel.len() as f32).sqrt();
            let sigma = match source {
                DepthSource::Live => 0.05,
                DepthSource::Reconstruction => 0.05 / 3.0,
            };
            assert!(mean.abs() < 0.5 * sigma, "{source:?} mean {mean}");
            assert!(
                (0.6 * sigma..1.5 * sigma).contains(&std),
                "{source:?} std {std}"
            );
            assert!(rel.iter().all(|e| e.abs() < 5.0 * sigma));
        }
        assert_eq!(
            scan(&world, DepthSource::Live, 7),
            scan(&world, DepthSource::Live, 7)
        );
        assert_eq!(scan(&world, DepthSource::Live, 7).ranges.len(), 128);
    }

    #[test]
    fn reconstruction_is_denser_than_the_live_estimate() {
        let world = world_from_toml(&wall_toml("walls", 5.0, 20.0, [200, 200, 200]));
        let live = scan(&world, DepthSource::Live, 3);
        let recon = scan(&world, DepthSource::Reconstruction, 3);
        assert_eq!(live.ranges.len(), 128);
        assert_eq!(recon.ranges.len(), 256);
        assert_eq!(recon.azimuths.len(), recon.ranges.len());
        // Same angular convention: the first ray looks just left of straight back.
        assert!(
            (recon.azimuths[0] - (std::f32::consts::PI - std::f32::consts::PI / 256.0)).abs()
                < 1e-5
        );
        let bad = DepthEstimatorConfig {
            reconstruction_rays: 0,
            ..DepthEstimatorConfig::default()
        };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn misses_glass_and_returns_the_wall_behind() {
        let mut body = wall_toml("walls", 5.0, 20.0, [200, 200, 200]);
        body.push_str(&wall_toml("glass", 2.0, 20.0, [170, 205, 215]));
        let world = world_from_toml(&body);
        for source in [DepthSource::Live, DepthSource::Reconstruction] {
            let s = scan(&world, source, 2);
            for (a, r) in ahead(&s, 0.5) {
                let r = r.expect("wall behind the glass");
                assert!(r > 4.925 / a.cos() * 0.8, "{source:?} {a}: {r}");
            }
        }
    }

    #[test]
    fn live_misses_most_small_object_rays_and_reconstruction_fewer() {
        let mut body = wall_toml("walls", 5.0, 20.0, [200, 200, 200]);
        body.push_str(
            "[[small_objects]]\nshape = { type = \"box\", center = [2.0, 0.0], size = [0.4, 8.0] }\nheight = 0.2\n",
        );
        let world = world_from_toml(&body);
        let seen_fraction = |source| {
            let (mut seen, mut total) = (0, 0);
            for seed in 0..20 {
                for (_, r) in ahead(&scan(&world, source, seed), 0.7) {
                    total += 1;
                    seen += (r.expect("wall or object") < 3.0) as usize;
                }
            }
            seen as f32 / total as f32
        };
        let live = seen_fraction(DepthSource::Live);
        let recon = seen_fraction(DepthSource::Reconstruction);
        assert!((0.08..0.25).contains(&live), "live {live}");
        assert!((0.4..0.6).contains(&recon), "reconstruction {recon}");
    }

    #[test]
    fn nothing_beyond_max_range() {
        let world = world_from_toml(&wall_toml("walls", 10.0, 20.0, [200, 200, 200]));
        let s = scan(&world, DepthSource::Live, 3);
        assert!(ahead(&s, 0.5).all(|(_, r)| r.is_none()));
        assert!(s.ranges.iter().all(Option::is_none));
    }

    #[test]
    fn ranges_stay_finite_and_in_bounds_from_random_poses() {
        use rand::Rng;
        let mut body = String::from(
            "[[walls]]\npoints = [[-8.0, -8.0], [8.0, -8.0], [8.0, 8.0], [-8.0, 8.0]]\nclosed = true\n",
        );
        body.push_str(&wall_toml("glass", 3.0, 4.0, [170, 205, 215]));
        body.push_str(
            "[[furniture]]\nshape = { type = \"circle\", center = [-3.0, 3.0], radius = 0.5 }\n",
        );
        for k in 0..10 {
            body.push_str(&format!(
                "[[small_objects]]\nshape = {{ type = \"circle\", center = [{}, 1.0], radius = 0.2 }}\nthin_legged = {}\n",
                k as f32 - 5.0,
                k % 2 == 0
            ));
        }
        let world = world_from_toml(&body);
        let est = DepthEstimator::new(DepthEstimatorConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..300 {
            let pose = selfi_core::pose_from_xyt(
                rng.random_range(-7.5..7.5),
                rng.random_range(-7.5..7.5),
                rng.random_range(-3.2..3.2),
            );
            for source in [DepthSource::Live, DepthSource::Reconstruction] {
                let s = est.estimate(&world, &pose, source, &mut rng);
                for r in s.ranges.iter().flatten() {
                    assert!(r.is_finite() && (0.05..=8.0).contains(r), "{r}");
                }
            }
        }
    }

    #[test]
    fn azimuths_follow_the_panorama_convention() {
        let est = DepthEstimator::new(DepthEstimatorConfig::default());
        let a = est.azimuths();
        assert_eq!(a.len(), 128);
        assert!((a[0] - (std::f32::consts::PI - std::f32::consts::PI / 128.0)).abs() < 1e-6);
        assert!((a[64] + std::f32::consts::PI / 128.0).abs() < 1e-6);
    }

    #[test]
    fn validate_names_the_field() {
        DepthEstimatorConfig::default().validate().unwrap();
        let c = DepthEstimatorConfig {
            rays: 0,
            ..DepthEstimatorConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("depth_estimator.rays")
        );
    }
}
