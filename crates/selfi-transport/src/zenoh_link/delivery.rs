//! The robot side of the delivery protocol of [`crate::ack`], on its own
//! thread: it owns the robot's [`Outbox`] and its two publishers, takes the
//! robot's transitions and statuses from the link, the learner's
//! acknowledgements and liveliness changes from Zenoh's callbacks, and
//! publishes whatever is due whenever it is in sync with a live learner —
//! so delivery goes on while the robot's control loop is busy, and a
//! learner that is slow to read never blocks the robot.
//!
//! Numbering: the deliverer gives each transition a link index (its spool
//! record index) and publishes it under the wire sequence number
//! `index − offset`; `offset` is fixed when the deliverer gets into sync
//! (see [`Deliverer::resync`]) and is almost always 0.

use std::collections::VecDeque;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use selfi_learn::runtime::{LinkStats, RobotMessage, RobotStatus};
use zenoh::Wait;
use zenoh::pubsub::Publisher;

use crate::ack::TransitionAck;
use crate::keys::FleetName;
use crate::wire::{Envelope, decode_robot_message, encode_robot_message};
use crate::wire_error::WireError;
use crate::wire_limits::WireLimits;
use crate::wire_receiver::WireReceiver;
use crate::zenoh_link::outbox::Outbox;
use crate::zenoh_link::robot_link::count_drop;

/// How often the deliverer looks at its outbox without news (ms).
const TICK_MS: u64 = 20;

/// Acknowledgements that do not move while transitions are outstanding
/// for this long make the deliverer go back and publish them again (s).
const STALL_S: f32 = 5.0;

/// Statuses kept while they cannot be published; past this the oldest go
/// (only the newest matters to a free-running learner, and a lock-step
/// robot waits for its learner long before this).
const MAX_PENDING_STATUSES: usize = 10_000;

/// Where the delivery of one robot's transitions stands.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DeliveryStats {
    /// Transitions produced (appended to the outbox).
    pub produced: u64,
    /// Publications of transitions, first sends and resends together.
    pub published: u64,
    /// Times the robot went back to the learner's next expected transition.
    pub resyncs: u64,
    /// Transitions dropped from the outbox past its bound before the
    /// learner had them (lost).
    pub lost: u64,
    /// Transitions the learner has not yet acknowledged receiving.
    pub unacknowledged: u64,
    /// Transitions kept until the learner makes them durable.
    pub kept: u64,
    /// Whether the robot is in sync with a live learner.
    pub in_sync: bool,
    /// Acknowledgements refused (bad buffers on the robot's ack key).
    pub acks_dropped: u64,
}

/// What the link and Zenoh's callbacks tell the deliverer.
#[derive(Debug)]
pub(crate) enum Command {
    /// A transition, with the version of the actor that chose its plan.
    Transition(Box<RobotMessage>, u64),
    /// The newest status.
    Status(RobotStatus),
    /// A buffer on the robot's ack key.
    Ack(String, Vec<u8>),
    /// The learner's liveliness token came or went.
    Learner(bool),
    /// Answer with the transitions still unacknowledged once everything is
    /// acknowledged, or at the deadline.
    Deliver(Instant, Sender<u64>),
    /// Stop (the link is closing).
    Stop,
}

/// The deliverer's state (see the module docs).
pub(crate) struct Deliverer {
    robot_id: u32,
    fleet: FleetName,
    transitions: Publisher<'static>,
    status: Publisher<'static>,
    receiver: WireReceiver,
    own_limits: WireLimits,
    outbox: Outbox,
    /// The outbox held records when the process started (a recovered spool).
    recovered: bool,
    next_index: Option<u64>,
    send_from: u64,
    offset: i64,
    learner_alive: bool,
    in_sync: bool,
    synced_ever: bool,
    incarnation: Option<u64>,
    last_ack: Option<TransitionAck>,
    last_progress: Instant,
    status_seq: u64,
    /// Statuses to publish, each after the transitions below its index
    /// (the order the robot sent them in, which lock step relies on).
    pending_status: VecDeque<(u64, RobotStatus)>,
    last_status_seq: Option<u64>,
    /// The last status published and the transition index it followed.
    sent_status: Option<(u64, RobotStatus)>,
    waiting: Vec<(Instant, Sender<u64>)>,
    stats: DeliveryStats,
    ack_stats: LinkStats,
    shared: Arc<Mutex<DeliveryStats>>,
}

