//! FastRLAP as the paper adapts it (SPEC S9.3; Stachowicz et al. 2023): the
//! encoder pre-trained by offline RL (TD3+BC) is kept frozen, and a
//! single-step actor and twin critics are trained **from scratch** online
//! with TD3 ("Different from the original FastRLAP, we use TD3+BC and TD3 as
//! offline and online learning algorithms").
//!
//! `--init` is the `selfi pretrain --method td3bc` checkpoint; only its
//! encoder is used. The actor has the checkpoint actor's layout and bounds
//! with fresh weights (seed `seed + 1`), the critics the preset's
//! single-step layout (seed `seed`). The update is
//! [`crate::online::td3_agent`]'s:
//!
//! ```text
//! y    = r + gamma (1 - terminated) min_i Q'_i(s', a_t, clip(pi'(s') + eps~))
//! L_Q  = sum_i mean_B (y - Q_i(s, a_{t-1}, a_t))^2
//! L_pi = -mean_B Q_1(s, a_{t-1}, pi(s))            every policy_delay-th update
//! ```

use burn::tensor::Device;

use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::learn_error::LearnError;
use crate::online::actor_objective::policy_checkpoint_actor;
use crate::online::method::{ActorWeights, Method, UpdateStats};
use crate::online::td3_agent::{
    Td3Agent, Td3Start, delegate_to_td3_agent, expect_init_method, fresh_single_step_actor,
};
use crate::online::td3_config::Td3Config;
use crate::online::transition::Transition;

/// What `fastrlap`'s `--init` must be.
pub const FASTRLAP_INIT: &str = "a TD3+BC checkpoint (its encoder is FastRLAP's frozen encoder) \
                                 from `selfi pretrain --method td3bc`";

/// FastRLAP: TD3 from scratch on the frozen offline-RL encoder.
#[derive(Debug)]
pub struct Fastrlap {
    agent: Td3Agent,
}

impl Fastrlap {
    /// The method's name in configs, checkpoints and tables.
    pub const NAME: &'static str = "fastrlap";

    /// FastRLAP on the encoder of the TD3+BC checkpoint `checkpoint`; fresh
    /// actor and critics drawn from `seed`.
    ///
    /// # Errors
    ///
    /// [`LearnError::CheckpointMismatch`] naming what the file is if it is not
    /// a TD3+BC checkpoint; as [`Td3Agent::new`].
    pub fn from_td3bc_checkpoint(
        config: Td3Config,
        seed: u64,
        checkpoint: &Checkpoint,
        device: &Device,
    ) -> Result<Self, LearnError> {
        expect_init_method(checkpoint, "td3bc", FASTRLAP_INIT)?;
        let (mut policy_config, _) = policy_checkpoint_actor(checkpoint, device)?;
        let bounds = policy_config.actor.bounds;
        let (actor_config, actor) =
            fresh_single_step_actor(&policy_config.actor, bounds, seed.wrapping_add(1), device)?;
        policy_config.actor = actor_config;
        let start = Td3Start {
            policy_config,
            actor,
            base: None,
            critic: None,
        };
        Ok(Self {
            agent: Td3Agent::new(Self::NAME, config, seed, start, device)?,
        })
    }

    /// The TD3 learner.
    pub fn agent(&self) -> &Td3Agent {
        &self.agent
    }
}

impl Method for Fastrlap {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    delegate_to_td3_agent!();
}
