//! TD3+BC (Fujimoto & Gu 2021) on the dataset's online reward (SPEC S7.2):
//! encoder + single-step actor + twin critics, `alpha = 2.5`, target
//! networks, policy delay 2.
//!
//! - The **encoder is trained by the critic loss**; the actor sees detached
//!   features (as in image-based TD3 variants), so the two optimizers never
//!   share a parameter.
//! - **Terminated vs truncated**: the target bootstraps unless the row is
//!   `terminated` (`y = r + gamma (1 - terminated) Q'`). Truncated rows (an
//!   intervention or the episode end follows, so row `t+1` is not the
//!   successor state) are never sampled as transitions
//!   ([`crate::pretrain::HindsightSampler`] with `require_next`). The dataset's
//!   task is continuing: it never terminates.
//! - The goal is a hindsight goal like the sequence methods'; the reward is the
//!   recorded online reward (progress towards the recorded local goal), which
//!   is the paper's TD3+BC setup of "online reward from the dataset".
//! - Targets live on the plain device with batch norm in eval mode.
//!
//! One update (cleanrl's order):
//!
//! ```text
//! a'   = clip(pi'(g'(s')) + clip(N(0, sigma), -c, c), low, high)
//! y    = r + gamma (1 - terminated) min(Q1', Q2')(g'(s'), a')
//! L_Q  = mse(Q1(g(s), a), y) + mse(Q2(g(s), a), y)          -> Adam on (g, Q1, Q2)
//! every policy_delay steps:
//!   pi = pi(sg[g(s)]);  lambda = alpha / mean|Q1(sg[g(s)], pi)|
//!   L_pi = -lambda mean Q1(sg[g(s)], pi) + mse(pi, a)         -> Adam on pi
//!   targets <- (1 - tau) targets + tau online
//! ```

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::actor::{Actor, ActorOutput};
use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::critic::{CriticConfig, TwinCritic};
use crate::encoder::{Encoder, images_to_input};
use crate::policy::PolicyConfig;
use crate::pretrain::learning_rate_decay::LearningRateDecay;
use crate::pretrain::policy_batch::HostBatch;
use crate::pretrain::polyak::polyak_update;
use crate::pretrain::pretrain_config::{PretrainConfig, Td3BcConfig};
use crate::pretrain::pretrain_error::PretrainError;
use crate::pretrain::train_state::{add_optimizer, load_optimizer};
use crate::seeded_init::reseed;

/// Loss columns of the TD3+BC trainer.
pub const TD3BC_COLUMNS: [&str; 4] = ["critic_loss", "actor_loss", "q_mean", "bc_mse"];

/// The critic side: encoder and twin critics, trained together.
#[derive(Module, Debug)]
pub struct CriticSide {
    /// `g_phi`.
    pub encoder: Encoder,
    /// `Q1`, `Q2`.
    pub critic: TwinCritic,
}

/// Networks, targets and optimizers of TD3+BC.
pub struct Td3BcTrainer {
    policy_config: PolicyConfig,
    critic_config: CriticConfig,
    online: CriticSide,
    actor: Actor,
    target: CriticSide,
    target_actor: Actor,
    critic_optimizer: ModuleOptimizer,
    actor_optimizer: ModuleOptimizer,
    options: Td3BcConfig,
    device: Device,
    plain: Device,
    actor_lr: f64,
    critic_lr: f64,
    decay: LearningRateDecay,
    steps: u64,
    robot_radius: f32,
}

impl std::fmt::Debug for Td3BcTrainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Td3BcTrainer")
            .field("policy_config", &self.policy_config)
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

impl Td3BcTrainer {
    /// Fresh networks from `config.seed` on `device` (autodiff), targets on
    /// its plain twin.
    ///
    /// # Errors
    ///
    /// [`PretrainError::Learn`] for an invalid architecture.
    pub fn new(config: &PretrainConfig, device: &Device) -> Result<Self, PretrainError> {
        let device = device.clone().autodiff();
        let plain = device.clone().without_autodiff();
        let policy_config = PolicyConfig::from_preset(config.preset, ActorOutput::Single);
        policy_config.validate()?;
        let critic_config = config.preset.critic(ActorOutput::Single);
        critic_config.validate()?;
        let policy = policy_config.init_seeded(&device, config.seed);
        let critic = reseed(
            critic_config.init_twin(&device),
            config.seed.wrapping_add(1),
        );
        let online = CriticSide {
            encoder: policy.encoder,
            critic,
        };
        let target = CriticSide {
            encoder: policy_config.encoder.init(&plain),
            critic: critic_config.init_twin(&plain),
        };
        let target = polyak_update(target, &online, 1.0);
        let target_actor = polyak_update(policy_config.actor.init(&plain), &policy.actor, 1.0);
        Ok(Self {
            policy_config,
            critic_config,
            online,
            actor: policy.actor,
            target,
            target_actor,
            critic_optimizer: AdamConfig::new().init(),
            actor_optimizer: AdamConfig::new().init(),
            options: config.td3bc,
            device,
            plain,
            actor_lr: config.learning_rate,
            critic_lr: config.critic_learning_rate,
            decay: config.learning_rate_decay,
            steps: config.steps,
            robot_radius: config.robot_radius,
        })
    }

