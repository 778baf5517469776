//! The actor `pi_theta` (SPEC S5): `feature ‖ previous action ‖ robot radius
//! → FC → BN → ReLU → FC → BN → ReLU → FC → tanh`, scaled to the action bounds.

use burn::module::Module;
use burn::nn::{BatchNorm, Linear, LinearConfig};
use burn::tensor::activation::{relu, tanh};
use burn::tensor::{Device, Tensor, TensorData};
use selfi_core::{ActionBounds, constants::HORIZON};
use serde::{Deserialize, Serialize};

use crate::batch_norm_settings::{batch_norm, batch_norm_setters, validate_batch_norm};
use crate::learn_error::LearnError;

/// Extra actor inputs next to the feature: previous action `(v, omega)` and
/// the robot radius `r_r` (m).
pub const ACTOR_EXTRA_INPUTS: usize = 3;

/// What the actor outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActorOutput {
    /// An action sequence `tau = 8 x (v, omega)` (16 outputs): SACSoN, SELFI.
    #[default]
    Sequence,
    /// One action `(v, omega)` (2 outputs): the single-step baselines.
    Single,
}

impl ActorOutput {
    /// Number of actions `T` (8 or 1).
    pub fn horizon(self) -> usize {
        match self {
            ActorOutput::Sequence => HORIZON,
            ActorOutput::Single => 1,
        }
    }

    /// Number of scalar outputs `2 T`.
    pub fn dim(self) -> usize {
        2 * self.horizon()
    }

    /// Name used in checkpoints (`"sequence"`, `"single"`).
    pub fn name(self) -> &'static str {
        match self {
            ActorOutput::Sequence => "sequence",
            ActorOutput::Single => "single",
        }
    }
}

/// Configuration of the [`Actor`].
///
/// Defaults: feature 512, hidden `[128, 64]`, [`ActorOutput::Sequence`],
/// bounds `v in [0, 0.5]` m/s, `omega in [-1, 1]` rad/s, batch-norm momentum
/// 0.1, epsilon 1e-5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActorConfig {
    /// Encoder feature dimension. Default 512.
    pub feature_dim: usize,
    /// Widths of the two hidden layers. Default `[128, 64]`.
    pub hidden: [usize; 2],
    /// Sequence or single action. Default sequence.
    pub output: ActorOutput,
    /// Action bounds the tanh output is scaled to. Default [`ActionBounds::default`].
    pub bounds: ActionBounds,
    /// Batch-norm momentum. Default 0.1.
    pub batch_norm_momentum: f64,
    /// Batch-norm epsilon. Default 1e-5.
    pub batch_norm_epsilon: f64,
}

impl Default for ActorConfig {
    fn default() -> Self {
        Self {
            feature_dim: 512,
            hidden: [128, 64],
            output: ActorOutput::Sequence,
            bounds: ActionBounds::default(),
            batch_norm_momentum: 0.1,
            batch_norm_epsilon: 1e-5,
        }
    }
}

impl ActorConfig {
    /// An actor on `feature_dim` features with this output; other fields default.
    pub fn new(feature_dim: usize, output: ActorOutput) -> Self {
        Self {
            feature_dim,
            output,
            ..Self::default()
        }
    }

    /// Sets the hidden widths.
    pub fn with_hidden(mut self, hidden: [usize; 2]) -> Self {
        self.hidden = hidden;
        self
    }

    /// Sets the action bounds.
    pub fn with_bounds(mut self, bounds: ActionBounds) -> Self {
        self.bounds = bounds;
        self
    }

    batch_norm_setters!();

    /// Input width: `feature_dim + 3`.
    pub fn input_dim(&self) -> usize {
        self.feature_dim + ACTOR_EXTRA_INPUTS
    }

    /// Number of parameters.
    pub fn num_params(&self) -> usize {
        let [h0, h1] = self.hidden;
        let out = self.output.dim();
        (self.input_dim() + 1) * h0 + 2 * h0 + (h0 + 1) * h1 + 2 * h1 + (h1 + 1) * out
    }

