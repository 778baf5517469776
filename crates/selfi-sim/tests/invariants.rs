//! Invariants of the simulator under hundreds of steps of random commands,
//! and the behaviours SPEC S2.2 / S2.4 promise: bumper and stop on contact,
//! command delay, velocity lag and dead zone, pedestrians yielding to and
//! walking around a robot that blocks them.
//!
//! Tolerances: bodies never overlap, up to `1e-4` m of floating-point slack
//! (every sub-step move is checked before it is committed, so the only
//! overlap possible is rounding in the distance computations).

mod common;

use std::collections::BTreeMap;

use nalgebra::Point2;
use selfi_core::constants::{PEDESTRIAN_RADIUS, ROBOT_BODY_RADIUS};
use selfi_core::{Action, ContactKind, GroundTruth, Observation, Robot, pose_from_xyt};
use selfi_sim::crowd::YieldState;
use selfi_sim::sim_bench::RouteDriver;
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;

/// Floating-point slack on non-overlap (m).
const SLACK: f32 = 1e-4;

fn assert_finite_observation(o: &Observation) {
    assert!(o.time.is_finite());
    for r in o.depth.ranges.iter().flatten() {
        assert!(r.is_finite() && *r >= 0.0, "depth {r}");
    }
    assert!(o.depth.azimuths.iter().all(|a| a.is_finite()));
    let [x, y, t] = selfi_core::pose_xyt(&o.odometry.pose);
    assert!(x.is_finite() && y.is_finite() && t.is_finite());
    for m in &o.markers {
        let [x, y, t] = selfi_core::pose_xyt(&m.pose_in_robot);
        assert!(x.is_finite() && y.is_finite() && t.is_finite());
    }
    for p in &o.pedestrians {
        assert!(p.position.x.is_finite() && p.position.y.is_finite());
    }
    assert!(o.imu.vertical_accel.is_finite());
}

fn assert_finite_truth(g: &GroundTruth) {
    let [x, y, t] = selfi_core::pose_xyt(&g.robot_pose);
    assert!(x.is_finite() && y.is_finite() && t.is_finite());
    assert!(g.robot_velocity.is_finite() && g.applied_command.is_finite());
    assert!(g.nearest_static.is_finite());
    assert!(g.nearest_pedestrian.is_none_or(f32::is_finite));
    for p in &g.pedestrians {
        assert!(
            p.position
                .iter()
                .chain(p.velocity.iter())
                .all(|v| v.is_finite())
        );
        assert!(
            p.velocity.norm() < 3.0,
            "pedestrian {} at {} m/s",
            p.id,
            p.velocity.norm()
        );
    }
}

/// Every body is clear of every other body and of static geometry.
fn assert_no_overlap(sim: &Simulator, context: &str) {
    let gt = sim.truth();
    let world = sim.world();
    let robot = Point2::from(gt.robot_pose.translation.vector);
    let d = world.distance_to_static(robot, 10.0);
    assert!(
        d >= ROBOT_BODY_RADIUS - SLACK,
        "{context}: robot {d} m from static"
    );
    for (i, p) in gt.pedestrians.iter().enumerate() {
        let q = Point2::from(p.position);
        let d = world.distance_to_static(q, 10.0);
        assert!(
            d >= PEDESTRIAN_RADIUS - SLACK,
            "{context}: pedestrian {} {d} m from static",
            p.id
        );
        if sim.config().robot_present {
            let d = (q - robot).norm();
            assert!(
                d >= ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS - SLACK,
                "{context}: pedestrian {} {d} m from the robot",
                p.id
            );
        }
        for o in &gt.pedestrians[i + 1..] {
            let d = (o.position - p.position).norm();
            assert!(
                d >= 2.0 * PEDESTRIAN_RADIUS - SLACK,
                "{context}: pedestrians {} and {} {d} m apart",
                p.id,
                o.id
            );
        }
    }
}

#[test]
fn random_driving_keeps_everything_finite_and_apart() {
    for scenario in common::all_scenarios() {
        let name = scenario.name.clone();
        for (seed, present) in [(1u64, true), (2, false)] {
            let config = SimConfig::tiny().with_robot_present(present);
            let mut sim = Simulator::new(scenario.clone(), config).unwrap();
            let first = sim.reset(seed).unwrap();
            assert_finite_observation(&first);
            assert_no_overlap(&sim, &format!("{name} reset"));
            let mut walked = 0.0f32;
            for (k, a) in common::random_commands(seed + 10, 400)
                .into_iter()
                .enumerate()
            {
                let obs = sim.step(a).unwrap();
                let ctx = format!("{name} seed {seed} present {present} step {k}");
                assert_finite_observation(&obs);
                assert_finite_truth(sim.truth());
                assert_no_overlap(&sim, &ctx);
                assert_eq!(
                    obs.events.collision,
                    !sim.truth().contacts.is_empty(),
                    "{ctx}"
                );
                walked += sim
                    .truth()
                    .pedestrians
                    .iter()
                    .map(|p| p.velocity.norm() * selfi_core::constants::CONTROL_DT)
                    .sum::<f32>();
            }
            if !scenario.pedestrians.is_empty() && name != "crossing_room" {
                // The crowd keeps moving (no global deadlock): on average each
                // scheduled pedestrian walks well over 10 m in 133 s.
                assert!(
                    walked > 10.0 * scenario.pedestrians.len() as f32,
                    "{name}: walked {walked} m"
                );
            }
        }
    }
}

