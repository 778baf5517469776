//! What `J_sacson` needs besides the plan `tau`: the local goal, the point
//! cloud, the pedestrian tracks, the robot's past poses and its previous
//! action — as batched tensors ([`ObjectiveInputs`]) or as one host-side
//! sample each ([`ObjectiveSample`]), with padding and masks.
//!
//! Everything is in the current robot frame (x forward, y left, m, rad).
//! Offline pre-training fills the cloud from the reconstruction, online
//! SELFI from the live estimate (SPEC S4.1); the objective does not care.

use burn::tensor::{Device, Tensor, TensorData};
use selfi_core::constants::TRACK_LENGTH;
use selfi_core::pose_theta;
use selfi_nav::ControlInput;

use crate::objective::objective_error::{ObjectiveError, check_shape};

/// Batched inputs of the objective.
///
/// # Shapes
///
/// - `goal_pose`: `[B, 3]` local goal `(x, y, theta)`.
/// - `point_cloud`: `[B, P, 2]` static-obstacle points; `point_mask`: `[B, P]`
///   (`1.0` real point, `0.0` padding).
/// - `ped_past`: `[B, K, 8, 2]` pedestrian tracks `t-7..t`, oldest first;
///   `ped_mask`: `[B, K]` (`1.0` tracked pedestrian, `0.0` padding).
/// - `robot_past`: `[B, 8, 3]` robot poses `t-7..t` (the last is the origin).
/// - `prev_action`: `[B, 2]` the previous executed `(v, omega)`.
#[derive(Debug, Clone)]
pub struct ObjectiveInputs {
    /// `[B, 3]` local goal pose.
    pub goal_pose: Tensor<2>,
    /// `[B, P, 2]` point cloud.
    pub point_cloud: Tensor<3>,
    /// `[B, P]` validity of each point.
    pub point_mask: Tensor<2>,
    /// `[B, K, 8, 2]` pedestrian tracks.
    pub ped_past: Tensor<4>,
    /// `[B, K]` validity of each pedestrian slot.
    pub ped_mask: Tensor<2>,
    /// `[B, 8, 3]` robot past poses.
    pub robot_past: Tensor<3>,
    /// `[B, 2]` previous executed action.
    pub prev_action: Tensor<2>,
}

impl ObjectiveInputs {
    /// Batch size `B`.
    pub fn batch_size(&self) -> usize {
        self.goal_pose.dims()[0]
    }

    /// Number of point slots `P`.
    pub fn point_slots(&self) -> usize {
        self.point_cloud.dims()[1]
    }

    /// Number of pedestrian slots `K`.
    pub fn pedestrian_slots(&self) -> usize {
        self.ped_past.dims()[1]
    }

    /// Check that the shapes agree with each other and with batch size `batch`.
    pub fn check(&self, batch: usize) -> Result<(), ObjectiveError> {
        let b = Some(batch);
        let p = Some(self.point_slots());
        let k = Some(self.pedestrian_slots());
        let l = Some(TRACK_LENGTH);
        check_shape("goal_pose", &self.goal_pose.dims(), &[b, Some(3)])?;
        check_shape("point_cloud", &self.point_cloud.dims(), &[b, p, Some(2)])?;
        check_shape("point_mask", &self.point_mask.dims(), &[b, p])?;
        check_shape("ped_past", &self.ped_past.dims(), &[b, k, l, Some(2)])?;
        check_shape("ped_mask", &self.ped_mask.dims(), &[b, k])?;
        check_shape("robot_past", &self.robot_past.dims(), &[b, l, Some(3)])?;
        check_shape("prev_action", &self.prev_action.dims(), &[b, Some(2)])
    }

    /// Batch host-side samples, padding clouds and pedestrian lists to the
    /// largest in the batch (`P` or `K` is `0` when no sample has any; the
    /// objective then skips that term).
    pub fn from_samples(
        samples: &[ObjectiveSample],
        device: &Device,
    ) -> Result<Self, ObjectiveError> {
        if samples.is_empty() {
            return Err(ObjectiveError::NotEnoughSamples {
                what: "ObjectiveInputs::from_samples",
                needed: 1,
                found: 0,
            });
        }
        let b = samples.len();
        let p = samples
            .iter()
            .map(|s| s.point_cloud.len())
            .max()
            .unwrap_or(0);
        let k = samples
            .iter()
            .map(|s| s.pedestrians.len())
            .max()
            .unwrap_or(0);
        let mut goal = Vec::with_capacity(b * 3);
        let mut cloud = vec![0.0f32; b * p * 2];
        let mut cloud_mask = vec![0.0f32; b * p];
        let mut peds = vec![0.0f32; b * k * TRACK_LENGTH * 2];
        let mut ped_mask = vec![0.0f32; b * k];
        let mut robot = Vec::<f32>::with_capacity(b * TRACK_LENGTH * 3);
        let mut prev = Vec::with_capacity(b * 2);
        for (i, s) in samples.iter().enumerate() {
            goal.extend(s.goal_pose);
            for (j, q) in s.point_cloud.iter().enumerate() {
                cloud[(i * p + j) * 2..(i * p + j) * 2 + 2].copy_from_slice(q);
                cloud_mask[i * p + j] = 1.0;
            }
            for (j, track) in s.pedestrians.iter().enumerate() {
                let o = (i * k + j) * TRACK_LENGTH * 2;
                for (slot, q) in track.iter().enumerate() {
                    peds[o + slot * 2..o + slot * 2 + 2].copy_from_slice(q);
                }
                ped_mask[i * k + j] = 1.0;
            }
            robot.extend(s.robot_past.iter().flatten());
            prev.extend(s.prev_action);
        }
        Ok(Self {
            goal_pose: Tensor::from_data(TensorData::new(goal, [b, 3]), device),
            point_cloud: Tensor::from_data(TensorData::new(cloud, [b, p, 2]), device),
            point_mask: Tensor::from_data(TensorData::new(cloud_mask, [b, p]), device),
            ped_past: Tensor::from_data(TensorData::new(peds, [b, k, TRACK_LENGTH, 2]), device),
            ped_mask: Tensor::from_data(TensorData::new(ped_mask, [b, k]), device),
            robot_past: Tensor::from_data(TensorData::new(robot, [b, TRACK_LENGTH, 3]), device),
            prev_action: Tensor::from_data(TensorData::new(prev, [b, 2]), device),
        })
    }
}

