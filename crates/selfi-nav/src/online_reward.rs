//! SELFI's online reward (SPEC S8; paper Eqns. reward_1 and reward_2),
//! computed from the robot's own sensor estimates only:
//!
//! `r(s, a) = v_vec · g_hat + C_s + C_d`
//!
//! - **Progress** `v_vec · g_hat`, with `v_vec = [v, 0, omega]` the executed
//!   command and `g_hat = [x_g / d, y_g / d, w_theta * theta_g]` the goal
//!   direction, where `(x_g, y_g, theta_g)` is the *estimated* local goal pose
//!   (the goal node in the robot frame, `g = T^{-1} T_g`), `d = ||(x_g, y_g)||`
//!   and `theta_g` the goal node's heading relative to the robot, wrapped to
//!   `(-pi, pi]` rad. The position part is a unit vector, so `v * x_g / d` is
//!   the speed towards the goal (m/s, in `[-v, v]`); the heading part rewards
//!   turning towards the goal node's heading, `omega * theta_g` (rad^2/s,
//!   weight `w_theta`, `1` as in the paper). Closer than
//!   [`MIN_GOAL_DISTANCE`] the goal has no direction and the position part is
//!   zero. The mixed units are the paper's (the reward is a sum of a speed and
//!   an angular rate times an angle); the weight lets a user rebalance them.
//! - **Safety** `C_s = -C_c` if the bumper fired during the step (collision),
//!   else `-C_b` if the IMU reported a bumpy step, else `0`.
//! - **Social** `C_d = -C_h` if the estimated distance `d_h` from the robot
//!   centre to the nearest detected pedestrian centre is below `0.5 + r_r`
//!   (the intimate distance), else `0`; no detection means no penalty.
//!
//! **Which step.** The reward of a transition `(s_t, a_t, s_{t+1})` uses the
//! local goal of `s_t` (the goal the command was chosen for), the command
//! `a_t`, and the events and pedestrian detections of the observation of
//! `s_{t+1}` (what the command led to).

use selfi_core::constants::INTIMATE_DISTANCE;
use selfi_core::pose::wrap_angle;
use selfi_core::{Action, Events, PedestrianDetection, Pose2};
use serde::{Deserialize, Serialize};

use crate::error::{NavError, check};

/// Below this distance to the goal position (m) the position part of `g_hat`
/// is zero (its direction is undefined).
pub const MIN_GOAL_DISTANCE: f32 = 1e-3;

/// Constants of the online reward (paper values by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OnlineRewardConfig {
    /// `C_c`, penalty of a step with a collision (bumper) event (default: `0.3`).
    pub collision_penalty: f32,
    /// `C_b`, penalty of a bumpy step without collision (default: `0.3`).
    pub bumpy_penalty: f32,
    /// `C_h`, penalty when a pedestrian is within `intimate_distance`
    /// (default: `0.1`).
    pub intimate_penalty: f32,
    /// `0.5 + r_r`, intimate distance between robot and pedestrian centres
    /// (default: [`INTIMATE_DISTANCE`] = `1.0` m).
    pub intimate_distance: f32,
    /// `w_theta`, weight of the goal heading `theta_g` in `g_hat`
    /// (default: `1.0`, the paper's `g_hat = [x_g, y_g, theta_g]`; 1/s per rad).
    pub heading_weight: f32,
}

impl Default for OnlineRewardConfig {
    fn default() -> Self {
        Self {
            collision_penalty: 0.3,
            bumpy_penalty: 0.3,
            intimate_penalty: 0.1,
            intimate_distance: INTIMATE_DISTANCE,
            heading_weight: 1.0,
        }
    }
}

