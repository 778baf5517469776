//! The policy: encoder `g_phi` + actor `pi_theta`, its config, and saving /
//! loading it as a checkpoint.

use std::path::Path;

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::actor::{Actor, ActorConfig, ActorOutput};
use crate::checkpoint::{Checkpoint, CheckpointMeta, CheckpointWriter};
use crate::encoder::{Encoder, EncoderConfig};
use crate::learn_error::LearnError;
use crate::presets::NetworkPreset;
use crate::residual_policy::policy_actions;
use crate::seeded_init::reseed;

/// Architecture of a [`Policy`].
///
/// Default: the [`NetworkPreset::Cpu`] layout with a sequence actor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolicyConfig {
    /// The encoder.
    pub encoder: EncoderConfig,
    /// The actor (its `feature_dim` must equal the encoder's).
    pub actor: ActorConfig,
    /// A frozen base actor whose first action the (single-step) actor's
    /// output is added to: a residual policy (Residual RL,
    /// [`crate::residual_policy`]). Default: none (absent from the header).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base: Option<ActorConfig>,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self::from_preset(NetworkPreset::Cpu, ActorOutput::Sequence)
    }
}

impl PolicyConfig {
    /// A policy of this encoder and actor.
    pub fn new(encoder: EncoderConfig, actor: ActorConfig) -> Self {
        Self {
            encoder,
            actor,
            base: None,
        }
    }

    /// This policy as the residual `actor` on top of the frozen `base`
    /// actor (same encoder).
    pub fn with_residual(mut self, actor: ActorConfig, base: ActorConfig) -> Self {
        self.actor = actor;
        self.base = Some(base);
        self
    }

    /// The bounds of the executed action: the base's for a residual policy,
    /// else the actor's.
    pub fn action_bounds(&self) -> selfi_core::ActionBounds {
        self.base.as_ref().unwrap_or(&self.actor).bounds
    }

    /// The preset's layout with this actor output.
    pub fn from_preset(preset: NetworkPreset, output: ActorOutput) -> Self {
        Self {
            encoder: preset.encoder(),
            actor: preset.actor(output),
            base: None,
        }
    }

    /// Replaces the actor's action bounds.
    pub fn with_bounds(mut self, bounds: selfi_core::ActionBounds) -> Self {
        self.actor.bounds = bounds;
        self
    }

    /// The preset whose encoder and actor layout this is, if any (a
    /// residual policy's base is not part of the comparison).
    pub fn preset(&self) -> Option<NetworkPreset> {
        let own = Self {
            base: None,
            ..self.clone()
        };
        NetworkPreset::ALL.into_iter().find(|p| {
            own == Self::from_preset(*p, self.actor.output).with_bounds(self.actor.bounds)
        })
    }

    /// The preset name, or `custom`.
    pub fn preset_name(&self) -> &'static str {
        self.preset().map_or("custom", NetworkPreset::name)
    }

    /// Image size `H`.
    pub fn input_size(&self) -> usize {
        self.encoder.input_size
    }

    /// Number of parameters of encoder + actor (+ base).
    pub fn num_params(&self) -> usize {
        self.encoder.num_params()
            + self.actor.num_params()
            + self.base.as_ref().map_or(0, ActorConfig::num_params)
    }

    /// Checks both parts and that they fit together.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`].
    pub fn validate(&self) -> Result<(), LearnError> {
        self.encoder.validate()?;
        self.actor.validate()?;
        if self.actor.feature_dim != self.encoder.feature_dim() {
            return Err(LearnError::InvalidConfig(format!(
                "actor.feature_dim is {} but the encoder outputs {}",
                self.actor.feature_dim,
                self.encoder.feature_dim()
            )));
        }
        if let Some(base) = &self.base {
            base.validate()?;
            if base.feature_dim != self.encoder.feature_dim() {
                return Err(LearnError::InvalidConfig(format!(
                    "base.feature_dim is {} but the encoder outputs {}",
                    base.feature_dim,
                    self.encoder.feature_dim()
                )));
            }
            if self.actor.output != ActorOutput::Single {
                return Err(LearnError::InvalidConfig(
                    "a residual policy (with a base) needs a single-step actor".into(),
                ));
            }
        }
        Ok(())
    }

    /// A checkpoint header describing this architecture for `method`.
    pub fn checkpoint_meta(&self, method: &str) -> CheckpointMeta {
        CheckpointMeta::new(
            self.preset_name(),
            self.input_size(),
            method,
            self.actor.output,
            serde_json::to_value(self).unwrap_or(serde_json::Value::Null),
        )
    }

    /// Builds the policy with burn's initialisers (panics on an invalid config).
    pub fn init(&self, device: &Device) -> Policy {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
        Policy {
            encoder: self.encoder.init(device),
            actor: self.actor.init(device),
            base: self.base.as_ref().map(|b| b.init(device)),
        }
    }

    /// Builds the policy with weights drawn deterministically from `seed`
    /// (see [`crate::seeded_init`]).
    pub fn init_seeded(&self, device: &Device, seed: u64) -> Policy {
        reseed(self.init(device), seed)
    }
}

