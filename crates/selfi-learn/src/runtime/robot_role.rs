//! The robot role (SPEC S1.2, S8): drive with the current actor, explore,
//! and stream transitions with cached features to the learner; swap to new
//! actor weights between control steps.
//!
//! The role plugs into the one episode loop of the harness,
//! [`selfi_eval::run_episode`], through two thin adapters over one
//! `RefCell<RobotRole>`: [`RobotController`] (a [`Controller`]: acts at
//! autonomous steps) and [`RobotObserver`] (an [`EpisodeObserver`]: sees
//! every step, teleoperated ones included, and builds its transition).
//!
//! **Per control step `n`** (order matters for determinism):
//! 1. push the frame into the [`ObservationStack`] and compute the frozen
//!    encoder's feature `g_phi(s_n)` — once per frame, every frame;
//! 2. complete the pending transition of step `n - 1` with
//!    `next_features = g_phi(s_n)` and send it;
//! 3. send the [`RobotStatus`] tick `steps = n`;
//! 4. synchronise weights (see [`crate::runtime::update_schedule`]): wait
//!    until the learner has processed tick `n - latency` and swap to the
//!    newest weights published at or before it;
//! 5. at a checkpoint step, hand a [`RobotSnapshot`] to the checkpointer;
//! 6. autonomous step: plan `tau = pi(g_phi(s_n), a_{n-1}, r_r)` (a
//!    residual policy: `clip(pi_base(.)_0 + pi_RL(.))`,
//!    [`crate::residual_policy`]), add
//!    Gaussian noise to the first action only, clamp it to the bounds,
//!    execute it (the harness steps the robot);
//! 7. after the step: the transition `(s_n, tau_n, r_n)` with the online
//!    reward (SPEC S8: goal of `s_n`, executed command, events and
//!    detections of the next observation), the harness's flags (truncated at
//!    an intervention or at the end, never terminated) and the objective
//!    inputs of `s_n` waits for step `n + 1`'s feature.
//!
//! Teleoperated steps (SPEC S2.7) run 1–5 too but are not streamed unless
//! [`RobotConfig::stream_teleoperated`]; the step at which an intervention
//! fires is streamed, truncated and flagged `intervention`. The last step of
//! the run has no next feature (the loop ends before the navigation stack
//! sees the last observation) and is not streamed.
//!
//! **Exploration noise** of step `n` is drawn from `ChaCha8Rng` seeded with
//! the run seed, stream `n`: a function of `(seed, n)` alone, so it needs no
//! saved RNG position and a resumed run draws the same noise.
//!
//! **Resume.** A resumed robot replays the logged actions of the
//! autonomous steps before the checkpoint through the same episode loop (the
//! simulator, the navigation stack and the teleoperator are deterministic),
//! rebuilding the frame history without encoding or sending anything, then
//! continues live from the checkpoint's step.

use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::Sender;
use std::time::Duration;

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use selfi_core::constants::{FOOTPRINT_RADIUS, HORIZON};
use selfi_core::{Action, ActionBounds, Pose2};
use selfi_eval::episode::{EpisodeObserver, StepContext};
use selfi_nav::{ControlInput, Controller, OnlineReward, OnlineRewardConfig};
use serde::{Deserialize, Serialize};

use crate::actor::Actor;
use crate::encoder::{Encoder, images_to_input};
use crate::learn_error::LearnError;
use crate::objective::ObjectiveSample;
use crate::observation_stack::ObservationStack;
use crate::online::{ActorWeights, Transition, TransitionSource};
use crate::policy::{Policy, PolicyConfig};
use crate::residual_policy::policy_actions;
use crate::runtime::link::{LinkError, RobotLink};
use crate::runtime::message_validation::Rejection;
use crate::runtime::messages::{LearnerMessage, RobotStatus, SCHEMA_VERSION, WeightsMessage};
use crate::runtime::runtime_error::RuntimeError;
use crate::runtime::update_schedule::UpdateSchedule;

