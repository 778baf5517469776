//! The topological map of a closed route (SPEC S2.5, paper "Robotic system").
//!
//! A map is what the teleoperated mapping pass leaves behind: goal images with
//! their global poses `{I^g_i, p^g_i}` recorded at 0.5 Hz, and, for the
//! AR-marker localization (S3.2), one record `{T^g_i, T^{AR_g}_i}` per marker.
//!
//! **Frame.** Every non-privileged pose in the map is expressed in the *map
//! frame*: the visual-odometry frame of the mapping run. The online
//! localizer re-expresses the robot in that frame, so goals and the robot pose
//! are always compared in the same frame.
//!
//! **Closed route.** The route is a loop: node 0 is the successor of the last
//! node. The map stores each place once (the recorder drops the trailing
//! nodes that duplicate node 0, see [`crate::MapRecorder::finish`]), so
//! "arriving at the last node feeds the first goal image again" is the
//! wrap-around `goal = (i_c + 1) mod L`.

use nalgebra::Vector2;
use selfi_core::{CameraFrame, Pose2};
use serde::{Deserialize, Serialize};

use crate::error::NavError;

/// One node of the map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapNode {
    /// Goal image `I^g_i` recorded at the node.
    pub goal_image: CameraFrame,
    /// Node pose `p^g_i` in the map frame (the mapping run's odometry frame).
    pub pose: Pose2,
    /// Ground-truth node pose in the world frame. Privileged: used only by the
    /// `*` baseline's goal and by metrics. `None` when the mapping run had no
    /// ground truth (a real robot without motion capture).
    pub pose_gt: Option<Pose2>,
}

/// What the mapping run saw of one AR marker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MarkerRecord {
    /// Marker identifier.
    pub id: u32,
    /// Robot pose in the map frame when the marker was recorded, `T^g_i`.
    pub robot_pose: Pose2,
    /// Marker pose in the robot frame at that moment, `T^{AR_g}_i`.
    pub marker_in_robot: Pose2,
}

impl MarkerRecord {
    /// Marker pose in the map frame, `T^g_i * T^{AR_g}_i`.
    pub fn marker_in_map(&self) -> Pose2 {
        self.robot_pose * self.marker_in_robot
    }
}

/// A closed-route topological map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopologicalMap {
    /// Nodes in route order; node 0 follows the last one.
    pub nodes: Vec<MapNode>,
    /// One record per marker id, in the order of first sighting.
    pub markers: Vec<MarkerRecord>,
}

impl TopologicalMap {
    /// Minimum number of nodes of a valid route.
    pub const MIN_NODES: usize = 2;

    /// Number of nodes `L`.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the map has no node.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Index of the node after `i` on the closed route, `(i + 1) mod L`.
    ///
    /// # Panics
    /// If the map is empty.
    pub fn successor(&self, i: usize) -> usize {
        (i + 1) % self.nodes.len()
    }

    /// Node positions in the map frame (m), in route order.
    pub fn positions(&self) -> Vec<Vector2<f32>> {
        self.nodes
            .iter()
            .map(|n| n.pose.translation.vector)
            .collect()
    }

    /// Length of the closed route in the map frame, including the closing
    /// segment from the last node back to node 0 (m).
    pub fn route_length(&self) -> f32 {
        let p = self.positions();
        (0..p.len())
            .map(|i| (p[(i + 1) % p.len()] - p[i]).norm())
            .sum()
    }

    /// The record of marker `id`, if the mapping run saw it.
    pub fn marker(&self, id: u32) -> Option<&MarkerRecord> {
        self.markers.iter().find(|m| m.id == id)
    }