/// Encoder + actor (+ the frozen base of a residual policy). Tensor names:
/// `encoder.*`, `actor.*` (`base.*`).
#[derive(Module, Debug)]
pub struct Policy {
    /// `g_phi`.
    pub encoder: Encoder,
    /// `pi_theta` (a residual policy's `pi_RL`).
    pub actor: Actor,
    /// A residual policy's frozen `pi_base` ([`crate::residual_policy`]).
    pub base: Option<Actor>,
}

impl Policy {
    /// The action sequence for a batch of stacked images.
    ///
    /// # Shapes
    ///
    /// - `images`: `[batch, 48, H, H]`, `f32` in `[0, 1]`
    /// - `previous_action`: `[batch, 2]`
    /// - `robot_radius`: `[batch, 1]` (m)
    /// - output: `[batch, T, 2]` (`T` = 8 or 1; 1 for a residual policy),
    ///   within the action bounds
    pub fn forward(
        &self,
        images: Tensor<4>,
        previous_action: Tensor<2>,
        robot_radius: Tensor<2>,
    ) -> Tensor<3> {
        let feature = self.encoder.forward(images);
        policy_actions(
            &self.actor,
            self.base.as_ref(),
            feature,
            previous_action,
            robot_radius,
        )
    }

    /// Runs one sample and returns the `T x (v, omega)` actions on the host.
    ///
    /// # Shapes
    ///
    /// - `images`: `[1, 48, H, H]`
    /// - output: `T` pairs `[v, omega]`
    pub fn act_one(
        &self,
        images: Tensor<4>,
        previous_action: [f32; 2],
        robot_radius: f32,
    ) -> Vec<[f32; 2]> {
        let device = images.device();
        let prev =
            Tensor::<2>::from_data(TensorData::new(previous_action.to_vec(), [1, 2]), &device);
        let radius = Tensor::<2>::from_data(TensorData::new(vec![robot_radius], [1, 1]), &device);
        let out = self.forward(images, prev, radius);
        let values = out
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .expect("f32 actions");
        values.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
    }

    /// Saves encoder and actor with `meta` (use [`PolicyConfig::checkpoint_meta`]).
    ///
    /// # Errors
    ///
    /// [`LearnError::Io`].
    pub fn save(&self, path: &Path, meta: CheckpointMeta) -> Result<(), LearnError> {
        let mut writer = CheckpointWriter::new(meta);
        writer.add_module("encoder", &self.encoder);
        writer.add_module("actor", &self.actor);
        if let Some(base) = &self.base {
            writer.add_module("base", base);
        }
        writer.write(path)
    }

    /// Loads the policy stored in `path`, building the architecture recorded
    /// in its header. Returns the policy (on `device`) and its config.
    ///
    /// # Errors
    ///
    /// [`LearnError::Io`], [`LearnError::CorruptCheckpoint`] (also when the
    /// header's architecture is not a policy), [`LearnError::CheckpointMismatch`].
    pub fn load(path: &Path, device: &Device) -> Result<(Policy, PolicyConfig), LearnError> {
        let checkpoint = Checkpoint::read(path)?;
        Self::from_checkpoint(&checkpoint, device)
    }