/// Settings of the robot role.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Robot id in messages (default: `0`, the embedded simulator).
    pub robot_id: u32,
    /// Standard deviation of the Gaussian exploration noise on the executed
    /// linear velocity (default: `0.1` m/s, twice the actuator's 0.05 m/s
    /// dead zone and a fifth of the command range; the paper gives no value,
    /// and TD3's `0.1 x` the largest command equals the dead zone, so most
    /// of its draws are lost in the actuator's lag; docs/design-choices.md).
    pub exploration_std_v: f32,
    /// Standard deviation of the Gaussian exploration noise on the executed
    /// angular velocity (default: `0.3` rad/s, three times the 0.1 rad/s
    /// dead zone, 15 % of the command range).
    pub exploration_std_omega: f32,
    /// Robot-radius input `r_r` of the actor (default: `0.5` m, [`FOOTPRINT_RADIUS`]).
    pub robot_radius: f32,
    /// Also stream teleoperated steps, flagged `intervention` (default:
    /// `false`: they are not used for RL updates, SPEC S2.7).
    pub stream_teleoperated: bool,
    /// Constants of the online reward (SPEC S8).
    pub reward: OnlineRewardConfig,
    /// How long the robot waits for the learner at a synchronisation point
    /// before giving up (default: `600.0` s of wall time).
    pub sync_timeout_s: f32,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            robot_id: 0,
            exploration_std_v: 0.1,
            exploration_std_omega: 0.3,
            robot_radius: FOOTPRINT_RADIUS,
            stream_teleoperated: false,
            reward: OnlineRewardConfig::default(),
            sync_timeout_s: 600.0,
        }
    }
}

impl RobotConfig {
    /// Checks the values; the error names the field.
    ///
    /// # Errors
    ///
    /// A message naming the offending field.
    pub fn validate(&self) -> Result<(), String> {
        for (v, field) in [
            (self.exploration_std_v, "robot.exploration_std_v"),
            (self.exploration_std_omega, "robot.exploration_std_omega"),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{field}: must be finite and >= 0 (got {v})"));
            }
        }
        if !(self.robot_radius.is_finite() && self.robot_radius > 0.0) {
            return Err(format!(
                "robot.robot_radius: must be > 0 m (got {})",
                self.robot_radius
            ));
        }
        if !(self.sync_timeout_s.is_finite() && self.sync_timeout_s > 0.0) {
            return Err(format!(
                "robot.sync_timeout_s: must be > 0 s (got {})",
                self.sync_timeout_s
            ));
        }
        self.reward
            .validate()
            .map_err(|e| format!("robot.reward: {e}"))
    }
}

/// How the robot picks up new weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightSync {
    /// The deterministic schedule: wait at every step for the learner's tick
    /// `n - weight_latency_steps` (see [`crate::runtime::update_schedule`]).
    Scheduled(UpdateSchedule),
    /// Use whatever has arrived (a networked deployment): never wait, keep
    /// driving with the last good weights if the learner goes away.
    Newest,
}

/// One change of the actor the robot drives with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct VersionSwap {
    /// First control step driven with the new actor.
    pub step: u64,
    /// Its version.
    pub version: u64,
}

/// Counters of the robot role.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RobotStats {
    /// Transitions sent.
    pub transitions_sent: u64,
    /// Teleoperated steps not streamed.
    pub teleoperated_not_streamed: u64,
    /// Steps without a next feature (end of the run), not streamed.
    pub without_next_state: u64,
    /// Weights received but unusable (not loadable into the actor).
    pub weights_rejected: u64,
}

/// Everything the robot needs to continue bit-for-bit from control step
/// `steps` (see the module doc, "Resume").
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSnapshot {
    /// Control steps completed; the resumed robot continues with this step.
    pub steps: u64,
    /// The run is over (the snapshot of the end of training).
    pub finished: bool,
    /// The actor the robot drives with.
    pub actor: ActorWeights,
    /// Weights received but not yet due.
    pub queued: Vec<WeightsMessage>,
    /// The last learner tick known to be processed.
    pub learner_processed: Option<u64>,
    /// Executed commands of the autonomous steps, in order.
    pub actions: Vec<[f32; 2]>,
    /// Counters.
    pub stats: RobotStats,
    /// Actor changes so far.
    pub swaps: Vec<VersionSwap>,
}

