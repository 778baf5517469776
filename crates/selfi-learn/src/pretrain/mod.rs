//! Offline pre-training (SPEC S7.2): PedNet from the dataset's tracks, the
//! SACSoN, pose-only and TD3+BC policies on hindsight-goal batches, with periodic
//! atomic checkpoints, bit-for-bit `--resume` and loss curves.

pub mod batch_sampler;
pub mod learning_rate_decay;
pub mod loaded_dataset;
pub mod loss_log;
pub mod pednet_checkpoint;
pub mod pednet_from_dataset;
pub mod policy_batch;
pub mod policy_trainer;
pub mod polyak;
pub mod pretrain_config;
pub mod pretrain_error;
pub mod pretrain_run;
pub mod sacson_trainer;
pub mod td3bc_trainer;
pub mod train_state;

pub use batch_sampler::{HindsightPick, HindsightSampler, step_rng};
pub use learning_rate_decay::LearningRateDecay;
pub use loaded_dataset::{LoadedDataset, Segment};
pub use loss_log::{LossLog, LossRow};
pub use pednet_checkpoint::{load_pednet, save_pednet};
pub use pednet_from_dataset::{pednet_samples, with_robot_future_dropout};
pub use policy_batch::{DeviceBatch, HostBatch, host_batch, objective_sample};
pub use policy_trainer::PolicyTrainer;
pub use polyak::polyak_update;
pub use pretrain_config::{
    HindsightConfig, PedNetOptions, PretrainConfig, PretrainMethod, Td3BcConfig,
};
pub use pretrain_error::PretrainError;
pub use pretrain_run::{PretrainProgress, PretrainReport, run_pretrain};
pub use sacson_trainer::{SACSON_COLUMNS, SacsonTrainer};
pub use td3bc_trainer::{CriticSide, TD3BC_COLUMNS, Td3BcTrainer};
pub use train_state::{LATEST_CHECKPOINT, latest_checkpoint};
