//! Passive recorder of a topological map during the teleoperated mapping pass.
//!
//! Fed once per control step with the robot's pose estimate in the map frame
//! (normally the raw visual odometry of the mapping run: the paper assumes
//! the teleoperated motion is smooth enough for odometry to be accurate), the
//! camera frame, the marker detections and, in simulation, the ground-truth
//! pose. It never commands the robot.

use std::collections::BTreeMap;

use selfi_core::{CameraFrame, GroundTruth, MarkerDetection, Observation, Pose2};
use serde::{Deserialize, Serialize};

use crate::error::{NavError, check};
use crate::topological_map::{MapNode, MarkerRecord, TopologicalMap};

/// Slack on the node clock so that a clock accumulated in `f32` steps of
/// `1/3` s still records a node every 6 steps (s).
const CLOCK_TOLERANCE: f32 = 1e-3;

/// Parameters of the recorder.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapRecorderConfig {
    /// Time between two recorded nodes (default: `2.0` s, i.e. the paper's 0.5 Hz).
    pub node_period: f32,
    /// A marker's first pass ends once it has gone undetected for longer than
    /// this; later sightings (e.g. on the closing overlap) are ignored
    /// (default: `3.0` s).
    pub marker_pass_gap: f32,
    /// A node at the end of the run closer than this to node 0 duplicates
    /// node 0 and is dropped by [`MapRecorder::finish`] (default: `0.5` m).
    pub closure_radius: f32,
    /// [`MapRecorder::finish`] fails if, after closing, the last node is
    /// farther than this from node 0: the run did not return to its start
    /// (default: `3.0` m).
    pub max_closure_gap: f32,
}

impl Default for MapRecorderConfig {
    fn default() -> Self {
        Self {
            node_period: 2.0,
            marker_pass_gap: 3.0,
            closure_radius: 0.5,
            max_closure_gap: 3.0,
        }
    }
}

impl MapRecorderConfig {
    /// Check that every duration and distance is positive and finite, and
    /// that `closure_radius <= max_closure_gap`.
    pub fn validate(&self) -> Result<(), NavError> {
        let positive = |x: f32| x.is_finite() && x > 0.0;
        check(
            positive(self.node_period),
            "MapRecorderConfig.node_period",
            self.node_period,
            "must be a positive number of seconds",
        )?;
        check(
            positive(self.marker_pass_gap),
            "MapRecorderConfig.marker_pass_gap",
            self.marker_pass_gap,
            "must be a positive number of seconds",
        )?;
        check(
            self.closure_radius.is_finite() && self.closure_radius >= 0.0,
            "MapRecorderConfig.closure_radius",
            self.closure_radius,
            "must be a non-negative distance in metres",
        )?;
        check(
            positive(self.max_closure_gap) && self.max_closure_gap >= self.closure_radius,
            "MapRecorderConfig.max_closure_gap",
            self.max_closure_gap,
            "must be a positive distance in metres, at least closure_radius",
        )
    }
}

/// Best sighting of one marker during its first pass.
#[derive(Debug, Clone, Copy)]
struct MarkerPass {
    record: MarkerRecord,
    /// Distance robot -> marker of the kept sighting (m).
    distance: f32,
    /// Time of the last detection (s).
    last_seen: f32,
    /// The first pass is over; the record is frozen.
    closed: bool,
}

/// Records nodes every `node_period` and the closest first-pass sighting of
/// each marker.
#[derive(Debug, Clone)]
pub struct MapRecorder {
    config: MapRecorderConfig,
    nodes: Vec<MapNode>,
    last_node_time: Option<f32>,
    markers: BTreeMap<u32, MarkerPass>,
    /// Marker ids in order of first sighting.
    marker_order: Vec<u32>,
    odometry_session: Option<u32>,
}

impl MapRecorder {
    /// Start an empty recording.
    pub fn new(config: MapRecorderConfig) -> Result<Self, NavError> {
        config.validate()?;
        Ok(Self {
            config,
            nodes: Vec::new(),
            last_node_time: None,
            markers: BTreeMap::new(),
            marker_order: Vec::new(),
            odometry_session: None,
        })
    }

    /// Number of nodes recorded so far.
    pub fn nodes_recorded(&self) -> usize {
        self.nodes.len()
    }

    /// Feed one control step.
    ///
    /// * `time`: time since the start of the run (s).
    /// * `pose`: robot pose in the map frame.
    /// * `frame`: the camera frame, stored as the goal image if a node is due.
    /// * `markers`: markers detected this step, poses in the robot frame.
    /// * `pose_gt`: ground-truth world pose, stored with the node if present.
    ///
    /// The first call records a node; later calls record one when at least
    /// `node_period` has elapsed since the previous node.
    pub fn record(
        &mut self,
        time: f32,
        pose: &Pose2,
        frame: &CameraFrame,
        markers: &[MarkerDetection],
        pose_gt: Option<&Pose2>,
    ) {
        let due = self
            .last_node_time
            .is_none_or(|t| time - t >= self.config.node_period - CLOCK_TOLERANCE);
        if due {
            self.nodes.push(MapNode {
                goal_image: frame.clone(),
                pose: *pose,
                pose_gt: pose_gt.copied(),
            });
            self.last_node_time = Some(time);
        }
        self.record_markers(time, pose, markers);
    }

