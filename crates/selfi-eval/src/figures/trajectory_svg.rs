//! Top-down SVG of a run: static geometry, the robot's path coloured by
//! time, pedestrian paths, time-coloured snapshots of the robot and the
//! pedestrians near it (same colour = same time, as in the paper's
//! time-lapse figures), the closest robot–pedestrian approach (dotted),
//! contacts and intervention triggers. Axes are in metres with equal
//! aspect ratio; a colour bar on the right gives the time scale.

use std::path::Path;

use nalgebra::Point2;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::colormap::viridis;
use super::error::FigureError;
use super::map_drawing::{MapDrawing, bounding_box};
use crate::atomic_write;
use crate::primitive_map::{ObjectKind, ObjectShape};
use crate::trajectory_log::{StepRecord, TrajectoryHeader};

const FIGURE: &str = "trajectory figure";
const MARGIN: u32 = 15;
const X_LABEL_AREA: u32 = 45;
const Y_LABEL_AREA: u32 = 60;
const SIDE_WIDTH: u32 = 230;
const LEGEND_ROW: i32 = 19;
const TITLE_HEIGHT: u32 = 36;

/// Options of the trajectory figure.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryFigureConfig {
    /// Image width (default: `1000` px); the height follows from the aspect ratio.
    pub width_px: u32,
    /// Title above the plot (default: none).
    pub title: Option<String>,
    /// Region to show `(min, max)` (m) (default: everything drawn plus the robot path).
    pub view: Option<(Point2<f32>, Point2<f32>)>,
    /// Padding around the automatic view (default: `0.5` m).
    pub margin_m: f32,
    /// Number of evenly spaced time-lapse snapshots (default: `8`; `0` for none).
    pub snapshots: usize,
    /// Pedestrians within this distance of the robot appear in a snapshot (default: `4.0` m).
    pub snapshot_pedestrian_range: f32,
    /// Draw pedestrian paths (default: `true`).
    pub draw_pedestrians: bool,
}

impl Default for TrajectoryFigureConfig {
    fn default() -> Self {
        Self {
            width_px: 1000,
            title: None,
            view: None,
            margin_m: 0.5,
            snapshots: 8,
            snapshot_pedestrian_range: 4.0,
            draw_pedestrians: true,
        }
    }
}

/// Render the figure of `records` (a whole run or a slice of it) and write it to `path`.
pub fn render_trajectory_svg(
    path: impl AsRef<Path>,
    drawing: &MapDrawing,
    header: &TrajectoryHeader,
    records: &[StepRecord],
    config: &TrajectoryFigureConfig,
) -> Result<(), FigureError> {
    let svg = trajectory_svg(drawing, header, records, config)?;
    atomic_write(path, svg.as_bytes())?;
    Ok(())
}

/// Render the figure of `records` to an SVG string.
pub fn trajectory_svg(
    drawing: &MapDrawing,
    header: &TrajectoryHeader,
    records: &[StepRecord],
    config: &TrajectoryFigureConfig,
) -> Result<String, FigureError> {
    if config.width_px < SIDE_WIDTH + Y_LABEL_AREA + 2 * MARGIN + 100 {
        return Err(FigureError::InvalidInput {
            figure: FIGURE,
            reason: format!("width_px = {} is too small (at least 400)", config.width_px),
        });
    }
    let robot_path = robot_path(header, records);
    let (lo, hi) = view(drawing, &robot_path, config);
    let plot_w = config.width_px - SIDE_WIDTH - 2 * MARGIN - Y_LABEL_AREA;
    let aspect = (hi.y - lo.y) / (hi.x - lo.x);
    let plot_h = ((plot_w as f32 * aspect).round() as u32).clamp(150, 4 * plot_w);
    let title_h = if config.title.is_some() {
        TITLE_HEIGHT
    } else {
        0
    };
    let height = plot_h + 2 * MARGIN + X_LABEL_AREA + title_h;

    // The legend beside the plot may need more height than the plot: then draw again, taller.
    let (svg, entries) = draw(drawing, header, records, config, (lo, hi), height)?;
    let needed = side_height(entries, title_h);
    if needed <= height {
        return Ok(svg);
    }
    Ok(draw(drawing, header, records, config, (lo, hi), needed)?.0)
}

