//! Delivery across faults on loopback (issue 12, fault injection): a
//! learner that goes away while the robot keeps sending and comes back
//! resumed from an older checkpoint, and a robot process that stops with
//! transitions in its spool and is started again on it. In both, the
//! learner ends up with every transition exactly once, in order, counted by
//! the transitions' own step numbers.

mod common;

use std::collections::BTreeMap;
use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use common::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use selfi_learn::runtime::{LearnerLink, RobotLink, RobotMessage};
use selfi_transport::spool::SpoolConfig;
use selfi_transport::{Endpoint, ZenohLearnerLink, ZenohOptions, ZenohRobotLink};

const PATIENCE: Duration = Duration::from_secs(30);
const ROBOT: u32 = 5;

fn free_endpoint() -> Endpoint {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    Endpoint::tcp("127.0.0.1", listener.local_addr().unwrap().port()).unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("selfi-outage-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn learner(endpoint: &Endpoint) -> ZenohLearnerLink {
    ZenohLearnerLink::open(
        &ZenohOptions::listening(endpoint.clone()),
        fleet(),
        limits(),
    )
    .unwrap()
}

fn robot(endpoint: &Endpoint, spool: Option<PathBuf>) -> ZenohRobotLink {
    let link = ZenohRobotLink::open(
        &ZenohOptions::connecting(endpoint.clone()),
        fleet(),
        ROBOT,
        limits(),
    )
    .unwrap();
    match spool {
        Some(dir) => link.with_spool(SpoolConfig::in_dir(dir)).unwrap().0,
        None => link,
    }
}

/// Sends transitions with steps `steps` (and a status after each).
fn send(robot: &mut ZenohRobotLink, rng: &mut ChaCha8Rng, steps: std::ops::Range<u64>) {
    for step in steps {
        let mut t = transition(rng, ROBOT, 3, 1);
        t.step = step;
        robot.send_transition(t).unwrap();
        let mut s = robot_status(rng, ROBOT);
        s.steps = step + 1;
        s.finished = false;
        robot.send_status(s).unwrap();
    }
}

/// A learner handing out messages on its own thread (as a learner process
/// does all the time, acknowledging as it goes) until [`Pump::stop`]: the
/// steps of the transitions it handed out, in order.
struct Pump {
    stop: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<(ZenohLearnerLink, Vec<u64>)>,
}

impl Pump {
    fn start(mut learner: ZenohLearnerLink) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let handle = std::thread::spawn(move || {
            let start = Instant::now();
            let mut steps = Vec::new();
            while !flag.load(Ordering::Relaxed) && start.elapsed() < PATIENCE {
                if let Ok(Some(RobotMessage::Transition(m))) =
                    learner.recv_timeout(Duration::from_millis(50))
                {
                    steps.push(m.transition.step);
                }
            }
            (learner, steps)
        });
        Self { stop, handle }
    }

    fn stop(self) -> (ZenohLearnerLink, Vec<u64>) {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

#[test]
fn a_learner_outage_and_resume_from_an_older_checkpoint_lose_and_duplicate_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let endpoint = free_endpoint();
    let first = Pump::start(learner(&endpoint));
    let mut robot = robot(&endpoint, Some(temp_dir("learner")));
    robot.wait_for_learner(PATIENCE).unwrap();
    send(&mut robot, &mut rng, 0..40);
    assert_eq!(robot.deliver(PATIENCE), 0, "{:?}", robot.delivery());
    let (mut first, got) = first.stop();
    assert_eq!(got, (0..40).collect::<Vec<_>>());
    // Its last checkpoint holds the first 30: the robot may forget those.
    first.acknowledge_durable(&BTreeMap::from([(ROBOT, 30)]));
    let first = Pump::start(first);
    let start = Instant::now();
    while robot.delivery().kept > 10 && start.elapsed() < PATIENCE {
        std::thread::sleep(Duration::from_millis(10));
    }
    let (first, _) = first.stop();
    first.close();
    let start = Instant::now();
    while robot.delivery().in_sync {
        assert!(
            start.elapsed() < PATIENCE,
            "the robot never saw the learner go"
        );
        std::thread::sleep(Duration::from_millis(10));
    }

    // No learner: the robot keeps driving, its transitions wait.
    send(&mut robot, &mut rng, 40..100);
    let start = Instant::now();
    while robot.delivery().produced < 100 && start.elapsed() < PATIENCE {
        std::thread::sleep(Duration::from_millis(10));
    }
    let d = robot.delivery();
    assert_eq!(d.produced, 100, "{d:?}");
    assert_eq!(d.kept, 70, "the 70 not durable are kept: {d:?}");

    // A learner resumed from that checkpoint: it holds 0..30.
    let mut second = learner(&endpoint);
    second.resume_delivery(&BTreeMap::from([(ROBOT, 30)]));
    let second = Pump::start(second);
    send(&mut robot, &mut rng, 100..120);
    assert_eq!(robot.deliver(PATIENCE), 0, "{:?}", robot.delivery());
    let (second, got) = second.stop();
    assert_eq!(got, (30..120).collect::<Vec<_>>(), "lost or duplicated");
    let d = robot.delivery();
    assert_eq!(d.lost, 0, "{d:?}");
    assert!(d.resyncs >= 2, "{d:?}");
    // Everything 40..60 the first learner had was sent again: no
    // duplicate reached the buffer (the learner dropped the repeats, if
    // any arrived, before handing anything out).
    robot.close();
    second.close();
}

#[test]
fn a_robot_restarted_on_its_spool_sends_what_the_learner_lacks() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let endpoint = free_endpoint();
    let spool = temp_dir("robot");
    let first = Pump::start(learner(&endpoint));
    let mut robot_a = robot(&endpoint, Some(spool.clone()));
    robot_a.wait_for_learner(PATIENCE).unwrap();
    send(&mut robot_a, &mut rng, 0..10);
    assert_eq!(robot_a.deliver(PATIENCE), 0);
    let (first, got) = first.stop();
    assert_eq!(got, (0..10).collect::<Vec<_>>());
    first.close();
    // The learner is away when the robot produces 10..25 and stops.
    send(&mut robot_a, &mut rng, 10..25);
    let start = Instant::now();
    while robot_a.delivery().produced < 25 && start.elapsed() < PATIENCE {
        std::thread::sleep(Duration::from_millis(10));
    }
    drop(robot_a);

    // A learner that holds 0..10, and the robot started again on its spool.
    let mut second = learner(&endpoint);
    second.resume_delivery(&BTreeMap::from([(ROBOT, 10)]));
    let second = Pump::start(second);
    let mut robot_b = robot(&endpoint, Some(spool.clone()));
    robot_b.wait_for_learner(PATIENCE).unwrap();
    send(&mut robot_b, &mut rng, 25..30);
    assert_eq!(robot_b.deliver(PATIENCE), 0, "{:?}", robot_b.delivery());
    let (second, got) = second.stop();
    assert_eq!(got, (10..30).collect::<Vec<_>>(), "lost or duplicated");
    robot_b.close();
    second.close();
    let _ = std::fs::remove_dir_all(&spool);
}

#[test]
fn a_fresh_robot_process_continues_its_ids_numbering() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let endpoint = free_endpoint();
    let learner = Pump::start(learner(&endpoint));
    let mut robot_a = robot(&endpoint, None);
    robot_a.wait_for_learner(PATIENCE).unwrap();
    send(&mut robot_a, &mut rng, 0..7);
    assert_eq!(robot_a.deliver(PATIENCE), 0);
    robot_a.close();
    // A new process under the same id, without a spool: its transitions
    // are new ones, not repeats of the first process's.
    let mut robot_b = robot(&endpoint, None);
    robot_b.wait_for_learner(PATIENCE).unwrap();
    send(&mut robot_b, &mut rng, 100..105);
    assert_eq!(robot_b.deliver(PATIENCE), 0);
    let (learner, got) = learner.stop();
    let want: Vec<u64> = (0..7).chain(100..105).collect();
    assert_eq!(got, want);
    assert_eq!(learner.stats().dropped_by_kind.get("duplicate"), None);
    robot_b.close();
    learner.close();
}
