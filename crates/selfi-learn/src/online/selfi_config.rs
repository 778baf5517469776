//! The typed configuration of the SELFI update (SPEC S8) and the schedule of
//! the critic weight `w` in the actor objective `J + w Qbar`.
//!
//! Every hyperparameter is one field with its unit and default;
//! [`SelfiConfig::validate`] names the offending field. Values the paper
//! gives are cited; the rest follow the authors' TD3 ("All other parameters
//! follow the authors' implementation of TD3 and SACSoN", Sec. "Online
//! Learning with SELFI").

use selfi_core::constants::FOOTPRINT_RADIUS;
use serde::{Deserialize, Serialize};

use crate::learn_error::LearnError;
use crate::objective::SacsonObjectiveConfig;

/// How the critic weight `w` of the actor objective `J + w Qbar` evolves with
/// the number of updates done.
///
/// The paper's appendix ("Weighting objectives on online training"): "we
/// first perform online learning with small weights for the learned
/// objective `Qbar(s, a)` and gradually increase the weights. The small
/// weighting for the learned objective makes online learning more stable".
/// It gives no numbers; [`WSchedule::default`] is our choice.
///
/// Serialised externally tagged: `{"constant": 1.0}` or
/// `{"ramp": {"start": 0.1, "end": 1.0, "updates": 3000}}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum WSchedule {
    /// The same `w` for every update.
    Constant(f32),
    /// `w` goes linearly from `start` (update 0) to `end` (update `updates`)
    /// and stays at `end` afterwards.
    Ramp {
        /// `w` of the first update.
        start: f32,
        /// `w` from update `updates` on.
        end: f32,
        /// Length of the ramp (updates, `>= 1`).
        updates: u64,
    },
}

impl Default for WSchedule {
    /// `Ramp { start: 0.1, end: 1.0, updates: 3000 }`: small at first (the
    /// appendix), full weight after half of the paper's ~6000 updates ("the
    /// maximum number of training steps is about 6000").
    fn default() -> Self {
        WSchedule::Ramp {
            start: 0.1,
            end: 1.0,
            updates: 3000,
        }
    }
}

impl WSchedule {
    /// `w` for the update that follows `updates` completed updates.
    pub fn weight(&self, updates: u64) -> f32 {
        match *self {
            WSchedule::Constant(w) => w,
            WSchedule::Ramp {
                start,
                end,
                updates: length,
            } => {
                let f = (updates as f64 / length.max(1) as f64).min(1.0) as f32;
                start + (end - start) * f
            }
        }
    }

    /// Checks that every weight is finite and `>= 0` and a ramp has a length.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] naming `field` and the bad part.
    pub fn validate(&self, field: &str) -> Result<(), LearnError> {
        let weight_ok = |w: f32| w.is_finite() && w >= 0.0;
        let bad = |m: String| Err(LearnError::InvalidConfig(m));
        match *self {
            WSchedule::Constant(w) if !weight_ok(w) => {
                bad(format!("{field}.constant is {w}: must be finite and >= 0"))
            }
            WSchedule::Ramp { start, .. } if !weight_ok(start) => bad(format!(
                "{field}.ramp.start is {start}: must be finite and >= 0"
            )),
            WSchedule::Ramp { end, .. } if !weight_ok(end) => bad(format!(
                "{field}.ramp.end is {end}: must be finite and >= 0"
            )),
            WSchedule::Ramp { updates: 0, .. } => {
                bad(format!("{field}.ramp.updates is 0: must be at least 1"))
            }
            _ => Ok(()),
        }
    }
}

