//! The typed configuration of `selfi train` (SPEC S8, S10.3, S13): every
//! field has a documented default; [`OnlineConfig::validate`] names the
//! offending field. Paths (checkpoints, dataset, run directory) are not
//! configuration: they are [`crate::runtime::online_run::OnlinePaths`].

use std::fmt;
use std::num::NonZeroUsize;
use std::str::FromStr;

use selfi_eval::intervention::InterventionConfig;
use selfi_eval::{EpisodeConfig, MetricsConfig, ShortestPathConfig};
use selfi_nav::{MapRecorderConfig, NavigationStackConfig};
use selfi_sim::scenario::ObstacleSet;
use selfi_sim::sim_config::SimConfig;
use serde::{Deserialize, Serialize};

use crate::backend::DeviceKind;
use crate::online::{
    DEFAULT_REPLAY_CAPACITY, OfflineTransitionConfig, SacsonFinetuneConfig, SelfiConfig, Td3Config,
};
use crate::runtime::robot_role::RobotConfig;
use crate::runtime::runtime_error::RuntimeError;
use crate::runtime::update_schedule::UpdateSchedule;

/// The online learning method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OnlineMethod {
    /// SELFI (SPEC S8): `Q = J + w Qbar`, TD3-style.
    #[default]
    Selfi,
    /// SACSoN with fine-tuning (SPEC S9.6), the paper's reading: maximise
    /// `J_sacson` on online data, an actor step on every update
    /// ([`OnlineConfig::sacson_ft_batch`], default 76 online transitions).
    SacsonFt,
    /// SACSoN fine-tuning matched to SELFI: the same batches as SELFI
    /// (`selfi.online_batch` + `selfi.offline_batch`, 38 + 38) and an actor
    /// step on every `selfi.policy_delay`-th update, so the two methods
    /// differ only in the critic term of the actor objective.
    SacsonFtMatched,
    /// TD3+BC → TD3 (SPEC S9.2): `--init` a `pretrain --method td3bc`
    /// checkpoint; actor and critics fine-tuned by TD3 ([`crate::online::Td3`]).
    Td3,
    /// FastRLAP (SPEC S9.3): the TD3+BC checkpoint's encoder, actor and
    /// critics from scratch by TD3 ([`crate::online::Fastrlap`]).
    Fastrlap,
    /// Residual RL (SPEC S9.4): `--init` the pose-only base policy, a TD3
    /// residual on top ([`crate::online::ResidualRl`]).
    ResidualRl,
    /// Residual RL† (SPEC S9.5): the same on the SACSoN policy.
    ResidualRlSacson,
}

impl OnlineMethod {
    /// Every method, in table order.
    pub const ALL: [OnlineMethod; 7] = [
        OnlineMethod::Selfi,
        OnlineMethod::SacsonFt,
        OnlineMethod::SacsonFtMatched,
        OnlineMethod::Td3,
        OnlineMethod::Fastrlap,
        OnlineMethod::ResidualRl,
        OnlineMethod::ResidualRlSacson,
    ];

    /// Name on the command line, in checkpoints and tables.
    pub fn name(self) -> &'static str {
        match self {
            OnlineMethod::Selfi => "selfi",
            OnlineMethod::SacsonFt => "sacson-ft",
            OnlineMethod::SacsonFtMatched => "sacson-ft-matched",
            OnlineMethod::Td3 => "td3",
            OnlineMethod::Fastrlap => "fastrlap",
            OnlineMethod::ResidualRl => "residual-rl",
            OnlineMethod::ResidualRlSacson => "residual-rl-sacson",
        }
    }
}

impl fmt::Display for OnlineMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for OnlineMethod {
    type Err = RuntimeError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.into_iter().map(Self::name).collect();
                RuntimeError::Config(format!(
                    "method: unknown online method `{s}` (expected one of {})",
                    names.join(", ")
                ))
            })
    }
}

/// How a batch is split between online and offline transitions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatchComposition {
    /// Online transitions per batch.
    pub online: usize,
    /// Offline transitions per batch.
    pub offline: usize,
}

