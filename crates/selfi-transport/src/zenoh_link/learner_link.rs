//! The learner's end of the Zenoh link: receives every robot's transitions
//! and status of one fleet, publishes the actor weights and its status to
//! all of them, acknowledges each robot's transitions
//! (`selfi/<fleet>/learner/ack/<robot_id>`, [`crate::ack`]) and keeps track
//! of which robots are alive (their liveliness tokens).
//!
//! Each robot's messages arrive in the order it sent them (one reliable
//! session per robot). Transitions are taken strictly in sequence order per
//! robot: a repeated number is dropped as a duplicate (kind `duplicate`),
//! one past a gap is dropped too (kind `out_of_order`, counted in
//! [`RobotPresence::out_of_order`]) and the next acknowledgement asks the
//! robot to send again from the gap. A robot's numbering survives its
//! restarts: a new process takes it from the learner's acknowledgement.
//! Statuses are snapshots: any number at or above the next expected one is
//! taken.

use std::collections::{BTreeMap, VecDeque};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use selfi_learn::runtime::{
    LearnerLink, LearnerMessage, LearnerStatus, LinkError, LinkStats, MessageLimits, RobotMessage,
    WeightsMessage,
};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;

use crate::ack::{ACK_INTERVAL_MS, TransitionAck};
use crate::keys::{self, FleetName};
use crate::message_kind::MessageKind;
use crate::wire::{Envelope, encode_learner_message, encode_transition_ack};
use crate::wire_error::WireError;
use crate::wire_receiver::WireReceiver;
use crate::zenoh_link::inbox::{Inbound, liveliness_callback, message_callback};
use crate::zenoh_link::robot_link::count_drop;
use crate::zenoh_link::zenoh_link_error::ZenohLinkError;
use crate::zenoh_link::zenoh_options::{ZenohOptions, open_session};

/// What the learner knows about one robot.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RobotPresence {
    /// Its liveliness token is there.
    pub alive: bool,
    /// Messages accepted from it.
    pub received: u64,
    /// Transitions dropped because one before them was missing (the robot
    /// sends them again).
    pub out_of_order: u64,
    /// Next expected sequence number of its transitions and its status.
    next_sequence: [u64; 2],
    /// Transitions below this number are durable.
    durable: u64,
    /// When it was last acknowledged.
    last_ack: Option<Instant>,
    /// Ask it to go back to `next_sequence[0]` in the next acknowledgement.
    resend: bool,
    /// When a resend was last asked for.
    last_resend: Option<Instant>,
}

impl RobotPresence {
    /// The next transition sequence number expected.
    pub fn next_transition(&self) -> u64 {
        self.next_sequence[0]
    }
}

/// The learner's end of a Zenoh link.
pub struct ZenohLearnerLink {
    session: zenoh::Session,
    fleet: FleetName,
    actor: Publisher<'static>,
    status: Publisher<'static>,
    own_status_key: String,
    _subscribers: Vec<Subscriber<()>>,
    _robot_watch: Subscriber<()>,
    _token: LivelinessToken,
    inbox: Receiver<Inbound>,
    backlog: VecDeque<Inbound>,
    receiver: WireReceiver,
    robots: BTreeMap<u32, RobotPresence>,
    weights_seq: u64,
    status_seq: u64,
    ack_seq: u64,
    latest_version: u64,
    incarnation: u64,
    stats: LinkStats,
}

/// A number that differs between two learner processes (time and process
/// id; it never reaches the learning, so it need not be seeded).
fn draw_incarnation() -> u64 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    nanos ^ (u64::from(std::process::id()) << 32)
}

impl std::fmt::Debug for ZenohLearnerLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohLearnerLink")
            .field("fleet", &self.fleet)
            .field("robots", &self.robots)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

fn declare_error(what: &'static str, key: &str, e: impl ToString) -> ZenohLinkError {
    ZenohLinkError::Declare {
        what,
        key: key.to_string(),
        reason: e.to_string(),
    }
}

