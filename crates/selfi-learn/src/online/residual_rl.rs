//! Residual RL (SPEC S9.4–5; Johannink et al. 2019): the executed action is
//! a frozen pre-trained policy's plus a learned residual,
//!
//! ```text
//! a = clip(pi_base(s)_0 + pi_RL(s), low, high)            (the paper's a = pi_base(s) + pi_RL(s))
//! ```
//!
//! with `pi_RL` a single-step actor trained online by TD3 and initialised
//! near zero (its output layer's weights and bias scaled by
//! `td3.residual_output_init_scale`, so the first actions are the base's),
//! the critic on the executed action `a`. Two bases ([`ResidualBase`]):
//! the **pose-only** policy, maximising only `sum r^pose`
//! (`selfi pretrain --method pose-only`; the paper's "Residual RL"), and the
//! **SACSoN** policy (`--method sacson`; "Residual RL†").
//!
//! `--init` is the base policy's checkpoint: its encoder is the robot's
//! frozen feature extractor and its actor the frozen `pi_base`; the residual
//! actor (the base actor's widths, [`crate::residual_policy::residual_bounds`])
//! and the critics start fresh from the seed. The update is
//! [`crate::online::td3_agent`]'s with `pi(s) = clip(pi_base(s)_0 + pi_RL(s))`:
//!
//! ```text
//! y    = r + gamma (1 - terminated) min_i Q'_i(s', a_t, clip(pi'(s') + eps~))
//! L_Q  = sum_i mean_B (y - Q_i(s, a_{t-1}, a_t))^2
//! L_pi = -mean_B Q_1(s, a_{t-1}, pi(s))     -> Adam on pi_RL only, every policy_delay-th update
//! ```
//!
//! The exported policy is a residual [`crate::Policy`] (`base.*` beside
//! `actor.*`), which the robot and `selfi eval` run as they run any policy.

use burn::tensor::Device;

use crate::actor::Actor;
use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::learn_error::LearnError;
use crate::online::actor_objective::policy_checkpoint_actor;
use crate::online::method::{ActorWeights, Method, UpdateStats};
use crate::online::selfi::scale_param;
use crate::online::td3_agent::{
    Td3Agent, Td3Start, delegate_to_td3_agent, expect_init_method, fresh_single_step_actor,
};
use crate::online::td3_config::Td3Config;
use crate::online::transition::Transition;
use crate::residual_policy::residual_bounds;

/// Which pre-trained policy is `pi_base`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ResidualBase {
    /// The pose-only policy (`selfi pretrain --method pose-only`): Residual RL.
    PoseOnly,
    /// The SACSoN policy (`selfi pretrain --method sacson`): Residual RL†.
    Sacson,
}

impl ResidualBase {
    /// The online method's name with this base.
    pub fn method_name(self) -> &'static str {
        match self {
            ResidualBase::PoseOnly => "residual-rl",
            ResidualBase::Sacson => "residual-rl-sacson",
        }
    }

    /// The `selfi pretrain --method` that writes this base.
    pub fn pretrain_method(self) -> &'static str {
        match self {
            ResidualBase::PoseOnly => "pose-only",
            ResidualBase::Sacson => "sacson",
        }
    }
}

/// Residual RL over a frozen base policy (see the module docs).
#[derive(Debug)]
pub struct ResidualRl {
    base_kind: ResidualBase,
    agent: Td3Agent,
}

impl ResidualRl {
    /// Residual RL over the base policy of `checkpoint` (written by
    /// `selfi pretrain --method <base.pretrain_method()>`); residual actor and
    /// critics drawn from `seed`.
    ///
    /// # Errors
    ///
    /// [`LearnError::CheckpointMismatch`] naming what the file is if another
    /// method wrote it; as [`Td3Agent::new`].
    pub fn from_base_checkpoint(
        base: ResidualBase,
        config: Td3Config,
        seed: u64,
        checkpoint: &Checkpoint,
        device: &Device,
    ) -> Result<Self, LearnError> {
        let wanted = format!(
            "the {} base policy (encoder + actor) from `selfi pretrain --method {}`",
            base.pretrain_method(),
            base.pretrain_method()
        );
        expect_init_method(checkpoint, base.pretrain_method(), &wanted)?;
        let (base_policy, base_actor) = policy_checkpoint_actor(checkpoint, device)?;
        let bounds = residual_bounds(base_policy.actor.bounds);
        let (residual_config, residual) =
            fresh_single_step_actor(&base_policy.actor, bounds, seed.wrapping_add(1), device)?;
        let residual = near_zero_output(residual, config.residual_output_init_scale);
        let policy_config = base_policy
            .clone()
            .with_residual(residual_config, base_policy.actor.clone());
        let start = Td3Start {
            policy_config,
            actor: residual,
            base: Some(base_actor),
            critic: None,
        };
        Ok(Self {
            base_kind: base,
            agent: Td3Agent::new(base.method_name(), config, seed, start, device)?,
        })
    }

    /// Which base this runs on.
    pub fn base_kind(&self) -> ResidualBase {
        self.base_kind
    }

    /// The TD3 learner (its actor is `pi_RL`).
    pub fn agent(&self) -> &Td3Agent {
        &self.agent
    }
}

/// `actor` with its output layer's weights and bias multiplied by `scale`
/// (tanh of a near-zero input: a near-zero residual within symmetric bounds).
fn near_zero_output(mut actor: Actor, scale: f32) -> Actor {
    actor.fc2.weight = scale_param(actor.fc2.weight, scale);
    actor.fc2.bias = actor.fc2.bias.map(|b| scale_param(b, scale));
    actor
}

impl Method for ResidualRl {
    fn name(&self) -> &'static str {
        self.base_kind.method_name()
    }

    fn base_actor(&self) -> Option<Actor> {
        self.agent.base().cloned()
    }

    delegate_to_td3_agent!();
}
