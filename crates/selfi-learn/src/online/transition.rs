//! One online transition as the robot streams it to the learner (SPEC S8,
//! S12), with the frozen encoder's features cached once per frame.
//!
//! The robot computes `g_phi(s_t)` when it acts, so the learner never runs
//! the encoder: a transition carries the feature of `s_t` and of `s_{t+1}`,
//! the executed plan `tau_t` (its first action with the exploration noise
//! that was actually sent), the online reward, the episode flags, and the
//! inputs of `J(s_t, .)` as the navigation stack estimated them (live point
//! cloud, tracks, local goal).

use selfi_core::constants::HORIZON;
use serde::{Deserialize, Serialize};

use crate::objective::ObjectiveSample;

/// Where a transition came from: the replay buffer keeps the two apart and
/// draws half of each batch from each (SPEC S8: 38 online + 38 offline).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TransitionSource {
    /// Driven on the robot during online training.
    Online,
    /// From the offline dataset (HuRoN-sim), features from the same frozen encoder.
    Offline,
}

/// `(s_t, tau_t, r_t, s_{t+1})` with cached features.
///
/// # Shapes
///
/// `features` and `next_features` are `[F]` (`F` = the encoder's feature
/// size, 512 for every preset); `plan` is `8 x (v, omega)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// Robot that produced it (`0` for the embedded simulator, fleets later).
    pub robot_id: u32,
    /// Episode (lap segment between interventions) counter on that robot.
    pub episode: u64,
    /// Control step index on that robot.
    pub step: u64,
    /// `g_phi(s_t)`.
    pub features: Vec<f32>,
    /// `g_phi(s_{t+1})`.
    pub next_features: Vec<f32>,
    /// Previous executed action `a_{t-1}` (actor input at `s_t`).
    pub prev_action: [f32; 2],
    /// Executed plan `tau_t`: the actor's sequence with the noised, clamped
    /// first action that was sent to the motors.
    pub plan: [[f32; 2]; HORIZON],
    /// Online reward `r_t = v . g_hat + C_s + C_d` (SPEC S8).
    pub reward: f32,
    /// The episode ended in a terminal state (no bootstrap from `s_{t+1}`).
    pub terminated: bool,
    /// The episode was cut (intervention, end of run): bootstrap still applies.
    pub truncated: bool,
    /// An intervention was triggered at this step or a teleoperator drove it.
    pub intervention: bool,
    /// Inputs of `J(s_t, .)` (local goal, live point cloud, tracks, robot past,
    /// previous action), as estimated on the robot.
    pub objective: ObjectiveSample,
    /// Online or offline.
    pub source: TransitionSource,
}

impl Transition {
    /// The first (executed) action `a_t`.
    pub fn action(&self) -> [f32; 2] {
        self.plan[0]
    }

    /// `1 - terminated`: whether the TD target bootstraps from `s_{t+1}`.
    /// Truncation (an intervention, the end of a lap) still bootstraps.
    pub fn bootstrap(&self) -> f32 {
        if self.terminated { 0.0 } else { 1.0 }
    }
}
