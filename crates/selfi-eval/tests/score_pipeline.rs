//! End to end: write a run's logs, read them back, plan the shortest lap,
//! score it, write the reports and a figure, and check the numbers by hand.

use std::path::{Path, PathBuf};

use nalgebra::Point2;
use selfi_core::{Action, Events};
use selfi_eval::figures::{MapDrawing, TrajectoryFigureConfig, render_trajectory_svg};
use selfi_eval::geometry::Polygon;
use selfi_eval::intervention::InterventionTrigger;
use selfi_eval::paper_table::TABLE_I;
use selfi_eval::trajectory_log::{
    ContactFlags, LogKind, ObstacleSet, PedestrianRecord, PoseRecord, read_trajectory,
};
use selfi_eval::{
    CounterfactualLog, MetricsConfig, ObjectKind, PedestrianFrame, PrimitiveMap, RobotLog,
    RunSummary, ShortestPathConfig, StepRecord, TableRow, TrajectoryHeader, TrajectoryWriter,
    lap_metrics, render_markdown_table, shortest_lap_length, write_laps_csv, write_summary_json,
};

const DT: f32 = 1.0 / 3.0;
/// 0.5 m/s for one control period.
const STEP_LENGTH: f32 = 0.5 * DT;
/// Records per lap of the 16 m loop at 0.5 m/s.
const STEPS_PER_LAP: u64 = 96;

fn route() -> Vec<Point2<f32>> {
    [(2.0, 2.0), (8.0, 2.0), (8.0, 4.0), (2.0, 4.0), (2.0, 2.0)]
        .iter()
        .map(|&(x, y)| Point2::new(x, y))
        .collect()
}

/// A 10 m x 6 m room, a pillar inside the loop, a mat across the bottom leg.
fn map() -> PrimitiveMap {
    PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(10.0, 6.0))
        .with_boundary_walls()
        .with_circle(Point2::new(5.0, 3.0), 0.3, ObjectKind::Furniture)
        .with_mat(Polygon::rectangle(
            Point2::new(4.05, 1.5),
            Point2::new(5.05, 2.5),
        ))
}

/// Point at arc length `s` along the closed route.
fn along_route(s: f32) -> (Point2<f32>, f32) {
    let r = route();
    let mut s = s.rem_euclid(16.0);
    for w in r.windows(2) {
        let d = w[1] - w[0];
        let len = d.norm();
        if s <= len {
            return (w[0] + d * (s / len), d.y.atan2(d.x));
        }
        s -= len;
    }
    (r[0], 0.0)
}

fn header() -> TrajectoryHeader {
    TrajectoryHeader::new(
        LogKind::Robot,
        "square-room",
        "hand-built test room",
        ObstacleSet::Unseen,
        11,
        "route-follower",
    )
    .with_start_pose(PoseRecord::new(2.0, 2.0, 0.0))
    .with_route(route())
    .with_label("method", "Ours")
}