/// One rendering pass at a fixed image height; returns the SVG and the number of legend rows.
fn draw(
    drawing: &MapDrawing,
    header: &TrajectoryHeader,
    records: &[StepRecord],
    config: &TrajectoryFigureConfig,
    (lo, hi): (Point2<f32>, Point2<f32>),
    height: u32,
) -> Result<(String, usize), FigureError> {
    let robot_path = robot_path(header, records);
    let title_h = if config.title.is_some() {
        TITLE_HEIGHT
    } else {
        0
    };
    let mut svg = String::new();
    let entries;
    {
        let root = SVGBackend::with_string(&mut svg, (config.width_px, height)).into_drawing_area();
        let err = FigureError::render(FIGURE);
        root.fill(&WHITE).map_err(&err)?;
        let (main, side) = root.split_horizontally(config.width_px - SIDE_WIDTH);
        let main = match &config.title {
            Some(t) => main.titled(t, ("sans-serif", 22)).map_err(&err)?,
            None => main,
        };
        let (lo, hi) = equal_aspect(&main, lo, hi);
        let mut chart = ChartBuilder::on(&main)
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(lo.x..hi.x, lo.y..hi.y)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(&err)?;

        let mut legend = Legend::new();
        draw_map(&mut chart, drawing, &mut legend).map_err(&err)?;
        let (t0, t1) = time_span(header, records);
        let tnorm = |t: f32| if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        if config.draw_pedestrians {
            draw_pedestrian_paths(&mut chart, records, &mut legend).map_err(&err)?;
        }
        if !robot_path.is_empty() {
            let segments: Vec<_> = robot_path.windows(2).map(|w| (w[0], w[1])).collect();
            chart
                .draw_series(segments.into_iter().map(|((a, ta), (b, _))| {
                    PathElement::new(
                        vec![(a.x, a.y), (b.x, b.y)],
                        viridis(tnorm(ta)).stroke_width(3),
                    )
                }))
                .map_err(&err)?;
            legend.push((
                "robot path (colour = time)".into(),
                Glyph::Line(viridis(0.5), 3),
            ));
            let start = robot_path[0].0;
            chart
                .draw_series(std::iter::once(Circle::new(
                    (start.x, start.y),
                    6,
                    GREEN.filled(),
                )))
                .map_err(&err)?;
            legend.push(("start".into(), Glyph::Dot(GREEN)));
        }
        draw_snapshots(&mut chart, header, records, config, &tnorm, &mut legend).map_err(&err)?;
        draw_closest_approach(
            &mut chart,
            records,
            (header.body_radius, header.pedestrian_radius),
            &mut legend,
        )
        .map_err(&err)?;
        draw_events(&mut chart, records, &mut legend).map_err(&err)?;
        draw_side(&side, &legend, t0, t1, title_h).map_err(&err)?;
        entries = legend.len();
        root.present().map_err(&err)?;
    }
    Ok((svg, entries))
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
enum Glyph {
    Line(RGBColor, u32),
    Dashed(RGBColor),
    Rect(RGBColor),
    Dot(RGBColor),
    Ring(RGBColor),
    Cross(RGBColor),
    Triangle(RGBColor),
}

/// The legend, drawn beside the plot so it never hides data.
type Legend = Vec<(String, Glyph)>;

type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf32, plotters::coord::types::RangedCoordf32>,
>;
type PlotResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

/// Robot positions with their times; starts at the header's start pose when the slice starts at step 0.
fn robot_path(header: &TrajectoryHeader, records: &[StepRecord]) -> Vec<(Point2<f32>, f32)> {
    let mut out = Vec::with_capacity(records.len() + 1);
    if records.first().is_some_and(|r| r.step == 0) {
        out.push((header.start_pose.position(), 0.0));
    }
    out.extend(records.iter().map(|r| (r.position(), r.time)));
    out
}

fn time_span(header: &TrajectoryHeader, records: &[StepRecord]) -> (f32, f32) {
    match (records.first(), records.last()) {
        (Some(a), Some(b)) => ((a.time - header.dt).max(0.0), b.time),
        _ => (0.0, 0.0),
    }
}

fn view(
    drawing: &MapDrawing,
    robot: &[(Point2<f32>, f32)],
    config: &TrajectoryFigureConfig,
) -> (Point2<f32>, Point2<f32>) {
    let (lo, hi) = config.view.unwrap_or_else(|| {
        let mut pts: Vec<Point2<f32>> = robot.iter().map(|p| p.0).collect();
        if let Some((a, b)) = drawing.extent() {
            pts.extend([a, b]);
        }
        let (a, b) = bounding_box(&pts).unwrap_or((Point2::new(-1.0, -1.0), Point2::new(1.0, 1.0)));
        let m = config.margin_m;
        (Point2::new(a.x - m, a.y - m), Point2::new(b.x + m, b.y + m))
    });
    // Never a degenerate range.
    let w = (hi.x - lo.x).max(1.0);
    let h = (hi.y - lo.y).max(1.0);
    let c = Point2::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y));
    (
        Point2::new(c.x - 0.5 * w, c.y - 0.5 * h),
        Point2::new(c.x + 0.5 * w, c.y + 0.5 * h),
    )
}