#[test]
fn no_pedestrian_stays_stuck() {
    // Regression: ORCA alone leaves a pedestrian standing in front of a small
    // object lying head-on on its route, or wedged between it and a wall.
    for scenario in common::all_scenarios() {
        let name = scenario.name.clone();
        for present in [true, false] {
            let config = SimConfig::tiny()
                .with_render(false)
                .with_robot_present(present);
            let mut driver = RouteDriver::new(&scenario);
            let mut sim = Simulator::new(scenario.clone(), config).unwrap();
            sim.reset(0).unwrap();
            let mut time: BTreeMap<u32, (u32, u32)> = BTreeMap::new();
            for _ in 0..900 {
                let a = driver.command(sim.truth());
                sim.step(a).unwrap();
                for p in sim.crowd().pedestrians() {
                    let e = time.entry(p.id()).or_default();
                    e.1 += 1;
                    let waiting = matches!(p.yield_state(), YieldState::Waiting { .. });
                    if p.velocity().norm() < 0.1 && !p.route().dwelling() && !waiting {
                        e.0 += 1;
                    }
                }
            }
            for (id, (stopped, total)) in time {
                assert!(
                    total < 30 || (stopped as f32) < 0.3 * total as f32,
                    "{name} present {present}: pedestrian {id} stopped {stopped} of {total} steps"
                );
            }
        }
    }
}

#[test]
fn bumper_fires_and_robot_stops_at_a_wall() {
    let mut sim = Simulator::new(common::crossing_room(), SimConfig::tiny()).unwrap();
    sim.reset(0).unwrap();
    // Facing the east wall (surface at x = 9.925), 1 m away from contact.
    sim.set_robot_pose(pose_from_xyt(8.6, 5.0, 0.0)).unwrap();
    let mut hit = None;
    for k in 0..30 {
        let obs = sim.step(Action::new(0.5, 0.0)).unwrap();
        if obs.events.collision {
            hit = Some((k, obs));
            break;
        }
    }
    let (k, obs) = hit.expect("the robot reaches the wall");
    // 1 m at <= 0.5 m/s with a one-step delay: not before step 3.
    assert!(k >= 3, "hit at step {k}");
    assert!(obs.bumper, "pressed at the end of the step while pushing");
    let gt = sim.truth();
    assert_eq!(gt.contacts, vec![ContactKind::Static]);
    assert_eq!(gt.robot_velocity, Action::STOP);
    let x = gt.robot_pose.translation.x;
    assert!(
        x <= 9.925 - ROBOT_BODY_RADIUS && x > 9.925 - ROBOT_BODY_RADIUS - 0.01,
        "x {x}"
    );
    // Pushing on does not move it; backing off is impossible (v >= 0) but
    // turning in place works and clears the bumper once the command stops.
    let obs = sim.step(Action::new(0.5, 0.0)).unwrap();
    assert!(obs.events.collision);
    assert!((sim.truth().robot_pose.translation.x - x).abs() < 1e-5);
    sim.step(Action::new(0.0, 1.0)).unwrap();
    let obs = sim.step(Action::new(0.0, 1.0)).unwrap();
    assert!(!obs.events.collision && !obs.bumper);
    assert!(sim.truth().robot_velocity.omega > 0.5);
}

#[test]
fn command_delay_lag_and_dead_zone_behave_as_configured() {
    let mut sim = Simulator::new(common::crossing_room(), SimConfig::tiny()).unwrap();
    sim.reset(0).unwrap();
    sim.set_robot_pose(pose_from_xyt(-5.0, 5.0, 0.0)).unwrap();
    // Delay: the first command is applied one step later.
    sim.step(Action::new(0.4, 0.0)).unwrap();
    assert_eq!(sim.truth().applied_command, Action::STOP);
    assert_eq!(sim.truth().robot_velocity, Action::STOP);
    sim.step(Action::new(0.4, 0.0)).unwrap();
    assert_eq!(sim.truth().applied_command, Action::new(0.4, 0.0));
    // Lag: after one control step (1/3 s) at tau = 0.25 s, 1 - e^{-4/3} of the command.
    let v = sim.truth().robot_velocity.v;
    let expected = 0.4 * (1.0 - (-(1.0f32 / 3.0) / 0.25).exp());
    assert!((v - expected).abs() < 1e-4, "v {v}, expected {expected}");
    // Dead zone: tiny commands are applied as zero, and the robot coasts to rest.
    for _ in 0..12 {
        sim.step(Action::new(0.04, 0.09)).unwrap();
    }
    assert_eq!(sim.truth().applied_command, Action::STOP);
    let before = sim.truth().robot_pose;
    sim.step(Action::new(0.04, 0.09)).unwrap();
    let moved = (sim.truth().robot_pose.translation.vector - before.translation.vector).norm();
    assert!(moved < 1e-3, "moved {moved} m under a dead-zone command");
    // Bounds: out-of-range commands are clamped.
    sim.step(Action::new(3.0, -4.0)).unwrap();
    sim.step(Action::STOP).unwrap();
    assert_eq!(sim.truth().applied_command, Action::new(0.5, -1.0));
    // Non-finite commands are refused.
    assert!(sim.step(Action::new(f32::NAN, 0.0)).is_err());
}