impl OnlineRewardConfig {
    /// Check that every constant is finite and non-negative; the error names
    /// the field.
    pub fn validate(&self) -> Result<(), NavError> {
        for (value, field) in [
            (
                self.collision_penalty,
                "OnlineRewardConfig.collision_penalty",
            ),
            (self.bumpy_penalty, "OnlineRewardConfig.bumpy_penalty"),
            (self.intimate_penalty, "OnlineRewardConfig.intimate_penalty"),
            (
                self.intimate_distance,
                "OnlineRewardConfig.intimate_distance",
            ),
            (self.heading_weight, "OnlineRewardConfig.heading_weight"),
        ] {
            check(
                value.is_finite() && value >= 0.0,
                field,
                value,
                "must be a finite, non-negative number",
            )?;
        }
        Ok(())
    }
}

/// The reward of one transition, term by term.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RewardTerms {
    /// `v_vec · g_hat` (see the module documentation).
    pub progress: f32,
    /// `C_s`: `-C_c`, `-C_b` or `0`.
    pub c_s: f32,
    /// `C_d`: `-C_h` or `0`.
    pub c_d: f32,
    /// `progress + c_s + c_d`.
    pub total: f32,
    /// Estimated distance from the robot centre to the nearest detected
    /// pedestrian centre (m); `None` when no pedestrian was detected.
    pub d_h: Option<f32>,
}

/// The online reward with validated constants.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OnlineReward {
    config: OnlineRewardConfig,
}

impl OnlineReward {
    /// The reward with `config`, validated.
    pub fn new(config: OnlineRewardConfig) -> Result<Self, NavError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The constants.
    pub fn config(&self) -> &OnlineRewardConfig {
        &self.config
    }

    /// `g_hat = [x_g / d, y_g / d, w_theta * theta_g]` of a local goal pose
    /// (robot frame); the position part is zero closer than
    /// [`MIN_GOAL_DISTANCE`].
    pub fn goal_direction(&self, local_goal: &Pose2) -> [f32; 3] {
        let p = local_goal.translation.vector;
        let d = p.norm();
        let theta = self.config.heading_weight * wrap_angle(local_goal.rotation.angle());
        if d < MIN_GOAL_DISTANCE || !d.is_finite() {
            [0.0, 0.0, theta]
        } else {
            [p.x / d, p.y / d, theta]
        }
    }

    /// The reward of executing `action` from a state whose estimated local
    /// goal is `local_goal`, given the `events` and pedestrian `detections`
    /// of the observation that followed.
    pub fn compute(
        &self,
        local_goal: &Pose2,
        action: Action,
        events: Events,
        detections: &[PedestrianDetection],
    ) -> RewardTerms {
        self.compute_with_distance(
            local_goal,
            action,
            events,
            nearest_pedestrian_distance(detections),
        )
    }

    /// [`OnlineReward::compute`] with `d_h` already known (`None`: no
    /// pedestrian detected): the one reward function of online rows (from
    /// the detections) and of offline dataset rows (from their recorded
    /// `d_h`, with the hindsight goal as `local_goal`).
    pub fn compute_with_distance(
        &self,
        local_goal: &Pose2,
        action: Action,
        events: Events,
        d_h: Option<f32>,
    ) -> RewardTerms {
        let g = self.goal_direction(local_goal);
        // v_vec = [v, 0, omega]: the lateral component is zero.
        let progress = action.v * g[0] + 0.0 * g[1] + action.omega * g[2];
        let c_s = if events.collision {
            -self.config.collision_penalty
        } else if events.bumpy {
            -self.config.bumpy_penalty
        } else {
            0.0
        };
        let d_h = d_h.filter(|d| d.is_finite());
        let c_d = match d_h {
            Some(d) if d < self.config.intimate_distance => -self.config.intimate_penalty,
            _ => 0.0,
        };
        RewardTerms {
            progress,
            c_s,
            c_d,
            total: progress + c_s + c_d,
            d_h,
        }
    }
}