/// Widen one axis of the data range so one metre has the same length in x and y.
fn equal_aspect(
    area: &DrawingArea<SVGBackend, Shift>,
    lo: Point2<f32>,
    hi: Point2<f32>,
) -> (Point2<f32>, Point2<f32>) {
    let (w, h) = area.dim_in_pixel();
    let pw = w.saturating_sub(2 * MARGIN + Y_LABEL_AREA).max(1);
    let ph = h.saturating_sub(2 * MARGIN + X_LABEL_AREA).max(1);
    equal_aspect_range(pw, ph, lo, hi)
}

/// The smallest range containing `lo..hi`, centred on it, with equal metres per pixel
/// on a plotting area of `pw x ph` pixels.
fn equal_aspect_range(
    pw: u32,
    ph: u32,
    lo: Point2<f32>,
    hi: Point2<f32>,
) -> (Point2<f32>, Point2<f32>) {
    let (pw, ph) = (pw as f32, ph as f32);
    let (dx, dy) = (hi.x - lo.x, hi.y - lo.y);
    let scale = (dx / pw).max(dy / ph);
    let (nx, ny) = (scale * pw, scale * ph);
    let c = Point2::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y));
    (
        Point2::new(c.x - 0.5 * nx, c.y - 0.5 * ny),
        Point2::new(c.x + 0.5 * nx, c.y + 0.5 * ny),
    )
}

fn circle_polygon(c: Point2<f32>, r: f32) -> Vec<(f32, f32)> {
    (0..32)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 32.0;
            (c.x + r * a.cos(), c.y + r * a.sin())
        })
        .collect()
}

fn object_colour(kind: ObjectKind) -> RGBColor {
    match kind {
        ObjectKind::Furniture => RGBColor(140, 100, 70),
        ObjectKind::Chair => RGBColor(205, 133, 63),
        ObjectKind::SmallObject => RGBColor(128, 90, 170),
        ObjectKind::UnseenObject => RGBColor(214, 39, 40),
    }
}

