//! SACSoN pre-training (SPEC S7.2): encoder `g_phi` + sequence actor
//! `pi_theta` maximise `J_sacson(s, pi_theta(g_phi(s)))` with Adam, on
//! hindsight-goal batches, against the reconstruction point cloud and a
//! frozen PedNet. The pose-only policy (base of Residual RL) is the same
//! update with only `r^pose` switched on
//! ([`crate::pretrain::PretrainConfig::effective_objective`]).
//!
//! One step (the paper's Eqn. for `J_sacson`):
//!
//! ```text
//! tau  = pi_theta(g_phi(I_t..I_{t-6}, I_goal), a_{t-1}, r_r)      [B, 8, 2]
//! J    = sum_t r^pose_t + r^geom_t + r^ped_t + r^reg_t             [B]
//! loss = -mean_B J ;  (phi, theta) <- Adam(grad loss), lr = learning_rate * decay(step)
//! ```
//!
//! During the first `pose_warmup_steps` steps the three penalties are scaled
//! by `min(1, step / pose_warmup_steps)` (a choice of ours, see
//! [`PretrainConfig::pose_warmup_steps`]); the logged terms are the unscaled
//! ones, the logged loss the optimised one.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::Device;

use crate::actor::ActorOutput;
use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::objective::SacsonObjective;
use crate::pednet::PedNet;
use crate::policy::{Policy, PolicyConfig};
use crate::pretrain::learning_rate_decay::LearningRateDecay;
use crate::pretrain::policy_batch::{DeviceBatch, HostBatch};
use crate::pretrain::pretrain_config::PretrainConfig;
use crate::pretrain::pretrain_error::PretrainError;
use crate::pretrain::train_state::{add_optimizer, load_optimizer};

/// Loss columns of the SACSoN trainer: `loss = -J` and the mean of each
/// weighted term of J (rewards, `<= 0`).
pub const SACSON_COLUMNS: [&str; 5] = ["loss", "pose", "geometry", "pedestrian", "regularization"];

/// Encoder + sequence actor, its Adam state and the objective.
pub struct SacsonTrainer {
    policy_config: PolicyConfig,
    policy: Policy,
    optimizer: ModuleOptimizer,
    objective: SacsonObjective,
    pednet: Option<PedNet>,
    device: Device,
    learning_rate: f64,
    decay: LearningRateDecay,
    steps: u64,
    robot_radius: f32,
    pose_warmup_steps: u64,
}

impl std::fmt::Debug for SacsonTrainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SacsonTrainer")
            .field("policy_config", &self.policy_config)
            .field("objective", &self.objective)
            .field("pednet", &self.pednet.is_some())
            .finish_non_exhaustive()
    }
}

impl SacsonTrainer {
    /// A fresh policy (weights from `config.seed`) on the training `device`
    /// (autodiff). `pednet` is used frozen (it should live on a plain device).
    ///
    /// # Errors
    ///
    /// [`PretrainError::Objective`] for an invalid objective.
    pub fn new(
        config: &PretrainConfig,
        pednet: Option<PedNet>,
        device: &Device,
    ) -> Result<Self, PretrainError> {
        let device = device.clone().autodiff();
        let policy_config = PolicyConfig::from_preset(config.preset, ActorOutput::Sequence);
        policy_config.validate()?;
        let policy = policy_config.init_seeded(&device, config.seed);
        Ok(Self {
            policy_config,
            policy,
            optimizer: AdamConfig::new().init(),
            objective: SacsonObjective::new(config.effective_objective())?,
            pednet,
            device,
            learning_rate: config.learning_rate,
            decay: config.learning_rate_decay,
            steps: config.steps,
            robot_radius: config.robot_radius,
            pose_warmup_steps: config.pose_warmup_steps,
        })
    }

    /// The architecture.
    pub fn policy_config(&self) -> &PolicyConfig {
        &self.policy_config
    }

    /// The policy being trained (autodiff device, train mode).
    pub fn policy(&self) -> &Policy {
        &self.policy
    }

