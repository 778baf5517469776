//! The typed configuration of `selfi pretrain` (SPEC S7.2, S13).
//!
//! Every hyperparameter is one field with its unit and default in the doc
//! comment; [`PretrainConfig::validate`] names the offending field. The
//! resolved config is printed at start, saved as `config.json` in the
//! checkpoint directory and recorded in every checkpoint header, and a
//! `--resume` refuses a checkpoint whose config differs (except `steps` and
//! `learning_rate_decay`, which only shape the steps still to come).

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use selfi_core::constants::{CONTROL_DT, FOOTPRINT_RADIUS};
use serde::{Deserialize, Serialize};

use crate::backend::DeviceKind;
use crate::objective::SacsonObjectiveConfig;
use crate::pednet::PedNetConfig;
use crate::presets::NetworkPreset;
use crate::pretrain::learning_rate_decay::LearningRateDecay;
use crate::pretrain::pretrain_error::PretrainError;

/// What `selfi pretrain` trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PretrainMethod {
    /// The pedestrian model PedNet (SPEC S6.3), from the dataset's tracks.
    Pednet,
    /// Encoder + sequence actor maximising `J_sacson` (needs a PedNet checkpoint).
    #[default]
    Sacson,
    /// Encoder + sequence actor maximising only `sum r^pose` (base of Residual RL).
    PoseOnly,
    /// Encoder + single-step actor + twin critics, TD3+BC on the online reward.
    Td3bc,
}

impl PretrainMethod {
    /// All methods.
    pub const ALL: [PretrainMethod; 4] = [
        PretrainMethod::Pednet,
        PretrainMethod::Sacson,
        PretrainMethod::PoseOnly,
        PretrainMethod::Td3bc,
    ];

    /// Name on the command line and in checkpoints.
    pub fn name(self) -> &'static str {
        match self {
            PretrainMethod::Pednet => "pednet",
            PretrainMethod::Sacson => "sacson",
            PretrainMethod::PoseOnly => "pose-only",
            PretrainMethod::Td3bc => "td3bc",
        }
    }
}

impl fmt::Display for PretrainMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PretrainMethod {
    type Err = PretrainError;

    /// Parses `pednet`, `sacson`, `pose-only` or `td3bc`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PretrainMethod::ALL
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| {
                PretrainError::config(
                    "method",
                    format!("unknown method `{s}` (expected pednet, sacson, pose-only or td3bc)"),
                )
            })
    }
}

/// Hindsight goals: the goal of step `t` is the frame of step `t + k` of the
/// same trajectory, `k` drawn uniformly from `min_steps..=max_steps`
/// (truncated where the trajectory ends earlier, never below `min_steps`)
/// among the offsets whose goal lies at least `min_goal_distance` away.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HindsightConfig {
    /// Smallest goal offset `k` (default: `6` steps = 2 s at 3 Hz).
    pub min_steps: u32,
    /// Largest goal offset `k` (default: `24` steps = 8 s at 3 Hz).
    pub max_steps: u32,
    /// Smallest distance between the anchor's and the goal's odometry
    /// positions (default: `0.3` m; `0` keeps every offset).
    ///
    /// Deployed, the goal is the next node of the topological map, 0.4–1.2 m
    /// ahead (nodes every 2 s of the 0.4 m/s mapping pass). In HuRoN-sim the
    /// robot stands still in 39 % of the rows (teleoperator turns and waits,
    /// stops); without this floor 29 % of the goals lie within 0.2 m, and the
    /// policy learns that a robot at rest should stay at rest.
    pub min_goal_distance: f32,
}

impl Default for HindsightConfig {
    fn default() -> Self {
        Self {
            min_steps: 6,
            max_steps: 24,
            min_goal_distance: 0.3,
        }
    }
}

impl HindsightConfig {
    /// The goal offsets in seconds, `(min, max)`.
    pub fn seconds(&self) -> (f32, f32) {
        (
            self.min_steps as f32 * CONTROL_DT,
            self.max_steps as f32 * CONTROL_DT,
        )
    }
}

/// TD3+BC hyperparameters (Fujimoto & Gu 2021; cleanrl's `td3_continuous_action`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Td3BcConfig {
    /// BC trade-off `alpha`: `lambda = alpha / mean|Q|` (default: `2.5`).
    pub alpha: f32,
    /// Discount `gamma` per control step (default: `0.99`).
    pub gamma: f32,
    /// Polyak rate `tau` of the target networks (default: `0.005`).
    pub tau: f32,
    /// Actor and target updates every this many critic updates (default: `2`).
    pub policy_delay: u32,
    /// Std of the target-policy smoothing noise, as a fraction of each action's half range (default: `0.2`).
    pub target_noise: f32,
    /// Clip of the smoothing noise, same unit (default: `0.5`).
    pub noise_clip: f32,
}

