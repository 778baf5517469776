//! Builds the configured online [`Method`]: the one place that knows every
//! method (a new method is a new arm here and a new file in `online/`).

use burn::tensor::Device;

use crate::checkpoint::Checkpoint;
use crate::online::{Method, SacsonFinetune, Selfi};
use crate::pednet::PedNet;
use crate::runtime::online_config::{OnlineConfig, OnlineMethod};
use crate::runtime::runtime_error::RuntimeError;

/// The method of `config`, starting from the actor of the policy checkpoint
/// `init` (the SACSoN policy) with J's frozen `pednet`, on `device`.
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
    })
}
