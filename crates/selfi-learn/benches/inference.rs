//! Learning benchmarks (SPEC S14): encoder + actor inference latency at
//! batch 1 (eval mode) for the CPU and paper presets, and encoder + actor
//! forward + backward at batch 32 (train mode) for the tiny and CPU presets.
//! One thread (the Flex backend runs on the calling thread).
//!
//! Run: `cargo bench -p selfi-learn --bench inference`
//!
//! The paper preset's batch-32 training step (~15 s on one core) is left to
//! `selfi_learn::learn_bench::run_learn_bench`, which the CLI prints.

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use divan::Bencher;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig, cpu_device, cpu_training_device};

fn main() {
    divan::main();
}

fn inputs(
    batch: usize,
    h: usize,
    device: &selfi_learn::Device,
) -> (Tensor<4>, Tensor<2>, Tensor<2>) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let px: Vec<f32> = (0..batch * 48 * h * h)
        .map(|_| rng.random_range(0.0..1.0))
        .collect();
    let prev: Vec<f32> = (0..2 * batch).map(|_| rng.random_range(0.0..0.5)).collect();
    (
        Tensor::from_data(TensorData::new(px, [batch, 48, h, h]), device),
        Tensor::from_data(TensorData::new(prev, [batch, 2]), device),
        Tensor::ones([batch, 1], device) * 0.5,
    )
}

/// Encoder + actor, batch 1, eval-mode batch norm (what the robot runs at 3 Hz).
#[divan::bench(args = [NetworkPreset::Tiny, NetworkPreset::Cpu, NetworkPreset::Paper], sample_count = 20)]
fn inference_batch1(bencher: Bencher, preset: NetworkPreset) {
    let device = cpu_device();
    let config = PolicyConfig::from_preset(preset, ActorOutput::Sequence);
    let policy = config.init_seeded(&device, 1).valid();
    let (x, p, r) = inputs(1, config.input_size(), &device);
    bencher.bench_local(|| policy.forward(x.clone(), p.clone(), r.clone()).into_data());
}

/// Encoder + actor forward + backward of a scalar loss at batch 32, train mode.
#[divan::bench(args = [NetworkPreset::Tiny, NetworkPreset::Cpu], sample_count = 5)]
fn forward_backward_batch32(bencher: Bencher, preset: NetworkPreset) {
    let device = cpu_training_device();
    let config = PolicyConfig::from_preset(preset, ActorOutput::Sequence);
    let policy = config.init_seeded(&device, 2);
    let (x, p, r) = inputs(32, config.input_size(), &device);
    bencher
        .counter(divan::counter::ItemsCount::new(32usize))
        .bench_local(|| {
            let loss = policy
                .forward(x.clone(), p.clone(), r.clone())
                .powi_scalar(2)
                .mean();
            let grads = loss.backward();
            policy
                .encoder
                .conv0
                .weight
                .grad(&grads)
                .map(Tensor::into_data)
        });
}
