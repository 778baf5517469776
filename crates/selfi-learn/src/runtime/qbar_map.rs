//! What the critic learned, on the map: `Qbar_1(s, a_{t-1}, pi(s))` of the
//! final networks at every autonomous state the robot drove through during
//! training, drawn on the top-down floor plan (glass light blue, small
//! objects and chairs by kind, mats sand-coloured), so a user can see
//! whether the critic marks glass, small objects and the mat.
//!
//! Each point is coloured by its **advantage over the mean**,
//! `Qbar(s, pi(s)) - mean_s Qbar(s, pi(s))` over the run: blue below the
//! run's mean (states the critic expects to cost reward), yellow above.
//! The values are also written as CSV (`step, x, y, qbar, advantage`), the
//! position being the robot's ground-truth position when the state was
//! observed (the pose after step `t - 1` of the training log).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Point2;
use plotters::prelude::*;
use selfi_eval::figures::{MapDrawing, viridis};
use selfi_eval::primitive_map::{ObjectKind, ObjectShape};
use selfi_eval::{RobotLog, atomic_write, read_trajectory};

use crate::online::{Method, Transition};
use crate::runtime::runtime_error::RuntimeError;
use crate::runtime::training_figures::logged_map_drawing;

/// File names of the figure and its values in a training run directory.
pub mod files {
    /// The figure.
    pub const QBAR_MAP_SVG: &str = "qbar_map.svg";
    /// Its values.
    pub const QBAR_MAP_CSV: &str = "qbar_map.csv";
}

/// One state on the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QbarPoint {
    /// Control step of the transition.
    pub step: u64,
    /// Robot position when `s` was observed (m).
    pub position: Point2<f32>,
    /// `Qbar_1(s, a_{t-1}, pi(s))`.
    pub qbar: f32,
}

/// The critic values of `transitions` placed on the positions of the
/// training log `log` (transitions whose step the log lacks are skipped).
/// `None` for a method without a critic.
///
/// # Errors
///
/// As [`Method::critic_values`].
pub fn qbar_points(
    method: &dyn Method,
    transitions: &[&Transition],
    log: &RobotLog,
) -> Result<Option<Vec<QbarPoint>>, RuntimeError> {
    let Some(values) = method.critic_values(transitions)? else {
        return Ok(None);
    };
    let by_step: HashMap<u64, usize> = log
        .records
        .iter()
        .enumerate()
        .map(|(i, r)| (r.step, i))
        .collect();
    let points = transitions
        .iter()
        .zip(values)
        .filter_map(|(t, qbar)| {
            // s_t was observed after step t - 1.
            let i = *by_step.get(&t.step.saturating_sub(1))?;
            Some(QbarPoint {
                step: t.step,
                position: log.records[i].position(),
                qbar,
            })
        })
        .collect();
    Ok(Some(points))
}

/// Writes `qbar_map.svg` and `qbar_map.csv` into `out` for the online
/// transitions of the run whose training log is `out/trajectory.jsonl`.
/// Returns the number of states drawn (`None`: the method has no critic,
/// nothing written).
///
/// # Errors
///
/// [`RuntimeError::Report`] if the log cannot be read or a file written.
pub fn write_qbar_map(
    out: &Path,
    log_name: &str,
    method: &dyn Method,
    transitions: &[&Transition],
) -> Result<Option<usize>, RuntimeError> {
    let report = |e: String| RuntimeError::Report(e);
    let log_path = out.join(log_name);
    let log: RobotLog =
        read_trajectory(&log_path).map_err(|e| report(format!("{}: {e}", log_path.display())))?;
    let Some(points) = qbar_points(method, transitions, &log)? else {
        return Ok(None);
    };
    let header = &log.header;
    let drawing = logged_map_drawing(&log)?;
    let title = format!(
        "{} — {}: Qbar(s, pi(s)) minus its mean along the training path",
        header.scenario,
        method.name()
    );
    let svg = qbar_map_svg(&drawing, &points, &title)?;
    atomic_write(out.join(files::QBAR_MAP_SVG), svg.as_bytes())
        .map_err(|e| report(format!("{}: {e}", files::QBAR_MAP_SVG)))?;
    let mean = mean_qbar(&points);
    let mut csv = String::from("step,x,y,qbar,advantage\n");
    for p in &points {
        let _ = writeln!(
            csv,
            "{},{:.3},{:.3},{:.5},{:.5}",
            p.step,
            p.position.x,
            p.position.y,
            p.qbar,
            p.qbar - mean
        );
    }
    atomic_write(out.join(files::QBAR_MAP_CSV), csv.as_bytes())
        .map_err(|e| report(format!("{}: {e}", files::QBAR_MAP_CSV)))?;
    Ok(Some(points.len()))
}

fn mean_qbar(points: &[QbarPoint]) -> f32 {
    if points.is_empty() {
        return 0.0;
    }
    points.iter().map(|p| p.qbar).sum::<f32>() / points.len() as f32
}

