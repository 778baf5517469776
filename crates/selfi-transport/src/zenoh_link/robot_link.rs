//! A robot's end of the Zenoh link: publishes its transitions and status
//! on `selfi/<fleet>/<robot_id>/…`, receives the learner's weights, status
//! and acknowledgements, and watches the learner's liveliness token.
//!
//! **Delivery** ([`crate::ack`], [`crate::zenoh_link::delivery`]): every
//! transition is appended to the link's outbox (the crash-safe on-disk
//! spool with [`ZenohRobotLink::with_spool`], memory otherwise) and kept
//! until the learner reports it durable; a thread of the link publishes it
//! while the robot is in sync with a live learner. When the learner's
//! token goes the robot keeps driving (SPEC S12) and its transitions wait;
//! on the learner's next acknowledgement the link goes back to the first
//! transition the learner lacks and publishes everything from there, then
//! the newest status. Sending never fails on the network; receiving
//! reports [`LinkError::Disconnected`] once a learner that was there has
//! gone and everything it sent has been read.

use std::collections::VecDeque;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use selfi_learn::online::Transition;
use selfi_learn::runtime::{
    LearnerMessage, LinkError, LinkStats, MessageLimits, RobotLink, RobotMessage, RobotStatus,
    TransitionMessage,
};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};

use crate::keys::{self, FleetName};
use crate::spool::{SpoolConfig, SpoolError, SpoolRecovery, TransitionSpool};
use crate::wire_error::WireError;
use crate::wire_limits::WireLimits;
use crate::wire_receiver::WireReceiver;
use crate::zenoh_link::delivery::{Command, Deliverer, DelivererParts, DeliveryStats};
use crate::zenoh_link::inbox::{Inbound, message_callback};
use crate::zenoh_link::outbox::{MEMORY_OUTBOX_BYTES, Outbox};
use crate::zenoh_link::zenoh_link_error::ZenohLinkError;
use crate::zenoh_link::zenoh_options::{ZenohOptions, open_session};

/// How often [`ZenohRobotLink::wait_for_learner`] looks again (ms).
const POLL_MS: u64 = 10;

/// The robot's end of a Zenoh link.
pub struct ZenohRobotLink {
    session: zenoh::Session,
    fleet: FleetName,
    robot_id: u32,
    /// The publishers, until the deliverer thread starts (first use).
    publishers: Option<(Publisher<'static>, Publisher<'static>)>,
    own_limits: WireLimits,
    outbox: Option<Outbox>,
    deliverer: Option<JoinHandle<()>>,
    commands: Sender<Command>,
    pending_commands: Option<Receiver<Command>>,
    shared: Arc<Mutex<DeliveryStats>>,
    _subscribers: Vec<Subscriber<()>>,
    _learner_watch: Subscriber<()>,
    _token: LivelinessToken,
    inbox: Receiver<Inbound>,
    backlog: VecDeque<Inbound>,
    receiver: WireReceiver,
    newest_weights: Option<u64>,
    learner_alive: bool,
    learner_seen: bool,
    actor_version: u64,
    stats: LinkStats,
}

impl std::fmt::Debug for ZenohRobotLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohRobotLink")
            .field("fleet", &self.fleet)
            .field("robot_id", &self.robot_id)
            .field("learner_alive", &self.learner_alive)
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

