//! What a policy, a reward or a controller may see: sensor estimates only.
//!
//! Ground truth travels on a separate channel ([`crate::GroundTruth`]) that
//! only metrics, the scripted teleoperator and the `*` baseline's goal pose use.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::Pose2;

/// One omnidirectional camera frame, `6 x H x H`, 8-bit RGB, channel-major (CHW).
///
/// The renderer produces an `H x 2H` equirectangular panorama whose column `c`
/// looks at azimuth `phi(c) = pi - (c + 0.5) * pi / H` in the robot frame
/// (column 0 looks backwards-left, column `H` straight ahead). The frame is the
/// panorama split into a front half (columns `H/2 .. 3H/2`, azimuth `+pi/2 ..
/// -pi/2`) on channels 0..3 and a back half (columns `3H/2 .. 2H` then `0 ..
/// H/2`) on channels 3..6, as the paper splits its dual-fisheye image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraFrame {
    /// Image height `H` in pixels (each half is `H x H`).
    pub size: usize,
    /// Pixels, `6 * H * H` bytes, index `(c * H + row) * H + col`.
    pub data: Vec<u8>,
}

impl CameraFrame {
    /// Number of channels of one frame (front RGB + back RGB).
    pub const CHANNELS: usize = 6;

    /// An all-black frame of size `H`.
    pub fn black(size: usize) -> Self {
        Self {
            size,
            data: vec![0; Self::CHANNELS * size * size],
        }
    }

    /// Value of channel `c`, row `row`, column `col`.
    pub fn get(&self, c: usize, row: usize, col: usize) -> u8 {
        self.data[(c * self.size + row) * self.size + col]
    }
}

/// Visual-odometry reading: pose of the robot in the odometry's own frame.
///
/// The odometry frame is arbitrary and changes after every reboot (battery
/// swap); `session` counts reboots so a consumer can detect them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OdometryReading {
    /// Pose in the current odometry frame (drifts with motion).
    pub pose: Pose2,
    /// Odometry session, incremented on every reboot.
    pub session: u32,
}

/// An AR marker seen by the fiducial camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MarkerDetection {
    /// Marker identifier (unique within a scenario).
    pub id: u32,
    /// Marker pose in the robot frame (noisy), `T^{AR_r}`.
    pub pose_in_robot: Pose2,
}

/// A pedestrian reported by the detector + monocular depth pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PedestrianDetection {
    /// Tracker identity (stable while the person stays detected).
    pub track_id: u32,
    /// Position of the person's centre in the robot frame (m, noisy).
    pub position: Vector2<f32>,
}

/// Estimated depth per panorama column (monocular depth on the camera image).
///
/// Glass is invisible to it and small or thin objects are mostly missing:
/// this is the deliberate model error SELFI's online phase corrects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DepthScan {
    /// Azimuth of each ray in the robot frame (rad), one per panorama column.
    pub azimuths: Vec<f32>,
    /// Estimated range to the first static surface (m); `None` where nothing
    /// was estimated within range.
    pub ranges: Vec<Option<f32>>,
}

/// IMU reading.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ImuReading {
    /// Magnitude of the vertical acceleration deviation from gravity (m/s^2).
    pub vertical_accel: f32,
}

/// Discrete events of one control step, from the robot's own sensors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Events {
    /// The bumper fired during the step.
    pub collision: bool,
    /// The IMU exceeded the bumpiness threshold during the step.
    pub bumpy: bool,
}

/// Everything the robot reports after one control step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Time since reset (s).
    pub time: f32,
    /// Omnidirectional camera frame.
    pub frame: CameraFrame,
    /// Estimated depth per panorama column.
    pub depth: DepthScan,
    /// Visual odometry.
    pub odometry: OdometryReading,
    /// AR markers detected this step.
    pub markers: Vec<MarkerDetection>,
    /// Pedestrians detected this step.
    pub pedestrians: Vec<PedestrianDetection>,
    /// IMU reading (peak over the step).
    pub imu: ImuReading,
    /// Bumper state at the end of the step.
    pub bumper: bool,
    /// Events during the step.
    pub events: Events,
}

impl Observation {
    /// An observation with nothing in it: a black `H = size` frame, no depth,
    /// identity odometry in session 0, no detections, no events, time 0.
    /// The starting point for hand-built observations (tests, replays).
    pub fn empty(size: usize) -> Self {
        Self {
            time: 0.0,
            frame: CameraFrame::black(size),
            depth: DepthScan {
                azimuths: Vec::new(),
                ranges: Vec::new(),
            },
            odometry: OdometryReading {
                pose: Pose2::identity(),
                session: 0,
            },
            markers: Vec::new(),
            pedestrians: Vec::new(),
            imu: ImuReading::default(),
            bumper: false,
            events: Events::default(),
        }
    }
}