    /// The architecture of the policy part.
    pub fn policy_config(&self) -> &PolicyConfig {
        &self.policy_config
    }

    /// Header `architecture`: `{"policy": ..., "critic": ...}`.
    pub fn architecture(&self) -> serde_json::Value {
        serde_json::json!({ "policy": self.policy_config, "critic": self.critic_config })
    }

    /// One TD3+BC update of step `step` on `batch` (built with next states);
    /// `rng` draws the target smoothing noise. Returns the [`TD3BC_COLUMNS`]
    /// (the actor columns are NaN on steps without an actor update).
    ///
    /// # Errors
    ///
    /// [`PretrainError::Learn`] if the batch images do not fit.
    pub fn step(
        &mut self,
        step: u64,
        batch: &HostBatch,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<f32>, PretrainError> {
        let b = batch.len();
        let size = batch.size;
        let n = 48 * size * size;
        let lr_scale = self.decay.scale(step, self.steps);
        let o = &self.options;
        let images = images_to_input(&batch.images[..b * n], b, size, &self.device)?;
        let next_images = images_to_input(&batch.images[b * n..], b, size, &self.plain)?;
        let host2 = |v: &[f32], d: &Device| {
            Tensor::<2>::from_data(TensorData::new(v.to_vec(), [v.len() / 2, 2]), d)
        };
        let prev = host2(&batch.prev_action[..2 * b], &self.device);
        let next_prev = host2(&batch.prev_action[2 * b..], &self.plain);
        let radius = |d: &Device| Tensor::<2>::ones([b, 1], d).mul_scalar(self.robot_radius);
        let (low, high) = (self.actor.low, self.actor.high);

        // Target: smoothed target action, clipped double Q.
        let next_feature = self.target.encoder.forward(next_images);
        let next_action =
            self.target_actor
                .forward(next_feature.clone(), next_prev.clone(), radius(&self.plain));
        let noise: Vec<f32> = (0..b)
            .flat_map(|_| [0usize, 1].map(|k| 0.5 * (high[k] - low[k])))
            .map(|half| {
                let g = gaussian(rng);
                (g * o.target_noise).clamp(-o.noise_clip, o.noise_clip) * half
            })
            .collect();
        let noise = Tensor::<3>::from_data(TensorData::new(noise, [b, 1, 2]), &self.plain);
        let next_action = clamp_action(next_action + noise, low, high, &self.plain);
        let q_next = self.target.critic.min(next_feature, next_prev, next_action);
        let reward =
            Tensor::<2>::from_data(TensorData::new(batch.reward.clone(), [b, 1]), &self.plain);
        let not_done = Tensor::<2>::from_data(
            TensorData::new(
                batch
                    .terminated
                    .iter()
                    .map(|t| 1.0 - t)
                    .collect::<Vec<f32>>(),
                [b, 1],
            ),
            &self.plain,
        );
        let y = reward + not_done * q_next.mul_scalar(o.gamma);
        let y = Tensor::<2>::from_data(y.into_data(), &self.device);

        // Critic step (encoder included).
        let action = Tensor::<3>::from_data(
            TensorData::new(batch.action.clone(), [b, 1, 2]),
            &self.device,
        );
        let feature = self.online.encoder.forward(images.clone());
        let (q1, q2) = self
            .online
            .critic
            .forward(feature, prev.clone(), action.clone());
        let critic_loss = (q1 - y.clone()).square().mean() + (q2 - y).square().mean();
        let critic_value = critic_loss.clone().into_scalar::<f32>();
        if !critic_value.is_finite() {
            return Err(PretrainError::NonFiniteLoss {
                step,
                column: "critic loss",
                value: critic_value,
            });
        }
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.online);
        self.online =
            self.critic_optimizer
                .step(self.critic_lr * lr_scale, self.online.clone(), grads);

        let mut values = vec![critic_value, f32::NAN, f32::NAN, f32::NAN];
        if step.is_multiple_of(u64::from(o.policy_delay)) {
            let feature = self.online.encoder.forward(images).detach();
            let pi = self
                .actor
                .forward(feature.clone(), prev.clone(), radius(&self.device));
            // Running batch-norm statistics: with batch statistics a shift of
            // every action of the batch would be normalised away (critic.rs).
            let q = self
                .online
                .critic
                .q1
                .forward_running_stats(feature, prev, pi.clone());
            let lambda = o.alpha / q.clone().abs().mean().into_scalar::<f32>().max(1e-6);
            let q_mean = q.clone().mean();
            let bc = (pi - action).square().mean();
            values[2] = q_mean.clone().into_scalar::<f32>();
            values[3] = bc.clone().into_scalar::<f32>();
            let actor_loss = q_mean.mul_scalar(-lambda) + bc;
            values[1] = actor_loss.clone().into_scalar::<f32>();
            if !values[1].is_finite() {
                // The critic step stands; the actor step and the targets wait.
                return Err(PretrainError::NonFiniteLoss {
                    step,
                    column: "actor loss",
                    value: values[1],
                });
            }
            let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
            self.actor =
                self.actor_optimizer
                    .step(self.actor_lr * lr_scale, self.actor.clone(), grads);
            let target = std::mem::replace(
                &mut self.target,
                CriticSide {
                    encoder: self.policy_config.encoder.init(&self.plain),
                    critic: self.critic_config.init_twin(&self.plain),
                },
            );
            self.target = polyak_update(target, &self.online, o.tau);
            let target_actor = std::mem::replace(
                &mut self.target_actor,
                self.policy_config.actor.init(&self.plain),
            );
            self.target_actor = polyak_update(target_actor, &self.actor, o.tau);
        }
        Ok(values)
    }

