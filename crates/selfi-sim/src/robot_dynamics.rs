//! The differential-drive robot: command pipeline, velocity lag and unicycle
//! kinematics with contact handling (SPEC S2.2).
//!
//! A command goes through, in order:
//! 1. **clamping** into [`ActionBounds`] (non-finite components become zero);
//! 2. **delay**: the command given at control step `k` is applied during step
//!    `k + command_delay_steps` (default one step);
//! 3. a **dead zone**: components smaller than the dead-zone thresholds are
//!    zeroed (the motors do not move for tiny commands);
//! 4. a **first-order lag** of the body velocity toward the applied command,
//!    integrated exactly at every physics sub-step.
//!
//! The body then moves along the unicycle arc of the sub-step. Before a move is
//! committed the new disc (radius [`ROBOT_BODY_RADIUS`]) is checked by a
//! caller-provided collision predicate; if it would overlap something, the robot
//! advances only to the time of impact (found by bisection), its velocity is
//! zeroed and the contact is reported. The robot therefore never
//! interpenetrates anything the predicate knows about.

use std::collections::VecDeque;

use nalgebra::{Point2, Vector2};
use selfi_core::constants::ROBOT_BODY_RADIUS;
use selfi_core::{Action, ActionBounds, ContactKind, Pose2};
use serde::{Deserialize, Serialize};

use crate::sim_error::ConfigError;

/// Actuation parameters of the simulated robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotDynamicsConfig {
    /// Command bounds (default: `v` in `[0, 0.5]` m/s, `|omega| <= 1` rad/s).
    pub bounds: ActionBounds,
    /// Command delay in control steps (default: `1`, the command given at step
    /// `k` is applied during step `k + 1`; `0` disables the delay).
    pub command_delay_steps: usize,
    /// Time constant of the first-order velocity lag (default: `0.25` s; `0`
    /// makes the body velocity follow the command instantly).
    pub velocity_time_constant: f32,
    /// Linear dead zone: `|v|` below this is applied as zero (default: `0.05` m/s).
    pub dead_zone_v: f32,
    /// Angular dead zone: `|omega|` below this is applied as zero (default: `0.1` rad/s).
    pub dead_zone_omega: f32,
    /// Bisection iterations used to find the time of impact of a blocked
    /// sub-step move (default: `12`, i.e. the contact point is resolved to
    /// 1/4096 of one sub-step's travel, < 0.01 mm at 0.5 m/s).
    pub time_of_impact_iterations: u32,
}

impl Default for RobotDynamicsConfig {
    fn default() -> Self {
        Self {
            bounds: ActionBounds::default(),
            command_delay_steps: 1,
            velocity_time_constant: 0.25,
            dead_zone_v: 0.05,
            dead_zone_omega: 0.1,
            time_of_impact_iterations: 12,
        }
    }
}

impl RobotDynamicsConfig {
    /// Check every field; the error names the offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let b = &self.bounds;
        if !(b.v_min.is_finite() && b.v_max.is_finite() && b.v_min <= b.v_max) {
            return Err(ConfigError::new(
                "robot.bounds.v_min",
                format!(
                    "must be finite and <= v_max (got v_min {}, v_max {})",
                    b.v_min, b.v_max
                ),
            ));
        }
        if b.v_max > 5.0 {
            return Err(ConfigError::new(
                "robot.bounds.v_max",
                format!("must be <= 5 m/s (got {})", b.v_max),
            ));
        }
        if !(b.omega_max >= 0.0 && b.omega_max <= 10.0) {
            return Err(ConfigError::new(
                "robot.bounds.omega_max",
                format!("must be in [0, 10] rad/s (got {})", b.omega_max),
            ));
        }
        if self.command_delay_steps > 10 {
            return Err(ConfigError::new(
                "robot.command_delay_steps",
                format!("must be at most 10 (got {})", self.command_delay_steps),
            ));
        }
        if !(self.velocity_time_constant >= 0.0 && self.velocity_time_constant <= 10.0) {
            return Err(ConfigError::new(
                "robot.velocity_time_constant",
                format!("must be in [0, 10] s (got {})", self.velocity_time_constant),
            ));
        }
        if !(self.dead_zone_v >= 0.0 && self.dead_zone_v.is_finite()) {
            return Err(ConfigError::new(
                "robot.dead_zone_v",
                format!("must be >= 0 m/s (got {})", self.dead_zone_v),
            ));
        }
        if !(self.dead_zone_omega >= 0.0 && self.dead_zone_omega.is_finite()) {
            return Err(ConfigError::new(
                "robot.dead_zone_omega",
                format!("must be >= 0 rad/s (got {})", self.dead_zone_omega),
            ));
        }
        if !(1..=40).contains(&self.time_of_impact_iterations) {
            return Err(ConfigError::new(
                "robot.time_of_impact_iterations",
                format!(
                    "must be in [1, 40] (got {})",
                    self.time_of_impact_iterations
                ),
            ));
        }
        Ok(())
    }

    /// Apply the dead zone to a (clamped) command.
    pub fn dead_zone(&self, a: Action) -> Action {
        Action {
            v: if a.v.abs() < self.dead_zone_v {
                0.0
            } else {
                a.v
            },
            omega: if a.omega.abs() < self.dead_zone_omega {
                0.0
            } else {
                a.omega
            },
        }
    }
}

