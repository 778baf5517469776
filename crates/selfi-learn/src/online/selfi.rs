//! SELFI, the method (SPEC S8; the paper's Sec. "SELFI learning
//! architecture" and "SELFI implementation"): a TD3 variant whose actor
//! maximises the hybrid objective
//!
//! ```text
//! Q(s, tau) = J(s, tau) + Qbar(s, tau)                     (Eqn. Q = J + Qbar)
//! ```
//!
//! with `J = J_sacson` the differentiable model-based objective and `Qbar` a
//! learned residual on `feature ‖ tau`. The encoder is frozen online, so `s`
//! is the cached feature `g_phi(s)` and the method owns no encoder.
//!
//! One update (cleanrl's TD3 order):
//!
//! ```text
//! tau~ = clip(pi'(s', a_t) + clip(eps, -c, c), low, high)            target smoothing
//! y    = r + gamma (1 - terminated) min_i Qbar'_i(s', tau~)           no J: see below
//! L_Q  = sum_i mean_B (y - Qbar_i(s, a_{t-1}, tau_t))^2               -> Adam on Qbar_1, Qbar_2
//! Qbar'_i <- (1 - rho) Qbar'_i + rho Qbar_i                           every update
//! every policy_delay-th update:
//!   L_pi = -mean_B [ J(s, pi(s)) + w Qbar_1(s, a_{t-1}, pi(s)) ]      -> Adam on pi
//!   pi' <- (1 - rho) pi' + rho pi                                     soft update
//! ```
//!
//! **The critic sees the previous action** `a_{t-1}` (the paper: "to allow
//! the critic to handle any actuator delays"); at `s'` that is `a_t`.
//!
//! **The actor step evaluates `Qbar_1` on its running batch-norm statistics**
//! ([`crate::critic::Critic::forward_running_stats`]): with the batch's own
//! statistics a shift of every action by the same amount is normalised away
//! and `Qbar` could never ask for "slower everywhere".
//!
//! **Critic targets move on every critic update**, as in DDPG/SAC, rather
//! than only with the actor as in TD3: online the critic has only ~2,000
//! updates in 15 laps, and a target that moves half as often lags twice as
//! long behind (the Polyak time constant is `1 / rho` target updates).
//! `critic_target_every_update = false` restores TD3's schedule.
//!
//! **Why the critic target has no J.** The Bellman equation of the hybrid Q,
//! `Q(s, tau) = r + gamma Q(s', pi(s'))`, gives the TD error (Eqn. for y,
//! delta~) `r + gamma [J(s', tau') + Qbar(s', a')] - [J(s, tau) + Qbar(s, a)]`.
//! With the paper's approximation `J(s, tau) ~ gamma J(s', tau')` ("In the TD
//! error calculation, we assume J(s, tau) ~ gamma J(s', tau')") the J terms
//! cancel and `delta~ = r + gamma Qbar(s', a') - Qbar(s, a)`: the critic is
//! trained on the reward alone and J enters only the actor objective.
//!
//! **Terminated vs truncated.** Only `terminated` stops the bootstrap;
//! a truncated transition (an intervention, the end of a lap) still
//! bootstraps from `s_{t+1}`.
//!
//! **Networks and devices.** Actor and critics train on the autodiff device
//! (batch norm in train mode); the targets live on its plain twin (eval-mode
//! batch norm, running statistics Polyak-averaged with the weights); PedNet
//! is frozen on the plain device (J's gradient flows through it to `tau`).
//!
//! **Determinism.** The smoothing noise of update `u` is drawn from
//! `step_rng(seed ^ salt, u)`, so the method's whole state is its networks,
//! optimizers and update counter, all in [`Method::save`]: a resumed run
//! continues bit for bit.

use std::fmt;

use burn::module::{Module, Param};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use rand_chacha::ChaCha8Rng;
use selfi_core::constants::HORIZON;

use crate::actor::{Actor, ActorOutput};
use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::critic::{Critic, CriticConfig, TwinCritic};
use crate::learn_error::LearnError;
use crate::objective::SacsonObjective;
use crate::online::actor_objective::{
    CriticTerm, OnlineActor, actor_objective, online_actor, policy_checkpoint_actor, step_actor,
};
use crate::online::method::{ActorWeights, Method, UpdateStats};
use crate::online::method_checkpoint::{
    add_counter, add_optimizer_state, load_counter, load_optimizer_state,
};
use crate::online::online_batch::OnlineBatch;
use crate::online::selfi_config::SelfiConfig;
use crate::online::target_smoothing::smoothed_target_actions;
use crate::online::transition::Transition;
use crate::pednet::PedNet;
use crate::policy::PolicyConfig;
use crate::pretrain::batch_sampler::step_rng;
use crate::pretrain::polyak::polyak_update;
use crate::seeded_init::reseed;