    /// Checks widths, bounds and batch-norm settings.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] naming the offending field.
    pub fn validate(&self) -> Result<(), LearnError> {
        let bad = |m: &str| Err(LearnError::InvalidConfig(m.to_string()));
        if self.feature_dim == 0 || self.hidden.contains(&0) {
            return bad("actor.feature_dim and actor.hidden must be positive");
        }
        let b = &self.bounds;
        if !(b.v_min.is_finite() && b.v_max.is_finite() && b.v_min < b.v_max) {
            return bad("actor.bounds: need finite v_min < v_max");
        }
        if !(b.omega_max.is_finite() && b.omega_max > 0.0) {
            return bad("actor.bounds.omega_max must be finite and > 0");
        }
        validate_batch_norm("actor", self.batch_norm_momentum, self.batch_norm_epsilon)
    }

    /// Builds the actor on `device` (panics on an invalid config; call
    /// [`ActorConfig::validate`] first for an error).
    pub fn init(&self, device: &Device) -> Actor {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
        let [h0, h1] = self.hidden;
        let bn = |n| batch_norm(n, self.batch_norm_momentum, self.batch_norm_epsilon, device);
        let b = self.bounds;
        Actor {
            fc0: LinearConfig::new(self.input_dim(), h0).init(device),
            bn0: bn(h0),
            fc1: LinearConfig::new(h0, h1).init(device),
            bn1: bn(h1),
            fc2: LinearConfig::new(h1, self.output.dim()).init(device),
            feature_dim: self.feature_dim,
            horizon: self.output.horizon(),
            low: [b.v_min, -b.omega_max],
            high: [b.v_max, b.omega_max],
        }
    }
}

/// The actor network. Field names are the checkpoint tensor names
/// (`actor.fc0.weight`, `actor.bn0.running_var`, ...).
#[derive(Module, Debug)]
pub struct Actor {
    /// First layer (input → hidden 0).
    pub fc0: Linear,
    /// Batch norm after `fc0`.
    pub bn0: BatchNorm,
    /// Second layer (hidden 0 → hidden 1).
    pub fc1: Linear,
    /// Batch norm after `fc1`.
    pub bn1: BatchNorm,
    /// Output layer (hidden 1 → `2 T`), followed by tanh.
    pub fc2: Linear,
    /// Feature dimension expected.
    pub feature_dim: usize,
    /// Number of actions `T` in the output.
    pub horizon: usize,
    /// Lower bounds `[v_min, -omega_max]`.
    pub low: [f32; 2],
    /// Upper bounds `[v_max, omega_max]`.
    pub high: [f32; 2],
}

impl Actor {
    /// The action sequence for a batch.
    ///
    /// Each output is `low + (tanh(x) + 1) / 2 * (high - low)`, so it lies
    /// within the action bounds (inclusive; tanh saturates at ±1 in `f32`).
    ///
    /// # Shapes
    ///
    /// - `feature`: `[batch, feature_dim]`
    /// - `previous_action`: `[batch, 2]` (`v` m/s, `omega` rad/s)
    /// - `robot_radius`: `[batch, 1]` (m)
    /// - output: `[batch, T, 2]` with `[.., 0] = v`, `[.., 1] = omega`; `T` is 8
    ///   for [`ActorOutput::Sequence`] and 1 for [`ActorOutput::Single`]
    pub fn forward(
        &self,
        feature: Tensor<2>,
        previous_action: Tensor<2>,
        robot_radius: Tensor<2>,
    ) -> Tensor<3> {
        let [batch, f] = feature.dims();
        debug_assert_eq!(f, self.feature_dim, "actor feature width");
        debug_assert_eq!(previous_action.dims(), [batch, 2], "previous action shape");
        debug_assert_eq!(robot_radius.dims(), [batch, 1], "robot radius shape");
        let x = Tensor::cat(vec![feature, previous_action, robot_radius], 1);
        let x = relu(self.bn0.forward(self.fc0.forward(x)));
        let x = relu(self.bn1.forward(self.fc1.forward(x)));
        let unit = tanh(self.fc2.forward(x)).reshape([batch, self.horizon, 2]);
        let device = unit.device();
        let low = Tensor::<3>::from_data(TensorData::new(self.low.to_vec(), [1, 1, 2]), &device);
        let span: Vec<f32> = (0..2).map(|i| 0.5 * (self.high[i] - self.low[i])).collect();
        let span = Tensor::<3>::from_data(TensorData::new(span, [1, 1, 2]), &device);
        (unit + 1.0) * span + low
    }

    /// Number of actions `T` in the output.
    pub fn horizon(&self) -> usize {
        self.horizon
    }
}