impl ZenohLearnerLink {
    /// Opens the learner's session for `fleet`: subscribes to every
    /// robot's keys and tokens, declares its publishers, then its own
    /// liveliness token (so a robot that sees it can reach the learner's
    /// subscribers). `limits` are the receiver's (`MessageLimits::for_policy`).
    ///
    /// # Errors
    ///
    /// A [`ZenohLinkError`] naming the endpoint (e.g. a port in use) or key.
    pub fn open(
        options: &ZenohOptions,
        fleet: FleetName,
        limits: MessageLimits,
    ) -> Result<Self, ZenohLinkError> {
        let session = open_session(options, &format!("learner of fleet `{fleet}`"))?;
        let receiver = WireReceiver::at_learner(fleet.clone(), limits);
        let max = receiver.wire_limits().max_message_bytes;
        let (tx, inbox) = mpsc::channel();
        let mut subscribers = Vec::new();
        for key in [
            keys::all_transitions(&fleet),
            keys::all_robot_status(&fleet),
        ] {
            let s = session
                .declare_subscriber(key.clone())
                .callback(message_callback(tx.clone(), max))
                .wait()
                .map_err(|e| declare_error("subscriber", &key, e))?;
            subscribers.push(s);
        }
        let watch_key = keys::all_alive(&fleet);
        let robot_watch = session
            .liveliness()
            .declare_subscriber(watch_key.clone())
            .history(true)
            .callback(liveliness_callback(tx))
            .wait()
            .map_err(|e| declare_error("liveliness subscriber", &watch_key, e))?;
        let publisher = |key: String| {
            session
                .declare_publisher(key.clone())
                // Reliable is the default reliability.
                .congestion_control(CongestionControl::Block)
                .wait()
                .map_err(|e| declare_error("publisher", &key, e))
        };
        let actor = publisher(keys::actor(&fleet))?;
        let own_status_key = keys::learner_status(&fleet);
        let status = publisher(own_status_key.clone())?;
        let alive_key = keys::learner_alive(&fleet);
        let token = session
            .liveliness()
            .declare_token(alive_key.clone())
            .wait()
            .map_err(|e| declare_error("liveliness token", &alive_key, e))?;
        Ok(Self {
            session,
            fleet,
            actor,
            status,
            own_status_key,
            _subscribers: subscribers,
            _robot_watch: robot_watch,
            _token: token,
            inbox,
            backlog: VecDeque::new(),
            receiver,
            robots: BTreeMap::new(),
            weights_seq: 0,
            status_seq: 0,
            ack_seq: 0,
            latest_version: 0,
            incarnation: draw_incarnation(),
            stats: LinkStats::default(),
        })
    }

    /// This learner process's incarnation (see [`crate::ack`]).
    pub fn incarnation(&self) -> u64 {
        self.incarnation
    }

    /// Every robot seen (by token or message), by id.
    pub fn robots(&mut self) -> &BTreeMap<u32, RobotPresence> {
        self.drain();
        &self.robots
    }

    /// Ids of the robots whose token is there now.
    pub fn alive_robots(&mut self) -> Vec<u32> {
        self.drain();
        self.robots
            .iter()
            .filter(|(_, p)| p.alive)
            .map(|(id, _)| *id)
            .collect()
    }

    /// Transitions dropped out of order (and asked for again), all robots together.
    pub fn out_of_order(&self) -> u64 {
        self.robots.values().map(|p| p.out_of_order).sum()
    }

    /// Closes the session, first sending what is queued.
    pub fn close(self) {
        let _ = self.session.close().wait();
    }

    fn drain(&mut self) {
        while let Ok(event) = self.inbox.try_recv() {
            self.note(&event);
            self.backlog.push_back(event);
        }
    }

    fn note(&mut self, event: &Inbound) {
        if let Inbound::Liveliness { key, alive } = event
            && let Some(id) = keys::alive_robot_id(&self.fleet, key)
        {
            let p = self.robots.entry(id).or_default();
            if *alive && !p.alive {
                // Acknowledge at once: a robot waits for it to number and
                // (re)send its transitions.
                p.last_ack = None;
            }
            p.alive = *alive;
        }
    }

    /// Acknowledges every live robot whose last acknowledgement is older
    /// than [`ACK_INTERVAL_MS`] (all of them with `force`).
    fn acknowledge(&mut self, force: bool) {
        let now = Instant::now();
        let due: Vec<u32> = self
            .robots
            .iter()
            .filter(|(_, p)| {
                p.alive
                    && (force
                        || p.last_ack.is_none_or(|t| {
                            now.duration_since(t) >= Duration::from_millis(ACK_INTERVAL_MS)
                        }))
            })
            .map(|(id, _)| *id)
            .collect();
        for id in due {
            let p = self.robots.get_mut(&id).expect("a robot just listed");
            let ack = TransitionAck {
                next_transition: p.next_sequence[0],
                durable_transition: p.durable.min(p.next_sequence[0]),
                next_status: p.next_sequence[1],
                incarnation: self.incarnation,
                resend: p.resend,
            };
            p.resend = false;
            p.last_ack = Some(now);
            let envelope = Envelope::new(self.fleet.clone(), self.ack_seq, self.latest_version);
            self.ack_seq += 1;
            match encode_transition_ack(&envelope, id, &ack) {
                Ok(bytes) => {
                    let key = keys::ack(&self.fleet, id);
                    if let Err(e) = self
                        .session
                        .put(key, bytes)
                        .congestion_control(CongestionControl::Block)
                        .wait()
                    {
                        tracing::warn!("learner: acknowledgement to robot {id} not sent: {e}");
                    }
                }
                Err(e) => tracing::warn!("learner: acknowledgement to robot {id}: {e}"),
            }
        }
    }