/// Columns of SELFI's [`UpdateStats`], in order. The `actor_*` columns are
/// `NaN` on critic-only updates.
///
/// - `critic_loss`: `sum_i mean (y - Qbar_i)^2`
/// - `q_mean`: mean `Qbar_1(s, tau_t)` on the batch
/// - `td_target_mean`: mean `y`
/// - `actor_loss`: `-mean (J + w Qbar_1)` at `pi(s)`, before the step
/// - `actor_j`: mean `J(s, pi(s))`
/// - `actor_q`: mean `Qbar_1(s, pi(s))`
/// - `w`: the critic weight of this update
pub const SELFI_COLUMNS: [&str; 7] = [
    "critic_loss",
    "q_mean",
    "td_target_mean",
    "actor_loss",
    "actor_j",
    "actor_q",
    "w",
];

/// Stream salt of the smoothing noise (distinct from batch sampling).
const NOISE_SALT: u64 = 0x5e1f_1000_7a56_e700;

/// Prefix of SELFI's tensors in a checkpoint.
const PREFIX: &str = "selfi";

/// The TD target of a batch and what it was made of (host side, row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct TdTarget {
    /// `y`, `[B]`.
    pub y: Vec<f32>,
    /// `Qbar'_1(s', tau~)`, `[B]`.
    pub target_q1: Vec<f32>,
    /// `Qbar'_2(s', tau~)`, `[B]`.
    pub target_q2: Vec<f32>,
    /// `pi'(s')` before smoothing, `[B, 8, 2]`.
    pub target_plan: Vec<f32>,
    /// `tau~`, the smoothed, clamped target plan the target critics saw, `[B, 8, 2]`.
    pub smoothed_plan: Vec<f32>,
}

/// SELFI's networks, targets, optimizers and update counter (see the module docs).
pub struct Selfi {
    config: SelfiConfig,
    policy_config: PolicyConfig,
    critic_config: CriticConfig,
    actor: Actor,
    target_actor: Actor,
    critic: TwinCritic,
    target_critic: TwinCritic,
    actor_optimizer: ModuleOptimizer,
    critic_optimizer: ModuleOptimizer,
    objective: SacsonObjective,
    pednet: Option<PedNet>,
    device: Device,
    plain: Device,
    updates: u64,
}

impl fmt::Debug for Selfi {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Selfi")
            .field("config", &self.config)
            .field("policy_config", &self.policy_config)
            .field("critic_config", &self.critic_config)
            .field("pednet", &self.pednet.is_some())
            .field("updates", &self.updates)
            .finish_non_exhaustive()
    }
}

/// Host copy of a tensor's values.
fn host<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .expect("f32 tensor data")
}

/// Mean of a tensor as a host scalar.
fn mean<const D: usize>(t: Tensor<D>) -> f32 {
    t.mean().into_scalar::<f32>()
}

/// `param * scale`, as a fresh leaf with the parameter's id and grad setting
/// (also Residual RL's near-zero residual).
pub(crate) fn scale_param<const D: usize>(param: Param<Tensor<D>>, scale: f32) -> Param<Tensor<D>> {
    let value = param.val();
    let (device, shape) = (value.device(), value.dims());
    let values: Vec<f32> = host(value).into_iter().map(|v| v * scale).collect();
    let id = param.id;
    param.transform_for_load(
        Tensor::<D>::from_data(TensorData::new(values, shape), &device),
        id,
    )
}

/// The critic with its output layer's weights and bias multiplied by `scale`.
fn scale_output_layer(mut critic: Critic, scale: f32) -> Critic {
    critic.fc4.weight = scale_param(critic.fc4.weight, scale);
    critic.fc4.bias = critic.fc4.bias.map(|b| scale_param(b, scale));
    critic
}

impl Selfi {
    /// The method's name in configs, checkpoints and tables.
    pub const NAME: &'static str = "selfi";

