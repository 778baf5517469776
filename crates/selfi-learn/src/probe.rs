//! Linear probe of the frozen encoder (SPEC S4.1): does the feature
//! `g_phi(s)` of a pre-trained policy still carry the distance to the
//! nearest obstacle and to the nearest pedestrian, which the critic needs
//! and `J` may miss? Reported next to the pre-training results.
//!
//! **Rows and inputs.** Every row `t` of a HuRoN-sim dataset with a full
//! frame history `t-6..t` and a row `t + goal_offset` in the same trajectory
//! ([`crate::pretrain::Segment`]), optionally thinned to `max_rows` evenly
//! spaced rows. The encoder input is stacked exactly as in pre-training
//! ([`host_batch`]: `I_t, I_{t-1}, .., I_{t-6}, I_goal`, resampled to the
//! encoder's `H`), with the goal frame a **fixed** future row, `t +
//! goal_offset` (default 12 steps = 4 s, inside pre-training's hindsight
//! range of 6..24 steps), so that each row has one feature vector. Features
//! are computed in eval mode (batch norm with its running statistics) on a
//! plain, non-autodiff device, `batch_size` rows per forward pass; in eval
//! mode the batching does not change them.
//!
//! **Targets** (ground truth at `s_t`, `docs/formats/dataset.md`):
//! - *obstacle*: `gt_nearest_static`, robot centre to the nearest static
//!   surface, capped at `obstacle_cap` (default 5 m; the simulator caps it
//!   at 10 m);
//! - *pedestrian*: robot centre (`gt_pose`) to the nearest pedestrian
//!   centre (`gt_pedestrians`), capped at `pedestrian_cap` (default 5 m);
//!   a row without pedestrians counts as the cap. Beyond a few metres
//!   neither distance matters to the critic, and the cap keeps far-away
//!   values from dominating the squared error.
//!
//! **Split** by episode ([`episode_split`]): a seeded shuffle of the
//! episodes, the first `ceil(held_out_fraction * episodes)` held out, so
//! near-duplicate neighbouring rows never straddle the split.
//!
//! **Fit** ([`RidgeProbe`]): ridge regression on standardised features
//! (mean and standard deviation of the training rows; constant features
//! become zero), minimising `1/n sum_i (y_i - b - z_i . w)^2 + lambda |w|^2`
//! in closed form: `b = mean(y)`, `(Z^T Z / n + lambda I) w = Z^T (y - b) / n`,
//! solved by Cholesky in `f64` (nalgebra). `lambda = 1e-2` by default: one
//! percent of a unit-variance feature's own variance, enough to keep the
//! system well conditioned with hundreds of correlated features, small
//! enough not to shrink a real signal.
//!
//! **Scores** on the held-out rows ([`ProbeScore`]): `R^2 = 1 - SSE / SST`
//! (SST around the held-out mean), the RMSE, and the RMSE of the mean
//! predictor (the training-row mean for every held-out row) — the probe
//! is worth what its RMSE gains on that. The same probe on a randomly
//! initialised encoder of the same architecture (seeded, eval mode, default
//! running statistics) is the reference: what an untrained conv-net's
//! features already carry.

use std::collections::BTreeSet;
use std::num::NonZeroUsize;
use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::tensor::Device;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use selfi_data::PEDESTRIAN_CAPACITY;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{Checkpoint, CheckpointMeta};
use crate::encoder::{Encoder, images_to_input};
use crate::learn_error::LearnError;
use crate::observation_stack::PAST_FRAMES;
use crate::policy::{Policy, PolicyConfig};
use crate::pretrain::batch_sampler::HindsightPick;
use crate::pretrain::loaded_dataset::LoadedDataset;
use crate::pretrain::policy_batch::host_batch;
use crate::pretrain::pretrain_error::PretrainError;
use crate::pretrain::train_state::STEP_COUNTER;

