//! The offline half of every online batch (SPEC S8): HuRoN-sim rows turned
//! into [`Transition`]s with the same frozen encoder the robot runs, so the
//! learner never touches an image.
//!
//! **Which rows.** Row `t` of a trajectory ([`crate::pretrain::Segment`]) gives
//! a transition when it has a full frame history (`t-6..t` in the segment),
//! a successor `t+1` in the segment, and is not `truncated` (the dataset's
//! "no bootstrap from the next row": an intervention follows or the episode
//! ends, so row `t+1` is not `s_{t+1}`). Teleoperated rows are left out
//! unless [`OfflineTransitionConfig::include_teleoperated`]: a robot carried
//! back to the route is recorded as teleoperated, and that step is no
//! consistent transition (`selfi_data::StepRecorder`). So every offline
//! transition has `truncated = false`; `terminated` is the dataset's (always
//! false: the task is continuing).
//!
//! **Goal.** A hindsight goal as in pre-training
//! ([`crate::pretrain::HindsightSampler`]), but deterministic: the row
//! `goal_offset` steps ahead, or the segment's last row if it ends earlier.
//! The goal image of `s_t` and `s_{t+1}` is the same, so both features
//! describe the same task; `J`'s goal pose is that row's odometry pose in the
//! robot frame of `t`.
//!
//! **Plan.** The dataset records executed actions only, so `tau_t` is the
//! recorded `a_t` repeated for all 8 steps: the collection driver's
//! sampling planner holds each motion primitive over its horizon, so this is
//! the plan it followed (up to its exploration noise).
//!
//! **J's inputs** use the dataset's **live** point cloud (what the robot's
//! estimator saw, as online), not the offline reconstruction pre-training
//! uses; tracks, robot past and previous action are the row's.
//!
//! **Reward**: the dataset's online reward `r = v . g_hat + C_s + C_d`, with
//! `g_hat` from the recorded (estimated) local goal.

use burn::module::Module;
use burn::tensor::Device;
use selfi_data::CLOUD_CAPACITY;
use serde::{Deserialize, Serialize};

use crate::encoder::{Encoder, images_to_input};
use crate::learn_error::LearnError;
use crate::objective::ObjectiveSample;
use crate::observation_stack::PAST_FRAMES;
use crate::online::transition::{Transition, TransitionSource};
use crate::pretrain::batch_sampler::HindsightPick;
use crate::pretrain::loaded_dataset::LoadedDataset;
use crate::pretrain::policy_batch::{host_batch, objective_sample};

/// How offline transitions are built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OfflineTransitionConfig {
    /// Hindsight goal offset `k` (steps; default: `15` = 5 s at 3 Hz, the
    /// middle of pre-training's 6..=24), cut to the trajectory's last row.
    pub goal_offset: u32,
    /// Rows per encoder forward (default: `32`; each row runs `s_t` and `s_{t+1}`).
    pub encoder_batch: usize,
    /// Also turn teleoperated rows into transitions (default: `false`, see
    /// the module docs).
    pub include_teleoperated: bool,
}

impl Default for OfflineTransitionConfig {
    fn default() -> Self {
        Self {
            goal_offset: 15,
            encoder_batch: 32,
            include_teleoperated: false,
        }
    }
}

impl OfflineTransitionConfig {
    /// Checks the fields.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), LearnError> {
        if self.goal_offset == 0 {
            return Err(LearnError::InvalidConfig(
                "offline.goal_offset is 0: must be at least 1 step".into(),
            ));
        }
        if self.encoder_batch == 0 {
            return Err(LearnError::InvalidConfig(
                "offline.encoder_batch is 0: must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// The rows that give transitions and their goal rows, in dataset order
/// (see the module docs).
pub fn offline_rows(data: &LoadedDataset, config: &OfflineTransitionConfig) -> Vec<HindsightPick> {
    let mut picks = Vec::new();
    for s in data.segments() {
        for i in PAST_FRAMES..s.len.saturating_sub(1) {
            let row = s.first + i;
            let (c, r) = data.locate(row);
            if c.truncated[r] != 0 || (c.teleoperated[r] != 0 && !config.include_teleoperated) {
                continue;
            }
            let left = s.len - 1 - i;
            picks.push(HindsightPick {
                row,
                goal_row: row + left.min(config.goal_offset as usize),
            });
        }
    }
    picks
}

/// J's inputs of row `row` with goal row `goal_row`, with the **live** point
/// cloud (pre-training's [`objective_sample`] uses the reconstruction).
pub fn live_objective_sample(data: &LoadedDataset, row: usize, goal_row: usize) -> ObjectiveSample {
    let mut sample = objective_sample(data, row, goal_row);
    let (c, r) = data.locate(row);
    let count = (c.cloud_count[r].max(0) as usize).min(CLOUD_CAPACITY);
    sample.point_cloud = c.cloud[r * CLOUD_CAPACITY * 2..][..count * 2]
        .chunks_exact(2)
        .map(|p| [p[0], p[1]])
        .collect();
    sample
}

/// Every offline transition of `data` (see the module docs), features from
/// `encoder` in eval mode on the plain version of `device`, in batches of
/// `config.encoder_batch`. `progress(done, total)` is called after each batch.
///
/// # Errors
///
/// [`LearnError::InvalidConfig`] for an invalid config;
/// [`LearnError::InvalidObservation`] if the frames do not fit the encoder.
pub fn offline_transitions(
    data: &LoadedDataset,
    encoder: &Encoder,
    config: &OfflineTransitionConfig,
    device: &Device,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<Transition>, LearnError> {
    config.validate()?;
    let plain = device.clone().without_autodiff();
    let encoder = encoder.valid().to_device(&plain);
    let (size, f) = (encoder.input_size, encoder.feature_dim);
    let picks = offline_rows(data, config);
    let total = picks.len();
    let mut out = Vec::with_capacity(total);
    for chunk in picks.chunks(config.encoder_batch) {
        let b = chunk.len();
        // Rows 0..b are s_t, rows b..2b s_{t+1}, both with the goal of t.
        let batch = host_batch(data, chunk, size, true);
        let images = images_to_input(&batch.images, 2 * b, size, &plain)?;
        let features = encoder
            .forward(images)
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .map_err(|e| LearnError::InvalidObservation(format!("encoder output: {e:?}")))?;
        for (i, pick) in chunk.iter().enumerate() {
            let (c, r) = data.locate(pick.row);
            let action = [c.action[2 * r], c.action[2 * r + 1]];
            out.push(Transition {
                robot_id: 0,
                episode: u64::from(data.episode(pick.row)),
                step: data.step(pick.row).max(0) as u64,
                features: features[i * f..(i + 1) * f].to_vec(),
                next_features: features[(b + i) * f..(b + i + 1) * f].to_vec(),
                prev_action: [c.prev_action[2 * r], c.prev_action[2 * r + 1]],
                plan: [action; selfi_core::constants::HORIZON],
                reward: c.reward[r],
                terminated: c.terminated[r] != 0,
                truncated: c.truncated[r] != 0,
                intervention: c.teleoperated[r] != 0 || c.intervention[r] != 0,
                objective: live_objective_sample(data, pick.row, pick.goal_row),
                source: TransitionSource::Offline,
            });
        }
        progress(out.len(), total);
    }
    Ok(out)
}
