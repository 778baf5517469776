//! [`PedNetPredictor`]: PedNet behind [`selfi_nav::PedestrianPredictor`], so
//! the sampling planner (S9.1) and anything else in the navigation stack can
//! use the learned pedestrian model instead of constant velocity.

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use nalgebra::Vector2;
use selfi_core::constants::{HORIZON, TRACK_LENGTH};
use selfi_core::{Pose2, pose_theta};
use selfi_nav::{PedestrianPredictor, PedestrianTrack};

use crate::pednet::PedNet;

/// PedNet in inference mode on a plain (non-autodiff) device.
#[derive(Debug, Clone)]
pub struct PedNetPredictor {
    net: PedNet,
    device: Device,
}

impl PedNetPredictor {
    /// Wrap a (trained) PedNet; it is moved to `device` without autodiff.
    pub fn new(net: PedNet, device: &Device) -> Self {
        let device = device.clone().without_autodiff();
        Self {
            net: net.valid().to_device(&device),
            device,
        }
    }

    /// The wrapped network.
    pub fn net(&self) -> &PedNet {
        &self.net
    }
}

/// Exactly `len` poses as `(x, y, theta)`: the last `len` of `poses`, or,
/// when there are fewer, `poses` with the first one repeated in front
/// (`pad_front`) or the last one repeated behind. No poses: all zeros.
fn pose_rows(poses: &[Pose2], len: usize, pad_front: bool) -> Vec<[f32; 3]> {
    let rows: Vec<[f32; 3]> = poses
        .iter()
        .skip(poses.len().saturating_sub(len))
        .map(|p| [p.translation.x, p.translation.y, pose_theta(p)])
        .collect();
    let missing = len - rows.len();
    if missing == 0 {
        return rows;
    }
    if pad_front {
        let first = rows.first().copied().unwrap_or([0.0; 3]);
        std::iter::repeat_n(first, missing).chain(rows).collect()
    } else {
        let last = rows.last().copied().unwrap_or([0.0; 3]);
        rows.into_iter()
            .chain(std::iter::repeat_n(last, missing))
            .collect()
    }
}