/// Settings of the probe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProbeConfig {
    /// The goal image of row `t` is the frame of row `t + goal_offset`
    /// (default: `12` steps = 4 s at 3 Hz).
    pub goal_offset: usize,
    /// Cap of the nearest-obstacle distance (default: `5.0` m).
    pub obstacle_cap: f32,
    /// Cap of the nearest-pedestrian distance; rows without pedestrians get
    /// the cap (default: `5.0` m).
    pub pedestrian_cap: f32,
    /// Ridge penalty `lambda` on the weights of the standardised features
    /// (default: `1e-2`).
    pub ridge_lambda: f64,
    /// Fraction of the episodes held out (default: `0.2`).
    pub held_out_fraction: f32,
    /// Use at most this many rows, evenly spaced over the dataset (default:
    /// all).
    pub max_rows: Option<NonZeroUsize>,
    /// Rows per encoder forward pass (default: `64`).
    pub batch_size: usize,
    /// Seed of the episode split and of the random-init reference encoder
    /// (default: `0`).
    pub seed: u64,
}

impl Default for ProbeConfig {
    fn default() -> Self {
        Self {
            goal_offset: 12,
            obstacle_cap: 5.0,
            pedestrian_cap: 5.0,
            ridge_lambda: 1e-2,
            held_out_fraction: 0.2,
            max_rows: None,
            batch_size: 64,
            seed: 0,
        }
    }
}

