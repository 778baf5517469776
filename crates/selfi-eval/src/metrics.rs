//! Per-lap evaluation metrics (S10.1, S10.2) from a ground-truth robot log.
//!
//! Each record of the log stands for one control period `dt` (the header's
//! value), the interval that ends at the record's state. Definitions, per
//! lap (see [`crate::laps`] for how a log is split into laps):
//!
//! | metric | unit | definition |
//! |---|---|---|
//! | IDV | s | `dt` x records with `d_h < 0.5 + r_r`, `d_h` the robot-centre to nearest pedestrian-centre distance, `r_r` the header's `footprint_radius` |
//! | NCO | s | `dt` x records with `distance_to_static(robot centre) < body_radius + 0.1` (= 0.4 m) |
//! | UFS | s | `dt` x records with the robot centre on uneven floor ([`StaticMap::on_uneven_floor`]) |
//! | CP, CO | # | rising edges of the pedestrian / static contact flag; the previous record of the run (also across a lap boundary) is the reference, so a contact that lasts across the boundary counts once, in the lap where it began |
//! | Int | # | records with an intervention trigger |
//! | SPL | – | `S l / max(p, l)`, `p` the driven path length of the lap (including teleoperated driving), `l` the shortest collision-free lap length |
//! | STL | – | `S t* / max(t, t*)`, `t* = l / 0.5 m/s`, `t = dt x records` the lap time (including teleoperation) |
//! | S | – | 1 when the lap was completed (interventions do not fail a lap), else 0 |
//! | min_ped_dist | m | minimum `d_h` over the lap; empty when no pedestrian was present |
//! | jerk_linear, jerk_angular | m/s^3, rad/s^3 | RMS jerk of the measured velocity, see [`crate::jerk`] |
//! | ped_extra_time | s | pedestrian disturbance vs the counterfactual run: the extra time each pedestrian needs to reach the same progress along its own route, added up over the lap's records and summed over pedestrians, see [`crate::pedestrian_disturbance`]; empty without a counterfactual log |
//! | ped_delayed_share | – | share of the pedestrians present in the lap (with a preferred speed) whose extra time over the lap exceeds `disturbance.delayed_threshold_s` (1 s); empty without a counterfactual log or without pedestrians |
//! | driven_share | – | share of the lap's net progress along the route made by the controller: each record's signed progress (its pose projected on the header's route, searched within `progress_window` of the previous projection, the first from the route start) goes to the controller unless the record is teleoperated or triggers an intervention; empty when the lap's net progress is not positive or the header has no route |
//!
//! The driven path of the first lap starts at the header's `start_pose`.
//! With `include_teleoperated = false`, teleoperated records are left out of
//! IDV, NCO, UFS, CP and CO (not of Int, the lap time, the path length, the
//! minimum pedestrian distance, the jerk or the pedestrian disturbance). The
//! rising edge of CP/CO compares with the previous record whatever drove it,
//! so a contact that starts while teleoperated and lasts past the hand-back
//! is not counted (see `docs/evaluation-metrics.md`).
//! Int counts the triggers of the episode's intervention rule
//! ([`crate::intervention`]): by default a static contact counts in CO but
//! not in Int.

use serde::{Deserialize, Serialize};

use crate::StaticMap;
use crate::jerk::{jerk_series, rms};
use crate::laps::{LapSplitError, split_laps};
use crate::pedestrian_disturbance::{DisturbanceConfig, DisturbanceError, DisturbanceSeries};
use crate::route_progress::{ProgressTracker, RoutePolyline};
use crate::summary::MetricRow;
use crate::trajectory_log::{CounterfactualLog, RobotLog, StepRecord, TrajectoryHeader};

