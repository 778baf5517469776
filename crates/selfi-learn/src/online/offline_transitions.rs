//! The offline half of every online batch (SPEC S8): HuRoN-sim rows turned
//! into [`Transition`]s with the same frozen encoder the robot runs, so the
//! learner never touches an image.
//!
//! The offline half follows the pre-training rules, so that it teaches the
//! critic the same task the actor was pre-trained on:
//!
//! **Which rows.** Row `t` of a trajectory ([`crate::pretrain::Segment`]) gives
//! a transition when it has a full frame history (`t-6..t` in the segment),
//! a successor `t+1` in the segment, and an admissible goal (below).
//! Teleoperated rows are left out unless
//! [`OfflineTransitionConfig::include_teleoperated`]: a robot carried back to
//! the route is recorded as teleoperated, and that step is no consistent
//! transition (`selfi_data::StepRecorder`). **Truncated rows stay** (the last
//! autonomous step before an intervention, e.g. a collision under the
//! every-contact rule): row `t+1` is the observation right after the step,
//! so it is `s_{t+1}`, and these are the rows that carry the collision
//! penalty `-C_c`. They keep `truncated = true` (the TD target still
//! bootstraps: truncation is not termination, SPEC S2.7);
//! [`OfflineTransitionConfig::keep_truncated`] `= false` drops them as the
//! earlier code did. `terminated` is the dataset's (always false: the task
//! is continuing).
//!
//! **Goal.** A hindsight goal as in pre-training
//! ([`crate::pretrain::HindsightSampler`]), but deterministic: the first row
//! from `goal_offset` to `max_goal_offset` steps ahead (cut to the segment's
//! last row) whose odometry position is at least `min_goal_distance` from
//! that of `t` (pre-training's floor: without it, a robot at rest gets a goal
//! under it and learns to stay at rest); a row with no such goal gives no
//! transition. The goal image of `s_t` and `s_{t+1}` is that row's frame,
//! so both features describe the same task, and `J`'s goal pose is that
//! row's odometry pose in the robot frame of `t`.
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
//! **Reward**: the online reward `r = v . g_hat + C_s + C_d` of
//! [`selfi_nav::OnlineReward::compute_with_distance`], the function the
//! robot uses online, with `g_hat` from the **hindsight goal** (the goal the
//! features and `J` describe) and the row's recorded bumper, bumpiness and
//! `d_h`. [`OfflineTransitionConfig::recompute_reward`] `= false` keeps the
//! reward recorded at collection (towards the route's goal node instead).

use burn::module::Module;
use burn::tensor::Device;
use selfi_core::{Action, Events};
use selfi_data::CLOUD_CAPACITY;
use selfi_nav::OnlineReward;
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OfflineTransitionConfig {
    /// Hindsight goal offset `k` (steps; default: `15` = 5 s at 3 Hz, the
    /// middle of pre-training's 6..=24), cut to the trajectory's last row.
    pub goal_offset: u32,
    /// Largest offset searched for a goal far enough away (steps; default:
    /// `24`, pre-training's `max_steps`).
    pub max_goal_offset: u32,
    /// The goal's odometry position must be at least this far from that of
    /// `t` (m; default: `0.3`, pre-training's `min_goal_distance`; `0`
    /// disables the floor).
    pub min_goal_distance: f32,
    /// Keep the truncated rows (default: `true`; see the module docs).
    pub keep_truncated: bool,
    /// Recompute the reward towards the hindsight goal with the robot's
    /// reward function (default: `true`; `false` keeps the recorded reward).
    pub recompute_reward: bool,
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
            max_goal_offset: 24,
            min_goal_distance: 0.3,
            keep_truncated: true,
            recompute_reward: true,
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
        if self.max_goal_offset < self.goal_offset {
            return Err(LearnError::InvalidConfig(format!(
                "offline.max_goal_offset is {}: must be at least offline.goal_offset ({})",
                self.max_goal_offset, self.goal_offset
            )));
        }
        if !(self.min_goal_distance.is_finite() && self.min_goal_distance >= 0.0) {
            return Err(LearnError::InvalidConfig(format!(
                "offline.min_goal_distance is {}: must be finite and >= 0 (m)",
                self.min_goal_distance
            )));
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
            if (c.truncated[r] != 0 && !config.keep_truncated)
                || (c.teleoperated[r] != 0 && !config.include_teleoperated)
            {
                continue;
            }
            let left = s.len - 1 - i;
            let first = left.min(config.goal_offset as usize);
            let last = left.min(config.max_goal_offset as usize);
            let goal = (first..=last).find(|&k| {
                k > 0
                    && data.relative(row, row + k).translation.vector.norm()
                        >= config.min_goal_distance
            });
            if let Some(k) = goal {
                picks.push(HindsightPick {
                    row,
                    goal_row: row + k,
                });
            }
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

/// The reward of row `row` towards the hindsight goal `goal_row`, with the
/// robot's reward function (see the module docs).
pub fn offline_reward(
    data: &LoadedDataset,
    reward: &OnlineReward,
    row: usize,
    goal_row: usize,
) -> f32 {
    let (c, r) = data.locate(row);
    let goal = data.relative(row, goal_row);
    let action = Action::new(c.action[2 * r], c.action[2 * r + 1]);
    let events = Events {
        collision: c.collision[r] != 0,
        bumpy: c.bumpy[r] != 0,
    };
    let d_h = (c.d_h_valid[r] != 0).then_some(c.d_h[r]);
    reward
        .compute_with_distance(&goal, action, events, d_h)
        .total
}

/// Every offline transition of `data` (see the module docs), features from
/// `encoder` in eval mode on the plain version of `device`, in batches of
/// `config.encoder_batch`; rewards from `reward` (when
/// `config.recompute_reward`). `progress(done, total)` is called after each
/// batch.
///
/// # Errors
///
/// [`LearnError::InvalidConfig`] for an invalid config;
/// [`LearnError::InvalidObservation`] if the frames do not fit the encoder.
pub fn offline_transitions(
    data: &LoadedDataset,
    encoder: &Encoder,
    config: &OfflineTransitionConfig,
    reward: &OnlineReward,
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
                reward: if config.recompute_reward {
                    offline_reward(data, reward, pick.row, pick.goal_row)
                } else {
                    c.reward[r]
                },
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