    /// Loads the policy stored in `path` and refuses it unless it has the
    /// architecture `expected` (the error names both).
    ///
    /// # Errors
    ///
    /// As [`Policy::load`].
    pub fn load_expecting(
        path: &Path,
        expected: &PolicyConfig,
        device: &Device,
    ) -> Result<Policy, LearnError> {
        let checkpoint = Checkpoint::read(path)?;
        // Preset, image size and actor output first (the common mistake),
        // then the full layout (widths, bounds, batch-norm settings).
        let mut meta = expected.checkpoint_meta("");
        meta.architecture = serde_json::Value::Null;
        checkpoint.expect_architecture(&meta)?;
        let (policy, config) = Self::from_checkpoint(&checkpoint, device)?;
        if config != *expected {
            return Err(LearnError::CheckpointMismatch {
                path: path.to_path_buf(),
                expected: format!(
                    "{} with layout {}",
                    meta.describe(),
                    serde_json::to_string(expected).unwrap_or_default()
                ),
                found: format!(
                    "{} with layout {}",
                    checkpoint.meta().describe(),
                    serde_json::to_string(&config).unwrap_or_default()
                ),
            });
        }
        Ok(policy)
    }

    /// Builds and fills a policy from a checkpoint already read.
    ///
    /// # Errors
    ///
    /// As [`Policy::load`].
    pub fn from_checkpoint(
        checkpoint: &Checkpoint,
        device: &Device,
    ) -> Result<(Policy, PolicyConfig), LearnError> {
        let config = policy_config_of(checkpoint)?;
        let policy = config.init(device);
        let encoder = checkpoint.load_module("encoder", policy.encoder)?;
        let actor = checkpoint.load_module("actor", policy.actor)?;
        let base = match policy.base {
            Some(base) => Some(checkpoint.load_module("base", base)?),
            None => None,
        };
        Ok((
            Policy {
                encoder,
                actor,
                base,
            },
            config,
        ))
    }
}

/// The [`PolicyConfig`] recorded in a checkpoint's `architecture` header.
///
/// Accepts a bare policy config or one nested under `"policy"` (trainers that
/// record more networks store `{"policy": {...}, "critic": {...}}`).
///
/// # Errors
///
/// [`LearnError::CorruptCheckpoint`] if the header holds no valid policy.
pub fn policy_config_of(checkpoint: &Checkpoint) -> Result<PolicyConfig, LearnError> {
    let meta = checkpoint.meta();
    if meta.method == "pednet" || meta.architecture.get("pednet").is_some() {
        return Err(LearnError::CheckpointMismatch {
            path: checkpoint.path().to_path_buf(),
            expected: "a policy (encoder + actor: `selfi pretrain --method sacson`, or the \
                       `policy.safetensors` of `selfi train`)"
                .into(),
            found: "a PedNet (the pedestrian predictor of J: pass it as `--pednet`)".into(),
        });
    }
    let arch = &meta.architecture;
    let value = arch.get("policy").unwrap_or(arch);
    let config: PolicyConfig =
        serde_json::from_value(value.clone()).map_err(|e| LearnError::CorruptCheckpoint {
            path: checkpoint.path().to_path_buf(),
            reason: format!("the `architecture` header is not a policy config: {e}"),
        })?;
    config
        .validate()
        .map_err(|e| LearnError::CorruptCheckpoint {
            path: checkpoint.path().to_path_buf(),
            reason: format!("the recorded architecture is invalid: {e}"),
        })?;
    let missing: Vec<&str> = ["encoder", "actor"]
        .into_iter()
        .chain(config.base.as_ref().map(|_| "base"))
        .filter(|g| !checkpoint.has_group(g))
        .collect();
    if !missing.is_empty() {
        let names: Vec<String> = missing.iter().map(|g| format!("`{g}.*`")).collect();
        return Err(LearnError::CorruptCheckpoint {
            path: checkpoint.path().to_path_buf(),
            reason: format!(
                "it has no {} tensors: a policy needs an encoder and an actor (a residual policy also its base)",
                names.join(" or ")
            ),
        });
    }
    Ok(config)
}
