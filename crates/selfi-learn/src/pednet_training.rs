//! Training and evaluating PedNet (SPEC S6.3) from recorded interactions.
//!
//! A [`PedNetSample`] is one pedestrian at one step: its past track, the
//! robot's past and (recorded) future poses, and the pedestrian's true future
//! — all in the robot frame of that step. The dataset crate fills these from
//! episodes; nothing here depends on its format.
//!
//! Training minimises the mean squared position error over the horizon with
//! Adam, on batches drawn (seeded) from the training split. The held-out
//! split is made **by episode**, so that near-duplicate neighbouring steps do
//! not leak into it. [`evaluate_pednet`] reports ADE (mean position error over
//! the 8 steps) and FDE (error at step 8) next to the constant-velocity
//! predictor of the navigation stack, overall and for pedestrians near the
//! robot, where the reaction to the robot matters.

use std::collections::BTreeSet;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use nalgebra::Vector2;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::constants::{HORIZON, TRACK_LENGTH};
use selfi_nav::{ConstantVelocity, PedestrianPredictor, PedestrianTrack};
use serde::{Deserialize, Serialize};

use crate::objective::objective_error::{ObjectiveError, check_config};
use crate::pednet::{PedNet, PedNetConfig};

/// Distance under which a pedestrian counts as near the robot (default
/// threshold of the near-robot metrics: `2.0` m).
pub const NEAR_ROBOT_DISTANCE: f32 = 2.0;

/// One pedestrian at one step, in the robot frame of that step (m, rad).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PedNetSample {
    /// Episode (or any group) the sample comes from; the held-out split
    /// keeps each episode on one side.
    pub episode: u64,
    /// Pedestrian positions `t-7..t`, oldest first (padded slots as in
    /// [`selfi_nav::PedestrianTrack`]).
    pub ped_past: [[f32; 2]; TRACK_LENGTH],
    /// Which slots of `ped_past` hold a detection (used by the
    /// constant-velocity baseline; PedNet sees positions only).
    pub ped_past_valid: [bool; TRACK_LENGTH],
    /// Robot poses `t-7..t` `(x, y, theta)`, oldest first.
    pub robot_past: [[f32; 3]; TRACK_LENGTH],
    /// Robot poses `t+1..t+8` actually driven (all zeros when `robot_removed`).
    pub robot_future: [[f32; 3]; HORIZON],
    /// The robot's future is withheld from PedNet (presence flag `0`, see
    /// [`crate::pednet`]); the target is unchanged. Default `false`.
    #[serde(default)]
    pub robot_removed: bool,
    /// True pedestrian positions `t+1..t+8` (the target).
    pub ped_future: [[f32; 2]; HORIZON],
    /// Whether the pedestrian was near the robot (see
    /// [`PedNetSample::min_distance_to_robot`]; the convention is
    /// `< NEAR_ROBOT_DISTANCE`).
    pub near_robot: bool,
}

impl PedNetSample {
    /// Smallest distance between pedestrian and robot at step `t` and at the
    /// steps `t+1..t+8` (true future against the driven future) (m).
    pub fn min_distance_to_robot(&self) -> f32 {
        let now = Vector2::from(self.ped_past[TRACK_LENGTH - 1]).norm();
        self.ped_future
            .iter()
            .zip(&self.robot_future)
            .map(|(q, r)| (Vector2::from(*q) - Vector2::new(r[0], r[1])).norm())
            .fold(now, f32::min)
    }

    /// The sample with `near_robot` set from
    /// [`PedNetSample::min_distance_to_robot`] `< NEAR_ROBOT_DISTANCE`.
    pub fn with_near_flag(mut self) -> Self {
        self.near_robot = self.min_distance_to_robot() < NEAR_ROBOT_DISTANCE;
        self
    }

    /// The past as a navigation-stack track (for the baseline predictor).
    pub fn track(&self) -> PedestrianTrack {
        PedestrianTrack {
            id: 0,
            positions: self.ped_past.map(Vector2::from),
            valid: self.ped_past_valid,
            steps_since_seen: TRACK_LENGTH
                - 1
                - (0..TRACK_LENGTH)
                    .rev()
                    .find(|&k| self.ped_past_valid[k])
                    .unwrap_or(TRACK_LENGTH - 1),
        }
    }

