//! `J_sacson(s, tau)`, the differentiable model-based objective (SPEC S6,
//! the paper's Eqn. for `J_sacson`):
//!
//! ```text
//! J(s, tau) = sum_{t=0}^{H-1} gamma^t ( w_pose r^pose_t + w_geom r^geom_t
//!                                     + w_ped  r^ped_t  + w_reg  r^reg_t )
//! ```
//!
//! with the virtual poses `p_1..p_H` from integrating `tau` with the unicycle
//! model. Every reward is a non-positive penalty, so the actor *maximises* J.
//! Everything is a tensor operation: gradients flow to `tau` and through the
//! actor to its parameters (and to the encoder offline).

use burn::tensor::{Tensor, TensorData};
use selfi_core::constants::HORIZON;

use crate::objective::geometry_reward::geometry_reward;
use crate::objective::objective_config::SacsonObjectiveConfig;
use crate::objective::objective_error::{ObjectiveError, check_shape};
use crate::objective::objective_inputs::ObjectiveInputs;
use crate::objective::pedestrian_reward::{counterfactual_prediction, pedestrian_reward};
use crate::objective::pose_reward::pose_reward;
use crate::objective::regularization::regularization_reward;
use crate::objective::unicycle::DifferentiableUnicycle;
use crate::pednet::PedNet;

/// The value of J and of each of its weighted, discounted terms.
///
/// # Shapes
///
/// Every term is `[B]`; `virtual_poses` is `[B, 8, 3]`.
#[derive(Debug, Clone)]
pub struct SacsonTerms {
    /// Virtual poses `p_1..p_8` `(x, y, theta)` in the robot frame.
    pub virtual_poses: Tensor<3>,
    /// `w_pose sum_t gamma^t r^pose_t`.
    pub pose: Tensor<1>,
    /// `w_geom sum_t gamma^t r^geom_t`.
    pub geometry: Tensor<1>,
    /// `w_ped sum_t gamma^t r^ped_t`.
    pub pedestrian: Tensor<1>,
    /// `w_reg sum_t gamma^t r^reg_t`.
    pub regularization: Tensor<1>,
    /// `J`: the sum of the four terms (to maximise).
    pub total: Tensor<1>,
}

/// The objective with a validated configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SacsonObjective {
    config: SacsonObjectiveConfig,
    unicycle: DifferentiableUnicycle,
}

impl SacsonObjective {
    /// Build the objective, validating the configuration.
    pub fn new(config: SacsonObjectiveConfig) -> Result<Self, ObjectiveError> {
        config.validate()?;
        Ok(Self {
            config,
            unicycle: DifferentiableUnicycle::new(config.unicycle)?,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SacsonObjectiveConfig {
        &self.config
    }

    /// The tensor unicycle used for the virtual poses.
    pub fn unicycle(&self) -> &DifferentiableUnicycle {
        &self.unicycle
    }

    /// Evaluate `J(s, tau)` and its terms.
    ///
    /// A term whose weight is `0` is not computed (its value is zeros), so
    /// the pose-only objective needs neither a cloud nor a pedestrian model.
    /// `pednet` should be frozen (e.g. `pednet.valid()`, or loaded without
    /// gradients): J's gradient still flows *through* it to `tau`.
    ///
    /// # Shapes
    ///
    /// - `tau`: `[B, 8, 2]` planned `(v, omega)` (m/s, rad/s).
    /// - `inputs`: see [`ObjectiveInputs`], batch `B`.
    /// - returns: [`SacsonTerms`], each `[B]`.
    ///
    /// # Errors
    ///
    /// [`ObjectiveError::Shape`] on inconsistent shapes;
    /// [`ObjectiveError::MissingPedestrianModel`] when the pedestrian term is
    /// on, `K >= 1` and `pednet` is `None`.
    pub fn evaluate(
        &self,
        tau: Tensor<3>,
        inputs: &ObjectiveInputs,
        pednet: Option<&PedNet>,
    ) -> Result<SacsonTerms, ObjectiveError> {
        let [batch, _, _] = tau.dims();
        check_shape("tau", &tau.dims(), &[Some(batch), Some(HORIZON), Some(2)])?;
        inputs.check(batch)?;
        let cfg = &self.config;
        let device = tau.device();
        let poses = self.unicycle.integrate(tau.clone())?;
        let discount =
            Tensor::<1>::from_data(TensorData::new(cfg.discounts(HORIZON), [HORIZON]), &device)
                .reshape([1, HORIZON]);
        let discounted = |per_step: Tensor<2>, weight: f32| -> Tensor<1> {
            (per_step * discount.clone())
                .sum_dim(1)
                .reshape([batch])
                .mul_scalar(weight)
        };
        let zeros = || Tensor::<1>::zeros([batch], &device);

        let pose = if cfg.pose_weight > 0.0 {
            let r = pose_reward(poses.clone(), inputs.goal_pose.clone(), &cfg.pose);
            discounted(r, cfg.pose_weight)
        } else {
            zeros()
        };
        let geometry = if cfg.geometry_weight > 0.0 && inputs.point_slots() > 0 {
            let r = geometry_reward(
                poses.clone().narrow(2, 0, 2),
                inputs.point_cloud.clone(),
                inputs.point_mask.clone(),
                &cfg.geometry,
            );
            discounted(r, cfg.geometry_weight)
        } else {
            zeros()
        };
        let peds = inputs.pedestrian_slots();
        let pedestrian = if cfg.pedestrian_weight > 0.0 && peds > 0 {
            let pednet = pednet.ok_or(ObjectiveError::MissingPedestrianModel {
                weight: cfg.pedestrian_weight,
                pedestrians: peds,
            })?;
            let prediction = counterfactual_prediction(
                pednet,
                poses.clone(),
                inputs.ped_past.clone(),
                inputs.robot_past.clone(),
            );
            let r = pedestrian_reward(
                poses.clone(),
                &prediction,
                inputs.ped_mask.clone(),
                &cfg.pedestrian,
            );
            discounted(r, cfg.pedestrian_weight)
        } else {
            zeros()
        };
        let regularization = if cfg.regularization_weight > 0.0 {
            let r = regularization_reward(tau, inputs.prev_action.clone(), &cfg.regularization);
            discounted(r, cfg.regularization_weight)
        } else {
            zeros()
        };
        let total = pose.clone() + geometry.clone() + pedestrian.clone() + regularization.clone();
        Ok(SacsonTerms {
            virtual_poses: poses,
            pose,
            geometry,
            pedestrian,
            regularization,
            total,
        })
    }
}
