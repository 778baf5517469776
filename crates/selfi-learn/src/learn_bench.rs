//! Learning benchmarks (SPEC S14): encoder + actor inference latency at batch
//! 1 and training-step time at batch 32, per preset. Called by
//! `benches/inference.rs` and available to the CLI
//! ([`run_learn_bench`] + the report's `Display`, a markdown table).
//!
//! Timings are wall clock on the calling thread with the CPU (Flex) backend
//! unless a GPU device is passed. The Flex backend is single-threaded unless
//! the `rayon` feature of burn is enabled, so these are one-core numbers.

use std::fmt;
use std::time::Instant;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::actor::ActorOutput;
use crate::learn_error::LearnError;
use crate::online::{
    Method, Selfi, SelfiConfig, SyntheticShape, Transition, TransitionSource, synthetic_transitions,
};
use crate::pednet::PedNetConfig;
use crate::policy::PolicyConfig;
use crate::presets::NetworkPreset;

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnBenchConfig {
    /// Presets to measure. Default: cpu, paper.
    pub presets: Vec<NetworkPreset>,
    /// Actor output kind. Default sequence.
    pub output: ActorOutput,
    /// Timed inference runs at batch 1 (after one warm-up). Default 20.
    pub inference_runs: usize,
    /// Training batch size. Default 32.
    pub train_batch: usize,
    /// Timed training steps (after one warm-up). Default 5.
    pub train_runs: usize,
}

impl Default for LearnBenchConfig {
    fn default() -> Self {
        Self {
            presets: vec![NetworkPreset::Cpu, NetworkPreset::Paper],
            output: ActorOutput::Sequence,
            inference_runs: 20,
            train_batch: 32,
            train_runs: 5,
        }
    }
}

/// Median and minimum of a set of timings (ms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Median (ms).
    pub median_ms: f64,
    /// Minimum (ms).
    pub min_ms: f64,
}

impl Timing {
    /// Summarises samples in ms (`NaN` if empty).
    pub fn from_samples(mut ms: Vec<f64>) -> Self {
        if ms.is_empty() {
            return Self {
                median_ms: f64::NAN,
                min_ms: f64::NAN,
            };
        }
        ms.sort_by(f64::total_cmp);
        Self {
            median_ms: ms[ms.len() / 2],
            min_ms: ms[0],
        }
    }
}

/// Measurements of one architecture.
#[derive(Debug, Clone, PartialEq)]
pub struct ArchitectureBench {
    /// Preset name (or `custom`).
    pub name: String,
    /// Image size `H`.
    pub input_size: usize,
    /// Trainable parameters of encoder + actor.
    pub params: usize,
    /// Forward FLOPs per sample of the encoder convolutions (`2 x MACs`).
    pub encoder_flops: u64,
    /// Encoder + actor forward, batch 1, eval mode.
    pub inference: Timing,
    /// Encoder + actor forward + backward of a scalar loss, train mode.
    pub forward_backward: Timing,
    /// `forward_backward` + one Adam step.
    pub train_step: Timing,
    /// Batch size of the training measurements.
    pub train_batch: usize,
}

impl ArchitectureBench {
    /// Training samples per second implied by the median train step.
    pub fn samples_per_s(&self) -> f64 {
        self.train_batch as f64 / (self.train_step.median_ms / 1000.0)
    }
}

/// All measurements of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnBenchReport {
    /// One row per architecture.
    pub rows: Vec<ArchitectureBench>,
}

impl fmt::Display for LearnBenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "| preset | H | params | encoder GFLOP/sample | inference b1 (ms, median / min) | fwd+bwd b{b} (ms) | train step b{b} (ms) | samples/s |",
            b = self.rows.first().map_or(32, |r| r.train_batch)
        )?;
        writeln!(f, "|---|---|---|---|---|---|---|---|")?;
        for r in &self.rows {
            writeln!(
                f,
                "| {} | {} | {:.2} M | {:.3} | {:.1} / {:.1} | {:.0} | {:.0} | {:.0} |",
                r.name,
                r.input_size,
                r.params as f64 / 1e6,
                r.encoder_flops as f64 / 1e9,
                r.inference.median_ms,
                r.inference.min_ms,
                r.forward_backward.median_ms,
                r.train_step.median_ms,
                r.samples_per_s()
            )?;
        }
        Ok(())
    }
}

