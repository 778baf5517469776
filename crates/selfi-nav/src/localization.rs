//! Robot pose estimation with AR markers (SPEC S3.2, paper appendix "Robot
//! pose estimation with AR markers").
//!
//! Notation (all SE(2) transforms, `T_a_b` maps frame-`b` points into frame `a`):
//! * `T^vo_t`: robot pose in the current visual-odometry frame (drifts).
//! * `T^g_i`, `T^{AR_g}_i`: robot pose in the map frame and marker pose in
//!   the robot frame, recorded by the mapping run for marker `i`.
//! * `T^{AR_r}_i`: marker pose in the robot frame, detected online.
//! * `T^c_i`: correction from the odometry frame to the map frame.
//!
//! Online the estimate is `T = T^c_i * T^vo_t` (paper Eqn. pest_1). On
//! detecting marker `i` the robot is at `T = T^g_i * T^{AR_g}_i *
//! (T^{AR_r}_i)^{-1}` (Eqn. pest_2), hence
//! `T^c_i = T^g_i * T^{AR_g}_i * (T^vo_t * T^{AR_r}_i)^{-1}`, kept until the
//! next detection.
//!
//! **Odometry reboots.** After a reboot (`OdometryReading::session` changes)
//! the odometry reports poses in a new, arbitrary frame, so the old `T^c` is
//! meaningless. Until the next marker the localizer re-anchors the new frame
//! on its last estimate: `T^c = T_last * (T^vo_new)^{-1}`, which makes the
//! estimate continuous across the reboot. The motion made during the reboot
//! step itself is lost (at most one control step of motion, <= 0.17 m at
//! 0.5 m/s); the next marker removes it.

use std::collections::BTreeMap;

use selfi_core::{MarkerDetection, OdometryReading, Pose2};
use serde::{Deserialize, Serialize};

use crate::error::{NavError, check};
use crate::topological_map::{MarkerRecord, TopologicalMap};

/// Parameters of the marker localizer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MarkerLocalizerConfig {
    /// Detections of markers farther than this from the robot are ignored:
    /// the marker's orientation error grows with distance and moves the
    /// corrected pose by `distance * angle_error` (default: `5.0` m).
    pub max_marker_distance: f32,
}

impl Default for MarkerLocalizerConfig {
    fn default() -> Self {
        Self {
            max_marker_distance: 5.0,
        }
    }
}

impl MarkerLocalizerConfig {
    /// Check that `max_marker_distance` is a positive distance.
    pub fn validate(&self) -> Result<(), NavError> {
        check(
            self.max_marker_distance > 0.0 && !self.max_marker_distance.is_nan(),
            "MarkerLocalizerConfig.max_marker_distance",
            self.max_marker_distance,
            "must be a positive distance in metres",
        )
    }
}

/// Odometry + AR-marker localizer in the map frame.
#[derive(Debug, Clone)]
pub struct MarkerLocalizer {
    config: MarkerLocalizerConfig,
    /// Marker poses in the map frame, `T^g_i * T^{AR_g}_i`, by id.
    markers_in_map: BTreeMap<u32, Pose2>,
    /// Odometry-to-map correction `T^c`.
    correction: Pose2,
    /// Odometry session the correction belongs to; `None` before the first reading.
    session: Option<u32>,
    /// Last estimate `T`.
    estimate: Pose2,
    /// Marker used by the last correction, if any since the reset.
    last_marker: Option<u32>,
    /// Marker used in the most recent update, if any.
    marker_this_step: Option<u32>,
    /// Odometry reboots handled since the reset.
    reboots: usize,
}

impl MarkerLocalizer {
    /// Build a localizer from the mapping run's marker records.
    pub fn new(records: &[MarkerRecord], config: MarkerLocalizerConfig) -> Result<Self, NavError> {
        config.validate()?;
        let mut markers_in_map = BTreeMap::new();
        for r in records {
            if markers_in_map.insert(r.id, r.marker_in_map()).is_some() {
                return Err(NavError::DuplicateMarker { id: r.id });
            }
        }
        Ok(Self {
            config,
            markers_in_map,
            correction: Pose2::identity(),
            session: None,
            estimate: Pose2::identity(),
            last_marker: None,
            marker_this_step: None,
            reboots: 0,
        })
    }

    /// Build a localizer from a map's marker records.
    pub fn from_map(map: &TopologicalMap, config: MarkerLocalizerConfig) -> Result<Self, NavError> {
        Self::new(&map.markers, config)
    }

