//! Validation on receipt (SPEC S12): bad messages are counted, logged and
//! dropped by the receiving end, never reach the replay buffer or the
//! robot's actor, and never stop either role.

mod runtime_support;

use std::cell::RefCell;
use std::time::Duration;

use runtime_support::{env1_map, reset_sim, tiny_policy};
use selfi_core::ActionBounds;
use selfi_core::Robot;
use selfi_core::constants::{HORIZON, TRACK_LENGTH};
use selfi_eval::{EpisodeConfig, run_episode_with_log};
use selfi_learn::cpu_device;
use selfi_learn::objective::ObjectiveSample;
use selfi_learn::online::{ActorWeights, ReplayBuffer, Transition, TransitionSource};
use selfi_learn::runtime::{
    LearnerConfig, LearnerLink, LearnerMessage, LearnerRole, LearnerStatus, MessageLimits,
    RobotConfig, RobotController, RobotLink, RobotMessage, RobotObserver, RobotRole, RobotStatus,
    SCHEMA_VERSION, TransitionMessage, UpdateSchedule, VersionSwap, WeightSync, WeightsMessage,
    in_process_link,
};
use selfi_nav::{NavigationStack, NavigationStackConfig};

const F: usize = 32;

fn good(step: u64) -> Transition {
    Transition {
        robot_id: 0,
        episode: 0,
        step,
        features: vec![0.5; F],
        next_features: vec![0.25; F],
        prev_action: [0.2, 0.1],
        plan: [[0.3, -0.2]; HORIZON],
        reward: 0.1,
        terminated: false,
        truncated: false,
        intervention: false,
        objective: ObjectiveSample {
            goal_pose: [1.0, 0.0, 0.0],
            point_cloud: vec![[1.0, 1.0]],
            pedestrians: vec![[[2.0, 0.0]; TRACK_LENGTH]],
            robot_past: [[0.0; 3]; TRACK_LENGTH],
            prev_action: [0.2, 0.1],
        },
        source: TransitionSource::Online,
    }
}

fn status(steps: u64, finished: bool) -> RobotMessage {
    RobotMessage::Status(RobotStatus {
        schema_version: SCHEMA_VERSION,
        robot_id: 0,
        steps,
        actor_version: 0,
        laps: 0,
        interventions: 0,
        robot_time: 0.0,
        finished,
    })
}

/// Eight bad transitions, each broken in one way, with the kind it is dropped as.
fn bad_transitions() -> Vec<(RobotMessage, &'static str)> {
    let wrap = |t: Transition| RobotMessage::Transition(Box::new(TransitionMessage::new(t)));
    let mut out = Vec::new();
    let mut m = TransitionMessage::new(good(1));
    m.schema_version = SCHEMA_VERSION + 1;
    out.push((RobotMessage::Transition(Box::new(m)), "schema_version"));
    let mut t = good(2);
    t.features.pop();
    out.push((wrap(t), "length"));
    let mut t = good(3);
    t.next_features[7] = f32::NAN;
    out.push((wrap(t), "non_finite"));
    let mut t = good(4);
    t.plan[5] = [0.9, 0.0];
    out.push((wrap(t), "out_of_bounds"));
    let mut t = good(5);
    t.prev_action = [0.1, -3.0];
    out.push((wrap(t), "out_of_bounds"));
    let mut t = good(6);
    t.reward = 1e6;
    out.push((wrap(t), "reward"));
    let mut t = good(7);
    t.objective.point_cloud = vec![[0.0, 1.0]; 5000];
    out.push((wrap(t), "too_large"));
    let mut t = good(8);
    t.objective.pedestrians[0][3] = [f32::INFINITY, 0.0];
    out.push((wrap(t), "non_finite"));
    out
}

fn limits() -> MessageLimits {
    MessageLimits::new(F, ActionBounds::default())
}

#[test]
fn bad_transitions_are_dropped_counted_and_never_reach_the_buffer() {
    let (policy, config) = tiny_policy(1);
    let (mut robot, learner_link) = in_process_link(limits());
    let exports = Default::default();
    let method = runtime_support::MockMethod::new(&policy, &config, exports);
    let mut learner = LearnerRole::new(
        learner_link,
        Box::new(method),
        ReplayBuffer::new(std::num::NonZeroUsize::new(100).unwrap(), Vec::new()),
        UpdateSchedule {
            updates: 0,
            ..UpdateSchedule::default()
        },
        LearnerConfig {
            online_batch: 1,
            offline_batch: 0,
            seed: 0,
            robot_timeout_s: 10.0,
            max_nonfinite_updates: 10,
        },
    )
    .unwrap();
    let bad = bad_transitions();
    robot
        .send_raw(RobotMessage::Transition(Box::new(TransitionMessage::new(
            good(0),
        ))))
        .unwrap();
    for (m, _) in &bad {
        robot.send_raw(m.clone()).unwrap();
    }
    // A bad status is dropped too; the good ones still drive the learner.
    let mut bad_status = status(1, false);
    if let RobotMessage::Status(s) = &mut bad_status {
        s.robot_time = f32::NAN;
    }
    robot.send_raw(bad_status).unwrap();
    robot
        .send_raw(RobotMessage::Transition(Box::new(TransitionMessage::new(
            good(9),
        ))))
        .unwrap();
    robot.send_raw(status(10, true)).unwrap();
    let mut ticks = Vec::new();
    learner
        .run(&mut |_, s| {
            ticks.push(s.steps);
            Ok(())
        })
        .unwrap();
    assert_eq!(ticks, [10]);
    let steps: Vec<u64> = learner.buffer().online().map(|t| t.step).collect();
    assert_eq!(steps, [0, 9]);
    let stats = learner.link().stats();
    assert_eq!(stats.dropped, bad.len() as u64 + 1);
    assert_eq!(stats.received, 3);
    for kind in [
        "schema_version",
        "length",
        "non_finite",
        "out_of_bounds",
        "reward",
        "too_large",
    ] {
        let expected =
            bad.iter().filter(|(_, k)| *k == kind).count() as u64 + u64::from(kind == "non_finite");
        assert_eq!(
            stats.dropped_by_kind.get(kind).copied(),
            Some(expected),
            "{kind}"
        );
    }
    // The learner answered the good status.
    match robot.recv_timeout(Duration::from_secs(5)).unwrap() {
        Some(LearnerMessage::Status(s)) => assert_eq!(s.processed_steps, 10),
        other => panic!("{other:?}"),
    }
}

