//! Who may talk (issue 12, item 6), on loopback with certificates the test
//! makes (`common/certificates.rs`): a robot with its fleet certificate is
//! heard and gets weights; a peer with no client certificate, a plain-TCP
//! peer and a peer whose certificate another CA signed get no session, and
//! nothing they send reaches the learner; a robot with a valid certificate
//! that publishes under another robot's id, or on the learner's keys, is
//! refused by access control (and, with the rules off, would have been
//! heard); bad security files and certificates are refused before any
//! session opens, naming the file and what is wrong.

#[path = "common/certificates.rs"]
mod certificates;
mod common;

use std::net::TcpListener;
use std::path::Path;
use std::time::{Duration, Instant};

use certificates::{TestPki, expired, json_path};
use common::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use selfi_learn::runtime::{LearnerLink, LearnerMessage, RobotLink, RobotMessage};
use selfi_transport::{
    Endpoint, Envelope, FleetSecurity, SessionSecurity, ZenohLearnerLink, ZenohLinkError,
    ZenohOptions, ZenohRobotLink, encode_learner_message, encode_robot_message, keys,
};
use zenoh::Wait;

const PATIENCE: Duration = Duration::from_secs(20);
/// How long a refused peer is given to get anything through.
const GRACE: Duration = Duration::from_millis(1500);

/// A loopback `tls/` endpoint on a port that was free a moment ago.
fn free_tls_endpoint() -> Endpoint {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    Endpoint::tls("127.0.0.1", listener.local_addr().unwrap().port()).unwrap()
}

fn secured_learner(security: &FleetSecurity) -> (ZenohLearnerLink, Endpoint) {
    let endpoint = free_tls_endpoint();
    let options = ZenohOptions::listening(endpoint.clone())
        .with_security(security.learner_session().unwrap());
    (
        ZenohLearnerLink::open(&options, fleet(), limits()).unwrap(),
        endpoint,
    )
}

fn secured_robot(security: &FleetSecurity, id: u32, learner: &Endpoint) -> ZenohRobotLink {
    let options = ZenohOptions::connecting(learner.clone())
        .with_security(security.robot_session(id).unwrap());
    let mut robot = ZenohRobotLink::open(&options, fleet(), id, limits()).unwrap();
    robot.wait_for_learner(PATIENCE).unwrap();
    robot
}

/// A zenoh peer connecting to `endpoint` with a hand-written config
/// (`extra`: `(key, JSON5 value)` pairs), as a stranger would write it.
fn raw_peer(endpoint: &Endpoint, extra: &[(&str, String)]) -> zenoh::Session {
    let mut config = zenoh::Config::default();
    let mut entries = vec![
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", "[]".to_string()),
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
        ("scouting/multicast/enabled", "false".to_string()),
    ];
    entries.extend(extra.iter().map(|(k, v)| (*k, v.clone())));
    for (key, value) in entries {
        config.insert_json5(key, &value).unwrap();
    }
    zenoh::open(config).wait().unwrap()
}

/// A peer that opened `options` by hand (a robot's certificate without the
/// robot's own access control: what an impostor would run).
fn raw_session(options: &ZenohOptions) -> zenoh::Session {
    zenoh::open(options.to_config().unwrap()).wait().unwrap()
}

fn peers(session: &zenoh::Session) -> usize {
    session.info().peers_zid().wait().count()
}

/// A valid transition of robot `robot_id`, encoded as its link would.
fn transition_bytes(rng: &mut ChaCha8Rng, robot_id: u32, sequence: u64) -> Vec<u8> {
    let m = transition_message(transition(rng, robot_id, 4, 1));
    encode_robot_message(&Envelope::new(fleet(), sequence, 0), &m).unwrap()
}

/// The next message within 50 ms. A learner whose known robots have no
/// liveliness token (an impostor declares none) says `Disconnected` when
/// nothing came: here that is just nothing.
fn next(learner: &mut ZenohLearnerLink) -> Option<RobotMessage> {
    learner
        .recv_timeout(Duration::from_millis(50))
        .unwrap_or_default()
}

/// Everything the learner hands out within `wait`.
fn drain(learner: &mut ZenohLearnerLink, wait: Duration) -> Vec<RobotMessage> {
    let start = Instant::now();
    let mut out = Vec::new();
    while start.elapsed() < wait {
        out.extend(next(learner));
    }
    out
}

