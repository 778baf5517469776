//! PedNet, the pedestrian dynamics model of SACSoN (SPEC S6.3).
//!
//! Predicts a tracked pedestrian's next [`HORIZON`] positions from its past
//! track, the robot's past poses and the robot's planned future poses, all in
//! the current robot frame:
//!
//! ```text
//! code = MLP_enc([ped_past (8 x 2) ‖ robot_past (8 x 3)])                -> 32
//! vel  = v_max * tanh(MLP_dec([code ‖ robot_future (8 x 3) ‖ present]))  -> 8 x 2
//! p_{t+j} = p_t + dt * sum_{i<=j} vel_i                                  (j = 1..8)
//! ```
//!
//! `p_t` is the newest slot of the track (for a track that missed the current
//! step the padding holds its last seen position, see
//! [`selfi_nav::pedestrian_tracks`]). Both MLPs have two hidden ReLU layers;
//! the code is linear. Velocities are bounded to `max_speed` (1.5 m/s), so a
//! prediction can never jump.
//!
//! `present` is `1` when `robot_future` is the robot's plan and `0` when the
//! robot's future is removed (then `robot_future` is all zeros). The flag is
//! what tells "no robot" apart from "the robot stands still at its current
//! pose": without it, the counterfactual of `r^ped` (an all-zero future)
//! would be exactly the prediction for a stopped robot, and the perturbation
//! term would reward stopping. Training drops the future (flag `0`) for a
//! fraction of the samples, so the flag-`0` prediction is the pedestrian's
//! average behaviour (see [`crate::pretrain`]'s PedNet dropout).

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use selfi_core::constants::{CONTROL_DT, HORIZON, TRACK_LENGTH};
use serde::{Deserialize, Serialize};

use crate::objective::objective_error::{ObjectiveError, check_config, check_shape};
use crate::seeded_init::reseed;

/// Width of the encoder input: pedestrian track (8 x 2) ‖ robot past (8 x 3).
pub const PEDNET_ENCODER_INPUT: usize = TRACK_LENGTH * 2 + TRACK_LENGTH * 3;

/// Architecture of PedNet.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PedNetConfig {
    /// Size of the code that summarises the past (default: `32`, SACSoN).
    pub code_size: usize,
    /// Width of the two hidden layers of each MLP (default: `64`).
    pub hidden_size: usize,
    /// Bound of the predicted speed per axis, `v_max` (default: `1.5` m/s).
    pub max_speed: f32,
    /// Time between two predicted steps (default: [`CONTROL_DT`] = `1/3` s).
    pub dt: f32,
}

impl Default for PedNetConfig {
    fn default() -> Self {
        Self {
            code_size: 32,
            hidden_size: 64,
            max_speed: 1.5,
            dt: CONTROL_DT,
        }
    }
}

impl PedNetConfig {
    /// Check that the sizes are non-zero and `max_speed`, `dt` positive.
    pub fn validate(&self) -> Result<(), ObjectiveError> {
        check_config(
            self.code_size >= 1,
            "PedNetConfig.code_size",
            self.code_size,
            "must be at least 1",
        )?;
        check_config(
            self.hidden_size >= 1,
            "PedNetConfig.hidden_size",
            self.hidden_size,
            "must be at least 1",
        )?;
        check_config(
            self.max_speed.is_finite() && self.max_speed > 0.0,
            "PedNetConfig.max_speed",
            self.max_speed,
            "must be a positive speed (m/s)",
        )?;
        check_config(
            self.dt.is_finite() && self.dt > 0.0,
            "PedNetConfig.dt",
            self.dt,
            "must be a positive number of seconds",
        )
    }

    /// Build the network on `device`, its weights drawn from `seed`
    /// (bitwise reproducible, see [`crate::seeded_init`]).
    pub fn init(&self, device: &Device, seed: u64) -> Result<PedNet, ObjectiveError> {
        self.validate()?;
        let h = self.hidden_size;
        let decoder_input = self.code_size + HORIZON * 3 + 1;
        let net = PedNet {
            encoder_1: LinearConfig::new(PEDNET_ENCODER_INPUT, h).init(device),
            encoder_2: LinearConfig::new(h, h).init(device),
            encoder_code: LinearConfig::new(h, self.code_size).init(device),
            decoder_1: LinearConfig::new(decoder_input, h).init(device),
            decoder_2: LinearConfig::new(h, h).init(device),
            decoder_velocity: LinearConfig::new(h, HORIZON * 2).init(device),
            max_speed: self.max_speed,
            dt: self.dt,
        };
        Ok(reseed(net, seed))
    }
}