    fn is_finite(&self) -> Option<&'static str> {
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        if !finite(self.ped_past.as_flattened()) {
            Some("ped_past")
        } else if !finite(self.robot_past.as_flattened()) {
            Some("robot_past")
        } else if !finite(self.robot_future.as_flattened()) {
            Some("robot_future")
        } else if !finite(self.ped_future.as_flattened()) {
            Some("ped_future")
        } else {
            None
        }
    }
}

/// A batch of samples as tensors.
///
/// # Shapes
///
/// `ped_past [N, 8, 2]`, `robot_past [N, 8, 3]`, `robot_future [N, 8, 3]`,
/// `present [N, 1]` (`0.0` where the robot's future is removed),
/// `ped_future [N, 8, 2]`, `near_robot [N]` (`1.0` near, `0.0` not).
#[derive(Debug, Clone)]
pub struct PedNetBatch {
    /// `[N, 8, 2]` pedestrian pasts.
    pub ped_past: Tensor<3>,
    /// `[N, 8, 3]` robot pasts.
    pub robot_past: Tensor<3>,
    /// `[N, 8, 3]` robot futures.
    pub robot_future: Tensor<3>,
    /// `[N, 1]` robot presence flags.
    pub present: Tensor<2>,
    /// `[N, 8, 2]` true pedestrian futures.
    pub ped_future: Tensor<3>,
    /// `[N]` near-robot flags as `0.0` / `1.0`.
    pub near_robot: Tensor<1>,
}

impl PedNetBatch {
    /// Stack `samples` (at least one) on `device`.
    pub fn from_samples<'a>(
        samples: impl IntoIterator<Item = &'a PedNetSample>,
        device: &Device,
    ) -> Self {
        let mut ped = Vec::<f32>::new();
        let mut rp = Vec::<f32>::new();
        let mut rf = Vec::<f32>::new();
        let mut pf = Vec::<f32>::new();
        let mut near = Vec::new();
        let mut present = Vec::new();
        for s in samples {
            present.push(if s.robot_removed { 0.0f32 } else { 1.0 });
            ped.extend(s.ped_past.as_flattened());
            rp.extend(s.robot_past.as_flattened());
            rf.extend(s.robot_future.as_flattened());
            pf.extend(s.ped_future.as_flattened());
            near.push(if s.near_robot { 1.0f32 } else { 0.0 });
        }
        let n = near.len();
        Self {
            ped_past: Tensor::from_data(TensorData::new(ped, [n, TRACK_LENGTH, 2]), device),
            robot_past: Tensor::from_data(TensorData::new(rp, [n, TRACK_LENGTH, 3]), device),
            robot_future: Tensor::from_data(TensorData::new(rf, [n, HORIZON, 3]), device),
            present: Tensor::from_data(TensorData::new(present, [n, 1]), device),
            ped_future: Tensor::from_data(TensorData::new(pf, [n, HORIZON, 2]), device),
            near_robot: Tensor::from_data(TensorData::new(near, [n]), device),
        }
    }
}

/// Hyperparameters of PedNet training.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PedNetTrainingConfig {
    /// The architecture.
    pub net: PedNetConfig,
    /// Optimiser steps (default: `3000`).
    pub steps: usize,
    /// Samples per step, drawn with replacement (default: `256`).
    pub batch_size: usize,
    /// Adam learning rate (default: `1e-3`).
    pub learning_rate: f64,
    /// Fraction of the episodes held out for evaluation (default: `0.2`).
    pub validation_fraction: f32,
    /// Loss weight of near-robot samples relative to the others (default:
    /// `2.0`: the reaction to the robot is what the objective needs).
    pub near_weight: f32,
    /// Seed of the initial weights, the split and the batches (default: `0`).
    pub seed: u64,
}

impl Default for PedNetTrainingConfig {
    fn default() -> Self {
        Self {
            net: PedNetConfig::default(),
            steps: 3000,
            batch_size: 256,
            learning_rate: 1e-3,
            validation_fraction: 0.2,
            near_weight: 2.0,
            seed: 0,
        }
    }
}