/// Messages until one from `robot_id` arrives (or the patience runs out),
/// then `settle` more of whatever else comes.
fn receive_until_from(
    learner: &mut ZenohLearnerLink,
    robot_id: u32,
    settle: Duration,
) -> Vec<RobotMessage> {
    let start = Instant::now();
    let mut out = Vec::new();
    while start.elapsed() < PATIENCE {
        if let Some(m) = next(learner) {
            let done = sender(&m) == robot_id;
            out.push(m);
            if done {
                break;
            }
        }
    }
    out.extend(drain(learner, settle));
    out
}

fn sender(m: &RobotMessage) -> u32 {
    match m {
        RobotMessage::Transition(t) => t.transition.robot_id,
        RobotMessage::Status(s) => s.robot_id,
        #[allow(unreachable_patterns)]
        _ => u32::MAX,
    }
}

fn senders(got: &[RobotMessage]) -> Vec<u32> {
    got.iter().map(sender).collect()
}

#[test]
fn an_authenticated_robot_is_heard_and_gets_weights() {
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    let pki = TestPki::new("fleet-ca");
    let security = FleetSecurity::load(&pki.fleet_file(&[0, 1])).unwrap();
    let (mut learner, endpoint) = secured_learner(&security);
    let mut robot = secured_robot(&security, 0, &endpoint);

    let t = transition(&mut rng, 0, 4, 1);
    robot.send_transition(t.clone()).unwrap();
    let mut status = robot_status(&mut rng, 0);
    status.finished = false;
    robot.send_status(status.clone()).unwrap();
    let start = Instant::now();
    let mut got = Vec::new();
    while got.len() < 2 && start.elapsed() < PATIENCE {
        got.extend(learner.recv_timeout(Duration::from_millis(50)).unwrap());
    }
    match got.as_slice() {
        [RobotMessage::Transition(m), RobotMessage::Status(s)] => {
            assert_eq!(float_bits(&m.transition), float_bits(&t));
            assert_eq!(s, &status);
        }
        other => panic!("the authenticated robot was not heard: {other:?}"),
    }
    assert_eq!(learner.alive_robots(), vec![0]);
    assert_eq!(learner.stats().dropped, 0, "{:?}", learner.stats());

    // Learner → robot: the weights get through the learner's egress rules
    // and the robot's ingress rules.
    let w = weights(&mut rng, 256);
    learner.publish_weights(w.clone()).unwrap();
    let start = Instant::now();
    let mut to_robot = Vec::new();
    while to_robot.is_empty() && start.elapsed() < PATIENCE {
        to_robot.extend(robot.recv_timeout(Duration::from_millis(50)).unwrap());
    }
    assert_eq!(to_robot, vec![LearnerMessage::Weights(w)]);
    assert_eq!(robot.stats().dropped, 0);
}

#[test]
fn a_peer_without_a_fleet_certificate_gets_no_session_and_is_not_heard() {
    let mut rng = ChaCha8Rng::seed_from_u64(62);
    let pki = TestPki::new("fleet-ca");
    let security = FleetSecurity::load(&pki.fleet_file(&[0])).unwrap();
    let (mut learner, endpoint) = secured_learner(&security);

    // 1. TLS that trusts the fleet's CA but offers no client certificate.
    let no_cert = raw_peer(
        &endpoint,
        &[
            (
                "transport/link/tls/root_ca_certificate",
                json_path(&pki.ca_certificate),
            ),
            ("transport/link/tls/enable_mtls", "false".into()),
        ],
    );
    // 2. Plain TCP to the TLS port.
    let plain = raw_peer(&Endpoint::tcp("127.0.0.1", endpoint.port()).unwrap(), &[]);
    // 3. A certificate with a fleet robot's common name, signed by another CA.
    let rogue = TestPki::new("rogue-ca");
    let forged = rogue.issue("robot-0", "robot-0", &[]);
    let other_ca = raw_peer(
        &endpoint,
        &[
            (
                "transport/link/tls/root_ca_certificate",
                json_path(&pki.ca_certificate),
            ),
            ("transport/link/tls/enable_mtls", "true".into()),
            (
                "transport/link/tls/connect_certificate",
                json_path(&forged.certificate),
            ),
            (
                "transport/link/tls/connect_private_key",
                json_path(&forged.private_key),
            ),
        ],
    );

    let strangers = [&no_cert, &plain, &other_ca];
    let key = keys::transitions(&fleet(), 0);
    let start = Instant::now();
    let mut sequence = 0;
    while start.elapsed() < GRACE {
        for s in strangers {
            s.put(key.clone(), transition_bytes(&mut rng, 0, sequence))
                .wait()
                .unwrap();
        }
        sequence += 1;
        std::thread::sleep(Duration::from_millis(50));
    }
    for (name, s) in ["no certificate", "plain tcp", "another CA"]
        .iter()
        .zip(strangers)
    {
        assert_eq!(peers(s), 0, "{name}: got a session with the learner");
    }

    // The learner works: robot 0 with its certificate is heard, and only it.
    let mut robot = secured_robot(&security, 0, &endpoint);
    robot
        .send_transition(transition(&mut rng, 0, 4, 1))
        .unwrap();
    let got = receive_until_from(&mut learner, 0, Duration::from_millis(300));
    assert_eq!(senders(&got), vec![0], "{got:?}");
    assert_eq!(learner.stats().received, 1, "{:?}", learner.stats());
    // Never reached the receiver at all, so not even counted as drops.
    assert_eq!(learner.stats().dropped, 0, "{:?}", learner.stats());
    assert_eq!(learner.alive_robots(), vec![0]);
    assert!(sequence > 5, "{sequence}");
}