/// The evaluation after training (SPEC S10.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FinalEvaluation {
    /// Evaluation laps (default: `5`).
    pub laps: usize,
    /// Small-obstacle set (default: `unseen`).
    pub obstacle_set: ObstacleSet,
    /// Episode seed (default: none, the run seed: fixed pedestrian seeds
    /// shared by all methods of one seed).
    pub seed: Option<u64>,
    /// Also run the counterfactual crowd (pedestrian disturbance; default: `true`).
    pub counterfactual: bool,
    /// Robot-time limit of the evaluation (default: `3600.0` s).
    pub max_time: f32,
    /// Intervention rule and thresholds of the evaluation (default: none,
    /// the training episode's `episode.intervention`); set it to score a run
    /// trained under another rule by the same rule as every other run.
    pub intervention: Option<InterventionConfig>,
}

impl Default for FinalEvaluation {
    fn default() -> Self {
        Self {
            laps: 5,
            obstacle_set: ObstacleSet::Unseen,
            seed: None,
            counterfactual: true,
            max_time: 3600.0,
            intervention: None,
        }
    }
}

/// The largest online or offline part of a batch accepted (transitions).
pub const MAX_BATCH: usize = 65_536;

/// Everything `selfi train` needs besides paths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OnlineConfig {
    /// Built-in scenario name or scenario file path (default: `env1`).
    pub scenario: String,
    /// The method (default: `selfi`).
    pub method: OnlineMethod,
    /// Run seed (default: `0`): training episode (pedestrians, sensors),
    /// exploration noise and batch draws.
    pub seed: u64,
    /// Compute device of the learner (default: `cpu`); the robot runs on the CPU.
    pub device: DeviceKind,
    /// The training episode (default: `15` laps or `7200` s of robot time,
    /// the paper's "15 laps or two hours", with interventions).
    pub episode: EpisodeConfig,
    /// Simulator of training (default: CPU camera `H = 64`, the `train`
    /// small-obstacle set).
    pub sim: SimConfig,
    /// Navigation stack.
    pub navigation: NavigationStackConfig,
    /// Topological-map recording.
    pub map_recorder: MapRecorderConfig,
    /// The robot role: exploration noise, online reward, streaming.
    pub robot: RobotConfig,
    /// Update-to-data ratio, publishing, weight latency.
    pub schedule: UpdateSchedule,
    /// Capacity of the online replay buffer (default: `100000` transitions).
    pub replay_capacity: NonZeroUsize,
    /// How offline transitions are built from `--data`.
    pub offline: OfflineTransitionConfig,
    /// SELFI's hyperparameters (method `selfi`; its `online_batch` and
    /// `offline_batch` compose the batches).
    pub selfi: SelfiConfig,
    /// SACSoN fine-tuning's hyperparameters (method `sacson-ft`).
    pub sacson_ft: SacsonFinetuneConfig,
    /// Batches of SACSoN fine-tuning (default: `76` online + `0` offline:
    /// SPEC S9.6 "on online data", SELFI's batch size).
    pub sacson_ft_batch: BatchComposition,
    /// The TD3 baselines' hyperparameters and batches (methods `td3`,
    /// `fastrlap`, `residual-rl`, `residual-rl-sacson`; default: SELFI's values).
    pub td3: Td3Config,
    /// Write a checkpoint every this many robot control steps (default:
    /// `900`, five minutes of robot time) and at the end.
    pub checkpoint_every_steps: u64,
    /// How long the learner waits for a robot message (default: `600.0` s of wall time).
    pub robot_timeout_s: f32,
    /// Stop the run after this many consecutive updates with a non-finite
    /// loss (default: `10`; at least 1). Each such update is skipped, and
    /// non-finite weights are never published or saved.
    pub max_nonfinite_updates: u64,
    /// The evaluation laps after training.
    pub evaluation: FinalEvaluation,
    /// Metric thresholds (training and evaluation laps).
    pub metrics: MetricsConfig,
    /// Shortest-path reference of SPL/STL.
    pub shortest_path: ShortestPathConfig,
}

