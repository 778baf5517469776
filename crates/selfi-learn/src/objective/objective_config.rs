//! Configuration of `J_sacson` (SPEC S6): the four term weights, the
//! discount and the parameters of each term.

use selfi_nav::UnicycleConfig;
use serde::{Deserialize, Serialize};

use crate::objective::geometry_reward::GeometryRewardConfig;
use crate::objective::objective_error::{ObjectiveError, check_config};
use crate::objective::pedestrian_reward::PedestrianRewardConfig;
use crate::objective::pose_reward::PoseRewardConfig;
use crate::objective::regularization::RegularizationConfig;
use crate::objective::unicycle::validate_unicycle;

/// `J(s, tau) = sum_{t=0}^{H-1} gamma^t (w_pose r^pose_t + w_geom r^geom_t
/// + w_ped r^ped_t + w_reg r^reg_t)`.
///
/// The defaults balance the terms for the robot's speeds (0.5 m/s, 1 rad/s):
/// one step 0.25 m inside an obstacle (`10 * 0.25^2 = 0.6`) costs more than
/// arriving 0.5 m short of the goal (`0.5`), and a full-speed jump of `v`
/// (`0.25`) less. The pedestrian term sums over up to 8 tracked pedestrians
/// and 8 steps; at weight 1 it was 2x the pose term on the default dataset
/// and pre-training stopped improving goal reaching (measured, see
/// docs/design-choices.md), so its weight is `0.25`: a step 0.25 m inside a
/// pedestrian's intimate distance costs `0.25 * 10 * 0.25^2 = 0.16`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacsonObjectiveConfig {
    /// Discount `gamma` inside J (default: `1.0`: the paper's Eqn. for
    /// `J_sacson` sums the terms without discount; its generic model-based
    /// objective writes `gamma^t`, which this allows).
    pub gamma: f32,
    /// Weight of `r^pose` (default: `1.0`).
    pub pose_weight: f32,
    /// Weight of `r^geom` (default: `10.0`).
    pub geometry_weight: f32,
    /// Weight of `r^ped` (default: `0.25`; its two parts are weighted in
    /// [`PedestrianRewardConfig`]).
    pub pedestrian_weight: f32,
    /// Weight of `r^reg` (default: `1.0`; its parts are weighted in
    /// [`RegularizationConfig`]).
    pub regularization_weight: f32,
    /// Integration of `tau` into virtual poses (default: `dt = 1/3` s, `3`
    /// sub-steps, as [`selfi_nav::UnicycleModel`]).
    pub unicycle: UnicycleConfig,
    /// Parameters of `r^pose`.
    pub pose: PoseRewardConfig,
    /// Parameters of `r^geom`.
    pub geometry: GeometryRewardConfig,
    /// Parameters of `r^ped`.
    pub pedestrian: PedestrianRewardConfig,
    /// Parameters of `r^reg`.
    pub regularization: RegularizationConfig,
}

impl Default for SacsonObjectiveConfig {
    fn default() -> Self {
        Self {
            gamma: 1.0,
            pose_weight: 1.0,
            geometry_weight: 10.0,
            pedestrian_weight: 0.25,
            regularization_weight: 1.0,
            unicycle: UnicycleConfig::default(),
            pose: PoseRewardConfig::default(),
            geometry: GeometryRewardConfig::default(),
            pedestrian: PedestrianRewardConfig::default(),
            regularization: RegularizationConfig::default(),
        }
    }
}

impl SacsonObjectiveConfig {
    /// Only `r^pose` (the "pose-only" policy of S7.2, base of Residual RL).
    pub fn pose_only() -> Self {
        Self {
            geometry_weight: 0.0,
            pedestrian_weight: 0.0,
            regularization_weight: 0.0,
            ..Self::default()
        }
    }

    /// Check every value; the error names the offending field.
    pub fn validate(&self) -> Result<(), ObjectiveError> {
        check_config(
            self.gamma.is_finite() && self.gamma > 0.0 && self.gamma <= 1.0,
            "SacsonObjectiveConfig.gamma",
            self.gamma,
            "must be in (0, 1]",
        )?;
        for (field, value) in [
            ("SacsonObjectiveConfig.pose_weight", self.pose_weight),
            (
                "SacsonObjectiveConfig.geometry_weight",
                self.geometry_weight,
            ),
            (
                "SacsonObjectiveConfig.pedestrian_weight",
                self.pedestrian_weight,
            ),
            (
                "SacsonObjectiveConfig.regularization_weight",
                self.regularization_weight,
            ),
        ] {
            check_config(
                value.is_finite() && value >= 0.0,
                field,
                value,
                "must be finite and >= 0",
            )?;
        }
        validate_unicycle(
            &self.unicycle,
            "SacsonObjectiveConfig.unicycle.dt",
            "SacsonObjectiveConfig.unicycle.substeps",
        )?;
        self.pose.validate()?;
        self.geometry.validate()?;
        self.pedestrian.validate()?;
        self.regularization.validate()
    }

    /// Discount factors `gamma^t`, `t = 0..steps`.
    pub fn discounts(&self, steps: usize) -> Vec<f32> {
        (0..steps).map(|t| self.gamma.powi(t as i32)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_json() {
        let cfg = SacsonObjectiveConfig::default();
        cfg.validate().unwrap();
        let json = serde_json::to_string(&cfg).unwrap();
        let back: SacsonObjectiveConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, cfg);
        // Missing fields take their defaults.
        let partial: SacsonObjectiveConfig =
            serde_json::from_str(r#"{"gamma": 0.97, "pose": {"final_weight": 2.0}}"#).unwrap();
        assert_eq!(partial.gamma, 0.97);
        assert_eq!(partial.pose.final_weight, 2.0);
        assert_eq!(partial.pose.intermediate_weight, 0.1);
        assert!(serde_json::from_str::<SacsonObjectiveConfig>(r#"{"gama": 1.0}"#).is_err());
    }

    #[test]
    fn validate_names_nested_fields() {
        let mut cfg = SacsonObjectiveConfig {
            gamma: 0.0,
            ..SacsonObjectiveConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(ObjectiveError::InvalidConfig {
                field: "SacsonObjectiveConfig.gamma",
                ..
            })
        ));
        cfg.gamma = 1.0;
        cfg.unicycle.substeps = 0;
        assert!(matches!(
            cfg.validate(),
            Err(ObjectiveError::InvalidConfig {
                field: "SacsonObjectiveConfig.unicycle.substeps",
                ..
            })
        ));
        cfg.unicycle.substeps = 3;
        cfg.geometry.robot_radius = -1.0;
        assert!(matches!(
            cfg.validate(),
            Err(ObjectiveError::InvalidConfig {
                field: "GeometryRewardConfig.robot_radius",
                ..
            })
        ));
    }

    #[test]
    fn discounts_are_powers_of_gamma() {
        let cfg = SacsonObjectiveConfig {
            gamma: 0.5,
            ..SacsonObjectiveConfig::default()
        };
        assert_eq!(cfg.discounts(4), vec![1.0, 0.5, 0.25, 0.125]);
        assert_eq!(SacsonObjectiveConfig::default().discounts(3), vec![1.0; 3]);
    }
}
