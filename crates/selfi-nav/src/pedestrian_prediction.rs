//! Pedestrian trajectory prediction (SPEC S4.2, S6.3).
//!
//! A predictor maps each tracked pedestrian's past (and, for a learned model
//! like SACSoN's PedNet, the robot's past and planned future) to its next
//! [`HORIZON`] positions. Everything is in the current robot frame, which is
//! fixed in the world for the duration of one prediction.

use nalgebra::Vector2;
use selfi_core::Pose2;
use selfi_core::constants::{CONTROL_DT, HORIZON, TRACK_LENGTH};
use serde::{Deserialize, Serialize};

use crate::error::{NavError, check};
use crate::pedestrian_tracks::PedestrianTrack;

/// Predicts pedestrians' future positions.
pub trait PedestrianPredictor {
    /// Predict positions at steps `t+1 .. t+H` for every track, in the order
    /// of `tracks`, in the current robot frame (m).
    ///
    /// * `robot_past`: the robot's poses at steps `t-7 .. t`, oldest first,
    ///   current robot frame (see [`crate::TrackBuffer::robot_past`]).
    /// * `robot_future`: the robot's planned poses at steps `t+1 .. t+H`,
    ///   current robot frame (e.g. virtual poses of a plan). A model of how
    ///   pedestrians react to the robot uses it; a counterfactual "robot
    ///   removed" prediction passes zeroed poses.
    fn predict(
        &self,
        tracks: &[PedestrianTrack],
        robot_past: &[Pose2],
        robot_future: &[Pose2],
    ) -> Vec<[Vector2<f32>; HORIZON]>;
}

impl<P: PedestrianPredictor + ?Sized> PedestrianPredictor for Box<P> {
    fn predict(
        &self,
        tracks: &[PedestrianTrack],
        robot_past: &[Pose2],
        robot_future: &[Pose2],
    ) -> Vec<[Vector2<f32>; HORIZON]> {
        (**self).predict(tracks, robot_past, robot_future)
    }
}

/// Parameters of the constant-velocity predictor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ConstantVelocityConfig {
    /// Time between two track slots and two predicted steps (default:
    /// [`CONTROL_DT`] = `1/3` s).
    pub dt: f32,
    /// Velocity is the displacement between the newest detection and the
    /// oldest detection at most `velocity_window - 1` slots before it,
    /// divided by the elapsed time (default: `4` slots, i.e. up to 1 s).
    pub velocity_window: usize,
    /// Estimated speeds are clamped to this (default: `1.5` m/s, the bound of
    /// the learned pedestrian model).
    pub max_speed: f32,
}

impl Default for ConstantVelocityConfig {
    fn default() -> Self {
        Self {
            dt: CONTROL_DT,
            velocity_window: 4,
            max_speed: 1.5,
        }
    }
}

impl ConstantVelocityConfig {
    /// Check that `dt` and `max_speed` are positive and the window spans at
    /// least two slots and at most [`TRACK_LENGTH`].
    pub fn validate(&self) -> Result<(), NavError> {
        check(
            self.dt.is_finite() && self.dt > 0.0,
            "ConstantVelocityConfig.dt",
            self.dt,
            "must be a positive number of seconds",
        )?;
        check(
            (2..=TRACK_LENGTH).contains(&self.velocity_window),
            "ConstantVelocityConfig.velocity_window",
            self.velocity_window,
            "must be between 2 and TRACK_LENGTH (8) slots",
        )?;
        check(
            self.max_speed.is_finite() && self.max_speed >= 0.0,
            "ConstantVelocityConfig.max_speed",
            self.max_speed,
            "must be a non-negative speed in m/s",
        )
    }
}

/// Each pedestrian keeps walking at its recent velocity; ignores the robot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ConstantVelocity {
    config: ConstantVelocityConfig,
}

impl ConstantVelocity {
    /// Build the predictor, validating the configuration.
    pub fn new(config: ConstantVelocityConfig) -> Result<Self, NavError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// Estimated velocity of a track (m/s, robot frame) and the slot of its
    /// newest detection. A track with a single detection in the window is
    /// standing still. `None` for a track without any valid slot.
    pub fn velocity(&self, track: &PedestrianTrack) -> Option<(Vector2<f32>, usize)> {
        let newest = (0..TRACK_LENGTH).rev().find(|&k| track.valid[k])?;
        let earliest_allowed = newest.saturating_sub(self.config.velocity_window - 1);
        let oldest = (earliest_allowed..newest)
            .find(|&k| track.valid[k])
            .unwrap_or(newest);
        if oldest == newest {
            return Some((Vector2::zeros(), newest));
        }
        let elapsed = (newest - oldest) as f32 * self.config.dt;
        let v = (track.positions[newest] - track.positions[oldest]) / elapsed;
        let speed = v.norm();
        let v = if speed > self.config.max_speed {
            v * (self.config.max_speed / speed)
        } else {
            v
        };
        Some((v, newest))
    }
}

