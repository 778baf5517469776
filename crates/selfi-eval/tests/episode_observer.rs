//! What an `EpisodeObserver` is given: the ground truth before and after
//! each step, and (on request) the reconstruction depth scan at the state
//! the controller saw, without changing the episode.

use selfi_core::{GroundTruth, Robot};
use selfi_eval::episode::{EpisodeObserver, StepContext};
use selfi_eval::map_recording::record_map;
use selfi_eval::{EpisodeConfig, EpisodeOutcome, run_episode_with_log};
use selfi_nav::{
    MapRecorderConfig, NavigationStack, NavigationStackConfig, SamplingPlanner,
    SamplingPlannerConfig,
};
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;

/// Records what it is given.
#[derive(Default)]
struct Recorder {
    want: bool,
    steps: Vec<(u64, GroundTruth, GroundTruth, Option<usize>, bool)>,
}

impl EpisodeObserver for Recorder {
    fn on_step(&mut self, s: &StepContext<'_>) {
        self.steps.push((
            s.step,
            s.ground_truth_before.clone(),
            s.ground_truth.clone(),
            s.reconstruction.map(|d| d.ranges.len()),
            s.flags.intervention.is_some(),
        ));
    }

    fn wants_reconstruction(&self) -> bool {
        self.want
    }
}

fn run(want: bool) -> (EpisodeOutcome, Recorder) {
    let scenario = Scenario::resolve("env1").unwrap();
    let sim_config = SimConfig::tiny();
    let config = EpisodeConfig {
        laps: 1,
        max_time: 40.0,
        ..EpisodeConfig::default()
    };
    let map = record_map(
        &scenario,
        &sim_config,
        2,
        &config.teleop,
        MapRecorderConfig::default(),
    )
    .unwrap();
    let mut sim = Simulator::new(scenario, sim_config).unwrap();
    let first = sim.reset(2).unwrap();
    let mut nav = NavigationStack::new(map, NavigationStackConfig::default()).unwrap();
    nav.reset();
    let mut planner = SamplingPlanner::new(SamplingPlannerConfig::default()).unwrap();
    let mut rec = Recorder {
        want,
        ..Recorder::default()
    };
    let outcome = run_episode_with_log(
        &mut sim,
        first,
        &mut nav,
        &mut planner,
        &config,
        None,
        &mut rec,
        &mut |_| {},
    )
    .unwrap();
    (outcome, rec)
}

#[test]
fn reconstruction_on_request_changes_nothing_else() {
    let (plain, without) = run(false);
    let (with_scan, with) = run(true);
    assert_eq!(plain, with_scan);
    assert_eq!(without.steps.len(), 120);
    assert!(without.steps.iter().all(|s| s.3.is_none()));
    // One range per reconstruction ray (256, denser than the live 2 H = 32
    // at the tiny preset), every step.
    assert!(with.steps.iter().all(|s| s.3 == Some(256)));
    for (a, b) in without.steps.iter().zip(&with.steps) {
        assert_eq!((a.0, &a.1, &a.2), (b.0, &b.1, &b.2), "step {}", a.0);
    }
    // The state before step t is the state after step t - 1 (no carry in
    // this short run), except after a trigger: the takeover's emergency stop
    // puts the robot at rest (eased out of a touching contact by <= 1 cm).
    for w in with.steps.windows(2) {
        if w[0].4 {
            let moved = (w[1].1.robot_pose.translation.vector
                - w[0].2.robot_pose.translation.vector)
                .norm();
            assert!(moved <= 0.0101, "step {}: moved {moved} m", w[1].0);
            assert_eq!(w[1].1.applied_command, selfi_core::Action::STOP);
            continue;
        }
        assert_eq!(w[1].1, w[0].2, "step {}", w[1].0);
    }
    assert_eq!(with.steps[0].1.time, 0.0);
}