impl Default for Td3BcConfig {
    fn default() -> Self {
        Self {
            alpha: 2.5,
            gamma: 0.99,
            tau: 0.005,
            policy_delay: 2,
            target_noise: 0.2,
            noise_clip: 0.5,
        }
    }
}

/// PedNet training options (`--method pednet`); steps, batch, learning rate
/// and seed are the top-level fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PedNetOptions {
    /// The architecture (default: SACSoN's shape, 32-d code).
    pub net: PedNetConfig,
    /// Fraction of the episodes held out for ADE/FDE (default: `0.2`).
    pub validation_fraction: f32,
    /// Loss weight of near-robot samples (default: `2.0`).
    pub near_weight: f32,
    /// Fraction of training samples added again with a zeroed robot future,
    /// so that J's counterfactual "robot removed" input means "unknown robot"
    /// (default: `0.25`; see [`crate::pretrain::pednet_from_dataset::with_robot_future_dropout`]).
    pub robot_future_dropout: f32,
}

impl Default for PedNetOptions {
    fn default() -> Self {
        Self {
            net: PedNetConfig::default(),
            validation_fraction: 0.2,
            near_weight: 2.0,
            robot_future_dropout: 0.25,
        }
    }
}

/// The largest `batch_size` accepted (a batch of images is held in memory
/// at once; 65,536 cpu-preset samples are about 5 GiB).
pub const MAX_BATCH_SIZE: usize = 65_536;

/// Everything `selfi pretrain` needs besides the dataset and output paths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PretrainConfig {
    /// What to train (default: `sacson`).
    pub method: PretrainMethod,
    /// Network preset: image size and widths (default: `cpu`, `H = 64`).
    pub preset: NetworkPreset,
    /// Compute device (default: `cpu`).
    pub device: DeviceKind,
    /// Optimiser steps in total, including those of a resumed run (default: `6000`).
    pub steps: u64,
    /// Samples per step (default: `32`; PedNet: pedestrian samples per step).
    pub batch_size: usize,
    /// Adam learning rate of the actor/encoder (and PedNet) (default: `3e-4`).
    pub learning_rate: f64,
    /// Adam learning rate of the critics, TD3+BC only (default: `3e-4`).
    pub critic_learning_rate: f64,
    /// Optional cosine decay of both learning rates over the last steps
    /// (default: off, constant rates). A `--resume` may change it, e.g. to
    /// anneal a finished run: `start_step = <its step>` and a larger `steps`.
    pub learning_rate_decay: LearningRateDecay,
    /// Seed of the initial weights and of every batch (default: `0`).
    pub seed: u64,
    /// Write a checkpoint every this many steps (and at the end) (default: `500`).
    pub checkpoint_every: u64,
    /// Append the mean loss of this many steps to `loss.csv` (default: `10`).
    pub log_every: u64,
    /// Stop the run, with an error naming the step, after this many steps
    /// whose loss was NaN or infinite (each such step is skipped, not
    /// applied; default: `10`). Run control: a `--resume` may change it.
    pub max_nonfinite_steps: u64,
    /// Robot-radius input of the actor `r_r` (default: `0.5` m, [`FOOTPRINT_RADIUS`]).
    pub robot_radius: f32,
    /// Hindsight goals.
    pub hindsight: HindsightConfig,
    /// `J_sacson` (ignored by `pose-only`, which keeps only `r^pose`, and by `td3bc`).
    pub objective: SacsonObjectiveConfig,
    /// `sacson` only: the geometry, pedestrian and regularisation terms are
    /// scaled by `min(1, step / pose_warmup_steps)`, so the encoder first
    /// learns where the goal image is (the hard, image-dependent part of J)
    /// before the easy-to-satisfy penalties pull the plan towards slow and
    /// cautious (default: `2000`; `0` switches the ramp off).
    pub pose_warmup_steps: u64,
    /// Frozen PedNet checkpoint for `sacson` (required there when the
    /// pedestrian term is on; default: none).
    pub pednet_checkpoint: Option<PathBuf>,
    /// PedNet training options.
    pub pednet: PedNetOptions,
    /// TD3+BC options.
    pub td3bc: Td3BcConfig,
}