    /// Start an episode: the robot is at `initial_pose` (map frame) while the
    /// odometry reads `odometry`. Sets `T^c = initial_pose * (T^vo)^{-1}`.
    ///
    /// Without a reset, the first [`Self::update`] takes the map frame to be
    /// the odometry frame (`T^c = I`) until a marker is seen.
    pub fn reset(&mut self, initial_pose: &Pose2, odometry: &OdometryReading) {
        self.correction = initial_pose * odometry.pose.inverse();
        self.session = Some(odometry.session);
        self.estimate = *initial_pose;
        self.last_marker = None;
        self.marker_this_step = None;
        self.reboots = 0;
    }

    /// Update with this step's odometry and marker detections; returns the
    /// pose estimate `T` in the map frame.
    ///
    /// Of several known markers detected in one step, the closest one is used;
    /// unknown ids and markers beyond `max_marker_distance` are ignored.
    pub fn update(&mut self, odometry: &OdometryReading, detections: &[MarkerDetection]) -> Pose2 {
        match self.session {
            None => self.session = Some(odometry.session),
            Some(s) if s != odometry.session => {
                // Reboot: re-anchor the new odometry frame on the last estimate.
                self.correction = self.estimate * odometry.pose.inverse();
                self.session = Some(odometry.session);
                self.reboots += 1;
            }
            Some(_) => {}
        }

        self.marker_this_step = None;
        let best = detections
            .iter()
            .filter_map(|d| {
                let distance = d.pose_in_robot.translation.vector.norm();
                let in_map = self.markers_in_map.get(&d.id)?;
                (distance <= self.config.max_marker_distance).then_some((d, in_map, distance))
            })
            .min_by(|a, b| a.2.total_cmp(&b.2));
        if let Some((det, marker_in_map, _)) = best {
            // T^c_i = T^g_i * T^{AR_g}_i * (T^vo_t * T^{AR_r}_i)^{-1}
            self.correction = marker_in_map * (odometry.pose * det.pose_in_robot).inverse();
            self.last_marker = Some(det.id);
            self.marker_this_step = Some(det.id);
        }

        // T = T^c_i * T^vo_t
        self.estimate = self.correction * odometry.pose;
        self.estimate
    }

    /// Last pose estimate `T` (map frame).
    pub fn pose(&self) -> Pose2 {
        self.estimate
    }

    /// Current odometry-to-map correction `T^c`.
    pub fn correction(&self) -> Pose2 {
        self.correction
    }

    /// Id of the marker behind the current correction, if one was seen since the reset.
    pub fn last_marker(&self) -> Option<u32> {
        self.last_marker
    }

    /// Id of the marker used by the most recent update, if any.
    pub fn marker_this_step(&self) -> Option<u32> {
        self.marker_this_step
    }

    /// Odometry reboots handled since the reset.
    pub fn reboots(&self) -> usize {
        self.reboots
    }