/// The PedNet module (see the module documentation).
#[derive(Module, Debug)]
pub struct PedNet {
    /// Encoder layer 1: `40 -> hidden`, ReLU.
    pub encoder_1: Linear,
    /// Encoder layer 2: `hidden -> hidden`, ReLU.
    pub encoder_2: Linear,
    /// Encoder output: `hidden -> code` (linear).
    pub encoder_code: Linear,
    /// Decoder layer 1: `code + 24 + 1 -> hidden`, ReLU.
    pub decoder_1: Linear,
    /// Decoder layer 2: `hidden -> hidden`, ReLU.
    pub decoder_2: Linear,
    /// Decoder output: `hidden -> 16` velocities, `v_max * tanh`.
    pub decoder_velocity: Linear,
    /// Speed bound per axis (m/s).
    pub max_speed: f32,
    /// Step duration (s).
    pub dt: f32,
}

impl PedNet {
    /// The 32-d code of each pedestrian's past (and the robot's past).
    ///
    /// # Shapes
    ///
    /// - `ped_past`: `[N, 8, 2]` pedestrian positions `t-7..t` (m), oldest first.
    /// - `robot_past`: `[N, 8, 3]` robot poses `t-7..t` `(x, y, theta)`.
    /// - returns: `[N, code_size]`.
    pub fn encode(&self, ped_past: Tensor<3>, robot_past: Tensor<3>) -> Tensor<2> {
        let n = ped_past.dims()[0];
        let input = Tensor::cat(
            vec![
                ped_past.reshape([n, TRACK_LENGTH * 2]),
                robot_past.reshape([n, TRACK_LENGTH * 3]),
            ],
            1,
        );
        let x = relu(self.encoder_1.forward(input));
        let x = relu(self.encoder_2.forward(x));
        self.encoder_code.forward(x)
    }

    /// Predicted pedestrian positions at `t+1..t+8` given the robot's
    /// planned future (`present = 1` for every row).
    ///
    /// # Shapes
    ///
    /// - `ped_past`: `[N, 8, 2]` pedestrian positions `t-7..t` (m), current
    ///   robot frame, oldest first.
    /// - `robot_past`: `[N, 8, 3]` robot poses `t-7..t` `(x, y, theta)` (m, rad).
    /// - `robot_future`: `[N, 8, 3]` planned robot poses `t+1..t+8`.
    /// - returns: `[N, 8, 2]` positions (m), current robot frame.
    ///
    /// Shapes are debug-asserted; use [`PedNet::check_inputs`] first where
    /// they come from outside.
    pub fn forward(
        &self,
        ped_past: Tensor<3>,
        robot_past: Tensor<3>,
        robot_future: Tensor<3>,
    ) -> Tensor<3> {
        let n = ped_past.dims()[0];
        let present = Tensor::<2>::ones([n, 1], &ped_past.device());
        self.forward_with_presence(ped_past, robot_past, robot_future, present)
    }

    /// Predicted positions without the robot's future: `robot_future` all
    /// zeros and `present = 0` (the counterfactual of `r^ped`).
    ///
    /// # Shapes
    ///
    /// As [`PedNet::forward`] without `robot_future`.
    pub fn forward_without_robot(&self, ped_past: Tensor<3>, robot_past: Tensor<3>) -> Tensor<3> {
        let n = ped_past.dims()[0];
        let device = ped_past.device();
        self.forward_with_presence(
            ped_past,
            robot_past,
            Tensor::zeros([n, HORIZON, 3], &device),
            Tensor::zeros([n, 1], &device),
        )
    }

    /// Predicted positions with a per-row presence flag.
    ///
    /// # Shapes
    ///
    /// As [`PedNet::forward`], plus `present`: `[N, 1]`, `1.0` where
    /// `robot_future` is the plan, `0.0` where it is removed (zeros).
    pub fn forward_with_presence(
        &self,
        ped_past: Tensor<3>,
        robot_past: Tensor<3>,
        robot_future: Tensor<3>,
        present: Tensor<2>,
    ) -> Tensor<3> {
        debug_assert!(
            Self::check_inputs(&ped_past, &robot_past, &robot_future).is_ok(),
            "PedNet::forward: {:?}",
            Self::check_inputs(&ped_past, &robot_past, &robot_future)
        );
        let n = ped_past.dims()[0];
        debug_assert_eq!(present.dims(), [n, 1], "PedNet::forward: present");
        let last = ped_past.clone().narrow(1, TRACK_LENGTH - 1, 1);
        let code = self.encode(ped_past, robot_past);
        let input = Tensor::cat(
            vec![code, robot_future.reshape([n, HORIZON * 3]), present],
            1,
        );
        let x = relu(self.decoder_1.forward(input));
        let x = relu(self.decoder_2.forward(x));
        let velocity = self
            .decoder_velocity
            .forward(x)
            .tanh()
            .mul_scalar(self.max_speed)
            .reshape([n, HORIZON, 2]);
        velocity.mul_scalar(self.dt).cumsum(1) + last
    }