impl PedestrianPredictor for ConstantVelocity {
    /// `p(t + j) = p(k) + v * dt * (j + (t - k))` for `j = 1..H`, where `k` is
    /// the slot of the newest detection (so a track missed for a few steps is
    /// extrapolated from where it was last seen). A track with no valid slot
    /// stays at its (padded) latest position.
    fn predict(
        &self,
        tracks: &[PedestrianTrack],
        _robot_past: &[Pose2],
        _robot_future: &[Pose2],
    ) -> Vec<[Vector2<f32>; HORIZON]> {
        tracks
            .iter()
            .map(|track| {
                let (v, newest) = self
                    .velocity(track)
                    .unwrap_or((Vector2::zeros(), TRACK_LENGTH - 1));
                let since = (TRACK_LENGTH - 1 - newest) as f32;
                let origin = track.positions[newest];
                std::array::from_fn(|j| origin + v * (self.config.dt * (j as f32 + 1.0 + since)))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn track(
        positions: [Vector2<f32>; TRACK_LENGTH],
        valid: [bool; TRACK_LENGTH],
    ) -> PedestrianTrack {
        PedestrianTrack {
            id: 0,
            positions,
            valid,
            steps_since_seen: 0,
        }
    }

    /// Walking +y at 1 m/s from (2, -3): slot k at y = -3 + k/3.
    fn walker() -> PedestrianTrack {
        track(
            std::array::from_fn(|k| Vector2::new(2.0, -3.0 + k as f32 / 3.0)),
            [true; TRACK_LENGTH],
        )
    }

    #[test]
    fn straight_walker_is_extrapolated() {
        let pred = ConstantVelocity::default().predict(&[walker()], &[], &[]);
        assert_eq!(pred.len(), 1);
        // Newest slot y = -3 + 7/3; step j: + j/3.
        for (j, p) in pred[0].iter().enumerate() {
            assert_relative_eq!(p.x, 2.0, epsilon = 1e-5);
            assert_relative_eq!(p.y, -3.0 + (8 + j) as f32 / 3.0, epsilon = 1e-5);
        }
    }

    #[test]
    fn missed_steps_extrapolate_from_the_last_detection() {
        let mut t = walker();
        // Missed the last two steps: slots 6, 7 hold slot 5's position.
        t.valid[6] = false;
        t.valid[7] = false;
        t.positions[6] = t.positions[5];
        t.positions[7] = t.positions[5];
        let (v, newest) = ConstantVelocity::default().velocity(&t).unwrap();
        assert_eq!(newest, 5);
        assert_relative_eq!(v, Vector2::new(0.0, 1.0), epsilon = 1e-5);
        let pred = ConstantVelocity::default().predict(&[t], &[], &[]);
        // Same prediction as if it had been seen: step t+1 at y = -3 + 8/3.
        assert_relative_eq!(pred[0][0].y, -3.0 + 8.0 / 3.0, epsilon = 1e-5);
    }

    #[test]
    fn single_detection_stands_still() {
        let mut valid = [false; TRACK_LENGTH];
        valid[7] = true;
        let t = track([Vector2::new(1.0, 1.0); TRACK_LENGTH], valid);
        let pred = ConstantVelocity::default().predict(&[t], &[], &[]);
        assert!(pred[0].iter().all(|p| *p == Vector2::new(1.0, 1.0)));
    }

    #[test]
    fn speed_is_clamped() {
        // 3 m per slot = 9 m/s: clamped to 1.5 m/s.
        let t = track(
            std::array::from_fn(|k| Vector2::new(3.0 * k as f32, 0.0)),
            [true; TRACK_LENGTH],
        );
        let (v, _) = ConstantVelocity::default().velocity(&t).unwrap();
        assert_relative_eq!(v, Vector2::new(1.5, 0.0), epsilon = 1e-5);
    }

    #[test]
    fn boxed_predictor_forwards() {
        let boxed: Box<dyn PedestrianPredictor> = Box::new(ConstantVelocity::default());
        let direct = ConstantVelocity::default().predict(&[walker()], &[], &[]);
        assert_eq!(boxed.predict(&[walker()], &[], &[]), direct);
    }

    #[test]
    fn validate_names_the_field() {
        let cfg = ConstantVelocityConfig {
            velocity_window: 1,
            ..ConstantVelocityConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(NavError::InvalidConfig {
                field: "ConstantVelocityConfig.velocity_window",
                ..
            })
        ));
    }
}