    /// Number of markers known from the map.
    pub fn known_markers(&self) -> usize {
        self.markers_in_map.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use selfi_core::pose::wrap_angle;
    use selfi_core::{pose_from_xyt, pose_theta};

    fn assert_pose_eq(a: &Pose2, b: &Pose2) {
        assert_relative_eq!(a.translation.x, b.translation.x, epsilon = 1e-4);
        assert_relative_eq!(a.translation.y, b.translation.y, epsilon = 1e-4);
        assert_relative_eq!(
            wrap_angle(pose_theta(a) - pose_theta(b)),
            0.0,
            epsilon = 1e-5
        );
    }

    fn record() -> MarkerRecord {
        // Mapping run: robot at (2, 0) facing +x saw marker 4 at (1, 0.5),
        // facing the robot's left: the marker is at (3, 0.5, pi/2) in the map.
        MarkerRecord {
            id: 4,
            robot_pose: pose_from_xyt(2.0, 0.0, 0.0),
            marker_in_robot: pose_from_xyt(1.0, 0.5, std::f32::consts::FRAC_PI_2),
        }
    }

    #[test]
    fn marker_detection_recovers_the_true_pose() {
        let mut loc = MarkerLocalizer::new(&[record()], MarkerLocalizerConfig::default()).unwrap();
        // The odometry frame sits at (-7, 3, 1.2) in the map frame and has
        // drifted: it reports the robot 0.8 m and 0.3 rad away from the truth.
        let vo_frame = pose_from_xyt(-7.0, 3.0, 1.2);
        let truth = pose_from_xyt(2.5, 0.2, 0.1);
        let drift = pose_from_xyt(0.8, -0.2, 0.3);
        let vo = OdometryReading {
            pose: drift * vo_frame.inverse() * truth,
            session: 0,
        };
        loc.reset(&Pose2::identity(), &vo);
        let marker_in_map = pose_from_xyt(3.0, 0.5, std::f32::consts::FRAC_PI_2);
        let det = MarkerDetection {
            id: 4,
            pose_in_robot: truth.inverse() * marker_in_map,
        };
        let est = loc.update(&vo, &[det]);
        assert_pose_eq(&est, &truth);
        assert_eq!(loc.last_marker(), Some(4));
        assert_eq!(loc.marker_this_step(), Some(4));

        // The correction is kept: moving 1 m forward in odometry moves the
        // estimate 1 m forward in the map.
        let vo2 = OdometryReading {
            pose: vo.pose * pose_from_xyt(1.0, 0.0, 0.0),
            session: 0,
        };
        let est2 = loc.update(&vo2, &[]);
        assert_pose_eq(&est2, &(truth * pose_from_xyt(1.0, 0.0, 0.0)));
        assert_eq!(loc.marker_this_step(), None);
        assert_eq!(loc.last_marker(), Some(4));
    }

    #[test]
    fn reset_aligns_odometry_with_the_initial_pose() {
        let mut loc = MarkerLocalizer::new(&[], MarkerLocalizerConfig::default()).unwrap();
        let vo = OdometryReading {
            pose: pose_from_xyt(10.0, -4.0, 2.0),
            session: 3,
        };
        let start = pose_from_xyt(1.0, 1.0, 0.5);
        loc.reset(&start, &vo);
        assert_pose_eq(&loc.update(&vo, &[]), &start);
        // Turning 0.5 rad in place in odometry turns the estimate by 0.5 rad.
        let turned = OdometryReading {
            pose: vo.pose * pose_from_xyt(0.0, 0.0, 0.5),
            session: 3,
        };
        assert_pose_eq(&loc.update(&turned, &[]), &pose_from_xyt(1.0, 1.0, 1.0));
    }

    #[test]
    fn reboot_keeps_the_estimate_continuous() {
        let mut loc = MarkerLocalizer::new(&[], MarkerLocalizerConfig::default()).unwrap();
        let start = pose_from_xyt(5.0, 5.0, 0.0);
        loc.reset(
            &start,
            &OdometryReading {
                pose: Pose2::identity(),
                session: 0,
            },
        );
        loc.update(
            &OdometryReading {
                pose: pose_from_xyt(2.0, 0.0, 0.0),
                session: 0,
            },
            &[],
        );
        // Reboot: the new frame is arbitrary; the robot did not move.
        let rebooted = OdometryReading {
            pose: pose_from_xyt(-30.0, 12.0, -2.5),
            session: 1,
        };
        let est = loc.update(&rebooted, &[]);
        assert_pose_eq(&est, &pose_from_xyt(7.0, 5.0, 0.0));
        assert_eq!(loc.reboots(), 1);
        // Then 1 m forward in the new frame: 1 m forward in the map.
        let moved = OdometryReading {
            pose: rebooted.pose * pose_from_xyt(1.0, 0.0, 0.0),
            session: 1,
        };
        assert_pose_eq(&loc.update(&moved, &[]), &pose_from_xyt(8.0, 5.0, 0.0));
    }

    #[test]
    fn unknown_and_far_markers_are_ignored_and_the_closest_is_used() {
        let mut loc = MarkerLocalizer::new(&[record()], MarkerLocalizerConfig::default()).unwrap();
        let vo = OdometryReading {
            pose: Pose2::identity(),
            session: 0,
        };
        loc.reset(&Pose2::identity(), &vo);
        let unknown = MarkerDetection {
            id: 99,
            pose_in_robot: pose_from_xyt(1.0, 0.0, 0.0),
        };
        let far = MarkerDetection {
            id: 4,
            pose_in_robot: pose_from_xyt(6.0, 0.0, 0.0),
        };
        assert_pose_eq(&loc.update(&vo, &[unknown, far]), &Pose2::identity());
        assert_eq!(loc.last_marker(), None);

        // Two sightings of marker 4 (as if two detector hypotheses): the
        // closer one (1 m) defines the pose.
        let marker_in_map = pose_from_xyt(3.0, 0.5, std::f32::consts::FRAC_PI_2);
        let near = MarkerDetection {
            id: 4,
            pose_in_robot: pose_from_xyt(1.0, 0.0, 0.0),
        };
        let farther = MarkerDetection {
            id: 4,
            pose_in_robot: pose_from_xyt(2.0, 0.0, 0.0),
        };
        let est = loc.update(&vo, &[farther, near]);
        assert_pose_eq(&est, &(marker_in_map * near.pose_in_robot.inverse()));
    }

    #[test]
    fn duplicate_records_and_bad_config_are_rejected() {
        assert_eq!(
            MarkerLocalizer::new(&[record(), record()], MarkerLocalizerConfig::default()).err(),
            Some(NavError::DuplicateMarker { id: 4 })
        );
        let cfg = MarkerLocalizerConfig {
            max_marker_distance: 0.0,
        };
        assert!(matches!(
            cfg.validate(),
            Err(NavError::InvalidConfig {
                field: "MarkerLocalizerConfig.max_marker_distance",
                ..
            })
        ));
    }
}