    /// Check the shapes expected by [`PedNet::forward`].
    pub fn check_inputs(
        ped_past: &Tensor<3>,
        robot_past: &Tensor<3>,
        robot_future: &Tensor<3>,
    ) -> Result<(), ObjectiveError> {
        let n = Some(ped_past.dims()[0]);
        check_shape(
            "ped_past",
            &ped_past.dims(),
            &[n, Some(TRACK_LENGTH), Some(2)],
        )?;
        check_shape(
            "robot_past",
            &robot_past.dims(),
            &[n, Some(TRACK_LENGTH), Some(3)],
        )?;
        check_shape(
            "robot_future",
            &robot_future.dims(),
            &[n, Some(HORIZON), Some(3)],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::cpu_device;
    use burn::tensor::TensorData;

    fn inputs(n: usize, device: &Device) -> (Tensor<3>, Tensor<3>, Tensor<3>) {
        let ped: Vec<f32> = (0..n * 16).map(|i| (i % 16) as f32 * 0.1).collect();
        let rp: Vec<f32> = (0..n * 24).map(|i| (i % 24) as f32 * -0.05).collect();
        let rf: Vec<f32> = (0..n * 24).map(|i| (i % 24) as f32 * 0.05).collect();
        (
            Tensor::from_data(TensorData::new(ped, [n, 8, 2]), device),
            Tensor::from_data(TensorData::new(rp, [n, 8, 3]), device),
            Tensor::from_data(TensorData::new(rf, [n, 8, 3]), device),
        )
    }

    #[test]
    fn predictions_start_at_the_last_position_and_respect_the_speed_bound() {
        let device = cpu_device();
        let net = PedNetConfig::default().init(&device, 3).unwrap();
        let (ped, rp, rf) = inputs(4, &device);
        let last = ped
            .clone()
            .narrow(1, 7, 1)
            .try_into_vec_as::<f32>()
            .unwrap();
        let out = net.forward(ped, rp, rf);
        assert_eq!(out.dims(), [4, 8, 2]);
        let p = out.try_into_vec_as::<f32>().unwrap();
        let step_bound = 1.5 * CONTROL_DT + 1e-5;
        for n in 0..4 {
            let mut prev = [last[n * 2], last[n * 2 + 1]];
            for j in 0..8 {
                let o = (n * 8 + j) * 2;
                assert!((p[o] - prev[0]).abs() <= step_bound);
                assert!((p[o + 1] - prev[1]).abs() <= step_bound);
                prev = [p[o], p[o + 1]];
            }
        }
    }

    #[test]
    fn same_seed_same_network() {
        let device = cpu_device();
        let (ped, rp, rf) = inputs(2, &device);
        let a = PedNetConfig::default().init(&device, 11).unwrap();
        let b = PedNetConfig::default().init(&device, 11).unwrap();
        let c = PedNetConfig::default().init(&device, 12).unwrap();
        let pa = a.forward(ped.clone(), rp.clone(), rf.clone()).into_data();
        let pb = b.forward(ped.clone(), rp.clone(), rf.clone()).into_data();
        let pc = c.forward(ped, rp, rf).into_data();
        assert_eq!(pa, pb);
        assert_ne!(pa, pc);
    }

    #[test]
    fn input_shapes_are_checked() {
        let device = cpu_device();
        let (ped, rp, _) = inputs(2, &device);
        let bad_future = Tensor::<3>::zeros([2, 7, 3], &device);
        assert!(matches!(
            PedNet::check_inputs(&ped, &rp, &bad_future),
            Err(ObjectiveError::Shape {
                tensor: "robot_future",
                ..
            })
        ));
        let bad = PedNetConfig {
            max_speed: 0.0,
            ..PedNetConfig::default()
        };
        assert!(bad.init(&device, 0).is_err());
    }
}