    /// One Adam step on `batch` with the penalties at full weight; returns
    /// the [`SACSON_COLUMNS`] values.
    ///
    /// # Errors
    ///
    /// [`PretrainError::Objective`] (shapes, missing PedNet).
    pub fn step(&mut self, batch: &HostBatch) -> Result<Vec<f32>, PretrainError> {
        self.step_scaled(batch, 1.0, self.learning_rate)
    }

    /// The scale of the penalties at optimiser step `step` (0-based):
    /// `min(1, step / pose_warmup_steps)`, `1` without warm-up.
    pub fn penalty_scale(&self, step: u64) -> f32 {
        if self.pose_warmup_steps == 0 {
            1.0
        } else {
            (step as f32 / self.pose_warmup_steps as f32).min(1.0)
        }
    }

    /// One Adam step of optimiser step `step` (the warm-up and the learning
    /// rate decay apply).
    ///
    /// # Errors
    ///
    /// As [`SacsonTrainer::step`].
    pub fn step_at(&mut self, step: u64, batch: &HostBatch) -> Result<Vec<f32>, PretrainError> {
        let lr = self.learning_rate * self.decay.scale(step, self.steps);
        self.step_scaled(batch, self.penalty_scale(step), lr)
            .map_err(|e| match e {
                PretrainError::NonFiniteLoss { column, value, .. } => {
                    PretrainError::NonFiniteLoss {
                        step,
                        column,
                        value,
                    }
                }
                other => other,
            })
    }

    fn step_scaled(
        &mut self,
        batch: &HostBatch,
        scale: f32,
        learning_rate: f64,
    ) -> Result<Vec<f32>, PretrainError> {
        let inputs = DeviceBatch::new(batch, self.robot_radius, &self.device)?;
        let objective_inputs = DeviceBatch::objective_inputs(batch, &self.device)?;
        let tau = self
            .policy
            .forward(inputs.images, inputs.prev_action, inputs.robot_radius);
        let terms = self
            .objective
            .evaluate(tau, &objective_inputs, self.pednet.as_ref())?;
        let penalties =
            terms.geometry.clone() + terms.pedestrian.clone() + terms.regularization.clone();
        let loss = (terms.pose.clone() + penalties.mul_scalar(scale))
            .mean()
            .neg();
        let mean = |t: burn::tensor::Tensor<1>| t.mean().into_scalar::<f32>();
        let values = vec![
            loss.clone().into_scalar::<f32>(),
            mean(terms.pose),
            mean(terms.geometry),
            mean(terms.pedestrian),
            mean(terms.regularization),
        ];
        if !values[0].is_finite() {
            // Not applied: the weights stay as they were (the caller counts it).
            return Err(PretrainError::NonFiniteLoss {
                step: 0,
                column: "loss",
                value: values[0],
            });
        }
        let grads = GradientsParams::from_grads(loss.backward(), &self.policy);
        self.policy = self
            .optimizer
            .step(learning_rate, self.policy.clone(), grads);
        Ok(values)
    }

    /// Adds encoder, actor and optimizer state to `writer`.
    ///
    /// # Errors
    ///
    /// As [`add_optimizer`].
    pub fn add_to_checkpoint(&self, writer: &mut CheckpointWriter) -> Result<(), PretrainError> {
        writer.add_module("encoder", &self.policy.encoder);
        writer.add_module("actor", &self.policy.actor);
        add_optimizer(writer, "policy", &self.optimizer)
    }

    /// Restores weights and optimizer state from `checkpoint`.
    ///
    /// # Errors
    ///
    /// [`PretrainError::Learn`] (mismatched tensors) or [`PretrainError::Resume`].
    pub fn restore(&mut self, checkpoint: &Checkpoint) -> Result<(), PretrainError> {
        let policy = self.policy.clone();
        let encoder = checkpoint.load_module("encoder", policy.encoder)?;
        let actor = checkpoint.load_module("actor", policy.actor)?;
        self.policy = Policy {
            encoder,
            actor,
            base: None,
        };
        let optimizer = std::mem::replace(&mut self.optimizer, AdamConfig::new().init());
        self.optimizer = load_optimizer(checkpoint, "policy", optimizer)?;
        Ok(())
    }

    /// The trained policy for inference (`valid()`).
    pub fn inference_policy(&self) -> Policy {
        self.policy.valid()
    }
}