#[test]
fn actuation_can_be_made_ideal() {
    let mut config = SimConfig::tiny();
    config.robot.command_delay_steps = 0;
    config.robot.velocity_time_constant = 0.0;
    config.robot.dead_zone_v = 0.0;
    config.robot.dead_zone_omega = 0.0;
    let mut sim = Simulator::new(common::crossing_room(), config).unwrap();
    sim.reset(0).unwrap();
    sim.set_robot_pose(pose_from_xyt(-5.0, 5.0, 0.0)).unwrap();
    sim.step(Action::new(0.03, 0.0)).unwrap();
    assert_eq!(sim.truth().applied_command, Action::new(0.03, 0.0));
    assert!((sim.truth().robot_pose.translation.x - (-5.0 + 0.01)).abs() < 1e-5);
}

#[test]
fn pedestrian_yields_to_a_parked_robot_then_walks_around_it_and_back() {
    // An attentive pedestrian (an inattentive one notices the robot only 1 m
    // from it: `tests/pedestrian_contacts.rs`).
    let mut config = SimConfig::tiny();
    config.crowd.inattentive_share = 0.0;
    let mut sim = Simulator::new(common::crossing_room(), config).unwrap();
    sim.reset(0).unwrap();
    // The robot stays at the origin, on the pedestrian's route y = 0.
    let mut waited = false;
    let mut max_lateral = 0.0f32;
    let mut min_distance = f32::MAX;
    let mut slowest_while_blocked = f32::MAX;
    let mut final_lateral = None;
    for _ in 0..60 {
        sim.step(Action::STOP).unwrap();
        let gt = sim.truth();
        assert!(gt.contacts.is_empty(), "no contact at all");
        let Some(p) = gt.pedestrians.first() else {
            continue;
        };
        let ped = &sim.crowd().pedestrians()[0];
        if let YieldState::Waiting { .. } = ped.yield_state() {
            waited = true;
            slowest_while_blocked = slowest_while_blocked.min(p.velocity.norm());
        }
        min_distance = min_distance.min(gt.nearest_pedestrian.unwrap());
        if p.position.x.abs() < 0.3 {
            max_lateral = max_lateral.max(p.position.y.abs());
        }
        if p.position.x > 4.5 && final_lateral.is_none() {
            final_lateral = Some(p.position.y.abs());
        }
    }
    assert!(waited, "the pedestrian waited for the robot first");
    assert!(
        slowest_while_blocked < 0.5,
        "slowed down to {slowest_while_blocked} m/s"
    );
    // Pedestrians avoid the robot's body with their 0.05 m personal space
    // (`robot_clearance` 0; it was 0.15 m and this bound 0.1 m).
    assert!(
        min_distance >= ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS + 0.04,
        "closest {min_distance} m"
    );
    assert!(
        max_lateral > 0.6,
        "deviated {max_lateral} m beside the robot"
    );
    let back = final_lateral.expect("the pedestrian got past the robot");
    assert!(back < 0.1, "returned to within {back} m of the route");
}

#[test]
fn pedestrian_ignores_an_absent_robot() {
    let config = SimConfig::tiny().with_robot_present(false);
    let mut sim = Simulator::new(common::crossing_room(), config).unwrap();
    sim.reset(0).unwrap();
    let mut max_lateral = 0.0f32;
    let mut min_distance = f32::MAX;
    for _ in 0..40 {
        sim.step(Action::STOP).unwrap();
        let gt = sim.truth();
        assert!(gt.contacts.is_empty());
        if let Some(p) = gt.pedestrians.first() {
            max_lateral = max_lateral.max(p.position.y.abs());
            min_distance = min_distance.min(gt.nearest_pedestrian.unwrap());
        }
    }
    // It walks straight through the (invisible) robot.
    assert!(max_lateral < 1e-3, "lateral {max_lateral}");
    assert!(min_distance < 0.2, "closest {min_distance}");
}

#[test]
fn set_robot_pose_refuses_collisions() {
    let mut sim = Simulator::new(common::crossing_room(), SimConfig::tiny()).unwrap();
    sim.reset(0).unwrap();
    let before = sim.truth().robot_pose;
    let err = sim
        .set_robot_pose(pose_from_xyt(9.8, 0.0, 0.0))
        .unwrap_err();
    assert!(err.to_string().contains("walls[0]"), "{err}");
    assert_eq!(sim.truth().robot_pose, before);
    sim.set_robot_pose(pose_from_xyt(2.0, 2.0, 1.0)).unwrap();
    assert_eq!(sim.truth().robot_pose, pose_from_xyt(2.0, 2.0, 1.0));
    assert_eq!(sim.truth().robot_velocity, Action::STOP);
}