/// Hyperparameters of [`crate::online::Selfi`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SelfiConfig {
    /// TD discount `gamma` per control step (default: `0.97`, the paper:
    /// "We set the discount factor gamma = 0.97").
    pub gamma: f32,
    /// Polyak rate of the soft target updates, `target <- (1 - rate) target +
    /// rate online` (default: `0.005`, TD3's).
    pub target_update_rate: f32,
    /// Adam learning rate of the actor (default: `1e-4`, the paper: "The
    /// learning rate of Adam optimizer is set as 0.0001").
    pub actor_learning_rate: f64,
    /// Adam learning rate of the twin critics (default: `1e-4`, as the actor).
    pub critic_learning_rate: f64,
    /// One actor (and target) update every this many critic updates
    /// (default: `2`, the paper: "We update the actor once for every two
    /// updates to the critic").
    pub policy_delay: u32,
    /// Std of the target-policy smoothing noise, as a fraction of each action
    /// component's half range (default: `0.2`, TD3's; 0.05 m/s and 0.2 rad/s
    /// with the default bounds).
    pub target_noise: f32,
    /// Clip of the smoothing noise, same unit (default: `0.5`, TD3's).
    pub noise_clip: f32,
    /// Weight `w` of `Qbar` in the actor objective `J + w Qbar` (default:
    /// [`WSchedule::default`], a ramp from 0.1 to 1 over 3000 updates).
    pub q_weight: WSchedule,
    /// Online transitions per batch the learner should draw (default: `38`,
    /// the paper: batch 76, "Half of the data is from online data").
    pub online_batch: usize,
    /// Offline transitions per batch (default: `38`).
    pub offline_batch: usize,
    /// Robot-radius input of the actor, `r_r` (default: `0.5` m).
    pub robot_radius: f32,
    /// Factor on the freshly drawn weights and bias of each critic's output
    /// layer (default: `1.0`, burn's own initialisation). The paper: "the
    /// initial estimate of Q(s, tau) already provides reasonable values with
    /// a suitably initialized Qbar(s, a) (e.g., with small initial weights)";
    /// `0.01` (DDPG's `U(-3e-3, 3e-3)`, `|Qbar| ~ 1e-2` at start) was the
    /// default until a sweep on held-out procedural buildings gave fewer
    /// interventions with `1.0` on all four seeds (`docs/design-choices.md`).
    pub critic_output_init_scale: f32,
    /// Feed the previous executed action `a_{t-1}` to the critics (default:
    /// `true`, the paper: "to allow the critic to handle any actuator
    /// delays"; `false` is the ablation).
    pub critic_previous_action: bool,
    /// Evaluate `Qbar_1` in the actor step with batch norm on the batch's
    /// own statistics (default: `false`: on the running statistics, so that
    /// a shift of every action of the batch reaches `Qbar`; `true` is the
    /// ablation of the earlier behaviour).
    pub actor_step_batch_statistics: bool,
    /// Polyak-update the critic targets on every critic update (default:
    /// `true`); `false` updates them with the actor, every `policy_delay`-th
    /// update (TD3's schedule; the ablation).
    pub critic_target_every_update: bool,
    /// Seed of the critics' initial weights and of the smoothing noise of
    /// every update (default: `0`).
    pub seed: u64,
    /// The model-based objective `J_sacson` (default: [`SacsonObjectiveConfig::default`];
    /// use the one the SACSoN policy was trained with).
    pub objective: SacsonObjectiveConfig,
}

impl Default for SelfiConfig {
    fn default() -> Self {
        Self {
            gamma: 0.97,
            target_update_rate: 0.005,
            actor_learning_rate: 1e-4,
            critic_learning_rate: 1e-4,
            policy_delay: 2,
            target_noise: 0.2,
            noise_clip: 0.5,
            q_weight: WSchedule::default(),
            online_batch: 38,
            offline_batch: 38,
            robot_radius: FOOTPRINT_RADIUS,
            critic_output_init_scale: 1.0,
            critic_previous_action: true,
            actor_step_batch_statistics: false,
            critic_target_every_update: true,
            seed: 0,
            objective: SacsonObjectiveConfig::default(),
        }
    }
}

