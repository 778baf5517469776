//! Target networks: a copy of a module on a plain (non-autodiff) device and
//! the Polyak update `target <- (1 - tau) target + tau online` (TD3).
//!
//! Every float tensor of the module is averaged, batch-norm running
//! statistics included. Targets are built fresh from their config (their own
//! parameter and running-state storage), never by cloning the online module,
//! so updating one can never touch the other.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Tensor, TensorData};

struct Collect(Vec<TensorData>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0.push(param.val().into_data());
    }
}

struct Blend {
    online: std::vec::IntoIter<TensorData>,
    tau: f32,
}

impl ModuleMapper for Blend {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let Some(data) = self.online.next() else {
            return param;
        };
        let id = param.id;
        let old = param.val();
        let device = old.device();
        let online = Tensor::<D>::from_data(data, &device);
        let new = if self.tau >= 1.0 {
            online
        } else {
            old.mul_scalar(1.0 - self.tau) + online.mul_scalar(self.tau)
        };
        param.transform_for_load(new, id)
    }
}

/// `target <- (1 - tau) target + tau online`, tensor by tensor (`tau = 1`
/// copies). `target` and `online` must be the same module type and shapes.
pub fn polyak_update<M: Module>(target: M, online: &M, tau: f32) -> M {
    let mut collect = Collect(Vec::new());
    online.visit(&mut collect);
    target.map(&mut Blend {
        online: collect.0.into_iter(),
        tau,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::{cpu_device, cpu_training_device};
    use crate::seeded_init::reseed;
    use burn::nn::LinearConfig;

    fn weights(l: &burn::nn::Linear) -> Vec<f32> {
        l.weight
            .val()
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .unwrap()
    }

    #[test]
    fn tau_one_copies_and_a_half_averages_without_touching_the_online_module() {
        let online = reseed(LinearConfig::new(3, 2).init(&cpu_training_device()), 1);
        let fresh = reseed(LinearConfig::new(3, 2).init(&cpu_device()), 2);
        let before = weights(&fresh);
        let copy = polyak_update(fresh.clone(), &online, 1.0);
        assert_eq!(weights(&copy), weights(&online));
        let half = polyak_update(fresh, &online, 0.5);
        let expected: Vec<f32> = before
            .iter()
            .zip(weights(&online))
            .map(|(a, b)| 0.5 * a + 0.5 * b)
            .collect();
        for (h, e) in weights(&half).iter().zip(&expected) {
            assert!((h - e).abs() < 1e-6, "{h} vs {e}");
        }
        assert!(online.weight.val().is_require_grad());
    }
}
