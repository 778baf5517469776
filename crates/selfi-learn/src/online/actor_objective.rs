//! The actor objective of the sequence methods online: SELFI's hybrid
//! `Q(s, tau) = J(s, tau) + w Qbar(s, tau)` (the paper's Eqn. for
//! `Q(s, tau) = J(s, tau) + Qbar(s, a)`) and, with no critic, SACSoN
//! fine-tuning's `J_sacson(s, tau)`. One function, so the two methods share
//! the same `J`.
//!
//! ```text
//! tau  = pi_theta(g_phi(s), a_{t-1}, r_r)                [B, 8, 2]
//! J    = J_sacson(s, tau)           (PedNet frozen)      [B]
//! Qbar = Qbar_1(g_phi(s), a_{t-1}, tau)  (optional; running BN statistics)  [B]
//! loss = -mean_B (J + w Qbar)
//! ```
//!
//! Features are plain inputs (the encoder is frozen online), so gradients
//! reach only the actor (and, discarded, the critic's parameters).
//!
//! [`online_actor`] checks and builds what both methods need for it alike:
//! the sequence actor they start from, its Adam state, `J` and its PedNet;
//! `policy_checkpoint_actor` reads that actor from a policy checkpoint, and
//! `step_actor` is the Adam step both take on the loss.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor};

use crate::actor::{Actor, ActorOutput};
use crate::checkpoint::Checkpoint;
use crate::critic::Critic;
use crate::learn_error::LearnError;
use crate::objective::{SacsonObjective, SacsonObjectiveConfig, SacsonTerms};
use crate::online::online_batch::OnlineBatch;
use crate::pednet::PedNet;
use crate::policy::{Policy, PolicyConfig};
use crate::pretrain::polyak::polyak_update;

/// What [`online_actor`] built: the trained actor's starting point and
/// the objective it maximises.
pub(crate) struct OnlineActor {
    /// The copy of the starting actor on `device` (train mode).
    pub(crate) actor: Actor,
    /// A fresh Adam state for `actor`.
    pub(crate) optimizer: ModuleOptimizer,
    /// `J_sacson`.
    pub(crate) objective: SacsonObjective,
    /// J's frozen pedestrian model (eval mode).
    pub(crate) pednet: Option<PedNet>,
    /// The autodiff version of the device given.
    pub(crate) device: Device,
}

/// Checks and builds, the same for SELFI and SACSoN fine-tuning, what their
/// actor step needs: `policy_config` must be valid with a sequence actor,
/// and a pedestrian term in `objective` needs a `pednet`; then `J_sacson`
/// from `objective`, `actor` copied onto the autodiff version of `device`
/// and a fresh Adam state. `method` names the method in errors (`SELFI`),
/// `section` its config section (`selfi`).
///
/// # Errors
///
/// [`LearnError::InvalidConfig`] for an invalid policy config, a
/// single-step actor, a pedestrian term without a PedNet, or an invalid
/// objective (named `<section>.objective...`).
pub(crate) fn online_actor(
    method: &str,
    section: &str,
    policy_config: &PolicyConfig,
    actor: &Actor,
    objective: SacsonObjectiveConfig,
    pednet: Option<PedNet>,
    device: &Device,
) -> Result<OnlineActor, LearnError> {
    policy_config.validate()?;
    if policy_config.actor.output != ActorOutput::Sequence {
        return Err(LearnError::InvalidConfig(format!(
            "{method} needs a sequence actor (8 x (v, omega)); the policy has a single-step actor"
        )));
    }
    if objective.pedestrian_weight > 0.0 && pednet.is_none() {
        return Err(LearnError::InvalidConfig(format!(
            "{section}.objective.pedestrian_weight is {} but no PedNet was given (load one, or set the weight to 0)",
            objective.pedestrian_weight
        )));
    }
    let objective = SacsonObjective::new(objective)
        .map_err(|e| LearnError::InvalidConfig(format!("{section}.objective: {e}")))?;
    let device = device.clone().autodiff();
    Ok(OnlineActor {
        actor: polyak_update(policy_config.actor.init(&device), actor, 1.0),
        optimizer: AdamConfig::new().init(),
        objective,
        pednet: pednet.map(|p| p.valid()),
        device,
    })
}

/// The architecture and the actor of a policy checkpoint (SACSoN's), loaded
/// on the plain version of `device`: what both methods'
/// `from_policy_checkpoint` start from (its encoder is the robot's frozen
/// feature extractor, not needed here).
///
/// # Errors
///
/// As [`Policy::from_checkpoint`].
pub(crate) fn policy_checkpoint_actor(
    checkpoint: &Checkpoint,
    device: &Device,
) -> Result<(PolicyConfig, Actor), LearnError> {
    let plain = device.clone().without_autodiff();
    let (policy, policy_config) = Policy::from_checkpoint(checkpoint, &plain)?;
    Ok((policy_config, policy.actor))
}

/// One Adam step of `actor` with `optimizer` at `learning_rate` on `loss`
/// (an [`ActorObjective::loss`]): the actor step of both methods.
pub(crate) fn step_actor(
    actor: Actor,
    optimizer: &mut ModuleOptimizer,
    learning_rate: f64,
    loss: Tensor<1>,
) -> Actor {
    let grads = GradientsParams::from_grads(loss.backward(), &actor);
    optimizer.step(learning_rate, actor, grads)
}

/// The learned part of the hybrid objective: `w Qbar_1(s, a_{t-1}, tau)`.
#[derive(Debug, Clone, Copy)]
pub struct CriticTerm<'a> {
    /// `Qbar_1` (on the actor's device).
    pub critic: &'a Critic,
    /// Its weight `w` (from the schedule).
    pub weight: f32,
    /// Evaluate `Qbar_1` with its batch norms on the batch's own statistics
    /// (`true`: the ablation of the old behaviour, under which a shift of
    /// every action of the batch has zero gradient) instead of the running
    /// statistics ([`Critic::forward_running_stats`], the default).
    pub batch_statistics: bool,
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
            let prev = batch.prev_action(device);
            let q = if term.batch_statistics {
                term.critic.forward(features, prev, tau)
            } else {
                term.critic.forward_running_stats(features, prev, tau)
            };
            let q = q.reshape([b]);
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