/// The figure as an SVG string (see the module docs).
///
/// # Errors
///
/// [`RuntimeError::Report`] if plotting fails.
pub fn qbar_map_svg(
    drawing: &MapDrawing,
    points: &[QbarPoint],
    title: &str,
) -> Result<String, RuntimeError> {
    let err = |e: String| RuntimeError::Report(format!("Qbar map: {e}"));
    let (mut lo, mut hi) = drawing
        .extent()
        .unwrap_or((Point2::new(0.0, 0.0), Point2::new(1.0, 1.0)));
    for p in points {
        lo = lo.inf(&p.position);
        hi = hi.sup(&p.position);
    }
    let (lo, hi) = (
        lo - nalgebra::Vector2::repeat(0.5),
        hi + nalgebra::Vector2::repeat(0.5),
    );
    let mean = mean_qbar(points);
    // Colour scale: the 2nd..98th percentile of the advantage, symmetric.
    let mut adv: Vec<f32> = points.iter().map(|p| (p.qbar - mean).abs()).collect();
    adv.sort_by(f32::total_cmp);
    let scale = adv
        .get(((adv.len() as f32 * 0.98) as usize).min(adv.len().saturating_sub(1)))
        .copied()
        .unwrap_or(1.0)
        .max(1e-6);
    let width = 1100u32;
    let plot_w = width - 260;
    let height =
        ((plot_w as f32 * (hi.y - lo.y) / (hi.x - lo.x)).round() as u32).clamp(200, 3000) + 90;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (main, side) = root.split_horizontally(width - 200);
        let main = main
            .titled(title, ("sans-serif", 18))
            .map_err(|e| err(e.to_string()))?;
        let mut chart = ChartBuilder::on(&main)
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(lo.x..hi.x, lo.y..hi.y)
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let sand = RGBColor(236, 214, 160);
        for mat in &drawing.mats {
            let v: Vec<(f32, f32)> = mat.vertices.iter().map(|p| (p.x, p.y)).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(v, sand.filled())))
                .map_err(|e| err(e.to_string()))?;
        }
        for (segments, style) in [
            (&drawing.walls, BLACK.stroke_width(2)),
            (&drawing.glass, RGBColor(90, 170, 230).stroke_width(3)),
        ] {
            chart
                .draw_series(
                    segments
                        .iter()
                        .map(|s| PathElement::new(vec![(s.a.x, s.a.y), (s.b.x, s.b.y)], style)),
                )
                .map_err(|e| err(e.to_string()))?;
        }
        for o in &drawing.objects {
            let colour = match o.kind {
                ObjectKind::Furniture => RGBColor(120, 120, 120),
                ObjectKind::Chair => RGBColor(200, 60, 60),
                ObjectKind::SmallObject | ObjectKind::UnseenObject => RGBColor(230, 120, 20),
            };
            let outline: Vec<(f32, f32)> = match o.shape {
                ObjectShape::Circle(c) => (0..=16)
                    .map(|k| {
                        let a = k as f32 / 16.0 * std::f32::consts::TAU;
                        (
                            c.centre.x + c.radius * a.cos(),
                            c.centre.y + c.radius * a.sin(),
                        )
                    })
                    .collect(),
                ObjectShape::Box(b) => b.corners().iter().map(|p| (p.x, p.y)).collect(),
            };
            chart
                .draw_series(std::iter::once(Polygon::new(outline, colour.filled())))
                .map_err(|e| err(e.to_string()))?;
        }
        chart
            .draw_series(points.iter().map(|p| {
                let t = (0.5 + 0.5 * (p.qbar - mean) / scale).clamp(0.0, 1.0);
                Circle::new((p.position.x, p.position.y), 3, viridis(t).filled())
            }))
            .map_err(|e| err(e.to_string()))?;
        // Colour bar.
        let bar_top = 60;
        let bar_h = 300;
        for k in 0..bar_h {
            let t = 1.0 - k as f32 / bar_h as f32;
            side.draw(&Rectangle::new(
                [(20, bar_top + k), (45, bar_top + k + 1)],
                viridis(t).filled(),
            ))
            .map_err(|e| err(e.to_string()))?;
        }
        let font = ("sans-serif", 14).into_font();
        for (text, y) in [
            (format!("+{scale:.3}"), bar_top),
            ("0 (run mean)".to_string(), bar_top + bar_h / 2),
            (format!("-{scale:.3}"), bar_top + bar_h),
        ] {
            side.draw(&Text::new(text, (52, y - 7), font.clone()))
                .map_err(|e| err(e.to_string()))?;
        }
        side.draw(&Text::new("Qbar - mean", (10, bar_top - 30), font.clone()))
            .map_err(|e| err(e.to_string()))?;
        side.draw(&Text::new(
            format!("mean Qbar {mean:.3}"),
            (10, bar_top + bar_h + 25),
            font.clone(),
        ))
        .map_err(|e| err(e.to_string()))?;
        side.draw(&Text::new(
            format!("{} states", points.len()),
            (10, bar_top + bar_h + 45),
            font,
        ))
        .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok(svg)
}
