//! Online learning (SPEC S8, S9, S12): one [`Method`] interface, one replay
//! buffer, one training loop, with SELFI, SACSoN-with-fine-tuning and the
//! single-step TD3 baselines (TD3+BC → TD3, FastRLAP, Residual RL) as
//! implementers.

pub mod actor_objective;
pub mod fastrlap;
pub mod method;
pub mod method_checkpoint;
pub mod offline_transitions;
pub mod online_batch;
pub mod replay_buffer;
pub mod replay_file;
pub mod residual_rl;
pub mod sacson_finetune;
pub mod selfi;
pub mod selfi_config;
pub mod synthetic_transitions;
pub mod target_smoothing;
pub mod td3;
pub mod td3_agent;
pub mod td3_config;
pub mod transition;

pub use actor_objective::{ActorObjective, CriticTerm, actor_objective};
pub use fastrlap::Fastrlap;
pub use method::{ACTOR_VERSION_COUNTER, ActorWeights, Method, UpdateStats, method_policy};
pub use offline_transitions::{
    OfflineTransitionConfig, offline_reward, offline_rows, offline_transitions,
};
pub use online_batch::OnlineBatch;
pub use replay_buffer::{DEFAULT_REPLAY_CAPACITY, ReplayBuffer};
pub use replay_file::{ReplayFileHeader, read_transitions, write_transitions};
pub use residual_rl::{ResidualBase, ResidualRl};
pub use sacson_finetune::{SacsonFinetune, SacsonFinetuneConfig};
pub use selfi::{SELFI_COLUMNS, Selfi, TdTarget};
pub use selfi_config::{SelfiConfig, WSchedule};
pub use synthetic_transitions::{SyntheticShape, synthetic_transitions};
pub use td3::Td3;
pub use td3_agent::{TD3_COLUMNS, Td3Agent, Td3Start};
pub use td3_config::Td3Config;
pub use transition::{Transition, TransitionSource};