impl ProbeConfig {
    /// Checks every value; the error names the offending field.
    ///
    /// # Errors
    ///
    /// [`PretrainError::InvalidConfig`].
    pub fn validate(&self) -> Result<(), PretrainError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.goal_offset == 0 {
            return Err(PretrainError::config(
                "probe.goal_offset",
                "must be at least 1 step",
            ));
        }
        if !positive(f64::from(self.obstacle_cap)) {
            return Err(PretrainError::config(
                "probe.obstacle_cap",
                format!("must be a positive distance (m), got {}", self.obstacle_cap),
            ));
        }
        if !positive(f64::from(self.pedestrian_cap)) {
            return Err(PretrainError::config(
                "probe.pedestrian_cap",
                format!(
                    "must be a positive distance (m), got {}",
                    self.pedestrian_cap
                ),
            ));
        }
        if !positive(self.ridge_lambda) {
            return Err(PretrainError::config(
                "probe.ridge_lambda",
                format!("must be positive, got {}", self.ridge_lambda),
            ));
        }
        if !(self.held_out_fraction > 0.0 && self.held_out_fraction < 1.0) {
            return Err(PretrainError::config(
                "probe.held_out_fraction",
                format!("must be in (0, 1), got {}", self.held_out_fraction),
            ));
        }
        if self.batch_size == 0 {
            return Err(PretrainError::config(
                "probe.batch_size",
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// The probed rows and their targets, in dataset order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ProbeRows {
    /// Global row indices `t` (ascending).
    pub rows: Vec<usize>,
    /// Episode of each row.
    pub episodes: Vec<u32>,
    /// Capped distance from the robot centre to the nearest static surface (m).
    pub obstacle: Vec<f32>,
    /// Capped distance from the robot centre to the nearest pedestrian centre (m).
    pub pedestrian: Vec<f32>,
}

impl ProbeRows {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// Ground-truth distance from the robot centre to the nearest static
/// surface at row `g`, capped at `cap` (m).
pub fn nearest_obstacle(data: &LoadedDataset, g: usize, cap: f32) -> f32 {
    let (c, r) = data.locate(g);
    c.gt_nearest_static[r].min(cap)
}

/// Ground-truth distance from the robot centre to the nearest pedestrian
/// centre at row `g`, capped at `cap` (m); `cap` without pedestrians.
pub fn nearest_pedestrian(data: &LoadedDataset, g: usize, cap: f32) -> f32 {
    let (c, r) = data.locate(g);
    let (x, y) = (c.gt_pose[3 * r], c.gt_pose[3 * r + 1]);
    let count = (c.gt_pedestrian_count[r].max(0) as usize).min(PEDESTRIAN_CAPACITY);
    let peds = &c.gt_pedestrians[r * PEDESTRIAN_CAPACITY * 4..][..count * 4];
    peds.chunks_exact(4)
        .map(|p| (p[0] - x).hypot(p[1] - y))
        .fold(cap, f32::min)
}

/// The rows of `data` the probe uses (see the module docs) with their targets.
pub fn probe_rows(data: &LoadedDataset, config: &ProbeConfig) -> ProbeRows {
    let eligible: Vec<usize> = data
        .segments()
        .iter()
        .flat_map(|s| {
            let last = (s.first + s.len).saturating_sub(config.goal_offset + 1);
            (s.first + PAST_FRAMES)..=last
        })
        .collect();
    let rows: Vec<usize> = match config.max_rows {
        Some(m) if m.get() < eligible.len() => (0..m.get())
            .map(|i| eligible[i * eligible.len() / m.get()])
            .collect(),
        _ => eligible,
    };
    ProbeRows {
        episodes: rows.iter().map(|&g| data.episode(g)).collect(),
        obstacle: rows
            .iter()
            .map(|&g| nearest_obstacle(data, g, config.obstacle_cap))
            .collect(),
        pedestrian: rows
            .iter()
            .map(|&g| nearest_pedestrian(data, g, config.pedestrian_cap))
            .collect(),
        rows,
    }
}

/// Feature vectors, one per row, row-major.
///
/// # Shapes
///
/// `values`: `[rows, dim]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Features {
    /// Feature dimension.
    pub dim: usize,
    /// `rows x dim` values.
    pub values: Vec<f32>,
}

impl Features {
    /// Features from row-major `values` of dimension `dim` (`values.len()`
    /// must be a multiple of `dim`).
    pub fn new(dim: usize, values: Vec<f32>) -> Self {
        debug_assert!(dim > 0 && values.len().is_multiple_of(dim));
        Self { dim, values }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.values.len().checked_div(self.dim).unwrap_or(0)
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.values[i * self.dim..(i + 1) * self.dim]
    }
}

/// Eval-mode features of `encoder` for `rows` of `data`, the goal frame
/// `goal_offset` rows ahead (each `row + goal_offset` must be in the row's
/// trajectory, as [`probe_rows`] guarantees), `batch_size` rows per forward
/// pass; `progress` gets the rows done so far.
///
/// # Errors
///
/// [`PretrainError::Learn`] if the stacked images do not fit the encoder.
pub fn encoder_features(
    encoder: &Encoder,
    data: &LoadedDataset,
    rows: &[usize],
    goal_offset: usize,
    batch_size: usize,
    device: &Device,
    progress: &mut dyn FnMut(usize),
) -> Result<Features, PretrainError> {
    let device = device.clone().without_autodiff();
    let encoder = encoder.clone().valid().to_device(&device);
    let size = encoder.input_size;
    let mut values = Vec::with_capacity(rows.len() * encoder.feature_dim);
    for chunk in rows.chunks(batch_size.max(1)) {
        let picks: Vec<HindsightPick> = chunk
            .iter()
            .map(|&row| HindsightPick {
                row,
                goal_row: row + goal_offset,
            })
            .collect();
        let batch = host_batch(data, &picks, size, false);
        let images = images_to_input(&batch.images, picks.len(), size, &device)?;
        let feature = encoder
            .forward(images)
            .try_into_vec_as::<f32>()
            .map_err(|e| LearnError::InvalidConfig(format!("encoder features: {e:?}")))?;
        values.extend(feature);
        progress(values.len() / encoder.feature_dim);
    }
    Ok(Features::new(encoder.feature_dim, values))
}

/// Training and held-out rows (indices into [`ProbeRows`]).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize)]
pub struct ProbeSplit {
    /// Rows the probe is fitted on.
    pub train: Vec<usize>,
    /// Rows it is scored on.
    pub held_out: Vec<usize>,
    /// The held-out episodes, ascending.
    pub held_out_episodes: Vec<u32>,
}

/// Splits rows by episode (`episodes[i]` is row `i`'s): a seeded shuffle of
/// the distinct episodes, the first `ceil(fraction * episodes)` held out;
/// both sides are non-empty when there are two or more episodes.
pub fn episode_split(episodes: &[u32], fraction: f32, seed: u64) -> ProbeSplit {
    let distinct: BTreeSet<u32> = episodes.iter().copied().collect();
    let mut order: Vec<u32> = distinct.into_iter().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(3);
    order.shuffle(&mut rng);
    let held = ((order.len() as f32 * fraction).ceil() as usize)
        .clamp(usize::from(order.len() > 1), order.len().saturating_sub(1));
    let held_out: BTreeSet<u32> = order[..held].iter().copied().collect();
    let (held_rows, train): (Vec<usize>, Vec<usize>) =
        (0..episodes.len()).partition(|&i| held_out.contains(&episodes[i]));
    ProbeSplit {
        train,
        held_out: held_rows,
        held_out_episodes: held_out.into_iter().collect(),
    }
}

/// A fitted ridge probe `y = bias + z . weights`, `z` the standardised feature.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RidgeProbe {
    /// Mean of each feature over the training rows.
    pub mean: Vec<f64>,
    /// Standard deviation of each feature over the training rows (`0.0`:
    /// constant, the feature is ignored).
    pub scale: Vec<f64>,
    /// Weights of the standardised features.
    pub weights: Vec<f64>,
    /// Mean target of the training rows.
    pub bias: f64,
}

impl RidgeProbe {
    /// Fits `targets[i] ~ features.row(i)` over the rows `train` with
    /// penalty `lambda` (see the module docs).
    ///
    /// # Errors
    ///
    /// [`PretrainError::InvalidConfig`] for no training rows or a
    /// non-positive `lambda`.
    pub fn fit(
        features: &Features,
        targets: &[f32],
        train: &[usize],
        lambda: f64,
    ) -> Result<Self, PretrainError> {
        debug_assert_eq!(features.len(), targets.len());
        if train.is_empty() {
            return Err(PretrainError::config(
                "probe.held_out_fraction",
                "no training rows left",
            ));
        }
        if !(lambda.is_finite() && lambda > 0.0) {
            return Err(PretrainError::config(
                "probe.ridge_lambda",
                format!("must be positive, got {lambda}"),
            ));
        }
        let (n, d) = (train.len(), features.dim);
        let nf = n as f64;
        let mut mean = vec![0.0f64; d];
        for &i in train {
            for (m, &x) in mean.iter_mut().zip(features.row(i)) {
                *m += f64::from(x) / nf;
            }
        }
        let mut var = vec![0.0f64; d];
        for &i in train {
            for ((v, &x), m) in var.iter_mut().zip(features.row(i)).zip(&mean) {
                *v += (f64::from(x) - m).powi(2) / nf;
            }
        }
        let scale: Vec<f64> = var
            .iter()
            .map(|&v| if v > 1e-20 { v.sqrt() } else { 0.0 })
            .collect();
        let probe = Self {
            mean,
            scale,
            weights: vec![0.0; d],
            bias: train.iter().map(|&i| f64::from(targets[i])).sum::<f64>() / nf,
        };
        let z = DMatrix::from_fn(n, d, |r, j| probe.standardised(features.row(train[r]), j));
        let y = DVector::from_fn(n, |r, _| f64::from(targets[train[r]]) - probe.bias);
        let a = z.tr_mul(&z) / nf + DMatrix::identity(d, d) * lambda;
        let b = z.tr_mul(&y) / nf;
        let weights = nalgebra::linalg::Cholesky::new(a)
            .map(|c| c.solve(&b))
            .ok_or_else(|| {
                PretrainError::config("probe.ridge_lambda", "the ridge system is not solvable")
            })?;
        Ok(Self {
            weights: weights.iter().copied().collect(),
            ..probe
        })
    }

    fn standardised(&self, x: &[f32], j: usize) -> f64 {
        if self.scale[j] > 0.0 {
            (f64::from(x[j]) - self.mean[j]) / self.scale[j]
        } else {
            0.0
        }
    }

    /// The prediction for one feature vector.
    pub fn predict(&self, x: &[f32]) -> f64 {
        self.bias
            + (0..self.weights.len())
                .map(|j| self.weights[j] * self.standardised(x, j))
                .sum::<f64>()
    }

    /// The probe in raw feature units: `(w, c)` with `predict(x) = c + w . x`.
    pub fn raw_weights(&self) -> (Vec<f64>, f64) {
        let w: Vec<f64> = self
            .weights
            .iter()
            .zip(&self.scale)
            .map(|(w, s)| if *s > 0.0 { w / s } else { 0.0 })
            .collect();
        let c = self.bias - w.iter().zip(&self.mean).map(|(w, m)| w * m).sum::<f64>();
        (w, c)
    }
}

/// How well a probe predicts one target on the held-out rows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProbeScore {
    /// `1 - SSE / SST` (SST around the held-out mean); `None` when the
    /// held-out target is constant.
    pub r2: Option<f64>,
    /// Root mean squared error of the probe (m).
    pub rmse: f64,
    /// Root mean squared error of predicting the training-row mean (m).
    pub rmse_mean_predictor: f64,
    /// Mean of the target on the held-out rows (m).
    pub held_out_mean: f64,
}

/// Fits a [`RidgeProbe`] on `split.train` and scores it on `split.held_out`.
///
/// # Errors
///
/// As [`RidgeProbe::fit`]; [`PretrainError::InvalidConfig`] for no held-out rows.
pub fn fit_and_score(
    features: &Features,
    targets: &[f32],
    split: &ProbeSplit,
    lambda: f64,
) -> Result<ProbeScore, PretrainError> {
    if split.held_out.is_empty() {
        return Err(PretrainError::config(
            "probe.held_out_fraction",
            "no held-out rows",
        ));
    }
    let probe = RidgeProbe::fit(features, targets, &split.train, lambda)?;
    let n = split.held_out.len() as f64;
    let truth: Vec<f64> = split
        .held_out
        .iter()
        .map(|&i| f64::from(targets[i]))
        .collect();
    let held_out_mean = truth.iter().sum::<f64>() / n;
    let sse: f64 = split
        .held_out
        .iter()
        .zip(&truth)
        .map(|(&i, y)| (probe.predict(features.row(i)) - y).powi(2))
        .sum();
    let sse_mean: f64 = truth.iter().map(|y| (probe.bias - y).powi(2)).sum();
    let sst: f64 = truth.iter().map(|y| (held_out_mean - y).powi(2)).sum();
    Ok(ProbeScore {
        r2: (sst > 0.0).then(|| 1.0 - sse / sst),
        rmse: (sse / n).sqrt(),
        rmse_mean_predictor: (sse_mean / n).sqrt(),
        held_out_mean,
    })
}

/// The probe of one encoder on both targets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EncoderProbe {
    /// Distance to the nearest static obstacle.
    pub obstacle: ProbeScore,
    /// Distance to the nearest pedestrian.
    pub pedestrian: ProbeScore,
}