/// The objective's inputs for one state, host side (robot frame, m, rad).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ObjectiveSample {
    /// Local goal pose `(x, y, theta)`.
    pub goal_pose: [f32; 3],
    /// Static-obstacle points `(x, y)`.
    pub point_cloud: Vec<[f32; 2]>,
    /// Tracked pedestrians, each its positions `t-7..t`, oldest first.
    pub pedestrians: Vec<[[f32; 2]; TRACK_LENGTH]>,
    /// Robot poses `t-7..t` `(x, y, theta)`, oldest first (the last is the origin).
    pub robot_past: [[f32; 3]; TRACK_LENGTH],
    /// Previous executed action `(v, omega)`.
    pub prev_action: [f32; 2],
}

impl ObjectiveSample {
    /// The objective's inputs as the navigation stack estimates them at one
    /// step: estimated local goal, live point cloud, pedestrian tracks,
    /// robot past, previous action (what online SELFI evaluates J on).
    pub fn from_control_input(input: &ControlInput) -> Self {
        let g = &input.local_goal;
        Self {
            goal_pose: [g.translation.x, g.translation.y, pose_theta(g)],
            point_cloud: input.point_cloud.iter().map(|p| [p.x, p.y]).collect(),
            pedestrians: input
                .pedestrian_tracks
                .iter()
                .map(|t| t.positions.map(|p| [p.x, p.y]))
                .collect(),
            robot_past: input
                .robot_past
                .map(|p| [p.translation.x, p.translation.y, pose_theta(&p)]),
            prev_action: [input.previous_action.v, input.previous_action.omega],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::cpu_device;

    #[test]
    fn padding_and_masks() {
        let device = cpu_device();
        let a = ObjectiveSample {
            goal_pose: [1.0, 2.0, 0.5],
            point_cloud: vec![[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]],
            pedestrians: vec![[[4.0, 1.0]; TRACK_LENGTH]],
            ..ObjectiveSample::default()
        };
        let b = ObjectiveSample::default();
        let inputs = ObjectiveInputs::from_samples(&[a, b], &device).unwrap();
        inputs.check(2).unwrap();
        assert_eq!(inputs.point_slots(), 3);
        assert_eq!(inputs.pedestrian_slots(), 1);
        assert_eq!(
            inputs.point_mask.try_into_vec_as::<f32>().unwrap(),
            vec![1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
        );
        assert_eq!(
            inputs.ped_mask.try_into_vec_as::<f32>().unwrap(),
            vec![1.0, 0.0]
        );
        let peds = inputs.ped_past.try_into_vec_as::<f32>().unwrap();
        assert_eq!(&peds[..2], &[4.0, 1.0]);
        assert!(peds[16..].iter().all(|x| *x == 0.0));
        assert!(ObjectiveInputs::from_samples(&[], &device).is_err());
    }

    #[test]
    fn from_control_input_copies_the_estimates() {
        use nalgebra::Vector2;
        use selfi_core::{Action, CameraFrame, Observation, Pose2, pose_from_xyt};
        use selfi_nav::PedestrianTrack;
        let input = ControlInput {
            observation: Observation::empty(2),
            pose: Pose2::identity(),
            current_node: 0,
            goal_index: 1,
            goal_image: CameraFrame::black(2),
            local_goal: pose_from_xyt(2.0, -1.0, 0.5),
            point_cloud: vec![Vector2::new(1.0, 0.5)],
            pedestrian_tracks: vec![PedestrianTrack {
                id: 4,
                positions: std::array::from_fn(|k| Vector2::new(3.0, k as f32)),
                valid: [true; TRACK_LENGTH],
                steps_since_seen: 0,
            }],
            robot_past: std::array::from_fn(|k| pose_from_xyt(-0.1 * (7 - k) as f32, 0.0, 0.0)),
            previous_action: Action::new(0.3, -0.2),
            privileged: None,
        };
        let s = ObjectiveSample::from_control_input(&input);
        assert!((s.goal_pose[0] - 2.0).abs() < 1e-6 && (s.goal_pose[2] - 0.5).abs() < 1e-6);
        assert_eq!(s.point_cloud, vec![[1.0, 0.5]]);
        assert_eq!(s.pedestrians[0][5], [3.0, 5.0]);
        assert!((s.robot_past[0][0] + 0.7).abs() < 1e-6);
        assert_eq!(s.prev_action, [0.3, -0.2]);
    }

    #[test]
    fn mismatched_shapes_name_the_tensor() {
        let device = cpu_device();
        let mut inputs =
            ObjectiveInputs::from_samples(&[ObjectiveSample::default()], &device).unwrap();
        assert_eq!(inputs.point_slots(), 0);
        assert_eq!(inputs.pedestrian_slots(), 0);
        inputs.prev_action = Tensor::zeros([1, 3], &device);
        let err = inputs.check(1).unwrap_err();
        assert!(matches!(
            err,
            ObjectiveError::Shape {
                tensor: "prev_action",
                ..
            }
        ));
        assert!(inputs.check(2).is_err());
    }
}
