//! The scripted teleoperator never touches anything (SPEC S2.7): over env1,
//! env2 and env3 and five seeds each, a controller that drives into trouble
//! (full speed, weaving) hands over again and again, and no teleoperated step
//! has a contact, under both intervention rules. The teleoperator plans around the small objects as placed
//! in each episode (per-seed jitter, the unseen set).

use selfi_core::{Action, ContactKind};
use selfi_eval::episode::{EpisodeObserver, StepContext};
use selfi_eval::intervention::{InterventionConfig, InterventionRule};
use selfi_eval::map_recording::record_map;
use selfi_eval::{EpisodeConfig, run_episode_with_log};
use selfi_nav::{
    ControlInput, Controller, MapRecorderConfig, NavigationStack, NavigationStackConfig,
};
use selfi_sim::scenario::{ObstacleSet, Scenario};
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;

/// Full speed, turning left and right for 4 s each: leaves the route and
/// runs into things.
struct Weaver {
    steps: u32,
}

impl Controller for Weaver {
    fn name(&self) -> &str {
        "weaver"
    }

    fn reset(&mut self) {
        self.steps = 0;
    }

    fn act(&mut self, _input: &ControlInput) -> Action {
        self.steps += 1;
        let omega = if (self.steps / 12).is_multiple_of(2) {
            0.6
        } else {
            -0.6
        };
        Action::new(0.5, omega)
    }
}

#[derive(Default)]
struct Count {
    teleoperated: usize,
    steps: usize,
    static_contacts: Vec<u64>,
    pedestrian_contacts: Vec<u64>,
    autonomous_static_contacts: usize,
}

impl EpisodeObserver for Count {
    fn on_step(&mut self, s: &StepContext<'_>) {
        self.steps += 1;
        let c = &s.ground_truth.contacts;
        if s.flags.teleoperated {
            self.teleoperated += 1;
            if c.contains(&ContactKind::Static) {
                self.static_contacts.push(s.step);
            }
            if c.contains(&ContactKind::Pedestrian) {
                self.pedestrian_contacts.push(s.step);
            }
        } else if c.contains(&ContactKind::Static) {
            self.autonomous_static_contacts += 1;
        }
    }
}

#[test]
fn teleoperator_never_makes_contact() {
    let sim_config = SimConfig {
        obstacle_set: ObstacleSet::Unseen,
        render: false,
        ..SimConfig::tiny()
    };
    let paper = EpisodeConfig {
        laps: 1,
        max_time: 90.0,
        ..EpisodeConfig::default()
    };
    let every_contact = EpisodeConfig {
        intervention: InterventionConfig {
            rule: InterventionRule::EveryContact,
            ..InterventionConfig::default()
        },
        ..paper
    };
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for env in ["env1", "env2", "env3"] {
        let scenario = Scenario::resolve(env).unwrap();
        // One topological map per building: the controller ignores it.
        let map = record_map(
            &scenario,
            &sim_config,
            0,
            &paper.teleop,
            MapRecorderConfig::default(),
        )
        .unwrap();
        for (seed, config) in (0..5u64).flat_map(|s| [(s, &paper), (s, &every_contact)]) {
            // Even seeds: the training set (jittered per seed in the shipped
            // scenarios); odd seeds: the unseen evaluation set.
            let sim_config = SimConfig {
                obstacle_set: if seed.is_multiple_of(2) {
                    ObstacleSet::Train
                } else {
                    ObstacleSet::Unseen
                },
                ..sim_config.clone()
            };
            let mut sim = Simulator::new(scenario.clone(), sim_config).unwrap();
            let first = selfi_core::Robot::reset(&mut sim, seed).unwrap();
            let mut nav =
                NavigationStack::new(map.clone(), NavigationStackConfig::default()).unwrap();
            nav.reset();
            let mut count = Count::default();
            let outcome = run_episode_with_log(
                &mut sim,
                first,
                &mut nav,
                &mut Weaver { steps: 0 },
                config,
                None,
                &mut count,
                &mut |_| {},
            )
            .unwrap();
            let rule = format!("{:?}", config.intervention.rule);
            report.push(format!(
                "{env} seed {seed} {rule}: {} interventions, {} carried, {}/{} steps teleoperated, \
                 {} autonomous static contacts",
                outcome.interventions.len(),
                outcome.carried,
                count.teleoperated,
                count.steps,
                count.autonomous_static_contacts
            ));
            if outcome.interventions.len() < 3 || count.teleoperated * 4 < count.steps {
                failures.push(format!("{env} seed {seed} {rule}: not teleop-heavy"));
            }
            if !count.static_contacts.is_empty() || !count.pedestrian_contacts.is_empty() {
                failures.push(format!(
                    "{env} seed {seed} {rule}: teleoperated contacts, static at steps {:?}, pedestrian at {:?}",
                    count.static_contacts, count.pedestrian_contacts
                ));
            }
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