fn random_inputs(
    batch: usize,
    size: usize,
    device: &Device,
    seed: u64,
) -> (Tensor<4>, Tensor<2>, Tensor<2>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let px: Vec<f32> = (0..batch * 48 * size * size)
        .map(|_| rng.random_range(0.0..1.0))
        .collect();
    let prev: Vec<f32> = (0..2 * batch).map(|_| rng.random_range(0.0..0.5)).collect();
    (
        Tensor::from_data(TensorData::new(px, [batch, 48, size, size]), device),
        Tensor::from_data(TensorData::new(prev, [batch, 2]), device),
        Tensor::ones([batch, 1], device) * 0.5,
    )
}

fn elapsed_ms(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1000.0
}

/// Encoder + actor inference at batch 1 in eval mode on `device` (plain).
/// Returns one timing per run, after one untimed warm-up.
pub fn measure_inference(config: &PolicyConfig, device: &Device, runs: usize) -> Vec<f64> {
    let device = device.clone().without_autodiff();
    let policy = config.init_seeded(&device, 1).valid();
    let (x, p, r) = random_inputs(1, config.input_size(), &device, 2);
    (0..=runs)
        .map(|_| {
            let start = Instant::now();
            let out = policy.forward(x.clone(), p.clone(), r.clone());
            let _ = out.into_data();
            elapsed_ms(start)
        })
        .skip(1)
        .collect()
}

/// Encoder + actor forward + backward (loss: mean squared action) at
/// `batch`, in train mode on the autodiff version of `device`; with
/// `adam_step`, also one Adam update. One untimed warm-up.
pub fn measure_training(
    config: &PolicyConfig,
    device: &Device,
    batch: usize,
    runs: usize,
    adam_step: bool,
) -> Vec<f64> {
    let device = device.clone().autodiff();
    let mut policy = config.init_seeded(&device, 3);
    let mut optimizer = AdamConfig::new().init();
    let (x, p, r) = random_inputs(batch, config.input_size(), &device, 4);
    let mut samples = Vec::with_capacity(runs);
    for run in 0..=runs {
        let start = Instant::now();
        let loss = policy
            .forward(x.clone(), p.clone(), r.clone())
            .powi_scalar(2)
            .mean();
        let grads = loss.backward();
        if adam_step {
            let grads = GradientsParams::from_grads(grads, &policy);
            policy = optimizer.step(1e-4, policy, grads);
            // Read one parameter back so the step is complete.
            let _ = policy.actor.fc2.weight.val().into_data();
        } else {
            let g = policy.encoder.conv0.weight.grad(&grads);
            let _ = g.map(Tensor::into_data);
        }
        if run > 0 {
            samples.push(elapsed_ms(start));
        }
    }
    samples
}

/// Measures one architecture.
pub fn bench_architecture(
    config: &PolicyConfig,
    device: &Device,
    bench: &LearnBenchConfig,
) -> ArchitectureBench {
    ArchitectureBench {
        name: config.preset_name().to_string(),
        input_size: config.input_size(),
        params: config.num_params(),
        encoder_flops: 2 * config.encoder.macs_per_sample(),
        inference: Timing::from_samples(measure_inference(config, device, bench.inference_runs)),
        forward_backward: Timing::from_samples(measure_training(
            config,
            device,
            bench.train_batch,
            bench.train_runs,
            false,
        )),
        train_step: Timing::from_samples(measure_training(
            config,
            device,
            bench.train_batch,
            bench.train_runs,
            true,
        )),
        train_batch: bench.train_batch,
    }
}

/// Measures every preset of `bench` on `device`.
pub fn run_learn_bench(bench: &LearnBenchConfig, device: &Device) -> LearnBenchReport {
    LearnBenchReport {
        rows: bench
            .presets
            .iter()
            .map(|p| {
                bench_architecture(&PolicyConfig::from_preset(*p, bench.output), device, bench)
            })
            .collect(),
    }
}

/// Timing of SELFI updates ([`measure_selfi_updates`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfiUpdateBench {
    /// Network preset.
    pub preset: NetworkPreset,
    /// Transitions per update (76).
    pub batch: usize,
    /// Timed updates (after two untimed warm-up updates).
    pub updates: usize,
    /// Wall time of the timed updates (s).
    pub seconds: f64,
}

impl SelfiUpdateBench {
    /// Updates per second (critic steps and every-2nd actor steps averaged).
    pub fn updates_per_s(&self) -> f64 {
        self.updates as f64 / self.seconds
    }
}

impl fmt::Display for SelfiUpdateBench {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "SELFI update, preset {}, batch {}: {:.1} updates/s ({:.1} ms/update, {} updates)",
            self.preset,
            self.batch,
            self.updates_per_s(),
            1000.0 * self.seconds / self.updates.max(1) as f64,
            self.updates
        )
    }
}