/// Configuration of the metrics; thresholds are margins on the logged robot radii.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// IDV threshold margin: `d_h < intimate_margin + footprint_radius` (default: `0.5` m, i.e. 1.0 m).
    pub intimate_margin: f32,
    /// NCO threshold margin: distance `< body_radius + near_collision_margin` (default: `0.1` m, i.e. 0.4 m).
    pub near_collision_margin: f32,
    /// Reference speed of STL's `t* = l / v` (default: `0.5` m/s).
    pub reference_speed: f32,
    /// Count teleoperated records in IDV, NCO, UFS, CP and CO (default:
    /// `false`: those metrics measure the policy, not the scripted recovery).
    pub include_teleoperated: bool,
    /// Pedestrian-disturbance settings.
    pub disturbance: DisturbanceConfig,
    /// How far (m) `driven_share`'s projection on the route may move per
    /// record (default: `3.0`, the episode's `progress_window`).
    pub progress_window: f32,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            intimate_margin: 0.5,
            near_collision_margin: 0.1,
            reference_speed: selfi_core::constants::REFERENCE_SPEED,
            include_teleoperated: false,
            disturbance: DisturbanceConfig::default(),
            progress_window: 3.0,
        }
    }
}

impl MetricsConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), MetricsError> {
        let bad = |field: &'static str, reason: String| {
            Err(MetricsError::InvalidConfig { field, reason })
        };
        if !(self.intimate_margin.is_finite() && self.intimate_margin >= 0.0) {
            return bad(
                "intimate_margin",
                format!("must be finite and >= 0 m, found {}", self.intimate_margin),
            );
        }
        if !(self.near_collision_margin.is_finite() && self.near_collision_margin >= 0.0) {
            return bad(
                "near_collision_margin",
                format!(
                    "must be finite and >= 0 m, found {}",
                    self.near_collision_margin
                ),
            );
        }
        if !(self.reference_speed.is_finite() && self.reference_speed > 0.0) {
            return bad(
                "reference_speed",
                format!("must be finite and > 0 m/s, found {}", self.reference_speed),
            );
        }
        if !(self.progress_window.is_finite() && self.progress_window > 0.0) {
            return bad(
                "progress_window",
                format!("must be finite and > 0 m, found {}", self.progress_window),
            );
        }
        self.disturbance.validate()?;
        Ok(())
    }
}

/// Why metrics could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    /// A configuration value is out of range.
    #[error("metrics config: field `{field}`: {reason}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The shortest lap length is not a positive number.
    #[error("shortest lap length must be finite and > 0 m, found {0}")]
    InvalidShortestLength(f32),
    /// The log's lap structure is broken.
    #[error(transparent)]
    Laps(#[from] LapSplitError),
    /// The disturbance could not be computed.
    #[error(transparent)]
    Disturbance(#[from] DisturbanceError),
    /// The counterfactual log does not belong to the robot run.
    #[error(
        "counterfactual log does not match the robot log: header field `{field}` is {counterfactual} instead of {robot}"
    )]
    CounterfactualMismatch {
        /// Header field that differs.
        field: &'static str,
        /// Value in the robot log.
        robot: String,
        /// Value in the counterfactual log.
        counterfactual: String,
    },
}

/// Metrics of one lap (units in the field docs; column names in [`LapMetrics::COLUMNS`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LapMetrics {
    /// Lap index from the log.
    pub lap: u32,
    /// Intimate-distance violation duration (s).
    pub idv: f32,
    /// Near-collision duration (s).
    pub nco: f32,
    /// Duration on uneven floor (s).
    pub ufs: f32,
    /// Collisions with pedestrians (#).
    pub cp: u32,
    /// Collisions with static objects (#).
    pub co: u32,
    /// Interventions (#).
    pub int: u32,
    /// Success weighted by path length.
    pub spl: f32,
    /// Success weighted by time length.
    pub stl: f32,
    /// Minimum robot–pedestrian centre distance (m); `None` without pedestrians.
    pub min_ped_dist: Option<f32>,
    /// RMS linear jerk (m/s^3); `None` without samples.
    pub jerk_linear: Option<f32>,
    /// RMS angular jerk (rad/s^3); `None` without samples.
    pub jerk_angular: Option<f32>,
    /// Pedestrians' extra time vs the counterfactual run, summed (s).
    pub ped_extra_time: Option<f32>,
    /// Share of the lap's pedestrians delayed by more than the threshold (1 s).
    pub ped_delayed_share: Option<f32>,
    /// Lap time `t` (s).
    pub lap_time: f32,
    /// Driven path length `p` (m).
    pub path_length: f32,
    /// Shortest collision-free lap length `l` (m).
    pub shortest_length: f32,
    /// Whether the lap was completed (`S = 1`).
    pub completed: bool,
    /// Share of the lap's net route progress made by the controller (not
    /// teleoperated); `None` without positive net progress or without a route.
    pub driven_share: Option<f32>,
}

