//! The batch-norm settings that the encoder, actor and critic configs share:
//! their `with_batch_norm_*` setters, their check, and the layer they build.
//!
//! Each config keeps its own `batch_norm_momentum` and `batch_norm_epsilon`
//! fields (public, and the names they serialise under); this module is the
//! one piece of code behind them.

use burn::nn::{BatchNorm, BatchNormConfig};
use burn::tensor::Device;

use crate::learn_error::LearnError;

/// Writes the `with_batch_norm_momentum` and `with_batch_norm_epsilon`
/// setters into the `impl` block of a config that has the fields
/// `batch_norm_momentum: f64` and `batch_norm_epsilon: f64`.
macro_rules! batch_norm_setters {
    () => {
        /// Sets the batch-norm momentum.
        pub fn with_batch_norm_momentum(mut self, momentum: f64) -> Self {
            self.batch_norm_momentum = momentum;
            self
        }

        /// Sets the batch-norm epsilon.
        pub fn with_batch_norm_epsilon(mut self, epsilon: f64) -> Self {
            self.batch_norm_epsilon = epsilon;
            self
        }
    };
}

pub(crate) use batch_norm_setters;

/// Checks the batch-norm settings of the config section `section`
/// (`encoder`, `actor`, `critic`): `momentum` in `[0, 1]`, `epsilon` finite
/// and `> 0`.
///
/// # Errors
///
/// [`LearnError::InvalidConfig`] naming `<section>.batch_norm_momentum` or
/// `<section>.batch_norm_epsilon`.
pub(crate) fn validate_batch_norm(
    section: &str,
    momentum: f64,
    epsilon: f64,
) -> Result<(), LearnError> {
    if !(0.0..=1.0).contains(&momentum) {
        return Err(LearnError::InvalidConfig(format!(
            "{section}.batch_norm_momentum must be in [0, 1]"
        )));
    }
    if !(epsilon.is_finite() && epsilon > 0.0) {
        return Err(LearnError::InvalidConfig(format!(
            "{section}.batch_norm_epsilon must be finite and > 0"
        )));
    }
    Ok(())
}

/// A batch norm over `features` features (or channels) on `device`, with
/// running-statistics `momentum` and `epsilon`.
pub(crate) fn batch_norm(
    features: usize,
    momentum: f64,
    epsilon: f64,
    device: &Device,
) -> BatchNorm {
    BatchNormConfig::new(features)
        .with_momentum(momentum)
        .with_epsilon(epsilon)
        .init(device)
}

#[cfg(test)]
mod tests {
    use crate::{ActorConfig, ActorOutput, CriticConfig, EncoderConfig, NetworkPreset, cpu_device};

    #[test]
    fn each_config_names_its_own_batch_norm_field() {
        let cases = [
            (
                ActorConfig::default()
                    .with_batch_norm_momentum(1.5)
                    .validate(),
                "actor.batch_norm_momentum must be in [0, 1]",
            ),
            (
                CriticConfig::default()
                    .with_batch_norm_epsilon(0.0)
                    .validate(),
                "critic.batch_norm_epsilon must be finite and > 0",
            ),
            (
                EncoderConfig::default()
                    .with_batch_norm_epsilon(f64::NAN)
                    .validate(),
                "encoder.batch_norm_epsilon must be finite and > 0",
            ),
        ];
        for (result, expected) in cases {
            let message = result.unwrap_err().to_string();
            assert!(message.contains(expected), "{message}");
        }
    }

    #[test]
    fn the_settings_reach_every_batch_norm_layer() {
        let device = cpu_device();
        let actor = ActorConfig::new(4, ActorOutput::Single)
            .with_hidden([3, 2])
            .with_batch_norm_momentum(0.25)
            .with_batch_norm_epsilon(1e-3)
            .init(&device);
        let critic = CriticConfig::new(4, ActorOutput::Single)
            .with_hidden([3, 3, 2, 2])
            .with_batch_norm_momentum(0.25)
            .with_batch_norm_epsilon(1e-3)
            .init(&device);
        let encoder = NetworkPreset::Tiny
            .encoder()
            .with_batch_norm_momentum(0.25)
            .with_batch_norm_epsilon(1e-3)
            .init(&device);
        let layers = [&actor.bn0, &actor.bn1, &critic.bn0, &critic.bn3];
        for bn in layers.into_iter().chain([&encoder.bn0, &encoder.bn7]) {
            assert_eq!((bn.momentum, bn.epsilon), (0.25, 1e-3));
        }
    }
}