#[test]
fn weights_of_another_schema_or_stale_are_dropped_on_receipt() {
    let (policy, config) = tiny_policy(1);
    let (robot, mut learner) = in_process_link(limits());
    let mut robot = robot.with_initial_version(0);
    let w = |v: u64| ActorWeights::from_actor(&policy.actor, &config, "t", v).unwrap();
    let mut wrong = WeightsMessage::new(w(5), 0);
    wrong.schema_version = 0;
    learner.publish_raw(LearnerMessage::Weights(wrong)).unwrap();
    learner
        .publish_weights(WeightsMessage::new(w(0), 0))
        .unwrap();
    learner
        .publish_weights(WeightsMessage::new(w(10), 1))
        .unwrap();
    learner
        .publish_weights(WeightsMessage::new(w(10), 2))
        .unwrap();
    learner
        .publish_weights(WeightsMessage::new(w(7), 3))
        .unwrap();
    let mut s = LearnerStatus::new(3, 10, 10);
    s.schema_version = 9;
    learner.publish_raw(LearnerMessage::Status(s)).unwrap();
    learner
        .publish_status(LearnerStatus::new(3, 10, 10))
        .unwrap();
    let got = robot.poll().unwrap();
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(matches!(&got[0], LearnerMessage::Weights(m) if m.weights.version == 10));
    assert!(matches!(&got[1], LearnerMessage::Status(s) if s.processed_steps == 3));
    let stats = robot.stats();
    assert_eq!(stats.dropped, 5);
    assert_eq!(stats.dropped_by_kind["stale_weights"], 3);
    assert_eq!(stats.dropped_by_kind["schema_version"], 2);
    // The learner's end is gone: the robot learns it once its queue is empty.
    drop(learner);
    assert!(robot.poll().is_err());
}

#[test]
fn unloadable_weights_are_dropped_and_the_robot_drives_on_with_its_actor() {
    let (policy, config) = tiny_policy(1);
    let (other, _) = tiny_policy(2);
    let schedule = UpdateSchedule {
        updates: 0,
        weight_latency_steps: 2,
        ..UpdateSchedule::default()
    };
    let (robot_link, mut learner) = in_process_link(MessageLimits::for_policy(&config));
    let robot = RobotRole::new(
        policy,
        config.clone(),
        RobotConfig::default(),
        WeightSync::Scheduled(schedule),
        0,
        robot_link.with_initial_version(0),
        &cpu_device(),
    )
    .unwrap();
    let good = ActorWeights::from_actor(&other.actor, &config, "t", 10).unwrap();
    let mut corrupt = ActorWeights::from_actor(&other.actor, &config, "t", 5).unwrap();
    let good_bytes = good.bytes.clone();
    let n = corrupt.bytes.len();
    corrupt.bytes[n - 9] ^= 0xff;
    // A scripted learner: corrupt weights at tick 3, good ones at tick 6.
    let scripted = std::thread::spawn(move || {
        loop {
            match learner.recv_timeout(Duration::from_secs(30)).unwrap() {
                Some(RobotMessage::Status(s)) => {
                    if s.steps == 3 {
                        learner
                            .publish_weights(WeightsMessage::new(corrupt.clone(), 3))
                            .unwrap();
                    }
                    if s.steps == 6 {
                        learner
                            .publish_weights(WeightsMessage::new(good.clone(), 6))
                            .unwrap();
                    }
                    learner
                        .publish_status(LearnerStatus::new(s.steps, 0, 0))
                        .unwrap();
                    if s.finished {
                        return;
                    }
                }
                Some(RobotMessage::Transition(_)) => {}
                None => panic!("robot silent"),
            }
        }
    });
    let mut sim = reset_sim(4);
    let first = sim.reset(4).unwrap();
    let mut nav = NavigationStack::new(env1_map(), NavigationStackConfig::default()).unwrap();
    nav.reset();
    let role = RefCell::new(robot);
    {
        let mut c = RobotController::new(&role, "t");
        let mut o = RobotObserver::new(&role);
        let episode = EpisodeConfig {
            max_time: 5.0,
            ..EpisodeConfig::default()
        };
        run_episode_with_log(
            &mut sim,
            first,
            &mut nav,
            &mut c,
            &episode,
            None,
            &mut o,
            &mut |_| {},
        )
        .unwrap();
    }
    let mut role = role.into_inner();
    role.finish().unwrap();
    scripted.join().unwrap();
    assert_eq!(role.stats().weights_rejected, 1);
    assert_eq!(
        role.swaps(),
        [VersionSwap {
            step: 8,
            version: 10
        }]
    );
    // The robot drives with exactly the blob it was sent.
    let held = role.current_weights();
    assert_eq!(held.version, 10);
    assert!(
        held.bytes == good_bytes,
        "the robot holds other bytes than version 10's"
    );
}
