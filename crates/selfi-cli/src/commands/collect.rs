//! `selfi collect`: collect the HuRoN-sim offline dataset (SPEC S7.1) into a
//! dataset directory, or continue a stopped collection there.

use std::ops::ControlFlow;

use anyhow::{Context, Result, bail};
use selfi_data::{CollectConfig, CollectPhase, CollectPreset, collect};

use crate::cli::CollectArgs;
use crate::config_file::{invalid_configuration, load_toml};
use crate::progress::StepProgress;

/// The configuration of `args`: the preset (or `--config`), then the flags.
fn resolve(args: &CollectArgs) -> Result<CollectConfig> {
    let mut config = match (&args.config, &args.preset) {
        (Some(_), Some(_)) => bail!("give either --preset or --config, not both"),
        (Some(path), None) => load_toml::<CollectConfig>(path)?,
        (None, preset) => {
            let preset: CollectPreset = preset
                .as_deref()
                .unwrap_or("default")
                .parse()
                .context("--preset")?;
            CollectConfig::preset(preset)
        }
    };
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(steps) = args.steps {
        config.target_steps = steps;
    }
    config
        .validate()
        .context(invalid_configuration(args.config.as_deref()))?;
    Ok(config)
}

/// `selfi collect`.
pub fn run(args: CollectArgs) -> Result<()> {
    let config = resolve(&args)?;
    println!(
        "# resolved configuration (saved in {}/manifest.json)",
        args.out.display()
    );
    println!(
        "{}",
        toml::to_string(&config).context("cannot print the configuration")?
    );
    println!(
        "Collecting {} steps ({:.2} h of robot time, H = {}) into {}; interrupting loses at most one chunk ({} steps): rerun the same command to resume.",
        config.target_steps,
        config.target_steps as f64 * f64::from(selfi_core::constants::CONTROL_DT) / 3600.0,
        config.camera_size(),
        args.out.display(),
        config.chunk_steps
    );
    let mut bar = StepProgress::new(
        config.target_steps,
        "steps",
        "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} steps, {msg}",
    );
    let report = collect(&config, &args.out, &mut |p| {
        match p.phase {
            CollectPhase::Mapping => bar.update(p.steps, || {
                format!(
                    "{:.0} steps/s, episode {}: generating a building and recording its map",
                    p.steps_per_second, p.episode
                )
            }),
            CollectPhase::Driving if p.new_steps % 16 == 0 => bar.update(p.steps, || {
                format!(
                    "{:.0} steps/s, episode {} in {}",
                    p.steps_per_second, p.episode, p.building
                )
            }),
            CollectPhase::Driving => {}
        }
        ControlFlow::Continue(())
    })
    .with_context(|| format!("collection into {} failed", args.out.display()))?;
    bar.finish();
    let s = &report.summary;
    let wall = report.wall_time.as_secs_f64();
    if report.resumed_from > 0 {
        println!(
            "Continued a dataset of {} steps: {} new steps.",
            report.resumed_from, report.new_steps
        );
    }
    println!("Dataset: {}", args.out.display());
    println!("  steps:          {}", s.steps);
    println!("  robot time:     {:.2} h", s.robot_hours);
    println!(
        "  episodes:       {} in {} buildings ({} unusable buildings skipped)",
        s.episodes, s.buildings, report.buildings_skipped
    );
    println!(
        "  interventions:  {} ({} teleoperated steps)",
        s.interventions, s.teleoperated_steps
    );
    println!(
        "  size on disk:   {:.1} MB in {} chunks",
        s.bytes as f64 / 1e6,
        s.chunks
    );
    println!(
        "  wall time:      {wall:.1} s ({:.0} steps/s)",
        report.new_steps as f64 / wall.max(1e-9)
    );
    Ok(())
}