    /// SELFI starting from the sequence actor `actor` (e.g. SACSoN's) of
    /// architecture `policy_config`, copied onto the autodiff version of
    /// `device`; fresh twin critics drawn from `config.seed` (output layer
    /// scaled by `config.critic_output_init_scale`), the critic layout of
    /// the policy's preset (the default widths for a custom policy);
    /// targets equal to the online networks. `pednet` is the frozen
    /// pedestrian model of `J` (moved to the plain device).
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] for an invalid config, a single-step
    /// actor, or a pedestrian term without a PedNet.
    pub fn new(
        config: SelfiConfig,
        policy_config: &PolicyConfig,
        actor: &Actor,
        pednet: Option<PedNet>,
        device: &Device,
    ) -> Result<Self, LearnError> {
        config.validate()?;
        let OnlineActor {
            actor: online,
            optimizer: actor_optimizer,
            objective,
            pednet,
            device,
        } = online_actor(
            "SELFI",
            "selfi",
            policy_config,
            actor,
            config.objective,
            pednet,
            device,
        )?;
        let plain = device.clone().without_autodiff();
        let critic_config = policy_config.preset().map_or_else(
            || CriticConfig::new(policy_config.actor.feature_dim, ActorOutput::Sequence),
            |p| p.critic(ActorOutput::Sequence),
        );
        let critic_config = critic_config.with_previous_action(config.critic_previous_action);
        critic_config.validate()?;
        let target_actor = polyak_update(policy_config.actor.init(&plain), actor, 1.0);
        let critic = reseed(critic_config.init_twin(&device), config.seed);
        let scale = config.critic_output_init_scale;
        let critic = TwinCritic {
            q1: scale_output_layer(critic.q1, scale),
            q2: scale_output_layer(critic.q2, scale),
        };
        let target_critic = polyak_update(critic_config.init_twin(&plain), &critic, 1.0);
        Ok(Self {
            config,
            policy_config: policy_config.clone(),
            critic_config,
            actor: online,
            target_actor,
            critic,
            target_critic,
            actor_optimizer,
            critic_optimizer: AdamConfig::new().init(),
            objective,
            pednet,
            device,
            plain,
            updates: 0,
        })
    }

    /// SELFI starting from the actor of a policy checkpoint (the SACSoN
    /// policy, `actor.*`; its encoder is the robot's frozen feature extractor).
    ///
    /// # Errors
    ///
    /// As [`crate::policy::Policy::from_checkpoint`] and [`Selfi::new`].
    pub fn from_policy_checkpoint(
        config: SelfiConfig,
        checkpoint: &Checkpoint,
        pednet: Option<PedNet>,
        device: &Device,
    ) -> Result<Self, LearnError> {
        let (policy_config, actor) = policy_checkpoint_actor(checkpoint, device)?;
        Self::new(config, &policy_config, &actor, pednet, device)
    }

    /// The configuration.
    pub fn config(&self) -> &SelfiConfig {
        &self.config
    }

    /// The policy architecture (the exported actor's header).
    pub fn policy_config(&self) -> &PolicyConfig {
        &self.policy_config
    }

    /// The layout of each critic.
    pub fn critic_config(&self) -> &CriticConfig {
        &self.critic_config
    }

    /// The actor being trained (autodiff device, train mode).
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// The target actor `pi'` (plain device).
    pub fn target_actor(&self) -> &Actor {
        &self.target_actor
    }

    /// The twin critics `Qbar_1`, `Qbar_2` (autodiff device, train mode).
    pub fn critic(&self) -> &TwinCritic {
        &self.critic
    }

    /// The target critics `Qbar'_1`, `Qbar'_2` (plain device).
    pub fn target_critic(&self) -> &TwinCritic {
        &self.target_critic
    }

    /// The critic weight `w` the next update uses.
    pub fn q_weight(&self) -> f32 {
        self.config.q_weight.weight(self.updates)
    }

    /// Whether update number `index` (from 0) also updates the actor and the
    /// targets: the 2nd, 4th, ... with `policy_delay = 2`.
    pub fn is_actor_update(&self, index: u64) -> bool {
        (index + 1).is_multiple_of(u64::from(self.config.policy_delay))
    }

    fn feature_dim(&self) -> usize {
        self.policy_config.actor.feature_dim
    }

    fn noise_rng(&self, update: u64) -> ChaCha8Rng {
        step_rng(self.config.seed ^ NOISE_SALT, update)
    }

    /// The TD target the next update would regress on (same smoothing noise).
    ///
    /// # Errors
    ///
    /// As [`Method::update`].
    pub fn td_target(&self, batch: &[&Transition]) -> Result<TdTarget, LearnError> {
        let batch = OnlineBatch::new(batch, self.feature_dim())?;
        let (y, parts) = self.critic_target(&batch, &mut self.noise_rng(self.updates));
        let [target_q1, target_q2, target_plan, smoothed_plan] = parts;
        Ok(TdTarget {
            y: host(y),
            target_q1: host(target_q1),
            target_q2: host(target_q2),
            target_plan: host(target_plan),
            smoothed_plan: host(smoothed_plan),
        })
    }

    /// `y = r + gamma (1 - terminated) min_i Qbar'_i(s', tau~)` on the plain
    /// device, `[B, 1]`, with its parts `(Qbar'_1, Qbar'_2` as `[B, 1]`,
    /// `pi'(s')`, `tau~` as `[B, 8, 2])`, flattened to rank 1.
    fn critic_target(
        &self,
        batch: &OnlineBatch<'_>,
        rng: &mut ChaCha8Rng,
    ) -> (Tensor<2>, [Tensor<1>; 4]) {
        let (c, p) = (&self.config, &self.plain);
        let (low, high) = (self.target_actor.low, self.target_actor.high);
        let b = batch.len();
        let next_features = batch.next_features(p);
        // a' = pi'(s'), the target actor's plan at s' (previous action a_t).
        let target_plan = self.target_actor.forward(
            next_features.clone(),
            batch.next_prev_action(p),
            batch.robot_radius(c.robot_radius, p),
        );
        // tau~ = clip(a' + clip(eps, -c, c), low, high): TD3 target policy smoothing.
        let smoothed = smoothed_target_actions(
            target_plan.clone(),
            rng,
            low,
            high,
            c.target_noise,
            c.noise_clip,
        );
        // Clipped double Q: min_i Qbar'_i(s', tau~).
        // The critic's previous-action input at s' is a_t.
        let (q1, q2) =
            self.target_critic
                .forward(next_features, batch.next_prev_action(p), smoothed.clone());
        let q_next = q1.clone().min_pair(q2.clone());
        // y = r + gamma (1 - terminated) min_i Qbar'_i: the paper's Eqn. for y
        // with J(s, tau) ~ gamma J(s', tau'), so no J term (module docs).
        let y = batch.reward(p) + batch.not_terminated(p) * q_next.mul_scalar(c.gamma);
        let flat3 = |t: Tensor<3>| t.reshape([b * HORIZON * 2]);
        (
            y,
            [
                q1.reshape([b]),
                q2.reshape([b]),
                flat3(target_plan),
                flat3(smoothed),
            ],
        )
    }
}

