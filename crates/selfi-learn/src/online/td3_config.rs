//! The typed configuration of the single-step TD3 baselines (SPEC S9.2–5:
//! TD3+BC → TD3, FastRLAP, Residual RL, Residual RL†), the `[td3]` section
//! of `selfi train`'s config.
//!
//! Every default is SELFI's (SPEC S8, [`crate::online::SelfiConfig`]): the
//! paper gives the baselines "the same reward" and the authors' TD3
//! otherwise, so a baseline differs from SELFI only in what the paper says
//! it differs in. The initial weights and the smoothing noise are drawn from
//! the run seed (`seed` of the run), not from a field here.

use selfi_core::constants::FOOTPRINT_RADIUS;
use serde::{Deserialize, Serialize};

use crate::learn_error::LearnError;

/// Hyperparameters of [`crate::online::td3_agent::Td3Agent`] (all four TD3 baselines).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Td3Config {
    /// TD discount `gamma` per control step (default: `0.97`, SELFI's).
    pub gamma: f32,
    /// Polyak rate of the soft target updates (default: `0.005`, TD3's).
    pub target_update_rate: f32,
    /// Adam learning rate of the actor (default: `1e-4`, SELFI's).
    pub actor_learning_rate: f64,
    /// Adam learning rate of the twin critics (default: `1e-4`, SELFI's).
    pub critic_learning_rate: f64,
    /// One actor (and target-actor) update every this many critic updates
    /// (default: `2`, TD3's and SELFI's).
    pub policy_delay: u32,
    /// Std of the target-policy smoothing noise, as a fraction of each action
    /// component's half range (default: `0.2`, TD3's).
    pub target_noise: f32,
    /// Clip of the smoothing noise, same unit (default: `0.5`, TD3's).
    pub noise_clip: f32,
    /// Polyak-update the critic targets on every critic update (default:
    /// `true`, SELFI's schedule); `false` moves them with the actor (TD3's).
    pub critic_target_every_update: bool,
    /// Online transitions per batch (default: `38`, SELFI's).
    pub online_batch: usize,
    /// Offline transitions per batch, drawn from `--data` when given
    /// (default: `38`, SELFI's).
    pub offline_batch: usize,
    /// Robot-radius input of the actor, `r_r` (default: `0.5` m).
    pub robot_radius: f32,
    /// Factor on the freshly drawn weights and bias of the residual actor's
    /// output layer (Residual RL; default: `0.01`), so that `pi_RL(s)` starts
    /// near zero and the first actions are the base policy's.
    pub residual_output_init_scale: f32,
}

impl Default for Td3Config {
    fn default() -> Self {
        Self {
            gamma: 0.97,
            target_update_rate: 0.005,
            actor_learning_rate: 1e-4,
            critic_learning_rate: 1e-4,
            policy_delay: 2,
            target_noise: 0.2,
            noise_clip: 0.5,
            critic_target_every_update: true,
            online_batch: 38,
            offline_batch: 38,
            robot_radius: FOOTPRINT_RADIUS,
            residual_output_init_scale: 0.01,
        }
    }
}

impl Td3Config {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] naming the offending field (`td3.<field>`).
    pub fn validate(&self) -> Result<(), LearnError> {
        let bad = |field: &str, value: String, why: &str| {
            Err(LearnError::InvalidConfig(format!(
                "td3.{field} is {value}: {why}"
            )))
        };
        if !(self.gamma.is_finite() && (0.0..1.0).contains(&self.gamma)) {
            return bad("gamma", self.gamma.to_string(), "must be in [0, 1)");
        }
        let rho = self.target_update_rate;
        if !(rho.is_finite() && rho > 0.0 && rho <= 1.0) {
            return bad("target_update_rate", rho.to_string(), "must be in (0, 1]");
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
        if self.online_batch + self.offline_batch == 0 {
            return bad(
                "online_batch",
                "0".into(),
                "a batch needs at least one transition (online_batch + offline_batch >= 1)",
            );
        }
        let r = self.robot_radius;
        if !(r.is_finite() && r > 0.0) {
            return bad("robot_radius", r.to_string(), "must be finite and > 0 (m)");
        }
        let s = self.residual_output_init_scale;
        if !(s.is_finite() && s >= 0.0) {
            return bad(
                "residual_output_init_scale",
                s.to_string(),
                "must be finite and >= 0",
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_fields_are_named() {
        Td3Config::default().validate().unwrap();
        let c = Td3Config {
            gamma: 1.0,
            ..Td3Config::default()
        };
        assert!(c.validate().unwrap_err().to_string().contains("td3.gamma"));
        let c = Td3Config {
            policy_delay: 0,
            ..Td3Config::default()
        };
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains("td3.policy_delay"), "{err}");
        let back: Td3Config = toml::from_str("gamma = 0.9\n").unwrap();
        assert_eq!(back.gamma, 0.9);
        assert!(toml::from_str::<Td3Config>("gama = 0.9\n").is_err());
    }
}