/// What the current step computed before acting.
#[derive(Debug, Clone)]
struct CurrentStep {
    step: u64,
    /// `None` while replaying.
    live: Option<LiveStep>,
}

#[derive(Debug, Clone)]
struct LiveStep {
    features: Vec<f32>,
    plan: [[f32; 2]; HORIZON],
    objective: ObjectiveSample,
    prev_action: [f32; 2],
    local_goal: Pose2,
}

#[derive(Debug, Clone)]
struct Replay {
    actions: Vec<[f32; 2]>,
    cursor: usize,
    until: u64,
}

/// Payload of the unwind that aborts the episode loop when the robot role
/// fails (the harness's loop has no other way out; the error is kept in
/// the role, see [`RobotRole::take_failure`]).
#[derive(Debug)]
pub struct EpisodeAborted;

/// The robot role over a [`RobotLink`].
#[derive(Debug)]
pub struct RobotRole<L: RobotLink> {
    link: L,
    config: RobotConfig,
    sync: WeightSync,
    seed: u64,
    device: Device,
    policy_config: PolicyConfig,
    encoder: Encoder,
    actor: Actor,
    /// A residual policy's frozen base (fixed for the run; only `actor` is swapped).
    base: Option<Actor>,
    bounds: ActionBounds,
    reward: OnlineReward,
    stack: ObservationStack,
    actor_weights: Option<ActorWeights>,
    actor_version: u64,
    queued: Vec<WeightsMessage>,
    learner_processed: Option<u64>,
    current: Option<CurrentStep>,
    pending: Option<Transition>,
    steps_done: u64,
    episode: u64,
    laps: u32,
    interventions: u32,
    robot_time: f32,
    actions: Vec<[f32; 2]>,
    replay: Option<Replay>,
    resume_step: Option<u64>,
    stats: RobotStats,
    swaps: Vec<VersionSwap>,
    checkpoint_every: Option<u64>,
    snapshot_sink: Option<Sender<RobotSnapshot>>,
    halt_after: Option<u64>,
    interrupt: Option<Interrupt>,
    learner_updates: u64,
    finished: bool,
    failure: Option<RuntimeError>,
}

/// A request to stop at the next step with a checkpoint (Ctrl-C), shared by
/// the robot role, the checkpointer and whoever raises it.
#[derive(Debug, Clone, Default)]
pub struct Interrupt {
    /// Raised by the signal handler (or a test).
    pub requested: Arc<AtomicBool>,
    /// The step the robot chose to stop at (`u64::MAX`: none yet). The robot
    /// stores it before it sends that step's status, so the learner, which
    /// reads it when it handles that status, checkpoints the same step.
    pub stop_at: Arc<AtomicU64>,
}

impl Interrupt {
    /// Not raised.
    pub fn new() -> Self {
        Self {
            requested: Arc::new(AtomicBool::new(false)),
            stop_at: Arc::new(AtomicU64::new(u64::MAX)),
        }
    }

    /// Whether the robot stops at step `n`.
    pub fn stops_at(&self, n: u64) -> bool {
        self.stop_at.load(Ordering::SeqCst) == n
    }
}