impl ZenohRobotLink {
    /// Opens a session for robot `robot_id` of `fleet`: subscribes to the
    /// learner's keys, then declares its publishers and its liveliness
    /// token (in that order, so a learner that sees the token can reach
    /// the robot's subscribers). `limits` are the receiver's
    /// (`MessageLimits::for_policy`).
    ///
    /// # Errors
    ///
    /// A [`ZenohLinkError`] naming the endpoint or key that failed.
    pub fn open(
        options: &ZenohOptions,
        fleet: FleetName,
        robot_id: u32,
        limits: MessageLimits,
    ) -> Result<Self, ZenohLinkError> {
        let session = open_session(options, &format!("robot {robot_id} of fleet `{fleet}`"))?;
        let own_limits = WireLimits::for_robot_messages(&limits);
        let receiver = WireReceiver::at_robot(fleet.clone(), limits);
        let max = receiver.wire_limits().max_message_bytes;
        let (tx, inbox) = mpsc::channel();
        let (commands, command_rx) = mpsc::channel();
        let mut subscribers = Vec::new();
        for key in [keys::actor(&fleet), keys::learner_status(&fleet)] {
            let s = session
                .declare_subscriber(key.clone())
                .callback(message_callback(tx.clone(), max))
                .wait()
                .map_err(|e| declare_error("subscriber", &key, e))?;
            subscribers.push(s);
        }
        let ack_key = keys::ack(&fleet, robot_id);
        let to_deliverer = commands.clone();
        let acks = session
            .declare_subscriber(ack_key.clone())
            .callback(move |sample: Sample| {
                if sample.payload().len() <= max {
                    let key = sample.key_expr().as_str().to_string();
                    let bytes = sample.payload().to_bytes().into_owned();
                    let _ = to_deliverer.send(Command::Ack(key, bytes));
                }
            })
            .wait()
            .map_err(|e| declare_error("subscriber", &ack_key, e))?;
        subscribers.push(acks);
        let learner_key = keys::learner_alive(&fleet);
        let to_deliverer = commands.clone();
        let learner_watch = session
            .liveliness()
            .declare_subscriber(learner_key.clone())
            .history(true)
            .callback(move |sample: Sample| {
                let alive = sample.kind() == SampleKind::Put;
                let _ = to_deliverer.send(Command::Learner(alive));
                let _ = tx.send(Inbound::Liveliness {
                    key: sample.key_expr().as_str().to_string(),
                    alive,
                });
            })
            .wait()
            .map_err(|e| declare_error("liveliness subscriber", &learner_key, e))?;
        let publisher = |key: String| {
            session
                .declare_publisher(key.clone())
                // Reliable is the default reliability.
                .congestion_control(CongestionControl::Block)
                .wait()
                .map_err(|e| declare_error("publisher", &key, e))
        };
        let transitions = publisher(keys::transitions(&fleet, robot_id))?;
        let status = publisher(keys::robot_status(&fleet, robot_id))?;
        let alive_key = keys::robot_alive(&fleet, robot_id);
        let token = session
            .liveliness()
            .declare_token(alive_key.clone())
            .wait()
            .map_err(|e| declare_error("liveliness token", &alive_key, e))?;
        Ok(Self {
            session,
            fleet,
            robot_id,
            publishers: Some((transitions, status)),
            own_limits,
            outbox: Some(Outbox::memory(MEMORY_OUTBOX_BYTES)),
            deliverer: None,
            commands,
            pending_commands: Some(command_rx),
            shared: Arc::new(Mutex::new(DeliveryStats::default())),
            _subscribers: subscribers,
            _learner_watch: learner_watch,
            _token: token,
            inbox,
            backlog: VecDeque::new(),
            receiver,
            newest_weights: None,
            learner_alive: false,
            learner_seen: false,
            actor_version: 0,
            stats: LinkStats::default(),
        })
    }

    /// Keeps the transitions in the crash-safe spool of `config` instead of
    /// memory (before the link is first used); what a previous process left
    /// there is sent first (the learner drops what it already has).
    ///
    /// # Errors
    ///
    /// The [`SpoolError`] of a spool that cannot be opened.
    pub fn with_spool(mut self, config: SpoolConfig) -> Result<(Self, SpoolRecovery), SpoolError> {
        let (spool, recovery) = TransitionSpool::open(config)?;
        if self.outbox.is_some() {
            self.outbox = Some(Outbox::Disk(spool));
        }
        Ok((self, recovery))
    }

