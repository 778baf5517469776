//! Configuration of the simulator: camera, sensors, robot, crowd and run options.

use serde::{Deserialize, Serialize};

use crate::crowd::CrowdConfig;
use crate::render::CameraConfig;
use crate::robot_dynamics::RobotDynamicsConfig;
use crate::scenario::ObstacleSet;
use crate::sensors::{
    DepthEstimatorConfig, ImuConfig, MarkerDetectorConfig, PedestrianDetectorConfig,
    VisualOdometryConfig,
};
use crate::sim_error::ConfigError;

/// Everything that parameterises a [`crate::simulator::Simulator`] besides the
/// scenario and the episode seed.
///
/// Presets differ only in the camera resolution (and the matching number of
/// depth rays, one per panorama column): [`SimConfig::tiny`] (`H = 16`, tests),
/// [`SimConfig::cpu`] (`H = 64`, the default), [`SimConfig::paper`] (`H = 128`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Omnidirectional camera (default: [`CameraConfig::cpu`], `H = 64`).
    pub camera: CameraConfig,
    /// Render camera frames (default: `true`). When `false` every observation
    /// carries an all-black frame of the configured size; nothing else changes
    /// (ground truth and the other sensors are bitwise the same).
    pub render: bool,
    /// Which small-object set is placed (default: `train`).
    pub obstacle_set: ObstacleSet,
    /// Whether pedestrians see and touch the robot (default: `true`). `false`
    /// is the counterfactual run of SPEC S2.4: the robot is still simulated,
    /// sensed and collides with static geometry, but it is absent from the
    /// pedestrians' ORCA problem and from pedestrian contacts, so the crowd
    /// evolves exactly as without a robot.
    pub robot_present: bool,
    /// Period of visual-odometry reboots (battery swaps) in simulated seconds
    /// (default: `None`, never). After each reboot the odometry starts a fresh,
    /// arbitrary frame.
    pub vo_reboot_period: Option<f32>,
    /// At most this many pedestrians, nearest first within the camera range,
    /// are drawn in a frame (default: `32`).
    pub max_pedestrians_in_view: usize,
    /// Cap of the ground-truth distance to the nearest static obstacle
    /// (default: `10.0` m).
    pub static_distance_range: f32,
    /// Robot actuation.
    pub robot: RobotDynamicsConfig,
    /// Pedestrian model.
    pub crowd: CrowdConfig,
    /// Monocular depth estimate (default rays: `2 H`).
    pub depth_estimator: DepthEstimatorConfig,
    /// IMU.
    pub imu: ImuConfig,
    /// Visual odometry drift.
    pub visual_odometry: VisualOdometryConfig,
    /// AR-marker detector.
    pub marker_detector: MarkerDetectorConfig,
    /// Pedestrian detector.
    pub pedestrian_detector: PedestrianDetectorConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            camera: CameraConfig::cpu(),
            render: true,
            obstacle_set: ObstacleSet::Train,
            robot_present: true,
            vo_reboot_period: None,
            max_pedestrians_in_view: 32,
            static_distance_range: 10.0,
            robot: RobotDynamicsConfig::default(),
            crowd: CrowdConfig::default(),
            depth_estimator: DepthEstimatorConfig {
                rays: 2 * CameraConfig::cpu().size,
                ..DepthEstimatorConfig::default()
            },
            imu: ImuConfig::default(),
            visual_odometry: VisualOdometryConfig::default(),
            marker_detector: MarkerDetectorConfig::default(),
            pedestrian_detector: PedestrianDetectorConfig::default(),
        }
    }
}

impl SimConfig {
    /// Test preset: `H = 16`.
    pub fn tiny() -> Self {
        Self::default().with_camera(CameraConfig::tiny())
    }

    /// CPU preset (the default): `H = 64`.
    pub fn cpu() -> Self {
        Self::default()
    }

    /// The paper's resolution: `H = 128`.
    pub fn paper() -> Self {
        Self::default().with_camera(CameraConfig::paper())
    }

    /// Use `camera`, with one depth ray per panorama column (`2 H`).
    pub fn with_camera(mut self, camera: CameraConfig) -> Self {
        self.camera = camera;
        self.depth_estimator.rays = 2 * camera.size;
        self
    }

    /// Render frames or not.
    pub fn with_render(mut self, render: bool) -> Self {
        self.render = render;
        self
    }

    /// Make the robot visible to the pedestrians or not (counterfactual run).
    pub fn with_robot_present(mut self, present: bool) -> Self {
        self.robot_present = present;
        self
    }

    /// Place the small-object set `set`.
    pub fn with_obstacle_set(mut self, set: ObstacleSet) -> Self {
        self.obstacle_set = set;
        self
    }

    /// Reboot the visual odometry every `period` seconds (`None`: never).
    pub fn with_vo_reboot_period(mut self, period: Option<f32>) -> Self {
        self.vo_reboot_period = period;
        self
    }

    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.camera.validate()?;
        if let Some(p) = self.vo_reboot_period
            && !(p.is_finite() && p >= 1.0)
        {
            return Err(ConfigError::new(
                "vo_reboot_period",
                format!("must be at least 1 s, or absent for never (got {p})"),
            ));
        }
        if !(1..=1000).contains(&self.max_pedestrians_in_view) {
            return Err(ConfigError::new(
                "max_pedestrians_in_view",
                format!(
                    "must be in [1, 1000] (got {})",
                    self.max_pedestrians_in_view
                ),
            ));
        }
        if !(self.static_distance_range > 0.0 && self.static_distance_range <= 1000.0) {
            return Err(ConfigError::new(
                "static_distance_range",
                format!(
                    "must be in (0, 1000] m (got {})",
                    self.static_distance_range
                ),
            ));
        }
        self.robot.validate()?;
        self.crowd.validate()?;
        self.depth_estimator.validate()?;
        self.imu.validate()?;
        self.visual_odometry.validate()?;
        self.marker_detector.validate()?;
        self.pedestrian_detector.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid() {
        for (c, h) in [
            (SimConfig::tiny(), 16),
            (SimConfig::cpu(), 64),
            (SimConfig::paper(), 128),
        ] {
            c.validate().unwrap();
            assert_eq!(c.camera.size, h);
            assert_eq!(c.depth_estimator.rays, 2 * h);
        }
        assert_eq!(SimConfig::default(), SimConfig::cpu());
    }

    #[test]
    fn validate_names_the_field() {
        let c = SimConfig {
            vo_reboot_period: Some(0.0),
            ..SimConfig::tiny()
        };
        assert_eq!(c.validate().unwrap_err().field, "vo_reboot_period");
        let mut c = SimConfig::tiny();
        c.robot.velocity_time_constant = -1.0;
        assert_eq!(
            c.validate().unwrap_err().field,
            "robot.velocity_time_constant"
        );
        let mut c = SimConfig::tiny();
        c.camera.size = 7;
        assert_eq!(c.validate().unwrap_err().field, "camera.size");
    }

    #[test]
    fn round_trips_through_toml_with_defaults_filled_in() {
        let c = SimConfig::paper().with_vo_reboot_period(Some(600.0));
        let text = toml::to_string(&c).unwrap();
        let back: SimConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, c);
        let partial: SimConfig = toml::from_str("render = false\n").unwrap();
        assert_eq!(partial, SimConfig::default().with_render(false));
    }
}
