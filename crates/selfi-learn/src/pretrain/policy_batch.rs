//! A training batch for the policy: stacked images, previous actions, robot
//! radius, and what `J_sacson` (or the TD3+BC update) needs, built on the
//! host from [`HindsightPick`]s and moved to the device in one go.

use burn::tensor::{Device, Tensor, TensorData};
use selfi_core::constants::TRACK_LENGTH;
use selfi_core::pose::pose_xyt;
use selfi_data::{CLOUD_CAPACITY, TRACK_CAPACITY};

use crate::encoder::images_to_input;
use crate::objective::{ObjectiveInputs, ObjectiveSample};
use crate::observation_stack::{HISTORY_FRAMES, resample, stack_frames};
use crate::pretrain::batch_sampler::HindsightPick;
use crate::pretrain::loaded_dataset::LoadedDataset;
use crate::pretrain::pretrain_error::PretrainError;

/// Host-side batch (see the module docs).
#[derive(Debug, Clone)]
pub struct HostBatch {
    /// Image size `H` of `images`.
    pub size: usize,
    /// `B x 48 x H x H` bytes: `I_t, I_{t-1}, .., I_{t-6}, I_goal` per sample.
    pub images: Vec<u8>,
    /// `B x 2` previous executed action `(v, omega)`.
    pub prev_action: Vec<f32>,
    /// What J needs, one per sample (reconstruction cloud, SPEC S4.1).
    pub objective: Vec<ObjectiveSample>,
    /// `B x 2` executed action `a_t` (TD3+BC).
    pub action: Vec<f32>,
    /// `B` online reward `r_t` (TD3+BC).
    pub reward: Vec<f32>,
    /// `B` `1.0` where `t` terminated (no bootstrap), else `0.0`.
    pub terminated: Vec<f32>,
}

impl HostBatch {
    /// Batch size.
    pub fn len(&self) -> usize {
        self.reward.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }
}

/// Appends the stacked input of row `row` with goal row `goal` at size `size`.
fn push_stack(data: &LoadedDataset, row: usize, goal: usize, size: usize, out: &mut Vec<u8>) {
    let from = data.camera_size();
    let frame = |g: usize| -> std::borrow::Cow<'_, [u8]> {
        if from == size {
            std::borrow::Cow::Borrowed(data.frame(g))
        } else {
            std::borrow::Cow::Owned(resample(data.frame(g), from, size))
        }
    };
    let history: Vec<_> = (0..HISTORY_FRAMES).map(|j| frame(row - j)).collect();
    let refs: Vec<&[u8]> = history.iter().map(|f| f.as_ref()).collect();
    stack_frames(&refs, &frame(goal), out);
}

/// The objective inputs of row `t` with the hindsight goal `goal_row`.
pub fn objective_sample(data: &LoadedDataset, row: usize, goal_row: usize) -> ObjectiveSample {
    let (c, r) = data.locate(row);
    let count = (c.recon_cloud_count[r].max(0) as usize).min(CLOUD_CAPACITY);
    let cloud = &c.recon_cloud[r * CLOUD_CAPACITY * 2..][..count * 2];
    let tracks = (c.ped_track_count[r].max(0) as usize).min(TRACK_CAPACITY);
    let pedestrians = (0..tracks)
        .map(|k| {
            let o = (r * TRACK_CAPACITY + k) * TRACK_LENGTH * 2;
            std::array::from_fn(|j| [c.ped_tracks[o + 2 * j], c.ped_tracks[o + 2 * j + 1]])
        })
        .collect();
    let past = &c.robot_past[r * TRACK_LENGTH * 3..(r + 1) * TRACK_LENGTH * 3];
    ObjectiveSample {
        goal_pose: pose_xyt(&data.relative(row, goal_row)),
        point_cloud: cloud.chunks_exact(2).map(|p| [p[0], p[1]]).collect(),
        pedestrians,
        robot_past: std::array::from_fn(|j| [past[3 * j], past[3 * j + 1], past[3 * j + 2]]),
        prev_action: [c.prev_action[2 * r], c.prev_action[2 * r + 1]],
    }
}

