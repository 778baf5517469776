//! `selfi report GRID_DIR`: the paper's tables, curves, contacts and a
//! verdict per claim, from a grid directory's runs alone (see
//! `selfi_eval::grid::grid_report`).

use std::path::PathBuf;

use anyhow::Result;
use selfi_eval::grid::GridResults;

use crate::cli::ReportArgs;
use crate::progress::StepProgress;

pub fn run(args: ReportArgs) -> Result<()> {
    let mut bar: Option<StepProgress> = None;
    let results = GridResults::read(&args.grid_dir, &mut |done, total| {
        let bar = bar.get_or_insert_with(|| {
            StepProgress::new(
                total as u64,
                "runs",
                "{spinner} [{elapsed_precise}] {bar:30} {msg}",
            )
        });
        bar.update(done as u64, || format!("reading run {done}/{total}"));
    })?;
    if let Some(bar) = &bar {
        bar.finish();
    }
    let out = args.out.unwrap_or_else(|| args.grid_dir.join("report"));
    let written: Vec<PathBuf> = results.write_report(&out)?;
    for v in results.claims() {
        println!(
            "{}: {} ({}: {} vs {})",
            v.claim.text,
            v.outcome.as_str(),
            v.block,
            v.better,
            v.worse
        );
    }
    if !results.missing.is_empty() {
        eprintln!(
            "{} cells have no finished run yet and are left out (listed in report.md)",
            results.missing.len()
        );
    }
    for path in written {
        println!("wrote {}", path.display());
    }
    Ok(())
}