impl Method for Selfi {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn updates(&self) -> u64 {
        self.updates
    }

    fn update(&mut self, batch: &[&Transition]) -> Result<UpdateStats, LearnError> {
        let batch = OnlineBatch::new(batch, self.feature_dim())?;
        let d = self.device.clone();
        let index = self.updates;
        let w = self.config.q_weight.weight(index);

        // Critic target (TD3 with the paper's J approximation; see critic_target).
        let (y, _) = self.critic_target(&batch, &mut self.noise_rng(index));
        let td_target_mean = mean(y.clone());
        let y = Tensor::<2>::from_data(y.into_data(), &d);

        // Critic step: minimise sum_i mean_B (y - Qbar_i(s, tau_t))^2 (the
        // paper's TD error delta~ squared), tau_t the executed plan.
        let (q1, q2) =
            self.critic
                .forward(batch.features(&d), batch.prev_action(&d), batch.plan(&d));
        let q_mean = mean(q1.clone());
        let critic_loss = (q1 - y.clone()).square().mean() + (q2 - y).square().mean();
        let critic_value = critic_loss.clone().into_scalar::<f32>();
        if !critic_value.is_finite() {
            // A non-finite loss is never stepped on: the networks, their
            // targets and the optimizers stay as they were (the learner
            // counts these and stops the run after too many).
            self.updates += 1;
            let values = [
                critic_value,
                q_mean,
                td_target_mean,
                f32::NAN,
                f32::NAN,
                f32::NAN,
                w,
            ];
            return Ok(UpdateStats {
                values: SELFI_COLUMNS.into_iter().zip(values).collect(),
                skipped: Some(format!("critic loss is {critic_value}")),
            });
        }
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critic);
        self.critic = self.critic_optimizer.step(
            self.config.critic_learning_rate,
            self.critic.clone(),
            grads,
        );