    /// Adds every network, target and optimizer to `writer` (`encoder.*`,
    /// `actor.*`, `critic.*`, `target.encoder.*`, `target.actor.*`,
    /// `target.critic.*`, `optimizer.critic`, `optimizer.actor`).
    ///
    /// # Errors
    ///
    /// As [`add_optimizer`].
    pub fn add_to_checkpoint(&self, writer: &mut CheckpointWriter) -> Result<(), PretrainError> {
        writer.add_module("encoder", &self.online.encoder);
        writer.add_module("critic", &self.online.critic);
        writer.add_module("actor", &self.actor);
        writer.add_module("target.encoder", &self.target.encoder);
        writer.add_module("target.critic", &self.target.critic);
        writer.add_module("target.actor", &self.target_actor);
        add_optimizer(writer, "critic", &self.critic_optimizer)?;
        add_optimizer(writer, "actor", &self.actor_optimizer)
    }

    /// Restores everything [`Td3BcTrainer::add_to_checkpoint`] wrote.
    ///
    /// # Errors
    ///
    /// [`PretrainError::Learn`] or [`PretrainError::Resume`].
    pub fn restore(&mut self, checkpoint: &Checkpoint) -> Result<(), PretrainError> {
        let online = self.online.clone();
        self.online = CriticSide {
            encoder: checkpoint.load_module("encoder", online.encoder)?,
            critic: checkpoint.load_module("critic", online.critic)?,
        };
        self.actor = checkpoint.load_module("actor", self.actor.clone())?;
        let target = self.target.clone();
        self.target = CriticSide {
            encoder: checkpoint.load_module("target.encoder", target.encoder)?,
            critic: checkpoint.load_module("target.critic", target.critic)?,
        };
        self.target_actor = checkpoint.load_module("target.actor", self.target_actor.clone())?;
        let critic = std::mem::replace(&mut self.critic_optimizer, AdamConfig::new().init());
        self.critic_optimizer = load_optimizer(checkpoint, "critic", critic)?;
        let actor = std::mem::replace(&mut self.actor_optimizer, AdamConfig::new().init());
        self.actor_optimizer = load_optimizer(checkpoint, "actor", actor)?;
        Ok(())
    }
}

/// A standard normal draw (Box-Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Clamps `[B, T, 2]` actions to `[low, high]` per component.
fn clamp_action(a: Tensor<3>, low: [f32; 2], high: [f32; 2], device: &Device) -> Tensor<3> {
    let lo = Tensor::<3>::from_data(TensorData::new(low.to_vec(), [1, 1, 2]), device);
    let hi = Tensor::<3>::from_data(TensorData::new(high.to_vec(), [1, 1, 2]), device);
    let [b, t, _] = a.dims();
    a.max_pair(lo.expand([b, t, 2]))
        .min_pair(hi.expand([b, t, 2]))
}
