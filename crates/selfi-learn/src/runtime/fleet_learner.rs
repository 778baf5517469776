//! The learner of a fleet (SPEC S12): N robots, each its own process, one
//! learner. The update schedule counts the fleet's robot steps, and the
//! weights go to every robot (the link broadcasts them).
//!
//! - **Lock step** ([`FleetMode::LockStep`]): the learner processes fleet
//!   tick `t` once every robot has sent its status `steps = t` (or has
//!   finished before `t`). It then takes, robot by robot in increasing id,
//!   everything that robot sent up to that status, in its sending
//!   (sequence) order, into the buffer, and brings its updates to
//!   `U(sum over robots of min(t, final steps))`. Robots drive with
//!   [`crate::runtime::WeightSync::Scheduled`]: at step `n` a robot waits
//!   for tick `n - weight_latency_steps`. Every buffer, batch and weight is
//!   then a function of the seeds alone, however the processes are
//!   scheduled: a fleet run is bit-for-bit reproducible, and a one-robot
//!   run equals the in-process run of the same seed.
//! - **Free running** ([`FleetMode::FreeRunning`], the default for real
//!   robots): messages are taken as they arrive, each robot status moves
//!   the fleet's step count (the sum of every robot's latest `steps`) and
//!   the updates due with it; robots use the newest weights that arrived
//!   and never wait.
//!
//! Either way the learner stops when `robots` robots have reported
//! `finished`, then tells the link ([`LearnerLink::finish`]).
//!
//! **Delivery.** [`FleetProgress::transitions`] counts, per robot, the
//! transitions taken into the buffer; a link that can lose messages numbers
//! them the same way. In lock step they are acknowledged as durable after
//! every tick (the learner keeps no checkpoint); a free-running learner
//! with checkpoints acknowledges them after each checkpoint
//! ([`crate::runtime::learner_run`]), and resumes from a saved
//! [`FleetProgress`].

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use crate::runtime::learner_role::LearnerRole;
use crate::runtime::link::{LearnerLink, LinkError};
use crate::runtime::messages::{RobotMessage, RobotStatus};
use crate::runtime::runtime_error::RuntimeError;
use serde::{Deserialize, Serialize};

/// How the learner orders what a fleet sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FleetMode {
    /// Arrival order; robots never wait (default).
    #[default]
    FreeRunning,
    /// Fixed points in (robot id, sequence) order; bit-for-bit reproducible.
    LockStep,
}

/// The fleet a learner serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FleetConfig {
    /// Robots to wait for; the run ends when this many have finished
    /// (default: `1`).
    pub robots: std::num::NonZeroUsize,
    /// Ordering (default: [`FleetMode::FreeRunning`]).
    pub mode: FleetMode,
}

impl Default for FleetConfig {
    fn default() -> Self {
        Self {
            robots: std::num::NonZeroUsize::MIN,
            mode: FleetMode::default(),
        }
    }
}

/// Where the fleet is, after each processed tick.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FleetProgress {
    /// Robots that sent anything, by id, with their latest `steps`.
    pub robots: BTreeMap<u32, u64>,
    /// Robots that reported `finished`.
    pub finished: usize,
    /// `steps` of each robot's `finished` status, by id.
    #[serde(default)]
    pub finished_at: BTreeMap<u32, u64>,
    /// Transitions of each robot taken into the buffer, by id.
    #[serde(default)]
    pub transitions: BTreeMap<u32, u64>,
    /// The learner's tick (lock step: every robot's step; free running:
    /// the fleet's step count).
    pub tick: u64,
    /// Robot steps of the whole fleet.
    pub fleet_steps: u64,
    /// Transitions from robots other than the first `robots` ids (dropped).
    pub ignored: u64,
}

/// One robot's messages in lock step.
#[derive(Debug, Default)]
struct RobotQueue {
    messages: VecDeque<RobotMessage>,
    /// Latest status `steps` received.
    latest: Option<u64>,
    /// `steps` of its `finished` status, once received.
    finished_at: Option<u64>,
    /// `steps` of its last processed status.
    processed: Option<u64>,
}