/// A SELFI method and one batch of 76 cached-feature transitions with a
/// realistic `J`, for timing updates on `device` (the benchmark of SPEC S14).
///
/// # Shapes (the `cpu` preset; another preset changes `F` and the widths)
///
/// - Batch `B = 76` ([`crate::online::SelfiConfig`] default 38 online + 38
///   offline), features `F = 256` cached (no encoder), previous action `[B, 2]`,
///   robot radius `[B, 1]` = 0.5, executed plan `tau_t` `[B, 8, 2]`, reward
///   `[B]`, not-terminated `[B]`.
/// - Actor: `F + 3 = 259 -> 128 -> 64 -> 16` (`Linear, BatchNorm1d, ReLU` twice,
///   then `Linear, tanh` scaled to `v in [0, 0.5]` m/s, `omega in [-1, 1]`
///   rad/s), output `[B, 8, 2]`; a target copy.
/// - Twin critics on `feature ‖ tau`: `F + 16 = 272 -> 256 -> 256 -> 128 -> 64
///   -> 1` (`Linear, BatchNorm1d, ReLU` four times, last `Linear`); target copies.
///   Online networks in train mode (batch statistics), targets in eval mode.
/// - `J_sacson` with the default weights (pose 1, geometry 10, pedestrian 1,
///   regularization 1, discount 1; `crate::objective`): unicycle with
///   `dt = 1/3` s and 3 sub-steps -> 8 virtual poses per sample; point cloud
///   `P = 256` points per sample (the dataset's `CLOUD_CAPACITY`, a full live
///   cloud), `K = 8` pedestrians per sample (`TRACK_CAPACITY`), tracks of 8
///   positions, robot past of 8 poses.
/// - PedNet (frozen, no batch norm), run twice per pedestrian (with the plan
///   and with the robot removed) on `N = B K = 608` rows: encoder `40 -> 64 ->
///   64 -> 32` (ReLU, ReLU, linear) on `ped_past (8 x 2) ‖ robot_past (8 x
///   3)`; decoder `32 + 24 + 1 = 57 -> 64 -> 64 -> 16` (ReLU, ReLU, `1.5 tanh`)
///   on `code ‖ robot_future (8 x 3) ‖ present`, velocities integrated with
///   `dt = 1/3` s.
/// - One update: target actor + two target critics forward (no grad), twin
///   critic forward + backward + Adam (lr 1e-4); every 2nd update also actor
///   forward, `J` and `Qbar_1` forward, backward through both to the actor,
///   Adam (lr 1e-4) and Polyak updates (rate 0.005) of the four targets.
///
/// # Errors
///
/// [`LearnError::InvalidConfig`] if the preset's networks cannot be built.
pub fn selfi_update_setup(
    preset: NetworkPreset,
    device: &Device,
) -> Result<(Selfi, Vec<Transition>), LearnError> {
    let plain = device.clone().without_autodiff();
    let policy_config = PolicyConfig::from_preset(preset, ActorOutput::Sequence);
    let actor = policy_config.init_seeded(&plain, 5).actor;
    let pednet = PedNetConfig::default()
        .init(&plain, 6)
        .map_err(|e| LearnError::InvalidConfig(format!("PedNet: {e}")))?;
    let config = SelfiConfig::default();
    let batch = config.batch_size();
    let selfi = Selfi::new(config, &policy_config, &actor, Some(pednet), device)?;
    let shape = SyntheticShape::dataset(policy_config.actor.feature_dim);
    let transitions = synthetic_transitions(batch, shape, TransitionSource::Online, 7);
    Ok((selfi, transitions))
}

/// Times `updates` SELFI updates of [`selfi_update_setup`] on `device`, after
/// two untimed warm-up updates (one critic-only, one with the actor step).
///
/// # Errors
///
/// As [`selfi_update_setup`] and [`Method::update`].
pub fn measure_selfi_updates(
    preset: NetworkPreset,
    updates: usize,
    device: &Device,
) -> Result<SelfiUpdateBench, LearnError> {
    let (mut selfi, transitions) = selfi_update_setup(preset, device)?;
    let batch: Vec<&Transition> = transitions.iter().collect();
    for _ in 0..2 {
        selfi.update(&batch)?;
    }
    let start = Instant::now();
    for _ in 0..updates {
        selfi.update(&batch)?;
    }
    Ok(SelfiUpdateBench {
        preset,
        batch: batch.len(),
        updates,
        seconds: start.elapsed().as_secs_f64(),
    })
}