impl std::fmt::Debug for Deliverer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Deliverer")
            .field("robot_id", &self.robot_id)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// The publishers and receivers a deliverer needs.
pub(crate) struct DelivererParts {
    pub robot_id: u32,
    pub fleet: FleetName,
    pub transitions: Publisher<'static>,
    pub status: Publisher<'static>,
    pub receiver: WireReceiver,
    pub own_limits: WireLimits,
    pub outbox: Outbox,
    pub shared: Arc<Mutex<DeliveryStats>>,
}

impl Deliverer {
    pub(crate) fn new(parts: DelivererParts) -> Self {
        let next_index = parts.outbox.next_index();
        let send_from = parts.outbox.first_index().or(next_index).unwrap_or(0);
        let recovered = !parts.outbox.is_empty();
        let mut d = Self {
            robot_id: parts.robot_id,
            fleet: parts.fleet,
            transitions: parts.transitions,
            status: parts.status,
            receiver: parts.receiver,
            own_limits: parts.own_limits,
            outbox: parts.outbox,
            recovered,
            next_index,
            send_from,
            offset: 0,
            learner_alive: false,
            in_sync: false,
            synced_ever: false,
            incarnation: None,
            last_ack: None,
            last_progress: Instant::now(),
            status_seq: 0,
            pending_status: VecDeque::new(),
            last_status_seq: None,
            sent_status: None,
            waiting: Vec::new(),
            stats: DeliveryStats::default(),
            ack_stats: LinkStats::default(),
            shared: parts.shared,
        };
        d.publish_stats();
        d
    }

    /// Runs until [`Command::Stop`] or until every sender is gone.
    pub(crate) fn run(mut self, commands: Receiver<Command>) {
        loop {
            match commands.recv_timeout(Duration::from_millis(TICK_MS)) {
                Ok(Command::Stop) | Err(RecvTimeoutError::Disconnected) => break,
                Ok(c) => self.handle(c),
                Err(RecvTimeoutError::Timeout) => {}
            }
            while let Ok(c) = commands.try_recv() {
                if matches!(c, Command::Stop) {
                    self.finish();
                    return;
                }
                self.handle(c);
            }
            self.flush();
            self.answer_waiting();
            self.publish_stats();
        }
        self.finish();
    }

    fn finish(&mut self) {
        if let Err(e) = self.outbox.sync() {
            tracing::warn!("robot {}: {e}", self.robot_id);
        }
        let left = self.unacknowledged();
        for (_, reply) in self.waiting.drain(..) {
            let _ = reply.send(left);
        }
        self.publish_stats();
    }

    fn handle(&mut self, command: Command) {
        match command {
            Command::Transition(message, actor_version) => self.push(&message, actor_version),
            Command::Status(status) => {
                if self.pending_status.len() >= MAX_PENDING_STATUSES {
                    self.pending_status.pop_front();
                }
                let at = self.next_index.unwrap_or(0);
                self.pending_status.push_back((at, status));
            }
            Command::Ack(key, bytes) => match self.receiver.transition_ack(&key, &bytes) {
                Ok(decoded) if decoded.header.robot_id == Some(self.robot_id) => {
                    self.on_ack(decoded.message);
                }
                Ok(_) => {}
                Err(e) => {
                    count_drop(&mut self.ack_stats, "robot", &key, &e);
                    self.stats.acks_dropped = self.ack_stats.dropped;
                }
            },
            Command::Learner(alive) => {
                if !alive && self.in_sync {
                    tracing::info!(
                        "robot {}: the learner is gone: keeping transitions until it is back",
                        self.robot_id
                    );
                    self.in_sync = false;
                }
                self.learner_alive = alive;
            }
            Command::Deliver(deadline, reply) => {
                if let Err(e) = self.outbox.sync() {
                    tracing::warn!("robot {}: {e}", self.robot_id);
                }
                self.waiting.push((deadline, reply));
            }
            Command::Stop => {}
        }
    }