impl<L: RobotLink> RobotRole<L> {
    /// A robot driving `policy` (encoder + initial actor, version 0), moved
    /// to the plain (non-autodiff) `device` in eval mode.
    ///
    /// # Errors
    ///
    /// [`RuntimeError::Config`] if `config` is invalid.
    pub fn new(
        policy: Policy,
        policy_config: PolicyConfig,
        config: RobotConfig,
        sync: WeightSync,
        seed: u64,
        link: L,
        device: &Device,
    ) -> Result<Self, RuntimeError> {
        config.validate().map_err(RuntimeError::Config)?;
        if let WeightSync::Scheduled(s) = &sync {
            s.validate().map_err(RuntimeError::Config)?;
        }
        let reward =
            OnlineReward::new(config.reward).map_err(|e| RuntimeError::Config(e.to_string()))?;
        let device = device.clone().without_autodiff();
        let policy = policy.valid().to_device(&device);
        Ok(Self {
            link,
            config,
            sync,
            seed,
            stack: ObservationStack::new(policy_config.input_size()),
            bounds: policy_config.action_bounds(),
            policy_config,
            encoder: policy.encoder,
            actor: policy.actor,
            base: policy.base,
            device,
            reward,
            actor_weights: None,
            actor_version: 0,
            queued: Vec::new(),
            learner_processed: None,
            current: None,
            pending: None,
            steps_done: 0,
            episode: 0,
            laps: 0,
            interventions: 0,
            robot_time: 0.0,
            actions: Vec::new(),
            replay: None,
            resume_step: None,
            stats: RobotStats::default(),
            swaps: Vec::new(),
            checkpoint_every: None,
            snapshot_sink: None,
            halt_after: None,
            interrupt: None,
            learner_updates: 0,
            finished: false,
            failure: None,
        })
    }

    /// Send a [`RobotSnapshot`] to `sink` at every control step that is a
    /// positive multiple of `every` (the checkpointer pairs it with the
    /// learner's state after the same tick).
    pub fn with_checkpoints(mut self, every: u64, sink: Sender<RobotSnapshot>) -> Self {
        self.checkpoint_every = Some(every).filter(|&e| e > 0);
        self.snapshot_sink = Some(sink);
        self
    }

    /// Stop with [`RuntimeError::Halted`] right after the snapshot of step
    /// `step` was handed over (see [`RobotRole::with_checkpoints`]).
    pub fn with_halt_after(mut self, step: Option<u64>) -> Self {
        self.halt_after = step;
        self
    }

    /// Stop at the first live step after `interrupt` is raised, with a
    /// snapshot of that step ([`RuntimeError::Interrupted`]).
    pub fn with_interrupt(mut self, interrupt: Option<Interrupt>) -> Self {
        self.interrupt = interrupt;
        self
    }

    /// Continue from `snapshot`: the episode loop must be run again from its
    /// start, with the same scenario, seed and configuration.
    ///
    /// # Errors
    ///
    /// [`RuntimeError::Resume`] if the snapshot's actor cannot be loaded.
    pub fn resume_from(&mut self, snapshot: RobotSnapshot) -> Result<(), RuntimeError> {
        let actor =
            load_actor(&snapshot.actor, &self.policy_config, &self.device).map_err(|r| {
                RuntimeError::Resume(format!("the robot's actor in the checkpoint: {r}"))
            })?;
        self.actor = actor;
        self.actor_version = snapshot.actor.version;
        self.actor_weights = Some(snapshot.actor);
        self.queued = snapshot.queued;
        self.learner_processed = snapshot.learner_processed;
        self.stats = snapshot.stats;
        self.swaps = snapshot.swaps;
        self.finished = snapshot.finished;
        self.resume_step = Some(snapshot.steps);
        self.replay = Some(Replay {
            actions: snapshot.actions,
            cursor: 0,
            until: snapshot.steps,
        });
        Ok(())
    }

    /// The link.
    pub fn link(&self) -> &L {
        &self.link
    }

    /// The link, to wait for delivery at the end ([`RobotLink::deliver_all`]).
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    /// Version of the actor in use.
    pub fn actor_version(&self) -> u64 {
        self.actor_version
    }

    /// Control steps completed.
    pub fn steps(&self) -> u64 {
        self.steps_done
    }

    /// Updates the learner last reported.
    pub fn learner_updates(&self) -> u64 {
        self.learner_updates
    }

