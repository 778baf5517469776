//! Learning for SELFI-rs: networks (encoder, actor, critics, PedNet), the
//! differentiable SACSoN objective, checkpoints and the learned controller.
//!
//! Built on burn 0.22 (runtime-dispatched backends; CPU `flex` by default,
//! GPU behind the `cuda` / `wgpu` features). See [`backend`] for how devices
//! are named.

pub mod actor;
pub mod backend;
pub mod checkpoint;
pub mod critic;
pub mod encoder;
pub mod learn_bench;
pub mod learn_error;
pub mod objective;
pub mod observation_stack;
pub mod online;
pub mod pednet;
pub mod pednet_predictor;
pub mod pednet_training;
pub mod policy;
pub mod policy_controller;
pub mod presets;
pub mod pretrain;
pub mod probe;
pub mod residual_policy;
pub mod runtime;
pub mod seeded_init;

mod batch_norm_settings;

pub use actor::{Actor, ActorConfig, ActorOutput};
pub use backend::{Device, DeviceKind, Tensor, TensorData, cpu_device, cpu_training_device};
pub use checkpoint::{Checkpoint, CheckpointMeta, CheckpointWriter, StorageDtype};
pub use critic::{Critic, CriticConfig, TwinCritic};
pub use encoder::{ConvLayerConfig, Encoder, EncoderConfig};
pub use learn_error::LearnError;
pub use observation_stack::ObservationStack;
pub use policy::{Policy, PolicyConfig};
pub use policy_controller::PolicyController;
pub use presets::NetworkPreset;
pub use seeded_init::reseed;
