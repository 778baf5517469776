//! The single-step TD3 learner every TD3 baseline runs (SPEC S9.2–5:
//! TD3+BC → TD3, FastRLAP, Residual RL, Residual RL†; Fujimoto et al. 2018):
//! one `(v, omega)` actor, twin critics on the executed action, target
//! networks, the encoder frozen (features are cached with the transitions,
//! as for SELFI). The baselines differ only in where their networks start
//! ([`Td3Start`]) and, for Residual RL, in a frozen base policy whose first
//! action the actor's output is added to ([`crate::residual_policy`]).
//!
//! One update (cleanrl's TD3 order; `pi` is the executed policy: `pi_theta`,
//! or `clip(pi_base(s)_0 + pi_theta(s))` with a base):
//!
//! ```text
//! a~   = clip(pi'(s', a_t) + clip(eps, -c, c), low, high)               target smoothing
//! y    = r + gamma (1 - terminated) min_i Q'_i(s', a_t, a~)
//! L_Q  = sum_i mean_B (y - Q_i(s, a_{t-1}, a_t))^2                      -> Adam on Q_1, Q_2
//! Q'_i <- (1 - rho) Q'_i + rho Q_i                                      every update (SELFI's schedule)
//! every policy_delay-th update:
//!   L_pi = -mean_B Q_1(s, a_{t-1}, pi(s))    (running BN statistics)   -> Adam on pi_theta
//!   pi'  <- (1 - rho) pi' + rho pi_theta
//! ```
//!
//! `a_t` is the executed first action of the transition (`plan[0]`, with the
//! robot's exploration noise), the only action a single-step critic sees.
//! The critic sees the previous action `a_{t-1}` as SELFI's does.
//! `low`, `high` are the executed action's bounds (the base's for a
//! residual policy).
//!
//! **Same machinery as SELFI.** Reward, replay (online + offline halves),
//! update schedule, the running-statistics actor step, the non-finite-loss
//! rule and the checkpoint layout (networks, targets, Adam states and the
//! update counter under the method's prefix) are SELFI's; the smoothing
//! noise of update `u` is `step_rng(seed ^ salt, u)`, so a resumed run
//! continues bit for bit. The frozen base is not saved: it is re-read from
//! `--init`, which a resume must give unchanged.

use std::fmt;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor};
use rand_chacha::ChaCha8Rng;

use crate::actor::{Actor, ActorConfig, ActorOutput};
use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::critic::{CriticConfig, TwinCritic};
use crate::learn_error::LearnError;
use crate::online::method::{ActorWeights, UpdateStats};
use crate::online::method_checkpoint::{
    add_counter, add_optimizer_state, load_counter, load_optimizer_state,
};
use crate::online::online_batch::OnlineBatch;
use crate::online::target_smoothing::smoothed_target_actions;
use crate::online::td3_config::Td3Config;
use crate::online::transition::Transition;
use crate::policy::PolicyConfig;
use crate::pretrain::batch_sampler::step_rng;
use crate::pretrain::polyak::polyak_update;
use crate::residual_policy::{base_first_action, residual_action};
use crate::seeded_init::reseed;

/// Columns of the TD3 baselines' [`UpdateStats`], in order (the `actor_*`
/// ones are `NaN` on critic-only updates).
///
/// - `critic_loss`: `sum_i mean (y - Q_i)^2`
/// - `q_mean`: mean `Q_1(s, a_{t-1}, a_t)` on the batch
/// - `td_target_mean`: mean `y`
/// - `actor_loss`: `-mean Q_1(s, a_{t-1}, pi(s))`, before the step
/// - `actor_residual`: mean `|pi_theta(s)|` over both components (the
///   residual's size; for a plain actor, the mean `|action|`)
pub const TD3_COLUMNS: [&str; 5] = [
    "critic_loss",
    "q_mean",
    "td_target_mean",
    "actor_loss",
    "actor_residual",
];

/// Stream salt of the smoothing noise (distinct from SELFI's and from batch sampling).
const NOISE_SALT: u64 = 0x7d3b_a5e1_1e00_0001;

