//! Interventions per lap during online training: one line per method (mean
//! over seeds) with a mean ± std band, as the paper's intervention figures.
//!
//! The std is the sample standard deviation over the seeds that reached the
//! lap (0 with a single seed); the band is clipped at 0.

use std::path::Path;

use plotters::prelude::*;

use super::error::FigureError;
use crate::atomic_write;
use crate::summary::MetricStat;

const FIGURE: &str = "interventions figure";

/// Colours of the lines, in order (Tableau 10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Interventions of one method: `per_seed[s][i]` is the count in lap `i + 1` of seed `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct InterventionCurve {
    /// Method name for the legend.
    pub label: String,
    /// Counts per seed and lap.
    pub per_seed: Vec<Vec<f32>>,
}

impl InterventionCurve {
    /// `(lap (1-based), mean, std)` for every lap reached by at least one seed.
    pub fn stats(&self) -> Vec<(u32, f64, f64)> {
        let laps = self.per_seed.iter().map(Vec::len).max().unwrap_or(0);
        (0..laps)
            .map(|i| {
                let v: Vec<f64> = self
                    .per_seed
                    .iter()
                    .filter_map(|s| s.get(i))
                    .map(|&x| f64::from(x))
                    .collect();
                let s = MetricStat::of("Int", &v);
                (i as u32 + 1, s.mean.unwrap_or(0.0), s.std.unwrap_or(0.0))
            })
            .collect()
    }
}

/// Options of the interventions figure.
#[derive(Debug, Clone, PartialEq)]
pub struct InterventionFigureConfig {
    /// Image width (default: `800` px).
    pub width_px: u32,
    /// Image height (default: `500` px).
    pub height_px: u32,
    /// Title (default: `"Interventions during online training"`).
    pub title: Option<String>,
}

impl Default for InterventionFigureConfig {
    fn default() -> Self {
        Self {
            width_px: 800,
            height_px: 500,
            title: Some("Interventions during online training".to_owned()),
        }
    }
}

/// Render the curves and write the SVG to `path`.
pub fn render_interventions_svg(
    path: impl AsRef<Path>,
    curves: &[InterventionCurve],
    config: &InterventionFigureConfig,
) -> Result<(), FigureError> {
    let svg = interventions_svg(curves, config)?;
    atomic_write(path, svg.as_bytes())?;
    Ok(())
}

/// Render the curves to an SVG string.
pub fn interventions_svg(
    curves: &[InterventionCurve],
    config: &InterventionFigureConfig,
) -> Result<String, FigureError> {
    if config.width_px < 200 || config.height_px < 150 {
        return Err(FigureError::InvalidInput {
            figure: FIGURE,
            reason: format!(
                "image {}x{} px is too small (at least 200x150)",
                config.width_px, config.height_px
            ),
        });
    }
    if let Some(bad) = curves.iter().find(|c| {
        c.per_seed
            .iter()
            .flatten()
            .any(|x| !x.is_finite() || *x < 0.0)
    }) {
        return Err(FigureError::InvalidInput {
            figure: FIGURE,
            reason: format!("curve `{}` has a negative or non-finite count", bad.label),
        });
    }
    let stats: Vec<_> = curves.iter().map(InterventionCurve::stats).collect();
    let max_lap = stats
        .iter()
        .filter_map(|s| s.last().map(|x| x.0))
        .max()
        .unwrap_or(1)
        .max(1);
    let y_max = stats
        .iter()
        .flatten()
        .map(|&(_, m, s)| m + s)
        .fold(0.0f64, f64::max)
        .max(1.0)
        * 1.1;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (config.width_px, config.height_px))
            .into_drawing_area();
        let err = FigureError::render(FIGURE);
        root.fill(&WHITE).map_err(&err)?;
        let mut builder = ChartBuilder::on(&root);
        builder
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55);
        if let Some(t) = &config.title {
            builder.caption(t, ("sans-serif", 20));
        }
        let x_hi = f64::from(max_lap) + 0.5;
        let mut chart = builder
            .build_cartesian_2d(0.5f64..x_hi, 0.0f64..y_max)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("lap")
            .y_desc("interventions per lap [#]")
            .x_labels((max_lap as usize).min(20))
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()
            .map_err(&err)?;
        for (i, (curve, s)) in curves.iter().zip(&stats).enumerate() {
            if s.is_empty() {
                continue;
            }
            let colour = PALETTE[i % PALETTE.len()];
            let upper = s.iter().map(|&(l, m, sd)| (f64::from(l), m + sd));
            let lower = s
                .iter()
                .rev()
                .map(|&(l, m, sd)| (f64::from(l), (m - sd).max(0.0)));
            let band: Vec<(f64, f64)> = upper.chain(lower).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band,
                    colour.mix(0.2).filled(),
                )))
                .map_err(&err)?;
            chart
                .draw_series(
                    LineSeries::new(
                        s.iter().map(|&(l, m, _)| (f64::from(l), m)),
                        colour.stroke_width(2),
                    )
                    .point_size(3),
                )
                .map_err(&err)?
                .label(curve.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        if !curves.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(120, 120, 120))
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(&err)?;
        }
        root.present().map_err(&err)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::test_dir::scratch_dir;
    use approx::assert_relative_eq;

    fn curves() -> Vec<InterventionCurve> {
        vec![
            InterventionCurve {
                label: "Ours".into(),
                per_seed: vec![vec![3.0, 2.0, 1.0, 0.0], vec![5.0, 2.0, 0.0]],
            },
            InterventionCurve {
                label: "Residual RL".into(),
                per_seed: vec![vec![4.0, 6.0, 5.0, 4.0], vec![6.0, 8.0, 3.0, 2.0]],
            },
        ]
    }

    #[test]
    fn stats_by_hand() {
        let s = curves()[0].stats();
        assert_eq!(s.len(), 4);
        // Lap 1: (3, 5): mean 4, sample std sqrt(2).
        assert_eq!(s[0].0, 1);
        assert_relative_eq!(s[0].1, 4.0);
        assert_relative_eq!(s[0].2, 2f64.sqrt());
        // Lap 4 reached by one seed only: mean 0, std 0.
        assert_eq!((s[3].1, s[3].2), (0.0, 0.0));
    }

    #[test]
    fn renders_lines_bands_and_legend() {
        let dir = scratch_dir("fig-int");
        let path = dir.join("interventions.svg");
        render_interventions_svg(&path, &curves(), &InterventionFigureConfig::default()).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg"));
        for label in ["Ours", "Residual RL", "lap", "interventions per lap [#]"] {
            assert!(svg.contains(label), "missing {label}");
        }
        let bad = [InterventionCurve {
            label: "x".into(),
            per_seed: vec![vec![-1.0]],
        }];
        assert!(interventions_svg(&bad, &InterventionFigureConfig::default()).is_err());
        assert!(
            interventions_svg(&[], &InterventionFigureConfig::default())
                .unwrap()
                .starts_with("<svg")
        );
    }
}
