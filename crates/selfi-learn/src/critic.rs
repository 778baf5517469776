//! The critic `Qbar` (SPEC S5): `feature ‖ a_{t-1} ‖ tau → 4 x (FC → BN →
//! ReLU) → FC` (five FC layers, the last linear), and the twin critics of TD3.
//!
//! **The previous action.** The paper concatenates the previous action with
//! the image features "to allow the critic to handle any actuator delays":
//! the simulator (like the robot) executes every command one control step
//! late, so the contact that follows `tau_t` was often caused by `a_{t-1}`.
//! [`CriticConfig::previous_action`] (default on) adds those two inputs.
//!
//! **Two batch-norm modes.** [`Critic::forward`] follows the device: batch
//! statistics on the autodiff device (the critic's own step), running
//! statistics on the plain one (targets). [`Critic::forward_running_stats`]
//! always uses the running statistics, with gradients: the actor step takes
//! it, because with batch statistics a shift of every action of the batch by
//! the same amount is normalised away before it reaches `Qbar`, so `Qbar`
//! could never ask for "slower everywhere".

use burn::module::Module;
use burn::nn::{BatchNorm, Linear, LinearConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::actor::ActorOutput;
use crate::batch_norm_settings::{batch_norm, batch_norm_setters, validate_batch_norm};
use crate::learn_error::LearnError;

/// Configuration of a [`Critic`] (and of each half of a [`TwinCritic`]).
///
/// Defaults: feature 512, the previous action (2 inputs), [`ActorOutput::Sequence`] actions (16 inputs),
/// hidden `[256, 256, 128, 64]` (the paper gives no widths; chosen to step
/// down from the 528-wide input), batch-norm momentum 0.1, epsilon 1e-5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CriticConfig {
    /// Encoder feature dimension. Default 512.
    pub feature_dim: usize,
    /// The action input (`tau` of 16 or a single action of 2). Default sequence.
    pub action: ActorOutput,
    /// Feed the previous executed action `a_{t-1}` (2 inputs, between the
    /// feature and the action). Default `true` (the paper's critic).
    pub previous_action: bool,
    /// Widths of the four hidden layers. Default `[256, 256, 128, 64]`.
    pub hidden: [usize; 4],
    /// Batch-norm momentum. Default 0.1.
    pub batch_norm_momentum: f64,
    /// Batch-norm epsilon. Default 1e-5.
    pub batch_norm_epsilon: f64,
}

impl Default for CriticConfig {
    fn default() -> Self {
        Self {
            feature_dim: 512,
            action: ActorOutput::Sequence,
            previous_action: true,
            hidden: [256, 256, 128, 64],
            batch_norm_momentum: 0.1,
            batch_norm_epsilon: 1e-5,
        }
    }
}

impl CriticConfig {
    /// A critic on `feature_dim` features and this action kind; other fields default.
    pub fn new(feature_dim: usize, action: ActorOutput) -> Self {
        Self {
            feature_dim,
            action,
            ..Self::default()
        }
    }

    /// Sets the hidden widths.
    pub fn with_hidden(mut self, hidden: [usize; 4]) -> Self {
        self.hidden = hidden;
        self
    }

    /// Sets whether the previous action is an input.
    pub fn with_previous_action(mut self, previous_action: bool) -> Self {
        self.previous_action = previous_action;
        self
    }

    batch_norm_setters!();

    /// Width of the previous-action input: 2, or 0 when it is off.
    pub fn previous_action_dim(&self) -> usize {
        if self.previous_action { 2 } else { 0 }
    }

    /// Input width: `feature_dim + 2 + 2 T` (`feature_dim + 2 T` without the
    /// previous action).
    pub fn input_dim(&self) -> usize {
        self.feature_dim + self.previous_action_dim() + self.action.dim()
    }

    /// Number of parameters of one critic.
    pub fn num_params(&self) -> usize {
        let mut n = 0;
        let mut d = self.input_dim();
        for &h in &self.hidden {
            n += (d + 1) * h + 2 * h;
            d = h;
        }
        n + d + 1
    }

    /// Checks widths and batch-norm settings.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] naming the offending field.
    pub fn validate(&self) -> Result<(), LearnError> {
        let bad = |m: &str| Err(LearnError::InvalidConfig(m.to_string()));
        if self.feature_dim == 0 || self.hidden.contains(&0) {
            return bad("critic.feature_dim and critic.hidden must be positive");
        }
        validate_batch_norm("critic", self.batch_norm_momentum, self.batch_norm_epsilon)
    }

    /// Builds one critic on `device` (panics on an invalid config; call
    /// [`CriticConfig::validate`] first for an error).
    pub fn init(&self, device: &Device) -> Critic {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
        let [h0, h1, h2, h3] = self.hidden;
        let bn = |n| batch_norm(n, self.batch_norm_momentum, self.batch_norm_epsilon, device);
        Critic {
            fc0: LinearConfig::new(self.input_dim(), h0).init(device),
            bn0: bn(h0),
            fc1: LinearConfig::new(h0, h1).init(device),
            bn1: bn(h1),
            fc2: LinearConfig::new(h1, h2).init(device),
            bn2: bn(h2),
            fc3: LinearConfig::new(h2, h3).init(device),
            bn3: bn(h3),
            fc4: LinearConfig::new(h3, 1).init(device),
            feature_dim: self.feature_dim,
            prev_action_dim: self.previous_action_dim(),
            action_dim: self.action.dim(),
        }
    }

    /// Builds two independently initialised critics.
    pub fn init_twin(&self, device: &Device) -> TwinCritic {
        TwinCritic {
            q1: self.init(device),
            q2: self.init(device),
        }
    }
}

