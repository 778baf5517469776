//! `selfi probe`: the linear probe of SPEC S4.1 — how well the frozen
//! encoder's features of a policy checkpoint predict the distance to the
//! nearest obstacle and to the nearest pedestrian, next to a randomly
//! initialised encoder of the same architecture
//! ([`selfi_learn::probe::run_probe`]). Prints a table; `--out` writes the
//! report as JSON, atomically.

use std::fmt::Write as _;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use selfi_learn::cpu_device;
use selfi_learn::pretrain::LoadedDataset;
use selfi_learn::probe::{FrozenEncoder, ProbeConfig, ProbeReport, ProbeScore, run_probe};

use crate::cli::ProbeArgs;

/// Runs `selfi probe`.
pub fn run(args: ProbeArgs) -> Result<()> {
    let config = ProbeConfig {
        max_rows: args.rows,
        ..ProbeConfig::default()
    };
    config.validate().context("probe config")?;
    let device = cpu_device();
    // The checkpoint first: it is quick to read, the dataset is not.
    let encoder = FrozenEncoder::load(&args.checkpoint, &device)
        .with_context(|| format!("probe checkpoint {}", args.checkpoint.display()))?;
    let data = LoadedDataset::load(&args.data)
        .with_context(|| format!("dataset {}", args.data.display()))?;
    eprintln!(
        "resolved config:\n{}",
        serde_json::to_string_pretty(&config)?
    );
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} rows encoded (eta {eta})",
        )
        .expect("valid template"),
    );
    let report = run_probe(&encoder, &data, &config, &device, &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .with_context(|| {
        format!(
            "probe {} on {}",
            args.checkpoint.display(),
            args.data.display()
        )
    })?;
    bar.finish_and_clear();
    print!("{}", table(&report));
    if let Some(out) = &args.out {
        let text = serde_json::to_string_pretty(&report)?;
        selfi_eval::atomic_write(out, text.as_bytes())
            .with_context(|| format!("writing {}", out.display()))?;
        println!("report: {}", out.display());
    }
    Ok(())
}

/// The report as a small text table.
fn table(r: &ProbeReport) -> String {
    let mut s = String::new();
    let step = r.step.map_or_else(String::new, |n| format!(", step {n}"));
    let _ = writeln!(
        s,
        "linear probe of {} ({} {}{step}, {}-d features) on {}",
        r.checkpoint.display(),
        r.method,
        r.preset,
        r.feature_dim,
        r.data.display()
    );
    let _ = writeln!(
        s,
        "{} rows from {} episodes: {} train, {} held out (episodes {:?}); {} rows with a pedestrian within {} m",
        r.rows,
        r.episodes,
        r.train_rows,
        r.held_out_rows,
        r.held_out_episodes,
        r.rows_with_pedestrian_in_range,
        r.config.pedestrian_cap
    );
    let _ = writeln!(
        s,
        "{:<32} {:<12} {:>7} {:>9} {:>14}",
        "target (held out)", "encoder", "R^2", "RMSE (m)", "mean RMSE (m)"
    );
    let obstacle = format!("nearest obstacle (cap {} m)", r.config.obstacle_cap);
    let pedestrian = format!("nearest pedestrian (cap {} m)", r.config.pedestrian_cap);
    let rows: [(&str, &str, ProbeScore); 4] = [
        (&obstacle, "trained", r.trained.obstacle),
        ("", "random init", r.random_init.obstacle),
        (&pedestrian, "trained", r.trained.pedestrian),
        ("", "random init", r.random_init.pedestrian),
    ];
    for (target, encoder, score) in rows {
        let r2 = score.r2.map_or_else(|| "-".into(), |v| format!("{v:.3}"));
        let _ = writeln!(
            s,
            "{target:<32} {encoder:<12} {r2:>7} {:>9.3} {:>14.3}",
            score.rmse, score.rmse_mean_predictor
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probe_refuses_a_missing_checkpoint_naming_the_path_and_writes_nothing() {
        let dir = std::env::temp_dir().join(format!("selfi-cli-probe-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let checkpoint = dir.join("missing-policy.safetensors");
        let out = dir.join("probe.json");
        let err = run(ProbeArgs {
            checkpoint: checkpoint.clone(),
            data: dir.join("no-dataset"),
            out: Some(out.clone()),
            rows: None,
        })
        .unwrap_err();
        let message = format!("{err:#}");
        assert!(
            message.contains(&checkpoint.display().to_string()),
            "{message}"
        );
        // Refused before the dataset is looked at, and nothing written.
        assert!(!message.contains("no-dataset"), "{message}");
        assert!(!out.exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