/// The encoder of a policy checkpoint, with what the checkpoint says about it.
#[derive(Debug, Clone)]
pub struct FrozenEncoder {
    /// The checkpoint file.
    pub path: PathBuf,
    /// Its header.
    pub meta: CheckpointMeta,
    /// The policy architecture recorded in it.
    pub config: PolicyConfig,
    /// The encoder `g_phi`, on the device it was loaded to.
    pub encoder: Encoder,
}

impl FrozenEncoder {
    /// Loads the encoder of the policy checkpoint `path` onto `device`
    /// (a plain device: the probe never trains it).
    ///
    /// # Errors
    ///
    /// [`PretrainError::Learn`]: a missing or unreadable file (the error
    /// names it) or one that holds no policy.
    pub fn load(path: &Path, device: &Device) -> Result<Self, PretrainError> {
        let checkpoint = Checkpoint::read(path)?;
        let (policy, config) = Policy::from_checkpoint(&checkpoint, device)?;
        Ok(Self {
            path: path.to_path_buf(),
            meta: checkpoint.meta().clone(),
            config,
            encoder: policy.encoder,
        })
    }
}

/// What [`run_probe`] reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeReport {
    /// The probed checkpoint.
    pub checkpoint: PathBuf,
    /// The dataset directory.
    pub data: PathBuf,
    /// The checkpoint's training method.
    pub method: String,
    /// Its architecture preset (`custom` if none).
    pub preset: String,
    /// Its `step` counter, if any.
    pub step: Option<u64>,
    /// The settings used.
    pub config: ProbeConfig,
    /// Encoder feature dimension.
    pub feature_dim: usize,
    /// Rows probed.
    pub rows: usize,
    /// Rows the probes were fitted on.
    pub train_rows: usize,
    /// Rows they were scored on.
    pub held_out_rows: usize,
    /// Episodes among the rows.
    pub episodes: usize,
    /// The held-out episodes.
    pub held_out_episodes: Vec<u32>,
    /// Rows with a pedestrian closer than `pedestrian_cap`.
    pub rows_with_pedestrian_in_range: usize,
    /// The checkpoint's encoder.
    pub trained: EncoderProbe,
    /// A randomly initialised encoder of the same architecture (seed `config.seed`).
    pub random_init: EncoderProbe,
}