impl Default for OnlineConfig {
    fn default() -> Self {
        Self {
            scenario: "env1".into(),
            method: OnlineMethod::Selfi,
            seed: 0,
            device: DeviceKind::Cpu,
            episode: EpisodeConfig {
                laps: 15,
                max_time: 7200.0,
                ..EpisodeConfig::default()
            },
            sim: SimConfig {
                obstacle_set: ObstacleSet::Train,
                ..SimConfig::default()
            },
            navigation: NavigationStackConfig::default(),
            map_recorder: MapRecorderConfig::default(),
            robot: RobotConfig::default(),
            schedule: UpdateSchedule::default(),
            replay_capacity: DEFAULT_REPLAY_CAPACITY,
            offline: OfflineTransitionConfig::default(),
            selfi: SelfiConfig::default(),
            sacson_ft: SacsonFinetuneConfig::default(),
            sacson_ft_batch: BatchComposition {
                online: 76,
                offline: 0,
            },
            td3: Td3Config::default(),
            checkpoint_every_steps: 900,
            robot_timeout_s: 600.0,
            max_nonfinite_updates: 10,
            evaluation: FinalEvaluation::default(),
            metrics: MetricsConfig::default(),
            shortest_path: ShortestPathConfig::default(),
        }
    }
}

impl OnlineConfig {
    /// The batch composition of the configured method.
    pub fn batch(&self) -> BatchComposition {
        match self.method {
            OnlineMethod::Selfi | OnlineMethod::SacsonFtMatched => BatchComposition {
                online: self.selfi.online_batch,
                offline: self.selfi.offline_batch,
            },
            OnlineMethod::SacsonFt => self.sacson_ft_batch,
            OnlineMethod::Td3
            | OnlineMethod::Fastrlap
            | OnlineMethod::ResidualRl
            | OnlineMethod::ResidualRlSacson => BatchComposition {
                online: self.td3.online_batch,
                offline: self.td3.offline_batch,
            },
        }
    }

    /// The SACSoN fine-tuning config the method runs with: `sacson_ft` as
    /// given for `sacson-ft`; for `sacson-ft-matched` with an actor step on
    /// every `selfi.policy_delay`-th update.
    pub fn sacson_ft_config(&self) -> SacsonFinetuneConfig {
        let mut config = self.sacson_ft.clone();
        if self.method == OnlineMethod::SacsonFtMatched {
            config.actor_step_every = self.selfi.policy_delay;
        }
        config
    }

