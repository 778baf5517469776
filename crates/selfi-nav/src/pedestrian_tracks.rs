//! Short histories of detected pedestrians and of the robot itself (SPEC S4.2).
//!
//! Detections arrive in the robot frame of the step they were made in. They
//! are stored in the estimated global (map) frame, using the localized robot
//! pose of that step, and re-expressed in the *current* robot frame on
//! output, so that a track's shape reflects the pedestrian's motion and not
//! the robot's.
//!
//! **Slots and padding.** A track is [`TRACK_LENGTH`] slots for the steps
//! `t-7 .. t`, oldest first. A slot with a detection has `valid = true`.
//! Slots without one are padded with `valid = false`: slots before the
//! first detection repeat the *oldest* known position; slots after a missed
//! detection repeat the most recent earlier position (hold last). So the
//! newest slot of a track that missed the current step holds its last seen
//! position.

use std::collections::{BTreeMap, VecDeque};

use nalgebra::{Point2, Vector2};
use selfi_core::constants::TRACK_LENGTH;
use selfi_core::{PedestrianDetection, Pose2};
use serde::{Deserialize, Serialize};

use crate::error::NavError;

/// One pedestrian's recent history in the current robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PedestrianTrack {
    /// Detector track identity.
    pub id: u32,
    /// Positions at steps `t-7 .. t` in the current robot frame, oldest first (m).
    pub positions: [Vector2<f32>; TRACK_LENGTH],
    /// Whether each slot holds a detection (`true`) or padding (`false`).
    pub valid: [bool; TRACK_LENGTH],
    /// Steps since the last detection (`0`: detected this step).
    pub steps_since_seen: usize,
}

impl PedestrianTrack {
    /// Newest position (slot `t`), in the current robot frame (m).
    pub fn latest(&self) -> Vector2<f32> {
        self.positions[TRACK_LENGTH - 1]
    }

    /// Number of slots that hold a detection.
    pub fn valid_count(&self) -> usize {
        self.valid.iter().filter(|&&v| v).count()
    }
}

/// Parameters of the track buffer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackBufferConfig {
    /// A track missed for more than this many consecutive steps is dropped
    /// (default: `3`).
    pub max_missed_steps: usize,
}

impl Default for TrackBufferConfig {
    fn default() -> Self {
        Self {
            max_missed_steps: 3,
        }
    }
}

impl TrackBufferConfig {
    /// Every value is valid; kept for symmetry with the other configs.
    pub fn validate(&self) -> Result<(), NavError> {
        Ok(())
    }
}

/// Detections of one track, in the global frame.
#[derive(Debug, Clone, Default)]
struct History {
    /// `(step, position)` pairs, oldest first, within the last [`TRACK_LENGTH`] steps.
    samples: VecDeque<(u64, Vector2<f32>)>,
    last_seen: u64,
}

/// Rolling buffer of pedestrian tracks and robot poses.
#[derive(Debug, Clone)]
pub struct TrackBuffer {
    config: TrackBufferConfig,
    /// Index of the most recent update; `None` before the first.
    step: Option<u64>,
    tracks: BTreeMap<u32, History>,
    /// Estimated global robot poses of the last [`TRACK_LENGTH`] steps, oldest first.
    robot_poses: VecDeque<Pose2>,
}

impl Default for TrackBuffer {
    fn default() -> Self {
        Self {
            config: TrackBufferConfig::default(),
            step: None,
            tracks: BTreeMap::new(),
            robot_poses: VecDeque::with_capacity(TRACK_LENGTH),
        }
    }
}

impl TrackBuffer {
    /// An empty buffer.
    pub fn new(config: TrackBufferConfig) -> Result<Self, NavError> {
        config.validate()?;
        Ok(Self {
            config,
            ..Self::default()
        })
    }

    /// Forget everything (new episode).
    pub fn reset(&mut self) {
        self.step = None;
        self.tracks.clear();
        self.robot_poses.clear();
    }

