//! The actor objective of the sequence methods online: SELFI's hybrid
//! `Q(s, tau) = J(s, tau) + w Qbar(s, tau)` (the paper's Eqn. for
//! `Q(s, tau) = J(s, tau) + Qbar(s, a)`) and, with no critic, SACSoN
//! fine-tuning's `J_sacson(s, tau)`. One function, so the two methods share
//! the same `J`.
//!
//! ```text
//! tau  = pi_theta(g_phi(s), a_{t-1}, r_r)                [B, 8, 2]
//! J    = J_sacson(s, tau)           (PedNet frozen)      [B]
//! Qbar = Qbar_1(g_phi(s), tau)      (optional)           [B]
//! loss = -mean_B (J + w Qbar)
//! ```
//!
//! Features are plain inputs (the encoder is frozen online), so gradients
//! reach only the actor (and, discarded, the critic's parameters).

use burn::tensor::{Device, Tensor};

use crate::actor::Actor;
use crate::critic::Critic;
use crate::learn_error::LearnError;
use crate::objective::{SacsonObjective, SacsonTerms};
use crate::online::online_batch::OnlineBatch;
use crate::pednet::PedNet;

/// The learned part of the hybrid objective: `w Qbar_1(s, tau)`.
#[derive(Debug, Clone, Copy)]
pub struct CriticTerm<'a> {
    /// `Qbar_1` (train mode, on the actor's device).
    pub critic: &'a Critic,
    /// Its weight `w` (from the schedule).
    pub weight: f32,
}

/// What [`actor_objective`] computed.
///
/// # Shapes
///
/// `loss` is `[1]`; `j.*` and `q` are `[B]`.
#[derive(Debug, Clone)]
pub struct ActorObjective {
    /// `-mean_B (J + w Qbar)`: minimise it.
    pub loss: Tensor<1>,
    /// `J_sacson(s, pi(s))` and its terms.
    pub j: SacsonTerms,
    /// `Qbar_1(s, pi(s))` when a critic term was given.
    pub q: Option<Tensor<1>>,
}

/// Evaluates the actor objective on `batch` (see the module docs), with all
/// tensors on `device` (the actor's).
///
/// # Errors
///
/// [`LearnError::InvalidObservation`] if J refuses the batch (shapes, a
/// missing PedNet when the pedestrian term is on and pedestrians are tracked).
pub fn actor_objective(
    actor: &Actor,
    critic: Option<CriticTerm<'_>>,
    objective: &SacsonObjective,
    pednet: Option<&PedNet>,
    batch: &OnlineBatch<'_>,
    robot_radius: f32,
    device: &Device,
) -> Result<ActorObjective, LearnError> {
    let b = batch.len();
    let features = batch.features(device);
    let tau = actor.forward(
        features.clone(),
        batch.prev_action(device),
        batch.robot_radius(robot_radius, device),
    );
    let inputs = batch.objective_inputs(device)?;
    let j = objective
        .evaluate(tau.clone(), &inputs, pednet)
        .map_err(|e| LearnError::InvalidObservation(format!("J_sacson: {e}")))?;
    let (value, q) = match critic {
        Some(term) => {
            let q = term.critic.forward(features, tau).reshape([b]);
            (j.total.clone() + q.clone().mul_scalar(term.weight), Some(q))
        }
        None => (j.total.clone(), None),
    };
    Ok(ActorObjective {
        loss: value.mean().neg(),
        j,
        q,
    })
}
