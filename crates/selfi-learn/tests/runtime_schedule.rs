//! The deterministic schedule of online training, end to end over the
//! in-process link: the learner does exactly the updates the update-to-data
//! ratio prescribes, publishes every `publish_every` updates, and the robot
//! swaps actors between control steps, at the step the schedule says, to
//! the version it says.

mod runtime_support;

use runtime_support::{RolesSetup, replan, run_roles, tiny_policy};
use selfi_learn::online::ActorWeights;
use selfi_learn::runtime::UpdateSchedule;

/// One update per two robot steps after 10 steps, publish every 5, weights
/// usable 2 steps after the tick that published them.
fn schedule() -> UpdateSchedule {
    UpdateSchedule {
        updates: 1,
        per_robot_steps: 2,
        learning_starts: 10,
        publish_every: 5,
        weight_latency_steps: 2,
    }
}

/// First tick at which `updates_due` reaches `k`.
fn first_tick(s: &UpdateSchedule, k: u64) -> u64 {
    (0..).find(|&n| s.updates_due(n) >= k).unwrap()
}

#[test]
fn learner_does_exactly_the_scheduled_updates_and_robot_swaps_on_schedule() {
    let s = schedule();
    let run = run_roles(RolesSetup::new(s, 1, 30.0));
    let n = run.outcome.steps;
    assert_eq!(n, 90, "30 s at 3 Hz");

    // Updates: exactly U(N), each at the first tick that prescribes it.
    assert_eq!(run.updates, s.updates_due(n));
    assert_eq!(run.updates, 40);
    assert_eq!(run.learner.deferred_ticks, 0);
    assert_eq!(run.learner.log.len() as u64, run.updates);
    for (i, row) in run.learner.log.iter().enumerate() {
        assert_eq!(row.update, i as u64 + 1);
        assert_eq!(
            row.tick,
            first_tick(&s, row.update),
            "update {}",
            row.update
        );
    }
    // Publications: every 5 updates, at the tick of that update.
    let published: Vec<(u64, u64)> = (1..=run.updates / 5)
        .map(|k| (first_tick(&s, 5 * k), 5 * k))
        .collect();
    assert_eq!(run.learner.published, published);

    // Swaps: strictly increasing versions, each at the first step the
    // schedule allows it, to the version it prescribes.
    assert!(!run.swaps.is_empty());
    for w in run.swaps.windows(2) {
        assert!(w[0].version < w[1].version && w[0].step < w[1].step);
    }
    for swap in &run.swaps {
        assert_eq!(swap.version, s.version_due(swap.step), "{swap:?}");
        assert!(
            s.version_due(swap.step - 1) < swap.version,
            "{swap:?} is late"
        );
    }
    let last = run.swaps.last().unwrap();
    assert_eq!(last.version, s.version_due(n - 1));
    assert_eq!(run.robot_weights.version, last.version);
    assert!(run.robot_weights.version <= run.final_weights.version);
}

#[test]
fn every_step_is_planned_with_the_version_the_schedule_prescribes() {
    let s = schedule();
    let run = run_roles(RolesSetup::new(s, 2, 25.0));
    let (policy, config) = tiny_policy(11);
    let initial = ActorWeights::from_actor(&policy.actor, &config, "initial", 0).unwrap();
    let weights_of = |v: u64| -> &ActorWeights {
        if v == 0 {
            &initial
        } else {
            run.exports.iter().find(|w| w.version == v).unwrap()
        }
    };
    let mut checked_after_a_swap = 0;
    for t in &run.transitions {
        let v = s.version_due(t.step);
        let plan = replan(weights_of(v), t);
        // plan[0] carries the exploration noise; the rest is the actor's.
        assert_eq!(&plan[1..], &t.plan[1..], "step {} (version {v})", t.step);
        if v > 0 {
            let older = replan(weights_of(v - s.publish_every), t);
            assert_ne!(
                &older[1..],
                &t.plan[1..],
                "step {}: versions are distinguishable",
                t.step
            );
            checked_after_a_swap += 1;
        }
    }
    assert!(checked_after_a_swap > 10, "{checked_after_a_swap}");
}

#[test]
fn without_enough_data_updates_wait_and_the_robot_keeps_its_actor() {
    let s = schedule();
    let mut setup = RolesSetup::new(s, 1, 9.0);
    // 500 online rows per batch: never available in 27 steps.
    setup.batch = (500, 0);
    let run = run_roles(setup);
    assert_eq!(run.updates, 0);
    assert!(run.learner.deferred_ticks > 0);
    assert!(run.swaps.is_empty());
    assert_eq!(run.robot_weights.version, 0);
    assert_eq!(run.transitions.len() as u64, run.outcome.steps - 1);
}