        let (mut actor_loss, mut actor_j, mut actor_q) = (f32::NAN, f32::NAN, f32::NAN);
        let mut skipped = None;
        if self.is_actor_update(index) {
            // Actor step: maximise Q(s, pi(s)) = J(s, pi(s)) + w Qbar_1(s, pi(s))
            // (the paper's Eqn. Q = J + Qbar), back-propagating through J
            // (PedNet frozen) and through the critic.
            let objective = actor_objective(
                &self.actor,
                Some(CriticTerm {
                    critic: &self.critic.q1,
                    weight: w,
                    batch_statistics: self.config.actor_step_batch_statistics,
                }),
                &self.objective,
                self.pednet.as_ref(),
                &batch,
                self.config.robot_radius,
                &d,
            )?;
            actor_j = mean(objective.j.total.clone());
            actor_q = objective.q.clone().map_or(f32::NAN, mean);
            actor_loss = objective.loss.clone().into_scalar::<f32>();
            if actor_loss.is_finite() {
                self.actor = step_actor(
                    self.actor.clone(),
                    &mut self.actor_optimizer,
                    self.config.actor_learning_rate,
                    objective.loss,
                );
                // Soft target update of the actor: target <- (1 - rho) target + rho online.
                let rho = self.config.target_update_rate;
                self.target_actor = polyak_update(self.target_actor.clone(), &self.actor, rho);
                if !self.config.critic_target_every_update {
                    self.target_critic =
                        polyak_update(self.target_critic.clone(), &self.critic, rho);
                }
            } else {
                // The critic step above stands; the actor is not stepped.
                skipped = Some(format!("actor loss is {actor_loss}"));
            }
        }
        if self.config.critic_target_every_update {
            // The critic targets follow every critic step (module docs).
            let rho = self.config.target_update_rate;
            self.target_critic = polyak_update(self.target_critic.clone(), &self.critic, rho);
        }
        self.updates += 1;
        let values = [
            critic_value,
            q_mean,
            td_target_mean,
            actor_loss,
            actor_j,
            actor_q,
            w,
        ];
        Ok(UpdateStats {
            values: SELFI_COLUMNS.into_iter().zip(values).collect(),
            skipped,
        })
    }

    fn export_actor(&self) -> Result<ActorWeights, LearnError> {
        ActorWeights::from_actor(&self.actor, &self.policy_config, Self::NAME, self.updates)
    }

    fn critic_values(&self, transitions: &[&Transition]) -> Result<Option<Vec<f32>>, LearnError> {
        let (actor, critic) = (self.actor.valid(), self.critic.q1.valid());
        let p = &self.plain;
        let mut values = Vec::with_capacity(transitions.len());
        for chunk in transitions.chunks(256) {
            let batch = OnlineBatch::new(chunk, self.feature_dim())?;
            let features = batch.features(p);
            let prev = batch.prev_action(p);
            let plan = actor.forward(
                features.clone(),
                prev.clone(),
                batch.robot_radius(self.config.robot_radius, p),
            );
            values.extend(host(critic.forward(features, prev, plan)));
        }
        Ok(Some(values))
    }

    fn save(&self, writer: &mut CheckpointWriter) -> Result<(), LearnError> {
        writer.add_module(&format!("{PREFIX}.actor"), &self.actor);
        writer.add_module(&format!("{PREFIX}.target_actor"), &self.target_actor);
        writer.add_module(&format!("{PREFIX}.critic"), &self.critic);
        writer.add_module(&format!("{PREFIX}.target_critic"), &self.target_critic);
        add_optimizer_state(writer, &format!("{PREFIX}.actor"), &self.actor_optimizer)?;
        add_optimizer_state(writer, &format!("{PREFIX}.critic"), &self.critic_optimizer)?;
        add_counter(writer, &format!("{PREFIX}.updates"), self.updates);
        Ok(())
    }

    fn load(&mut self, checkpoint: &Checkpoint) -> Result<(), LearnError> {
        // Into fresh modules: loading maps batch-norm running state in place,
        // so a failure half-way must not touch the method's own networks.
        let name = |part: &str| format!("{PREFIX}.{part}");
        let (actor_config, critic_config) = (&self.policy_config.actor, &self.critic_config);
        let actor = checkpoint.load_module(&name("actor"), actor_config.init(&self.device))?;
        let target_actor =
            checkpoint.load_module(&name("target_actor"), actor_config.init(&self.plain))?;
        let critic =
            checkpoint.load_module(&name("critic"), critic_config.init_twin(&self.device))?;
        let target_critic =
            checkpoint.load_module(&name("target_critic"), critic_config.init_twin(&self.plain))?;
        let actor_optimizer =
            load_optimizer_state(checkpoint, &name("actor"), AdamConfig::new().init())?;
        let critic_optimizer =
            load_optimizer_state(checkpoint, &name("critic"), AdamConfig::new().init())?;
        let updates = load_counter(checkpoint, &name("updates"))?;
        // Everything read: only now change the method.
        self.actor = actor;
        self.target_actor = target_actor;
        self.critic = critic;
        self.target_critic = target_critic;
        self.actor_optimizer = actor_optimizer;
        self.critic_optimizer = critic_optimizer;
        self.updates = updates;
        Ok(())
    }
}