    /// Feed one control step from an observation, using the raw odometry
    /// pose as the map-frame pose and the ground-truth robot pose if given.
    ///
    /// Fails if the odometry rebooted since the first call, which would make
    /// the map frame jump; nothing is recorded for that step.
    pub fn record_observation(
        &mut self,
        obs: &Observation,
        gt: Option<&GroundTruth>,
    ) -> Result<(), NavError> {
        let session = obs.odometry.session;
        match self.odometry_session {
            Some(from) if from != session => {
                return Err(NavError::OdometryRebootDuringMapping { from, to: session });
            }
            _ => self.odometry_session = Some(session),
        }
        self.record(
            obs.time,
            &obs.odometry.pose,
            &obs.frame,
            &obs.markers,
            gt.map(|g| &g.robot_pose),
        );
        Ok(())
    }

    fn record_markers(&mut self, time: f32, pose: &Pose2, markers: &[MarkerDetection]) {
        for pass in self.markers.values_mut() {
            if time - pass.last_seen > self.config.marker_pass_gap {
                pass.closed = true;
            }
        }
        for det in markers {
            let distance = det.pose_in_robot.translation.vector.norm();
            let record = MarkerRecord {
                id: det.id,
                robot_pose: *pose,
                marker_in_robot: det.pose_in_robot,
            };
            match self.markers.get_mut(&det.id) {
                None => {
                    self.marker_order.push(det.id);
                    self.markers.insert(
                        det.id,
                        MarkerPass {
                            record,
                            distance,
                            last_seen: time,
                            closed: false,
                        },
                    );
                }
                Some(pass) if !pass.closed => {
                    pass.last_seen = time;
                    if distance < pass.distance {
                        pass.record = record;
                        pass.distance = distance;
                    }
                }
                Some(_) => {}
            }
        }
    }