    /// Check that the map can drive a navigation stack: at least
    /// [`Self::MIN_NODES`] nodes, finite poses, one image size, unique marker ids.
    pub fn validate(&self) -> Result<(), NavError> {
        if self.nodes.len() < Self::MIN_NODES {
            return Err(NavError::MapTooSmall {
                nodes: self.nodes.len(),
                min: Self::MIN_NODES,
            });
        }
        let expected = self.nodes[0].goal_image.size;
        for (i, n) in self.nodes.iter().enumerate() {
            if !pose_is_finite(&n.pose) {
                return Err(NavError::NonFiniteMapPose {
                    what: format!("node {i} pose"),
                });
            }
            if n.pose_gt.is_some_and(|p| !pose_is_finite(&p)) {
                return Err(NavError::NonFiniteMapPose {
                    what: format!("node {i} ground-truth pose"),
                });
            }
            if n.goal_image.size != expected {
                return Err(NavError::InconsistentImageSize {
                    index: i,
                    size: n.goal_image.size,
                    expected,
                });
            }
        }
        for (k, m) in self.markers.iter().enumerate() {
            if !pose_is_finite(&m.robot_pose) || !pose_is_finite(&m.marker_in_robot) {
                return Err(NavError::NonFiniteMapPose {
                    what: format!("marker {} record", m.id),
                });
            }
            if self.markers[..k].iter().any(|o| o.id == m.id) {
                return Err(NavError::DuplicateMarker { id: m.id });
            }
        }
        Ok(())
    }
}

/// Whether translation and rotation of a pose are finite.
pub(crate) fn pose_is_finite(p: &Pose2) -> bool {
    p.translation.vector.iter().all(|c| c.is_finite())
        && p.rotation.re.is_finite()
        && p.rotation.im.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use selfi_core::pose_from_xyt;

    fn square_map() -> TopologicalMap {
        let corners = [(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)];
        TopologicalMap {
            nodes: corners
                .iter()
                .map(|&(x, y)| MapNode {
                    goal_image: CameraFrame::black(2),
                    pose: pose_from_xyt(x, y, 0.0),
                    pose_gt: Some(pose_from_xyt(x + 10.0, y, 0.0)),
                })
                .collect(),
            markers: vec![MarkerRecord {
                id: 7,
                robot_pose: pose_from_xyt(1.0, 0.0, std::f32::consts::FRAC_PI_2),
                marker_in_robot: pose_from_xyt(2.0, 0.0, 0.0),
            }],
        }
    }

    #[test]
    fn route_length_includes_closing_segment() {
        // 4 + 3 + 4 + 3 m.
        assert_relative_eq!(square_map().route_length(), 14.0, epsilon = 1e-5);
        assert_eq!(square_map().successor(3), 0);
    }

    #[test]
    fn marker_in_map_composes_robot_and_marker() {
        // Robot at (1, 0) facing +y sees the marker 2 m ahead: at (1, 2).
        let m = square_map().markers[0].marker_in_map();
        assert_relative_eq!(m.translation.x, 1.0, epsilon = 1e-6);
        assert_relative_eq!(m.translation.y, 2.0, epsilon = 1e-6);
    }

    #[test]
    fn validate_rejects_bad_maps() {
        assert!(square_map().validate().is_ok());

        let mut dup = square_map();
        dup.markers.push(dup.markers[0]);
        assert_eq!(dup.validate(), Err(NavError::DuplicateMarker { id: 7 }));

        let mut small = square_map();
        small.nodes.truncate(1);
        assert_eq!(
            small.validate(),
            Err(NavError::MapTooSmall { nodes: 1, min: 2 })
        );

        let mut sizes = square_map();
        sizes.nodes[2].goal_image = CameraFrame::black(3);
        assert!(matches!(
            sizes.validate(),
            Err(NavError::InconsistentImageSize { index: 2, .. })
        ));

        let mut nan = square_map();
        nan.nodes[1].pose = pose_from_xyt(f32::NAN, 0.0, 0.0);
        assert!(matches!(
            nan.validate(),
            Err(NavError::NonFiniteMapPose { .. })
        ));
    }

    #[test]
    fn serde_round_trip_keeps_everything() {
        let map = square_map();
        let json = serde_json::to_string(&map).unwrap();
        let back: TopologicalMap = serde_json::from_str(&json).unwrap();
        assert_eq!(back, map);
    }
}
