//! Builds the configured online [`Method`]: the one place that knows every
//! method (a new method is a new arm here, a new file in `online/` and its
//! [`OnlineMethod`] variant).
//!
//! What `--init` is depends on the method: the SACSoN policy (`selfi`,
//! `sacson-ft*`), the TD3+BC checkpoint (`td3`, `fastrlap`), or the frozen
//! base policy (`residual-rl`: pose-only, `residual-rl-sacson`: SACSoN);
//! each method refuses a checkpoint of another kind, naming what it is.

use burn::tensor::Device;

use crate::checkpoint::Checkpoint;
use crate::online::{Fastrlap, Method, ResidualBase, ResidualRl, SacsonFinetune, Selfi, Td3};
use crate::pednet::PedNet;
use crate::runtime::online_config::{OnlineConfig, OnlineMethod};
use crate::runtime::runtime_error::RuntimeError;

/// The method of `config`, starting from the checkpoint `init` (see the
/// module docs) with J's frozen `pednet` (SELFI, SACSoN fine-tuning), on
/// `device`. The TD3 baselines draw their fresh networks and smoothing noise
/// from the run seed.
///
/// # Errors
///
/// [`RuntimeError::Learn`] if the checkpoint holds no usable sequence
/// policy, the method's config is invalid, or J needs a PedNet and none was
/// given.
pub fn build_method(
    config: &OnlineConfig,
    init: &Checkpoint,
    pednet: Option<PedNet>,
    device: &Device,
) -> Result<Box<dyn Method>, RuntimeError> {
    Ok(match config.method {
        OnlineMethod::Selfi => Box::new(Selfi::from_policy_checkpoint(
            config.selfi.clone(),
            init,
            pednet,
            device,
        )?),
        OnlineMethod::SacsonFt | OnlineMethod::SacsonFtMatched => {
            Box::new(SacsonFinetune::from_policy_checkpoint(
                config.sacson_ft_config(),
                init,
                pednet,
                device,
            )?)
        }
        OnlineMethod::Td3 => Box::new(Td3::from_td3bc_checkpoint(
            config.td3.clone(),
            config.seed,
            init,
            device,
        )?),
        OnlineMethod::Fastrlap => Box::new(Fastrlap::from_td3bc_checkpoint(
            config.td3.clone(),
            config.seed,
            init,
            device,
        )?),
        OnlineMethod::ResidualRl => Box::new(ResidualRl::from_base_checkpoint(
            ResidualBase::PoseOnly,
            config.td3.clone(),
            config.seed,
            init,
            device,
        )?),
        OnlineMethod::ResidualRlSacson => Box::new(ResidualRl::from_base_checkpoint(
            ResidualBase::Sacson,
            config.td3.clone(),
            config.seed,
            init,
            device,
        )?),
    })
}