    /// The link index of wire sequence number `sequence`.
    fn index_of(&self, sequence: u64) -> u64 {
        u64::try_from(i128::from(sequence) + i128::from(self.offset)).unwrap_or(0)
    }

    fn unacknowledged(&self) -> u64 {
        let next = self.next_index.unwrap_or(0);
        let acked = self
            .last_ack
            .filter(|_| self.synced_ever)
            .map_or(self.outbox.first_index().unwrap_or(next), |a| {
                self.index_of(a.next_transition)
            });
        next.saturating_sub(acked)
    }

    fn status_delivered(&self) -> bool {
        match (self.last_status_seq, self.last_ack) {
            _ if !self.pending_status.is_empty() => false,
            (None, _) => true,
            (Some(s), Some(a)) => a.next_status > s,
            (Some(_), None) => false,
        }
    }

    fn answer_waiting(&mut self) {
        if self.waiting.is_empty() {
            return;
        }
        let left = self.unacknowledged();
        let done = left == 0 && self.status_delivered();
        let now = Instant::now();
        self.waiting.retain(|(deadline, reply)| {
            if done || now >= *deadline {
                let _ = reply.send(left);
                false
            } else {
                true
            }
        });
    }

    fn publish_stats(&mut self) {
        self.stats.unacknowledged = self.unacknowledged();
        self.stats.kept = self.outbox.len() as u64;
        self.stats.lost = self.outbox.dropped_past_bound();
        self.stats.in_sync = self.in_sync && self.learner_alive;
        if let Ok(mut s) = self.shared.lock() {
            *s = self.stats.clone();
        }
    }

    fn on_ack(&mut self, ack: TransitionAck) {
        let new_learner = self.incarnation != Some(ack.incarnation);
        if !self.in_sync || new_learner || ack.resend {
            self.resync(ack);
        } else {
            let moved = self
                .last_ack
                .is_none_or(|a| a.next_transition != ack.next_transition);
            let outstanding = self.send_from > self.index_of(ack.next_transition);
            if moved || !outstanding {
                self.last_progress = Instant::now();
                self.last_ack = Some(ack);
            } else if self.last_progress.elapsed().as_secs_f32() > STALL_S {
                tracing::warn!(
                    "robot {}: the learner's acknowledgements stalled at transition {}: sending again from there",
                    self.robot_id,
                    ack.next_transition
                );
                self.resync(ack);
            } else {
                self.last_ack = Some(ack);
            }
        }
        let durable = self.index_of(ack.durable_transition.min(ack.next_transition));
        if let Err(e) = self.outbox.release_below(durable) {
            tracing::warn!("robot {}: {e}", self.robot_id);
        }
    }

    /// Goes back to the learner's next expected transition `N`: publishes
    /// again from the record that maps to it. A process that starts
    /// without records numbers its first record `N` (it continues its
    /// id's numbering); otherwise, if the learner expects more than this
    /// process ever produced, new records continue from `N`, and if what it
    /// lacks is no longer kept (past the bound), the oldest kept record
    /// becomes `N`.
    fn resync(&mut self, ack: TransitionAck) {
        let n = i128::from(ack.next_transition);
        let next = self.next_index.unwrap_or(ack.next_transition);
        let first = self.outbox.first_index().unwrap_or(next);
        let (from, offset) = if !self.synced_ever && !self.recovered {
            (first, i128::from(first) - n)
        } else {
            let want = n + i128::from(self.offset);
            if want > i128::from(next) {
                (next, i128::from(next) - n)
            } else if want < i128::from(first) {
                (first, i128::from(first) - n)
            } else {
                (
                    u64::try_from(want).unwrap_or(first),
                    i128::from(self.offset),
                )
            }
        };
        self.offset = i64::try_from(offset).unwrap_or(0);
        self.next_index = Some(next);
        self.send_from = from;
        self.status_seq = self.status_seq.max(ack.next_status);
        if self.pending_status.is_empty()
            && let Some(sent) = self.sent_status.clone()
        {
            // The learner may have missed the newest status: send it again.
            self.pending_status.push_back(sent);
        }
        if self.synced_ever {
            tracing::info!(
                "robot {}: in sync with the learner again: sending from its transition {}",
                self.robot_id,
                ack.next_transition
            );
        }
        self.in_sync = true;
        self.synced_ever = true;
        self.incarnation = Some(ack.incarnation);
        self.last_ack = Some(ack);
        self.last_progress = Instant::now();
        self.stats.resyncs += 1;
    }

