//! What the sampling planner remembers of its own bumps (the project's
//! addition; the paper does not say what its planner does after one).
//!
//! The planner's point cloud comes from estimated depth, which misses glass
//! and objects below the scan. A planner that knows only the cloud drives
//! into such an obstacle, is stopped by it, and on the next step chooses the
//! same primitive again: it pushes until the intervention rule calls it stuck
//! (more than 3 s in contact), which is why, without this, its `Int` exceeds
//! its `CO`. Real navigation stacks answer a bumper with two standard parts,
//! and this module gives the planner both:
//!
//! 1. **A bumper layer.** When the bumper fires, a short segment of virtual
//!    points is placed across the robot's front, just outside its body, in
//!    the map frame of the robot's estimated pose, and kept for
//!    [`BumperMemoryConfig::memory_s`]. The planner treats them as obstacles
//!    for its poses at the body's radius (not the 0.5 m margin of the cloud:
//!    the robot is touching them, so with the margin every primitive,
//!    standing still included, would collide and the goal term would choose
//!    the bump again).
//! 2. **A turn-in-place recovery.** The paper's primitives all drive forward,
//!    so none is free right after a head-on bump. Until some driving
//!    primitive clears the remembered points, the planner turns in place
//!    (`v = 0`, which never moves a disc's footprint) towards the side of the
//!    goal.
//!
//! The bump is counted (`CO`, reward `-C_c`) as before; only the pushing that
//! followed it is gone.

use nalgebra::{Point2, Vector2};
use selfi_core::Pose2;
use selfi_core::constants::ROBOT_BODY_RADIUS;
use serde::{Deserialize, Serialize};

use crate::error::{NavError, check};

/// Parameters of the bumper layer and its recovery.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BumperMemoryConfig {
    /// Remember bumps and recover from them (default: `true`; `false` is the
    /// planner as the paper describes it, which pushes on after a bump).
    pub enabled: bool,
    /// How long a bump is remembered, in seconds of observation time
    /// (default: `30.0`).
    pub memory_s: f32,
    /// Distance of the virtual points ahead of the robot's centre when the
    /// bumper fires (default: `0.33` m, just outside the 0.3 m body).
    pub distance: f32,
    /// Half the width of the segment of virtual points, across the heading
    /// (default: `0.3` m, the body's radius).
    pub half_width: f32,
    /// Number of virtual points on the segment (default: `5`).
    pub points: usize,
    /// A planned pose collides with a remembered point closer than this
    /// (default: [`ROBOT_BODY_RADIUS`] = `0.3` m).
    pub radius: f32,
    /// Turn rate of the recovery (default: `0.9` rad/s, the fastest turn
    /// among the paper's primitives).
    pub turn_rate: f32,
}

impl Default for BumperMemoryConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            memory_s: 30.0,
            distance: ROBOT_BODY_RADIUS + 0.03,
            half_width: ROBOT_BODY_RADIUS,
            points: 5,
            radius: ROBOT_BODY_RADIUS,
            turn_rate: 0.9,
        }
    }
}

impl BumperMemoryConfig {
    /// Check that every length and time is finite and non-negative, that
    /// there is at least one point, and that the points lie outside the
    /// collision radius (otherwise the robot would collide where it stands).
    pub fn validate(&self) -> Result<(), NavError> {
        let non_negative = |x: f32| x.is_finite() && x >= 0.0;
        for (ok, field, value) in [
            (
                non_negative(self.memory_s),
                "BumperMemoryConfig.memory_s",
                self.memory_s,
            ),
            (
                non_negative(self.distance),
                "BumperMemoryConfig.distance",
                self.distance,
            ),
            (
                non_negative(self.half_width),
                "BumperMemoryConfig.half_width",
                self.half_width,
            ),
            (
                non_negative(self.radius),
                "BumperMemoryConfig.radius",
                self.radius,
            ),
            (
                self.turn_rate.is_finite() && self.turn_rate > 0.0,
                "BumperMemoryConfig.turn_rate",
                self.turn_rate,
            ),
        ] {
            check(
                ok,
                field,
                value,
                "must be a finite number >= 0 (turn_rate > 0)",
            )?;
        }
        check(
            self.points >= 1,
            "BumperMemoryConfig.points",
            self.points,
            "must be at least 1",
        )?;
        check(
            self.distance > self.radius,
            "BumperMemoryConfig.distance",
            self.distance,
            "must exceed BumperMemoryConfig.radius, or the robot collides with a bump where it stands",
        )
    }
}

