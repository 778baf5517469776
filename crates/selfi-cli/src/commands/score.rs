//! `selfi score`: recompute the metrics of a run from its logs alone.

use anyhow::{Context, Result};
use selfi_eval::paper_table::{EXTRAS, TABLE_I, TableRow, render_markdown_table};
use selfi_eval::{MetricsConfig, ShortestPathConfig, score_run};

use crate::cli::ScoreArgs;

/// `selfi score`.
pub fn run(args: ScoreArgs) -> Result<()> {
    let dir = if args.run.is_file() {
        args.run
            .parent()
            .map(|p| p.to_path_buf())
            .unwrap_or_default()
    } else {
        args.run.clone()
    };
    let scored = score_run(
        &dir,
        &MetricsConfig::default(),
        &ShortestPathConfig::default(),
    )
    .with_context(|| format!("cannot score {}", dir.display()))?;
    println!(
        "{} — {} — seed {} — {} obstacles — {} laps ({} completed)",
        scored.header.scenario,
        scored.header.controller,
        scored.header.seed,
        scored.header.obstacle_set,
        scored.summary.laps,
        scored.summary.completed_laps
    );
    println!("\n{}", selfi_eval::laps_csv(&scored.laps));
    let row = TableRow {
        environment: Some(scored.header.scenario.clone()),
        method: scored.header.controller.clone(),
        summary: scored.summary.summary.clone(),
    };
    println!(
        "{}",
        render_markdown_table(std::slice::from_ref(&row), &TABLE_I)
    );
    println!(
        "{}",
        render_markdown_table(std::slice::from_ref(&row), &EXTRAS)
    );
    Ok(())
}