    /// Counters.
    pub fn stats(&self) -> &RobotStats {
        &self.stats
    }

    /// Every change of actor so far.
    pub fn swaps(&self) -> &[VersionSwap] {
        &self.swaps
    }

    /// The executed commands of the autonomous steps so far.
    pub fn executed_actions(&self) -> &[[f32; 2]] {
        &self.actions
    }

    /// Whether the robot is still replaying before its resume point.
    pub fn is_replaying(&self) -> bool {
        self.replay.is_some()
    }

    /// The error that aborted the episode, if any.
    pub fn take_failure(&mut self) -> Option<RuntimeError> {
        self.failure.take()
    }

    /// Ends the run after the episode loop returned: sends the final tick
    /// (`finished`), waits for the learner to process it (scheduled sync)
    /// and takes the final snapshot.
    ///
    /// # Errors
    ///
    /// A [`RuntimeError`] if the link fails or the learner does not answer.
    pub fn finish(&mut self) -> Result<RobotSnapshot, RuntimeError> {
        if self.replay.is_some() {
            return Err(RuntimeError::Resume(format!(
                "the episode ended at step {} before the checkpoint's step {}: the scenario or configuration changed",
                self.steps_done,
                self.resume_step.unwrap_or_default()
            )));
        }
        let n = self.steps_done;
        if let Some(p) = self.pending.take() {
            debug_assert!(p.truncated);
            self.stats.without_next_state += 1;
        }
        if !self.finished {
            self.finished = true;
            self.send_status(n)?;
        }
        if let WeightSync::Scheduled(_) = self.sync {
            self.wait_for_learner(n)?;
        }
        Ok(self.snapshot(n))
    }

    fn snapshot(&self, steps: u64) -> RobotSnapshot {
        RobotSnapshot {
            steps,
            finished: self.finished,
            actor: self.current_weights(),
            queued: self.queued.clone(),
            learner_processed: self.learner_processed,
            actions: self.actions.clone(),
            stats: self.stats.clone(),
            swaps: self.swaps.clone(),
        }
    }

    /// The weights of the actor in use (the initial actor serialised as version 0).
    pub fn current_weights(&self) -> ActorWeights {
        match &self.actor_weights {
            Some(w) => w.clone(),
            None => ActorWeights::from_actor(&self.actor, &self.policy_config, "initial", 0)
                .expect("an actor of f32 tensors serialises"),
        }
    }

    /// The frozen encoder (for building an evaluation policy).
    pub fn encoder(&self) -> &Encoder {
        &self.encoder
    }

    /// The policy architecture.
    pub fn policy_config(&self) -> &PolicyConfig {
        &self.policy_config
    }

    fn fail(&mut self, error: RuntimeError) -> ! {
        self.failure = Some(error);
        std::panic::resume_unwind(Box::new(EpisodeAborted))
    }

    fn send_status(&mut self, steps: u64) -> Result<(), RuntimeError> {
        let status = RobotStatus {
            schema_version: SCHEMA_VERSION,
            robot_id: self.config.robot_id,
            steps,
            actor_version: self.actor_version,
            laps: self.laps,
            interventions: self.interventions,
            robot_time: self.robot_time,
            finished: self.finished,
        };
        self.link.send_status(status).map_err(RuntimeError::Link)
    }

    fn handle(&mut self, message: LearnerMessage) {
        match message {
            LearnerMessage::Weights(w) => self.queued.push(w),
            LearnerMessage::Status(s) => {
                self.learner_updates = self.learner_updates.max(s.updates);
                self.learner_processed = Some(
                    self.learner_processed
                        .map_or(s.processed_steps, |p| p.max(s.processed_steps)),
                );
            }
        }
    }