    /// Checks every part; the error names the field.
    ///
    /// # Errors
    ///
    /// [`RuntimeError::Config`] naming the first offending field.
    pub fn validate(&self) -> Result<(), RuntimeError> {
        let bad = |m: String| Err(RuntimeError::Config(m));
        self.episode
            .validate()
            .map_err(|e| RuntimeError::Config(format!("episode: {e}")))?;
        self.sim
            .validate()
            .map_err(|e| RuntimeError::Config(format!("sim: {e}")))?;
        self.navigation
            .validate()
            .map_err(|e| RuntimeError::Config(format!("navigation: {e}")))?;
        self.map_recorder
            .validate()
            .map_err(|e| RuntimeError::Config(format!("map_recorder: {e}")))?;
        self.robot.validate().map_err(RuntimeError::Config)?;
        self.schedule.validate().map_err(RuntimeError::Config)?;
        self.offline
            .validate()
            .map_err(|e| RuntimeError::Config(e.to_string()))?;
        match self.method {
            OnlineMethod::Selfi => self.selfi.validate(),
            OnlineMethod::SacsonFt => self.sacson_ft.validate(),
            OnlineMethod::SacsonFtMatched => self
                .selfi
                .validate()
                .and_then(|()| self.sacson_ft_config().validate()),
            OnlineMethod::Td3
            | OnlineMethod::Fastrlap
            | OnlineMethod::ResidualRl
            | OnlineMethod::ResidualRlSacson => self.td3.validate(),
        }
        .map_err(|e| RuntimeError::Config(e.to_string()))?;
        let b = self.batch();
        if b.online + b.offline == 0 {
            return bad(format!(
                "{}: a batch needs at least one transition",
                match self.method {
                    OnlineMethod::Selfi | OnlineMethod::SacsonFtMatched => "selfi.online_batch",
                    OnlineMethod::SacsonFt => "sacson_ft_batch.online",
                    OnlineMethod::Td3
                    | OnlineMethod::Fastrlap
                    | OnlineMethod::ResidualRl
                    | OnlineMethod::ResidualRlSacson => "td3.online_batch",
                }
            ));
        }
        if self.checkpoint_every_steps == 0 {
            return bad("checkpoint_every_steps: must be at least 1".into());
        }
        if !(self.robot_timeout_s.is_finite() && self.robot_timeout_s > 0.0) {
            return bad(format!(
                "robot_timeout_s: must be > 0 s (got {})",
                self.robot_timeout_s
            ));
        }
        for (name, batch) in [
            (
                "selfi.online_batch / selfi.offline_batch",
                BatchComposition {
                    online: self.selfi.online_batch,
                    offline: self.selfi.offline_batch,
                },
            ),
            ("sacson_ft_batch", self.sacson_ft_batch),
            (
                "td3.online_batch / td3.offline_batch",
                BatchComposition {
                    online: self.td3.online_batch,
                    offline: self.td3.offline_batch,
                },
            ),
        ] {
            if batch.online > MAX_BATCH || batch.offline > MAX_BATCH {
                return bad(format!(
                    "{name}: {} + {} transitions; each part must be at most {MAX_BATCH}",
                    batch.online, batch.offline
                ));
            }
        }
        let batch = self.batch();
        if batch.online > self.replay_capacity.get() {
            return bad(format!(
                "the online batch ({} transitions) is larger than replay_capacity ({}): \
                 no update could ever be drawn",
                batch.online, self.replay_capacity
            ));
        }
        if self.max_nonfinite_updates == 0 {
            return bad("max_nonfinite_updates: must be at least 1".into());
        }
        if self.evaluation.laps == 0 {
            return bad("evaluation.laps: must be at least 1".into());
        }
        if !(self.evaluation.max_time.is_finite() && self.evaluation.max_time > 0.0) {
            return bad(format!(
                "evaluation.max_time: must be > 0 s (got {})",
                self.evaluation.max_time
            ));
        }
        if let Some(i) = &self.evaluation.intervention {
            i.validate()
                .map_err(|e| RuntimeError::Config(format!("evaluation.{e}")))?;
        }
        if !self.device.is_available() {
            return bad(format!(
                "device: `{}` is not compiled in (rebuild with --features {})",
                self.device,
                self.device.feature_name()
            ));
        }
        self.metrics
            .validate()
            .map_err(|e| RuntimeError::Config(format!("metrics: {e}")))?;
        self.shortest_path
            .validate()
            .map_err(|e| RuntimeError::Config(format!("shortest_path: {e}")))?;
        Ok(())
    }

    /// The resolved configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the configuration serialises to TOML")
    }

    /// The resolved configuration as JSON (checkpoint headers).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let c = OnlineConfig::default();
        c.validate().unwrap();
        assert_eq!(c.episode.laps, 15);
        assert_eq!(
            c.batch(),
            BatchComposition {
                online: 38,
                offline: 38
            }
        );
        let back: OnlineConfig = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn unknown_fields_are_refused_and_bad_values_named() {
        let err = toml::from_str::<OnlineConfig>("[schedule]\nupdatez = 3\n").unwrap_err();
        assert!(err.to_string().contains("updatez"), "{err}");
        let c = OnlineConfig {
            checkpoint_every_steps: 0,
            ..OnlineConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("checkpoint_every_steps")
        );
        let mut c = OnlineConfig::default();
        c.robot.exploration_std_v = -1.0;
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("robot.exploration_std_v")
        );
        assert_eq!(
            "sacson-ft".parse::<OnlineMethod>().unwrap(),
            OnlineMethod::SacsonFt
        );
        assert!("td4".parse::<OnlineMethod>().is_err());
        for m in OnlineMethod::ALL {
            assert_eq!(m.name().parse::<OnlineMethod>().unwrap(), m);
        }
        let c = OnlineConfig {
            method: OnlineMethod::Fastrlap,
            ..OnlineConfig::default()
        };
        c.validate().unwrap();
        assert_eq!(
            c.batch(),
            BatchComposition {
                online: 38,
                offline: 38
            }
        );
        let mut c = c;
        c.td3.noise_clip = -1.0;
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains("td3.noise_clip"), "{err}");
    }
}