impl PedNetTrainingConfig {
    /// Check every value; the error names the offending field.
    pub fn validate(&self) -> Result<(), ObjectiveError> {
        self.net.validate()?;
        check_config(
            self.batch_size >= 1,
            "PedNetTrainingConfig.batch_size",
            self.batch_size,
            "must be at least 1",
        )?;
        check_config(
            self.learning_rate.is_finite() && self.learning_rate > 0.0,
            "PedNetTrainingConfig.learning_rate",
            self.learning_rate,
            "must be positive",
        )?;
        check_config(
            self.validation_fraction.is_finite()
                && self.validation_fraction > 0.0
                && self.validation_fraction < 1.0,
            "PedNetTrainingConfig.validation_fraction",
            self.validation_fraction,
            "must be in (0, 1)",
        )?;
        check_config(
            self.near_weight.is_finite() && self.near_weight > 0.0,
            "PedNetTrainingConfig.near_weight",
            self.near_weight,
            "must be positive",
        )
    }
}

/// Average displacement error (ADE) and final displacement error (FDE).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrajectoryErrors {
    /// Mean over samples and the 8 steps of the position error (m).
    pub ade: f32,
    /// Mean over samples of the position error at step 8 (m).
    pub fde: f32,
    /// Number of samples averaged.
    pub count: usize,
}

/// PedNet against constant velocity on one set of samples.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PedNetEvaluation {
    /// PedNet on all samples.
    pub pednet: TrajectoryErrors,
    /// Constant velocity on all samples.
    pub constant_velocity: TrajectoryErrors,
    /// PedNet on the samples flagged `near_robot`.
    pub pednet_near: TrajectoryErrors,
    /// Constant velocity on the samples flagged `near_robot`.
    pub constant_velocity_near: TrajectoryErrors,
}

/// Running sums of position errors.
#[derive(Debug, Default, Clone, Copy)]
struct ErrorSums {
    ade: f64,
    fde: f64,
    count: usize,
}

impl ErrorSums {
    fn add(&mut self, predicted: &[[f32; 2]; HORIZON], truth: &[[f32; 2]; HORIZON]) {
        let err = |j: usize| (Vector2::from(predicted[j]) - Vector2::from(truth[j])).norm() as f64;
        self.ade += (0..HORIZON).map(err).sum::<f64>() / HORIZON as f64;
        self.fde += err(HORIZON - 1);
        self.count += 1;
    }

    fn finish(self) -> TrajectoryErrors {
        let n = self.count.max(1) as f64;
        TrajectoryErrors {
            ade: (self.ade / n) as f32,
            fde: (self.fde / n) as f32,
            count: self.count,
        }
    }
}

/// Samples evaluated per forward pass in [`evaluate_pednet`].
const EVALUATION_CHUNK: usize = 1024;

/// ADE/FDE of `net` and of constant velocity on `samples`.
pub fn evaluate_pednet(
    net: &PedNet,
    samples: &[PedNetSample],
    device: &Device,
) -> PedNetEvaluation {
    let device = device.clone().without_autodiff();
    let net = net.valid().to_device(&device);
    let cv = ConstantVelocity::default();
    let (mut all, mut all_cv, mut near, mut near_cv) = Default::default();
    for chunk in samples.chunks(EVALUATION_CHUNK) {
        let batch = PedNetBatch::from_samples(chunk, &device);
        let predicted = net
            .forward_with_presence(
                batch.ped_past,
                batch.robot_past,
                batch.robot_future,
                batch.present,
            )
            .try_into_vec_as::<f32>()
            .unwrap_or_default();
        for (i, s) in chunk.iter().enumerate() {
            let p: [[f32; 2]; HORIZON] = std::array::from_fn(|j| {
                let o = (i * HORIZON + j) * 2;
                [
                    predicted.get(o).copied().unwrap_or(f32::NAN),
                    predicted.get(o + 1).copied().unwrap_or(f32::NAN),
                ]
            });
            let c = cv.predict(&[s.track()], &[], &[])[0].map(|v| [v.x, v.y]);
            ErrorSums::add(&mut all, &p, &s.ped_future);
            ErrorSums::add(&mut all_cv, &c, &s.ped_future);
            if s.near_robot {
                ErrorSums::add(&mut near, &p, &s.ped_future);
                ErrorSums::add(&mut near_cv, &c, &s.ped_future);
            }
        }
    }
    PedNetEvaluation {
        pednet: ErrorSums::finish(all),
        constant_velocity: ErrorSums::finish(all_cv),
        pednet_near: ErrorSums::finish(near),
        constant_velocity_near: ErrorSums::finish(near_cv),
    }
}