    /// Receives until the learner has processed tick `tick`.
    fn wait_for_learner(&mut self, tick: u64) -> Result<(), RuntimeError> {
        let timeout = Duration::from_secs_f32(self.config.sync_timeout_s);
        while self.learner_processed.is_none_or(|p| p < tick) {
            match self.link.recv_timeout(timeout) {
                Ok(Some(m)) => self.handle(m),
                Ok(None) => {
                    return Err(RuntimeError::LearnerSilent {
                        tick,
                        seconds: self.config.sync_timeout_s,
                    });
                }
                Err(e) => return Err(RuntimeError::Link(e)),
            }
        }
        Ok(())
    }

    /// Step 4 of the module doc: wait if scheduled, then swap to the newest
    /// usable weights.
    fn sync_weights(&mut self, n: u64, checkpoint: bool) -> Result<(), RuntimeError> {
        let usable = match self.sync {
            WeightSync::Scheduled(schedule) => {
                let usable = schedule.usable_tick(n);
                // At a checkpoint wait for everything published up to tick n,
                // so the snapshot's queue is the same in every run.
                let wait = if checkpoint { Some(n) } else { usable };
                if let Some(tick) = wait {
                    self.wait_for_learner(tick)?;
                }
                usable
            }
            WeightSync::Newest => {
                match self.link.poll() {
                    Ok(messages) => messages.into_iter().for_each(|m| self.handle(m)),
                    Err(LinkError::Disconnected { .. }) => {
                        // Keep driving with the last good weights (SPEC S12).
                    }
                }
                Some(u64::MAX)
            }
        };
        let Some(usable) = usable else {
            return Ok(());
        };
        // Newest usable first; everything older than what we drive is dropped.
        let (ready, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.queued)
            .into_iter()
            .partition(|w| w.learner_step <= usable);
        self.queued = later;
        let mut ready = ready;
        ready.sort_by_key(|w| w.weights.version);
        while let Some(w) = ready.pop() {
            if w.weights.version <= self.actor_version {
                break;
            }
            match load_actor(&w.weights, &self.policy_config, &self.device) {
                Ok(actor) => {
                    self.actor = actor;
                    self.actor_version = w.weights.version;
                    self.actor_weights = Some(w.weights);
                    self.swaps.push(VersionSwap {
                        step: n,
                        version: self.actor_version,
                    });
                    break;
                }
                Err(rejection) => {
                    self.stats.weights_rejected += 1;
                    tracing::warn!(
                        "robot: dropped weights version {} ({rejection}); driving on with version {}",
                        w.weights.version,
                        self.actor_version
                    );
                }
            }
        }
        Ok(())
    }

    fn encode(&mut self, input: &ControlInput) -> Result<Vec<f32>, LearnError> {
        self.stack.push(&input.observation.frame);
        let stacked = self
            .stack
            .stacked(&input.goal_image)
            .expect("a frame was just pushed");
        let images = images_to_input(&stacked, 1, self.stack.size(), &self.device)?;
        let features = self.encoder.forward(images);
        features
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .map_err(|e| LearnError::InvalidObservation(format!("encoder output: {e:?}")))
    }

    /// The actor's plan for a feature (single-action actors, residual
    /// policies included, repeat their action).
    fn plan(&self, features: &[f32], prev_action: [f32; 2]) -> [[f32; 2]; HORIZON] {
        let d = &self.device;
        let f = Tensor::<2>::from_data(TensorData::new(features.to_vec(), [1, features.len()]), d);
        let prev = Tensor::<2>::from_data(TensorData::new(prev_action.to_vec(), [1, 2]), d);
        let radius =
            Tensor::<2>::from_data(TensorData::new(vec![self.config.robot_radius], [1, 1]), d);
        let values = policy_actions(&self.actor, self.base.as_ref(), f, prev, radius)
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .expect("f32 actions");
        let actions: Vec<[f32; 2]> = values.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        std::array::from_fn(|k| actions[k.min(actions.len() - 1)])
    }

    /// The noised, clamped first action of step `n`.
    fn explore(&self, n: u64, first: [f32; 2]) -> Action {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(n);
        let ev: f32 = StandardNormal.sample(&mut rng);
        let eo: f32 = StandardNormal.sample(&mut rng);
        self.bounds.clamp(Action::new(
            first[0] + self.config.exploration_std_v * ev,
            first[1] + self.config.exploration_std_omega * eo,
        ))
    }

