//! IMU: vertical acceleration, bumpy on uneven floor while moving (SPEC S2.3).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use selfi_core::ImuReading;
use serde::{Deserialize, Serialize};

use super::SensorConfigError;

/// Speed at which bumps on uneven floor reach their full amplitude (m/s);
/// below it they scale linearly, so a robot standing on a mat is not bumpy.
pub const FULL_BUMP_SPEED: f32 = 0.25;

/// IMU model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuConfig {
    /// Peak vertical acceleration above which a step is a "bumpy" event
    /// (default: `1.5` m/s^2).
    pub bumpy_threshold: f32,
    /// Peak vertical acceleration of bumps on uneven floor at full speed
    /// ([`FULL_BUMP_SPEED`] or faster); each step draws `U(0.8, 1.2)` times
    /// it (default: `3.0` m/s^2).
    pub uneven_amplitude: f32,
    /// Standard deviation of the sensor noise on flat floor (default: `0.2` m/s^2).
    pub noise_std: f32,
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            bumpy_threshold: 1.5,
            uneven_amplitude: 3.0,
            noise_std: 0.2,
        }
    }
}

impl ImuConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        SensorConfigError::check_positive(
            "imu.bumpy_threshold",
            self.bumpy_threshold,
            100.0,
            "in (0, 100] m/s^2",
        )?;
        SensorConfigError::check_range(
            "imu.uneven_amplitude",
            self.uneven_amplitude,
            0.0,
            100.0,
            "in [0, 100] m/s^2",
        )?;
        SensorConfigError::check_range(
            "imu.noise_std",
            self.noise_std,
            0.0,
            10.0,
            "in [0, 10] m/s^2",
        )
    }
}

/// The IMU of the robot.
#[derive(Debug, Clone)]
pub struct Imu {
    config: ImuConfig,
}

impl Imu {
    /// An IMU with `config`.
    pub fn new(config: ImuConfig) -> Self {
        Self { config }
    }

    /// The configuration.
    pub fn config(&self) -> &ImuConfig {
        &self.config
    }

    /// Peak vertical acceleration over one control step and whether it is a
    /// bumpy event.
    ///
    /// `on_uneven_fraction` is the fraction of the step's physics sub-steps
    /// spent on uneven floor (0..=1), `speed` the robot's speed (m/s). Every
    /// call draws the same number of random values.
    pub fn measure(
        &self,
        on_uneven_fraction: f32,
        speed: f32,
        rng: &mut ChaCha8Rng,
    ) -> (ImuReading, bool) {
        let noise: f32 = StandardNormal.sample(rng);
        let jitter: f32 = rng.random_range(0.8..1.2);
        let speed_scale = (speed.abs() / FULL_BUMP_SPEED).min(1.0);
        let bump = if on_uneven_fraction > 0.0 {
            self.config.uneven_amplitude * speed_scale * jitter
        } else {
            0.0
        };
        let vertical_accel = (bump + self.config.noise_std * noise).abs();
        let bumpy = vertical_accel > self.config.bumpy_threshold;
        (ImuReading { vertical_accel }, bumpy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn bumpy_only_on_uneven_floor_while_moving() {
        let imu = Imu::new(ImuConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..2000 {
            assert!(!imu.measure(0.0, 0.5, &mut rng).1, "flat floor at speed");
            assert!(!imu.measure(1.0, 0.0, &mut rng).1, "standing on the mat");
            assert!(!imu.measure(0.0, 0.0, &mut rng).1, "standing on flat floor");
            assert!(imu.measure(1.0, 0.5, &mut rng).1, "driving on the mat");
            assert!(imu.measure(0.3, 0.4, &mut rng).1, "entering the mat");
        }
    }

    #[test]
    fn reading_is_noisy_and_deterministic() {
        let imu = Imu::new(ImuConfig::default());
        let mut a = ChaCha8Rng::seed_from_u64(5);
        let mut b = ChaCha8Rng::seed_from_u64(5);
        let ra: Vec<f32> = (0..50)
            .map(|_| imu.measure(0.0, 0.5, &mut a).0.vertical_accel)
            .collect();
        let rb: Vec<f32> = (0..50)
            .map(|_| imu.measure(0.0, 0.5, &mut b).0.vertical_accel)
            .collect();
        assert_eq!(ra, rb);
        let mean = ra.iter().sum::<f32>() / ra.len() as f32;
        // E|N(0, 0.2)| = 0.2 * sqrt(2 / pi) = 0.16.
        assert!((0.1..0.22).contains(&mean), "mean {mean}");
    }

    #[test]
    fn validate_names_the_field() {
        let c = ImuConfig {
            noise_std: -1.0,
            ..ImuConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("imu.noise_std")
        );
        ImuConfig::default().validate().unwrap();
    }
}
