//! The learner role (SPEC S1.2, S8): fill the replay buffer with what the
//! robot streams, do the updates the schedule prescribes, publish versioned
//! actor weights.
//!
//! Messages are handled strictly in arrival order (one FIFO link), and a
//! robot status `steps = n` triggers the updates due at `n`
//! ([`crate::runtime::update_schedule`]), so every update sees the same
//! buffer contents in every run of one seed. The batch of update `k` is drawn
//! with `ChaCha8Rng` seeded from the run seed, stream `k` — a function of
//! `(seed, k)` and the buffer alone, so a resumed learner needs no saved RNG
//! position. [`LearnerRole::run`]'s clock is one robot's step count; the
//! learner of a fleet ([`crate::runtime::fleet_learner`]) counts the whole
//! fleet's steps through [`LearnerRole::on_fleet_tick`], deterministically
//! in lock step.

use std::time::Duration;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::online::{Method, ReplayBuffer};
use crate::runtime::link::LearnerLink;
use crate::runtime::messages::{LearnerStatus, RobotMessage, RobotStatus, WeightsMessage};
use crate::runtime::runtime_error::RuntimeError;
use crate::runtime::update_schedule::UpdateSchedule;

/// Seed purpose of the batch RNG (mixed into the run seed).
const BATCH_SEED_PURPOSE: u64 = 0x4241_5443_4800_0000;

/// How the learner composes batches and how long it waits for the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnerConfig {
    /// Online transitions per batch (SELFI: `38`).
    pub online_batch: usize,
    /// Offline transitions per batch (SELFI: `38`).
    pub offline_batch: usize,
    /// Seed of the batch draws.
    pub seed: u64,
    /// How long the learner waits for a robot message before giving up (s of wall time).
    pub robot_timeout_s: f32,
    /// Stop with [`RuntimeError::Diverged`] after this many consecutive
    /// updates whose loss was not finite (each is skipped; at least 1).
    pub max_nonfinite_updates: u64,
}

/// One row of `updates.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateRow {
    /// Updates done after this one (1-based index of the update).
    pub update: u64,
    /// The robot tick that prescribed it.
    pub tick: u64,
    /// The method's [`crate::online::UpdateStats`] values, in column order.
    pub values: Vec<f32>,
}

/// What the learner has done, beyond its method and buffer.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LearnerProgress {
    /// Last robot tick processed.
    pub processed: Option<u64>,
    /// Version of the newest weights published (`0`: none yet).
    pub latest_version: u64,
    /// Ticks at which a due update had to wait for data.
    pub deferred_ticks: u64,
    /// Column names of the update log (the method's).
    pub columns: Vec<String>,
    /// Every update done.
    pub log: Vec<UpdateRow>,
    /// Every `(tick, version)` published.
    pub published: Vec<(u64, u64)>,
}

/// The learner role over a [`LearnerLink`].
pub struct LearnerRole<L: LearnerLink> {
    link: L,
    method: Box<dyn Method>,
    buffer: ReplayBuffer,
    schedule: UpdateSchedule,
    config: LearnerConfig,
    progress: LearnerProgress,
    /// Consecutive updates skipped for a non-finite loss (not checkpointed:
    /// a resumed run counts afresh).
    nonfinite_in_a_row: u64,
}

impl<L: LearnerLink> std::fmt::Debug for LearnerRole<L> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LearnerRole")
            .field("method", &self.method.name())
            .field("updates", &self.method.updates())
            .field("online", &self.buffer.online_len())
            .field("offline", &self.buffer.offline_len())
            .field("schedule", &self.schedule)
            .field("progress", &self.progress.processed)
            .finish_non_exhaustive()
    }
}

impl<L: LearnerLink> LearnerRole<L> {
    /// A learner training `method` on `buffer`.
    ///
    /// # Errors
    ///
    /// [`RuntimeError::Config`] for an invalid schedule or empty batches.
    pub fn new(
        link: L,
        method: Box<dyn Method>,
        buffer: ReplayBuffer,
        schedule: UpdateSchedule,
        config: LearnerConfig,
    ) -> Result<Self, RuntimeError> {
        schedule.validate().map_err(RuntimeError::Config)?;
        if config.online_batch + config.offline_batch == 0 {
            return Err(RuntimeError::Config(
                "the learner's batch is empty (online_batch + offline_batch = 0)".into(),
            ));
        }
        if !(config.robot_timeout_s.is_finite() && config.robot_timeout_s > 0.0) {
            return Err(RuntimeError::Config(format!(
                "robot timeout must be > 0 s (got {})",
                config.robot_timeout_s
            )));
        }
        if config.max_nonfinite_updates == 0 {
            return Err(RuntimeError::Config(
                "max_nonfinite_updates: must be at least 1".into(),
            ));
        }
        Ok(Self {
            link,
            method,
            buffer,
            schedule,
            config,
            progress: LearnerProgress::default(),
            nonfinite_in_a_row: 0,
        })
    }

    /// Continue with the progress of a resumed run (method and buffer restored by the caller).
    pub fn with_progress(mut self, progress: LearnerProgress) -> Self {
        self.progress = progress;
        self
    }

    /// The method.
    pub fn method(&self) -> &dyn Method {
        self.method.as_ref()
    }

