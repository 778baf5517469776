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

/// Per step: every pedestrian's id, position and velocity bits and attention.
fn crowd_bits(scenario: &Scenario, config: SimConfig, seed: u64, steps: usize) -> Vec<Vec<u64>> {
    let mut sim = Simulator::new(scenario.clone(), config).unwrap();
    sim.reset(seed).unwrap();
    let mut driver = selfi_sim::sim_bench::RouteDriver::new(scenario);
    (0..steps)
        .map(|_| {
            let a = driver.command(sim.truth());
            sim.step(a).unwrap();
            sim.crowd()
                .pedestrians()
                .iter()
                .flat_map(|p| {
                    let (q, v) = (p.position(), p.velocity());
                    [
                        u64::from(p.id()),
                        u64::from(q.x.to_bits()),
                        u64::from(q.y.to_bits()),
                        u64::from(v.x.to_bits()),
                        u64::from(v.y.to_bits()),
                        u64::from(p.inattentive()) + 2 * u64::from(p.attends_to_robot()),
                    ]
                })
                .collect()
        })
        .collect()
}

/// Ids of the inattentive pedestrians seen during `steps` steps.
fn inattentive_ids(scenario: &Scenario, config: SimConfig, seed: u64, steps: usize) -> Vec<u32> {
    let mut sim = Simulator::new(scenario.clone(), config).unwrap();
    sim.reset(seed).unwrap();
    let mut ids = std::collections::BTreeSet::new();
    for _ in 0..steps {
        sim.step(Action::STOP).unwrap();
        ids.extend(
            sim.crowd()
                .pedestrians()
                .iter()
                .filter(|p| p.inattentive())
                .map(|p| p.id()),
        );
    }
    ids.into_iter().collect()
}

#[test]
fn same_seed_gives_the_same_crowd_bit_for_bit_with_inattentive_pedestrians() {
    let scenario = common::crowded_hall();
    let mut config = SimConfig::tiny().with_render(false);
    config.crowd.inattentive_share = 0.5;
    let a = crowd_bits(&scenario, config.clone(), 11, 240);
    let b = crowd_bits(&scenario, config, 11, 240);
    assert_eq!(first_difference_bits(&a, &b), None);
    assert!(
        a.last().is_some_and(|s| !s.is_empty()),
        "pedestrians in the scene"
    );
}

fn first_difference_bits(a: &[Vec<u64>], b: &[Vec<u64>]) -> Option<usize> {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).position(|(x, y)| x != y)
}

#[test]
fn different_seeds_draw_different_inattentive_pedestrians() {
    let scenario = common::crowded_hall();
    let config = SimConfig::tiny().with_render(false);
    let sets: Vec<Vec<u32>> = (0..3)
        .map(|seed| inattentive_ids(&scenario, config.clone(), seed, 150))
        .collect();
    for s in &sets {
        assert!(
            !s.is_empty(),
            "a default share of 0.3 draws somebody: {sets:?}"
        );
    }
    assert_ne!(sets[0], sets[1], "{sets:?}");
    assert_ne!(sets[1], sets[2], "{sets:?}");
    // The same seed draws the same set.
    assert_eq!(sets[0], inattentive_ids(&scenario, config, 0, 150));
}

#[test]
fn the_inattentive_share_does_not_shift_the_other_crowd_draws() {
    // Without the robot attention plays no part: the crowd must be the same
    // whatever the share (speeds and colours come from their own stream).
    let scenario = common::crowded_hall();
    let absent = SimConfig::tiny()
        .with_render(false)
        .with_robot_present(false);
    let mut all = absent.clone();
    all.crowd.inattentive_share = 1.0;
    let mut none = absent;
    none.crowd.inattentive_share = 0.0;
    let strip = |v: Vec<Vec<u64>>| -> Vec<Vec<u64>> {
        // Drop the attention word, keep id, position and velocity.
        v.into_iter()
            .map(|s| {
                s.chunks(6)
                    .flat_map(|c| c[..5].to_vec())
                    .collect::<Vec<u64>>()
            })
            .collect()
    };
    let a = strip(crowd_bits(&scenario, all, 4, 150));
    let b = strip(crowd_bits(&scenario, none, 4, 150));
    assert_eq!(first_difference_bits(&a, &b), None);
}