    /// Starts the deliverer thread (on first use).
    fn start_deliverer(&mut self) {
        let (Some((transitions, status)), Some(outbox), Some(commands)) = (
            self.publishers.take(),
            self.outbox.take(),
            self.pending_commands.take(),
        ) else {
            return;
        };
        let deliverer = Deliverer::new(DelivererParts {
            robot_id: self.robot_id,
            fleet: self.fleet.clone(),
            transitions,
            status,
            receiver: self.receiver.clone(),
            own_limits: self.own_limits,
            outbox,
            shared: Arc::clone(&self.shared),
        });
        let spawned = std::thread::Builder::new()
            .name(format!("selfi-robot-{}-delivery", self.robot_id))
            .spawn(move || deliverer.run(commands));
        match spawned {
            Ok(handle) => self.deliverer = Some(handle),
            Err(e) => tracing::error!(
                "robot {}: could not start the delivery thread: {e}",
                self.robot_id
            ),
        }
    }

    /// Stops the deliverer thread (the spool is `fsync`ed).
    fn stop_deliverer(&mut self) {
        let _ = self.commands.send(Command::Stop);
        if let Some(handle) = self.deliverer.take() {
            let _ = handle.join();
        }
    }

    /// Treats weights of `version` and older as already received (the
    /// robot's initial actor), so that they are dropped as stale.
    pub fn with_initial_version(mut self, version: u64) -> Self {
        self.newest_weights = Some(version);
        self.actor_version = version;
        self
    }

    /// Waits until the learner's liveliness token is there and both of
    /// this robot's publishers reach a subscriber, so that nothing sent
    /// from now on is lost to a learner that has not subscribed yet.
    ///
    /// # Errors
    ///
    /// [`ZenohLinkError::PeerAbsent`] after `timeout`.
    pub fn wait_for_learner(&mut self, timeout: Duration) -> Result<(), ZenohLinkError> {
        let deadline = Instant::now() + timeout;
        loop {
            self.drain_liveliness();
            let reached = self
                .publishers
                .as_ref()
                .is_none_or(|(t, s)| self.matching(t) && self.matching(s));
            if self.learner_alive && reached {
                return Ok(());
            }
            if Instant::now() >= deadline {
                return Err(ZenohLinkError::PeerAbsent {
                    peer: "learner",
                    fleet: self.fleet.to_string(),
                    seconds: timeout.as_secs_f32(),
                });
            }
            std::thread::sleep(Duration::from_millis(POLL_MS));
        }
    }

    /// Whether the learner's liveliness token is there now.
    pub fn learner_alive(&mut self) -> bool {
        self.drain_liveliness();
        self.learner_alive
    }

    /// Transitions the learner has not acknowledged receiving (queued while
    /// it is away, or in flight).
    pub fn unsent(&self) -> u64 {
        self.delivery().unacknowledged
    }