/// Probes `encoder` and a randomly initialised encoder of its architecture
/// on `data` (see the module docs). `progress(done, total)` counts encoded
/// rows over both encoders.
///
/// # Errors
///
/// [`PretrainError::InvalidConfig`] for a bad `config`;
/// [`PretrainError::NotEnoughData`] without usable rows from two episodes.
pub fn run_probe(
    encoder: &FrozenEncoder,
    data: &LoadedDataset,
    config: &ProbeConfig,
    device: &Device,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ProbeReport, PretrainError> {
    config.validate()?;
    let rows = probe_rows(data, config);
    let split = episode_split(&rows.episodes, config.held_out_fraction, config.seed);
    if split.train.is_empty() || split.held_out.is_empty() {
        return Err(PretrainError::NotEnoughData {
            dir: data.dir().to_path_buf(),
            reason: format!(
                "the probe needs rows from at least two episodes with {} past frames and a goal {} steps ahead ({} rows found)",
                PAST_FRAMES,
                config.goal_offset,
                rows.len()
            ),
        });
    }
    let device = device.clone().without_autodiff();
    let random = encoder.config.init_seeded(&device, config.seed).encoder;
    let total = 2 * rows.len();
    let mut probes = Vec::with_capacity(2);
    for (k, net) in [&encoder.encoder, &random].into_iter().enumerate() {
        let features = encoder_features(
            net,
            data,
            &rows.rows,
            config.goal_offset,
            config.batch_size,
            &device,
            &mut |done| progress(k * rows.len() + done, total),
        )?;
        probes.push(EncoderProbe {
            obstacle: fit_and_score(&features, &rows.obstacle, &split, config.ridge_lambda)?,
            pedestrian: fit_and_score(&features, &rows.pedestrian, &split, config.ridge_lambda)?,
        });
    }
    Ok(ProbeReport {
        checkpoint: encoder.path.clone(),
        data: data.dir().to_path_buf(),
        method: encoder.meta.method.clone(),
        preset: encoder.config.preset_name().to_string(),
        step: encoder.meta.counters.get(STEP_COUNTER).copied(),
        config: config.clone(),
        feature_dim: encoder.encoder.feature_dim,
        rows: rows.len(),
        train_rows: split.train.len(),
        held_out_rows: split.held_out.len(),
        episodes: rows.episodes.iter().collect::<BTreeSet<_>>().len(),
        held_out_episodes: split.held_out_episodes.clone(),
        rows_with_pedestrian_in_range: rows
            .pedestrian
            .iter()
            .filter(|&&d| d < config.pedestrian_cap)
            .count(),
        trained: probes[0],
        random_init: probes[1],
    })
}