    /// Add one step: the localized robot pose (map frame) and this step's
    /// detections (robot frame). A track id detected twice in one step keeps
    /// the last detection.
    pub fn update(&mut self, robot_pose: &Pose2, detections: &[PedestrianDetection]) {
        let step = self.step.map_or(0, |s| s + 1);
        self.step = Some(step);

        if self.robot_poses.len() == TRACK_LENGTH {
            self.robot_poses.pop_front();
        }
        self.robot_poses.push_back(*robot_pose);

        for det in detections {
            let global = robot_pose
                .transform_point(&Point2::from(det.position))
                .coords;
            let h = self.tracks.entry(det.track_id).or_default();
            if h.samples.back().is_some_and(|&(s, _)| s == step) {
                h.samples.pop_back();
            }
            h.samples.push_back((step, global));
            h.last_seen = step;
        }

        let oldest_kept = step.saturating_sub(TRACK_LENGTH as u64 - 1);
        let max_missed = self.config.max_missed_steps as u64;
        self.tracks.retain(|_, h| {
            while h.samples.front().is_some_and(|&(s, _)| s < oldest_kept) {
                h.samples.pop_front();
            }
            step - h.last_seen <= max_missed && !h.samples.is_empty()
        });
    }

    /// Number of live tracks.
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    /// Whether no track is live.
    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }

    /// Latest robot pose (map frame); identity before the first update.
    pub fn current_pose(&self) -> Pose2 {
        self.robot_poses
            .back()
            .copied()
            .unwrap_or_else(Pose2::identity)
    }

    /// Live tracks in the current robot frame, ordered by id. See the module
    /// documentation for the slot layout and padding.
    pub fn tracks(&self) -> Vec<PedestrianTrack> {
        let Some(step) = self.step else {
            return Vec::new();
        };
        let current = self.current_pose();
        let first_slot_step = step as i64 - (TRACK_LENGTH as i64 - 1);
        self.tracks
            .iter()
            .map(|(&id, h)| {
                let mut slots: [Option<Vector2<f32>>; TRACK_LENGTH] = [None; TRACK_LENGTH];
                for &(s, p) in &h.samples {
                    let k = s as i64 - first_slot_step;
                    if (0..TRACK_LENGTH as i64).contains(&k) {
                        slots[k as usize] =
                            Some(current.inverse_transform_point(&Point2::from(p)).coords);
                    }
                }
                let oldest = slots
                    .iter()
                    .flatten()
                    .next()
                    .copied()
                    .unwrap_or_else(Vector2::zeros);
                let mut positions = [oldest; TRACK_LENGTH];
                let mut valid = [false; TRACK_LENGTH];
                let mut held = oldest;
                for k in 0..TRACK_LENGTH {
                    if let Some(p) = slots[k] {
                        held = p;
                        valid[k] = true;
                    }
                    positions[k] = held;
                }
                PedestrianTrack {
                    id,
                    positions,
                    valid,
                    steps_since_seen: (step - h.last_seen) as usize,
                }
            })
            .collect()
    }

    /// The robot's poses at steps `t-7 .. t` in the current robot frame,
    /// oldest first; the last is the identity. Before [`TRACK_LENGTH`] updates
    /// the missing older slots repeat the oldest known pose (all identity
    /// before the first update).
    pub fn robot_past(&self) -> [Pose2; TRACK_LENGTH] {
        let current = self.current_pose();
        let missing = TRACK_LENGTH - self.robot_poses.len();
        let oldest = self.robot_poses.front().copied().unwrap_or(current);
        let mut out = [current.inv_mul(&oldest); TRACK_LENGTH];
        for (k, p) in self.robot_poses.iter().enumerate() {
            out[missing + k] = current.inv_mul(p);
        }
        out
    }

    /// Number of real (not padded) robot poses in [`Self::robot_past`].
    pub fn robot_past_len(&self) -> usize {
        self.robot_poses.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use selfi_core::{pose_from_xyt, pose_theta};

    fn det(id: u32, x: f32, y: f32) -> PedestrianDetection {
        PedestrianDetection {
            track_id: id,
            position: Vector2::new(x, y),
        }
    }

    #[test]
    fn static_robot_sees_walking_pedestrian_oldest_first() {
        let mut buf = TrackBuffer::default();
        for k in 0..10 {
            buf.update(&Pose2::identity(), &[det(1, 3.0, -2.0 + 0.4 * k as f32)]);
        }
        let tracks = buf.tracks();
        assert_eq!(tracks.len(), 1);
        let t = &tracks[0];
        assert_eq!(t.valid, [true; TRACK_LENGTH]);
        assert_eq!(t.steps_since_seen, 0);
        // Slots hold steps 2..=9: y = -2 + 0.4 * (k + 2).
        for k in 0..TRACK_LENGTH {
            assert_relative_eq!(
                t.positions[k],
                Vector2::new(3.0, -1.2 + 0.4 * k as f32),
                epsilon = 1e-5
            );
        }
    }

    #[test]
    fn positions_are_in_the_current_robot_frame() {
        let mut buf = TrackBuffer::default();
        // Pedestrian standing at (5, 0) in the map. Robot at the origin sees
        // it at (5, 0); then the robot moves to (1, 0) and turns to face +y.
        buf.update(&Pose2::identity(), &[det(7, 5.0, 0.0)]);
        let moved = pose_from_xyt(1.0, 0.0, std::f32::consts::FRAC_PI_2);
        // Seen from there: 4 m to the right, i.e. (0, -4) in the robot frame.
        buf.update(&moved, &[det(7, 0.0, -4.0)]);
        let t = buf.tracks()[0];
        assert_eq!(t.valid_count(), 2);
        for k in 0..TRACK_LENGTH {
            assert_relative_eq!(t.positions[k], Vector2::new(0.0, -4.0), epsilon = 1e-5);
        }
        // Robot past in the current frame: the first pose (origin, facing +x)
        // is 1 m to the robot's left, (0, 1), with heading -pi/2.
        let past = buf.robot_past();
        assert_eq!(buf.robot_past_len(), 2);
        let first = past[0];
        assert_relative_eq!(
            first.translation.vector,
            Vector2::new(0.0, 1.0),
            epsilon = 1e-5
        );
        assert_relative_eq!(
            pose_theta(&first),
            -std::f32::consts::FRAC_PI_2,
            epsilon = 1e-5
        );
        assert_eq!(past[TRACK_LENGTH - 2], first);
        assert_relative_eq!(
            past[TRACK_LENGTH - 1].translation.vector.norm(),
            0.0,
            epsilon = 1e-6
        );
    }

    #[test]
    fn padding_repeats_oldest_then_holds_last() {
        let mut buf = TrackBuffer::default();
        // Steps 0..=7. Detected at steps 3, 4 and 6 only (x = step).
        for step in 0..8u32 {
            let dets: Vec<_> = match step {
                3 | 4 | 6 => vec![det(2, step as f32, 0.0)],
                _ => vec![],
            };
            buf.update(&Pose2::identity(), &dets);
        }
        let t = buf.tracks()[0];
        let xs: Vec<f32> = t.positions.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![3.0, 3.0, 3.0, 3.0, 4.0, 4.0, 6.0, 6.0]);
        assert_eq!(
            t.valid,
            [false, false, false, true, true, false, true, false]
        );
        assert_eq!(t.steps_since_seen, 1);
        assert_eq!(t.latest(), Vector2::new(6.0, 0.0));
    }

    #[test]
    fn unseen_tracks_are_dropped_after_max_missed_steps() {
        let mut buf = TrackBuffer::default();
        buf.update(&Pose2::identity(), &[det(1, 1.0, 0.0), det(2, 2.0, 0.0)]);
        for missed in 1..=3 {
            buf.update(&Pose2::identity(), &[det(2, 2.0, 0.0)]);
            let ids: Vec<u32> = buf.tracks().iter().map(|t| t.id).collect();
            assert_eq!(ids, vec![1, 2], "after {missed} missed steps");
        }
        buf.update(&Pose2::identity(), &[det(2, 2.0, 0.0)]);
        let ids: Vec<u32> = buf.tracks().iter().map(|t| t.id).collect();
        assert_eq!(ids, vec![2]);
        buf.reset();
        assert!(buf.is_empty());
        assert_eq!(buf.robot_past(), [Pose2::identity(); TRACK_LENGTH]);
    }

    #[test]
    fn robot_past_after_many_steps_is_the_last_eight() {
        let mut buf = TrackBuffer::default();
        for k in 0..12 {
            buf.update(&pose_from_xyt(0.5 * k as f32, 0.0, 0.0), &[]);
        }
        let past = buf.robot_past();
        // Steps 4..=11 relative to step 11 at x = 5.5: x = -3.5 .. 0.
        for (k, p) in past.iter().enumerate() {
            assert_relative_eq!(p.translation.x, -3.5 + 0.5 * k as f32, epsilon = 1e-5);
        }
        assert_eq!(buf.robot_past_len(), TRACK_LENGTH);
    }
}