impl LapMetrics {
    /// Column names in paper order, then the extras (the `lap` column excluded).
    pub const COLUMNS: [&'static str; 18] = [
        "IDV",
        "NCO",
        "UFS",
        "CP",
        "CO",
        "Int",
        "SPL",
        "STL",
        "min_ped_dist",
        "jerk_linear",
        "jerk_angular",
        "ped_extra_time",
        "ped_delayed_share",
        "lap_time",
        "path_length",
        "shortest_length",
        "completed",
        "driven_share",
    ];

    /// Values in the order of [`LapMetrics::COLUMNS`]; `completed` is 0 or 1.
    pub fn values(&self) -> [Option<f64>; 18] {
        let f = |x: f32| Some(f64::from(x));
        let o = |x: Option<f32>| x.map(f64::from);
        [
            f(self.idv),
            f(self.nco),
            f(self.ufs),
            Some(f64::from(self.cp)),
            Some(f64::from(self.co)),
            Some(f64::from(self.int)),
            f(self.spl),
            f(self.stl),
            o(self.min_ped_dist),
            o(self.jerk_linear),
            o(self.jerk_angular),
            o(self.ped_extra_time),
            o(self.ped_delayed_share),
            f(self.lap_time),
            f(self.path_length),
            f(self.shortest_length),
            Some(if self.completed { 1.0 } else { 0.0 }),
            o(self.driven_share),
        ]
    }
}

impl MetricRow for LapMetrics {
    fn metric_values(&self) -> Vec<(String, Option<f64>)> {
        Self::COLUMNS
            .iter()
            .zip(self.values())
            .map(|(name, v)| ((*name).to_owned(), v))
            .collect()
    }
}