/// Split sample indices into `(train, validation)` by episode: a seeded
/// shuffle of the distinct episodes, the first `ceil(fraction * episodes)`
/// held out. Both sides are non-empty when there are two or more episodes.
pub fn split_by_episode(
    samples: &[PedNetSample],
    validation_fraction: f32,
    seed: u64,
) -> (Vec<usize>, Vec<usize>) {
    let episodes: BTreeSet<u64> = samples.iter().map(|s| s.episode).collect();
    let mut episodes: Vec<u64> = episodes.into_iter().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    episodes.shuffle(&mut rng);
    let held = ((episodes.len() as f32 * validation_fraction).ceil() as usize).clamp(
        usize::from(episodes.len() > 1),
        episodes.len().saturating_sub(1),
    );
    let validation: BTreeSet<u64> = episodes[..held].iter().copied().collect();
    (0..samples.len()).partition(|&i| !validation.contains(&samples[i].episode))
}

/// [`ObjectiveError::NonFiniteSample`] for the first sample with a NaN or
/// infinite value.
fn check_finite(samples: &[PedNetSample]) -> Result<(), ObjectiveError> {
    match samples
        .iter()
        .enumerate()
        .find_map(|(i, s)| s.is_finite().map(|w| (i, w)))
    {
        Some((index, what)) => Err(ObjectiveError::NonFiniteSample { index, what }),
        None => Ok(()),
    }
}

/// PedNet with its optimiser and batch sampler: one [`PedNetTrainer::step`]
/// per optimiser update, for callers that report progress or checkpoint.
pub struct PedNetTrainer {
    config: PedNetTrainingConfig,
    net: PedNet,
    optimizer: ModuleOptimizer,
    rng: ChaCha8Rng,
    train: Vec<PedNetSample>,
    device: Device,
    steps_done: usize,
}

impl std::fmt::Debug for PedNetTrainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PedNetTrainer")
            .field("config", &self.config)
            .field("train_samples", &self.train.len())
            .field("steps_done", &self.steps_done)
            .finish_non_exhaustive()
    }
}

impl PedNetTrainer {
    /// A fresh network (seeded) to be trained on `train` (the training
    /// split). `device` gets autodiff enabled.
    pub fn new(
        config: PedNetTrainingConfig,
        train: Vec<PedNetSample>,
        device: &Device,
    ) -> Result<Self, ObjectiveError> {
        config.validate()?;
        if train.is_empty() {
            return Err(ObjectiveError::NotEnoughSamples {
                what: "PedNet training split",
                needed: 1,
                found: 0,
            });
        }
        check_finite(&train)?;
        let device = device.clone().autodiff();
        let net = config.net.init(&device, config.seed)?;
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        rng.set_stream(2);
        Ok(Self {
            config,
            net,
            optimizer: AdamConfig::new().init(),
            rng,
            train,
            device,
            steps_done: 0,
        })
    }