fn draw_map(chart: &mut Chart, d: &MapDrawing, legend: &mut Legend) -> PlotResult {
    let mat_colour = RGBColor(222, 205, 160);
    if !d.mats.is_empty() {
        chart.draw_series(d.mats.iter().map(|m| {
            Polygon::new(
                m.vertices.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>(),
                mat_colour.mix(0.8).filled(),
            )
        }))?;
        legend.push(("uneven floor (mat)".into(), Glyph::Rect(mat_colour)));
    }
    if !d.route.is_empty() {
        let grey = RGBColor(150, 150, 150);
        chart.draw_series(DashedLineSeries::new(
            d.route.iter().map(|p| (p.x, p.y)),
            8,
            5,
            grey.stroke_width(2),
        ))?;
        legend.push(("route".into(), Glyph::Dashed(grey)));
    }
    if !d.walls.is_empty() {
        chart.draw_series(d.walls.iter().map(|s| {
            PathElement::new(vec![(s.a.x, s.a.y), (s.b.x, s.b.y)], BLACK.stroke_width(3))
        }))?;
        legend.push(("wall".into(), Glyph::Line(BLACK, 3)));
    }
    if !d.glass.is_empty() {
        let glass = RGBColor(90, 180, 230);
        chart.draw_series(d.glass.iter().map(|s| {
            PathElement::new(vec![(s.a.x, s.a.y), (s.b.x, s.b.y)], glass.stroke_width(4))
        }))?;
        legend.push(("glass wall".into(), Glyph::Line(glass, 4)));
    }
    for kind in [
        ObjectKind::Furniture,
        ObjectKind::Chair,
        ObjectKind::SmallObject,
        ObjectKind::UnseenObject,
    ] {
        let objects: Vec<_> = d.objects.iter().filter(|o| o.kind == kind).collect();
        if objects.is_empty() {
            continue;
        }
        let colour = object_colour(kind);
        let label = match kind {
            ObjectKind::Furniture => "furniture",
            ObjectKind::Chair => "chair",
            ObjectKind::SmallObject => "small object",
            ObjectKind::UnseenObject => "unseen small object",
        };
        chart.draw_series(objects.into_iter().map(|o| {
            let pts = match o.shape {
                ObjectShape::Circle(c) => circle_polygon(c.centre, c.radius),
                ObjectShape::Box(b) => b.corners().iter().map(|p| (p.x, p.y)).collect(),
            };
            Polygon::new(pts, colour.filled())
        }))?;
        legend.push((label.into(), Glyph::Rect(colour)));
    }
    for m in &d.markers {
        let p = (m.position.x, m.position.y);
        chart.draw_series(std::iter::once(
            EmptyElement::at(p)
                + Rectangle::new([(-4, -4), (4, 4)], BLACK.filled())
                + Text::new(m.label.clone(), (6, -14), ("sans-serif", 12).into_font()),
        ))?;
    }
    Ok(())
}

fn draw_pedestrian_paths(
    chart: &mut Chart,
    records: &[StepRecord],
    legend: &mut Legend,
) -> PlotResult {
    // One polyline per uninterrupted presence of each pedestrian.
    let mut open: std::collections::BTreeMap<u32, (u64, Vec<(f32, f32)>)> = Default::default();
    let mut paths: Vec<Vec<(f32, f32)>> = Vec::new();
    for r in records {
        for p in &r.pedestrians {
            let entry = open.entry(p.id).or_insert_with(|| (r.step, Vec::new()));
            if entry.0 + 1 < r.step && !entry.1.is_empty() {
                paths.push(std::mem::take(&mut entry.1));
            }
            entry.0 = r.step;
            entry.1.push((p.x, p.y));
        }
    }
    paths.extend(open.into_values().map(|v| v.1));
    paths.retain(|p| p.len() >= 2);
    if paths.is_empty() {
        return Ok(());
    }
    let grey = RGBColor(110, 110, 110);
    chart.draw_series(
        paths
            .into_iter()
            .map(|p| PathElement::new(p, grey.mix(0.7).stroke_width(1))),
    )?;
    legend.push(("pedestrian paths".into(), Glyph::Line(grey, 1)));
    Ok(())
}

