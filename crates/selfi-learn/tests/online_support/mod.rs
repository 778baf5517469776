//! Shared fixtures of the online-method tests (SELFI, SACSoN fine-tuning)
//! on the `tiny` preset: the starting sequence actor, an objective without
//! the pedestrian term, synthetic transitions and module weights as one
//! flat vector.
#![allow(dead_code)]

use burn::module::{Module, ModuleVisitor, Param};
use burn::tensor::Tensor;
use selfi_learn::backend::cpu_device;
use selfi_learn::objective::SacsonObjectiveConfig;
use selfi_learn::online::{SyntheticShape, Transition, TransitionSource, synthetic_transitions};
use selfi_learn::{Actor, ActorOutput, NetworkPreset, PolicyConfig};

/// Tiny preset: 32 features.
pub const F: usize = 32;

struct Flat(Vec<f32>);

impl ModuleVisitor for Flat {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0.extend(param.val().try_into_vec_as::<f32>().unwrap());
    }
}

/// Every float tensor of `m` (parameters and batch-norm statistics) as
/// `visit` reads them (what the Polyak update reads).
pub fn weights<M: Module>(m: &M) -> Vec<f32> {
    let mut flat = Flat(Vec::new());
    m.visit(&mut flat);
    flat.0
}

/// The tiny sequence policy's architecture and its actor drawn from `seed`.
pub fn tiny_actor(seed: u64) -> (PolicyConfig, Actor) {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let policy = config.init_seeded(&cpu_device(), seed);
    (config, policy.actor)
}

/// Pose, geometry and regularization (no PedNet needed).
pub fn objective_without_pedestrians() -> SacsonObjectiveConfig {
    SacsonObjectiveConfig {
        pedestrian_weight: 0.0,
        ..SacsonObjectiveConfig::default()
    }
}

/// `n` online transitions from `seed`: `F` features, 24 cloud points, no
/// pedestrians.
pub fn transitions(n: usize, seed: u64) -> Vec<Transition> {
    let shape = SyntheticShape {
        feature_dim: F,
        points: 24,
        pedestrians: 0,
    };
    synthetic_transitions(n, shape, TransitionSource::Online, seed)
}