/// State of the simulated differential-drive robot.
#[derive(Debug, Clone)]
pub struct RobotDynamics {
    config: RobotDynamicsConfig,
    pose: Pose2,
    /// Body velocity `(v, omega)` after the lag.
    velocity: Action,
    /// Command applied to the motors during the current control step.
    applied: Action,
    /// Clamped commands waiting for their turn (oldest first), `command_delay_steps` long.
    pending: VecDeque<Action>,
}

impl RobotDynamics {
    /// A robot at rest at `pose`, with an empty (all-stop) command queue.
    pub fn new(config: RobotDynamicsConfig, pose: Pose2) -> Self {
        let pending = std::iter::repeat_n(Action::STOP, config.command_delay_steps).collect();
        Self {
            config,
            pose,
            velocity: Action::STOP,
            applied: Action::STOP,
            pending,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &RobotDynamicsConfig {
        &self.config
    }

    /// Current pose in the world frame.
    pub fn pose(&self) -> &Pose2 {
        &self.pose
    }

    /// Current (lagged) body velocity: `v` (m/s) and `omega` (rad/s).
    pub fn velocity(&self) -> Action {
        self.velocity
    }

    /// Velocity of the robot centre in the world frame (m/s).
    pub fn world_velocity(&self) -> Vector2<f32> {
        self.pose.rotation * Vector2::new(self.velocity.v, 0.0)
    }

    /// Command applied to the motors during the current control step (after
    /// clamping, delay and dead zone).
    pub fn applied_command(&self) -> Action {
        self.applied
    }

    /// Centre of the body (m).
    pub fn position(&self) -> Point2<f32> {
        Point2::from(self.pose.translation.vector)
    }

    /// Place the robot at `pose` at rest, forgetting queued commands.
    pub fn place(&mut self, pose: Pose2) {
        *self = Self::new(self.config.clone(), pose);
    }

    /// Zero the body velocity (the bumper fired); queued commands are kept.
    pub fn stop(&mut self) {
        self.velocity = Action::STOP;
    }

    /// Start a control step with a new command: the command enters the delay
    /// queue and the command due now becomes the applied one. Returns the
    /// applied command.
    pub fn begin_step(&mut self, command: Action) -> Action {
        let clamped = self.config.bounds.clamp(command);
        let due = if self.config.command_delay_steps == 0 {
            clamped
        } else {
            self.pending.push_back(clamped);
            self.pending.pop_front().unwrap_or(Action::STOP)
        };
        self.applied = self.config.dead_zone(due);
        self.applied
    }

    /// Advance one physics sub-step of `dt` seconds.
    ///
    /// `collides(p)` reports what a body disc of radius [`ROBOT_BODY_RADIUS`]
    /// centred at `p` would overlap, if anything. The current position must be
    /// free; the committed position always is. Returns the contact, if the move
    /// was blocked (the velocity is then zero).
    pub fn substep(
        &mut self,
        dt: f32,
        mut collides: impl FnMut(&Point2<f32>) -> Option<ContactKind>,
    ) -> Option<ContactKind> {
        let tau = self.config.velocity_time_constant;
        let blend = if tau > 0.0 {
            1.0 - (-dt / tau).exp()
        } else {
            1.0
        };
        self.velocity.v += (self.applied.v - self.velocity.v) * blend;
        self.velocity.omega += (self.applied.omega - self.velocity.omega) * blend;
        let (v, omega) = (self.velocity.v, self.velocity.omega);
        if v == 0.0 {
            // Turning in place never changes the footprint of a disc.
            self.pose = advance(&self.pose, v, omega, dt);
            return None;
        }
        let full = advance(&self.pose, v, omega, dt);
        let Some(mut contact) = collides(&Point2::from(full.translation.vector)) else {
            self.pose = full;
            return None;
        };
        // Time of impact by bisection: `lo` is free, `hi` overlaps.
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..self.config.time_of_impact_iterations {
            let mid = 0.5 * (lo + hi);
            let p = advance(&self.pose, v, omega, dt * mid);
            match collides(&Point2::from(p.translation.vector)) {
                Some(kind) => {
                    hi = mid;
                    contact = kind;
                }
                None => lo = mid,
            }
        }
        if lo > 0.0 {
            self.pose = advance(&self.pose, v, omega, dt * lo);
        }
        self.velocity = Action::STOP;
        Some(contact)
    }
}

/// Exact unicycle motion over `dt` at constant `v` (m/s) and `omega` (rad/s).
pub fn advance(pose: &Pose2, v: f32, omega: f32, dt: f32) -> Pose2 {
    let theta = pose.rotation.angle();
    let dtheta = omega * dt;
    // Chord of the arc: length `v dt sin(h) / h` with `h = dtheta / 2`, in the
    // direction `theta + h`. Exact, and stable for small `dtheta` (the
    // `v / omega` radius form cancels catastrophically there).
    let h = 0.5 * dtheta;
    let sinc = if h.abs() < 1e-4 {
        1.0 - h * h / 6.0
    } else {
        h.sin() / h
    };
    let chord = v * dt * sinc;
    let mid = theta + h;
    let (dx, dy) = (chord * mid.cos(), chord * mid.sin());
    Pose2::new(
        Vector2::new(pose.translation.x + dx, pose.translation.y + dy),
        theta + dtheta,
    )
}

/// Collision predicate for a body disc of radius [`ROBOT_BODY_RADIUS`] against
/// static colliders (via `static_hit`) and discs of radius `other_radius` at
/// `others`.
pub fn disc_contact(
    p: &Point2<f32>,
    static_hit: impl FnOnce(&Point2<f32>) -> bool,
    others: &[Point2<f32>],
    other_radius: f32,
) -> Option<ContactKind> {
    if static_hit(p) {
        return Some(ContactKind::Static);
    }
    let r = ROBOT_BODY_RADIUS + other_radius;
    let r2 = r * r;
    others
        .iter()
        .any(|o| (o - p).norm_squared() < r2)
        .then_some(ContactKind::Pedestrian)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use selfi_core::pose::wrap_angle;
    use selfi_core::pose_from_xyt;

    const DT: f32 = 1.0 / 30.0;

    fn free(_: &Point2<f32>) -> Option<ContactKind> {
        None
    }

    fn instant() -> RobotDynamicsConfig {
        RobotDynamicsConfig {
            command_delay_steps: 0,
            velocity_time_constant: 0.0,
            ..Default::default()
        }
    }

    #[test]
    fn command_is_applied_one_step_later() {
        let mut r = RobotDynamics::new(RobotDynamicsConfig::default(), Pose2::identity());
        assert_eq!(r.begin_step(Action::new(0.4, 0.5)), Action::STOP);
        assert_eq!(r.begin_step(Action::new(0.2, 0.0)), Action::new(0.4, 0.5));
        assert_eq!(r.begin_step(Action::STOP), Action::new(0.2, 0.0));
    }

    #[test]
    fn dead_zone_zeroes_small_commands() {
        let mut r = RobotDynamics::new(instant(), Pose2::identity());
        assert_eq!(r.begin_step(Action::new(0.04, 0.09)), Action::STOP);
        assert_eq!(
            r.begin_step(Action::new(0.06, -0.09)),
            Action::new(0.06, 0.0)
        );
        assert_eq!(r.begin_step(Action::new(0.0, -0.2)), Action::new(0.0, -0.2));
    }

    #[test]
    fn lag_reaches_63_percent_after_one_time_constant() {
        let mut r = RobotDynamics::new(
            RobotDynamicsConfig {
                command_delay_steps: 0,
                ..Default::default()
            },
            Pose2::identity(),
        );
        r.begin_step(Action::new(0.5, 0.0));
        // 0.25 s = 7.5 sub-steps; use exact 0.25 s in two sub-steps.
        r.substep(0.125, free);
        r.substep(0.125, free);
        assert_relative_eq!(
            r.velocity().v,
            0.5 * (1.0 - (-1.0f32).exp()),
            epsilon = 1e-5
        );
    }

    #[test]
    fn straight_motion_with_instant_actuation() {
        let mut r = RobotDynamics::new(instant(), pose_from_xyt(1.0, 2.0, 0.0));
        r.begin_step(Action::new(0.3, 0.0));
        for _ in 0..30 {
            r.substep(DT, free);
        }
        assert_relative_eq!(r.pose().translation.x, 1.3, epsilon = 1e-5);
        assert_relative_eq!(r.pose().translation.y, 2.0, epsilon = 1e-6);
    }

    #[test]
    fn wall_contact_stops_at_time_of_impact() {
        // Wall surface at x = 1: the body centre must stop at x <= 0.7.
        let mut r = RobotDynamics::new(instant(), Pose2::identity());
        r.begin_step(Action::new(0.5, 0.0));
        let wall = |p: &Point2<f32>| (p.x + ROBOT_BODY_RADIUS > 1.0).then_some(ContactKind::Static);
        let mut contact = None;
        for _ in 0..60 {
            contact = contact.or(r.substep(DT, wall));
        }
        assert_eq!(contact, Some(ContactKind::Static));
        assert!(r.pose().translation.x <= 0.7);
        assert!(r.pose().translation.x > 0.699);
        assert_eq!(r.velocity(), Action::STOP);
    }

    proptest! {
        #[test]
        fn arc_keeps_constant_turning_radius(
            v in 0.05f32..0.5, omega in 0.2f32..1.0, t in -3.0f32..3.0, dt in 0.01f32..0.5,
        ) {
            // On a circular arc the distance to the centre of rotation is v / omega.
            let p = pose_from_xyt(0.0, 0.0, t);
            let q = advance(&p, v, omega, dt);
            let r = v / omega;
            let centre = Vector2::new(-r * t.sin(), r * t.cos());
            prop_assert!(((q.translation.vector - centre).norm() - r).abs() < 1e-4);
            prop_assert!(wrap_angle(q.rotation.angle() - t - omega * dt).abs() < 1e-4);
        }

        #[test]
        fn advance_composes_over_time(
            v in 0.0f32..0.5, omega in -1.0f32..1.0, t in -3.0f32..3.0, dt in 0.01f32..0.3,
        ) {
            let p = pose_from_xyt(0.5, -0.2, t);
            let once = advance(&p, v, omega, 2.0 * dt);
            let twice = advance(&advance(&p, v, omega, dt), v, omega, dt);
            prop_assert!((once.translation.vector - twice.translation.vector).norm() < 1e-4);
            prop_assert!(wrap_angle(once.rotation.angle() - twice.rotation.angle()).abs() < 1e-4);
        }

        #[test]
        fn speed_never_exceeds_bounds(
            cmds in proptest::collection::vec((-2.0f32..2.0, -3.0f32..3.0), 1..20),
        ) {
            let cfg = RobotDynamicsConfig::default();
            let mut r = RobotDynamics::new(cfg.clone(), Pose2::identity());
            for (v, w) in cmds {
                let before = *r.pose();
                r.begin_step(Action::new(v, w));
                for _ in 0..10 {
                    let prev = *r.pose();
                    r.substep(DT, free);
                    let vel = r.velocity();
                    prop_assert!(vel.v >= cfg.bounds.v_min - 1e-6 && vel.v <= cfg.bounds.v_max + 1e-6);
                    prop_assert!(vel.omega.abs() <= cfg.bounds.omega_max + 1e-6);
                    let step = (r.pose().translation.vector - prev.translation.vector).norm();
                    prop_assert!(step <= cfg.bounds.v_max * DT + 1e-5);
                }
                let moved = (r.pose().translation.vector - before.translation.vector).norm();
                prop_assert!(moved <= cfg.bounds.v_max * 10.0 * DT + 1e-4);
            }
        }

        #[test]
        fn blocked_moves_never_overlap(
            x0 in -0.5f32..0.5, t in -3.0f32..3.0, v in 0.06f32..0.5, omega in -1.0f32..1.0,
        ) {
            // A disc obstacle of radius 0.4 at (1.5, 0).
            let centre = Point2::new(1.5f32, 0.0);
            let hit = |p: &Point2<f32>| {
                ((p - centre).norm() < 0.4 + ROBOT_BODY_RADIUS).then_some(ContactKind::Static)
            };
            let mut r = RobotDynamics::new(instant(), pose_from_xyt(x0, 0.0, t));
            for _ in 0..10 {
                r.begin_step(Action::new(v, omega));
                for _ in 0..10 {
                    r.substep(DT, hit);
                    prop_assert!((r.position() - centre).norm() >= 0.4 + ROBOT_BODY_RADIUS);
                }
            }
        }
    }
}
