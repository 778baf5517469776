//! The per-step records of a trajectory log.

use nalgebra::Point2;
use selfi_core::{Action, ContactKind, Events, GroundTruth, PedestrianState, Pose2, pose_xyt};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::log_kind::LogKind;
pub use crate::intervention::InterventionTrigger;

/// A record field that failed validation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordIssue {
    /// Dotted path of the field, e.g. `"pedestrians[2].vx"`.
    pub field: String,
    /// What is wrong with it.
    pub reason: String,
}

impl RecordIssue {
    /// An issue with `field`.
    pub fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

fn finite(field: &str, value: f32) -> Result<(), RecordIssue> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(RecordIssue::new(
            field,
            format!("must be finite, found {value}"),
        ))
    }
}

/// One line type of a trajectory log.
pub trait LogRecord: Serialize + DeserializeOwned {
    /// The header `kind` of logs made of this record.
    const KIND: LogKind;

    /// Control step index (strictly increasing within a log).
    fn step(&self) -> u64;

    /// Lap index, for records that have one (non-decreasing within a log).
    fn lap(&self) -> Option<u32> {
        None
    }

    /// Check the record's values (finite numbers, consistent flags).
    fn validate(&self) -> Result<(), RecordIssue>;
}

/// A planar pose `(x, y, theta)` (m, m, rad).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseRecord {
    /// x (m).
    pub x: f32,
    /// y (m).
    pub y: f32,
    /// Heading (rad, CCW from the world x axis).
    pub theta: f32,
}

impl PoseRecord {
    /// From components.
    pub fn new(x: f32, y: f32, theta: f32) -> Self {
        Self { x, y, theta }
    }

    /// Position (m).
    pub fn position(&self) -> Point2<f32> {
        Point2::new(self.x, self.y)
    }

    pub(crate) fn validate(&self, prefix: &str) -> Result<(), RecordIssue> {
        finite(&format!("{prefix}.x"), self.x)?;
        finite(&format!("{prefix}.y"), self.y)?;
        finite(&format!("{prefix}.theta"), self.theta)
    }
}

impl From<&Pose2> for PoseRecord {
    fn from(p: &Pose2) -> Self {
        let [x, y, theta] = pose_xyt(p);
        Self { x, y, theta }
    }
}

/// Ground truth of one pedestrian: centre (m) and velocity (m/s), world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PedestrianRecord {
    /// Stable identity within the scenario.
    pub id: u32,
    /// Centre x (m).
    pub x: f32,
    /// Centre y (m).
    pub y: f32,
    /// Velocity x (m/s).
    pub vx: f32,
    /// Velocity y (m/s).
    pub vy: f32,
}

impl PedestrianRecord {
    /// Centre (m).
    pub fn position(&self) -> Point2<f32> {
        Point2::new(self.x, self.y)
    }

    fn validate(&self, prefix: &str) -> Result<(), RecordIssue> {
        finite(&format!("{prefix}.x"), self.x)?;
        finite(&format!("{prefix}.y"), self.y)?;
        finite(&format!("{prefix}.vx"), self.vx)?;
        finite(&format!("{prefix}.vy"), self.vy)
    }
}

impl From<&PedestrianState> for PedestrianRecord {
    fn from(p: &PedestrianState) -> Self {
        Self {
            id: p.id,
            x: p.position.x,
            y: p.position.y,
            vx: p.velocity.x,
            vy: p.velocity.y,
        }
    }
}

fn validate_pedestrians(peds: &[PedestrianRecord]) -> Result<(), RecordIssue> {
    for (i, p) in peds.iter().enumerate() {
        p.validate(&format!("pedestrians[{i}]"))?;
        if peds[..i].iter().any(|q| q.id == p.id) {
            return Err(RecordIssue::new(
                format!("pedestrians[{i}].id"),
                format!("duplicate pedestrian id {}", p.id),
            ));
        }
    }
    Ok(())
}

/// Ground-truth contacts at any physics sub-step of a control step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactFlags {
    /// Contact with a static obstacle (JSON field `static`).
    #[serde(rename = "static")]
    pub static_obstacle: bool,
    /// Contact with a pedestrian.
    pub pedestrian: bool,
}

