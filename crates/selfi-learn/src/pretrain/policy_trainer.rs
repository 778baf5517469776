//! The one interface the pre-training driver needs from a policy trainer
//! (SACSoN / pose-only and TD3+BC are siblings behind it).

use rand_chacha::ChaCha8Rng;

use crate::checkpoint::{Checkpoint, CheckpointMeta, CheckpointWriter};
use crate::pretrain::policy_batch::HostBatch;
use crate::pretrain::pretrain_error::PretrainError;
use crate::pretrain::sacson_trainer::{SACSON_COLUMNS, SacsonTrainer};
use crate::pretrain::td3bc_trainer::{TD3BC_COLUMNS, Td3BcTrainer};

/// A trainer of encoder + actor (+ critics) on hindsight batches.
pub trait PolicyTrainer {
    /// Names of the values [`PolicyTrainer::train_step`] returns (the first is the loss).
    fn columns(&self) -> &'static [&'static str];
    /// Whether batches need the next state (TD transitions).
    fn needs_next_state(&self) -> bool;
    /// Image size `H` of the encoder.
    fn input_size(&self) -> usize;
    /// The checkpoint header for `method` (architecture included).
    fn checkpoint_meta(&self, method: &str) -> CheckpointMeta;
    /// One update of step `step`; `rng` is the step's RNG after the batch draw.
    ///
    /// # Errors
    ///
    /// The trainer's errors.
    fn train_step(
        &mut self,
        step: u64,
        batch: &HostBatch,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<f32>, PretrainError>;
    /// Adds networks and optimizer state to `writer`.
    ///
    /// # Errors
    ///
    /// The trainer's errors.
    fn add_to_checkpoint(&self, writer: &mut CheckpointWriter) -> Result<(), PretrainError>;
    /// Restores networks and optimizer state.
    ///
    /// # Errors
    ///
    /// The trainer's errors.
    fn restore(&mut self, checkpoint: &Checkpoint) -> Result<(), PretrainError>;
}

impl PolicyTrainer for SacsonTrainer {
    fn columns(&self) -> &'static [&'static str] {
        &SACSON_COLUMNS
    }

    fn needs_next_state(&self) -> bool {
        false
    }

    fn input_size(&self) -> usize {
        self.policy_config().input_size()
    }

    fn checkpoint_meta(&self, method: &str) -> CheckpointMeta {
        self.policy_config().checkpoint_meta(method)
    }

    fn train_step(
        &mut self,
        step: u64,
        batch: &HostBatch,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Vec<f32>, PretrainError> {
        self.step_at(step, batch)
    }

    fn add_to_checkpoint(&self, writer: &mut CheckpointWriter) -> Result<(), PretrainError> {
        SacsonTrainer::add_to_checkpoint(self, writer)
    }

    fn restore(&mut self, checkpoint: &Checkpoint) -> Result<(), PretrainError> {
        SacsonTrainer::restore(self, checkpoint)
    }
}

impl PolicyTrainer for Td3BcTrainer {
    fn columns(&self) -> &'static [&'static str] {
        &TD3BC_COLUMNS
    }

    fn needs_next_state(&self) -> bool {
        true
    }

    fn input_size(&self) -> usize {
        self.policy_config().input_size()
    }

    fn checkpoint_meta(&self, method: &str) -> CheckpointMeta {
        let mut meta = self.policy_config().checkpoint_meta(method);
        meta.architecture = self.architecture();
        meta
    }

    fn train_step(
        &mut self,
        step: u64,
        batch: &HostBatch,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<f32>, PretrainError> {
        self.step(step, batch, rng)
    }

    fn add_to_checkpoint(&self, writer: &mut CheckpointWriter) -> Result<(), PretrainError> {
        Td3BcTrainer::add_to_checkpoint(self, writer)
    }

    fn restore(&mut self, checkpoint: &Checkpoint) -> Result<(), PretrainError> {
        Td3BcTrainer::restore(self, checkpoint)
    }
}