/// Compute the metrics of every lap of `log` (including a trailing incomplete lap).
///
/// `shortest_length` is the lap's `l` (m), e.g. from
/// [`crate::shortest_lap_length`] on the same map and the header's route.
/// `counterfactual` enables the disturbance columns.
pub fn lap_metrics(
    log: &RobotLog,
    map: &(impl StaticMap + ?Sized),
    shortest_length: f32,
    counterfactual: Option<&CounterfactualLog>,
    config: &MetricsConfig,
) -> Result<Vec<LapMetrics>, MetricsError> {
    config.validate()?;
    if !(shortest_length.is_finite() && shortest_length > 0.0) {
        return Err(MetricsError::InvalidShortestLength(shortest_length));
    }
    let h = &log.header;
    let records = &log.records;
    let laps = split_laps(records)?;
    let disturbance = match counterfactual {
        Some(cf) => {
            check_counterfactual(h, &cf.header)?;
            Some(DisturbanceSeries::compute(
                records,
                &cf.records,
                h.dt,
                &config.disturbance,
            )?)
        }
        None => None,
    };
    let velocities: Vec<_> = records.iter().map(|r| r.velocity).collect();
    let jerk = jerk_series(&velocities, h.dt);
    let intimate = config.intimate_margin + h.footprint_radius;
    let near = config.near_collision_margin + h.body_radius;
    let t_star = shortest_length / config.reference_speed;
    let progress = progress_deltas(h, records, config.progress_window);

    let mut out = Vec::with_capacity(laps.len());
    for span in laps {
        let mut m = LapMetrics {
            lap: span.lap,
            idv: 0.0,
            nco: 0.0,
            ufs: 0.0,
            cp: 0,
            co: 0,
            int: 0,
            spl: 0.0,
            stl: 0.0,
            min_ped_dist: None,
            jerk_linear: None,
            jerk_angular: None,
            ped_extra_time: None,
            ped_delayed_share: None,
            lap_time: 0.0,
            path_length: 0.0,
            shortest_length,
            completed: span.completed,
            driven_share: None,
        };
        let (mut net, mut driven) = (0.0f32, 0.0f32);
        let (mut n_idv, mut n_nco, mut n_ufs) = (0u32, 0u32, 0u32);
        for k in span.records.clone() {
            let r = &records[k];
            let prev = k.checked_sub(1).map(|i| &records[i]);
            let prev_pos = prev.map_or(h.start_pose.position(), |p| p.position());
            m.path_length += (r.position() - prev_pos).norm();
            m.int += u32::from(r.intervention.is_some());
            if let Some(p) = &progress {
                net += p[k];
                if !(r.teleoperated || r.intervention.is_some()) {
                    driven += p[k];
                }
            }
            let d_h = r.nearest_pedestrian_distance();
            if let Some(d) = d_h {
                m.min_ped_dist = Some(m.min_ped_dist.map_or(d, |x| x.min(d)));
            }
            if r.teleoperated && !config.include_teleoperated {
                continue;
            }
            n_idv += u32::from(d_h.is_some_and(|d| d < intimate));
            n_nco += u32::from(map.distance_to_static(r.position()) < near);
            n_ufs += u32::from(map.on_uneven_floor(r.position()));
            let (prev_ped, prev_static) = prev.map_or((false, false), |p| {
                (p.contacts.pedestrian, p.contacts.static_obstacle)
            });
            m.cp += u32::from(r.contacts.pedestrian && !prev_ped);
            m.co += u32::from(r.contacts.static_obstacle && !prev_static);
        }
        if progress.is_some() && net > 0.0 {
            m.driven_share = Some(driven / net);
        }
        let n = span.records.len() as f32;
        m.idv = n_idv as f32 * h.dt;
        m.nco = n_nco as f32 * h.dt;
        m.ufs = n_ufs as f32 * h.dt;
        m.lap_time = n * h.dt;
        let success = if span.completed { 1.0 } else { 0.0 };
        m.spl = success * shortest_length / m.path_length.max(shortest_length);
        m.stl = success * t_star / m.lap_time.max(t_star);
        let lap_jerk: Vec<_> = jerk[span.records.clone()]
            .iter()
            .flatten()
            .copied()
            .collect();
        m.jerk_linear = rms(lap_jerk.iter().map(|j| j.0));
        m.jerk_angular = rms(lap_jerk.iter().map(|j| j.1));
        if let Some(d) = &disturbance {
            let totals = d.total_over(span.records.clone());
            m.ped_extra_time = Some(totals.extra_time);
            m.ped_delayed_share = totals.delayed_share;
        }
        out.push(m);
    }
    Ok(out)
}

/// Signed route progress (m) of each record: the change of the windowed
/// projection on the header's route since the previous record (the first
/// record's from the route start). `None` when the header has no route.
fn progress_deltas(h: &TrajectoryHeader, records: &[StepRecord], window: f32) -> Option<Vec<f32>> {
    let mut route = h.route.clone();
    if route.len() < 2 {
        return None;
    }
    if route.first() != route.last() {
        route.push(route[0]);
    }
    let polyline = RoutePolyline::new(route);
    let length = polyline.length();
    if !length.is_finite() || length <= 0.0 {
        return None;
    }
    let mut tracker = ProgressTracker::new(polyline, window);
    Some(
        records
            .iter()
            .map(|r| {
                let before = tracker.cumulative();
                tracker.update(r.position()).0 - before
            })
            .collect(),
    )
}