impl ContactFlags {
    /// Flags from the simulator's list of contacts.
    pub fn from_contacts(contacts: &[ContactKind]) -> Self {
        Self {
            static_obstacle: contacts.contains(&ContactKind::Static),
            pedestrian: contacts.contains(&ContactKind::Pedestrian),
        }
    }
}

/// Harness-side flags of a step, for [`StepRecord::from_ground_truth`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepFlags {
    /// The robot completed its current lap at this step.
    pub lap_completed: bool,
    /// The step was driven by the teleoperator.
    pub teleoperated: bool,
    /// Intervention triggered at this step.
    pub intervention: Option<InterventionTrigger>,
    /// Episode terminated.
    pub terminated: bool,
    /// Episode truncated.
    pub truncated: bool,
}

/// One control step of a robot run (see [`crate::trajectory_log`] for the schema).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRecord {
    /// Control step index (0-based, strictly increasing).
    pub step: u64,
    /// Time since reset at the end of the step (s).
    pub time: f32,
    /// Lap index (0-based, non-decreasing).
    pub lap: u32,
    /// The robot completed lap `lap` at this step.
    pub lap_completed: bool,
    /// Ground-truth robot pose (m, rad).
    pub pose: PoseRecord,
    /// Command requested by the controller or teleoperator.
    pub action: Action,
    /// Command applied to the motors (after delay and dead zone).
    pub applied: Action,
    /// Measured (lagged) body velocity.
    pub velocity: Action,
    /// Ground-truth pedestrians.
    pub pedestrians: Vec<PedestrianRecord>,
    /// Ground-truth contacts during the step.
    pub contacts: ContactFlags,
    /// Robot centre on uneven floor (simulator's flag).
    pub on_uneven_floor: bool,
    /// Driven by the teleoperator.
    pub teleoperated: bool,
    /// Intervention triggered at this step.
    pub intervention: Option<InterventionTrigger>,
    /// Episode terminated (MDP terminal).
    pub terminated: bool,
    /// Episode truncated (time limit, intervention).
    pub truncated: bool,
    /// Events from the robot's own sensors.
    pub events: Events,
}

impl StepRecord {
    /// Build a record from the simulator's ground truth of step `step`.
    pub fn from_ground_truth(
        step: u64,
        lap: u32,
        gt: &GroundTruth,
        action: Action,
        events: Events,
        flags: StepFlags,
    ) -> Self {
        Self {
            step,
            time: gt.time,
            lap,
            lap_completed: flags.lap_completed,
            pose: PoseRecord::from(&gt.robot_pose),
            action,
            applied: gt.applied_command,
            velocity: gt.robot_velocity,
            pedestrians: gt.pedestrians.iter().map(PedestrianRecord::from).collect(),
            contacts: ContactFlags::from_contacts(&gt.contacts),
            on_uneven_floor: gt.on_uneven_floor,
            teleoperated: flags.teleoperated,
            intervention: flags.intervention,
            terminated: flags.terminated,
            truncated: flags.truncated,
            events,
        }
    }

    /// Robot position (m).
    pub fn position(&self) -> Point2<f32> {
        self.pose.position()
    }

    /// Distance (m) from the robot centre to the nearest pedestrian centre, if any.
    pub fn nearest_pedestrian_distance(&self) -> Option<f32> {
        let p = self.position();
        self.pedestrians
            .iter()
            .map(|q| (q.position() - p).norm())
            .reduce(f32::min)
    }
}

impl LogRecord for StepRecord {
    const KIND: LogKind = LogKind::Robot;

    fn step(&self) -> u64 {
        self.step
    }

    fn lap(&self) -> Option<u32> {
        Some(self.lap)
    }

    fn validate(&self) -> Result<(), RecordIssue> {
        finite("time", self.time)?;
        self.pose.validate("pose")?;
        for (name, a) in [
            ("action", &self.action),
            ("applied", &self.applied),
            ("velocity", &self.velocity),
        ] {
            finite(&format!("{name}.v"), a.v)?;
            finite(&format!("{name}.omega"), a.omega)?;
        }
        validate_pedestrians(&self.pedestrians)?;
        if self.terminated && self.truncated {
            return Err(RecordIssue::new(
                "truncated",
                "a step cannot be both terminated and truncated",
            ));
        }
        Ok(())
    }
}

