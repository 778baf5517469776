//! The navigation stack: from a raw [`Observation`] to a [`ControlInput`].
//!
//! Per control step, in this order: localize with odometry and markers
//! (S3.2), update the current and goal node (S3.1), compute the local goal
//! `g = T^{-1} T_g`, estimate the point cloud (S4.1) and update the
//! pedestrian and robot tracks (S4.2). Ground truth, when given, only fills
//! [`ControlInput::privileged`].

use selfi_core::{Action, GroundTruth, Observation, Pose2};
use serde::{Deserialize, Serialize};

use crate::controller::{ControlInput, Privileged};
use crate::error::NavError;
use crate::goal_selection::{GoalTracker, GoalTrackerConfig};
use crate::localization::{MarkerLocalizer, MarkerLocalizerConfig};
use crate::pedestrian_tracks::{TrackBuffer, TrackBufferConfig};
use crate::point_cloud::{PointCloudEstimator, PointCloudEstimatorConfig};
use crate::topological_map::TopologicalMap;

/// Configuration of every part of the stack.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavigationStackConfig {
    /// Marker localizer.
    pub localizer: MarkerLocalizerConfig,
    /// Goal tracker.
    pub goal: GoalTrackerConfig,
    /// Point-cloud estimator.
    pub point_cloud: PointCloudEstimatorConfig,
    /// Pedestrian track buffer.
    pub tracks: TrackBufferConfig,
}

impl NavigationStackConfig {
    /// Validate every part.
    pub fn validate(&self) -> Result<(), NavError> {
        self.localizer.validate()?;
        self.goal.validate()?;
        self.point_cloud.validate()?;
        self.tracks.validate()
    }
}

/// Localization, goal selection and perception estimates over one map.
#[derive(Debug, Clone)]
pub struct NavigationStack {
    map: TopologicalMap,
    localizer: MarkerLocalizer,
    goal: GoalTracker,
    point_cloud: PointCloudEstimator,
    tracks: TrackBuffer,
    /// Map-frame pose the next episode starts from; `None` once started.
    pending_start: Option<Pose2>,
}

impl NavigationStack {
    /// Build the stack over a validated map. Ready for an episode starting at
    /// node 0 (as after [`Self::reset`]).
    pub fn new(map: TopologicalMap, config: NavigationStackConfig) -> Result<Self, NavError> {
        config.validate()?;
        map.validate()?;
        let localizer = MarkerLocalizer::from_map(&map, config.localizer)?;
        let goal = GoalTracker::from_map(&map, config.goal)?;
        let start = map.nodes[0].pose;
        Ok(Self {
            localizer,
            goal,
            point_cloud: PointCloudEstimator::new(config.point_cloud)?,
            tracks: TrackBuffer::new(config.tracks)?,
            map,
            pending_start: Some(start),
        })
    }

    /// Start a new episode at the route's start: the robot is assumed to
    /// stand at node 0's pose (where the mapping run started), so the first
    /// [`Self::update`] aligns the odometry with it. A marker in view at that
    /// step overrides the assumption.
    pub fn reset(&mut self) {
        self.reset_at(self.map.nodes[0].pose);
    }

    /// Start a new episode with the robot at `pose` in the map frame.
    pub fn reset_at(&mut self, pose: Pose2) {
        self.pending_start = Some(pose);
        self.tracks.reset();
    }

    /// Process one control step.
    ///
    /// `previous_action` is the command executed at the previous step (passed
    /// through to the controller). `gt` is the ground truth of this step if
    /// the robot has one: with it and the map's ground-truth node poses the
    /// privileged local goal is filled in.
    pub fn update(
        &mut self,
        obs: &Observation,
        previous_action: Action,
        gt: Option<&GroundTruth>,
    ) -> ControlInput {
        let first = self.pending_start.take();
        if let Some(start) = first {
            self.localizer.reset(&start, &obs.odometry);
        }
        let pose = self.localizer.update(&obs.odometry, &obs.markers);
        if first.is_some() {
            self.goal.reset(&pose.translation.vector);
        } else {
            self.goal.update(&pose.translation.vector);
        }

        let goal_index = self.goal.goal_index();
        let goal_node = &self.map.nodes[goal_index];
        let local_goal = pose.inv_mul(&goal_node.pose);
        let privileged = match (gt, goal_node.pose_gt) {
            (Some(gt), Some(goal_gt)) => Some(Privileged {
                local_goal_gt: gt.robot_pose.inv_mul(&goal_gt),
            }),
            _ => None,
        };

        let point_cloud = self.point_cloud.estimate(&obs.depth);
        self.tracks.update(&pose, &obs.pedestrians);

        ControlInput {
            observation: obs.clone(),
            pose,
            current_node: self.goal.current(),
            goal_index,
            goal_image: goal_node.goal_image.clone(),
            local_goal,
            point_cloud,
            pedestrian_tracks: self.tracks.tracks(),
            robot_past: self.tracks.robot_past(),
            previous_action,
            privileged,
        }
    }

