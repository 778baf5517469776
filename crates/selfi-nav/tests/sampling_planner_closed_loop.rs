//! Closed-loop check of the navigation stack and the sampling planner
//! without a simulator: an ideal unicycle robot drives a 10 m x 10 m square
//! route with a pillar on it, seen through a hand-computed depth scan.

use nalgebra::{Point2, Vector2};
use selfi_core::constants::{CONTROL_DT, ROBOT_BODY_RADIUS};
use selfi_core::{
    Action, CameraFrame, DepthScan, Events, GroundTruth, ImuReading, Observation, OdometryReading,
    Pose2, pose_from_xyt,
};
use selfi_nav::{
    Controller, MapNode, NavigationStack, NavigationStackConfig, SamplingPlanner,
    SamplingPlannerConfig, TopologicalMap, UnicycleModel,
};

const SIDE: f32 = 10.0;
const PILLAR: Vector2<f32> = Vector2::new(5.0, 0.2);
const PILLAR_RADIUS: f32 = 0.3;
const RAYS: usize = 360;
const DEPTH_RANGE: f32 = 8.0;

/// Nodes every 1 m around the square, counter-clockwise from the origin.
/// Map frame = world frame.
fn map() -> TopologicalMap {
    let n = (4.0 * SIDE) as usize;
    let nodes = (0..n)
        .map(|i| {
            let s = i as f32;
            let (x, y, t) = if s < SIDE {
                (s, 0.0, 0.0)
            } else if s < 2.0 * SIDE {
                (SIDE, s - SIDE, std::f32::consts::FRAC_PI_2)
            } else if s < 3.0 * SIDE {
                (3.0 * SIDE - s, SIDE, std::f32::consts::PI)
            } else {
                (0.0, 4.0 * SIDE - s, -std::f32::consts::FRAC_PI_2)
            };
            let pose = pose_from_xyt(x, y, t);
            MapNode {
                goal_image: CameraFrame::black(2),
                pose,
                pose_gt: Some(pose),
            }
        })
        .collect();
    TopologicalMap {
        nodes,
        markers: vec![],
    }
}

/// Range along a ray from `origin` in direction `dir` (unit) to the pillar.
fn ray_to_pillar(origin: Vector2<f32>, dir: Vector2<f32>) -> Option<f32> {
    let oc = origin - PILLAR;
    let b = oc.dot(&dir);
    let c = oc.norm_squared() - PILLAR_RADIUS * PILLAR_RADIUS;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0 && t <= DEPTH_RANGE).then_some(t)
}

fn observe(pose: &Pose2, time: f32) -> Observation {
    let azimuths: Vec<f32> = (0..RAYS)
        .map(|i| std::f32::consts::PI - (i as f32 + 0.5) * std::f32::consts::TAU / RAYS as f32)
        .collect();
    let ranges = azimuths
        .iter()
        .map(|&phi| {
            let dir = pose.rotation * Vector2::new(phi.cos(), phi.sin());
            ray_to_pillar(pose.translation.vector, dir)
        })
        .collect();
    Observation {
        time,
        frame: CameraFrame::black(2),
        depth: DepthScan { azimuths, ranges },
        odometry: OdometryReading {
            pose: *pose,
            session: 0,
        },
        markers: vec![],
        pedestrians: vec![],
        imu: ImuReading::default(),
        bumper: false,
        events: Events::default(),
    }
}

fn ground_truth(pose: &Pose2, time: f32) -> GroundTruth {
    GroundTruth {
        time,
        robot_pose: *pose,
        robot_velocity: Action::STOP,
        applied_command: Action::STOP,
        pedestrians: vec![],
        contacts: vec![],
        on_uneven_floor: false,
        nearest_pedestrian: None,
        nearest_static: (pose.translation.vector - PILLAR).norm() - PILLAR_RADIUS,
    }
}

/// Distance from a point to the square route (m).
fn distance_to_route(p: &Point2<f32>) -> f32 {
    let corners = [
        Vector2::new(0.0, 0.0),
        Vector2::new(SIDE, 0.0),
        Vector2::new(SIDE, SIDE),
        Vector2::new(0.0, SIDE),
    ];
    (0..4)
        .map(|i| {
            let a = corners[i];
            let b = corners[(i + 1) % 4];
            let t = ((p.coords - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
            (p.coords - (a + (b - a) * t)).norm()
        })
        .fold(f32::INFINITY, f32::min)
}

#[test]
fn planner_drives_two_laps_around_the_pillar() {
    let mut stack = NavigationStack::new(map(), NavigationStackConfig::default()).unwrap();
    let mut planner = SamplingPlanner::new(SamplingPlannerConfig::default()).unwrap();
    planner.reset();
    let robot = UnicycleModel::default();
    let mut pose = Pose2::identity();
    let mut action = Action::STOP;
    let mut min_clearance = f32::INFINITY;
    let mut max_off_route: f32 = 0.0;
    let mut steps = 0;
    let mut path_length = 0.0;
    while stack.goal_tracker().laps_completed() < 2 {
        assert!(steps < 1200, "two laps not done after {steps} steps");
        let t = steps as f32 * CONTROL_DT;
        let obs = observe(&pose, t);
        let gt = ground_truth(&pose, t);
        let input = stack.update(&obs, action, Some(&gt));
        action = planner.act(&input);
        let next = robot.step(&pose, action);
        path_length += (next.translation.vector - pose.translation.vector).norm();
        pose = next;
        min_clearance = min_clearance.min(gt.nearest_static);
        max_off_route =
            max_off_route.max(distance_to_route(&Point2::from(pose.translation.vector)));
        steps += 1;
    }
    eprintln!(
        "two laps of 40 m in {steps} steps ({:.1} s), {path_length:.1} m driven, \
         min clearance to the pillar {min_clearance:.2} m, max distance from the route {max_off_route:.2} m",
        steps as f32 * CONTROL_DT
    );
    // Two laps of the square, corners cut by at most ~1 m each.
    assert!(path_length > 72.0, "{path_length} m driven");
    // Mostly at the top speed: at least 0.4 m/s on average.
    assert!(
        path_length / (steps as f32 * CONTROL_DT) > 0.4,
        "{path_length} m in {steps} steps"
    );
    // Never touched the pillar (body radius 0.3 m) and kept about the
    // planner's margin r_r = 0.5 m (checked at the primitives' poses only).
    assert!(
        min_clearance > ROBOT_BODY_RADIUS,
        "clearance {min_clearance}"
    );
    assert!(min_clearance > 0.4, "clearance {min_clearance}");
    assert!(max_off_route < 1.5, "left the route by {max_off_route} m");
}