    fn publish(&mut self, message: &LearnerMessage) -> Result<(), LinkError> {
        self.drain();
        self.acknowledge(false);
        if let LearnerMessage::Weights(w) = message {
            self.latest_version = self.latest_version.max(w.weights.version);
        }
        let (publisher, sequence, version) = match message {
            LearnerMessage::Weights(w) => (&self.actor, &mut self.weights_seq, w.weights.version),
            LearnerMessage::Status(s) => (&self.status, &mut self.status_seq, s.latest_version),
        };
        let envelope = Envelope::new(self.fleet.clone(), *sequence, version);
        let bytes = match encode_learner_message(&envelope, message) {
            Ok(b) => b,
            Err(e) => {
                tracing::warn!("learner: not sent: {e}");
                return Ok(());
            }
        };
        *sequence += 1;
        match publisher.put(bytes).wait() {
            Ok(()) => self.stats.sent += 1,
            Err(e) => tracing::warn!("learner: zenoh put failed: {e}"),
        }
        Ok(())
    }

    fn accept(&mut self, event: Inbound) -> Option<RobotMessage> {
        let (key, bytes) = match event {
            Inbound::Liveliness { .. } => return None,
            Inbound::Oversized { key, bytes } => {
                let max = self.receiver.wire_limits().max_message_bytes;
                count_drop(
                    &mut self.stats,
                    "learner",
                    &key,
                    &WireError::TooLarge { bytes, max },
                );
                return None;
            }
            // `selfi/<fleet>/*/status` matches the learner's own status too.
            Inbound::Message { key, .. } if key == self.own_status_key => return None,
            Inbound::Message { key, bytes } => (key, bytes),
        };
        let decoded = match self.receiver.robot_message(&key, &bytes) {
            Ok(d) => d,
            Err(e) => {
                count_drop(&mut self.stats, "learner", &key, &e);
                return None;
            }
        };
        let id = decoded.header.robot_id?;
        let is_status = decoded.header.kind == MessageKind::RobotStatus;
        let lane = usize::from(is_status);
        let presence = self.robots.entry(id).or_default();
        let expected = presence.next_sequence[lane];
        let sequence = decoded.header.sequence;
        if sequence < expected {
            self.stats.dropped += 1;
            *self
                .stats
                .dropped_by_kind
                .entry("duplicate".to_string())
                .or_default() += 1;
            tracing::debug!(
                "learner: dropped a duplicate {} of robot {id} (sequence {sequence}, expected {expected})",
                decoded.header.kind.name()
            );
            return None;
        }
        if sequence > expected && !is_status {
            presence.out_of_order += 1;
            self.stats.dropped += 1;
            *self
                .stats
                .dropped_by_kind
                .entry("out_of_order".to_string())
                .or_default() += 1;
            let ask = presence
                .last_resend
                .is_none_or(|t| t.elapsed() >= Duration::from_millis(2 * ACK_INTERVAL_MS));
            if ask {
                tracing::info!(
                    "learner: robot {id} sent transition {sequence} while {expected} is next: asking it to send again from {expected}"
                );
                presence.resend = true;
                presence.last_resend = Some(Instant::now());
                presence.last_ack = None;
            }
            return None;
        }
        presence.next_sequence[lane] = sequence + 1;
        presence.received += 1;
        self.stats.received += 1;
        Some(decoded.message)
    }

    fn gone(&self) -> bool {
        !self.robots.is_empty() && self.robots.values().all(|p| !p.alive)
    }
}

impl LearnerLink for ZenohLearnerLink {
    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<RobotMessage>, LinkError> {
        let deadline = Instant::now() + timeout;
        loop {
            self.acknowledge(false);
            let event = match self.backlog.pop_front() {
                Some(e) => e,
                None => {
                    let now = Instant::now();
                    if now >= deadline && self.gone() {
                        return Err(LinkError::Disconnected { peer: "robot" });
                    }
                    if now >= deadline {
                        return Ok(None);
                    }
                    // Wake up for the next acknowledgement at the latest.
                    let left = deadline
                        .saturating_duration_since(now)
                        .min(Duration::from_millis(ACK_INTERVAL_MS));
                    match self.inbox.recv_timeout(left) {
                        Ok(e) => {
                            self.note(&e);
                            e
                        }
                        Err(RecvTimeoutError::Timeout) => continue,
                        Err(RecvTimeoutError::Disconnected) => {
                            return Err(LinkError::Disconnected { peer: "robot" });
                        }
                    }
                }
            };
            if let Some(m) = self.accept(event) {
                return Ok(Some(m));
            }
        }
    }

    fn publish_weights(&mut self, weights: WeightsMessage) -> Result<(), LinkError> {
        self.publish(&LearnerMessage::Weights(weights))
    }

    fn publish_status(&mut self, status: LearnerStatus) -> Result<(), LinkError> {
        self.publish(&LearnerMessage::Status(status))
    }

    fn acknowledge_durable(&mut self, transitions: &BTreeMap<u32, u64>) {
        for (id, n) in transitions {
            let p = self.robots.entry(*id).or_default();
            p.durable = p.durable.max(*n);
        }
    }

    fn resume_delivery(&mut self, transitions: &BTreeMap<u32, u64>) {
        for (id, n) in transitions {
            let p = self.robots.entry(*id).or_default();
            p.next_sequence[0] = *n;
            p.durable = *n;
        }
    }

    fn finish(&mut self) {
        self.drain();
        self.acknowledge(true);
    }

    fn stats(&self) -> &LinkStats {
        &self.stats
    }
}
