//! Visual odometry: pose increments with drift proportional to motion, and a
//! fresh arbitrary frame after every reboot (SPEC S2.3, S3.2).

use nalgebra::Vector2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use selfi_core::{OdometryReading, Pose2, pose_from_xyt};
use serde::{Deserialize, Serialize};

use super::SensorConfigError;

/// Half side of the square in which a fresh odometry frame places the robot (m).
pub const FRESH_FRAME_EXTENT: f32 = 10.0;

/// Drift model of the visual odometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VisualOdometryConfig {
    /// Standard deviation of the translation error per axis, per metre
    /// travelled (default: `0.02` m/m).
    pub translation_noise: f32,
    /// Standard deviation of the heading error per metre travelled and per
    /// radian turned (default: `0.01` rad/m and rad/rad).
    pub rotation_noise: f32,
}

impl Default for VisualOdometryConfig {
    fn default() -> Self {
        Self {
            translation_noise: 0.02,
            rotation_noise: 0.01,
        }
    }
}

impl VisualOdometryConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        SensorConfigError::check_range(
            "visual_odometry.translation_noise",
            self.translation_noise,
            0.0,
            1.0,
            "in [0, 1] m/m",
        )?;
        SensorConfigError::check_range(
            "visual_odometry.rotation_noise",
            self.rotation_noise,
            0.0,
            1.0,
            "in [0, 1] rad/m",
        )
    }
}

/// Visual odometry integrating noisy motion increments in its own frame.
#[derive(Debug, Clone)]
pub struct VisualOdometry {
    config: VisualOdometryConfig,
    pose: Pose2,
    session: u32,
}

impl VisualOdometry {
    /// Odometry with `config`, at the identity of session 0 until [`Self::reset`].
    pub fn new(config: VisualOdometryConfig) -> Self {
        Self {
            config,
            pose: Pose2::identity(),
            session: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &VisualOdometryConfig {
        &self.config
    }

    /// Start of an episode: session 0 in a fresh arbitrary frame.
    pub fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.session = 0;
        self.pose = fresh_frame(rng);
    }

    /// Integrate the true motion increment of one step, `true_delta` being
    /// the pose at the end of the step in the robot frame at its start.
    pub fn update(&mut self, true_delta: &Pose2, rng: &mut ChaCha8Rng) {
        let t = true_delta.translation.vector;
        let dist = t.norm();
        let turn = true_delta.rotation.angle().abs();
        let nx: f32 = StandardNormal.sample(rng);
        let ny: f32 = StandardNormal.sample(rng);
        let nt: f32 = StandardNormal.sample(rng);
        let sigma_t = self.config.translation_noise * dist;
        let sigma_r = self.config.rotation_noise * (dist + turn);
        let noisy = Pose2::new(
            t + Vector2::new(nx, ny) * sigma_t,
            true_delta.rotation.angle() + nt * sigma_r,
        );
        self.pose *= noisy;
    }

    /// Battery swap: a fresh arbitrary frame, `session += 1`.
    pub fn reboot(&mut self, rng: &mut ChaCha8Rng) {
        self.session += 1;
        self.pose = fresh_frame(rng);
    }

    /// The current reading.
    pub fn reading(&self) -> OdometryReading {
        OdometryReading {
            pose: self.pose,
            session: self.session,
        }
    }
}

fn fresh_frame(rng: &mut ChaCha8Rng) -> Pose2 {
    pose_from_xyt(
        rng.random_range(-FRESH_FRAME_EXTENT..FRESH_FRAME_EXTENT),
        rng.random_range(-FRESH_FRAME_EXTENT..FRESH_FRAME_EXTENT),
        rng.random_range(-std::f32::consts::PI..std::f32::consts::PI),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use selfi_core::relative_pose;

    /// Mean position error after driving `steps` straight steps of 0.15 m.
    fn mean_error(steps: usize) -> f32 {
        let mut total = 0.0;
        let runs = 200;
        for seed in 0..runs {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut vo = VisualOdometry::new(VisualOdometryConfig::default());
            vo.reset(&mut rng);
            let start = vo.reading().pose;
            let delta = pose_from_xyt(0.15, 0.0, 0.0);
            for _ in 0..steps {
                vo.update(&delta, &mut rng);
            }
            let rel = relative_pose(&start, &vo.reading().pose);
            let truth = Vector2::new(0.15 * steps as f32, 0.0);
            total += (rel.translation.vector - truth).norm();
        }
        total / runs as f32
    }

    #[test]
    fn drift_grows_with_distance() {
        let short = mean_error(20);
        let long = mean_error(200);
        assert!(short > 0.0);
        assert!(long > 3.0 * short, "short {short} long {long}");
    }

    #[test]
    fn no_motion_no_drift() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut vo = VisualOdometry::new(VisualOdometryConfig::default());
        vo.reset(&mut rng);
        let before = vo.reading();
        for _ in 0..100 {
            vo.update(&Pose2::identity(), &mut rng);
        }
        assert_eq!(vo.reading(), before);
    }

    #[test]
    fn reboot_changes_session_and_frame() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut vo = VisualOdometry::new(VisualOdometryConfig::default());
        vo.reset(&mut rng);
        let before = vo.reading();
        assert_eq!(before.session, 0);
        vo.reboot(&mut rng);
        let after = vo.reading();
        assert_eq!(after.session, 1);
        assert!((after.pose.translation.vector - before.pose.translation.vector).norm() > 1e-3);
        vo.reset(&mut rng);
        assert_eq!(vo.reading().session, 0);
    }

    #[test]
    fn validate_names_the_field() {
        let c = VisualOdometryConfig {
            rotation_noise: f32::INFINITY,
            ..VisualOdometryConfig::default()
        };
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("visual_odometry.rotation_noise"), "{e}");
    }
}