impl Default for PretrainConfig {
    fn default() -> Self {
        Self {
            method: PretrainMethod::Sacson,
            preset: NetworkPreset::Cpu,
            device: DeviceKind::Cpu,
            steps: 6000,
            batch_size: 32,
            learning_rate: 3e-4,
            critic_learning_rate: 3e-4,
            learning_rate_decay: LearningRateDecay::default(),
            seed: 0,
            checkpoint_every: 500,
            log_every: 10,
            max_nonfinite_steps: 10,
            robot_radius: FOOTPRINT_RADIUS,
            hindsight: HindsightConfig::default(),
            objective: SacsonObjectiveConfig::default(),
            pose_warmup_steps: 2000,
            pednet_checkpoint: None,
            pednet: PedNetOptions::default(),
            td3bc: Td3BcConfig::default(),
        }
    }
}

impl PretrainConfig {
    /// The defaults for `method` with network preset `preset`.
    pub fn new(method: PretrainMethod, preset: NetworkPreset) -> Self {
        Self {
            method,
            preset,
            ..Self::default()
        }
    }

    /// The objective actually optimised: [`SacsonObjectiveConfig::pose_only`]
    /// for `pose-only`, the configured one otherwise.
    pub fn effective_objective(&self) -> SacsonObjectiveConfig {
        match self.method {
            PretrainMethod::PoseOnly => SacsonObjectiveConfig {
                pose: self.objective.pose,
                unicycle: self.objective.unicycle,
                gamma: self.objective.gamma,
                pose_weight: self.objective.pose_weight,
                ..SacsonObjectiveConfig::pose_only()
            },
            _ => self.objective,
        }
    }

