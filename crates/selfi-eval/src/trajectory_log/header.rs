//! Line 1 of a trajectory log: what run the records belong to.

use std::collections::BTreeMap;

use nalgebra::Point2;
use selfi_core::constants::{CONTROL_DT, FOOTPRINT_RADIUS, PEDESTRIAN_RADIUS, ROBOT_BODY_RADIUS};
use serde::{Deserialize, Serialize};

pub use super::log_kind::LogKind;
use super::placed_object::PlacedObject;
use super::record::{PoseRecord, RecordIssue};

/// Value of the header's `format` field.
pub const FORMAT_NAME: &str = "selfi-trajectory";

/// Version of the format written by this crate. Version 2 added the
/// header's `placed_objects`.
pub const FORMAT_VERSION: u32 = 2;

/// Oldest version this crate reads: a version-1 log has no
/// `placed_objects`, and its world is rebuilt from the scenario and seed.
pub const OLDEST_READABLE_VERSION: u32 = 1;

/// Which set of small obstacles was placed in the scene (the simulator's type).
pub use selfi_sim::scenario::ObstacleSet;

/// Header of a trajectory log (see the module documentation of
/// [`crate::trajectory_log`] for the schema).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryHeader {
    /// Always [`FORMAT_NAME`].
    pub format: String,
    /// Always [`FORMAT_VERSION`] when written by this crate.
    pub version: u32,
    /// What the records are.
    pub kind: LogKind,
    /// Scenario name (e.g. `"env1"`).
    pub scenario: String,
    /// Full text of the scenario file the world was built from.
    pub scenario_source: String,
    /// Small-obstacle set placed in the scene.
    pub obstacle_set: ObstacleSet,
    /// Episode seed.
    pub seed: u64,
    /// Controller or method name (`"none"` for counterfactual logs).
    pub controller: String,
    /// Control period (default: `1/3` s).
    pub dt: f32,
    /// Robot body radius used for contacts (default: `0.3` m).
    pub body_radius: f32,
    /// Footprint radius with margin `r_r` (default: `0.5` m).
    pub footprint_radius: f32,
    /// Pedestrian body radius (default: `0.25` m).
    pub pedestrian_radius: f32,
    /// Robot pose at reset, before step 0 (default: origin).
    pub start_pose: PoseRecord,
    /// Route nodes of the closed loop in the world frame (m) (default: empty).
    pub route: Vec<Point2<f32>>,
    /// The scenario's small objects as placed in this run (after the
    /// episode's jitter, only those of the run's obstacle set and `always`)
    /// (default: `None`, not listed: the field is then left out of the
    /// file; always `None` in version-1 logs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placed_objects: Option<Vec<PlacedObject>>,
    /// Free-form tags: method, environment, phase, ... (default: empty).
    #[serde(default)]
    pub labels: BTreeMap<String, String>,
}

impl TrajectoryHeader {
    /// A header with the required fields; the others take their defaults
    /// (`dt = 1/3` s, radii 0.3 / 0.5 / 0.25 m, start pose at the origin,
    /// empty route, no labels).
    pub fn new(
        kind: LogKind,
        scenario: impl Into<String>,
        scenario_source: impl Into<String>,
        obstacle_set: ObstacleSet,
        seed: u64,
        controller: impl Into<String>,
    ) -> Self {
        Self {
            format: FORMAT_NAME.to_owned(),
            version: FORMAT_VERSION,
            kind,
            scenario: scenario.into(),
            scenario_source: scenario_source.into(),
            obstacle_set,
            seed,
            controller: controller.into(),
            dt: CONTROL_DT,
            body_radius: ROBOT_BODY_RADIUS,
            footprint_radius: FOOTPRINT_RADIUS,
            pedestrian_radius: PEDESTRIAN_RADIUS,
            start_pose: PoseRecord::default(),
            route: Vec::new(),
            placed_objects: None,
            labels: BTreeMap::new(),
        }
    }

    /// Set the control period (s).
    pub fn with_dt(mut self, dt: f32) -> Self {
        self.dt = dt;
        self
    }

    /// Set the robot's body and footprint radii (m).
    pub fn with_robot_radii(mut self, body_radius: f32, footprint_radius: f32) -> Self {
        self.body_radius = body_radius;
        self.footprint_radius = footprint_radius;
        self
    }

    /// Set the pedestrian body radius (m).
    pub fn with_pedestrian_radius(mut self, radius: f32) -> Self {
        self.pedestrian_radius = radius;
        self
    }