/// `d_h`: distance from the robot centre to the nearest detected pedestrian
/// centre (m, robot frame); detections with non-finite positions are ignored,
/// `None` if nothing remains.
pub fn nearest_pedestrian_distance(detections: &[PedestrianDetection]) -> Option<f32> {
    detections
        .iter()
        .map(|d| d.position.norm())
        .filter(|d| d.is_finite())
        .min_by(f32::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Vector2;
    use selfi_core::pose_from_xyt;

    fn ped(id: u32, x: f32, y: f32) -> PedestrianDetection {
        PedestrianDetection {
            track_id: id,
            position: Vector2::new(x, y),
        }
    }

    fn reward() -> OnlineReward {
        OnlineReward::default()
    }

    #[test]
    fn straight_at_the_goal_earns_the_speed() {
        // Goal 2 m ahead, same heading: g_hat = [1, 0, 0]; r = 0.5 * 1.
        let r = reward().compute(
            &pose_from_xyt(2.0, 0.0, 0.0),
            Action::new(0.5, 0.0),
            Events::default(),
            &[],
        );
        assert_relative_eq!(r.progress, 0.5, epsilon = 1e-6);
        assert_eq!((r.c_s, r.c_d, r.d_h), (0.0, 0.0, None));
        assert_relative_eq!(r.total, 0.5, epsilon = 1e-6);
    }

    #[test]
    fn goal_position_is_normalised_and_heading_enters_with_omega() {
        // Goal at (3, 4) (d = 5), heading 0.5 rad: g_hat = [0.6, 0.8, 0.5].
        // v_vec = [0.4, 0, 0.2]: r = 0.4 * 0.6 + 0.2 * 0.5 = 0.34.
        let goal = pose_from_xyt(3.0, 4.0, 0.5);
        let g = reward().goal_direction(&goal);
        assert_relative_eq!(g[0], 0.6, epsilon = 1e-6);
        assert_relative_eq!(g[1], 0.8, epsilon = 1e-6);
        assert_relative_eq!(g[2], 0.5, epsilon = 1e-6);
        let r = reward().compute(&goal, Action::new(0.4, 0.2), Events::default(), &[]);
        assert_relative_eq!(r.progress, 0.34, epsilon = 1e-6);
        assert_relative_eq!(r.total, 0.34, epsilon = 1e-6);
    }

    #[test]
    fn driving_away_and_turning_away_is_negative() {
        // Goal behind-right at (-1, -1), heading -pi/2:
        // g_hat = [-1/sqrt2, -1/sqrt2, -pi/2]; v_vec = [0.3, 0, 0.5]:
        // r = -0.3 / sqrt2 - 0.5 * pi / 2.
        let r = reward().compute(
            &pose_from_xyt(-1.0, -1.0, -std::f32::consts::FRAC_PI_2),
            Action::new(0.3, 0.5),
            Events::default(),
            &[],
        );
        let expected = -0.3 / 2f32.sqrt() - 0.5 * std::f32::consts::FRAC_PI_2;
        assert_relative_eq!(r.progress, expected, epsilon = 1e-5);
    }

    #[test]
    fn heading_weight_scales_the_angular_term() {
        let cfg = OnlineRewardConfig {
            heading_weight: 0.25,
            ..OnlineRewardConfig::default()
        };
        let r = OnlineReward::new(cfg).unwrap().compute(
            &pose_from_xyt(1.0, 0.0, 0.8),
            Action::new(0.2, 1.0),
            Events::default(),
            &[],
        );
        // 0.2 * 1 + 1.0 * 0.25 * 0.8 = 0.4
        assert_relative_eq!(r.progress, 0.4, epsilon = 1e-6);
    }

    #[test]
    fn goal_at_the_robot_has_no_position_direction() {
        let g = reward().goal_direction(&pose_from_xyt(0.0, 0.0, 0.3));
        assert_eq!((g[0], g[1]), (0.0, 0.0));
        assert_relative_eq!(g[2], 0.3, epsilon = 1e-6);
        let r = reward().compute(
            &pose_from_xyt(0.0, 0.0, 0.0),
            Action::new(0.5, 0.0),
            Events::default(),
            &[],
        );
        assert_eq!(r.progress, 0.0);
    }

    #[test]
    fn collision_outranks_bumpy() {
        let goal = pose_from_xyt(1.0, 0.0, 0.0);
        let both = Events {
            collision: true,
            bumpy: true,
        };
        let bumpy = Events {
            collision: false,
            bumpy: true,
        };
        let cfg = OnlineRewardConfig {
            collision_penalty: 0.7,
            ..OnlineRewardConfig::default()
        };
        let r = OnlineReward::new(cfg).unwrap();
        // Collision: -C_c only (not -C_c - C_b); r = 0.2 - 0.7.
        let c = r.compute(&goal, Action::new(0.2, 0.0), both, &[]);
        assert_relative_eq!(c.c_s, -0.7);
        assert_relative_eq!(c.total, 0.2 - 0.7, epsilon = 1e-6);
        let b = r.compute(&goal, Action::new(0.2, 0.0), bumpy, &[]);
        assert_relative_eq!(b.c_s, -0.3);
        assert_relative_eq!(b.total, 0.2 - 0.3, epsilon = 1e-6);
    }

    #[test]
    fn intimate_distance_uses_the_nearest_detection() {
        let goal = pose_from_xyt(1.0, 0.0, 0.0);
        // Nearest at (0.6, 0.8): d_h = 1.0, not below 0.5 + r_r = 1.0.
        let at = reward().compute(
            &goal,
            Action::STOP,
            Events::default(),
            &[ped(1, 3.0, 0.0), ped(2, 0.6, 0.8)],
        );
        assert_relative_eq!(at.d_h.unwrap(), 1.0, epsilon = 1e-6);
        assert_eq!(at.c_d, 0.0);
        // Nearest at (0.0, -0.9): d_h = 0.9 < 1.0: C_d = -0.1.
        let near = reward().compute(
            &goal,
            Action::new(0.1, 0.0),
            Events::default(),
            &[ped(1, 3.0, 0.0), ped(3, 0.0, -0.9), ped(4, f32::NAN, 0.0)],
        );
        assert_relative_eq!(near.d_h.unwrap(), 0.9, epsilon = 1e-6);
        assert_relative_eq!(near.c_d, -0.1);
        // 0.1 - 0.1 = 0.
        assert_relative_eq!(near.total, 0.0, epsilon = 1e-6);
    }

    #[test]
    fn all_terms_add_up() {
        // Goal (0, 2) heading pi/2: g_hat = [0, 1, pi/2]; v_vec = [0.5, 0, 0.4]
        // progress = 0.4 * pi/2; bumpy: -0.3; pedestrian at 0.5 m: -0.1.
        let r = reward().compute(
            &pose_from_xyt(0.0, 2.0, std::f32::consts::FRAC_PI_2),
            Action::new(0.5, 0.4),
            Events {
                collision: false,
                bumpy: true,
            },
            &[ped(7, 0.3, 0.4)],
        );
        let progress = 0.4 * std::f32::consts::FRAC_PI_2;
        assert_relative_eq!(r.progress, progress, epsilon = 1e-5);
        assert_relative_eq!(r.total, progress - 0.3 - 0.1, epsilon = 1e-5);
        assert_relative_eq!(r.d_h.unwrap(), 0.5, epsilon = 1e-6);
    }

    #[test]
    fn heading_is_wrapped() {
        // A heading of 3pi/2 is -pi/2 relative to the robot.
        let g = reward().goal_direction(&Pose2::new(
            Vector2::new(1.0, 0.0),
            3.0 * std::f32::consts::FRAC_PI_2,
        ));
        assert_relative_eq!(g[2], -std::f32::consts::FRAC_PI_2, epsilon = 1e-5);
    }

    #[test]
    fn validate_names_the_field() {
        let cfg = OnlineRewardConfig {
            bumpy_penalty: -0.3,
            ..OnlineRewardConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(NavError::InvalidConfig {
                field: "OnlineRewardConfig.bumpy_penalty",
                ..
            })
        ));
        let nan = OnlineRewardConfig {
            intimate_distance: f32::NAN,
            ..OnlineRewardConfig::default()
        };
        assert!(OnlineReward::new(nan).is_err());
        assert_eq!(OnlineRewardConfig::default().intimate_distance, 1.0);
    }
}