impl PedestrianPredictor for PedNetPredictor {
    /// Runs PedNet on all tracks in one batch.
    ///
    /// `robot_past` should hold the 8 poses `t-7..t`; a shorter history is
    /// padded with its oldest pose in front (as the track buffer does), a
    /// longer one uses its last 8. `robot_future` should hold the 8 planned
    /// poses; a shorter plan holds its last pose, and an empty one means the
    /// robot's future is removed (presence flag `0`).
    fn predict(
        &self,
        tracks: &[PedestrianTrack],
        robot_past: &[Pose2],
        robot_future: &[Pose2],
    ) -> Vec<[Vector2<f32>; HORIZON]> {
        if tracks.is_empty() {
            return Vec::new();
        }
        let n = tracks.len();
        let past = pose_rows(robot_past, TRACK_LENGTH, true);
        let future = pose_rows(robot_future, HORIZON, false);
        let mut ped = Vec::<f32>::with_capacity(n * TRACK_LENGTH * 2);
        let mut rp = Vec::<f32>::with_capacity(n * TRACK_LENGTH * 3);
        let mut rf = Vec::<f32>::with_capacity(n * HORIZON * 3);
        for track in tracks {
            ped.extend(track.positions.iter().flat_map(|p| [p.x, p.y]));
            rp.extend(past.iter().flatten());
            rf.extend(future.iter().flatten());
        }
        let d = &self.device;
        let present = if robot_future.is_empty() { 0.0 } else { 1.0 };
        let out = self.net.forward_with_presence(
            Tensor::from_data(TensorData::new(ped, [n, TRACK_LENGTH, 2]), d),
            Tensor::from_data(TensorData::new(rp, [n, TRACK_LENGTH, 3]), d),
            Tensor::from_data(TensorData::new(rf, [n, HORIZON, 3]), d),
            Tensor::full([n, 1], present, d),
        );
        let values = out
            .try_into_vec_as::<f32>()
            .unwrap_or_else(|_| vec![0.0; n * HORIZON * 2]);
        (0..n)
            .map(|k| {
                std::array::from_fn(|j| {
                    let o = (k * HORIZON + j) * 2;
                    Vector2::new(values[o], values[o + 1])
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::{cpu_device, cpu_training_device};
    use crate::pednet::PedNetConfig;
    use selfi_core::pose_from_xyt;
    use selfi_nav::{SamplingPlanner, SamplingPlannerConfig};

    fn walker(id: u32, x0: f32) -> PedestrianTrack {
        PedestrianTrack {
            id,
            positions: std::array::from_fn(|k| Vector2::new(x0, -2.0 + 0.3 * k as f32)),
            valid: [true; TRACK_LENGTH],
            steps_since_seen: 0,
        }
    }

    #[test]
    fn matches_a_direct_forward_pass() {
        let device = cpu_device();
        let net = PedNetConfig::default().init(&device, 5).unwrap();
        let predictor = PedNetPredictor::new(net.clone(), &device);
        let tracks = [walker(1, 2.0), walker(2, -1.0)];
        let past: Vec<Pose2> = (0..8)
            .map(|k| pose_from_xyt(-0.1 * (7 - k) as f32, 0.0, 0.0))
            .collect();
        let future: Vec<Pose2> = (1..=8)
            .map(|k| pose_from_xyt(0.1 * k as f32, 0.0, 0.05 * k as f32))
            .collect();
        let got = predictor.predict(&tracks, &past, &future);
        assert_eq!(got.len(), 2);
        // Direct forward for the second track.
        let ped: Vec<f32> = tracks[1]
            .positions
            .iter()
            .flat_map(|p| [p.x, p.y])
            .collect();
        let rp: Vec<f32> = pose_rows(&past, 8, true).into_iter().flatten().collect();
        let rf: Vec<f32> = pose_rows(&future, 8, false).into_iter().flatten().collect();
        let direct = net
            .forward(
                Tensor::from_data(TensorData::new(ped, [1, 8, 2]), &device),
                Tensor::from_data(TensorData::new(rp, [1, 8, 3]), &device),
                Tensor::from_data(TensorData::new(rf, [1, 8, 3]), &device),
            )
            .try_into_vec_as::<f32>()
            .unwrap();
        for j in 0..HORIZON {
            assert!((got[1][j].x - direct[j * 2]).abs() < 1e-6);
            assert!((got[1][j].y - direct[j * 2 + 1]).abs() < 1e-6);
        }
        assert!(predictor.predict(&[], &past, &future).is_empty());
    }

    #[test]
    fn short_histories_are_padded() {
        let a = pose_from_xyt(1.0, 2.0, 0.5);
        let b = pose_from_xyt(3.0, 4.0, -0.5);
        let front = pose_rows(&[a, b], 4, true);
        assert_eq!(front[0], front[2]);
        assert!((front[0][0] - 1.0).abs() < 1e-6 && (front[3][0] - 3.0).abs() < 1e-6);
        let back = pose_rows(&[a, b], 4, false);
        assert!((back[3][1] - 4.0).abs() < 1e-6 && (back[1][2] + 0.5).abs() < 1e-6);
        assert_eq!(pose_rows(&[], 3, false), vec![[0.0; 3]; 3]);
        let long: Vec<Pose2> = (0..10).map(|k| pose_from_xyt(k as f32, 0.0, 0.0)).collect();
        assert!((pose_rows(&long, 8, true)[0][0] - 2.0).abs() < 1e-6);
    }

    #[test]
    fn a_training_device_network_predicts_without_gradients() {
        let net = PedNetConfig::default()
            .init(&cpu_training_device(), 1)
            .unwrap();
        let predictor = PedNetPredictor::new(net, &cpu_training_device());
        let out = predictor.predict(&[walker(3, 1.0)], &[], &[]);
        assert!(out[0].iter().all(|p| p.x.is_finite() && p.y.is_finite()));
        assert!(!predictor.net().encoder_1.weight.val().is_autodiff());
    }

    #[test]
    fn the_sampling_planner_accepts_it() {
        let device = cpu_device();
        let net = PedNetConfig::default().init(&device, 2).unwrap();
        let planner = SamplingPlanner::with_predictor(
            SamplingPlannerConfig::default(),
            PedNetPredictor::new(net, &device),
        );
        assert!(planner.is_ok());
    }
}
