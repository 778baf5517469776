//! Deterministic parameter initialisation from a `u64` seed.
//!
//! burn's initialisers draw from a process-global RNG, so two modules built
//! in parallel threads (tests, data-parallel workers) are not reproducible.
//! [`reseed`] re-draws every weight and bias of the `Conv2d` and `Linear`
//! layers of a module from a `ChaCha8Rng` seeded with `seed`, in module-tree
//! order, so `init(&device)` followed by `reseed(module, seed)` gives bitwise
//! identical parameters for the same seed on every run and machine.
//!
//! Distribution (PyTorch's default for both layer kinds): weight and bias
//! `~ U(-k, k)` with `k = 1 / sqrt(fan_in)`, where `fan_in` is `d_input` for
//! `Linear` (weight `[d_input, d_output]`) and `in_channels * kh * kw` for
//! `Conv2d` (weight `[out, in, kh, kw]`). Batch-norm parameters keep their
//! initial values (`gamma = 1`, `beta = 0`, running mean 0, running var 1).

use burn::module::{Module, ModuleMapper, Param};
use burn::tensor::{Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Re-draws the `Conv2d`/`Linear` parameters of `module` from `seed` (see the
/// module docs). Other parameters, the device and gradient settings are kept.
pub fn reseed<M: Module>(module: M, seed: u64) -> M {
    let mut mapper = SeededMapper {
        rng: ChaCha8Rng::seed_from_u64(seed),
        containers: Vec::new(),
        fan_in: None,
    };
    module.map(&mut mapper)
}

struct SeededMapper {
    rng: ChaCha8Rng,
    /// Stack of `(name, container_type)` of the modules entered.
    containers: Vec<(String, String)>,
    /// Fan-in of the last weight seen in the current layer (for its bias).
    fan_in: Option<usize>,
}

impl SeededMapper {
    /// The layer kind that owns the parameter being mapped, if any.
    ///
    /// burn's derive calls `enter_module(field, "Struct:Parent")`, so the
    /// innermost entry names the parameter's field and its owning layer.
    fn layer_kind(&self) -> Option<&str> {
        self.containers.last().map(|(_, kind)| kind.as_str())
    }
}

impl ModuleMapper for SeededMapper {
    fn enter_module(&mut self, name: &str, container_type: &str) {
        self.containers
            .push((name.to_string(), container_type.to_string()));
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.containers.pop();
    }

    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let kind = self.layer_kind().map(str::to_string);
        let field = self
            .containers
            .last()
            .map(|(name, _)| name.clone())
            .unwrap_or_default();
        let dims = param.lazy_shape().to_vec();
        let fan_in = match (kind.as_deref(), field.as_str()) {
            (Some("Struct:Linear"), "weight") => {
                let f = dims[0];
                self.fan_in = Some(f);
                f
            }
            (Some("Struct:Conv2d"), "weight") => {
                let f: usize = dims[1..].iter().product();
                self.fan_in = Some(f);
                f
            }
            (Some("Struct:Linear" | "Struct:Conv2d"), "bias") => match self.fan_in {
                Some(f) => f,
                None => return param,
            },
            _ => return param,
        };
        let bound = 1.0 / (fan_in.max(1) as f32).sqrt();
        let count: usize = dims.iter().product();
        let values: Vec<f32> = (0..count)
            .map(|_| self.rng.random_range(-bound..bound))
            .collect();
        let id = param.id;
        let device = param.lazy_device();
        let tensor = Tensor::<D>::from_data(TensorData::new(values, dims), &device);
        param.transform_for_load(tensor, id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{BatchNormConfig, LinearConfig};

    #[test]
    fn same_seed_same_weights_and_bounds_hold() {
        let device = burn::tensor::Device::flex();
        let a = reseed(LinearConfig::new(16, 4).init(&device), 7);
        let b = reseed(LinearConfig::new(16, 4).init(&device), 7);
        let c = reseed(LinearConfig::new(16, 4).init(&device), 8);
        let wa = a.weight.val().into_data().try_to_vec::<f32>().unwrap();
        let wb = b.weight.val().into_data().try_to_vec::<f32>().unwrap();
        let wc = c.weight.val().into_data().try_to_vec::<f32>().unwrap();
        assert_eq!(wa, wb);
        assert_ne!(wa, wc);
        assert!(wa.iter().all(|w| w.abs() <= 0.25));
        let bias = a
            .bias
            .unwrap()
            .val()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert!(bias.iter().all(|w| w.abs() <= 0.25));
        assert!(bias.iter().any(|w| *w != 0.0));
    }

    #[test]
    fn batch_norm_is_left_alone() {
        let device = burn::tensor::Device::flex();
        let bn = reseed(BatchNormConfig::new(3).init(&device), 1);
        let gamma = bn.gamma.val().into_data().try_to_vec::<f32>().unwrap();
        assert_eq!(gamma, vec![1.0, 1.0, 1.0]);
    }
}