    /// The method, mutably (e.g. to restore it).
    pub fn method_mut(&mut self) -> &mut dyn Method {
        self.method.as_mut()
    }

    /// The replay buffer.
    pub fn buffer(&self) -> &ReplayBuffer {
        &self.buffer
    }

    /// The replay buffer, mutably (e.g. to restore it).
    pub fn buffer_mut(&mut self) -> &mut ReplayBuffer {
        &mut self.buffer
    }

    /// What the learner has done.
    pub fn progress(&self) -> &LearnerProgress {
        &self.progress
    }

    /// The link.
    pub fn link(&self) -> &L {
        &self.link
    }

    /// The link, mutably (e.g. to close it when the role fails).
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    /// Hands back the method and the buffer.
    pub fn into_parts(self) -> (Box<dyn Method>, ReplayBuffer, LearnerProgress) {
        (self.method, self.buffer, self.progress)
    }

    /// Handles messages until a robot reports `finished`. After every
    /// processed status, `after_tick` is called (e.g. to checkpoint).
    ///
    /// # Errors
    ///
    /// A [`RuntimeError`] from the method, the link, `after_tick`, or
    /// [`RuntimeError::RobotSilent`] after the timeout.
    pub fn run(
        &mut self,
        after_tick: &mut dyn FnMut(&Self, &RobotStatus) -> Result<(), RuntimeError>,
    ) -> Result<(), RuntimeError> {
        let timeout = Duration::from_secs_f32(self.config.robot_timeout_s);
        loop {
            match self.link.recv_timeout(timeout)? {
                None => {
                    return Err(RuntimeError::RobotSilent {
                        last_tick: self.progress.processed,
                        seconds: self.config.robot_timeout_s,
                    });
                }
                Some(RobotMessage::Transition(m)) => self.buffer.push(m.transition),
                Some(RobotMessage::Status(s)) => {
                    self.on_status(&s)?;
                    after_tick(self, &s)?;
                    if s.finished {
                        return Ok(());
                    }
                }
            }
        }
    }

    /// Whether the buffer can give a full batch.
    fn can_sample(&self) -> bool {
        self.buffer.online_len() + self.buffer.offline_len()
            >= self.config.online_batch + self.config.offline_batch
    }

    /// The updates due at tick `status.steps` of one robot, their weights,
    /// then the status.
    ///
    /// # Errors
    ///
    /// A [`RuntimeError`] from the method or the link.
    pub fn on_status(&mut self, status: &RobotStatus) -> Result<(), RuntimeError> {
        self.on_fleet_tick(status.steps, status.steps)
    }

    /// The updates due once the fleet has done `fleet_steps` robot steps
    /// in all, their weights (tagged with `tick`), then a status saying
    /// that `tick` is processed. One robot: `fleet_steps = tick`
    /// ([`LearnerRole::on_status`]); a fleet in lock step: every robot has
    /// reached its step `tick` ([`crate::runtime::fleet_learner`]).
    ///
    /// # Errors
    ///
    /// A [`RuntimeError`] from the method or the link.
    pub fn on_fleet_tick(&mut self, tick: u64, fleet_steps: u64) -> Result<(), RuntimeError> {
        let due = self.schedule.updates_due(fleet_steps);
        while self.method.updates() < due {
            if !self.can_sample() {
                self.progress.deferred_ticks += 1;
                break;
            }
            let index = self.method.updates();
            let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed ^ BATCH_SEED_PURPOSE);
            rng.set_stream(index);
            let batch = self.buffer.sample(
                &mut rng,
                self.config.online_batch,
                self.config.offline_batch,
            );
            let stats = self.method.update(&batch)?;
            let done = self.method.updates();
            if done != index + 1 {
                return Err(RuntimeError::Config(format!(
                    "method `{}` counted {done} updates after update {} (expected {})",
                    self.method.name(),
                    index + 1,
                    index + 1
                )));
            }
            match &stats.skipped {
                Some(why) => {
                    self.nonfinite_in_a_row += 1;
                    tracing::warn!(
                        "update {done}: {why}; its step was skipped ({} in a row)",
                        self.nonfinite_in_a_row
                    );
                    if self.nonfinite_in_a_row >= self.config.max_nonfinite_updates {
                        return Err(RuntimeError::Diverged {
                            update: done,
                            skipped: self.nonfinite_in_a_row,
                            last: why.clone(),
                        });
                    }
                }
                None => self.nonfinite_in_a_row = 0,
            }
            if self.progress.columns.is_empty() {
                self.progress.columns = stats.values.iter().map(|(c, _)| c.to_string()).collect();
            }
            self.progress.log.push(UpdateRow {
                update: done,
                tick,
                values: stats.values.iter().map(|(_, v)| *v).collect(),
            });
            if self.schedule.publishes_after(done) {
                let weights = self.method.export_actor()?;
                self.progress.latest_version = weights.version;
                self.progress.published.push((tick, weights.version));
                self.link
                    .publish_weights(WeightsMessage::new(weights, tick))?;
            }
        }
        self.progress.processed = Some(tick);
        self.link.publish_status(LearnerStatus::new(
            tick,
            self.method.updates(),
            self.progress.latest_version,
        ))?;
        Ok(())
    }
}