    /// Set the robot pose at reset.
    pub fn with_start_pose(mut self, pose: PoseRecord) -> Self {
        self.start_pose = pose;
        self
    }

    /// Set the route nodes (m).
    pub fn with_route(mut self, route: Vec<Point2<f32>>) -> Self {
        self.route = route;
        self
    }

    /// Set the small objects as placed.
    pub fn with_placed_objects(mut self, objects: Vec<PlacedObject>) -> Self {
        self.placed_objects = Some(objects);
        self
    }

    /// Add a label.
    pub fn with_label(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.labels.insert(key.into(), value.into());
        self
    }

    /// The header of the matching counterfactual log: same fields, `kind =
    /// "counterfactual"`, `controller = "none"`.
    pub fn counterfactual(&self) -> Self {
        Self {
            kind: LogKind::Counterfactual,
            controller: "none".to_owned(),
            ..self.clone()
        }
    }

    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), RecordIssue> {
        if self.format != FORMAT_NAME {
            return Err(RecordIssue::new(
                "format",
                format!("expected \"{FORMAT_NAME}\", found \"{}\"", self.format),
            ));
        }
        if !(OLDEST_READABLE_VERSION..=FORMAT_VERSION).contains(&self.version) {
            return Err(RecordIssue::new(
                "version",
                format!(
                    "expected {OLDEST_READABLE_VERSION} to {FORMAT_VERSION}, found {}",
                    self.version
                ),
            ));
        }
        if self.version < 2 && self.placed_objects.is_some() {
            return Err(RecordIssue::new(
                "placed_objects",
                "not part of format version 1",
            ));
        }
        for (i, o) in self.placed_objects.iter().flatten().enumerate() {
            o.validate(&format!("placed_objects[{i}]"))?;
        }
        if self.scenario.trim().is_empty() {
            return Err(RecordIssue::new("scenario", "must not be empty"));
        }
        if self.controller.trim().is_empty() {
            return Err(RecordIssue::new("controller", "must not be empty"));
        }
        for (field, value) in [
            ("dt", self.dt),
            ("body_radius", self.body_radius),
            ("footprint_radius", self.footprint_radius),
            ("pedestrian_radius", self.pedestrian_radius),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(RecordIssue::new(
                    field,
                    format!("must be finite and > 0, found {value}"),
                ));
            }
        }
        self.start_pose.validate("start_pose")?;
        for (i, p) in self.route.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(RecordIssue::new(
                    format!("route[{i}]"),
                    "coordinates must be finite",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> TrajectoryHeader {
        TrajectoryHeader::new(
            LogKind::Robot,
            "env1",
            "name = \"env1\"",
            ObstacleSet::Unseen,
            7,
            "selfi",
        )
    }

    #[test]
    fn defaults_are_the_paper_constants() {
        let h = header();
        assert_eq!(h.dt, 1.0 / 3.0);
        assert_eq!(h.body_radius, 0.3);
        assert_eq!(h.footprint_radius, 0.5);
        assert_eq!(h.pedestrian_radius, 0.25);
        assert!(h.validate().is_ok());
    }

    #[test]
    fn validate_names_the_field() {
        let err = header().with_dt(0.0).validate().unwrap_err();
        assert_eq!(err.field, "dt");
        let mut h = header();
        h.route = vec![Point2::new(0.0, 0.0), Point2::new(f32::NAN, 1.0)];
        assert_eq!(h.validate().unwrap_err().field, "route[1]");
    }

    #[test]
    fn counterfactual_copies_the_run() {
        let c = header().with_label("env", "env1").counterfactual();
        assert_eq!(c.kind, LogKind::Counterfactual);
        assert_eq!(c.controller, "none");
        assert_eq!(c.seed, 7);
        assert_eq!(c.labels["env"], "env1");
    }

    #[test]
    fn json_field_names_and_enum_spelling() {
        let v = serde_json::to_value(header().with_route(vec![Point2::new(1.0, 2.0)])).unwrap();
        assert_eq!(v["format"], "selfi-trajectory");
        assert_eq!(v["kind"], "robot");
        assert_eq!(v["obstacle_set"], "unseen");
        assert_eq!(v["route"], serde_json::json!([[1.0, 2.0]]));
        assert_eq!(
            v["start_pose"],
            serde_json::json!({"x": 0.0, "y": 0.0, "theta": 0.0})
        );
    }
}