/// Robot 1's certificate, its session opened without its own access
/// control (as an impostor would), connected to the learner.
fn impostor(security: &FleetSecurity, endpoint: &Endpoint) -> zenoh::Session {
    let session = raw_session(
        &ZenohOptions::connecting(endpoint.clone())
            .with_security(security.robot_session(1).unwrap().without_access_control()),
    );
    let start = Instant::now();
    while peers(&session) == 0 {
        assert!(
            start.elapsed() < PATIENCE,
            "robot 1 never reached the learner"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    session
}

#[test]
fn a_robot_publishing_under_another_robots_id_is_refused() {
    let mut rng = ChaCha8Rng::seed_from_u64(63);
    let pki = TestPki::new("fleet-ca");
    let security = FleetSecurity::load(&pki.fleet_file(&[0, 1])).unwrap();
    let (mut learner, endpoint) = secured_learner(&security);
    let robot_1 = impostor(&security, &endpoint);

    // Robot 1 speaks as robot 0 (well-formed messages: without the rules
    // the learner would take them), then as itself. One session keeps its
    // order, so once robot 1's own message is in, robot 0's would be too.
    let as_robot_0 = robot_1
        .declare_publisher(keys::transitions(&fleet(), 0))
        .wait()
        .unwrap();
    let start = Instant::now();
    while !as_robot_0.matching_status().wait().unwrap().matching() {
        assert!(start.elapsed() < PATIENCE, "the learner never subscribed");
        std::thread::sleep(Duration::from_millis(10));
    }
    for sequence in 0..20 {
        as_robot_0
            .put(transition_bytes(&mut rng, 0, sequence))
            .wait()
            .unwrap();
    }
    let mut status = robot_status(&mut rng, 0);
    status.finished = false;
    let envelope = Envelope::new(fleet(), 0, status.actor_version);
    let status_bytes = encode_robot_message(&envelope, &RobotMessage::Status(status)).unwrap();
    robot_1
        .put(keys::robot_status(&fleet(), 0), status_bytes)
        .wait()
        .unwrap();
    robot_1
        .put(
            keys::transitions(&fleet(), 1),
            transition_bytes(&mut rng, 1, 0),
        )
        .wait()
        .unwrap();

    let got = receive_until_from(&mut learner, 1, Duration::from_millis(500));
    assert_eq!(senders(&got), vec![1], "{got:?}");
    assert_eq!(learner.stats().received, 1, "{:?}", learner.stats());
    assert_eq!(learner.stats().dropped, 0, "{:?}", learner.stats());
    assert!(!learner.robots().contains_key(&0), "{:?}", learner.robots());
    let _ = robot_1.close().wait();
}

#[test]
fn without_access_control_the_impostor_would_be_heard() {
    // The control of the test above: the same impostor against a learner
    // with mutual TLS but no rules gets robot 0's transition in.
    let mut rng = ChaCha8Rng::seed_from_u64(64);
    let pki = TestPki::new("fleet-ca");
    let security = FleetSecurity::load(&pki.fleet_file(&[0, 1])).unwrap();
    let endpoint = free_tls_endpoint();
    let options = ZenohOptions::listening(endpoint.clone())
        .with_security(security.learner_session().unwrap().without_access_control());
    let mut learner = ZenohLearnerLink::open(&options, fleet(), limits()).unwrap();
    let robot_1 = impostor(&security, &endpoint);
    let as_robot_0 = robot_1
        .declare_publisher(keys::transitions(&fleet(), 0))
        .wait()
        .unwrap();
    let start = Instant::now();
    while !as_robot_0.matching_status().wait().unwrap().matching() {
        assert!(start.elapsed() < PATIENCE, "the learner never subscribed");
        std::thread::sleep(Duration::from_millis(10));
    }
    as_robot_0
        .put(transition_bytes(&mut rng, 0, 0))
        .wait()
        .unwrap();
    let got = receive_until_from(&mut learner, 0, Duration::ZERO);
    assert_eq!(senders(&got), vec![0], "{got:?}");
    let _ = robot_1.close().wait();
}

#[test]
fn the_learner_takes_a_robots_puts_only_on_its_own_keys() {
    // At a session with the learner's access control and the learner's
    // subscriptions (`*/transitions`, `*/status`, which also match the
    // learner's own status key): what robot 1 may put, and what not.
    let pki = TestPki::new("fleet-ca");
    let security = FleetSecurity::load(&pki.fleet_file(&[0, 1])).unwrap();
    let endpoint = free_tls_endpoint();
    let learner = raw_session(
        &ZenohOptions::listening(endpoint.clone())
            .with_security(security.learner_session().unwrap()),
    );
    let (tx, rx) = std::sync::mpsc::channel();
    let f = fleet();
    let _subscribers: Vec<_> = [keys::all_transitions(&f), keys::all_robot_status(&f)]
        .into_iter()
        .map(|key| {
            let tx = tx.clone();
            learner
                .declare_subscriber(key)
                .callback(move |s| {
                    let _ = tx.send(s.key_expr().as_str().to_string());
                })
                .wait()
                .unwrap()
        })
        .collect();
    let robot_1 = impostor(&security, &endpoint);
    let refused = [
        keys::learner_status(&f),
        keys::transitions(&f, 0),
        keys::robot_status(&f, 0),
    ];
    let own = [keys::transitions(&f, 1), keys::robot_status(&f, 1)];
    let start = Instant::now();
    let mut got: Vec<String> = Vec::new();
    // Refused keys first, then its own, on one session (kept in order):
    // until its own have come through, then a little more.
    while !own.iter().all(|k| got.contains(k)) && start.elapsed() < PATIENCE {
        for key in refused.iter().chain(&own) {
            robot_1.put(key.clone(), b"x".to_vec()).wait().unwrap();
        }
        got.extend(rx.recv_timeout(Duration::from_millis(100)));
        got.extend(rx.try_iter());
    }
    std::thread::sleep(Duration::from_millis(300));
    got.extend(rx.try_iter());
    for key in &own {
        assert!(
            got.contains(key),
            "robot 1's `{key}` never arrived: {got:?}"
        );
    }
    for key in &refused {
        assert!(!got.contains(key), "robot 1 got `{key}` through: {got:?}");
    }
    let _ = robot_1.close().wait();
    let _ = learner.close().wait();
}

#[test]
fn a_robot_takes_weights_from_the_learners_certificate_alone() {
    // A robot that also listens (not the default): robot 1 connects to it
    // directly and offers weights; robot 0's own rules admit only the
    // learner's certificate, so they never arrive, while the learner's do.
    let mut rng = ChaCha8Rng::seed_from_u64(66);
    let pki = TestPki::new("fleet-ca");
    let security = FleetSecurity::load(&pki.fleet_file(&[0, 1])).unwrap();
    let (mut learner, endpoint) = secured_learner(&security);
    let robot_0_endpoint = free_tls_endpoint();
    let mut options = ZenohOptions::connecting(endpoint.clone())
        .with_security(security.robot_session(0).unwrap());
    options.listen.push(robot_0_endpoint.clone());
    let mut robot_0 = ZenohRobotLink::open(&options, fleet(), 0, limits()).unwrap();
    robot_0.wait_for_learner(PATIENCE).unwrap();
    // Robot 1's certificate has no subject alternative name for
    // 127.0.0.1, so it skips the name check to reach robot 0.
    let mut impostor_security = security.robot_session(1).unwrap().without_access_control();
    impostor_security.verify_name_on_connect = false;
    let robot_1 =
        raw_session(&ZenohOptions::connecting(robot_0_endpoint).with_security(impostor_security));
    let start = Instant::now();
    while peers(&robot_1) == 0 {
        assert!(start.elapsed() < PATIENCE, "robot 1 never reached robot 0");
        std::thread::sleep(Duration::from_millis(10));
    }
    let forged = weights(&mut rng, 64);
    let bytes = encode_learner_message(
        &Envelope::new(fleet(), 0, forged.weights.version),
        &LearnerMessage::Weights(forged),
    )
    .unwrap();
    let start = Instant::now();
    while start.elapsed() < GRACE {
        robot_1
            .put(keys::actor(&fleet()), bytes.clone())
            .wait()
            .unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    let real = weights(&mut rng, 64);
    learner.publish_weights(real.clone()).unwrap();
    let start = Instant::now();
    let mut got = Vec::new();
    while got.is_empty() && start.elapsed() < PATIENCE {
        got.extend(robot_0.recv_timeout(Duration::from_millis(50)).unwrap());
    }
    got.extend(robot_0.recv_timeout(Duration::from_millis(300)).unwrap());
    assert_eq!(got, vec![LearnerMessage::Weights(real)]);
    assert_eq!(robot_0.stats().dropped, 0, "{:?}", robot_0.stats());
    let _ = robot_1.close().wait();
}

fn error_of(result: Result<SessionSecurity, impl Into<ZenohLinkError>>) -> String {
    match result {
        Ok(_) => panic!("accepted"),
        Err(e) => e.into().to_string(),
    }
}

#[test]
fn bad_certificates_and_keys_are_refused_naming_the_file() {
    let pki = TestPki::new("fleet-ca");
    let file = pki.fleet_file(&[0, 1]);
    let security = FleetSecurity::load(&file).unwrap();
    let ca = pki.ca_certificate.clone();
    let robot_0 = (pki.path("robot-0.pem"), pki.path("robot-0-key.pem"));
    let load = |c: &Path, k: &Path| SessionSecurity::load(&ca, c, k);

    // Missing and unreadable files.
    let e = error_of(load(&pki.path("nope.pem"), &robot_0.1));
    assert!(e.contains("certificate") && e.contains("nope.pem"), "{e}");
    std::fs::write(pki.path("garbage.pem"), "not pem at all").unwrap();
    let e = error_of(load(&pki.path("garbage.pem"), &robot_0.1));
    assert!(e.contains("garbage.pem") && e.contains("PEM"), "{e}");
    let e = error_of(load(&robot_0.0, &robot_0.0));
    assert!(
        e.contains("private key") && e.contains("PRIVATE KEY"),
        "{e}"
    );
    let e = error_of(load(&robot_0.1, &robot_0.1));
    assert!(e.contains("no CERTIFICATE"), "{e}");

    // Signed by another CA, expired, a key of another certificate.
    let rogue = TestPki::new("rogue-ca");
    let forged = rogue.issue("forged", "robot-0", &[]);
    let e = error_of(load(&forged.certificate, &forged.private_key));
    assert!(
        e.contains("not signed by the fleet CA") && e.contains("forged.pem"),
        "{e}"
    );
    let old = pki.issue_with("old", "robot-0", &[], expired);
    let e = error_of(load(&old.certificate, &old.private_key));
    assert!(e.contains("not valid now") && e.contains("old.pem"), "{e}");
    let e = error_of(load(&robot_0.0, &pki.path("robot-1-key.pem")));
    assert!(e.contains("does not belong to certificate"), "{e}");

    // Robot 1's certificate on robot 0: the file's common name says so.
    let swapped = std::fs::read_to_string(&file)
        .unwrap()
        .replacen(
            "certificate = \"robot-0.pem\"",
            "certificate = \"robot-1.pem\"",
            1,
        )
        .replacen(
            "private_key = \"robot-0-key.pem\"",
            "private_key = \"robot-1-key.pem\"",
            1,
        );
    let swapped = FleetSecurity::parse(&swapped, &file).unwrap();
    let e = error_of(swapped.robot_session(0));
    assert!(
        e.contains("common name `robot-1`")
            && e.contains("[robots.1]'s")
            && e.contains("--robot-id"),
        "{e}"
    );
    let e = error_of(security.robot_session(9));
    assert!(e.contains("robot 9") && e.contains("listed: 0, 1"), "{e}");

    // Endpoints and security must agree.
    let tcp = ZenohOptions::listening(Endpoint::tcp("127.0.0.1", 0).unwrap())
        .with_security(security.learner_session().unwrap());
    let e = tcp.validate().unwrap_err().to_string();
    assert!(e.contains("tls/<host>:<port>"), "{e}");
    let mut client = ZenohOptions::connecting(Endpoint::tls("127.0.0.1", 7447).unwrap())
        .with_security(security.robot_session(0).unwrap());
    client.mode = selfi_transport::SessionMode::Client;
    let e = client.validate().unwrap_err().to_string();
    assert!(e.contains("peer mode"), "{e}");
    client.security = client.security.map(SessionSecurity::without_access_control);
    client.validate().unwrap();
}