    /// Close the loop and return the map.
    ///
    /// The run is expected to drive the whole route and come back to its
    /// start (possibly a little past it). Among the nodes of the second half
    /// of the run, the one closest to node 0 is the closure point `k`:
    /// * nodes after `k` retrace the beginning of the route and are dropped;
    /// * node `k` itself is dropped too when it lies within `closure_radius`
    ///   of node 0 (it is the same place as node 0).
    ///
    /// The stored route is therefore cyclic without duplicates: the successor
    /// of the last node is node 0. Fails with [`NavError::RouteNotClosed`] if
    /// the last kept node is farther than `max_closure_gap` from node 0, and
    /// with the errors of [`TopologicalMap::validate`].
    pub fn finish(mut self) -> Result<TopologicalMap, NavError> {
        let n = self.nodes.len();
        if n < TopologicalMap::MIN_NODES {
            return Err(NavError::MapTooSmall {
                nodes: n,
                min: TopologicalMap::MIN_NODES,
            });
        }
        let start = self.nodes[0].pose.translation.vector;
        let dist0 = |node: &MapNode| (node.pose.translation.vector - start).norm();
        let first_candidate = (n / 2).max(1);
        let k = (first_candidate..n)
            .min_by(|&a, &b| dist0(&self.nodes[a]).total_cmp(&dist0(&self.nodes[b])))
            .unwrap_or(n - 1);
        let keep = if dist0(&self.nodes[k]) < self.config.closure_radius {
            k
        } else {
            k + 1
        };
        self.nodes.truncate(keep);
        let gap = self.nodes.last().map(dist0).unwrap_or(0.0);
        if gap > self.config.max_closure_gap {
            return Err(NavError::RouteNotClosed {
                gap,
                max_gap: self.config.max_closure_gap,
            });
        }
        let markers = self
            .marker_order
            .iter()
            .map(|id| self.markers[id].record)
            .collect();
        let map = TopologicalMap {
            nodes: self.nodes,
            markers,
        };
        map.validate()?;
        Ok(map)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use selfi_core::constants::CONTROL_DT;
    use selfi_core::pose_from_xyt;

    /// Pose at arc length `s` on a 4 m x 4 m square loop starting at the origin.
    fn square_loop(s: f32) -> Pose2 {
        let s = s.rem_euclid(16.0);
        let (x, y, t) = match s {
            s if s < 4.0 => (s, 0.0, 0.0),
            s if s < 8.0 => (4.0, s - 4.0, std::f32::consts::FRAC_PI_2),
            s if s < 12.0 => (12.0 - s, 4.0, std::f32::consts::PI),
            s => (0.0, 16.0 - s, -std::f32::consts::FRAC_PI_2),
        };
        pose_from_xyt(x, y, t)
    }

    /// Drive the square at 0.5 m/s for `steps` steps, with a marker sighting
    /// `det(step)`.
    fn drive(
        steps: usize,
        det: impl Fn(usize) -> Vec<MarkerDetection>,
    ) -> Result<TopologicalMap, NavError> {
        let mut rec = MapRecorder::new(MapRecorderConfig::default())?;
        let frame = CameraFrame::black(2);
        for k in 0..steps {
            let t = k as f32 * CONTROL_DT;
            let p = square_loop(0.5 * t);
            let gt = pose_from_xyt(p.translation.x + 100.0, p.translation.y, 0.0);
            rec.record(t, &p, &frame, &det(k), Some(&gt));
        }
        rec.finish()
    }

    #[test]
    fn nodes_every_two_seconds_and_loop_closed() {
        // 16 m at 0.5 m/s = 32 s = 96 steps; steps 0..=96 end on the start.
        // Nodes every 6 steps (1 m): t = 0, 2, ..., 32 s -> 17 nodes; the
        // last one (t = 32 s) is node 0 again and is dropped -> 16 nodes.
        let map = drive(97, |_| vec![]).unwrap();
        assert_eq!(map.len(), 16);
        for (i, n) in map.nodes.iter().enumerate() {
            let expected = square_loop(i as f32);
            assert_relative_eq!(
                (n.pose.translation.vector - expected.translation.vector).norm(),
                0.0,
                epsilon = 1e-4
            );
            assert_relative_eq!(
                n.pose_gt.unwrap().translation.x,
                expected.translation.x + 100.0,
                epsilon = 1e-4
            );
        }
        assert_relative_eq!(map.route_length(), 16.0, epsilon = 1e-3);
    }

    #[test]
    fn overshoot_past_the_start_is_trimmed() {
        // 3 extra metres past the start: nodes at 17, 18, 19 m retrace nodes 1..3.
        let map = drive(97 + 18, |_| vec![]).unwrap();
        assert_eq!(map.len(), 16);
    }

    #[test]
    fn run_that_stops_short_keeps_its_last_node() {
        // Stop at 15.4 m: last node at 15 m (1 m from the start) is kept.
        let map = drive(93, |_| vec![]).unwrap();
        assert_eq!(map.len(), 16);
        assert_relative_eq!(map.nodes[15].pose.translation.y, 1.0, epsilon = 1e-4);
    }

    #[test]
    fn open_route_is_rejected() {
        // Half a loop: the second-half node closest to the start is 4 m away.
        let err = drive(49, |_| vec![]).unwrap_err();
        assert!(matches!(err, NavError::RouteNotClosed { .. }), "{err:?}");
    }

    #[test]
    fn marker_keeps_closest_first_pass_sighting() {
        // Marker 3 seen at steps 10..14 at distances 3.0, 2.0, 1.0, 1.5, 2.5 m,
        // then again at step 95 (closing overlap) at 0.2 m: ignored.
        let dists = [3.0, 2.0, 1.0, 1.5, 2.5];
        let map = drive(97, |k| match k {
            10..=14 => vec![MarkerDetection {
                id: 3,
                pose_in_robot: pose_from_xyt(dists[k - 10], 0.0, 0.0),
            }],
            95 => vec![MarkerDetection {
                id: 3,
                pose_in_robot: pose_from_xyt(0.2, 0.0, 0.0),
            }],
            _ => vec![],
        })
        .unwrap();
        assert_eq!(map.markers.len(), 1);
        let m = map.markers[0];
        assert_eq!(m.id, 3);
        assert_relative_eq!(m.marker_in_robot.translation.x, 1.0);
        // Recorded at step 12, t = 4 s, arc length 2 m.
        assert_relative_eq!(m.robot_pose.translation.x, 2.0, epsilon = 1e-4);
    }

    #[test]
    fn odometry_reboot_during_mapping_is_an_error() {
        let mut rec = MapRecorder::new(MapRecorderConfig::default()).unwrap();
        let mut obs = Observation::empty(2);
        rec.record_observation(&obs, None).unwrap();
        obs.time = 1.0;
        obs.odometry.session = 1;
        assert_eq!(
            rec.record_observation(&obs, None),
            Err(NavError::OdometryRebootDuringMapping { from: 0, to: 1 })
        );
        assert_eq!(rec.nodes_recorded(), 1);
    }

    #[test]
    fn validate_names_the_field() {
        let cfg = MapRecorderConfig {
            node_period: 0.0,
            ..MapRecorderConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(NavError::InvalidConfig {
                field: "MapRecorderConfig.node_period",
                ..
            })
        ));
    }
}
