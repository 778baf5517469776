//! Unicycle kinematics used to turn an action sequence into virtual poses.
//!
//! This is the motion model of the paper's model-based objective (S6: "virtual
//! poses `p_1..p_8` come from integrating `tau` with the unicycle model, dt =
//! 1/3 s, 3 sub-steps per action") and of the sampling planner's primitives
//! (S9.1). Any differentiable re-implementation (the objective `J` in the
//! learning crate) must use the same scheme, stated in [`UnicycleModel::step`].

use nalgebra::{Isometry2, Vector2};
use selfi_core::constants::CONTROL_DT;
use selfi_core::{Action, Pose2};
use serde::{Deserialize, Serialize};

use crate::error::{NavError, check};

/// Parameters of the integration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UnicycleConfig {
    /// Duration each action is held (default: [`CONTROL_DT`] = `1/3` s).
    pub dt: f32,
    /// Explicit-Euler sub-steps per action (default: `3`, i.e. `1/9` s each).
    pub substeps: usize,
}

impl Default for UnicycleConfig {
    fn default() -> Self {
        Self {
            dt: CONTROL_DT,
            substeps: 3,
        }
    }
}

impl UnicycleConfig {
    /// Check that `dt` is positive and finite and `substeps >= 1`.
    pub fn validate(&self) -> Result<(), NavError> {
        check(
            self.dt.is_finite() && self.dt > 0.0,
            "UnicycleConfig.dt",
            self.dt,
            "must be a positive number of seconds",
        )?;
        check(
            self.substeps >= 1,
            "UnicycleConfig.substeps",
            self.substeps,
            "must be at least 1",
        )
    }
}

/// The unicycle model with a validated configuration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UnicycleModel {
    config: UnicycleConfig,
}

impl UnicycleModel {
    /// Build the model, validating the configuration.
    pub fn new(config: UnicycleConfig) -> Result<Self, NavError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &UnicycleConfig {
        &self.config
    }

    /// Pose after holding `action` for one control period `dt` from `pose`.
    ///
    /// Scheme (explicit Euler, `h = dt / substeps`, repeated `substeps` times):
    /// `x += v h cos(theta); y += v h sin(theta); theta += omega h`, written as
    /// the SE(2) composition `pose = pose * Isometry2::new([v h, 0], omega h)`
    /// (advance along the current heading, then turn).
    pub fn step(&self, pose: &Pose2, action: Action) -> Pose2 {
        let h = self.config.dt / self.config.substeps as f32;
        let increment = Isometry2::new(Vector2::new(action.v * h, 0.0), action.omega * h);
        let mut p = *pose;
        for _ in 0..self.config.substeps {
            p *= increment;
        }
        p
    }

    /// Integrate an action sequence from `start`.
    ///
    /// Returns the virtual poses `p_1..p_n` (one per action, in the frame of
    /// `start`'s parent); `start` itself (`p_0`) is not included.
    pub fn integrate(&self, start: &Pose2, actions: &[Action]) -> Vec<Pose2> {
        let mut out = Vec::with_capacity(actions.len());
        let mut p = *start;
        for &a in actions {
            p = self.step(&p, a);
            out.push(p);
        }
        out
    }

