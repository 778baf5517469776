//! Markdown tables shaped like the paper's Table I and Table II.
//!
//! One row per (environment, method), one column per metric with its unit
//! and an arrow saying which direction is better (`↓` lower, `↑` higher).
//! Cells show `mean ± std` (std omitted when there is a single value, `–`
//! when there is no value); the best mean of each column is bold, per
//! environment, as in the paper. The output is a GitHub-flavoured Markdown
//! table, padded so it also reads well in a terminal.

use crate::Summary;

/// Which direction of a metric is better.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    /// Lower is better (`↓`).
    Lower,
    /// Higher is better (`↑`).
    Higher,
}

/// One metric column of a table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableColumn {
    /// Metric name in the [`Summary`] (e.g. `"IDV"`).
    pub metric: &'static str,
    /// Column title with its unit (e.g. `"IDV [s]"`).
    pub title: &'static str,
    /// Better direction.
    pub better: Better,
    /// Decimals printed.
    pub decimals: usize,
}

const fn col(metric: &'static str, title: &'static str, better: Better) -> TableColumn {
    TableColumn {
        metric,
        title,
        better,
        decimals: 3,
    }
}

/// Table I of the paper: IDV, NCO, UFS, CP, CO, Int, SPL, STL.
pub const TABLE_I: [TableColumn; 8] = [
    col("IDV", "IDV [s]", Better::Lower),
    col("NCO", "NCO [s]", Better::Lower),
    col("UFS", "UFS [s]", Better::Lower),
    col("CP", "CP [#]", Better::Lower),
    col("CO", "CO [#]", Better::Lower),
    col("Int", "Int [#]", Better::Lower),
    col("SPL", "SPL", Better::Higher),
    col("STL", "STL", Better::Higher),
];

/// Table II of the paper: IDV, CP, Int, SPL, STL.
pub const TABLE_II: [TableColumn; 5] = [
    col("IDV", "IDV [s]", Better::Lower),
    col("CP", "CP [#]", Better::Lower),
    col("Int", "Int [#]", Better::Lower),
    col("SPL", "SPL", Better::Higher),
    col("STL", "STL", Better::Higher),
];

/// The extras: the pedestrian-centred metrics of S10.2, and the share of the
/// route progress that the controller drove itself.
pub const EXTRAS: [TableColumn; 6] = [
    col("min_ped_dist", "min d_h [m]", Better::Higher),
    col("jerk_linear", "jerk v [m/s³]", Better::Lower),
    col("jerk_angular", "jerk ω [rad/s³]", Better::Lower),
    col("ped_extra_time", "ped. extra time [s]", Better::Lower),
    col("ped_delayed_share", "ped. delayed > 1 s", Better::Lower),
    col("driven_share", "driven share", Better::Higher),
];

/// One row: a method in an environment, with its aggregated metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// Environment (e.g. `"env1"`); the column is shown when any row has one.
    pub environment: Option<String>,
    /// Method name as printed (e.g. `"Ours"`, `"Sampling-based motion planning*"`).
    pub method: String,
    /// Statistics of the method's laps (or over seeds).
    pub summary: Summary,
}

/// Render `rows` as a Markdown table with the given metric columns.
pub fn render_markdown_table(rows: &[TableRow], columns: &[TableColumn]) -> String {
    let with_env = rows.iter().any(|r| r.environment.is_some());
    let mut header: Vec<String> = Vec::new();
    if with_env {
        header.push("Env".to_owned());
    }
    header.push("Method".to_owned());
    for c in columns {
        let arrow = match c.better {
            Better::Lower => "↓",
            Better::Higher => "↑",
        };
        header.push(format!("{} {arrow}", c.title));
    }
    let best = best_means(rows, columns);
    let mut body: Vec<Vec<String>> = Vec::with_capacity(rows.len());
    for (ri, row) in rows.iter().enumerate() {
        let mut cells = Vec::with_capacity(header.len());
        if with_env {
            cells.push(row.environment.clone().unwrap_or_default());
        }
        cells.push(row.method.clone());
        for (ci, c) in columns.iter().enumerate() {
            let stat = row.summary.get(c.metric);
            let cell = match stat.and_then(|s| s.mean.map(|m| (m, s.std))) {
                None => "–".to_owned(),
                Some((mean, std)) => {
                    let m = format!("{mean:.*}", c.decimals);
                    let m = if best[ri][ci] { format!("**{m}**") } else { m };
                    match std {
                        Some(s) => format!("{m} ± {s:.*}", c.decimals),
                        None => m,
                    }
                }
            };
            cells.push(cell);
        }
        body.push(cells);
    }
    layout(&header, &body, with_env)
}

