//! Pedestrians are not perfect avoiders (SPEC S2.4): a robot that drives into
//! an inattentive pedestrian's path touches them, a robot that stands still
//! is never walked into.

use selfi_core::constants::{PEDESTRIAN_RADIUS, ROBOT_BODY_RADIUS};
use selfi_core::{Action, ContactKind, Robot, pose_from_xyt};
use selfi_sim::crowd::CrowdConfig;
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;

/// Floating-point slack on non-overlap (m), as in `tests/invariants.rs`.
const SLACK: f32 = 1e-4;

/// A 20 m x 20 m room (the robot's own route is out of the way) with the
/// given `[[pedestrians]]` tables.
fn room(pedestrians: &str) -> Scenario {
    let text = format!(
        r#"
name = "room"
[[walls]]
points = [[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]]
closed = true
[route]
waypoints = [[-8.0, -8.0], [-8.0, -5.0], [-5.0, -5.0], [-5.0, -8.0], [-8.0, -8.0]]
{pedestrians}
"#
    );
    Scenario::from_toml_str(&text, "room").unwrap()
}

fn config(crowd: CrowdConfig) -> SimConfig {
    SimConfig {
        crowd,
        ..SimConfig::tiny().with_render(false)
    }
}

fn inattentive() -> CrowdConfig {
    CrowdConfig {
        inattentive_share: 1.0,
        ..CrowdConfig::default()
    }
}

/// The pedestrian avoidance of the earlier model: attentive, instant
/// perception and acceleration, keeping 0.15 m beyond the robot's body.
fn perfect_avoider() -> CrowdConfig {
    CrowdConfig {
        inattentive_share: 0.0,
        reaction_time: 0.0,
        max_acceleration: 100.0,
        robot_clearance: 0.15,
        ..CrowdConfig::default()
    }
}

/// One pedestrian crosses the robot's path (north to south along `x = 0`
/// from `y = y0`, 1 m/s) while the robot drives east along `y = 0` from
/// `x = -3` at a constant 0.5 m/s. Returns the pedestrian contacts (steps
/// with one) and the closest centre distance.
///
/// With the defaults the robot touches the pedestrian for `y0` in about
/// [5.25, 6.25] m (the pedestrian is at the crossing up to 1 s before the
/// robot); the tests use the middle of that window.
fn drive_across(crowd: CrowdConfig, y0: f32) -> (usize, f32) {
    let scenario = room(&format!(
        r#"
[[pedestrians]]
route = [[0.0, {y0}], [0.0, -6.0]]
speed = 1.0
mode = "once"
"#
    ));
    let mut sim = Simulator::new(scenario, config(crowd)).unwrap();
    sim.reset(0).unwrap();
    sim.set_robot_pose(pose_from_xyt(-3.0, 0.0, 0.0)).unwrap();
    let (mut contacts, mut closest) = (0, f32::INFINITY);
    for _ in 0..(15 * 3) {
        sim.step(Action::new(0.5, 0.0)).unwrap();
        let gt = sim.truth();
        contacts += usize::from(gt.contacts.contains(&ContactKind::Pedestrian));
        closest = closest.min(gt.nearest_pedestrian.unwrap_or(f32::INFINITY));
    }
    (contacts, closest)
}

#[test]
fn a_robot_driving_into_an_inattentive_pedestrians_path_makes_contact() {
    let (contacts, closest) = drive_across(inattentive(), 5.75);
    assert!(contacts > 0, "no contact; closest {closest} m");
    assert!(closest >= ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS - SLACK);
    // The same encounter with the old perfect avoider never touches.
    let (contacts, closest) = drive_across(perfect_avoider(), 5.75);
    assert_eq!(contacts, 0, "perfect avoider touched; closest {closest} m");
}

#[test]
fn a_robot_standing_still_is_never_walked_into() {
    // Streams in both directions whose routes run straight through the robot
    // parked at the origin, for two minutes.
    let scenario = room(
        r#"
[[pedestrians]]
route = [[-6.0, 0.0], [6.0, 0.0]]
mode = "ping_pong"
repeat = { count = 3, interval = 5.0 }
[[pedestrians]]
route = [[0.05, 6.0], [0.05, -6.0]]
mode = "ping_pong"
spawn_time = 2.5
repeat = { count = 2, interval = 5.0 }
"#,
    );
    for crowd in [
        CrowdConfig {
            inattentive_share: 0.0,
            ..CrowdConfig::default()
        },
        inattentive(),
        // Noticing only when almost touching and braking slowly: they do walk
        // up to the robot's body, and the hard constraint alone stops them.
        CrowdConfig {
            notice_distance: 0.05,
            max_acceleration: 0.5,
            ..inattentive()
        },
    ] {
        let (share, touching) = (crowd.inattentive_share, crowd.notice_distance < 0.1);
        let mut sim = Simulator::new(scenario.clone(), config(crowd)).unwrap();
        sim.reset(3).unwrap();
        sim.set_robot_pose(pose_from_xyt(0.0, 0.0, 0.3)).unwrap();
        let mut closest = f32::INFINITY;
        let mut passed = 0usize;
        for k in 0..(120 * 3) {
            sim.step(Action::STOP).unwrap();
            let gt = sim.truth();
            assert!(
                gt.contacts.is_empty(),
                "share {share} step {k}: {:?}",
                gt.contacts
            );
            assert!(!sim.truth().robot_velocity.v.is_nan());
            if let Some(d) = gt.nearest_pedestrian {
                closest = closest.min(d);
            }
            // Pedestrians keep getting past the robot (no deadlock in front of it).
            passed += gt
                .pedestrians
                .iter()
                .filter(|p| p.position.norm() > 4.0)
                .count();
        }
        assert!(
            closest >= ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS - SLACK,
            "share {share}: closest {closest} m"
        );
        assert!(
            closest < ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS + 0.5,
            "share {share}: the routes do come close ({closest} m)"
        );
        if touching {
            assert!(
                closest < ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS + 0.01,
                "share {share}: they reach the body ({closest} m)"
            );
        }
        assert!(
            passed > 300,
            "share {share}: only {passed} pedestrian-steps far out"
        );
    }
}