    /// Publishes what is due, in the order the robot sent it: the
    /// transitions from `send_from`, each pending status after the
    /// transitions before it (only while in sync with a live learner).
    fn flush(&mut self) {
        if !(self.in_sync && self.learner_alive) {
            return;
        }
        let next = self.next_index.unwrap_or(0);
        loop {
            let until = self
                .pending_status
                .front()
                .map_or(next, |(at, _)| (*at).min(next));
            if !self.publish_transitions(until) {
                return;
            }
            match self.pending_status.pop_front() {
                Some(status) => {
                    if !self.publish_status(status) {
                        return;
                    }
                }
                None => return,
            }
        }
    }

    /// Publishes transitions `send_from..until`; `false` if Zenoh refused one.
    fn publish_transitions(&mut self, until: u64) -> bool {
        while self.send_from < until {
            let index = self.send_from;
            match self.wire_bytes(index) {
                Ok(Some(bytes)) => {
                    if let Err(e) = self.transitions.put(bytes).wait() {
                        tracing::warn!("robot {}: zenoh put failed: {e}", self.robot_id);
                        self.in_sync = false;
                        return false;
                    }
                    self.stats.published += 1;
                }
                Ok(None) => {}
                Err(e) => {
                    tracing::warn!("robot {}: transition {index} not sent: {e}", self.robot_id);
                }
            }
            self.send_from += 1;
        }
        true
    }

    /// Publishes a status; `false` (and it stays first in line) if Zenoh refused it.
    fn publish_status(&mut self, (at, status): (u64, RobotStatus)) -> bool {
        let envelope = Envelope::new(self.fleet.clone(), self.status_seq, status.actor_version);
        let message = RobotMessage::Status(status.clone());
        match encode_robot_message(&envelope, &message) {
            Ok(bytes) => match self.status.put(bytes).wait() {
                Ok(()) => {
                    self.last_status_seq = Some(self.status_seq);
                    self.status_seq += 1;
                    self.sent_status = Some((at, status));
                    true
                }
                Err(e) => {
                    tracing::warn!("robot {}: zenoh put failed: {e}", self.robot_id);
                    self.pending_status.push_front((at, status));
                    self.in_sync = false;
                    false
                }
            },
            Err(e) => {
                tracing::warn!("robot {}: status not sent: {e}", self.robot_id);
                true
            }
        }
    }

    /// The buffer of transition `index` under its wire sequence number.
    fn wire_bytes(&self, index: u64) -> Result<Option<Vec<u8>>, WireError> {
        let Some(bytes) = self.outbox.read(index).map_err(|e| WireError::Encode {
            reason: e.to_string(),
        })?
        else {
            return Ok(None);
        };
        if self.offset == 0 {
            return Ok(Some(bytes));
        }
        // Renumbered (see `resync`): the same message under its new number.
        let decoded = decode_robot_message(&bytes, &self.own_limits)?;
        let sequence = u64::try_from(i128::from(index) - i128::from(self.offset)).unwrap_or(0);
        let envelope = Envelope::new(self.fleet.clone(), sequence, decoded.header.policy_version);
        encode_robot_message(&envelope, &decoded.message).map(Some)
    }

    fn push(&mut self, message: &RobotMessage, actor_version: u64) {
        let index = *self.next_index.get_or_insert(0);
        let envelope = Envelope::new(self.fleet.clone(), index, actor_version);
        let bytes = match encode_robot_message(&envelope, message) {
            Ok(b) => b,
            Err(e) => {
                // A message this build cannot encode (another schema
                // version): the same as one the learner would refuse.
                tracing::warn!("robot {}: not sent: {e}", self.robot_id);
                return;
            }
        };
        if let Err(e) = self.outbox.append(index, bytes) {
            tracing::warn!("robot {}: transition {index} lost: {e}", self.robot_id);
            return;
        }
        self.next_index = Some(index + 1);
        self.stats.produced += 1;
    }
}