fn draw_snapshots(
    chart: &mut Chart,
    header: &TrajectoryHeader,
    records: &[StepRecord],
    config: &TrajectoryFigureConfig,
    tnorm: &dyn Fn(f32) -> f32,
    legend: &mut Legend,
) -> PlotResult {
    if config.snapshots == 0 || records.is_empty() {
        return Ok(());
    }
    let n = config.snapshots.min(records.len());
    let picks: Vec<usize> = (0..n)
        .map(|i| {
            if n == 1 {
                0
            } else {
                i * (records.len() - 1) / (n - 1)
            }
        })
        .collect();
    let mut any_pedestrian = false;
    for &k in &picks {
        let r = &records[k];
        let colour = viridis(tnorm(r.time));
        let p = r.position();
        for ped in &r.pedestrians {
            if (ped.position() - p).norm() <= config.snapshot_pedestrian_range {
                chart.draw_series(std::iter::once(Polygon::new(
                    circle_polygon(ped.position(), header.pedestrian_radius),
                    colour.mix(0.75).filled(),
                )))?;
                any_pedestrian = true;
            }
        }
        let mut outline = circle_polygon(p, header.body_radius);
        outline.push(outline[0]);
        let tip = (
            p.x + header.body_radius * r.pose.theta.cos(),
            p.y + header.body_radius * r.pose.theta.sin(),
        );
        chart.draw_series([
            PathElement::new(outline, colour.stroke_width(2)),
            PathElement::new(vec![(p.x, p.y), tip], colour.stroke_width(2)),
        ])?;
    }
    legend.push(("robot snapshot (heading)".into(), Glyph::Ring(viridis(0.5))));
    if any_pedestrian {
        legend.push(("pedestrian snapshot".into(), Glyph::Dot(viridis(0.5))));
    }
    Ok(())
}

/// `radii`: robot body and pedestrian radius (m).
fn draw_closest_approach(
    chart: &mut Chart,
    records: &[StepRecord],
    radii: (f32, f32),
    legend: &mut Legend,
) -> PlotResult {
    let closest = records
        .iter()
        .flat_map(|r| {
            r.pedestrians
                .iter()
                .map(move |q| (r.position(), q.position()))
        })
        .map(|(a, b)| (a, b, (b - a).norm()))
        .min_by(|x, y| x.2.total_cmp(&y.2));
    if let Some((a, b, d)) = closest {
        chart.draw_series(DashedLineSeries::new(
            [(a.x, a.y), (b.x, b.y)],
            3,
            3,
            BLACK.stroke_width(2),
        ))?;
        let (mut robot, mut ped) = (circle_polygon(a, radii.0), circle_polygon(b, radii.1));
        robot.push(robot[0]);
        ped.push(ped[0]);
        chart.draw_series([
            PathElement::new(robot, BLACK.stroke_width(1)),
            PathElement::new(ped, BLACK.stroke_width(1)),
        ])?;
        legend.push((format!("closest approach ({d:.2} m)"), Glyph::Dashed(BLACK)));
    }
    Ok(())
}

fn draw_events(chart: &mut Chart, records: &[StepRecord], legend: &mut Legend) -> PlotResult {
    let mut static_hits = Vec::new();
    let mut ped_hits = Vec::new();
    let mut triggers = Vec::new();
    for (k, r) in records.iter().enumerate() {
        let prev = k.checked_sub(1).map(|i| records[i].contacts);
        let p = (r.pose.x, r.pose.y);
        if r.contacts.static_obstacle && !prev.is_some_and(|c| c.static_obstacle) {
            static_hits.push(p);
        }
        if r.contacts.pedestrian && !prev.is_some_and(|c| c.pedestrian) {
            ped_hits.push(p);
        }
        if r.intervention.is_some() {
            triggers.push(p);
        }
    }
    let red = RGBColor(220, 20, 20);
    let magenta = RGBColor(200, 0, 200);
    let orange = RGBColor(255, 140, 0);
    if !static_hits.is_empty() {
        chart.draw_series(
            static_hits
                .into_iter()
                .map(|p| Cross::new(p, 7, red.stroke_width(3))),
        )?;
        legend.push(("contact: static".into(), Glyph::Cross(red)));
    }
    if !ped_hits.is_empty() {
        chart.draw_series(
            ped_hits
                .into_iter()
                .map(|p| Cross::new(p, 7, magenta.stroke_width(3))),
        )?;
        legend.push(("contact: pedestrian".into(), Glyph::Cross(magenta)));
    }
    if !triggers.is_empty() {
        chart.draw_series(
            triggers
                .into_iter()
                .map(|p| TriangleMarker::new(p, 8, orange.filled())),
        )?;
        legend.push(("intervention".into(), Glyph::Triangle(orange)));
    }
    Ok(())
}

/// Height (px) the side strip needs for `entries` legend rows and the colour bar.
fn side_height(entries: usize, top: u32) -> u32 {
    top + MARGIN + 10 + entries as u32 * LEGEND_ROW as u32 + 90
}

