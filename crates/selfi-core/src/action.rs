//! Velocity commands of the differential-drive robot.

use serde::{Deserialize, Serialize};

/// A velocity command `a = (v, omega)` in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Action {
    /// Linear velocity (m/s), in `[0, 0.5]` by default.
    pub v: f32,
    /// Angular velocity (rad/s, counter-clockwise positive), in `[-1, 1]` by default.
    pub omega: f32,
}

impl Action {
    /// The zero command (stand still).
    pub const STOP: Action = Action { v: 0.0, omega: 0.0 };

    /// Build a command from its linear (m/s) and angular (rad/s) velocity.
    pub const fn new(v: f32, omega: f32) -> Self {
        Self { v, omega }
    }

    /// Whether both components are finite numbers.
    pub fn is_finite(&self) -> bool {
        self.v.is_finite() && self.omega.is_finite()
    }
}

/// Bounds of the command space.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionBounds {
    /// Minimum linear velocity (default: `0.0` m/s).
    pub v_min: f32,
    /// Maximum linear velocity (default: `0.5` m/s).
    pub v_max: f32,
    /// Maximum absolute angular velocity (default: `1.0` rad/s).
    pub omega_max: f32,
}

impl Default for ActionBounds {
    fn default() -> Self {
        Self {
            v_min: 0.0,
            v_max: 0.5,
            omega_max: 1.0,
        }
    }
}

impl ActionBounds {
    /// Clamp a command into the bounds; non-finite components become zero.
    pub fn clamp(&self, a: Action) -> Action {
        let v = if a.v.is_finite() { a.v } else { 0.0 };
        let omega = if a.omega.is_finite() { a.omega } else { 0.0 };
        Action {
            v: v.clamp(self.v_min, self.v_max),
            omega: omega.clamp(-self.omega_max, self.omega_max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamp_bounds_and_nan() {
        let b = ActionBounds::default();
        assert_eq!(b.clamp(Action::new(2.0, -3.0)), Action::new(0.5, -1.0));
        assert_eq!(b.clamp(Action::new(f32::NAN, 0.2)), Action::new(0.0, 0.2));
        assert_eq!(b.clamp(Action::new(-0.1, 0.0)), Action::new(0.0, 0.0));
    }
}