/// Where a TD3 learner's networks start.
#[derive(Debug)]
pub struct Td3Start {
    /// The exported policy's architecture (encoder + single-step actor, plus
    /// the base's layout for a residual policy).
    pub policy_config: PolicyConfig,
    /// The starting actor `pi_theta` (any device; copied).
    pub actor: Actor,
    /// The frozen base policy's actor of a residual policy (any device; copied).
    pub base: Option<Actor>,
    /// Pre-trained twin critics and their layout (TD3+BC → TD3); `None`:
    /// fresh critics of the preset's single-step layout drawn from the seed.
    pub critic: Option<(CriticConfig, TwinCritic)>,
}

/// A single-step TD3 learner (see the module docs).
pub struct Td3Agent {
    name: &'static str,
    config: Td3Config,
    seed: u64,
    policy_config: PolicyConfig,
    critic_config: CriticConfig,
    actor: Actor,
    target_actor: Actor,
    base: Option<Actor>,
    critic: TwinCritic,
    target_critic: TwinCritic,
    actor_optimizer: ModuleOptimizer,
    critic_optimizer: ModuleOptimizer,
    device: Device,
    plain: Device,
    updates: u64,
}

impl fmt::Debug for Td3Agent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Td3Agent")
            .field("name", &self.name)
            .field("config", &self.config)
            .field("policy_config", &self.policy_config)
            .field("critic_config", &self.critic_config)
            .field("updates", &self.updates)
            .finish_non_exhaustive()
    }
}

/// Mean of a tensor as a host scalar.
fn mean<const D: usize>(t: Tensor<D>) -> f32 {
    t.mean().into_scalar::<f32>()
}

/// A copy of `tensor` on `device` (through host data: the base runs on the
/// plain device, the actor step on the autodiff one).
fn moved<const D: usize>(tensor: Tensor<D>, device: &Device) -> Tensor<D> {
    Tensor::from_data(tensor.into_data(), device)
}

/// A fresh single-step actor with the layout of `like` (widths, batch-norm
/// settings), output [`ActorOutput::Single`] and `bounds`, drawn from `seed`
/// on the plain version of `device`.
///
/// # Errors
///
/// [`LearnError::InvalidConfig`] if the layout or the bounds are invalid.
pub fn fresh_single_step_actor(
    like: &ActorConfig,
    bounds: selfi_core::ActionBounds,
    seed: u64,
    device: &Device,
) -> Result<(ActorConfig, Actor), LearnError> {
    let config = ActorConfig {
        output: ActorOutput::Single,
        ..like.clone()
    }
    .with_bounds(bounds);
    config.validate()?;
    let plain = device.clone().without_autodiff();
    let actor = reseed(config.init(&plain), seed);
    Ok((config, actor))
}

/// Refuses `checkpoint` as `--init` unless `pretrain --method <method>`
/// wrote it; the error names what was `wanted` and what the file is.
///
/// # Errors
///
/// [`LearnError::CheckpointMismatch`].
pub fn expect_init_method(
    checkpoint: &Checkpoint,
    method: &str,
    wanted: &str,
) -> Result<(), LearnError> {
    let meta = checkpoint.meta();
    if meta.method == method {
        return Ok(());
    }
    let critic = if checkpoint.has_group("critic") {
        "with twin critics"
    } else {
        "no critic"
    };
    Err(LearnError::CheckpointMismatch {
        path: checkpoint.path().to_path_buf(),
        expected: wanted.to_string(),
        found: format!(
            "a `{}` checkpoint ({}, {critic})",
            meta.method,
            meta.describe()
        ),
    })
}