/// One control step of the counterfactual run without the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PedestrianFrame {
    /// Control step index, matching the robot log's `step`.
    pub step: u64,
    /// Time since reset (s).
    pub time: f32,
    /// Ground-truth pedestrians.
    pub pedestrians: Vec<PedestrianRecord>,
}

impl LogRecord for PedestrianFrame {
    const KIND: LogKind = LogKind::Counterfactual;

    fn step(&self) -> u64 {
        self.step
    }

    fn validate(&self) -> Result<(), RecordIssue> {
        finite("time", self.time)?;
        validate_pedestrians(&self.pedestrians)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;
    use selfi_core::pose_from_xyt;

    fn gt() -> GroundTruth {
        GroundTruth {
            time: 1.0,
            robot_pose: pose_from_xyt(1.0, 2.0, 0.5),
            robot_velocity: Action::new(0.3, 0.1),
            applied_command: Action::new(0.4, 0.1),
            pedestrians: vec![PedestrianState {
                id: 4,
                position: Vector2::new(4.0, 6.0),
                velocity: Vector2::new(1.0, 0.0),
            }],
            contacts: vec![ContactKind::Pedestrian],
            on_uneven_floor: true,
            nearest_pedestrian: Some(5.0),
            nearest_static: 2.0,
        }
    }

    #[test]
    fn from_ground_truth_copies_every_field() {
        let flags = StepFlags {
            intervention: Some(InterventionTrigger::Collision),
            truncated: true,
            ..StepFlags::default()
        };
        let r = StepRecord::from_ground_truth(
            3,
            1,
            &gt(),
            Action::new(0.5, 0.0),
            Events::default(),
            flags,
        );
        assert_eq!(r.step, 3);
        assert_eq!(r.lap, 1);
        assert_eq!(r.pose.x, 1.0);
        assert!((r.pose.theta - 0.5).abs() < 1e-6);
        assert_eq!(r.applied, Action::new(0.4, 0.1));
        assert_eq!(r.velocity, Action::new(0.3, 0.1));
        assert_eq!(r.pedestrians[0].id, 4);
        assert_eq!(
            r.contacts,
            ContactFlags {
                static_obstacle: false,
                pedestrian: true
            }
        );
        assert!(r.on_uneven_floor && r.truncated && !r.terminated);
        // (4, 6) - (1, 2) = (3, 4): 5 m.
        assert_eq!(r.nearest_pedestrian_distance(), Some(5.0));
        assert!(r.validate().is_ok());
    }

    #[test]
    fn json_spelling_of_contacts_and_trigger() {
        let mut r = StepRecord::from_ground_truth(
            0,
            0,
            &gt(),
            Action::STOP,
            Events::default(),
            StepFlags::default(),
        );
        r.intervention = Some(InterventionTrigger::OffRoute);
        let v = serde_json::to_value(&r).unwrap();
        assert_eq!(
            v["contacts"],
            serde_json::json!({"static": false, "pedestrian": true})
        );
        assert_eq!(v["intervention"], "off_route");
        r.intervention = None;
        assert!(serde_json::to_value(&r).unwrap()["intervention"].is_null());
    }

    #[test]
    fn validation_names_nested_fields() {
        let mut r = StepRecord::from_ground_truth(
            0,
            0,
            &gt(),
            Action::STOP,
            Events::default(),
            StepFlags::default(),
        );
        r.pedestrians[0].vy = f32::INFINITY;
        assert_eq!(r.validate().unwrap_err().field, "pedestrians[0].vy");
        r.pedestrians[0].vy = 0.0;
        r.pedestrians.push(r.pedestrians[0]);
        assert_eq!(r.validate().unwrap_err().field, "pedestrians[1].id");
        r.pedestrians.pop();
        r.terminated = true;
        r.truncated = true;
        assert_eq!(r.validate().unwrap_err().field, "truncated");
    }
}