/// The remembered bumps: virtual obstacle points in the map frame, each with
/// the time it was placed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BumperMemory {
    points: Vec<(Point2<f32>, f32)>,
}

impl BumperMemory {
    /// Forget every bump.
    pub fn clear(&mut self) {
        self.points.clear();
    }

    /// Number of remembered points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether nothing is remembered.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Update at observation time `time` for a robot at estimated map pose
    /// `pose`: forget bumps older than `memory_s`, and remember a new one
    /// across the front if `bumped`.
    pub fn update(&mut self, config: &BumperMemoryConfig, time: f32, pose: &Pose2, bumped: bool) {
        self.points.retain(|&(_, t)| time - t <= config.memory_s);
        if !bumped {
            return;
        }
        let n = config.points;
        for k in 0..n {
            let lateral = if n == 1 {
                0.0
            } else {
                -config.half_width + 2.0 * config.half_width * k as f32 / (n - 1) as f32
            };
            let p = pose * Point2::new(config.distance, lateral);
            self.points.push((p, time));
        }
    }

    /// The remembered points in the frame of a robot at map pose `pose`.
    pub fn in_robot_frame(&self, pose: &Pose2) -> Vec<Vector2<f32>> {
        let inverse = pose.inverse();
        self.points
            .iter()
            .map(|(p, _)| (inverse * p).coords)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use selfi_core::pose_from_xyt;

    #[test]
    fn a_bump_places_a_segment_across_the_front_in_the_map_frame() {
        let config = BumperMemoryConfig::default();
        let mut memory = BumperMemory::default();
        // Robot at (2, 1) facing +y.
        let pose = pose_from_xyt(2.0, 1.0, std::f32::consts::FRAC_PI_2);
        memory.update(&config, 5.0, &pose, true);
        assert_eq!(memory.len(), 5);
        let local = memory.in_robot_frame(&pose);
        for p in &local {
            assert_relative_eq!(p.x, 0.33, epsilon = 1e-5);
            assert!(p.y.abs() <= 0.3 + 1e-5);
        }
        assert_relative_eq!(local[0].y, -0.3, epsilon = 1e-5);
        assert_relative_eq!(local[4].y, 0.3, epsilon = 1e-5);
        // Seen from a robot that has turned in place by 90 degrees left, the
        // segment lies on its right.
        let turned = pose_from_xyt(2.0, 1.0, std::f32::consts::PI);
        for p in memory.in_robot_frame(&turned) {
            assert_relative_eq!(p.y, -0.33, epsilon = 1e-5);
        }
    }

    #[test]
    fn bumps_are_forgotten_after_the_memory_time() {
        let config = BumperMemoryConfig {
            memory_s: 10.0,
            ..BumperMemoryConfig::default()
        };
        let mut memory = BumperMemory::default();
        let pose = Pose2::identity();
        memory.update(&config, 0.0, &pose, true);
        memory.update(&config, 10.0, &pose, false);
        assert_eq!(memory.len(), 5);
        memory.update(&config, 10.5, &pose, false);
        assert!(memory.is_empty());
    }

    #[test]
    fn validate_names_the_field() {
        let bad = BumperMemoryConfig {
            distance: 0.2,
            ..BumperMemoryConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(NavError::InvalidConfig {
                field: "BumperMemoryConfig.distance",
                ..
            })
        ));
        let bad = BumperMemoryConfig {
            memory_s: f32::NAN,
            ..BumperMemoryConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(NavError::InvalidConfig {
                field: "BumperMemoryConfig.memory_s",
                ..
            })
        ));
        assert!(BumperMemoryConfig::default().validate().is_ok());
    }
}