impl Td3Agent {
    /// A TD3 learner named `name` (its checkpoint prefix too) from `start`,
    /// with `seed` for fresh critics and the smoothing noise, on the
    /// autodiff version of `device` (targets and base on its plain twin).
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] for an invalid config or architecture,
    /// or a sequence actor.
    pub fn new(
        name: &'static str,
        config: Td3Config,
        seed: u64,
        start: Td3Start,
        device: &Device,
    ) -> Result<Self, LearnError> {
        config.validate()?;
        let Td3Start {
            policy_config,
            actor,
            base,
            critic,
        } = start;
        policy_config.validate()?;
        if policy_config.actor.output != ActorOutput::Single {
            return Err(LearnError::InvalidConfig(format!(
                "{name} needs a single-step actor (one (v, omega)); the policy has a sequence actor"
            )));
        }
        let device = device.clone().autodiff();
        let plain = device.clone().without_autodiff();
        let actor_config = &policy_config.actor;
        let online_actor = polyak_update(actor_config.init(&device), &actor, 1.0);
        let target_actor = polyak_update(actor_config.init(&plain), &actor, 1.0);
        let base = match (&policy_config.base, base) {
            (Some(c), Some(b)) => Some(polyak_update(c.init(&plain), &b, 1.0)),
            (None, None) => None,
            _ => {
                return Err(LearnError::InvalidConfig(format!(
                    "{name}: the policy's base layout and the base actor must be given together"
                )));
            }
        };
        let (critic_config, critic) = match critic {
            Some((c, twin)) => {
                c.validate()?;
                let copy = polyak_update(c.init_twin(&device), &twin, 1.0);
                (c, copy)
            }
            None => {
                let c = policy_config.preset().map_or_else(
                    || CriticConfig::new(actor_config.feature_dim, ActorOutput::Single),
                    |p| p.critic(ActorOutput::Single),
                );
                c.validate()?;
                let twin = reseed(c.init_twin(&device), seed);
                (c, twin)
            }
        };
        if critic_config.action != ActorOutput::Single
            || critic_config.feature_dim != actor_config.feature_dim
        {
            return Err(LearnError::InvalidConfig(format!(
                "{name}: the critic takes {} features and {} actions; the policy needs {} and single",
                critic_config.feature_dim,
                critic_config.action.name(),
                actor_config.feature_dim
            )));
        }
        let target_critic = polyak_update(critic_config.init_twin(&plain), &critic, 1.0);
        Ok(Self {
            name,
            config,
            seed,
            policy_config,
            critic_config,
            actor: online_actor,
            target_actor,
            base,
            critic,
            target_critic,
            actor_optimizer: AdamConfig::new().init(),
            critic_optimizer: AdamConfig::new().init(),
            device,
            plain,
            updates: 0,
        })
    }

    /// The method's name (and checkpoint prefix).
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// The configuration.
    pub fn config(&self) -> &Td3Config {
        &self.config
    }

    /// The exported policy's architecture.
    pub fn policy_config(&self) -> &PolicyConfig {
        &self.policy_config
    }

    /// The layout of each critic.
    pub fn critic_config(&self) -> &CriticConfig {
        &self.critic_config
    }

    /// The actor being trained, `pi_theta` (autodiff device, train mode).
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// The frozen base of a residual policy (plain device, eval mode).
    pub fn base(&self) -> Option<&Actor> {
        self.base.as_ref()
    }

    /// The twin critics (autodiff device, train mode).
    pub fn critic(&self) -> &TwinCritic {
        &self.critic
    }

    /// Gradient updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Whether update number `index` (from 0) also steps the actor.
    pub fn is_actor_update(&self, index: u64) -> bool {
        (index + 1).is_multiple_of(u64::from(self.config.policy_delay))
    }

    /// Bounds `(low, high)` of the executed action.
    fn bounds(&self) -> ([f32; 2], [f32; 2]) {
        let a = self.base.as_ref().unwrap_or(&self.target_actor);
        (a.low, a.high)
    }

    fn noise_rng(&self, update: u64) -> ChaCha8Rng {
        step_rng(self.seed ^ NOISE_SALT, update)
    }

    /// The base's first action at `s` (`next = false`) or `s'` of `batch`,
    /// on `device`; `None` without a base.
    fn base_actions(
        &self,
        batch: &OnlineBatch<'_>,
        next: bool,
        device: &Device,
    ) -> Option<Tensor<3>> {
        let base = self.base.as_ref()?;
        let p = &self.plain;
        let (features, prev) = if next {
            (batch.next_features(p), batch.next_prev_action(p))
        } else {
            (batch.features(p), batch.prev_action(p))
        };
        let radius = batch.robot_radius(self.config.robot_radius, p);
        Some(moved(
            base_first_action(base, features, prev, radius),
            device,
        ))
    }

    /// The executed policy's action and `actor`'s own output, `[B, 1, 2]` each.
    fn act(
        &self,
        actor: &Actor,
        base_first: Option<Tensor<3>>,
        features: Tensor<2>,
        prev: Tensor<2>,
        radius: Tensor<2>,
    ) -> (Tensor<3>, Tensor<3>) {
        let own = actor.forward(features, prev, radius);
        let executed = match base_first {
            Some(first) => {
                let (low, high) = self.bounds();
                residual_action(first, own.clone(), low, high)
            }
            None => own.clone(),
        };
        (executed, own)
    }

    /// One TD3 update on `batch` (see the module docs); returns the [`TD3_COLUMNS`].
    ///
    /// # Errors
    ///
    /// As [`OnlineBatch::new`].
    pub fn update(&mut self, batch: &[&Transition]) -> Result<UpdateStats, LearnError> {
        let batch = OnlineBatch::new(batch, self.policy_config.actor.feature_dim)?;
        let (d, p) = (self.device.clone(), self.plain.clone());
        let index = self.updates;
        let c = self.config.clone();
        let (low, high) = self.bounds();

        // a~ = clip(pi'(s', a_t) + clip(eps, -c, c), low, high): target smoothing.
        let (target_action, _) = self.act(
            &self.target_actor,
            self.base_actions(&batch, true, &p),
            batch.next_features(&p),
            batch.next_prev_action(&p),
            batch.robot_radius(c.robot_radius, &p),
        );
        let smoothed = smoothed_target_actions(
            target_action,
            &mut self.noise_rng(index),
            low,
            high,
            c.target_noise,
            c.noise_clip,
        );
        // y = r + gamma (1 - terminated) min_i Q'_i(s', a_t, a~): clipped double Q.
        let q_next = self.target_critic.min(
            batch.next_features(&p),
            batch.next_prev_action(&p),
            smoothed,
        );
        let y = batch.reward(&p) + batch.not_terminated(&p) * q_next.mul_scalar(c.gamma);
        let td_target_mean = mean(y.clone());
        let y = moved(y, &d);

        // Critic step: sum_i mean_B (y - Q_i(s, a_{t-1}, a_t))^2, a_t executed.
        let (q1, q2) =
            self.critic
                .forward(batch.features(&d), batch.prev_action(&d), batch.action(&d));
        let q_mean = mean(q1.clone());
        let critic_loss = (q1 - y.clone()).square().mean() + (q2 - y).square().mean();
        let critic_value = critic_loss.clone().into_scalar::<f32>();
        let stats = |values: [f32; 5], skipped: Option<String>| UpdateStats {
            values: TD3_COLUMNS.into_iter().zip(values).collect(),
            skipped,
        };
        if !critic_value.is_finite() {
            // Never stepped on: networks, targets and optimizers stay as they were.
            self.updates += 1;
            return Ok(stats(
                [critic_value, q_mean, td_target_mean, f32::NAN, f32::NAN],
                Some(format!("critic loss is {critic_value}")),
            ));
        }
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critic);
        self.critic =
            self.critic_optimizer
                .step(c.critic_learning_rate, self.critic.clone(), grads);

        let (mut actor_loss, mut actor_residual) = (f32::NAN, f32::NAN);
        let mut skipped = None;
        if self.is_actor_update(index) {
            // Actor step: maximise Q_1(s, a_{t-1}, pi(s)) on the critic's running
            // batch-norm statistics (a uniform shift of the batch's actions
            // must reach Q_1, critic.rs).
            let features = batch.features(&d);
            let prev = batch.prev_action(&d);
            let (pi, own) = self.act(
                &self.actor,
                self.base_actions(&batch, false, &d),
                features.clone(),
                prev.clone(),
                batch.robot_radius(c.robot_radius, &d),
            );
            actor_residual = mean(own.abs());
            let q = self.critic.q1.forward_running_stats(features, prev, pi);
            let loss = q.mean().neg();
            actor_loss = loss.clone().into_scalar::<f32>();
            if actor_loss.is_finite() {
                let grads = GradientsParams::from_grads(loss.backward(), &self.actor);
                self.actor =
                    self.actor_optimizer
                        .step(c.actor_learning_rate, self.actor.clone(), grads);
                let rho = c.target_update_rate;
                self.target_actor = polyak_update(self.target_actor.clone(), &self.actor, rho);
                if !c.critic_target_every_update {
                    self.target_critic =
                        polyak_update(self.target_critic.clone(), &self.critic, rho);
                }
            } else {
                // The critic step above stands; the actor is not stepped.
                skipped = Some(format!("actor loss is {actor_loss}"));
            }
        }
        if c.critic_target_every_update {
            let rho = c.target_update_rate;
            self.target_critic = polyak_update(self.target_critic.clone(), &self.critic, rho);
        }
        self.updates += 1;
        Ok(stats(
            [
                critic_value,
                q_mean,
                td_target_mean,
                actor_loss,
                actor_residual,
            ],
            skipped,
        ))
    }

    /// The actor `pi_theta` for the robot, stamped with `version = updates`
    /// (a residual policy's header names its base's layout; the base's
    /// weights ship with the encoder, [`Td3Agent::base`]).
    ///
    /// # Errors
    ///
    /// As [`ActorWeights::from_actor`].
    pub fn export_actor(&self) -> Result<ActorWeights, LearnError> {
        ActorWeights::from_actor(&self.actor, &self.policy_config, self.name, self.updates)
    }

    /// `Q_1(s, a_{t-1}, pi(s))` in eval mode at each transition's state.
    ///
    /// # Errors
    ///
    /// As [`OnlineBatch::new`].
    pub fn critic_values(&self, transitions: &[&Transition]) -> Result<Vec<f32>, LearnError> {
        let (actor, critic) = (self.actor.valid(), self.critic.q1.valid());
        let p = &self.plain;
        let mut values = Vec::with_capacity(transitions.len());
        for chunk in transitions.chunks(256) {
            let batch = OnlineBatch::new(chunk, self.policy_config.actor.feature_dim)?;
            let features = batch.features(p);
            let prev = batch.prev_action(p);
            let (pi, _) = self.act(
                &actor,
                self.base_actions(&batch, false, p),
                features.clone(),
                prev.clone(),
                batch.robot_radius(self.config.robot_radius, p),
            );
            let q = critic.forward(features, prev, pi);
            values.extend(q.try_into_vec_as::<f32>().expect("f32 critic values"));
        }
        Ok(values)
    }

    /// Adds networks, targets, Adam states and the update counter under
    /// `<name>.*` (the base is not saved: it comes from `--init`).
    ///
    /// # Errors
    ///
    /// As [`add_optimizer_state`].
    pub fn save(&self, writer: &mut CheckpointWriter) -> Result<(), LearnError> {
        let name = |part: &str| format!("{}.{part}", self.name);
        writer.add_module(&name("actor"), &self.actor);
        writer.add_module(&name("target_actor"), &self.target_actor);
        writer.add_module(&name("critic"), &self.critic);
        writer.add_module(&name("target_critic"), &self.target_critic);
        add_optimizer_state(writer, &name("actor"), &self.actor_optimizer)?;
        add_optimizer_state(writer, &name("critic"), &self.critic_optimizer)?;
        add_counter(writer, &name("updates"), self.updates);
        Ok(())
    }

    /// Restores what [`Td3Agent::save`] wrote; nothing changes on an error.
    ///
    /// # Errors
    ///
    /// A [`LearnError`] naming the missing or mismatched tensor.
    pub fn load(&mut self, checkpoint: &Checkpoint) -> Result<(), LearnError> {
        let name = |part: &str| format!("{}.{part}", self.name);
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

/// The `Method` items every TD3 baseline forwards to its `agent: Td3Agent`
/// field unchanged (`updates`, `update`, `export_actor`, `save`,
/// `critic_values`, `load`); a method writes `name` (and anything it does
/// differently) itself and this inside its `impl Method`.
macro_rules! delegate_to_td3_agent {
    () => {
        fn updates(&self) -> u64 {
            self.agent.updates()
        }

        fn update(&mut self, batch: &[&Transition]) -> Result<UpdateStats, LearnError> {
            self.agent.update(batch)
        }

        fn export_actor(&self) -> Result<ActorWeights, LearnError> {
            self.agent.export_actor()
        }

        fn save(&self, writer: &mut CheckpointWriter) -> Result<(), LearnError> {
            self.agent.save(writer)
        }

        fn critic_values(
            &self,
            transitions: &[&Transition],
        ) -> Result<Option<Vec<f32>>, LearnError> {
            self.agent.critic_values(transitions).map(Some)
        }

        fn load(&mut self, checkpoint: &Checkpoint) -> Result<(), LearnError> {
            self.agent.load(checkpoint)
        }
    };
}
pub(crate) use delegate_to_td3_agent;