impl RobotQueue {
    /// Whether tick `t` can be processed for this robot.
    fn ready(&self, t: u64) -> bool {
        self.finished_at.is_some_and(|f| f < t) || self.latest.is_some_and(|s| s >= t)
    }

    /// Robot steps this robot contributes at tick `t`.
    fn steps_at(&self, t: u64) -> u64 {
        self.finished_at.map_or(t, |f| f.min(t))
    }
}

/// Runs the fleet learner until `fleet.robots` robots have finished;
/// `after_tick` sees every processed tick.
///
/// # Errors
///
/// A [`RuntimeError`] from the role or the link, or
/// [`RuntimeError::RobotSilent`] when no message came for
/// `timeout_s` of wall time.
pub fn run_fleet_learner<L: LearnerLink>(
    learner: &mut LearnerRole<L>,
    fleet: FleetConfig,
    timeout_s: f32,
    after_tick: &mut dyn FnMut(&mut LearnerRole<L>, &FleetProgress),
) -> Result<FleetProgress, RuntimeError> {
    resume_fleet_learner(learner, fleet, timeout_s, None, after_tick)
}

/// [`run_fleet_learner`] from `resumed`, the progress a free-running
/// learner saved in its checkpoint (`None`: from the start).
///
/// # Errors
///
/// As [`run_fleet_learner`]; [`RuntimeError::Resume`] for a lock-step
/// learner given a saved progress.
pub fn resume_fleet_learner<L: LearnerLink>(
    learner: &mut LearnerRole<L>,
    fleet: FleetConfig,
    timeout_s: f32,
    resumed: Option<FleetProgress>,
    after_tick: &mut dyn FnMut(&mut LearnerRole<L>, &FleetProgress),
) -> Result<FleetProgress, RuntimeError> {
    let end = match (fleet.mode, resumed) {
        (FleetMode::LockStep, None) => lock_step(learner, fleet, timeout_s, after_tick),
        (FleetMode::LockStep, Some(_)) => Err(RuntimeError::Resume(
            "a lock-step learner cannot resume (it keeps no checkpoint): start the fleet again"
                .into(),
        )),
        (FleetMode::FreeRunning, resumed) => {
            if let Some(p) = &resumed {
                learner.link_mut().resume_delivery(&p.transitions);
            }
            free_running(learner, fleet, timeout_s, resumed, after_tick)
        }
    }?;
    learner.link_mut().finish();
    Ok(end)
}

/// The next message. Every robot being gone is not an error here: a robot
/// process that restarts (or a network that heals) comes back, so the
/// learner waits up to `timeout_s` for the next message either way.
fn receive<L: LearnerLink>(
    learner: &mut LearnerRole<L>,
    timeout_s: f32,
    last_tick: Option<u64>,
) -> Result<RobotMessage, RuntimeError> {
    let deadline = Instant::now() + Duration::from_secs_f32(timeout_s);
    let mut warned = false;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(RuntimeError::RobotSilent {
                last_tick,
                seconds: timeout_s,
            });
        }
        match learner.link_mut().recv_timeout(left) {
            Ok(Some(m)) => return Ok(m),
            Ok(None) => {}
            Err(LinkError::Disconnected { .. }) => {
                if !warned {
                    tracing::warn!(
                        "learner: every robot is gone; waiting up to {timeout_s} s for one to come back"
                    );
                    warned = true;
                }
                std::thread::sleep(Duration::from_millis(100).min(left));
            }
        }
    }
}

fn robot_of(message: &RobotMessage) -> u32 {
    match message {
        RobotMessage::Transition(t) => t.transition.robot_id,
        RobotMessage::Status(s) => s.robot_id,
    }
}

