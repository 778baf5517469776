//! Validating reader of trajectory logs.

use std::path::{Path, PathBuf};

use selfi_sim::parse_excerpt::{MESSAGE_CHARS, cap_message, json_line_error_message};

use super::error::TrajectoryLogError;
use super::header::{FORMAT_NAME, FORMAT_VERSION, OLDEST_READABLE_VERSION, TrajectoryHeader};
use super::record::{LogRecord, PedestrianFrame, StepRecord};

/// A whole log in memory: header and records in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryLog<R> {
    /// Line 1.
    pub header: TrajectoryHeader,
    /// Lines 2.. in order.
    pub records: Vec<R>,
}

/// Log of a robot run.
pub type RobotLog = TrajectoryLog<StepRecord>;

/// Log of the counterfactual run without the robot.
pub type CounterfactualLog = TrajectoryLog<PedestrianFrame>;

/// Read and validate the log at `path`, whose header `kind` must be `R::KIND`.
pub fn read_trajectory<R: LogRecord>(
    path: impl AsRef<Path>,
) -> Result<TrajectoryLog<R>, TrajectoryLogError> {
    let path = path.as_ref();
    let text = read_text(path)?;
    read_trajectory_str(&text, path)
}

/// Read and validate only the header (line 1) of the log at `path`.
pub fn read_header(path: impl AsRef<Path>) -> Result<TrajectoryHeader, TrajectoryLogError> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let first = text.lines().next().unwrap_or("");
    parse_header(first, path)
}

/// Parse a log from its text; `path` is only used in error messages.
pub fn read_trajectory_str<R: LogRecord>(
    text: &str,
    path: impl AsRef<Path>,
) -> Result<TrajectoryLog<R>, TrajectoryLogError> {
    let path = path.as_ref();
    let mut lines = text.lines();
    let header = parse_header(lines.next().unwrap_or(""), path)?;
    if header.kind != R::KIND {
        return Err(TrajectoryLogError::WrongKind {
            path: path.to_path_buf(),
            expected: R::KIND,
            found: header.kind,
        });
    }
    let mut records: Vec<R> = Vec::new();
    let mut last_lap: Option<u32> = None;
    for (i, raw) in lines.enumerate() {
        let line = i + 2;
        if raw.trim().is_empty() {
            return Err(invalid(
                path,
                line,
                "line",
                "empty line inside the log".into(),
            ));
        }
        let record: R = serde_json::from_str(raw).map_err(|e| TrajectoryLogError::Json {
            path: path.to_path_buf(),
            line,
            message: json_line_error_message(raw, &e),
        })?;
        record
            .validate()
            .map_err(|issue| invalid(path, line, &issue.field, issue.reason))?;
        if let Some(prev) = records.last()
            && record.step() <= prev.step()
        {
            let reason = format!("must increase: {} after {}", record.step(), prev.step());
            return Err(invalid(path, line, "step", reason));
        }
        if let (Some(prev), Some(lap)) = (last_lap, record.lap())
            && lap < prev
        {
            return Err(invalid(
                path,
                line,
                "lap",
                format!("must not decrease: {lap} after {prev}"),
            ));
        }
        last_lap = record.lap().or(last_lap);
        records.push(record);
    }
    Ok(TrajectoryLog { header, records })
}

fn read_text(path: &Path) -> Result<String, TrajectoryLogError> {
    std::fs::read_to_string(path).map_err(|source| TrajectoryLogError::Read {
        path: path.to_path_buf(),
        source,
    })
}