    /// The map.
    pub fn map(&self) -> &TopologicalMap {
        &self.map
    }

    /// The localizer.
    pub fn localizer(&self) -> &MarkerLocalizer {
        &self.localizer
    }

    /// The goal tracker (current node, laps, progress).
    pub fn goal_tracker(&self) -> &GoalTracker {
        &self.goal
    }

    /// Latest pose estimate (map frame).
    pub fn pose(&self) -> Pose2 {
        self.localizer.pose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_fixtures::observation;
    use approx::assert_relative_eq;
    use nalgebra::Vector2;
    use selfi_core::constants::TRACK_LENGTH;
    use selfi_core::pose::wrap_angle;
    use selfi_core::{
        CameraFrame, MarkerDetection, OdometryReading, PedestrianDetection, pose_from_xyt,
        pose_theta,
    };

    use crate::topological_map::{MapNode, MarkerRecord};

    /// Square loop 8 m x 8 m, nodes every 1 m (32 nodes), map frame = world
    /// frame shifted by (+100, 0); a marker at (4, -1) facing +y.
    fn map() -> TopologicalMap {
        let mut nodes = Vec::new();
        for i in 0..32 {
            let s = i as f32;
            let (x, y, t) = match i {
                0..8 => (s, 0.0, 0.0),
                8..16 => (8.0, s - 8.0, std::f32::consts::FRAC_PI_2),
                16..24 => (24.0 - s, 8.0, std::f32::consts::PI),
                _ => (0.0, 32.0 - s, -std::f32::consts::FRAC_PI_2),
            };
            let mut img = CameraFrame::black(2);
            img.data[0] = i as u8;
            nodes.push(MapNode {
                goal_image: img,
                pose: pose_from_xyt(x, y, t),
                pose_gt: Some(pose_from_xyt(x + 100.0, y, t)),
            });
        }
        TopologicalMap {
            nodes,
            markers: vec![MarkerRecord {
                id: 1,
                robot_pose: pose_from_xyt(3.0, 0.0, 0.0),
                marker_in_robot: pose_from_xyt(1.0, -1.0, std::f32::consts::FRAC_PI_2),
            }],
        }
    }

    fn gt(robot_pose: Pose2) -> GroundTruth {
        GroundTruth {
            time: 0.0,
            robot_pose,
            robot_velocity: Action::STOP,
            applied_command: Action::STOP,
            pedestrians: vec![],
            contacts: vec![],
            on_uneven_floor: false,
            nearest_pedestrian: None,
            nearest_static: 10.0,
        }
    }

    #[test]
    fn first_step_aligns_with_node_zero_and_targets_node_one() {
        let mut stack = NavigationStack::new(map(), NavigationStackConfig::default()).unwrap();
        let vo = OdometryReading {
            pose: pose_from_xyt(-5.0, 2.0, 0.7),
            session: 0,
        };
        let input = stack.update(
            &observation(vo, vec![], vec![]),
            Action::new(0.1, 0.2),
            None,
        );
        assert_relative_eq!(input.pose.translation.vector.norm(), 0.0, epsilon = 1e-5);
        assert_eq!(input.current_node, 0);
        assert_eq!(input.goal_index, 1);
        assert_eq!(input.goal_image.data[0], 1);
        assert_relative_eq!(
            input.local_goal.translation.vector,
            Vector2::new(1.0, 0.0),
            epsilon = 1e-5
        );
        assert_eq!(input.previous_action, Action::new(0.1, 0.2));
        assert!(input.privileged.is_none());
    }

    #[test]
    fn drives_along_the_route_with_markers_and_privileged_goal() {
        let mut stack = NavigationStack::new(map(), NavigationStackConfig::default()).unwrap();
        // Odometry frame: arbitrary, and a 10 % scale error (drift).
        let vo_frame = pose_from_xyt(3.0, -4.0, -0.4);
        let world_from_map = pose_from_xyt(100.0, 0.0, 0.0);
        let marker_in_map = pose_from_xyt(4.0, -1.0, std::f32::consts::FRAC_PI_2);
        let mut last = None;
        for k in 0..=70 {
            // Along the first side at 0.1 m per step (x = 0 .. 7).
            let truth = pose_from_xyt(0.1 * k as f32, 0.0, 0.0);
            let drifted = pose_from_xyt(1.1 * truth.translation.x, 0.0, 0.0);
            let vo = OdometryReading {
                pose: vo_frame.inverse() * drifted,
                session: 0,
            };
            let markers = if (30..=35).contains(&k) {
                vec![MarkerDetection {
                    id: 1,
                    pose_in_robot: truth.inverse() * marker_in_map,
                }]
            } else {
                vec![]
            };
            let peds = vec![PedestrianDetection {
                track_id: 9,
                position: truth
                    .inverse()
                    .transform_point(&nalgebra::Point2::new(6.0, 1.0))
                    .coords,
            }];
            let input = stack.update(
                &observation(vo, markers, peds),
                Action::STOP,
                Some(&gt(world_from_map * truth)),
            );
            if k == 35 {
                // Last marker sighting: the estimate is the truth.
                assert_relative_eq!(input.pose.translation.x, 3.5, epsilon = 1e-4);
            }
            last = Some((input, truth));
        }
        let (input, truth) = last.unwrap();
        // After the marker at x = 3.5 the 10 % scale error accumulates again:
        // estimate x = 3.5 + 1.1 * 3.5 = 7.35 while the truth is 7.0.
        assert_relative_eq!(input.pose.translation.x, 7.35, epsilon = 1e-3);
        assert_eq!(input.current_node, 7);
        assert_eq!(input.goal_index, 8);
        // Estimated goal: node 8 at (8, 0) seen from 7.35.
        assert_relative_eq!(input.local_goal.translation.x, 0.65, epsilon = 1e-3);
        // Privileged goal: node 8's ground truth seen from the true pose.
        let p = input.privileged.unwrap();
        assert_relative_eq!(
            p.local_goal_gt.translation.x,
            8.0 - truth.translation.x,
            epsilon = 1e-3
        );
        assert_relative_eq!(
            wrap_angle(pose_theta(&p.local_goal_gt) - std::f32::consts::FRAC_PI_2),
            0.0,
            epsilon = 1e-5
        );
        // The static pedestrian at (6, 1): positions in the robot frame.
        assert_eq!(input.pedestrian_tracks.len(), 1);
        let track = &input.pedestrian_tracks[0];
        assert_eq!(track.valid, [true; TRACK_LENGTH]);
        // Stored with the estimated pose, so it carries the localization error:
        // newest slot is exactly the detection, (6 - 7, 1) = (-1, 1).
        assert_relative_eq!(track.latest(), Vector2::new(-1.0, 1.0), epsilon = 1e-4);
        assert_relative_eq!(
            input.robot_past[TRACK_LENGTH - 1].translation.vector.norm(),
            0.0,
            epsilon = 1e-6
        );
        // Robot past: 7 steps back at 0.11 m per estimated step.
        assert_relative_eq!(input.robot_past[0].translation.x, -0.77, epsilon = 1e-3);
    }

    #[test]
    fn reset_starts_a_new_episode() {
        let mut stack = NavigationStack::new(map(), NavigationStackConfig::default()).unwrap();
        let vo = OdometryReading {
            pose: Pose2::identity(),
            session: 0,
        };
        stack.update(&observation(vo, vec![], vec![]), Action::STOP, None);
        // New episode starting on the second side, at node 10 = (8, 2).
        stack.reset_at(pose_from_xyt(8.0, 2.0, std::f32::consts::FRAC_PI_2));
        let vo2 = OdometryReading {
            pose: pose_from_xyt(50.0, 0.0, 0.0),
            session: 4,
        };
        let input = stack.update(&observation(vo2, vec![], vec![]), Action::STOP, None);
        assert_eq!(input.current_node, 10);
        assert_eq!(input.goal_index, 11);
        assert_eq!(stack.goal_tracker().laps_completed(), 0);
        assert_relative_eq!(
            input.local_goal.translation.vector,
            Vector2::new(1.0, 0.0),
            epsilon = 1e-5
        );
    }
}
