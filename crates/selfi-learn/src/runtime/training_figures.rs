//! Figures of an online training run (SPEC S10.3): interventions per
//! training lap, and a time-lapse of the closest robot–pedestrian encounter
//! of a run (the harness's trajectory figure on the stretch around it).

use std::path::Path;

use nalgebra::Point2;
use selfi_eval::figures::{
    InterventionCurve, InterventionFigureConfig, MapDrawing, TrajectoryFigureConfig,
    render_interventions_svg, render_trajectory_svg,
};
use selfi_eval::world_map::map_drawing;
use selfi_eval::{LapMetrics, RobotLog, read_trajectory};
use selfi_sim::scenario::Scenario;
use selfi_sim::world::StaticWorld;
use serde::Serialize;

use crate::runtime::runtime_error::RuntimeError;

/// Half-width of the time-lapse window around the closest approach
/// (control steps; 30 = 10 s at 3 Hz).
pub const ENCOUNTER_HALF_WINDOW: usize = 30;

/// Margin around the robot's stretch in the time-lapse (m).
const ENCOUNTER_MARGIN: f32 = 2.0;

/// The closest approach of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Encounter {
    /// Control step of the closest approach.
    pub step: u64,
    /// Robot time (s).
    pub time: f32,
    /// Robot centre to nearest pedestrian centre (m).
    pub distance: f32,
}

/// Writes the interventions-per-lap curve of one training run to `path`.
///
/// # Errors
///
/// [`RuntimeError::Report`] if the figure cannot be written.
pub fn render_training_interventions(
    path: &Path,
    label: &str,
    laps: &[LapMetrics],
) -> Result<(), RuntimeError> {
    let curve = InterventionCurve {
        label: label.to_string(),
        per_seed: vec![laps.iter().map(|l| l.int as f32).collect()],
    };
    let config = InterventionFigureConfig {
        title: Some(format!(
            "Interventions per lap during online training ({label})"
        )),
        ..InterventionFigureConfig::default()
    };
    render_interventions_svg(path, &[curve], &config)
        .map_err(|e| RuntimeError::Report(format!("{}: {e}", path.display())))
}

/// The closest autonomous robot–pedestrian approach of `log`, if any
/// pedestrian was ever present.
pub fn closest_encounter(log: &RobotLog) -> Option<(usize, Encounter)> {
    log.records
        .iter()
        .enumerate()
        .filter(|(_, r)| !r.teleoperated)
        .filter_map(|(i, r)| r.nearest_pedestrian_distance().map(|d| (i, r, d)))
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(i, r, d)| {
            (
                i,
                Encounter {
                    step: r.step,
                    time: r.time,
                    distance: d,
                },
            )
        })
}

/// The floor plan of the world a robot log was recorded in (its embedded
/// scenario, obstacle set and seed), for top-down figures.
///
/// # Errors
///
/// [`RuntimeError::Report`] if the embedded scenario does not parse.
pub fn logged_map_drawing(log: &RobotLog) -> Result<MapDrawing, RuntimeError> {
    let header = &log.header;
    let scenario = Scenario::from_toml_str(&header.scenario_source, &header.scenario)
        .map_err(|e| RuntimeError::Report(e.to_string()))?;
    let world = StaticWorld::build(&scenario, header.obstacle_set, header.seed);
    Ok(map_drawing(&scenario, &world))
}

/// Writes a time-lapse SVG of the closest encounter of the robot log at
/// `log_path` to `svg_path` (nothing when no pedestrian was ever present).
///
/// # Errors
///
/// [`RuntimeError::Report`] if the log cannot be read or the figure written.
pub fn render_closest_encounter(
    log_path: &Path,
    svg_path: &Path,
) -> Result<Option<Encounter>, RuntimeError> {
    let report = |e: String| RuntimeError::Report(e);
    let log: RobotLog =
        read_trajectory(log_path).map_err(|e| report(format!("{}: {e}", log_path.display())))?;
    let Some((index, encounter)) = closest_encounter(&log) else {
        return Ok(None);
    };
    let header = &log.header;
    let drawing = logged_map_drawing(&log)?;
    let lo_i = index.saturating_sub(ENCOUNTER_HALF_WINDOW);
    let hi_i = (index + ENCOUNTER_HALF_WINDOW + 1).min(log.records.len());
    let records = &log.records[lo_i..hi_i];
    let mut lo = Point2::new(f32::INFINITY, f32::INFINITY);
    let mut hi = Point2::new(f32::NEG_INFINITY, f32::NEG_INFINITY);
    for p in records.iter().map(|r| r.position()) {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    let m = ENCOUNTER_MARGIN;
    let config = TrajectoryFigureConfig {
        title: Some(format!(
            "{} — {} — closest encounter: {:.2} m at t = {:.1} s",
            header.scenario, header.controller, encounter.distance, encounter.time
        )),
        view: Some((
            Point2::new(lo.x - m, lo.y - m),
            Point2::new(hi.x + m, hi.y + m),
        )),
        snapshots: 6,
        ..TrajectoryFigureConfig::default()
    };
    render_trajectory_svg(svg_path, &drawing, header, records, &config)
        .map_err(|e| report(format!("{}: {e}", svg_path.display())))?;
    Ok(Some(encounter))
}
