//! Online learning (SPEC S8, S9, S12): one [`Method`] interface, one replay
//! buffer, one training loop, with SELFI and SACSoN-with-fine-tuning as
//! implementers.

pub mod actor_objective;
pub mod method;
pub mod method_checkpoint;
pub mod offline_transitions;
pub mod online_batch;
pub mod replay_buffer;
pub mod replay_file;
pub mod sacson_finetune;
pub mod selfi;
pub mod selfi_config;
pub mod synthetic_transitions;
pub mod target_smoothing;
pub mod transition;

pub use actor_objective::{ActorObjective, CriticTerm, actor_objective};
pub use method::{ACTOR_VERSION_COUNTER, ActorWeights, Method, UpdateStats};
pub use offline_transitions::{
    OfflineTransitionConfig, offline_reward, offline_rows, offline_transitions,
};
pub use online_batch::OnlineBatch;
pub use replay_buffer::{DEFAULT_REPLAY_CAPACITY, ReplayBuffer};
pub use replay_file::{ReplayFileHeader, read_transitions, write_transitions};
pub use sacson_finetune::{SacsonFinetune, SacsonFinetuneConfig};
pub use selfi::{SELFI_COLUMNS, Selfi, TdTarget};
pub use selfi_config::{SelfiConfig, WSchedule};
pub use synthetic_transitions::{SyntheticShape, synthetic_transitions};
pub use transition::{Transition, TransitionSource};