/// One critic. Field names are the checkpoint tensor names
/// (`critic.q1.fc0.weight`, ...).
#[derive(Module, Debug)]
pub struct Critic {
    /// Layer 0 (input → hidden 0).
    pub fc0: Linear,
    /// Batch norm after `fc0`.
    pub bn0: BatchNorm,
    /// Layer 1.
    pub fc1: Linear,
    /// Batch norm after `fc1`.
    pub bn1: BatchNorm,
    /// Layer 2.
    pub fc2: Linear,
    /// Batch norm after `fc2`.
    pub bn2: BatchNorm,
    /// Layer 3.
    pub fc3: Linear,
    /// Batch norm after `fc3`.
    pub bn3: BatchNorm,
    /// Output layer (linear, no activation).
    pub fc4: Linear,
    /// Feature dimension expected.
    pub feature_dim: usize,
    /// Width of the previous-action input (2, or 0 when off).
    pub prev_action_dim: usize,
    /// Flattened action width `2 T`.
    pub action_dim: usize,
}

/// Batch norm with the layer's running statistics, whatever the device
/// (gradients still flow to the input).
fn batch_norm_running(bn: &BatchNorm, x: Tensor<2>) -> Tensor<2> {
    let device = x.device();
    burn::tensor::module::batch_norm(
        x,
        bn.gamma.val(),
        bn.beta.val(),
        bn.running_mean.value().to_device(&device),
        bn.running_var.value().to_device(&device),
        bn.epsilon,
    )
}

impl Critic {
    /// The input row `feature ‖ a_{t-1} ‖ tau` (the previous action left out
    /// when the critic was built without it).
    fn input(&self, feature: Tensor<2>, prev_action: Tensor<2>, actions: Tensor<3>) -> Tensor<2> {
        let [batch, f] = feature.dims();
        debug_assert_eq!(f, self.feature_dim, "critic feature width");
        let [b, t, two] = actions.dims();
        debug_assert_eq!(
            (b, t * two),
            (batch, self.action_dim),
            "critic action shape"
        );
        let actions = actions.reshape([batch, self.action_dim]);
        if self.prev_action_dim == 0 {
            Tensor::cat(vec![feature, actions], 1)
        } else {
            debug_assert_eq!(prev_action.dims(), [batch, 2], "critic previous action");
            Tensor::cat(vec![feature, prev_action, actions], 1)
        }
    }

    /// `Qbar(feature, a_{t-1}, tau)`, batch norm as the device says (batch
    /// statistics on the autodiff device, running ones on the plain device).
    ///
    /// # Shapes
    ///
    /// - `feature`: `[batch, feature_dim]`
    /// - `prev_action`: `[batch, 2]` (ignored without the previous-action input)
    /// - `actions`: `[batch, T, 2]` (as the actor outputs it)
    /// - output: `[batch, 1]`
    pub fn forward(
        &self,
        feature: Tensor<2>,
        prev_action: Tensor<2>,
        actions: Tensor<3>,
    ) -> Tensor<2> {
        self.layers(self.input(feature, prev_action, actions), |bn, x| {
            bn.forward(x)
        })
    }

    /// `Qbar(feature, a_{t-1}, tau)` with every batch norm on its running
    /// statistics, on any device: each sample's value depends on that sample
    /// alone, and gradients reach the inputs (the actor step, module docs).
    /// Shapes as [`Critic::forward`].
    pub fn forward_running_stats(
        &self,
        feature: Tensor<2>,
        prev_action: Tensor<2>,
        actions: Tensor<3>,
    ) -> Tensor<2> {
        self.layers(
            self.input(feature, prev_action, actions),
            batch_norm_running,
        )
    }

    /// The five layers on the input row, each hidden one `FC -> norm ->
    /// ReLU` with `norm` the batch norm as the caller applies it.
    fn layers(&self, x: Tensor<2>, norm: impl Fn(&BatchNorm, Tensor<2>) -> Tensor<2>) -> Tensor<2> {
        let x = relu(norm(&self.bn0, self.fc0.forward(x)));
        let x = relu(norm(&self.bn1, self.fc1.forward(x)));
        let x = relu(norm(&self.bn2, self.fc2.forward(x)));
        let x = relu(norm(&self.bn3, self.fc3.forward(x)));
        self.fc4.forward(x)
    }
}

/// Two independent critics (TD3's clipped double Q).
#[derive(Module, Debug)]
pub struct TwinCritic {
    /// First critic.
    pub q1: Critic,
    /// Second critic.
    pub q2: Critic,
}

impl TwinCritic {
    /// Both estimates.
    ///
    /// # Shapes
    ///
    /// - `feature`: `[batch, feature_dim]`, `prev_action`: `[batch, 2]`,
    ///   `actions`: `[batch, T, 2]`
    /// - output: two `[batch, 1]`
    pub fn forward(
        &self,
        feature: Tensor<2>,
        prev_action: Tensor<2>,
        actions: Tensor<3>,
    ) -> (Tensor<2>, Tensor<2>) {
        (
            self.q1
                .forward(feature.clone(), prev_action.clone(), actions.clone()),
            self.q2.forward(feature, prev_action, actions),
        )
    }

    /// The element-wise minimum `min(Q1, Q2)`.
    ///
    /// # Shapes
    ///
    /// - `feature`: `[batch, feature_dim]`, `prev_action`: `[batch, 2]`,
    ///   `actions`: `[batch, T, 2]`
    /// - output: `[batch, 1]`
    pub fn min(&self, feature: Tensor<2>, prev_action: Tensor<2>, actions: Tensor<3>) -> Tensor<2> {
        let (q1, q2) = self.forward(feature, prev_action, actions);
        q1.min_pair(q2)
    }
}
