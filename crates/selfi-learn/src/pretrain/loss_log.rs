//! Loss curves of a pre-training run: `loss.csv` (one row per logging
//! interval: `step,samples,<loss columns>`, means over the interval) and
//! `loss.svg` (each column against the step), both rewritten atomically.
//!
//! On `--resume` the rows past the checkpoint's step are dropped, so the
//! curve of a resumed run equals the uninterrupted one.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::checkpoint::write_atomic;
use crate::pretrain::pretrain_error::PretrainError;

/// The CSV file name.
pub const LOSS_CSV: &str = "loss.csv";
/// The SVG file name.
pub const LOSS_SVG: &str = "loss.svg";

/// One logged row.
#[derive(Debug, Clone, PartialEq)]
pub struct LossRow {
    /// Optimiser steps taken when the row was written.
    pub step: u64,
    /// Samples seen.
    pub samples: u64,
    /// Mean of each loss column over the interval.
    pub values: Vec<f32>,
}

/// The loss log of one run directory.
#[derive(Debug, Clone)]
pub struct LossLog {
    dir: PathBuf,
    columns: Vec<String>,
    rows: Vec<LossRow>,
    pending: Vec<Vec<f32>>,
}

impl LossLog {
    /// A new log with these loss columns; with `resume_step`, keeps the rows
    /// of an existing `loss.csv` up to that step (a missing or foreign file
    /// starts empty).
    pub fn open(dir: &Path, columns: &[&str], resume_step: Option<u64>) -> Self {
        let columns: Vec<String> = columns.iter().map(|c| (*c).to_string()).collect();
        let mut rows = Vec::new();
        if let Some(limit) = resume_step
            && let Ok(text) = std::fs::read_to_string(dir.join(LOSS_CSV))
        {
            let mut lines = text.lines();
            let header = lines.next().unwrap_or_default();
            let expected = std::iter::once("step".to_string())
                .chain(std::iter::once("samples".to_string()))
                .chain(columns.iter().cloned())
                .collect::<Vec<_>>()
                .join(",");
            if header == expected {
                rows = lines
                    .filter_map(|l| parse_row(l, columns.len()))
                    .filter(|r| r.step <= limit)
                    .collect();
            }
        }
        Self {
            dir: dir.to_path_buf(),
            columns,
            rows,
            pending: Vec::new(),
        }
    }

    /// Records the losses of one step (averaged at the next [`LossLog::flush`]).
    pub fn record(&mut self, values: Vec<f32>) {
        self.pending.push(values);
    }

    /// Closes the interval: appends the mean of the pending steps as a row.
    pub fn flush(&mut self, step: u64, samples: u64) {
        if self.pending.is_empty() {
            return;
        }
        // Mean of the finite values of each column (NaN marks "not computed
        // this step", e.g. TD3's delayed actor loss).
        let values = (0..self.columns.len())
            .map(|j| {
                let finite: Vec<f64> = self
                    .pending
                    .iter()
                    .filter_map(|v| v.get(j).copied().filter(|x| x.is_finite()).map(f64::from))
                    .collect();
                if finite.is_empty() {
                    f32::NAN
                } else {
                    (finite.iter().sum::<f64>() / finite.len() as f64) as f32
                }
            })
            .collect();
        self.pending.clear();
        self.rows.push(LossRow {
            step,
            samples,
            values,
        });
    }

    /// The rows so far.
    pub fn rows(&self) -> &[LossRow] {
        &self.rows
    }

    /// The column names.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Writes `loss.csv` and `loss.svg` atomically.
    ///
    /// # Errors
    ///
    /// [`PretrainError::Learn`] (I/O) or [`PretrainError::Figure`].
    pub fn write(&self) -> Result<(), PretrainError> {
        let mut csv = format!("step,samples,{}\n", self.columns.join(","));
        for r in &self.rows {
            csv.push_str(&format!("{},{}", r.step, r.samples));
            for v in &r.values {
                csv.push_str(&format!(",{v}"));
            }
            csv.push('\n');
        }
        write_atomic(&self.dir.join(LOSS_CSV), csv.as_bytes())?;
        let path = self.dir.join(LOSS_SVG);
        let svg = self.svg().map_err(|reason| PretrainError::Figure {
            path: path.clone(),
            reason,
        })?;
        write_atomic(&path, svg.as_bytes())?;
        Ok(())
    }

    /// The figure: one line per column, against the step.
    fn svg(&self) -> Result<String, String> {
        let finite = |v: &f32| v.is_finite();
        let all: Vec<f32> = self
            .rows
            .iter()
            .flat_map(|r| r.values.iter().copied())
            .filter(finite)
            .collect();
        let (lo, hi) = all
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (f64::from(lo), f64::from(hi))
        } else if lo.is_finite() {
            (f64::from(lo) - 1.0, f64::from(lo) + 1.0)
        } else {
            (0.0, 1.0)
        };
        let pad = 0.05 * (hi - lo);
        let x_max = self.rows.last().map_or(1, |r| r.step.max(1)) as f64;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (800, 480)).into_drawing_area();
            let e = |x: &dyn std::fmt::Debug| format!("{x:?}");
            root.fill(&WHITE).map_err(|x| e(&x))?;
            let mut chart = ChartBuilder::on(&root)
                .caption("pre-training losses", ("sans-serif", 20))
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0f64..x_max, (lo - pad)..(hi + pad))
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .x_desc("optimiser step")
                .y_desc("value")
                .light_line_style(RGBColor(238, 238, 238))
                .draw()
                .map_err(|x| e(&x))?;
            for (j, name) in self.columns.iter().enumerate() {
                let color = Palette99::pick(j).to_rgba();
                let points: Vec<(f64, f64)> = self
                    .rows
                    .iter()
                    .filter_map(|r| {
                        r.values
                            .get(j)
                            .filter(|v| v.is_finite())
                            .map(|v| (r.step as f64, f64::from(*v)))
                    })
                    .collect();
                chart
                    .draw_series(LineSeries::new(points, color.stroke_width(2)))
                    .map_err(|x| e(&x))?
                    .label(name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|x| e(&x))?;
            root.present().map_err(|x| e(&x))?;
        }
        Ok(svg)
    }
}

fn parse_row(line: &str, columns: usize) -> Option<LossRow> {
    let mut parts = line.split(',');
    let step = parts.next()?.parse().ok()?;
    let samples = parts.next()?.parse().ok()?;
    let values: Vec<f32> = parts.map(|p| p.parse().unwrap_or(f32::NAN)).collect();
    (values.len() == columns).then_some(LossRow {
        step,
        samples,
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_average_and_resume_drops_later_rows() {
        let dir = std::env::temp_dir().join(format!("selfi-loss-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut log = LossLog::open(&dir, &["loss", "pose"], None);
        log.record(vec![1.0, 2.0]);
        log.record(vec![3.0, 4.0]);
        log.flush(2, 16);
        log.record(vec![5.0, 6.0]);
        log.flush(3, 24);
        log.write().unwrap();
        assert_eq!(log.rows()[0].values, vec![2.0, 3.0]);
        let svg = std::fs::read_to_string(dir.join(LOSS_SVG)).unwrap();
        assert!(svg.contains("<svg"));
        let resumed = LossLog::open(&dir, &["loss", "pose"], Some(2));
        assert_eq!(resumed.rows().len(), 1);
        assert_eq!(resumed.rows()[0].step, 2);
        let foreign = LossLog::open(&dir, &["other"], Some(5));
        assert!(foreign.rows().is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
