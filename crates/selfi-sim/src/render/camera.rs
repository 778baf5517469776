//! Configuration of the omnidirectional camera (SPEC S2.3).

use serde::{Deserialize, Serialize};

use crate::sensors::SensorConfigError;

/// Omnidirectional camera: an `H x 2H` equirectangular panorama, split into
/// a `6 x H x H` frame (see [`selfi_core::CameraFrame`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Image height `H` in pixels; the panorama is `H x 2H`, each half of the
    /// frame `H x H`. Even, in `8..=512` (default: `64`; paper: `128`).
    pub size: usize,
    /// Height of the camera's optical centre above the floor (default: `1.0` m).
    pub height: f32,
    /// Farthest distance at which geometry is drawn; beyond it the view fades
    /// into the fog colour (default: `30.0` m).
    pub max_range: f32,
    /// Vertical field of view of the panorama, centred on the horizon
    /// (default: `100` degrees = `1.745` rad, so the floor from about 0.85 m
    /// in front of the camera is visible).
    pub vertical_fov: f32,
}

impl CameraConfig {
    /// Test preset: `H = 16`.
    pub fn tiny() -> Self {
        Self {
            size: 16,
            ..Self::cpu()
        }
    }

    /// CPU preset and the default: `H = 64`.
    pub fn cpu() -> Self {
        Self {
            size: 64,
            height: 1.0,
            max_range: 30.0,
            vertical_fov: 100f32.to_radians(),
        }
    }

    /// The paper's resolution: `H = 128`.
    pub fn paper() -> Self {
        Self {
            size: 128,
            ..Self::cpu()
        }
    }

    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        if !(8..=512).contains(&self.size) || !self.size.is_multiple_of(2) {
            return Err(SensorConfigError::BadCount {
                field: "camera.size",
                value: self.size,
                expected: "even and in 8..=512",
            });
        }
        SensorConfigError::check_positive("camera.height", self.height, 3.0, "in (0, 3] m")?;
        SensorConfigError::check_range(
            "camera.max_range",
            self.max_range,
            1.0,
            1000.0,
            "in [1, 1000] m",
        )?;
        SensorConfigError::check_range(
            "camera.vertical_fov",
            self.vertical_fov,
            0.1,
            3.0,
            "in [0.1, 3.0] rad",
        )?;
        Ok(())
    }
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            size: 64,
            height: 1.0,
            max_range: 30.0,
            vertical_fov: 100f32.to_radians(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_default_is_cpu() {
        for c in [
            CameraConfig::tiny(),
            CameraConfig::cpu(),
            CameraConfig::paper(),
        ] {
            c.validate().unwrap();
        }
        assert_eq!(CameraConfig::default(), CameraConfig::cpu());
        assert_eq!(CameraConfig::tiny().size, 16);
        assert_eq!(CameraConfig::paper().size, 128);
    }

    #[test]
    fn validate_names_the_field() {
        let odd = CameraConfig {
            size: 63,
            ..CameraConfig::cpu()
        };
        let e = odd.validate().unwrap_err();
        assert!(e.to_string().contains("camera.size"), "{e}");
        let bad = CameraConfig {
            vertical_fov: f32::NAN,
            ..CameraConfig::cpu()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("camera.vertical_fov")
        );
    }
}