    /// Where delivery stands (as of the deliverer's last look).
    pub fn delivery(&self) -> DeliveryStats {
        self.shared.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Waits until the learner has acknowledged every transition and the
    /// newest status, at most `timeout`; returns the transitions still
    /// unacknowledged (0: all delivered). The spool is `fsync`ed first.
    pub fn deliver(&mut self, timeout: Duration) -> u64 {
        self.start_deliverer();
        let (reply, answer) = mpsc::channel();
        let deadline = Instant::now() + timeout;
        if self
            .commands
            .send(Command::Deliver(deadline, reply))
            .is_err()
        {
            return self.unsent();
        }
        answer
            .recv_timeout(timeout + Duration::from_secs(1))
            .unwrap_or_else(|_| self.unsent())
    }

    /// The robot id.
    pub fn robot_id(&self) -> u32 {
        self.robot_id
    }

    /// Stops the delivery thread (what is not delivered stays in the
    /// spool) and closes the session, first sending what is queued (Zenoh
    /// drains its queues on close).
    pub fn close(mut self) {
        self.stop_deliverer();
        let _ = self.session.close().wait();
    }

    fn matching(&self, publisher: &Publisher<'static>) -> bool {
        publisher
            .matching_status()
            .wait()
            .is_ok_and(|m| m.matching())
    }

    /// Moves every event into the backlog, applying liveliness changes.
    fn drain_liveliness(&mut self) {
        while let Ok(event) = self.inbox.try_recv() {
            self.note(&event);
            self.backlog.push_back(event);
        }
    }

    fn note(&mut self, event: &Inbound) {
        if let Inbound::Liveliness { alive, .. } = event {
            self.learner_alive = *alive;
            self.learner_seen |= *alive;
        }
    }

    /// A received event as a valid message; `None` if it was not one.
    fn accept(&mut self, event: Inbound) -> Option<LearnerMessage> {
        let (key, bytes) = match event {
            Inbound::Liveliness { .. } => return None,
            Inbound::Oversized { key, bytes } => {
                let max = self.receiver.wire_limits().max_message_bytes;
                self.refuse(&key, &WireError::TooLarge { bytes, max });
                return None;
            }
            Inbound::Message { key, bytes } => (key, bytes),
        };
        match self
            .receiver
            .learner_message(&key, &bytes, self.newest_weights)
        {
            Ok(decoded) => {
                if let LearnerMessage::Weights(w) = &decoded.message {
                    self.newest_weights = Some(w.weights.version);
                }
                self.stats.received += 1;
                Some(decoded.message)
            }
            Err(e) => {
                self.refuse(&key, &e);
                None
            }
        }
    }

    fn refuse(&mut self, key: &str, error: &WireError) {
        count_drop(&mut self.stats, "robot", key, error);
    }

    fn next_event(&mut self, deadline: Instant) -> Result<Option<Inbound>, LinkError> {
        if let Some(e) = self.backlog.pop_front() {
            return Ok(Some(e));
        }
        let left = deadline.saturating_duration_since(Instant::now());
        match self.inbox.recv_timeout(left) {
            Ok(e) => {
                self.note(&e);
                Ok(Some(e))
            }
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => Err(LinkError::Disconnected { peer: "learner" }),
        }
    }

    fn gone(&self) -> bool {
        self.learner_seen && !self.learner_alive
    }
}

/// Counts and logs a refused buffer.
pub(crate) fn count_drop(stats: &mut LinkStats, role: &'static str, key: &str, error: &WireError) {
    stats.dropped += 1;
    *stats
        .dropped_by_kind
        .entry(error.kind().to_string())
        .or_default() += 1;
    tracing::warn!(
        "{role}: dropped a bad message on `{}` ({error}); {} dropped so far",
        crate::excerpt::excerpt(key),
        stats.dropped
    );
}

impl RobotLink for ZenohRobotLink {
    fn send_transition(&mut self, transition: Transition) -> Result<(), LinkError> {
        self.start_deliverer();
        let message = RobotMessage::Transition(Box::new(TransitionMessage::new(transition)));
        let _ = self
            .commands
            .send(Command::Transition(Box::new(message), self.actor_version));
        self.stats.sent += 1;
        Ok(())
    }

    fn send_status(&mut self, status: RobotStatus) -> Result<(), LinkError> {
        self.start_deliverer();
        self.actor_version = status.actor_version;
        let _ = self.commands.send(Command::Status(status));
        self.stats.sent += 1;
        Ok(())
    }

    fn deliver_all(&mut self, timeout: Duration) -> u64 {
        self.deliver(timeout)
    }

    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<LearnerMessage>, LinkError> {
        let deadline = Instant::now() + timeout;
        loop {
            match self.next_event(deadline)? {
                Some(event) => {
                    if let Some(m) = self.accept(event) {
                        return Ok(Some(m));
                    }
                    if self.gone() && self.backlog.is_empty() {
                        return Err(LinkError::Disconnected { peer: "learner" });
                    }
                }
                None if self.gone() => return Err(LinkError::Disconnected { peer: "learner" }),
                None => return Ok(None),
            }
        }
    }

    fn poll(&mut self) -> Result<Vec<LearnerMessage>, LinkError> {
        self.drain_liveliness();
        let mut out = Vec::new();
        while let Some(event) = self.backlog.pop_front() {
            out.extend(self.accept(event));
        }
        if out.is_empty() && self.gone() {
            return Err(LinkError::Disconnected { peer: "learner" });
        }
        Ok(out)
    }

    fn stats(&self) -> &LinkStats {
        &self.stats
    }
}

impl Drop for ZenohRobotLink {
    fn drop(&mut self) {
        self.stop_deliverer();
    }
}
