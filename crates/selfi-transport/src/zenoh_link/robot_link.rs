//! A robot's end of the Zenoh link: publishes its transitions and status
//! on `selfi/<fleet>/<robot_id>/…`, receives the learner's weights and
//! status, and watches the learner's liveliness token.
//!
//! Sending never fails on the network: while no learner is there a message
//! has nobody to go to and is counted in [`ZenohRobotLink::unsent`] (the
//! robot keeps driving, SPEC S12); receiving reports
//! [`LinkError::Disconnected`] once a learner that was there has gone and
//! everything it sent has been read.

use std::collections::VecDeque;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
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

use crate::keys::{self, FleetName};
use crate::wire::{Envelope, encode_robot_message};
use crate::wire_error::WireError;
use crate::wire_receiver::WireReceiver;
use crate::zenoh_link::inbox::{Inbound, liveliness_callback, message_callback};
use crate::zenoh_link::zenoh_link_error::ZenohLinkError;
use crate::zenoh_link::zenoh_options::{ZenohOptions, open_session};

/// How often [`ZenohRobotLink::wait_for_learner`] looks again (ms).
const POLL_MS: u64 = 10;

/// The robot's end of a Zenoh link.
pub struct ZenohRobotLink {
    session: zenoh::Session,
    fleet: FleetName,
    robot_id: u32,
    transitions: Publisher<'static>,
    status: Publisher<'static>,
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
    transition_seq: u64,
    status_seq: u64,
    unsent: u64,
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
        let receiver = WireReceiver::at_robot(fleet.clone(), limits);
        let max = receiver.wire_limits().max_message_bytes;
        let (tx, inbox) = mpsc::channel();
        let mut subscribers = Vec::new();
        for key in [keys::actor(&fleet), keys::learner_status(&fleet)] {
            let s = session
                .declare_subscriber(key.clone())
                .callback(message_callback(tx.clone(), max))
                .wait()
                .map_err(|e| declare_error("subscriber", &key, e))?;
            subscribers.push(s);
        }
        let learner_key = keys::learner_alive(&fleet);
        let learner_watch = session
            .liveliness()
            .declare_subscriber(learner_key.clone())
            .history(true)
            .callback(liveliness_callback(tx))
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
            transitions,
            status,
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
            transition_seq: 0,
            status_seq: 0,
            unsent: 0,
            stats: LinkStats::default(),
        })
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
            if self.learner_alive && self.matching(&self.transitions) && self.matching(&self.status)
            {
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

    /// Messages sent while no learner was there (lost: the on-disk spool
    /// that would keep them is not built yet).
    pub fn unsent(&self) -> u64 {
        self.unsent
    }

    /// The robot id.
    pub fn robot_id(&self) -> u32 {
        self.robot_id
    }

    /// Closes the session, first sending what is queued (Zenoh drains its
    /// queues on close).
    pub fn close(self) {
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

    fn publish(&mut self, message: &RobotMessage) -> Result<(), LinkError> {
        let alive = self.learner_alive();
        let (publisher, sequence) = match message {
            RobotMessage::Transition(_) => (&self.transitions, &mut self.transition_seq),
            RobotMessage::Status(_) => (&self.status, &mut self.status_seq),
        };
        let envelope = Envelope::new(self.fleet.clone(), *sequence, self.actor_version);
        let bytes = match encode_robot_message(&envelope, message) {
            Ok(b) => b,
            Err(e) => {
                // A message this build cannot encode (another schema
                // version): the same as one the learner would refuse.
                tracing::warn!("robot {}: not sent: {e}", self.robot_id);
                return Ok(());
            }
        };
        *sequence += 1;
        if !alive {
            self.unsent += 1;
        }
        match publisher.put(bytes).wait() {
            Ok(()) => self.stats.sent += 1,
            Err(e) => {
                self.unsent += 1;
                tracing::warn!("robot {}: zenoh put failed: {e}", self.robot_id);
            }
        }
        Ok(())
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
        self.publish(&RobotMessage::Transition(Box::new(TransitionMessage::new(
            transition,
        ))))
    }

    fn send_status(&mut self, status: RobotStatus) -> Result<(), LinkError> {
        self.actor_version = status.actor_version;
        self.publish(&RobotMessage::Status(status))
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