fn parse_header(first: &str, path: &Path) -> Result<TrajectoryHeader, TrajectoryLogError> {
    let owned = || path.to_path_buf();
    if first.trim().is_empty() {
        return Err(TrajectoryLogError::MissingHeader { path: owned() });
    }
    let json_err = |e| TrajectoryLogError::Json {
        path: owned(),
        line: 1,
        message: json_line_error_message(first, &e),
    };
    let value: serde_json::Value = serde_json::from_str(first).map_err(json_err)?;
    let format = value.get("format");
    if format.and_then(|f| f.as_str()) != Some(FORMAT_NAME) {
        let found = match format {
            Some(f) => cap_message(&f.to_string(), MESSAGE_CHARS),
            None => "missing".to_owned(),
        };
        return Err(TrajectoryLogError::NotATrajectoryLog {
            path: owned(),
            found,
        });
    }
    let version = value.get("version");
    let readable = u64::from(OLDEST_READABLE_VERSION)..=u64::from(FORMAT_VERSION);
    if !version
        .and_then(|v| v.as_u64())
        .is_some_and(|v| readable.contains(&v))
    {
        let found = version.map_or_else(
            || "missing".to_owned(),
            |v| cap_message(&v.to_string(), MESSAGE_CHARS),
        );
        return Err(TrajectoryLogError::UnsupportedVersion {
            path: owned(),
            found,
            supported: FORMAT_VERSION,
        });
    }
    let header: TrajectoryHeader = serde_json::from_value(value).map_err(json_err)?;
    header
        .validate()
        .map_err(|issue| invalid(path, 1, &issue.field, issue.reason))?;
    Ok(header)
}

