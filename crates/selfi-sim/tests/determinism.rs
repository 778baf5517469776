//! Determinism contract of the simulator: same scenario + config + seed +
//! commands => bitwise-identical ground truth and observations; the
//! counterfactual crowd (robot absent) does not depend on the robot at all.

mod common;

use selfi_core::{Action, GroundTruth, Observation, Robot};
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;

/// Bitwise fingerprint: `Debug` prints every `f32` in its shortest exact
/// round-trip form (and distinguishes `-0.0`), so equal strings mean equal bits.
fn fingerprint(obs: &Observation, gt: &GroundTruth) -> String {
    format!("{obs:?}\n{gt:?}")
}

fn run(scenario: &Scenario, config: SimConfig, seed: u64, commands: &[Action]) -> Vec<String> {
    let mut sim = Simulator::new(scenario.clone(), config).unwrap();
    let first = sim.reset(seed).unwrap();
    let mut out = vec![fingerprint(&first, sim.truth())];
    for &a in commands {
        let obs = sim.step(a).unwrap();
        out.push(fingerprint(&obs, sim.truth()));
    }
    out
}

fn pedestrian_tracks(
    scenario: &Scenario,
    config: SimConfig,
    seed: u64,
    commands: &[Action],
) -> Vec<String> {
    let mut sim = Simulator::new(scenario.clone(), config).unwrap();
    sim.reset(seed).unwrap();
    commands
        .iter()
        .map(|&a| {
            sim.step(a).unwrap();
            format!("{:?}", sim.truth().pedestrians)
        })
        .collect()
}

fn first_difference(a: &[String], b: &[String]) -> Option<usize> {
    a.iter().zip(b).position(|(x, y)| x != y)
}

#[test]
fn same_seed_gives_bitwise_identical_runs() {
    let commands = common::random_commands(7, 300);
    for scenario in [common::crowded_hall(), Scenario::builtin("env1").unwrap()] {
        let a = run(&scenario, SimConfig::tiny(), 42, &commands);
        let b = run(&scenario, SimConfig::tiny(), 42, &commands);
        assert_eq!(a.len(), 301);
        assert_eq!(first_difference(&a, &b), None, "{}", scenario.name);
    }
}

#[test]
fn reset_replays_the_same_episode() {
    let scenario = common::crowded_hall();
    let commands = common::random_commands(8, 120);
    let mut sim = Simulator::new(scenario, SimConfig::tiny()).unwrap();
    let mut episodes = Vec::new();
    for seed in [5, 6, 5] {
        let first = sim.reset(seed).unwrap();
        let mut out = vec![fingerprint(&first, sim.truth())];
        for &a in &commands {
            let obs = sim.step(a).unwrap();
            out.push(fingerprint(&obs, sim.truth()));
        }
        episodes.push(out);
    }
    assert_eq!(first_difference(&episodes[0], &episodes[2]), None);
    assert!(first_difference(&episodes[0], &episodes[1]).is_some());
}

#[test]
fn different_seeds_differ() {
    let commands = common::random_commands(7, 60);
    let scenario = common::crowded_hall();
    let a = run(&scenario, SimConfig::tiny(), 1, &commands);
    let b = run(&scenario, SimConfig::tiny(), 2, &commands);
    // The very first observation already differs (sensor noise, crowd draws).
    assert_eq!(first_difference(&a, &b), Some(0));
    let ta = pedestrian_tracks(&scenario, SimConfig::tiny(), 1, &commands);
    let tb = pedestrian_tracks(&scenario, SimConfig::tiny(), 2, &commands);
    assert_ne!(ta, tb, "crowd speeds are drawn from the seed");
}

#[test]
fn counterfactual_crowd_does_not_depend_on_the_robot() {
    let scenario = common::crowded_hall();
    let drive_a = common::random_commands(11, 300);
    let drive_b: Vec<Action> = common::random_commands(12, 300);
    assert_ne!(drive_a, drive_b);
    let absent = SimConfig::tiny().with_robot_present(false);
    let a = pedestrian_tracks(&scenario, absent.clone(), 9, &drive_a);
    let b = pedestrian_tracks(&scenario, absent.clone(), 9, &drive_b);
    let parked = pedestrian_tracks(&scenario, absent, 9, &[Action::STOP; 300]);
    assert_eq!(first_difference(&a, &b), None);
    assert_eq!(first_difference(&a, &parked), None);
    // With the robot present, the crowd reacts to it: the tracks differ.
    let present = SimConfig::tiny();
    let c = pedestrian_tracks(&scenario, present.clone(), 9, &drive_a);
    let d = pedestrian_tracks(&scenario, present, 9, &drive_b);
    assert!(first_difference(&c, &d).is_some());
    assert!(first_difference(&a, &c).is_some());
}

#[test]
fn skipping_rendering_changes_only_the_frame() {
    let scenario = common::crowded_hall();
    let commands = common::random_commands(3, 100);
    let mut with = Simulator::new(scenario.clone(), SimConfig::tiny()).unwrap();
    let mut without = Simulator::new(scenario, SimConfig::tiny().with_render(false)).unwrap();
    let mut a = with.reset(4).unwrap();
    let mut b = without.reset(4).unwrap();
    for &cmd in &commands {
        assert_ne!(a.frame, b.frame);
        assert!(b.frame.data.iter().all(|&v| v == 0));
        b.frame = a.frame.clone();
        assert_eq!(
            fingerprint(&a, with.truth()),
            fingerprint(&b, without.truth())
        );
        a = with.step(cmd).unwrap();
        b = without.step(cmd).unwrap();
    }
}

#[test]
fn side_channels_do_not_perturb_the_episode() {
    // Rendering at other poses and reconstruction scans use no shared
    // randomness: interleaving them leaves the episode bitwise the same.
    let scenario = common::crowded_hall();
    let commands = common::random_commands(5, 80);
    let plain = run(&scenario, SimConfig::tiny(), 3, &commands);
    let mut sim = Simulator::new(scenario, SimConfig::tiny()).unwrap();
    let first = sim.reset(3).unwrap();
    let mut probed = vec![fingerprint(&first, sim.truth())];
    for &a in &commands {
        let pose = sim.truth().robot_pose;
        let _ = sim.render_at(&pose).unwrap();
        let _ = sim.reconstruction_depth();
        let obs = sim.step(a).unwrap();
        probed.push(fingerprint(&obs, sim.truth()));
    }
    assert_eq!(first_difference(&plain, &probed), None);
}

#[test]
fn render_at_the_current_pose_matches_the_observation() {
    let mut sim = Simulator::new(common::crowded_hall(), SimConfig::tiny()).unwrap();
    sim.reset(1).unwrap();
    let obs = sim.step(Action::new(0.3, 0.2)).unwrap();
    let pose = sim.truth().robot_pose;
    assert_eq!(sim.render_at(&pose).unwrap(), obs.frame);
}

#[test]
fn odometry_reboots_start_new_sessions() {
    let config = SimConfig::tiny().with_vo_reboot_period(Some(10.0));
    let mut sim = Simulator::new(common::crowded_hall(), config).unwrap();
    let first = sim.reset(1).unwrap();
    assert_eq!(first.odometry.session, 0);
    let mut last = first.odometry.session;
    for k in 1..=95 {
        let obs = sim.step(Action::new(0.2, 0.1)).unwrap();
        let expected = (k as f32 / 3.0 / 10.0 + 1e-4).floor() as u32;
        assert!(obs.odometry.session >= last);
        last = obs.odometry.session;
        if k % 30 == 15 {
            assert_eq!(obs.odometry.session, expected, "step {k}");
        }
    }
    assert_eq!(last, 3);
}