fn lock_step<L: LearnerLink>(
    learner: &mut LearnerRole<L>,
    fleet: FleetConfig,
    timeout_s: f32,
    after_tick: &mut dyn FnMut(&mut LearnerRole<L>, &FleetProgress),
) -> Result<FleetProgress, RuntimeError> {
    let n = fleet.robots.get();
    let mut queues: BTreeMap<u32, RobotQueue> = BTreeMap::new();
    let mut progress = FleetProgress::default();
    let mut t = 0u64;
    loop {
        while queues.len() < n || !queues.values().all(|q| q.ready(t)) {
            let last = t.checked_sub(1);
            let message = receive(learner, timeout_s, last)?;
            let id = robot_of(&message);
            if !queues.contains_key(&id) && queues.len() == n {
                progress.ignored += 1;
                tracing::warn!(
                    "learner: ignored a message of robot {id}: the fleet is robots {:?} (--robots {n})",
                    queues.keys().collect::<Vec<_>>()
                );
                continue;
            }
            let q = queues.entry(id).or_default();
            if let RobotMessage::Status(s) = &message {
                q.latest = Some(s.steps);
                if s.finished {
                    q.finished_at = Some(s.steps);
                }
            }
            q.messages.push_back(message);
        }
        let mut statuses: Vec<RobotStatus> = Vec::new();
        for q in queues.values_mut() {
            if q.finished_at.is_some_and(|f| f < t) {
                continue;
            }
            // Everything up to and including the last status of a step <= t.
            let end = q
                .messages
                .iter()
                .rposition(|m| matches!(m, RobotMessage::Status(s) if s.steps <= t))
                .map_or(0, |i| i + 1);
            for m in q.messages.drain(..end) {
                match m {
                    RobotMessage::Transition(m) => {
                        *progress
                            .transitions
                            .entry(m.transition.robot_id)
                            .or_default() += 1;
                        learner.buffer_mut().push(m.transition);
                    }
                    RobotMessage::Status(s) => {
                        q.processed = Some(s.steps);
                        statuses.push(s);
                    }
                }
            }
        }
        let fleet_steps = queues.values().map(|q| q.steps_at(t)).sum();
        learner.on_fleet_tick(t, fleet_steps)?;
        progress.tick = t;
        progress.fleet_steps = fleet_steps;
        progress.robots = queues
            .iter()
            .map(|(id, q)| (*id, q.latest.unwrap_or_default()))
            .collect();
        progress.finished = queues.values().filter(|q| q.finished_at.is_some()).count();
        progress.finished_at = queues
            .iter()
            .filter_map(|(id, q)| q.finished_at.map(|f| (*id, f)))
            .collect();
        learner
            .link_mut()
            .acknowledge_durable(&progress.transitions);
        after_tick(learner, &progress);
        let all_done = queues
            .values()
            .all(|q| q.finished_at.is_some_and(|f| f <= t));
        if all_done {
            return Ok(progress);
        }
        t += 1;
    }
}

fn free_running<L: LearnerLink>(
    learner: &mut LearnerRole<L>,
    fleet: FleetConfig,
    timeout_s: f32,
    resumed: Option<FleetProgress>,
    after_tick: &mut dyn FnMut(&mut LearnerRole<L>, &FleetProgress),
) -> Result<FleetProgress, RuntimeError> {
    let n = fleet.robots.get();
    let mut progress = resumed.unwrap_or_default();
    if progress.finished_at.len() >= n {
        return Ok(progress);
    }
    loop {
        let last = (!progress.robots.is_empty()).then_some(progress.tick);
        match receive(learner, timeout_s, last)? {
            RobotMessage::Transition(m) => {
                *progress
                    .transitions
                    .entry(m.transition.robot_id)
                    .or_default() += 1;
                learner.buffer_mut().push(m.transition);
            }
            RobotMessage::Status(s) => {
                let steps = progress.robots.entry(s.robot_id).or_default();
                *steps = (*steps).max(s.steps);
                if s.finished {
                    progress.finished_at.insert(s.robot_id, s.steps);
                }
                let fleet_steps = progress.robots.values().sum();
                learner.on_fleet_tick(fleet_steps, fleet_steps)?;
                progress.tick = fleet_steps;
                progress.fleet_steps = fleet_steps;
                progress.finished = progress.finished_at.len();
                after_tick(learner, &progress);
                if progress.finished >= n {
                    return Ok(progress);
                }
            }
        }
    }
}