/// Legend rows, then a horizontal time colour bar, in the strip right of the plot.
fn draw_side(
    side: &DrawingArea<SVGBackend, Shift>,
    legend: &Legend,
    t0: f32,
    t1: f32,
    top: u32,
) -> PlotResult {
    let font = ("sans-serif", 13).into_font();
    let x = 10;
    let mut y = (top + MARGIN + 10) as i32;
    for (label, glyph) in legend {
        let c = y + LEGEND_ROW / 2 - 2;
        match *glyph {
            Glyph::Line(colour, w) => side.draw(&PathElement::new(
                vec![(x, c), (x + 22, c)],
                colour.stroke_width(w),
            ))?,
            Glyph::Dashed(colour) => {
                for i in 0..3 {
                    side.draw(&PathElement::new(
                        vec![(x + 8 * i, c), (x + 8 * i + 5, c)],
                        colour.stroke_width(2),
                    ))?;
                }
            }
            Glyph::Rect(colour) => side.draw(&Rectangle::new(
                [(x + 4, c - 6), (x + 18, c + 6)],
                colour.filled(),
            ))?,
            Glyph::Dot(colour) => side.draw(&Circle::new((x + 11, c), 6, colour.filled()))?,
            Glyph::Ring(colour) => {
                side.draw(&Circle::new((x + 11, c), 6, colour.stroke_width(2)))?
            }
            Glyph::Cross(colour) => {
                side.draw(&Cross::new((x + 11, c), 5, colour.stroke_width(3)))?
            }
            Glyph::Triangle(colour) => {
                side.draw(&TriangleMarker::new((x + 11, c), 7, colour.filled()))?
            }
        }
        side.draw(&Text::new(label.clone(), (x + 30, c - 7), font.clone()))?;
        y += LEGEND_ROW;
    }
    // Colour bar.
    let (w, _) = side.dim_in_pixel();
    let (x0, x1) = (x + 4, w as i32 - 24);
    let y0 = y + 34;
    let y1 = y0 + 14;
    side.draw(&Text::new("time [s]", (x0, y0 - 22), font.clone()))?;
    const STEPS: i32 = 64;
    for i in 0..STEPS {
        let xa = x0 + (x1 - x0) * i / STEPS;
        let xb = x0 + (x1 - x0) * (i + 1) / STEPS;
        let colour = viridis((i as f32 + 0.5) / STEPS as f32);
        side.draw(&Rectangle::new([(xa, y0), (xb + 1, y1)], colour.filled()))?;
    }
    side.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))?;
    for i in 0..=4 {
        let f = i as f32 / 4.0;
        let xt = x0 + ((x1 - x0) as f32 * f) as i32;
        let t = t0 + (t1 - t0) * f;
        side.draw(&PathElement::new(
            vec![(xt, y1), (xt, y1 + 4)],
            BLACK.stroke_width(1),
        ))?;
        side.draw(&Text::new(
            format!("{t:.0}"),
            (xt - 6, y1 + 6),
            font.clone(),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::test_dir::scratch_dir;
    use crate::geometry::Polygon as MatPolygon;
    use crate::laps::tests::rec;
    use crate::trajectory_log::{
        InterventionTrigger, LogKind, ObstacleSet, PedestrianRecord, PoseRecord,
    };
    use crate::{ObjectKind, PrimitiveMap};
    use nalgebra::Vector2;

    /// A corridor scene with every kind of primitive and a pedestrian passing the robot.
    pub(crate) fn scene() -> (MapDrawing, TrajectoryHeader, Vec<StepRecord>) {
        let map = PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(12.0, 4.0))
            .with_boundary_walls()
            .with_glass(Point2::new(4.0, 4.0), Point2::new(8.0, 4.0))
            .with_circle(Point2::new(6.0, 3.0), 0.15, ObjectKind::UnseenObject)
            .with_circle(Point2::new(9.0, 1.0), 0.3, ObjectKind::Chair)
            .with_box(
                Point2::new(2.0, 3.3),
                Vector2::new(0.6, 0.3),
                0.0,
                ObjectKind::Furniture,
            )
            .with_mat(MatPolygon::rectangle(
                Point2::new(3.0, 0.5),
                Point2::new(4.0, 2.0),
            ));
        let drawing = MapDrawing::from(&map)
            .with_route(vec![Point2::new(1.0, 2.0), Point2::new(11.0, 2.0)])
            .with_markers(vec![super::super::Marker {
                position: Point2::new(6.0, 0.2),
                label: "AR0".into(),
            }]);
        let header = TrajectoryHeader::new(
            LogKind::Robot,
            "corridor",
            "",
            ObstacleSet::Unseen,
            0,
            "test",
        )
        .with_start_pose(PoseRecord::new(1.0, 2.0, 0.0));
        let records = (0..60u64)
            .map(|k| {
                let mut r = rec(k, 0, false);
                r.time = (k + 1) as f32 / 3.0;
                let x = 1.0 + 0.166 * (k + 1) as f32;
                r.pose = PoseRecord::new(x, 2.0 + 0.4 * (x * 0.8).sin(), 0.3 * (x * 0.8).cos());
                r.pedestrians = vec![PedestrianRecord {
                    id: 3,
                    x: 11.0 - 0.33 * k as f32,
                    y: 2.6,
                    vx: -1.0,
                    vy: 0.0,
                }];
                r.contacts.pedestrian = (28..30).contains(&k);
                r.contacts.static_obstacle = k == 40;
                r.intervention = (k == 40).then_some(InterventionTrigger::Collision);
                r
            })
            .collect();
        (drawing, header, records)
    }

    #[test]
    fn renders_an_svg_with_legend_and_equal_aspect() {
        let (drawing, header, records) = scene();
        let cfg = TrajectoryFigureConfig {
            title: Some("corridor, seed 0".into()),
            ..TrajectoryFigureConfig::default()
        };
        let dir = scratch_dir("fig-traj");
        let path = dir.join("run.svg");
        render_trajectory_svg(&path, &drawing, &header, &records, &cfg).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
        assert!(svg.trim_end().ends_with("</svg>"));
        for label in [
            "x [m]",
            "y [m]",
            "glass wall",
            "unseen small object",
            "contact: static",
            "intervention",
            "closest approach",
        ] {
            assert!(svg.contains(label), "missing {label}");
        }
        // Width 1000; the view is 12 m + 1 m margin wide and 4 m + 1 m high; the image
        // is at least as high as that aspect needs (taller when the legend needs it).
        let height: u32 = svg
            .split("height=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let plot_w = 1000 - SIDE_WIDTH - 2 * MARGIN - Y_LABEL_AREA;
        let for_plot =
            (plot_w as f32 * 5.0 / 13.0).round() as u32 + 2 * MARGIN + X_LABEL_AREA + TITLE_HEIGHT;
        assert!(height >= for_plot, "{height} < {for_plot}");
        // 16 legend rows: every entry except the small-object kind, which the scene lacks.
        assert_eq!(height, side_height(16, TITLE_HEIGHT).max(for_plot));
    }

    #[test]
    fn equal_aspect_pads_the_short_axis() {
        // 100 x 50 px for 10 m x 10 m: 0.2 m/px, so x is widened to 20 m around its centre.
        let (lo, hi) = equal_aspect_range(100, 50, Point2::new(0.0, 0.0), Point2::new(10.0, 10.0));
        assert_eq!((lo, hi), (Point2::new(-5.0, 0.0), Point2::new(15.0, 10.0)));
        assert_eq!((hi.x - lo.x) / 100.0, (hi.y - lo.y) / 50.0);
    }

    #[test]
    fn empty_run_still_renders_and_tiny_width_is_refused() {
        let (drawing, header, _) = scene();
        let svg =
            trajectory_svg(&drawing, &header, &[], &TrajectoryFigureConfig::default()).unwrap();
        assert!(svg.starts_with("<svg"));
        let cfg = TrajectoryFigureConfig {
            width_px: 100,
            ..TrajectoryFigureConfig::default()
        };
        assert!(matches!(
            trajectory_svg(&drawing, &header, &[], &cfg),
            Err(FigureError::InvalidInput { .. })
        ));
    }
}