    /// One Adam step on a random batch; returns its (weighted) loss, the mean
    /// squared position error in m^2.
    pub fn step(&mut self) -> f32 {
        let picks: Vec<&PedNetSample> = (0..self.config.batch_size)
            .map(|_| &self.train[self.rng.random_range(0..self.train.len())])
            .collect();
        let batch = PedNetBatch::from_samples(picks, &self.device);
        let predicted = self.net.forward_with_presence(
            batch.ped_past,
            batch.robot_past,
            batch.robot_future,
            batch.present,
        );
        let n = batch.near_robot.dims()[0];
        let per_sample = (predicted - batch.ped_future)
            .square()
            .reshape([n, HORIZON * 2])
            .mean_dim(1)
            .reshape([n]);
        let weights = batch
            .near_robot
            .mul_scalar(self.config.near_weight - 1.0)
            .add_scalar(1.0);
        let loss = (per_sample * weights.clone()).sum() / weights.sum();
        let value = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &self.net);
        self.net = self
            .optimizer
            .step(self.config.learning_rate, self.net.clone(), grads);
        self.steps_done += 1;
        value
    }

    /// Optimiser steps taken so far.
    pub fn steps_done(&self) -> usize {
        self.steps_done
    }

    /// Adam's state (moments and step counts per parameter), for checkpoints.
    pub fn optimizer(&self) -> &ModuleOptimizer {
        &self.optimizer
    }

    /// Words the batch RNG has produced so far. The RNG is ChaCha8 seeded
    /// from `config.seed`, stream 2, so this position is its whole state.
    pub fn batch_rng_word_pos(&self) -> u128 {
        self.rng.get_word_pos()
    }

    /// Continues from a saved state: the network `net` (this trainer's
    /// architecture on its autodiff device, e.g. a checkpoint loaded into a
    /// clone of [`PedNetTrainer::net`]), Adam's state, the steps done and the
    /// batch RNG position ([`PedNetTrainer::batch_rng_word_pos`]). With the
    /// same config and training split, the next [`PedNetTrainer::step`]s are
    /// bit-for-bit those of the run that saved the state.
    pub fn restore(
        &mut self,
        net: PedNet,
        optimizer: ModuleOptimizer,
        steps_done: usize,
        batch_rng_word_pos: u128,
    ) {
        self.net = net;
        self.optimizer = optimizer;
        self.steps_done = steps_done;
        self.rng.set_word_pos(batch_rng_word_pos);
    }

    /// The network being trained (on the autodiff device).
    pub fn net(&self) -> &PedNet {
        &self.net
    }

    /// The trained network, for inference (`valid()`: no autodiff).
    pub fn into_net(self) -> PedNet {
        self.net.valid()
    }
}

/// What [`train_pednet`] reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PedNetTrainingReport {
    /// The configuration used.
    pub config: PedNetTrainingConfig,
    /// Loss of every step (m^2).
    pub losses: Vec<f32>,
    /// Samples in the training split.
    pub train_samples: usize,
    /// Samples in the held-out split.
    pub validation_samples: usize,
    /// ADE/FDE on the held-out split, PedNet next to constant velocity.
    pub validation: PedNetEvaluation,
}

/// Split `samples` by episode, train PedNet for `config.steps` steps and
/// evaluate it on the held-out split. Returns the inference network.
///
/// No sample of the training split has its robot future removed, so the
/// presence flag `0` is never trained: use
/// [`train_pednet_with_dropout`] when the counterfactual of `r^ped` matters.
pub fn train_pednet(
    samples: &[PedNetSample],
    config: &PedNetTrainingConfig,
    device: &Device,
) -> Result<(PedNet, PedNetTrainingReport), ObjectiveError> {
    train_pednet_with_dropout(samples, config, 0.0, device)
}

/// [`train_pednet`] with `dropout` of the training split copied with the
/// robot's future removed (as `selfi pretrain --method pednet` does, see
/// [`crate::pretrain::with_robot_future_dropout`]; seeded by `config.seed`).
/// The held-out split is evaluated as recorded.
pub fn train_pednet_with_dropout(
    samples: &[PedNetSample],
    config: &PedNetTrainingConfig,
    dropout: f32,
    device: &Device,
) -> Result<(PedNet, PedNetTrainingReport), ObjectiveError> {
    config.validate()?;
    check_finite(samples)?;
    let (train, validation) = split_by_episode(samples, config.validation_fraction, config.seed);
    if validation.is_empty() {
        return Err(ObjectiveError::NotEnoughSamples {
            what: "PedNet held-out split (samples from at least 2 episodes)",
            needed: 2,
            found: samples.len(),
        });
    }
    let train_samples = crate::pretrain::with_robot_future_dropout(
        train.iter().map(|&i| samples[i]).collect(),
        dropout,
        config.seed,
    );
    let held_out: Vec<PedNetSample> = validation.iter().map(|&i| samples[i]).collect();
    let mut trainer = PedNetTrainer::new(*config, train_samples, device)?;
    let losses: Vec<f32> = (0..config.steps).map(|_| trainer.step()).collect();
    let net = trainer.into_net();
    let evaluation = evaluate_pednet(&net, &held_out, device);
    Ok((
        net,
        PedNetTrainingReport {
            config: *config,
            losses,
            train_samples: train.len(),
            validation_samples: held_out.len(),
            validation: evaluation,
        },
    ))
}
