//! Transitions at interventions (SPEC S2.7): the step at which an
//! intervention fires is streamed truncated (bootstrap still applies) and
//! flagged; teleoperated steps are not streamed; a new episode starts after
//! each intervention.

mod runtime_support;

use runtime_support::{RolesSetup, run_roles, slow_policy};
use selfi_learn::runtime::UpdateSchedule;

#[test]
fn intervention_steps_are_truncated_and_flagged_never_terminated() {
    let mut setup = RolesSetup::new(
        UpdateSchedule {
            updates: 0,
            ..UpdateSchedule::default()
        },
        3,
        40.0,
    );
    // A robot that crawls (2 cm/s) gets stuck: the stuck trigger fires.
    setup.policy = slow_policy(5, 0.02);
    setup.robot.exploration_std_v = 0.0;
    let run = run_roles(setup);
    assert!(!run.outcome.interventions.is_empty(), "{:?}", run.outcome);
    assert!(run.robot.teleoperated_not_streamed > 0);
    // Nothing the robot sent was refused (the first step after a hand-back
    // has the teleoperator's command as its previous action).
    assert_eq!(run.links.1.dropped, 0);
    assert_eq!(run.robot.transitions_sent, run.transitions.len() as u64);
    assert!(run.transitions.iter().all(|t| !t.terminated));
    let triggers: Vec<u64> = run.outcome.interventions.iter().map(|(s, _)| *s).collect();
    for t in &run.transitions {
        let at_trigger = triggers.contains(&t.step);
        assert_eq!(t.truncated, at_trigger, "step {}", t.step);
        assert_eq!(t.intervention, at_trigger, "step {}", t.step);
        assert_eq!(t.next_features.len(), t.features.len());
    }
    for &step in &triggers {
        let t = run.transitions.iter().find(|t| t.step == step).unwrap();
        // Teleoperated steps follow: the next streamed step is later, in a
        // new episode.
        if let Some(next) = run.transitions.iter().find(|u| u.step > step) {
            assert!(next.step > step + 1);
            assert_eq!(next.episode, t.episode + 1);
        }
    }
    // Streamed + not streamed + the last step (no next state) = all steps.
    assert_eq!(
        run.transitions.len() as u64
            + run.robot.teleoperated_not_streamed
            + run.robot.without_next_state,
        run.outcome.steps
    );
}