/// Builds the host batch of `picks`, images at size `size`. With
/// `next_state`, every sample is followed by the sample of `t + 1` with the
/// same goal row (TD3+BC), so the batch holds `2 B` image stacks: rows
/// `0..B` the states, `B..2B` the next states.
pub fn host_batch(
    data: &LoadedDataset,
    picks: &[HindsightPick],
    size: usize,
    next_state: bool,
) -> HostBatch {
    let b = picks.len();
    let stacks = if next_state { 2 * b } else { b };
    let mut images = Vec::with_capacity(stacks * 48 * size * size);
    let mut batch = HostBatch {
        size,
        images: Vec::new(),
        prev_action: Vec::with_capacity(2 * b),
        objective: Vec::with_capacity(b),
        action: Vec::with_capacity(2 * b),
        reward: Vec::with_capacity(b),
        terminated: Vec::with_capacity(b),
    };
    for p in picks {
        push_stack(data, p.row, p.goal_row, size, &mut images);
        let (c, r) = data.locate(p.row);
        batch
            .prev_action
            .extend_from_slice(&c.prev_action[2 * r..2 * r + 2]);
        batch.action.extend_from_slice(&c.action[2 * r..2 * r + 2]);
        batch.reward.push(c.reward[r]);
        batch.terminated.push(f32::from(c.terminated[r]));
        batch
            .objective
            .push(objective_sample(data, p.row, p.goal_row));
    }
    if next_state {
        for p in picks {
            push_stack(
                data,
                p.row + 1,
                p.goal_row.max(p.row + 1),
                size,
                &mut images,
            );
        }
        for p in picks {
            // The previous action of t+1 is a_t.
            let (c, r) = data.locate(p.row);
            batch
                .prev_action
                .extend_from_slice(&c.action[2 * r..2 * r + 2]);
        }
    }
    batch.images = images;
    batch
}

/// The batch on a device.
///
/// # Shapes
///
/// - `images`: `[S, 48, H, H]` (`S = B`, or `2 B` with next states)
/// - `prev_action`: `[S, 2]`, `robot_radius`: `[S, 1]` (m)
/// - `action`: `[B, 1, 2]`, `reward`, `terminated`: `[B, 1]`
#[derive(Debug, Clone)]
pub struct DeviceBatch {
    /// Stacked images in `[0, 1]`.
    pub images: Tensor<4>,
    /// Previous executed actions.
    pub prev_action: Tensor<2>,
    /// Robot radius input.
    pub robot_radius: Tensor<2>,
    /// Executed actions `a_t` as single-step sequences.
    pub action: Tensor<3>,
    /// Online rewards.
    pub reward: Tensor<2>,
    /// Termination flags.
    pub terminated: Tensor<2>,
}

impl DeviceBatch {
    /// Uploads `batch` to `device`, with robot-radius input `radius` (m).
    ///
    /// # Errors
    ///
    /// [`PretrainError::Learn`] if the image bytes do not fit the size.
    pub fn new(batch: &HostBatch, radius: f32, device: &Device) -> Result<Self, PretrainError> {
        let b = batch.len();
        let s = batch.prev_action.len() / 2;
        let t2 = |v: &[f32], shape: [usize; 2]| {
            Tensor::<2>::from_data(TensorData::new(v.to_vec(), shape), device)
        };
        Ok(Self {
            images: images_to_input(&batch.images, s, batch.size, device)?,
            prev_action: t2(&batch.prev_action, [s, 2]),
            robot_radius: Tensor::<2>::ones([s, 1], device).mul_scalar(radius),
            action: Tensor::<3>::from_data(
                TensorData::new(batch.action.clone(), [b, 1, 2]),
                device,
            ),
            reward: t2(&batch.reward, [b, 1]),
            terminated: t2(&batch.terminated, [b, 1]),
        })
    }

    /// The objective's inputs of the batch.
    ///
    /// # Errors
    ///
    /// [`PretrainError::Objective`] on an empty batch.
    pub fn objective_inputs(
        batch: &HostBatch,
        device: &Device,
    ) -> Result<ObjectiveInputs, PretrainError> {
        Ok(ObjectiveInputs::from_samples(&batch.objective, device)?)
    }
}