impl SelfiConfig {
    /// Batch size `online_batch + offline_batch` (default 76).
    pub fn batch_size(&self) -> usize {
        self.online_batch + self.offline_batch
    }

    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] naming the offending field (`selfi.<field>`).
    pub fn validate(&self) -> Result<(), LearnError> {
        let bad = |field: &str, value: String, why: &str| {
            Err(LearnError::InvalidConfig(format!(
                "selfi.{field} is {value}: {why}"
            )))
        };
        if !(self.gamma.is_finite() && self.gamma > 0.0 && self.gamma < 1.0) {
            return bad("gamma", self.gamma.to_string(), "must be in (0, 1)");
        }
        let rate = self.target_update_rate;
        if !(rate.is_finite() && rate > 0.0 && rate <= 1.0) {
            return bad("target_update_rate", rate.to_string(), "must be in (0, 1]");
        }
        for (field, lr) in [
            ("actor_learning_rate", self.actor_learning_rate),
            ("critic_learning_rate", self.critic_learning_rate),
        ] {
            if !(lr.is_finite() && lr > 0.0) {
                return bad(field, lr.to_string(), "must be finite and > 0");
            }
        }
        if self.policy_delay == 0 {
            return bad("policy_delay", "0".into(), "must be at least 1");
        }
        for (field, v) in [
            ("target_noise", self.target_noise),
            ("noise_clip", self.noise_clip),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v.to_string(), "must be finite and >= 0");
            }
        }
        self.q_weight.validate("selfi.q_weight")?;
        if self.batch_size() == 0 {
            return bad(
                "online_batch",
                "0 (and offline_batch 0)".into(),
                "a batch needs at least one transition",
            );
        }
        if !(self.robot_radius.is_finite() && self.robot_radius > 0.0) {
            return bad(
                "robot_radius",
                self.robot_radius.to_string(),
                "must be finite and > 0 (m)",
            );
        }
        let s = self.critic_output_init_scale;
        if !(s.is_finite() && s > 0.0) {
            return bad(
                "critic_output_init_scale",
                s.to_string(),
                "must be finite and > 0",
            );
        }
        self.objective
            .validate()
            .map_err(|e| LearnError::InvalidConfig(format!("selfi.objective: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_goes_from_start_to_end_and_stays() {
        let w = WSchedule::Ramp {
            start: 0.2,
            end: 1.0,
            updates: 100,
        };
        assert_eq!(w.weight(0), 0.2);
        assert!((w.weight(50) - 0.6).abs() < 1e-6);
        assert_eq!(w.weight(100), 1.0);
        assert_eq!(w.weight(10_000), 1.0);
        assert_eq!(WSchedule::Constant(0.3).weight(7), 0.3);
        let d = WSchedule::default();
        assert!(d.weight(0) < d.weight(1500) && d.weight(1500) < d.weight(3000));
    }

    #[test]
    fn defaults_are_the_papers_and_round_trip() {
        let c = SelfiConfig::default();
        c.validate().unwrap();
        assert_eq!(c.batch_size(), 76);
        assert_eq!(
            (c.gamma, c.actor_learning_rate, c.policy_delay),
            (0.97, 1e-4, 2)
        );
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<SelfiConfig>(&json).unwrap(), c);
        let partial: SelfiConfig =
            serde_json::from_str(r#"{"q_weight": {"constant": 0.5}, "gamma": 0.9}"#).unwrap();
        assert_eq!(partial.q_weight, WSchedule::Constant(0.5));
        assert_eq!(partial.gamma, 0.9);
        assert_eq!(partial.target_update_rate, 0.005);
        assert!(serde_json::from_str::<SelfiConfig>(r#"{"gama": 0.9}"#).is_err());
        assert!(
            serde_json::from_str::<WSchedule>(
                r#"{"ramp": {"start": 0, "end": 1, "updates": 5, "x": 1}}"#
            )
            .is_err()
        );
    }

    #[test]
    fn validate_names_the_field() {
        let cases: Vec<(SelfiConfig, &str)> = vec![
            (
                SelfiConfig {
                    gamma: 1.0,
                    ..SelfiConfig::default()
                },
                "selfi.gamma",
            ),
            (
                SelfiConfig {
                    policy_delay: 0,
                    ..SelfiConfig::default()
                },
                "selfi.policy_delay",
            ),
            (
                SelfiConfig {
                    q_weight: WSchedule::Constant(-1.0),
                    ..SelfiConfig::default()
                },
                "selfi.q_weight.constant",
            ),
            (
                SelfiConfig {
                    q_weight: WSchedule::Ramp {
                        start: 0.0,
                        end: 1.0,
                        updates: 0,
                    },
                    ..SelfiConfig::default()
                },
                "selfi.q_weight.ramp.updates",
            ),
            (
                SelfiConfig {
                    actor_learning_rate: 0.0,
                    ..SelfiConfig::default()
                },
                "selfi.actor_learning_rate",
            ),
            (
                SelfiConfig {
                    online_batch: 0,
                    offline_batch: 0,
                    ..SelfiConfig::default()
                },
                "selfi.online_batch",
            ),
        ];
        for (config, field) in cases {
            let err = config.validate().unwrap_err().to_string();
            assert!(err.contains(field), "{field}: {err}");
        }
        let mut c = SelfiConfig::default();
        c.objective.gamma = 0.0;
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("selfi.objective")
        );
    }
}
