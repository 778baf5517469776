//! The Zenoh link on loopback: one robot's messages reach the learner in
//! the order it sent them and the learner's reach the robot; a stranger's
//! garbage, oversized buffers and messages under another robot's id are
//! counted and dropped, never handed out; the learner does not count its
//! own status as a drop; each side sees the other leave.

mod common;

use std::net::TcpListener;
use std::time::{Duration, Instant};

use common::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use selfi_learn::runtime::{LearnerLink, LearnerMessage, LinkError, RobotLink, RobotMessage};
use selfi_transport::{
    Endpoint, Envelope, ZenohLearnerLink, ZenohOptions, ZenohRobotLink, encode_robot_message, keys,
};
use zenoh::Wait;

const PATIENCE: Duration = Duration::from_secs(20);

/// A loopback endpoint on a port that was free a moment ago.
fn free_endpoint() -> Endpoint {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    Endpoint::tcp("127.0.0.1", listener.local_addr().unwrap().port()).unwrap()
}

fn pair(robot_id: u32) -> (ZenohLearnerLink, ZenohRobotLink, Endpoint) {
    let endpoint = free_endpoint();
    let learner = ZenohLearnerLink::open(
        &ZenohOptions::listening(endpoint.clone()),
        fleet(),
        limits(),
    )
    .unwrap();
    let mut robot = ZenohRobotLink::open(
        &ZenohOptions::connecting(endpoint.clone()),
        fleet(),
        robot_id,
        limits(),
    )
    .unwrap();
    robot.wait_for_learner(PATIENCE).unwrap();
    (learner, robot, endpoint)
}

/// Every message the learner hands out until `good` have come and `dropped`
/// were dropped (or the patience runs out).
fn learner_receives(
    learner: &mut ZenohLearnerLink,
    good: usize,
    dropped: u64,
) -> Vec<RobotMessage> {
    let start = Instant::now();
    let mut out = Vec::new();
    while (out.len() < good || learner.stats().dropped < dropped) && start.elapsed() < PATIENCE {
        if let Some(m) = learner.recv_timeout(Duration::from_millis(100)).unwrap() {
            out.push(m);
        }
    }
    out
}

#[test]
fn messages_arrive_in_order_and_bad_ones_are_dropped() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let (mut learner, mut robot, endpoint) = pair(3);

    // A stranger on the same network, publishing under robot 3's key.
    let stranger = zenoh::open(ZenohOptions::connecting(endpoint).to_config().unwrap())
        .wait()
        .unwrap();
    let key = keys::transitions(&fleet(), 3);
    let publisher = stranger.declare_publisher(key.clone()).wait().unwrap();
    let start = Instant::now();
    while !publisher.matching_status().wait().unwrap().matching() {
        assert!(
            start.elapsed() < PATIENCE,
            "the stranger never reached the learner"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    publisher
        .put(b"not a safetensors buffer".to_vec())
        .wait()
        .unwrap();
    publisher.put(vec![0u8; 4 << 20]).wait().unwrap();
    let other = transition_message(transition(&mut rng, 1, 4, 1));
    let bytes = encode_robot_message(&Envelope::new(fleet(), 0, 0), &other).unwrap();
    publisher.put(bytes).wait().unwrap();

    let t = transition(&mut rng, 3, 4, 1);
    let mut s = robot_status(&mut rng, 3);
    s.finished = false;
    robot.send_transition(t.clone()).unwrap();
    robot.send_status(s.clone()).unwrap();

    let got = learner_receives(&mut learner, 2, 3);
    assert_eq!(got.len(), 2, "{got:?}");
    match (&got[0], &got[1]) {
        (RobotMessage::Transition(m), RobotMessage::Status(st)) => {
            assert_eq!(float_bits(&m.transition), float_bits(&t));
            assert_eq!(st, &s);
        }
        other => panic!("out of order: {other:?}"),
    }
    let stats = learner.stats().clone();
    assert_eq!(stats.dropped, 3, "{stats:?}");
    for kind in ["wire_header_too_large", "wire_too_large", "wire_key"] {
        assert_eq!(
            stats.dropped_by_kind.get(kind),
            Some(&1),
            "{kind}: {stats:?}"
        );
    }
    assert_eq!(learner.alive_robots(), vec![3]);

    // Learner → robot, in order; the learner's own status (which its
    // `*/status` subscription also matches) is not a drop.
    let w = weights(&mut rng, 64);
    let ls = learner_status(&mut rng);
    learner.publish_weights(w.clone()).unwrap();
    learner.publish_status(ls).unwrap();
    let mut to_robot = Vec::new();
    let start = Instant::now();
    while to_robot.len() < 2 && start.elapsed() < PATIENCE {
        to_robot.extend(robot.recv_timeout(Duration::from_millis(100)).unwrap());
    }
    assert_eq!(
        to_robot,
        vec![LearnerMessage::Weights(w), LearnerMessage::Status(ls)]
    );
    assert_eq!(
        learner.recv_timeout(Duration::from_millis(300)).unwrap(),
        None
    );
    assert_eq!(learner.stats().dropped, 3);
    assert_eq!(robot.stats().dropped, 0);

    // The robot leaves: the learner sees its token go.
    robot.close();
    let start = Instant::now();
    let gone = loop {
        match learner.recv_timeout(Duration::from_millis(100)) {
            Err(e) => break e,
            Ok(m) => assert!(m.is_none() && start.elapsed() < PATIENCE, "{m:?}"),
        }
    };
    assert_eq!(gone, LinkError::Disconnected { peer: "robot" });
    assert!(learner.alive_robots().is_empty());
    let _ = stranger.close().wait();
}

#[test]
fn a_robot_sees_its_learner_leave_and_keeps_sending() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let (learner, mut robot, _) = pair(0);
    assert!(robot.learner_alive());
    learner.close();
    let start = Instant::now();
    let gone = loop {
        match robot.recv_timeout(Duration::from_millis(100)) {
            Err(e) => break e,
            Ok(m) => assert!(m.is_none() && start.elapsed() < PATIENCE, "{m:?}"),
        }
    };
    assert_eq!(gone, LinkError::Disconnected { peer: "learner" });
    assert!(robot.poll().is_err());
    // Driving on: sending still works, and what nobody receives is kept
    // and counted.
    robot
        .send_transition(transition(&mut rng, 0, 2, 0))
        .unwrap();
    let start = Instant::now();
    while robot.delivery().produced < 1 && start.elapsed() < PATIENCE {
        std::thread::sleep(Duration::from_millis(5));
    }
    let d = robot.delivery();
    assert_eq!((d.produced, d.unacknowledged, d.kept), (1, 1, 1), "{d:?}");
    assert_eq!(robot.unsent(), 1);
}