/// `best[row][col]`: the row's mean is the best of its environment in that column.
fn best_means(rows: &[TableRow], columns: &[TableColumn]) -> Vec<Vec<bool>> {
    let mut best = vec![vec![false; columns.len()]; rows.len()];
    for (ci, c) in columns.iter().enumerate() {
        let scale = 10f64.powi(c.decimals as i32);
        let rounded = |r: &TableRow| r.summary.mean(c.metric).map(|m| (m * scale).round());
        for (ri, row) in rows.iter().enumerate() {
            let Some(mine) = rounded(row) else { continue };
            let peers = rows.iter().filter(|o| o.environment == row.environment);
            let n_peers = peers.clone().filter(|o| rounded(o).is_some()).count();
            let beaten = peers.filter_map(rounded).any(|other| match c.better {
                Better::Lower => other < mine,
                Better::Higher => other > mine,
            });
            best[ri][ci] = n_peers > 1 && !beaten;
        }
    }
    best
}

fn layout(header: &[String], body: &[Vec<String>], with_env: bool) -> String {
    let width = |s: &str| s.chars().count();
    let mut widths: Vec<usize> = header.iter().map(|h| width(h)).collect();
    for row in body {
        for (i, c) in row.iter().enumerate() {
            widths[i] = widths[i].max(width(c));
        }
    }
    let text_cols = if with_env { 2 } else { 1 };
    let line = |cells: &[String]| {
        let mut s = String::from("|");
        for (i, c) in cells.iter().enumerate() {
            let pad = widths[i] - width(c);
            if i < text_cols {
                s.push_str(&format!(" {c}{} |", " ".repeat(pad)));
            } else {
                s.push_str(&format!(" {}{c} |", " ".repeat(pad)));
            }
        }
        s.push('\n');
        s
    };
    let mut out = line(header);
    out.push('|');
    for (i, w) in widths.iter().enumerate() {
        if i < text_cols {
            out.push_str(&format!(":{}|", "-".repeat(w + 1)));
        } else {
            out.push_str(&format!("{}:|", "-".repeat(w + 1)));
        }
    }
    out.push('\n');
    for row in body {
        out.push_str(&line(row));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tests::lap;

    fn row(env: Option<&str>, method: &str, idvs: &[f32]) -> TableRow {
        let laps: Vec<_> = idvs
            .iter()
            .enumerate()
            .map(|(i, &v)| lap(i as u32, v, true))
            .collect();
        TableRow {
            environment: env.map(str::to_owned),
            method: method.to_owned(),
            summary: Summary::of(&laps),
        }
    }

    #[test]
    fn table_ii_shape_with_bold_best_and_std() {
        let rows = [
            row(None, "Residual RL", &[20.0, 22.0]),
            row(None, "Ours", &[7.0, 9.0]),
        ];
        let t = render_markdown_table(&rows, &TABLE_II);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[0].starts_with("| Method "), "{t}");
        assert!(
            lines[0].contains("IDV [s] ↓") && lines[0].contains("SPL ↑"),
            "{t}"
        );
        assert!(
            lines[1].starts_with("|:-") && lines[1].ends_with(":|"),
            "{t}"
        );
        // Ours has the lower IDV: bold, with the sample std of (7, 9) = sqrt(2).
        assert!(lines[3].contains("**8.000** ± 1.414"), "{t}");
        assert!(
            lines[2].contains("21.000 ± 1.414") && !lines[2].contains("**21"),
            "{t}"
        );
        // Tied columns (same SPL everywhere) are bold in every row.
        assert!(
            lines[2].contains("**0.750**") && lines[3].contains("**0.750**"),
            "{t}"
        );
        // Every line has the same display width.
        let w: Vec<usize> = lines.iter().map(|l| l.chars().count()).collect();
        assert!(w.iter().all(|x| *x == w[0]), "{t}");
    }

    #[test]
    fn table_i_groups_best_per_environment() {
        let rows = [
            row(Some("env1"), "SACSoN", &[18.0]),
            row(Some("env1"), "Ours", &[8.0]),
            row(Some("env2"), "SACSoN", &[5.0]),
            row(Some("env2"), "Ours", &[6.0]),
        ];
        let t = render_markdown_table(&rows, &TABLE_I);
        let lines: Vec<&str> = t.lines().collect();
        assert!(
            lines[0].starts_with("| Env ") && lines[0].contains("NCO [s] ↓"),
            "{t}"
        );
        assert!(
            lines[3].contains("**8.000**") && lines[4].contains("**5.000**"),
            "{t}"
        );
        assert!(
            !lines[2].contains("**18") && !lines[5].contains("**6.000**"),
            "{t}"
        );
        // Single-lap rows: no std.
        assert!(!lines[2].contains('±'), "{t}");
    }

    #[test]
    fn missing_metric_is_a_dash() {
        let t = render_markdown_table(&[row(None, "Ours", &[1.0])], &EXTRAS);
        // jerk_angular and the disturbance columns are None in the fixture.
        assert_eq!(t.lines().nth(2).unwrap().matches('–').count(), 3, "{t}");
    }
}