    fn is_checkpoint_step(&self, n: u64) -> bool {
        self.snapshot_sink.is_some()
            && self
                .checkpoint_every
                .is_some_and(|e| n > 0 && n.is_multiple_of(e))
    }

    /// Steps 1–5 of the module doc for control step `n`.
    fn begin_step(&mut self, n: u64, input: &ControlInput) -> Result<(), RuntimeError> {
        if let Some(replay) = &self.replay {
            if n < replay.until {
                self.stack.push(&input.observation.frame);
                self.current = Some(CurrentStep {
                    step: n,
                    live: None,
                });
                return Ok(());
            }
            self.replay = None;
        }
        let resumed_here = self.resume_step == Some(n);
        let features = self.encode(input)?;
        let interrupted = !resumed_here
            && self.snapshot_sink.is_some()
            && self.interrupt.as_ref().is_some_and(|i| {
                if i.requested.load(Ordering::SeqCst) {
                    let _ =
                        i.stop_at
                            .compare_exchange(u64::MAX, n, Ordering::SeqCst, Ordering::SeqCst);
                }
                i.stops_at(n)
            });
        if !resumed_here {
            if let Some(mut p) = self.pending.take() {
                p.next_features = features.clone();
                self.link.send_transition(p).map_err(RuntimeError::Link)?;
                self.stats.transitions_sent += 1;
            }
            self.send_status(n)?;
        }
        let checkpoint = (self.is_checkpoint_step(n) || interrupted) && !resumed_here;
        self.sync_weights(n, checkpoint)?;
        if checkpoint && let Some(sink) = &self.snapshot_sink {
            sink.send(self.snapshot(n))
                .map_err(|_| RuntimeError::Link(LinkError::Disconnected { peer: "learner" }))?;
            if interrupted {
                return Err(RuntimeError::Interrupted { step: n });
            }
            if self.halt_after == Some(n) {
                return Err(RuntimeError::Halted { step: n });
            }
        }
        let prev_action = [input.previous_action.v, input.previous_action.omega];
        let plan = self.plan(&features, prev_action);
        self.current = Some(CurrentStep {
            step: n,
            live: Some(LiveStep {
                features,
                plan,
                objective: ObjectiveSample::from_control_input(input),
                prev_action,
                local_goal: input.local_goal,
            }),
        });
        Ok(())
    }

    /// The command of an autonomous step.
    fn act(&mut self, input: &ControlInput) -> Result<Action, RuntimeError> {
        let n = self.steps_done;
        self.begin_step(n, input)?;
        let current = self.current.as_ref().expect("begin_step sets it");
        let action = match &current.live {
            None => {
                let replay = self.replay.as_mut().expect("replaying");
                let a = replay.actions.get(replay.cursor).copied().ok_or_else(|| {
                    RuntimeError::Resume(format!(
                        "the checkpoint logs {} autonomous actions, the replay needs more at step {n}",
                        replay.actions.len()
                    ))
                })?;
                replay.cursor += 1;
                Action::new(a[0], a[1])
            }
            Some(live) => self.explore(n, live.plan[0]),
        };
        self.actions.push([action.v, action.omega]);
        Ok(action)
    }

