//! TD3+BC → TD3 (SPEC S9.2; the paper's "TD3+BC→TD3", Fujimoto & Gu 2021,
//! Fujimoto et al. 2018): the encoder, single-step actor and twin critics
//! trained offline by TD3+BC on the dataset's online reward
//! ([`crate::pretrain::td3bc_trainer`]), then the actor and the critics
//! fine-tuned online by TD3 with the encoder frozen.
//!
//! `--init` is the `selfi pretrain --method td3bc` checkpoint: its encoder is
//! the robot's frozen feature extractor, `actor.*` the starting `pi`,
//! `critic.*` the starting `Q_1`, `Q_2`. The targets start as copies of the
//! online networks (the checkpoint's targets were paired with a Polyak-averaged
//! encoder, not with the frozen one whose features the transitions cache).
//! The update is [`crate::online::td3_agent`]'s:
//!
//! ```text
//! y    = r + gamma (1 - terminated) min_i Q'_i(s', a_t, clip(pi'(s') + eps~))
//! L_Q  = sum_i mean_B (y - Q_i(s, a_{t-1}, a_t))^2
//! L_pi = -mean_B Q_1(s, a_{t-1}, pi(s))            every policy_delay-th update
//! ```
//!
//! (no behaviour-cloning term online: TD3+BC's `alpha` regulariser is the
//! offline stage's only).

use burn::tensor::Device;

use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::critic::CriticConfig;
use crate::learn_error::LearnError;
use crate::online::actor_objective::policy_checkpoint_actor;
use crate::online::method::{ActorWeights, Method, UpdateStats};
use crate::online::td3_agent::{Td3Agent, Td3Start, delegate_to_td3_agent, expect_init_method};
use crate::online::td3_config::Td3Config;
use crate::online::transition::Transition;

/// What `td3`'s `--init` must be.
pub const TD3_INIT: &str = "a TD3+BC checkpoint (encoder, single-step actor and twin critics) \
                            from `selfi pretrain --method td3bc`";

/// TD3 fine-tuning of a TD3+BC actor and critic (see the module docs).
#[derive(Debug)]
pub struct Td3 {
    agent: Td3Agent,
}

impl Td3 {
    /// The method's name in configs, checkpoints and tables.
    pub const NAME: &'static str = "td3";

    /// TD3 from the TD3+BC checkpoint `checkpoint`; `seed` draws the
    /// smoothing noise.
    ///
    /// # Errors
    ///
    /// [`LearnError::CheckpointMismatch`] naming what the file is if it is not
    /// a TD3+BC checkpoint; [`LearnError::CorruptCheckpoint`] if its header
    /// has no critic layout; as [`Td3Agent::new`].
    pub fn from_td3bc_checkpoint(
        config: Td3Config,
        seed: u64,
        checkpoint: &Checkpoint,
        device: &Device,
    ) -> Result<Self, LearnError> {
        expect_init_method(checkpoint, "td3bc", TD3_INIT)?;
        let (policy_config, actor) = policy_checkpoint_actor(checkpoint, device)?;
        let corrupt = |reason: String| LearnError::CorruptCheckpoint {
            path: checkpoint.path().to_path_buf(),
            reason,
        };
        let critic_layout = checkpoint
            .meta()
            .architecture
            .get("critic")
            .ok_or_else(|| corrupt("the `architecture` header has no `critic` layout".into()))?;
        let critic_config: CriticConfig = serde_json::from_value(critic_layout.clone())
            .map_err(|e| corrupt(format!("the header's `critic` is not a critic layout: {e}")))?;
        critic_config.validate()?;
        let plain = device.clone().without_autodiff();
        let critic = checkpoint.load_module("critic", critic_config.init_twin(&plain))?;
        let start = Td3Start {
            policy_config,
            actor,
            base: None,
            critic: Some((critic_config, critic)),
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

impl Method for Td3 {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    delegate_to_td3_agent!();
}
