//! Same seed, same run: the transitions the robot streams and the weights
//! the learner trains are bit-for-bit equal, however the two threads were
//! scheduled; another seed gives another run.

mod runtime_support;

use runtime_support::{RolesSetup, run_roles, weight_values};
use selfi_learn::runtime::UpdateSchedule;

fn schedule() -> UpdateSchedule {
    UpdateSchedule {
        updates: 2,
        per_robot_steps: 3,
        learning_starts: 6,
        publish_every: 3,
        weight_latency_steps: 1,
    }
}

#[test]
fn same_seed_gives_identical_transitions_and_weights() {
    let a = run_roles(RolesSetup::new(schedule(), 7, 20.0));
    let b = run_roles(RolesSetup::new(schedule(), 7, 20.0));
    assert_eq!(a.outcome, b.outcome);
    assert!(
        a.transitions.len() >= 25,
        "{} transitions, {:?}, {:?}",
        a.transitions.len(),
        a.outcome,
        a.robot
    );
    assert_eq!(a.transitions, b.transitions);
    assert_eq!(a.updates, b.updates);
    assert!(a.updates > 20);
    assert_eq!(a.learner.log, b.learner.log);
    let values =
        |r: &runtime_support::RolesRun| -> Vec<_> { r.exports.iter().map(weight_values).collect() };
    assert!(values(&a) == values(&b), "the published weights differ");
    assert!(weight_values(&a.final_weights) == weight_values(&b.final_weights));
    assert_eq!(a.swaps, b.swaps);
    // Features are computed once per frame: the next state's feature is the
    // feature of the next streamed step.
    for w in a.transitions.windows(2) {
        if w[1].step == w[0].step + 1 {
            assert_eq!(w[0].next_features, w[1].features);
        }
    }
    // Exploration noise is on the executed (first) action only, clamped.
    assert!(
        a.transitions
            .iter()
            .all(|t| (0.0..=0.5).contains(&t.plan[0][0]))
    );

    let c = run_roles(RolesSetup::new(schedule(), 8, 20.0));
    assert_ne!(a.transitions, c.transitions);
    assert!(weight_values(&a.final_weights) != weight_values(&c.final_weights));
}
