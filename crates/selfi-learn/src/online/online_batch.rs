//! A batch of [`Transition`]s as flat host arrays, checked once, and turned
//! into tensors on whichever device a network lives on (online networks on
//! the autodiff device, targets on the plain one).

use burn::tensor::{Device, Tensor, TensorData};
use selfi_core::constants::HORIZON;

use crate::learn_error::LearnError;
use crate::objective::{ObjectiveInputs, ObjectiveSample};
use crate::online::transition::Transition;

/// The host side of one update's batch (see the module docs).
///
/// # Shapes
///
/// With `B` transitions and features of width `F`: `features`,
/// `next_features` `[B, F]`; `prev_action`, `next_prev_action` `[B, 2]`;
/// `plan` `[B, 8, 2]`; `reward`, `not_terminated` `[B, 1]`.
#[derive(Debug, Clone)]
pub struct OnlineBatch<'a> {
    transitions: &'a [&'a Transition],
    feature_dim: usize,
    features: Vec<f32>,
    next_features: Vec<f32>,
    prev_action: Vec<f32>,
    next_prev_action: Vec<f32>,
    plan: Vec<f32>,
    reward: Vec<f32>,
    not_terminated: Vec<f32>,
}

impl<'a> OnlineBatch<'a> {
    /// Flattens `batch`, checking that it is not empty, that every feature
    /// vector has `feature_dim` values and that rewards and features are finite.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidObservation`] naming the offending transition
    /// (its index in the batch, robot, episode and step).
    pub fn new(batch: &'a [&'a Transition], feature_dim: usize) -> Result<Self, LearnError> {
        if batch.is_empty() {
            return Err(LearnError::InvalidObservation(
                "an update needs at least one transition, the batch is empty".into(),
            ));
        }
        let b = batch.len();
        let mut out = Self {
            transitions: batch,
            feature_dim,
            features: Vec::with_capacity(b * feature_dim),
            next_features: Vec::with_capacity(b * feature_dim),
            prev_action: Vec::with_capacity(2 * b),
            next_prev_action: Vec::with_capacity(2 * b),
            plan: Vec::with_capacity(2 * HORIZON * b),
            reward: Vec::with_capacity(b),
            not_terminated: Vec::with_capacity(b),
        };
        for (i, t) in batch.iter().enumerate() {
            let bad = |what: String| {
                LearnError::InvalidObservation(format!(
                    "transition #{i} of the batch (robot {}, episode {}, step {}): {what}",
                    t.robot_id, t.episode, t.step
                ))
            };
            for (name, f) in [
                ("features", &t.features),
                ("next_features", &t.next_features),
            ] {
                if f.len() != feature_dim {
                    return Err(bad(format!(
                        "`{name}` has {} values, the networks take {feature_dim}",
                        f.len()
                    )));
                }
                if f.iter().any(|v| !v.is_finite()) {
                    return Err(bad(format!("`{name}` is not finite")));
                }
            }
            if !t.reward.is_finite() {
                return Err(bad(format!("reward {} is not finite", t.reward)));
            }
            out.features.extend_from_slice(&t.features);
            out.next_features.extend_from_slice(&t.next_features);
            out.prev_action.extend(t.prev_action);
            // The actor input at s_{t+1} is the action executed at t.
            out.next_prev_action.extend(t.action());
            out.plan.extend(t.plan.iter().flatten());
            out.reward.push(t.reward);
            out.not_terminated.push(t.bootstrap());
        }
        Ok(out)
    }

    /// Batch size `B`.
    pub fn len(&self) -> usize {
        self.transitions.len()
    }

    /// Always `false` (an empty batch is refused by [`OnlineBatch::new`]).
    pub fn is_empty(&self) -> bool {
        self.transitions.is_empty()
    }

    /// The transitions.
    pub fn transitions(&self) -> &[&'a Transition] {
        self.transitions
    }

    fn t2(&self, values: &[f32], width: usize, device: &Device) -> Tensor<2> {
        Tensor::from_data(
            TensorData::new(values.to_vec(), [self.len(), width]),
            device,
        )
    }

    /// `g_phi(s_t)`, `[B, F]`.
    pub fn features(&self, device: &Device) -> Tensor<2> {
        self.t2(&self.features, self.feature_dim, device)
    }

    /// `g_phi(s_{t+1})`, `[B, F]`.
    pub fn next_features(&self, device: &Device) -> Tensor<2> {
        self.t2(&self.next_features, self.feature_dim, device)
    }

    /// `a_{t-1}` (actor input at `s_t`), `[B, 2]`.
    pub fn prev_action(&self, device: &Device) -> Tensor<2> {
        self.t2(&self.prev_action, 2, device)
    }

    /// `a_t` (actor input at `s_{t+1}`), `[B, 2]`.
    pub fn next_prev_action(&self, device: &Device) -> Tensor<2> {
        self.t2(&self.next_prev_action, 2, device)
    }

    /// The executed plan `tau_t`, `[B, 8, 2]`.
    pub fn plan(&self, device: &Device) -> Tensor<3> {
        Tensor::from_data(
            TensorData::new(self.plan.clone(), [self.len(), HORIZON, 2]),
            device,
        )
    }

    /// The executed first action `a_t = tau_t[0]`, `[B, 1, 2]` (what a
    /// single-step critic sees).
    pub fn action(&self, device: &Device) -> Tensor<3> {
        let first: Vec<f32> = self
            .plan
            .chunks_exact(2 * HORIZON)
            .flat_map(|plan| [plan[0], plan[1]])
            .collect();
        Tensor::from_data(TensorData::new(first, [self.len(), 1, 2]), device)
    }

    /// `r_t`, `[B, 1]`.
    pub fn reward(&self, device: &Device) -> Tensor<2> {
        self.t2(&self.reward, 1, device)
    }

    /// `1 - terminated`, `[B, 1]` (truncated transitions bootstrap).
    pub fn not_terminated(&self, device: &Device) -> Tensor<2> {
        self.t2(&self.not_terminated, 1, device)
    }

    /// The robot-radius actor input, `[B, 1]` (m).
    pub fn robot_radius(&self, radius: f32, device: &Device) -> Tensor<2> {
        Tensor::<2>::ones([self.len(), 1], device).mul_scalar(radius)
    }

    /// The inputs of `J(s_t, .)`, padded to the batch's largest cloud and
    /// pedestrian count.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidObservation`] if the objective refuses them.
    pub fn objective_inputs(&self, device: &Device) -> Result<ObjectiveInputs, LearnError> {
        let samples: Vec<ObjectiveSample> = self
            .transitions
            .iter()
            .map(|t| t.objective.clone())
            .collect();
        ObjectiveInputs::from_samples(&samples, device)
            .map_err(|e| LearnError::InvalidObservation(format!("objective inputs: {e}")))
    }
}