/// Two laps driven exactly along the route at 0.5 m/s, a pedestrian standing
/// 0.8 m below the bottom leg, a "stuck" intervention in lap 1.
fn records() -> Vec<StepRecord> {
    (0..2 * STEPS_PER_LAP)
        .map(|k| {
            let (p, theta) = along_route((k + 1) as f32 * STEP_LENGTH);
            StepRecord {
                step: k,
                time: (k + 1) as f32 * DT,
                lap: (k / STEPS_PER_LAP) as u32,
                lap_completed: k % STEPS_PER_LAP == STEPS_PER_LAP - 1,
                pose: PoseRecord::new(p.x, p.y, theta),
                action: Action::new(0.5, 0.0),
                applied: Action::new(0.5, 0.0),
                velocity: Action::new(0.5, 0.0),
                pedestrians: vec![PedestrianRecord {
                    id: 1,
                    x: 5.0,
                    y: 1.2,
                    vx: 0.0,
                    vy: 0.0,
                }],
                contacts: ContactFlags::default(),
                on_uneven_floor: false,
                teleoperated: false,
                intervention: (k == STEPS_PER_LAP + 50).then_some(InterventionTrigger::Stuck),
                terminated: false,
                truncated: false,
                events: Events::default(),
            }
        })
        .collect()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("selfi-eval-it-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Write both logs, read them back and produce every report; returns the run directory.
fn score_run(dir: &Path) -> Vec<selfi_eval::LapMetrics> {
    let log_path = dir.join("run.jsonl");
    let mut w = TrajectoryWriter::<StepRecord>::create(&log_path, &header()).unwrap();
    for r in records() {
        w.write(&r).unwrap();
    }
    w.finish().unwrap();
    let cf_path = dir.join("run.counterfactual.jsonl");
    let mut w =
        TrajectoryWriter::<PedestrianFrame>::create(&cf_path, &header().counterfactual()).unwrap();
    for r in records() {
        w.write(&PedestrianFrame {
            step: r.step,
            time: r.time,
            pedestrians: r.pedestrians,
        })
        .unwrap();
    }
    w.finish().unwrap();

    let log: RobotLog = read_trajectory(&log_path).unwrap();
    let cf: CounterfactualLog = read_trajectory(&cf_path).unwrap();
    let map = map();
    let l = shortest_lap_length(&map, &log.header.route, &ShortestPathConfig::default()).unwrap();
    let laps = lap_metrics(&log, &map, l, Some(&cf), &MetricsConfig::default()).unwrap();
    write_laps_csv(dir.join("laps.csv"), &laps).unwrap();
    write_summary_json(
        dir.join("summary.json"),
        &RunSummary::new(&log.header, &laps),
    )
    .unwrap();
    let drawing = MapDrawing::from(&map).with_route(log.header.route.clone());
    render_trajectory_svg(
        dir.join("run.svg"),
        &drawing,
        &log.header,
        &log.records,
        &TrajectoryFigureConfig::default(),
    )
    .unwrap();
    laps
}

#[test]
fn scoring_a_hand_built_run_end_to_end() {
    let dir = scratch("pipeline");
    let laps = score_run(&dir);
    assert_eq!(laps.len(), 2);
    for m in &laps {
        // The route's straight legs stay clear of the pillar: l = 16 m.
        assert!(
            (m.shortest_length - 16.0).abs() < 1e-3,
            "{}",
            m.shortest_length
        );
        assert!((m.path_length - 16.0).abs() < 1e-3, "{}", m.path_length);
        // 96 records of 1/3 s: t = t* = 32 s.
        assert!((m.lap_time - 32.0).abs() < 1e-3);
        assert!(
            (m.spl - 1.0).abs() < 1e-3 && (m.stl - 1.0).abs() < 1e-3,
            "{m:?}"
        );
        // The pedestrian at (5, 1.2) is within 1 m for x in (4.4, 5.6): 7 records.
        assert!((m.idv - 7.0 * DT).abs() < 1e-4, "{}", m.idv);
        assert!((m.min_ped_dist.unwrap() - 0.8).abs() < 1e-4);
        // The mat spans x in [4.05, 5.05] of the bottom leg: 6 records.
        assert!((m.ufs - 6.0 * DT).abs() < 1e-4, "{}", m.ufs);
        // The pillar surface is 0.7 m from the route.
        assert_eq!((m.nco, m.cp, m.co), (0.0, 0, 0));
        assert!(m.completed);
        // The pedestrian stands in both runs: no disturbance, and a standing
        // pedestrian is not counted in the delayed share.
        assert_eq!((m.ped_extra_time, m.ped_delayed_share), (Some(0.0), None));
    }
    assert_eq!((laps[0].int, laps[1].int), (0, 1));

    let csv = std::fs::read_to_string(dir.join("laps.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    let summary: RunSummary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary.laps, 2);
    assert_eq!(summary.summary.mean("Int"), Some(0.5));
    assert_eq!(summary.labels["method"], "Ours");
    assert!(
        std::fs::read_to_string(dir.join("run.svg"))
            .unwrap()
            .starts_with("<svg")
    );

    let table = render_markdown_table(
        &[TableRow {
            environment: Some("square-room".into()),
            method: "Ours".into(),
            summary: summary.summary,
        }],
        &TABLE_I,
    );
    assert!(table.contains("| square-room | Ours "), "{table}");
    assert!(table.contains("0.500 ± 0.707"), "{table}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn scoring_is_deterministic_to_the_byte() {
    let (a, b) = (scratch("det-a"), scratch("det-b"));
    score_run(&a);
    score_run(&b);
    for f in ["run.jsonl", "laps.csv", "summary.json", "run.svg"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}