    /// Step 7 of the module doc (and 1–5 for teleoperated steps).
    fn end_step(&mut self, ctx: &StepContext<'_>) -> Result<(), RuntimeError> {
        if self.current.as_ref().is_none_or(|c| c.step != ctx.step) {
            // Teleoperated: the controller was not asked.
            self.begin_step(ctx.step, ctx.input)?;
        }
        let current = self.current.take().expect("begin_step sets it");
        let flags = ctx.flags;
        self.steps_done = ctx.step + 1;
        self.robot_time = ctx.ground_truth.time;
        if flags.lap_completed {
            self.laps += 1;
        }
        if flags.intervention.is_some() {
            self.interventions += 1;
        }
        let end_of_run = flags.truncated && flags.intervention.is_none() && !flags.teleoperated;
        let episode = self.episode;
        if flags.intervention.is_some() {
            self.episode += 1;
        }
        let Some(live) = current.live else {
            return Ok(());
        };
        if flags.teleoperated && !self.config.stream_teleoperated {
            self.stats.teleoperated_not_streamed += 1;
            return Ok(());
        }
        let action = ctx.action;
        let reward = self.reward.compute(
            &live.local_goal,
            action,
            ctx.observation.events,
            &ctx.observation.pedestrians,
        );
        let mut plan = live.plan;
        plan[0] = [action.v, action.omega];
        let transition = Transition {
            robot_id: self.config.robot_id,
            episode,
            step: ctx.step,
            features: live.features,
            next_features: Vec::new(),
            prev_action: live.prev_action,
            plan,
            reward: reward.total,
            terminated: flags.terminated,
            truncated: flags.truncated,
            intervention: flags.intervention.is_some() || flags.teleoperated,
            objective: live.objective,
            source: TransitionSource::Online,
        };
        if end_of_run {
            self.stats.without_next_state += 1;
        } else {
            self.pending = Some(transition);
        }
        Ok(())
    }
}

/// Loads an actor blob (eval mode on the plain `device`), refusing another
/// actor architecture than `expected`'s.
fn load_actor(
    weights: &ActorWeights,
    expected: &PolicyConfig,
    device: &Device,
) -> Result<Actor, Rejection> {
    let corrupt = |reason: String| Rejection::CorruptWeights { reason };
    let (actor, config) = weights
        .load_actor(device)
        .map_err(|e| corrupt(e.to_string()))?;
    if config.actor != expected.actor {
        return Err(corrupt(format!(
            "actor architecture {} differs from the robot's {}",
            serde_json::to_string(&config.actor).unwrap_or_default(),
            serde_json::to_string(&expected.actor).unwrap_or_default()
        )));
    }
    if config.base != expected.base {
        return Err(corrupt(format!(
            "residual base {} differs from the robot's {}",
            serde_json::to_string(&config.base).unwrap_or_default(),
            serde_json::to_string(&expected.base).unwrap_or_default()
        )));
    }
    Ok(actor)
}

/// The [`Controller`] face of a robot role.
#[derive(Debug)]
pub struct RobotController<'a, L: RobotLink> {
    role: &'a RefCell<RobotRole<L>>,
    name: String,
}

impl<'a, L: RobotLink> RobotController<'a, L> {
    /// Acts for `role`; named `name` in logs.
    pub fn new(role: &'a RefCell<RobotRole<L>>, name: impl Into<String>) -> Self {
        Self {
            role,
            name: name.into(),
        }
    }
}

impl<L: RobotLink> Controller for RobotController<'_, L> {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        let mut role = self.role.borrow_mut();
        role.stack.reset();
        role.current = None;
    }

    fn act(&mut self, input: &ControlInput) -> Action {
        let mut role = self.role.borrow_mut();
        match role.act(input) {
            Ok(a) => a,
            Err(e) => role.fail(e),
        }
    }
}

/// The [`EpisodeObserver`] face of a robot role.
#[derive(Debug)]
pub struct RobotObserver<'a, L: RobotLink> {
    role: &'a RefCell<RobotRole<L>>,
}

impl<'a, L: RobotLink> RobotObserver<'a, L> {
    /// Observes for `role`.
    pub fn new(role: &'a RefCell<RobotRole<L>>) -> Self {
        Self { role }
    }
}

impl<L: RobotLink> EpisodeObserver for RobotObserver<'_, L> {
    fn on_step(&mut self, step: &StepContext<'_>) {
        let mut role = self.role.borrow_mut();
        if let Err(e) = role.end_step(step) {
            role.fail(e);
        }
    }
}