    /// Checks every value; the error names the offending field.
    ///
    /// # Errors
    ///
    /// [`PretrainError::InvalidConfig`], or the objective's own error.
    pub fn validate(&self) -> Result<(), PretrainError> {
        let positive = |field: &'static str, ok: bool, what: &str| {
            if ok {
                Ok(())
            } else {
                Err(PretrainError::config(field, what.to_string()))
            }
        };
        positive("steps", self.steps >= 1, "must be at least 1")?;
        positive(
            "batch_size",
            self.batch_size >= 2,
            "must be at least 2 (batch norm needs two samples)",
        )?;
        positive(
            "batch_size",
            self.batch_size <= MAX_BATCH_SIZE,
            &format!(
                "is {}, must be at most {MAX_BATCH_SIZE} (one batch is held in memory)",
                self.batch_size
            ),
        )?;
        positive(
            "learning_rate",
            self.learning_rate.is_finite() && self.learning_rate > 0.0,
            "must be a positive number",
        )?;
        positive(
            "critic_learning_rate",
            self.critic_learning_rate.is_finite() && self.critic_learning_rate > 0.0,
            "must be a positive number",
        )?;
        if let Some((field, what)) = self.learning_rate_decay.problem(self.steps) {
            return Err(PretrainError::config(field, what));
        }
        positive(
            "checkpoint_every",
            self.checkpoint_every >= 1,
            "must be at least 1",
        )?;
        positive("log_every", self.log_every >= 1, "must be at least 1")?;
        positive(
            "max_nonfinite_steps",
            self.max_nonfinite_steps >= 1,
            "must be at least 1",
        )?;
        positive(
            "robot_radius",
            self.robot_radius.is_finite() && self.robot_radius > 0.0,
            "must be a positive length in m",
        )?;
        positive(
            "hindsight.min_steps",
            self.hindsight.min_steps >= 1,
            "must be at least 1",
        )?;
        positive(
            "hindsight.max_steps",
            self.hindsight.max_steps >= self.hindsight.min_steps,
            "must be at least hindsight.min_steps",
        )?;
        positive(
            "hindsight.max_steps",
            self.hindsight.max_steps <= 64,
            "must be at most 64",
        )?;
        positive(
            "hindsight.min_goal_distance",
            self.hindsight.min_goal_distance.is_finite() && self.hindsight.min_goal_distance >= 0.0,
            "must be a finite length >= 0 (m)",
        )?;
        let t = &self.td3bc;
        positive(
            "td3bc.alpha",
            t.alpha.is_finite() && t.alpha > 0.0,
            "must be positive",
        )?;
        positive(
            "td3bc.gamma",
            t.gamma > 0.0 && t.gamma < 1.0,
            "must be in (0, 1)",
        )?;
        positive(
            "td3bc.tau",
            t.tau > 0.0 && t.tau <= 1.0,
            "must be in (0, 1]",
        )?;
        positive(
            "td3bc.policy_delay",
            t.policy_delay >= 1,
            "must be at least 1",
        )?;
        positive(
            "td3bc.target_noise",
            t.target_noise.is_finite() && t.target_noise >= 0.0,
            "must be >= 0",
        )?;
        positive(
            "td3bc.noise_clip",
            t.noise_clip.is_finite() && t.noise_clip >= 0.0,
            "must be >= 0",
        )?;
        let p = &self.pednet;
        positive(
            "pednet.validation_fraction",
            p.validation_fraction > 0.0 && p.validation_fraction < 1.0,
            "must be in (0, 1)",
        )?;
        positive(
            "pednet.near_weight",
            p.near_weight.is_finite() && p.near_weight > 0.0,
            "must be positive",
        )?;
        positive(
            "pednet.robot_future_dropout",
            (0.0..=1.0).contains(&p.robot_future_dropout),
            "must be in [0, 1]",
        )?;
        p.net.validate()?;
        self.effective_objective().validate()?;
        if self.method == PretrainMethod::Sacson
            && self.objective.pedestrian_weight > 0.0
            && self.pednet_checkpoint.is_none()
        {
            return Err(PretrainError::config(
                "pednet_checkpoint",
                "sacson with objective.pedestrian_weight > 0 needs a PedNet checkpoint (--pednet CKPT; train one with --method pednet)",
            ));
        }
        if !self.device.is_available() {
            return Err(PretrainError::config(
                "device",
                format!(
                    "`{}` is not compiled in (rebuild with --features {})",
                    self.device,
                    self.device.feature_name()
                ),
            ));
        }
        Ok(())
    }

    /// The factor on both learning rates at optimiser step `step` (0-based).
    pub fn learning_rate_scale(&self, step: u64) -> f64 {
        self.learning_rate_decay.scale(step, self.steps)
    }

    /// The config as JSON (for headers and `config.json`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_with_a_pednet_and_name_bad_fields() {
        let mut c = PretrainConfig {
            pednet_checkpoint: Some("p.safetensors".into()),
            ..PretrainConfig::default()
        };
        c.validate().unwrap();
        c.batch_size = 1;
        assert!(matches!(
            c.validate(),
            Err(PretrainError::InvalidConfig {
                field: "batch_size",
                ..
            })
        ));
        c.batch_size = 8;
        c.hindsight.max_steps = 2;
        assert!(matches!(
            c.validate(),
            Err(PretrainError::InvalidConfig {
                field: "hindsight.max_steps",
                ..
            })
        ));
        c.hindsight.max_steps = 24;
        c.pednet_checkpoint = None;
        assert!(matches!(
            c.validate(),
            Err(PretrainError::InvalidConfig {
                field: "pednet_checkpoint",
                ..
            })
        ));
        assert_eq!(HindsightConfig::default().seconds(), (2.0, 8.0));
    }

    #[test]
    fn the_shipped_anneal_config_parses_and_validates() {
        let text = include_str!("../../../../assets/demo/sacson-anneal.toml");
        let mut c: PretrainConfig = toml::from_str(text).unwrap();
        assert_eq!(c.learning_rate_decay.start_step, Some(12000));
        c.pednet_checkpoint = Some("p.safetensors".into());
        c.steps = 13500;
        c.validate().unwrap();
        assert_eq!(c.learning_rate_scale(11_999), 1.0);
        assert!((c.learning_rate_scale(13_499) - 0.05).abs() < 1e-12);
        // With the 6,000 steps of the default run the decay cannot start.
        c.steps = 6000;
        assert!(c.validate().unwrap_err().to_string().contains("start_step"));
    }

    #[test]
    fn methods_parse_and_pose_only_keeps_only_the_pose_term() {
        for m in PretrainMethod::ALL {
            assert_eq!(m.name().parse::<PretrainMethod>().unwrap(), m);
        }
        assert!("bc".parse::<PretrainMethod>().is_err());
        let c = PretrainConfig::new(PretrainMethod::PoseOnly, NetworkPreset::Tiny);
        c.validate().unwrap();
        let o = c.effective_objective();
        assert_eq!(
            (
                o.geometry_weight,
                o.pedestrian_weight,
                o.regularization_weight
            ),
            (0.0, 0.0, 0.0)
        );
        assert_eq!(o.pose_weight, 1.0);
        let json = serde_json::to_string(&c).unwrap();
        let back: PretrainConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, c);
        assert!(serde_json::from_str::<PretrainConfig>(r#"{"step": 3}"#).is_err());
    }
}