fn check_counterfactual(
    robot: &TrajectoryHeader,
    cf: &TrajectoryHeader,
) -> Result<(), MetricsError> {
    let mismatch = |field: &'static str, r: String, c: String| {
        if r == c {
            Ok(())
        } else {
            Err(MetricsError::CounterfactualMismatch {
                field,
                robot: r,
                counterfactual: c,
            })
        }
    };
    mismatch("scenario", robot.scenario.clone(), cf.scenario.clone())?;
    mismatch("seed", robot.seed.to_string(), cf.seed.to_string())?;
    mismatch("dt", robot.dt.to_string(), cf.dt.to_string())?;
    mismatch(
        "obstacle_set",
        format!("{:?}", robot.obstacle_set),
        format!("{:?}", cf.obstacle_set),
    )?;
    if robot.scenario_source != cf.scenario_source {
        return Err(MetricsError::CounterfactualMismatch {
            field: "scenario_source",
            robot: format!("{} bytes", robot.scenario_source.len()),
            counterfactual: format!("{} bytes of different text", cf.scenario_source.len()),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Polygon;
    use crate::laps::tests::rec;
    use crate::trajectory_log::{
        InterventionTrigger, LogKind, ObstacleSet, PedestrianFrame, PedestrianRecord, PoseRecord,
        StepRecord, TrajectoryLog,
    };
    use crate::{ObjectKind, PrimitiveMap};
    use approx::assert_relative_eq;
    use nalgebra::Point2;
    use selfi_core::Action;

    /// Open floor with a mat over x in [0.75, 1.75] and a 0.1 m object at (3, 0.45).
    fn map() -> PrimitiveMap {
        PrimitiveMap::new(Point2::new(-5.0, -5.0), Point2::new(20.0, 5.0))
            .with_mat(Polygon::rectangle(
                Point2::new(0.75, -1.0),
                Point2::new(1.75, 1.0),
            ))
            .with_circle(Point2::new(3.0, 0.45), 0.1, ObjectKind::UnseenObject)
    }

    fn header(dt: f32) -> TrajectoryHeader {
        TrajectoryHeader::new(
            LogKind::Robot,
            "hand",
            "hand-built",
            ObstacleSet::Unseen,
            1,
            "test",
        )
        .with_dt(dt)
        .with_start_pose(PoseRecord::new(0.0, 0.0, 0.0))
    }

    /// Eight records; the robot drives along y = 0 with x = 0.5 (k + 1).
    /// Lap 0 = records 0..4 (completed at k = 3), lap 1 = records 4..8 (not completed).
    /// A pedestrian stands at (2, 0.8). Pedestrian contact at k = 1, 3, 4;
    /// static contact at k = 5, 7; a collision intervention at k = 5.
    fn hand_log(dt: f32) -> RobotLog {
        let records: Vec<StepRecord> = (0..8u64)
            .map(|k| {
                let mut r = rec(k, u32::from(k >= 4), k == 3);
                r.time = (k + 1) as f32 * dt;
                r.pose = PoseRecord::new(0.5 * (k + 1) as f32, 0.0, 0.0);
                r.velocity = Action::new(0.5 / dt, 0.0);
                r.pedestrians = vec![PedestrianRecord {
                    id: 1,
                    x: 2.0,
                    y: 0.8,
                    vx: 0.0,
                    vy: 0.0,
                }];
                r.contacts.pedestrian = matches!(k, 1 | 3 | 4);
                r.contacts.static_obstacle = matches!(k, 5 | 7);
                r.intervention = (k == 5).then_some(InterventionTrigger::Collision);
                r
            })
            .collect();
        TrajectoryLog {
            header: header(dt),
            records,
        }
    }

    #[test]
    fn driven_share_gives_each_record_its_progress_along_the_route() {
        // Route along y = 0 from 0 to 10 m and back along y = 0.5 (a 21 m
        // loop). The hand
        // log advances 0.5 m per record; record 2 is teleoperated and record
        // 5 triggers an intervention, so lap 0 (records 0..4, 2 m) was
        // driven 1.5 m of 2 and lap 1 (records 4..8, 2 m) 1.5 m of 2.
        let mut log = hand_log(1.0);
        log.header = log.header.with_route(vec![
            Point2::new(0.0, 0.0),
            Point2::new(10.0, 0.0),
            Point2::new(10.0, 0.5),
            Point2::new(0.0, 0.5),
        ]);
        log.records[2].teleoperated = true;
        let laps = lap_metrics(&log, &map(), 1.5, None, &MetricsConfig::default()).unwrap();
        assert_relative_eq!(laps[0].driven_share.unwrap(), 0.75, epsilon = 1e-6);
        assert_relative_eq!(laps[1].driven_share.unwrap(), 0.75, epsilon = 1e-6);
        // Driving backwards is negative progress for whoever drove it.
        for (k, x) in [(4, 2.5), (5, 3.0), (6, 0.5), (7, 2.5)] {
            log.records[k].pose = PoseRecord::new(x, 0.0, 0.0);
        }
        // Lap 1 now: +0.5 (driven), +0.5 (the intervention), -2.5 (driven),
        // +2.0 (driven): net 0.5 m, of which the controller made 0.
        let laps = lap_metrics(&log, &map(), 1.5, None, &MetricsConfig::default()).unwrap();
        assert_relative_eq!(laps[1].driven_share.unwrap(), 0.0, epsilon = 1e-5);
        // A lap that makes no net progress has no share.
        log.records[7].pose = PoseRecord::new(1.0, 0.0, 0.0);
        let laps = lap_metrics(&log, &map(), 1.5, None, &MetricsConfig::default()).unwrap();
        assert_eq!(laps[1].driven_share, None);
        // Without a route (the hand log's header) there is no share.
        let plain =
            lap_metrics(&hand_log(1.0), &map(), 1.5, None, &MetricsConfig::default()).unwrap();
        assert!(plain.iter().all(|m| m.driven_share.is_none()));
        let bad = MetricsConfig {
            progress_window: 0.0,
            ..MetricsConfig::default()
        };
        assert!(
            lap_metrics(&log, &map(), 1.5, None, &bad)
                .unwrap_err()
                .to_string()
                .contains("progress_window")
        );
    }

    #[test]
    fn hand_built_trajectory_by_hand() {
        let laps =
            lap_metrics(&hand_log(1.0), &map(), 1.5, None, &MetricsConfig::default()).unwrap();
        assert_eq!(laps.len(), 2);
        let (a, b) = (&laps[0], &laps[1]);
        // d_h at x = 0.5 .. 4: 1.70, 1.28, 0.943, 0.8 | 0.943, 1.28, 1.70, 2.15; < 1.0 at x = 1.5, 2 | 2.5.
        assert_eq!((a.idv, b.idv), (2.0, 1.0));
        assert_relative_eq!(a.min_ped_dist.unwrap(), 0.8);
        assert_relative_eq!(
            b.min_ped_dist.unwrap(),
            (0.25f32 + 0.64).sqrt(),
            epsilon = 1e-6
        );
        // Object surface within 0.4 m only at x = 3 (k = 5): 0.45 - 0.1 = 0.35 m.
        assert_eq!((a.nco, b.nco), (0.0, 1.0));
        // Mat covers x = 1 and 1.5.
        assert_eq!((a.ufs, b.ufs), (2.0, 0.0));
        // Pedestrian contact rising at k = 1 and k = 3; k = 4 continues the k = 3 contact.
        assert_eq!((a.cp, b.cp), (2, 0));
        assert_eq!((a.co, b.co), (0, 2));
        assert_eq!((a.int, b.int), (0, 1));
        // Driven 2 m per lap (the first from the start pose), l = 1.5 m: SPL = 1.5 / 2.
        assert_relative_eq!(a.path_length, 2.0);
        assert_relative_eq!(b.path_length, 2.0);
        assert_relative_eq!(a.spl, 0.75);
        // t = 4 s, t* = 1.5 / 0.5 = 3 s: STL = 0.75.
        assert_eq!(a.lap_time, 4.0);
        assert_relative_eq!(a.stl, 0.75);
        // Lap 1 was not completed: S = 0.
        assert!(a.completed && !b.completed);
        assert_eq!((b.spl, b.stl), (0.0, 0.0));
        // Constant velocity: zero jerk; lap 0 has samples from k = 2 only.
        assert_eq!((a.jerk_linear, a.jerk_angular), (Some(0.0), Some(0.0)));
        assert_eq!((a.ped_extra_time, a.ped_delayed_share), (None, None));
    }

    #[test]
    fn durations_scale_with_the_logged_dt() {
        let laps = lap_metrics(
            &hand_log(1.0 / 3.0),
            &map(),
            1.5,
            None,
            &MetricsConfig::default(),
        )
        .unwrap();
        assert_relative_eq!(laps[0].idv, 2.0 / 3.0);
        assert_relative_eq!(laps[0].lap_time, 4.0 / 3.0);
        // t = 4/3 s < t* = 3 s: STL = 1 (never above 1).
        assert_relative_eq!(laps[0].stl, 1.0);
    }

    #[test]
    fn spl_is_one_when_driving_the_shortest_path() {
        let laps =
            lap_metrics(&hand_log(1.0), &map(), 2.0, None, &MetricsConfig::default()).unwrap();
        assert_relative_eq!(laps[0].spl, 1.0);
        // A shorter drive than l (cut corner through the grid margin) is capped at 1.
        let laps =
            lap_metrics(&hand_log(1.0), &map(), 3.0, None, &MetricsConfig::default()).unwrap();
        assert_relative_eq!(laps[0].spl, 1.0);
    }

    #[test]
    fn teleoperated_steps_can_be_excluded() {
        let mut log = hand_log(1.0);
        log.records[5].teleoperated = true;
        // The default leaves teleoperated records out.
        let b = lap_metrics(&log, &map(), 1.5, None, &MetricsConfig::default()).unwrap()[1];
        assert_eq!((b.nco, b.co, b.int), (0.0, 1, 1));
        assert_relative_eq!(b.lap_time, 4.0);
        let all = MetricsConfig {
            include_teleoperated: true,
            ..MetricsConfig::default()
        };
        let b = lap_metrics(&log, &map(), 1.5, None, &all).unwrap()[1];
        assert_eq!((b.nco, b.co), (1.0, 2));
    }

    #[test]
    fn a_contact_starting_while_teleoperated_and_outlasting_the_hand_back_counts_nowhere() {
        // Lap 1 is records 4..8: a static contact starts on teleoperated
        // record 5 and lasts, through teleoperated 6, to autonomous 7.
        let mut log = hand_log(1.0);
        for k in 5..8 {
            log.records[k].contacts.static_obstacle = true;
        }
        log.records[5].teleoperated = true;
        log.records[6].teleoperated = true;
        let b = lap_metrics(&log, &map(), 1.5, None, &MetricsConfig::default()).unwrap()[1];
        assert_eq!(b.co, 0, "no rising edge on an autonomous record");
        let all = MetricsConfig {
            include_teleoperated: true,
            ..MetricsConfig::default()
        };
        let b = lap_metrics(&log, &map(), 1.5, None, &all).unwrap()[1];
        assert_eq!(b.co, 1, "counted once where it began");
    }

    #[test]
    fn min_distance_and_jerk_include_teleoperated_records() {
        // Record 3 (lap 0) is the closest approach, 0.8 m; teleoperate it.
        let mut log = hand_log(1.0);
        log.records[3].teleoperated = true;
        log.records[3].velocity = Action::new(0.0, 0.0);
        let all = MetricsConfig {
            include_teleoperated: true,
            ..MetricsConfig::default()
        };
        let a = lap_metrics(&log, &map(), 1.5, None, &MetricsConfig::default()).unwrap();
        let b = lap_metrics(&log, &map(), 1.5, None, &all).unwrap();
        assert_relative_eq!(a[0].min_ped_dist.unwrap(), 0.8);
        for lap in 0..2 {
            assert_eq!(a[lap].min_ped_dist, b[lap].min_ped_dist);
            assert_eq!(a[lap].jerk_linear, b[lap].jerk_linear);
        }
        assert!(
            a[0].jerk_linear.unwrap() > 0.0,
            "the teleoperated stop is in the jerk"
        );
    }

    #[test]
    fn jerk_of_a_stop_by_hand() {
        // Lap 1 (records 4..8) brakes from 0.5 m/s to 0 at record 6 (dt = 1): second
        // differences 0 (k = 4, 5), 0 - 2(0.5) + 0.5 = -0.5 (k = 6), 0 - 0 + 0.5 = 0.5 (k = 7);
        // RMS = sqrt((0.25 + 0.25) / 4).
        let mut log = hand_log(1.0);
        for r in &mut log.records {
            r.velocity = Action::new(if r.step >= 6 { 0.0 } else { 0.5 }, 0.0);
        }
        let laps = lap_metrics(&log, &map(), 1.5, None, &MetricsConfig::default()).unwrap();
        assert_relative_eq!(
            laps[1].jerk_linear.unwrap(),
            (0.5f32 / 4.0).sqrt(),
            epsilon = 1e-6
        );
        assert_eq!(laps[0].jerk_linear, Some(0.0));
    }

    #[test]
    fn disturbance_columns_from_a_counterfactual() {
        // Counterfactual: the pedestrian walks 1 m/s along y = 3; robot run: it waits
        // at the start for the first two steps (dt = 1), i.e. 2 s of delay in lap 0.
        let mut log = hand_log(1.0);
        for r in &mut log.records {
            let x = (r.step as f32 - 2.0).max(0.0);
            r.pedestrians = vec![PedestrianRecord {
                id: 1,
                x,
                y: 3.0,
                vx: 1.0,
                vy: 0.0,
            }];
        }
        let frames = (0..8u64)
            .map(|k| PedestrianFrame {
                step: k,
                time: (k + 1) as f32,
                pedestrians: vec![PedestrianRecord {
                    id: 1,
                    x: k as f32,
                    y: 3.0,
                    vx: 1.0,
                    vy: 0.0,
                }],
            })
            .collect();
        let cf = TrajectoryLog {
            header: log.header.counterfactual(),
            records: frames,
        };
        let laps = lap_metrics(&log, &map(), 1.5, Some(&cf), &MetricsConfig::default()).unwrap();
        assert_relative_eq!(laps[0].ped_extra_time.unwrap(), 2.0, epsilon = 1e-5);
        assert_relative_eq!(laps[1].ped_extra_time.unwrap(), 0.0, epsilon = 1e-5);
        // One pedestrian, delayed 2 s (> 1 s) in lap 0, not in lap 1.
        assert_eq!(laps[0].ped_delayed_share, Some(1.0));
        assert_eq!(laps[1].ped_delayed_share, Some(0.0));

        let mut other = cf.clone();
        other.header.seed = 99;
        let err =
            lap_metrics(&log, &map(), 1.5, Some(&other), &MetricsConfig::default()).unwrap_err();
        assert!(
            matches!(
                err,
                MetricsError::CounterfactualMismatch { field: "seed", .. }
            ),
            "{err}"
        );
    }

    #[test]
    fn bad_inputs_are_named() {
        let err =
            lap_metrics(&hand_log(1.0), &map(), 0.0, None, &MetricsConfig::default()).unwrap_err();
        assert!(matches!(err, MetricsError::InvalidShortestLength(_)));
        let cfg = MetricsConfig {
            reference_speed: -1.0,
            ..MetricsConfig::default()
        };
        let err = lap_metrics(&hand_log(1.0), &map(), 1.0, None, &cfg).unwrap_err();
        assert!(matches!(
            err,
            MetricsError::InvalidConfig {
                field: "reference_speed",
                ..
            }
        ));
        let mut log = hand_log(1.0);
        log.records[3].lap_completed = false;
        let err = lap_metrics(&log, &map(), 1.0, None, &MetricsConfig::default()).unwrap_err();
        assert!(err.to_string().contains("step 4"), "{err}");
    }

    #[test]
    fn metrics_stay_finite_on_a_long_random_walk() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut log = hand_log(1.0 / 3.0);
        let template = log.records[0].clone();
        log.records.clear();
        let (mut x, mut y) = (0.0f32, 0.0f32);
        for k in 0..900u64 {
            x += rng.random_range(-0.2..0.2);
            y += rng.random_range(-0.2..0.2);
            let mut r = template.clone();
            r.step = k;
            r.time = (k + 1) as f32 / 3.0;
            r.lap = (k / 300) as u32;
            r.lap_completed = k % 300 == 299;
            r.pose = PoseRecord::new(x, y, 0.0);
            r.velocity = Action::new(rng.random_range(0.0..0.5), rng.random_range(-1.0..1.0));
            r.contacts.pedestrian = rng.random_bool(0.1);
            r.contacts.static_obstacle = rng.random_bool(0.1);
            log.records.push(r);
        }
        let laps = lap_metrics(&log, &map(), 10.0, None, &MetricsConfig::default()).unwrap();
        assert_eq!(laps.len(), 3);
        for m in &laps {
            assert!(m.values().iter().flatten().all(|v| v.is_finite()));
            assert!((0.0..=1.0).contains(&m.spl) && (0.0..=1.0).contains(&m.stl));
            assert!(m.idv <= m.lap_time && m.nco <= m.lap_time && m.ufs <= m.lap_time);
        }
    }
}