    /// Poses `p_1..p_N` of a constant command held for `N` control periods,
    /// starting at the identity (robot frame): a motion primitive.
    pub fn primitive<const N: usize>(&self, action: Action) -> [Pose2; N] {
        let mut out = [Pose2::identity(); N];
        let mut p = Pose2::identity();
        for slot in &mut out {
            p = self.step(&p, action);
            *slot = p;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use selfi_core::pose::wrap_angle;
    use selfi_core::{pose_from_xyt, pose_theta};

    fn close(a: &Pose2, b: &Pose2, tol_xy: f32, tol_theta: f32) -> bool {
        (a.translation.vector - b.translation.vector).norm() <= tol_xy
            && wrap_angle(pose_theta(a) - pose_theta(b)).abs() <= tol_theta
    }

    fn arb_pose() -> impl Strategy<Value = Pose2> {
        (-20.0f32..20.0, -20.0f32..20.0, -3.1f32..3.1).prop_map(|(x, y, t)| pose_from_xyt(x, y, t))
    }

    fn arb_action() -> impl Strategy<Value = Action> {
        (0.0f32..0.5, -1.0f32..1.0).prop_map(|(v, w)| Action::new(v, w))
    }

    proptest! {
        #[test]
        fn zero_command_keeps_pose(start in arb_pose(), n in 1usize..20) {
            let m = UnicycleModel::default();
            let poses = m.integrate(&start, &vec![Action::STOP; n]);
            prop_assert_eq!(poses.len(), n);
            for p in &poses {
                prop_assert!(close(p, &start, 1e-6, 1e-6));
            }
        }

        #[test]
        fn straight_line_length_is_v_times_t(start in arb_pose(), v in 0.0f32..0.5, n in 1usize..20) {
            let m = UnicycleModel::default();
            let poses = m.integrate(&start, &vec![Action::new(v, 0.0); n]);
            let end = poses.last().unwrap();
            let travelled = (end.translation.vector - start.translation.vector).norm();
            prop_assert!((travelled - v * n as f32 * CONTROL_DT).abs() < 1e-4);
            prop_assert!(wrap_angle(pose_theta(end) - pose_theta(&start)).abs() < 1e-5);
            // Along the start heading, not sideways.
            let local = start.inv_mul(end);
            prop_assert!(local.translation.y.abs() < 1e-4);
        }

        #[test]
        fn pure_rotation_keeps_position(start in arb_pose(), w in -1.0f32..1.0, n in 1usize..20) {
            let m = UnicycleModel::default();
            let poses = m.integrate(&start, &vec![Action::new(0.0, w); n]);
            let end = poses.last().unwrap();
            prop_assert!((end.translation.vector - start.translation.vector).norm() < 1e-6);
            let expected = wrap_angle(pose_theta(&start) + w * n as f32 * CONTROL_DT);
            prop_assert!(wrap_angle(pose_theta(end) - expected).abs() < 1e-4);
        }

        #[test]
        fn two_halves_compose_to_the_whole(
            start in arb_pose(),
            actions in proptest::collection::vec(arb_action(), 2..16),
            split in 0usize..16,
        ) {
            let m = UnicycleModel::default();
            let k = split % actions.len();
            let whole = m.integrate(&start, &actions);
            let first = m.integrate(&start, &actions[..k]);
            let mid = first.last().copied().unwrap_or(start);
            let second = m.integrate(&mid, &actions[k..]);
            let joined: Vec<Pose2> = first.into_iter().chain(second).collect();
            prop_assert_eq!(joined.len(), whole.len());
            for (a, b) in joined.iter().zip(&whole) {
                prop_assert!(close(a, b, 1e-4, 1e-5));
            }
        }

        #[test]
        fn integration_is_frame_invariant(
            start in arb_pose(),
            actions in proptest::collection::vec(arb_action(), 1..16),
        ) {
            let m = UnicycleModel::default();
            let global = m.integrate(&start, &actions);
            let local = m.integrate(&Pose2::identity(), &actions);
            for (g, l) in global.iter().zip(&local) {
                prop_assert!(close(g, &(start * l), 1e-3, 1e-4));
            }
        }

        #[test]
        fn poses_stay_finite_over_long_sequences(
            actions in proptest::collection::vec(arb_action(), 300..400),
        ) {
            let m = UnicycleModel::default();
            for p in m.integrate(&Pose2::identity(), &actions) {
                prop_assert!(p.translation.vector.iter().all(|c| c.is_finite()));
                prop_assert!(pose_theta(&p).is_finite());
            }
        }
    }

    #[test]
    fn one_step_matches_hand_computed_euler() {
        // v = 0.3 m/s, omega = 0.9 rad/s, h = 1/9 s: each sub-step advances
        // 0.3/9 m along the heading, then turns 0.1 rad.
        let m = UnicycleModel::default();
        let p = m.step(&Pose2::identity(), Action::new(0.3, 0.9));
        let d = 0.3 / 9.0;
        let x = d * (1.0 + 0.1f32.cos() + 0.2f32.cos());
        let y = d * (0.1f32.sin() + 0.2f32.sin());
        assert_relative_eq!(p.translation.x, x, epsilon = 1e-6);
        assert_relative_eq!(p.translation.y, y, epsilon = 1e-6);
        assert_relative_eq!(pose_theta(&p), 0.3, epsilon = 1e-6);
    }

    #[test]
    fn primitive_matches_integrate() {
        let m = UnicycleModel::default();
        let a = Action::new(0.5, -0.6);
        let prim: [Pose2; 8] = m.primitive(a);
        let seq = m.integrate(&Pose2::identity(), &[a; 8]);
        assert_eq!(prim.to_vec(), seq);
        // 8 steps at 0.5 m/s of 1/3 s: 1.333 m of path, turned -1.6 rad.
        assert_relative_eq!(pose_theta(&prim[7]), -1.6, epsilon = 1e-5);
    }

    #[test]
    fn validate_names_the_field() {
        let bad = UnicycleConfig {
            substeps: 0,
            ..UnicycleConfig::default()
        };
        match bad.validate() {
            Err(NavError::InvalidConfig { field, .. }) => {
                assert_eq!(field, "UnicycleConfig.substeps")
            }
            other => panic!("unexpected {other:?}"),
        }
        let bad_dt = UnicycleConfig {
            dt: -1.0,
            ..UnicycleConfig::default()
        };
        assert!(UnicycleModel::new(bad_dt).is_err());
        assert!(UnicycleConfig::default().validate().is_ok());
    }
}
