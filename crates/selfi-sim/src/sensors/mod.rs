//! The robot's sensors besides the camera (SPEC S2.3, S4.1): monocular depth,
//! IMU, visual odometry, AR-marker and pedestrian detectors.

mod config_error;
mod depth_estimator;
mod imu;
mod marker_detector;
mod pedestrian_detector;
mod visual_odometry;

pub use config_error::SensorConfigError;
pub use depth_estimator::{DepthEstimator, DepthEstimatorConfig, DepthSource};
pub use imu::{FULL_BUMP_SPEED, Imu, ImuConfig};
pub use marker_detector::{
    MAX_VIEWING_ANGLE, MOUNT_DISTANCE, MarkerDetector, MarkerDetectorConfig,
};
pub use pedestrian_detector::{BEARING_NOISE, PedestrianDetector, PedestrianDetectorConfig};
pub use visual_odometry::{FRESH_FRAME_EXTENT, VisualOdometry, VisualOdometryConfig};
