//! Hand-built observations and control inputs for unit tests.

use nalgebra::Vector2;
use selfi_core::constants::TRACK_LENGTH;
use selfi_core::{
    Action, CameraFrame, DepthScan, Events, ImuReading, MarkerDetection, Observation,
    OdometryReading, PedestrianDetection, Pose2,
};

use crate::controller::{ControlInput, Privileged};
use crate::pedestrian_tracks::PedestrianTrack;

/// An observation with a black 2 px frame, an empty depth scan and the given
/// odometry, markers and pedestrians.
pub(crate) fn observation(
    odometry: OdometryReading,
    markers: Vec<MarkerDetection>,
    pedestrians: Vec<PedestrianDetection>,
) -> Observation {
    Observation {
        time: 0.0,
        frame: CameraFrame::black(2),
        depth: DepthScan {
            azimuths: vec![],
            ranges: vec![],
        },
        odometry,
        markers,
        pedestrians,
        imu: ImuReading::default(),
        bumper: false,
        events: Events::default(),
    }
}

/// A control input with the robot at the map origin, the given estimated
/// local goal, points, tracks and privileged data; a static robot past.
pub(crate) fn control_input(
    local_goal: Pose2,
    point_cloud: Vec<Vector2<f32>>,
    pedestrian_tracks: Vec<PedestrianTrack>,
    privileged: Option<Privileged>,
) -> ControlInput {
    ControlInput {
        observation: observation(
            OdometryReading {
                pose: Pose2::identity(),
                session: 0,
            },
            vec![],
            vec![],
        ),
        pose: Pose2::identity(),
        current_node: 0,
        goal_index: 1,
        goal_image: CameraFrame::black(2),
        local_goal,
        point_cloud,
        pedestrian_tracks,
        robot_past: [Pose2::identity(); TRACK_LENGTH],
        previous_action: Action::STOP,
        privileged,
    }
}
