//! SACSoN with fine-tuning (SPEC S9.6): the SACSoN actor keeps maximising
//! `J_sacson` online, on the batches the learner draws, with no online
//! reward and no critic. As SELFI, the encoder stays frozen (features are
//! cached with the transitions), so only the actor moves.
//!
//! One update (the paper's Eqn. for `J_sacson`):
//!
//! ```text
//! tau  = pi_theta(g_phi(s), a_{t-1}, r_r)          [B, 8, 2]
//! loss = -mean_B J_sacson(s, tau)                  -> Adam on pi
//! ```

use std::fmt;

use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::tensor::{Device, Tensor};
use selfi_core::constants::FOOTPRINT_RADIUS;
use serde::{Deserialize, Serialize};

use crate::actor::Actor;
use crate::checkpoint::{Checkpoint, CheckpointWriter};
use crate::learn_error::LearnError;
use crate::objective::{SacsonObjective, SacsonObjectiveConfig};
use crate::online::actor_objective::{
    OnlineActor, actor_objective, online_actor, policy_checkpoint_actor, step_actor,
};
use crate::online::method::{ActorWeights, Method, UpdateStats};
use crate::online::method_checkpoint::{
    add_counter, add_optimizer_state, load_counter, load_optimizer_state,
};
use crate::online::online_batch::OnlineBatch;
use crate::online::transition::Transition;
use crate::pednet::PedNet;
use crate::policy::PolicyConfig;
use crate::pretrain::sacson_trainer::SACSON_COLUMNS;

/// Prefix of the method's tensors in a checkpoint.
const PREFIX: &str = "sacson-ft";

/// Hyperparameters of [`SacsonFinetune`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacsonFinetuneConfig {
    /// Adam learning rate of the actor (default: `1e-4`, as SELFI's actor).
    pub learning_rate: f64,
    /// Robot-radius input of the actor, `r_r` (default: `0.5` m).
    pub robot_radius: f32,
    /// One actor step every this many updates (default: `1`, the paper's
    /// reading; the `sacson-ft-matched` method sets SELFI's `policy_delay`,
    /// 2). The other updates only count.
    pub actor_step_every: u32,
    /// The objective (default: [`SacsonObjectiveConfig::default`]; use the one
    /// the SACSoN policy was trained with).
    pub objective: SacsonObjectiveConfig,
}

impl Default for SacsonFinetuneConfig {
    fn default() -> Self {
        Self {
            learning_rate: 1e-4,
            robot_radius: FOOTPRINT_RADIUS,
            actor_step_every: 1,
            objective: SacsonObjectiveConfig::default(),
        }
    }
}

impl SacsonFinetuneConfig {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] naming the field (`sacson_ft.<field>`).
    pub fn validate(&self) -> Result<(), LearnError> {
        let lr = self.learning_rate;
        if !(lr.is_finite() && lr > 0.0) {
            return Err(LearnError::InvalidConfig(format!(
                "sacson_ft.learning_rate is {lr}: must be finite and > 0"
            )));
        }
        if self.actor_step_every == 0 {
            return Err(LearnError::InvalidConfig(
                "sacson_ft.actor_step_every is 0: must be at least 1".into(),
            ));
        }
        let r = self.robot_radius;
        if !(r.is_finite() && r > 0.0) {
            return Err(LearnError::InvalidConfig(format!(
                "sacson_ft.robot_radius is {r}: must be finite and > 0 (m)"
            )));
        }
        self.objective
            .validate()
            .map_err(|e| LearnError::InvalidConfig(format!("sacson_ft.objective: {e}")))
    }
}

/// The SACSoN actor, its Adam state and the objective.
pub struct SacsonFinetune {
    config: SacsonFinetuneConfig,
    policy_config: PolicyConfig,
    actor: Actor,
    optimizer: ModuleOptimizer,
    objective: SacsonObjective,
    pednet: Option<PedNet>,
    device: Device,
    updates: u64,
}

impl fmt::Debug for SacsonFinetune {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SacsonFinetune")
            .field("config", &self.config)
            .field("policy_config", &self.policy_config)
            .field("pednet", &self.pednet.is_some())
            .field("updates", &self.updates)
            .finish_non_exhaustive()
    }
}

impl SacsonFinetune {
    /// The method's name in configs, checkpoints and tables.
    pub const NAME: &'static str = "sacson-ft";