fn invalid(path: &Path, line: usize, field: &str, reason: String) -> TrajectoryLogError {
    TrajectoryLogError::InvalidField {
        path: PathBuf::from(path),
        line,
        field: field.to_owned(),
        reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::temp_path_for;
    use crate::atomic::test_dir::scratch_dir;
    use crate::trajectory_log::{
        ContactFlags, InterventionTrigger, LogKind, ObstacleSet, PedestrianRecord, PoseRecord,
        TrajectoryWriter,
    };
    use nalgebra::Point2;
    use selfi_core::{Action, Events};

    fn header() -> TrajectoryHeader {
        TrajectoryHeader::new(
            LogKind::Robot,
            "corridor",
            "[scenario]\nname = \"corridor\"\n",
            ObstacleSet::Train,
            42,
            "test",
        )
        .with_route(vec![
            Point2::new(0.0, 0.0),
            Point2::new(5.0, 0.0),
            Point2::new(0.0, 0.0),
        ])
        .with_start_pose(PoseRecord::new(0.0, 0.0, 0.0))
    }

    fn step(i: u64, lap: u32) -> StepRecord {
        StepRecord {
            step: i,
            time: (i + 1) as f32 / 3.0,
            lap,
            lap_completed: false,
            pose: PoseRecord::new(0.1 * i as f32, 0.0, 0.0),
            action: Action::new(0.3, 0.0),
            applied: Action::new(0.3, 0.0),
            velocity: Action::new(0.3, 0.0),
            pedestrians: vec![PedestrianRecord {
                id: 1,
                x: 3.0,
                y: 1.0,
                vx: -1.0,
                vy: 0.0,
            }],
            contacts: ContactFlags::default(),
            on_uneven_floor: false,
            teleoperated: false,
            intervention: (i == 2).then_some(InterventionTrigger::Stuck),
            terminated: false,
            truncated: false,
            events: Events::default(),
        }
    }

    #[test]
    fn round_trip_through_file_is_exact_and_atomic() {
        let dir = scratch_dir("log-roundtrip");
        let path = dir.join("run.jsonl");
        let mut w = TrajectoryWriter::<StepRecord>::create(&path, &header()).unwrap();
        for i in 0..5 {
            w.write(&step(i, u32::from(i >= 3))).unwrap();
        }
        assert_eq!(w.records_written(), 5);
        assert!(!path.exists(), "only the temp file exists before finish");
        assert!(temp_path_for(&path).exists());
        w.finish().unwrap();
        assert!(!temp_path_for(&path).exists());

        let log: RobotLog = read_trajectory(&path).unwrap();
        assert_eq!(log.header, header());
        assert_eq!(
            log.records,
            (0..5)
                .map(|i| step(i, u32::from(i >= 3)))
                .collect::<Vec<_>>()
        );
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 6);
        assert!(
            text.lines()
                .nth(3)
                .unwrap()
                .contains("\"intervention\":\"stuck\"")
        );
    }

    #[test]
    fn identical_runs_give_identical_bytes() {
        let dir = scratch_dir("log-determinism");
        let write = |name: &str| {
            let path = dir.join(name);
            let mut w = TrajectoryWriter::<StepRecord>::create(&path, &header()).unwrap();
            for i in 0..4 {
                w.write(&step(i, 0)).unwrap();
            }
            w.finish().unwrap();
            std::fs::read(path).unwrap()
        };
        assert_eq!(write("a.jsonl"), write("b.jsonl"));
    }

    #[test]
    fn counterfactual_log_round_trip_and_kind_check() {
        let dir = scratch_dir("log-cf");
        let path = dir.join("run.counterfactual.jsonl");
        let h = header().counterfactual();
        let mut w = TrajectoryWriter::<PedestrianFrame>::create(&path, &h).unwrap();
        w.write(&PedestrianFrame {
            step: 0,
            time: 1.0 / 3.0,
            pedestrians: vec![],
        })
        .unwrap();
        w.finish().unwrap();
        let log: CounterfactualLog = read_trajectory(&path).unwrap();
        assert_eq!(log.records.len(), 1);
        let err = read_trajectory::<StepRecord>(&path).unwrap_err();
        assert!(
            matches!(
                err,
                TrajectoryLogError::WrongKind {
                    expected: LogKind::Robot,
                    found: LogKind::Counterfactual,
                    ..
                }
            ),
            "{err}"
        );
        // The writer refuses a header of the wrong kind.
        let err = TrajectoryWriter::<StepRecord>::create(dir.join("x.jsonl"), &h).unwrap_err();
        assert!(matches!(err, TrajectoryLogError::WrongKind { .. }));
    }

    fn text_with(lines: &[String]) -> String {
        let mut t = serde_json::to_string(&header()).unwrap();
        for l in lines {
            t.push('\n');
            t.push_str(l);
        }
        t.push('\n');
        t
    }

    #[test]
    fn bad_json_line_reports_its_line_number() {
        let good = serde_json::to_string(&step(0, 0)).unwrap();
        let text = text_with(&[good, "{\"step\": 1, \"time\":".to_owned()]);
        let err = read_trajectory_str::<StepRecord>(&text, "run.jsonl").unwrap_err();
        match &err {
            TrajectoryLogError::Json { line, .. } => assert_eq!(*line, 3),
            other => panic!("unexpected error {other}"),
        }
        assert!(err.to_string().starts_with("`run.jsonl` line 3:"), "{err}");
    }

    #[test]
    fn missing_field_is_named() {
        let mut v = serde_json::to_value(step(0, 0)).unwrap();
        v.as_object_mut().unwrap().remove("velocity");
        let err =
            read_trajectory_str::<StepRecord>(&text_with(&[v.to_string()]), "r.jsonl").unwrap_err();
        assert!(
            err.to_string().contains("line 2") && err.to_string().contains("velocity"),
            "{err}"
        );
    }

    #[test]
    fn non_increasing_step_and_decreasing_lap_are_rejected() {
        let a = serde_json::to_string(&step(3, 1)).unwrap();
        let b = serde_json::to_string(&step(3, 1)).unwrap();
        let err = read_trajectory_str::<StepRecord>(&text_with(&[a.clone(), b]), "r").unwrap_err();
        assert!(
            matches!(&err, TrajectoryLogError::InvalidField { line: 3, field, .. } if field == "step"),
            "{err}"
        );
        let c = serde_json::to_string(&step(4, 0)).unwrap();
        let err = read_trajectory_str::<StepRecord>(&text_with(&[a, c]), "r").unwrap_err();
        assert!(
            matches!(&err, TrajectoryLogError::InvalidField { line: 3, field, .. } if field == "lap"),
            "{err}"
        );
    }

    #[test]
    fn writer_rejects_bad_records_and_leaves_no_file() {
        let dir = scratch_dir("log-bad");
        let path = dir.join("run.jsonl");
        {
            let mut w = TrajectoryWriter::<StepRecord>::create(&path, &header()).unwrap();
            w.write(&step(0, 0)).unwrap();
            let mut bad = step(1, 0);
            bad.pose.x = f32::NAN;
            let err = w.write(&bad).unwrap_err();
            assert!(
                matches!(&err, TrajectoryLogError::InvalidField { line: 3, field, .. } if field == "pose.x"),
                "{err}"
            );
            let err = w.write(&step(0, 0)).unwrap_err();
            assert!(
                matches!(&err, TrajectoryLogError::InvalidField { field, .. } if field == "step")
            );
        }
        assert!(!path.exists());
        assert!(!temp_path_for(&path).exists());
    }

    #[test]
    fn header_checks_format_then_version() {
        let err = read_trajectory_str::<StepRecord>("{\"format\":\"other\",\"version\":1}\n", "x")
            .unwrap_err();
        assert!(
            matches!(err, TrajectoryLogError::NotATrajectoryLog { .. }),
            "{err}"
        );
        let mut v = serde_json::to_value(header()).unwrap();
        v["version"] = 3.into();
        let err = read_trajectory_str::<StepRecord>(&v.to_string(), "x").unwrap_err();
        assert!(err.to_string().contains("version 3"), "{err}");
        let mut v = serde_json::to_value(header()).unwrap();
        v["colour"] = "red".into();
        let err = read_trajectory_str::<StepRecord>(&v.to_string(), "x").unwrap_err();
        assert!(
            err.to_string().contains("line 1") && err.to_string().contains("colour"),
            "{err}"
        );
        let err = read_trajectory_str::<StepRecord>("", "x").unwrap_err();
        assert!(matches!(err, TrajectoryLogError::MissingHeader { .. }));
    }

    #[test]
    fn version_one_logs_are_still_read_without_placed_objects() {
        let mut v = serde_json::to_value(header()).unwrap();
        v["version"] = 1.into();
        v.as_object_mut().unwrap().remove("placed_objects");
        let text = format!("{v}\n{}\n", serde_json::to_string(&step(0, 0)).unwrap());
        let log = read_trajectory_str::<StepRecord>(&text, "old.jsonl").unwrap();
        assert_eq!(log.header.version, 1);
        assert_eq!(log.header.placed_objects, None);
        // A version-1 header that lists objects is refused.
        let mut v1 = log.header.clone().with_placed_objects(vec![]);
        v1.version = 1;
        assert_eq!(v1.validate().unwrap_err().field, "placed_objects");
    }

    #[test]
    fn placed_objects_round_trip_in_the_scenario_spelling() {
        use crate::trajectory_log::{PlacedObject, PlacedObjectKind};
        use selfi_sim::scenario::{ShapeSpec, SmallObjectSet};
        let h = header().with_placed_objects(vec![
            PlacedObject {
                label: "small_objects[0]".into(),
                kind: PlacedObjectKind::ThinLegged,
                set: SmallObjectSet::Always,
                shape: ShapeSpec::Circle {
                    center: [1.0, 2.0],
                    radius: 0.2,
                },
                height: 0.8,
            },
            PlacedObject {
                label: "small_objects[4]".into(),
                kind: PlacedObjectKind::SmallObject,
                set: SmallObjectSet::Unseen,
                shape: ShapeSpec::Box {
                    center: [3.0, 1.0],
                    size: [0.5, 0.25],
                    angle: 0.5,
                },
                height: 0.25,
            },
        ]);
        let v = serde_json::to_value(&h).unwrap();
        assert_eq!(
            v["placed_objects"][1],
            serde_json::json!({"label": "small_objects[4]", "kind": "small_object", "set": "unseen",
                "shape": {"type": "box", "center": [3.0, 1.0], "size": [0.5, 0.25], "angle": 0.5},
                "height": 0.25})
        );
        let text = format!("{v}\n");
        let log = read_trajectory_str::<StepRecord>(&text, "x").unwrap();
        assert_eq!(log.header, h);
        let mut bad = h.clone();
        bad.placed_objects.as_mut().unwrap()[0].shape = ShapeSpec::Circle {
            center: [1.0, 2.0],
            radius: -1.0,
        };
        assert_eq!(bad.validate().unwrap_err().field, "placed_objects[0].shape");
    }

    #[test]
    fn missing_file_is_a_read_error_naming_it() {
        let err = read_trajectory::<StepRecord>("/nonexistent/selfi/run.jsonl").unwrap_err();
        assert!(
            err.to_string().contains("/nonexistent/selfi/run.jsonl"),
            "{err}"
        );
    }
}