    /// Fine-tuning of the sequence actor `actor` (copied onto the autodiff
    /// version of `device`); `pednet` is J's frozen pedestrian model.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] for an invalid config, a single-step
    /// actor, or a pedestrian term without a PedNet.
    pub fn new(
        config: SacsonFinetuneConfig,
        policy_config: &PolicyConfig,
        actor: &Actor,
        pednet: Option<PedNet>,
        device: &Device,
    ) -> Result<Self, LearnError> {
        config.validate()?;
        let OnlineActor {
            actor,
            optimizer,
            objective,
            pednet,
            device,
        } = online_actor(
            "SACSoN fine-tuning",
            "sacson_ft",
            policy_config,
            actor,
            config.objective,
            pednet,
            device,
        )?;
        Ok(Self {
            config,
            policy_config: policy_config.clone(),
            actor,
            optimizer,
            objective,
            pednet,
            device,
            updates: 0,
        })
    }

    /// Fine-tuning of the actor of a policy checkpoint (SACSoN's).
    ///
    /// # Errors
    ///
    /// As [`crate::policy::Policy::from_checkpoint`] and [`SacsonFinetune::new`].
    pub fn from_policy_checkpoint(
        config: SacsonFinetuneConfig,
        checkpoint: &Checkpoint,
        pednet: Option<PedNet>,
        device: &Device,
    ) -> Result<Self, LearnError> {
        let (policy_config, actor) = policy_checkpoint_actor(checkpoint, device)?;
        Self::new(config, &policy_config, &actor, pednet, device)
    }

    /// The configuration.
    pub fn config(&self) -> &SacsonFinetuneConfig {
        &self.config
    }

    /// The actor being trained (autodiff device, train mode).
    pub fn actor(&self) -> &Actor {
        &self.actor
    }
}

impl Method for SacsonFinetune {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn updates(&self) -> u64 {
        self.updates
    }

    /// Returns the [`SACSON_COLUMNS`]: `loss = -mean J` and the mean of each
    /// weighted term of J, before the step (`NaN` on an update without an
    /// actor step, see [`SacsonFinetuneConfig::actor_step_every`]).
    fn update(&mut self, batch: &[&Transition]) -> Result<UpdateStats, LearnError> {
        let batch = OnlineBatch::new(batch, self.policy_config.actor.feature_dim)?;
        if !(self.updates + 1).is_multiple_of(u64::from(self.config.actor_step_every)) {
            self.updates += 1;
            return Ok(UpdateStats {
                values: SACSON_COLUMNS.into_iter().map(|c| (c, f32::NAN)).collect(),
                skipped: None,
            });
        }
        // Maximise J_sacson(s, pi(s)) (the paper's Eqn. for J_sacson).
        let objective = actor_objective(
            &self.actor,
            None,
            &self.objective,
            self.pednet.as_ref(),
            &batch,
            self.config.robot_radius,
            &self.device,
        )?;
        let mean = |t: Tensor<1>| t.mean().into_scalar::<f32>();
        let j = &objective.j;
        let values = [
            objective.loss.clone().into_scalar::<f32>(),
            mean(j.pose.clone()),
            mean(j.geometry.clone()),
            mean(j.pedestrian.clone()),
            mean(j.regularization.clone()),
        ];
        // A non-finite loss is never stepped on (the learner counts these).
        let skipped = (!values[0].is_finite()).then(|| format!("actor loss is {}", values[0]));
        if skipped.is_none() {
            self.actor = step_actor(
                self.actor.clone(),
                &mut self.optimizer,
                self.config.learning_rate,
                objective.loss,
            );
        }
        self.updates += 1;
        Ok(UpdateStats {
            values: SACSON_COLUMNS.into_iter().zip(values).collect(),
            skipped,
        })
    }

    fn export_actor(&self) -> Result<ActorWeights, LearnError> {
        ActorWeights::from_actor(&self.actor, &self.policy_config, Self::NAME, self.updates)
    }

    fn save(&self, writer: &mut CheckpointWriter) -> Result<(), LearnError> {
        writer.add_module(&format!("{PREFIX}.actor"), &self.actor);
        add_optimizer_state(writer, &format!("{PREFIX}.actor"), &self.optimizer)?;
        add_counter(writer, &format!("{PREFIX}.updates"), self.updates);
        Ok(())
    }

    fn load(&mut self, checkpoint: &Checkpoint) -> Result<(), LearnError> {
        let actor = checkpoint.load_module(
            &format!("{PREFIX}.actor"),
            self.policy_config.actor.init(&self.device),
        )?;
        let optimizer = load_optimizer_state(
            checkpoint,
            &format!("{PREFIX}.actor"),
            AdamConfig::new().init(),
        )?;
        let updates = load_counter(checkpoint, &format!("{PREFIX}.updates"))?;
        self.actor = actor;
        self.optimizer = optimizer;
        self.updates = updates;
        Ok(())
    }
}
