//! `selfi eval`: evaluation laps of a controller, with metrics and figures.

use std::path::Path;

use anyhow::{Context, Result, bail};
use selfi_eval::paper_table::{EXTRAS, TABLE_I, TableRow, render_markdown_table};
use selfi_eval::{EvalConfig, EvalReport, run_evaluation};
use selfi_nav::{Controller, SamplingPlanner};
use selfi_sim::render::CameraConfig;
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_config::SimConfig;

use crate::cli::{EvalArgs, RunArgs};
use crate::config_file::{invalid_configuration, load_toml};
use crate::progress::{laps_bar, on_eval_progress};

/// Apply `--config` then the flags of `args` to `config`.
pub fn apply_run_args(config: &mut EvalConfig, args: &RunArgs) -> Result<()> {
    if let Some(path) = &args.config {
        *config = load_toml(path)?;
    }
    if let Some(s) = &args.scenario {
        config.scenario = s.clone();
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(o) = &args.obstacles {
        config.sim.obstacle_set = o
            .parse()
            .map_err(anyhow::Error::msg)
            .context("--obstacles")?;
    }
    if let Some(p) = &args.preset {
        let camera = camera_preset(p)?;
        config.sim = config.sim.clone().with_camera(camera);
    }
    Ok(())
}

/// A camera preset by name.
pub fn camera_preset(name: &str) -> Result<CameraConfig> {
    Ok(match name {
        "tiny" => CameraConfig::tiny(),
        "cpu" => CameraConfig::cpu(),
        "paper" => CameraConfig::paper(),
        other => bail!("--preset: unknown preset `{other}` (expected tiny, cpu or paper)"),
    })
}

/// Without `--preset`, render frames at the size the policy in `checkpoint`
/// takes (when a camera preset has it), and say so.
pub fn match_camera_to_policy(sim: &mut SimConfig, checkpoint: &Path) -> Result<()> {
    if !checkpoint.is_file() {
        // Reported with its path by the run's input checks.
        return Ok(());
    }
    let h = selfi_learn::Checkpoint::read(checkpoint)
        .with_context(|| format!("{}", checkpoint.display()))?
        .meta()
        .input_size;
    if h != sim.camera.size {
        let preset = match h {
            16 => "tiny",
            64 => "cpu",
            128 => "paper",
            _ => return Ok(()),
        };
        eprintln!(
            "note: the policy takes {h}x{h} frames: rendering with the `{preset}` camera preset"
        );
        *sim = sim.clone().with_camera(camera_preset(preset)?);
    }
    Ok(())
}

/// Build the controller named in the configuration.
pub fn make_controller(config: &EvalConfig) -> Result<Box<dyn Controller>> {
    match config.controller.as_str() {
        "sampling" => Ok(Box::new(
            SamplingPlanner::new(config.sampling_planner.clone())
                .context("sampling_planner config")?,
        )),
        other => match other.strip_prefix("checkpoint:") {
            Some(path) => {
                let controller = selfi_learn::PolicyController::from_checkpoint(
                    Path::new(path),
                    &selfi_learn::cpu_device(),
                )
                .with_context(|| format!("--controller {other}"))?;
                let h = controller.config().input_size();
                if h != config.sim.camera.size {
                    let hint = match controller.config().preset() {
                        Some(p) => format!("pass --preset {p}"),
                        None => format!("set sim.camera.size = {h}"),
                    };
                    bail!(
                        "--controller {other}: the policy takes {h}x{h} frames but the camera renders {c}x{c} ({hint})",
                        c = config.sim.camera.size,
                    );
                }
                Ok(Box::new(controller))
            }
            None => bail!("unknown controller `{other}` (available: sampling, checkpoint:PATH)"),
        },
    }
}

/// Refuse to write into a non-empty directory unless `force`.
pub fn prepare_out_dir(out: &Path, force: bool) -> Result<()> {
    if out.exists() {
        let non_empty = std::fs::read_dir(out)
            .with_context(|| format!("cannot read {}", out.display()))?
            .next()
            .is_some();
        if non_empty {
            if !force {
                bail!(
                    "output directory {} exists and is not empty (use --force to replace it)",
                    out.display()
                );
            }
            std::fs::remove_dir_all(out)
                .with_context(|| format!("cannot remove {}", out.display()))?;
        }
    }
    Ok(())
}

/// Run an evaluation with a progress bar and print its tables.
pub fn evaluate(config: &EvalConfig, out: &Path, force: bool) -> Result<EvalReport> {
    config.validate().context("invalid configuration")?;
    let scenario = Scenario::resolve(&config.scenario)?;
    let mut controller = make_controller(config)?;
    prepare_out_dir(out, force)?;
    println!(
        "# resolved configuration (saved to {}/config.toml)",
        out.display()
    );
    println!("{}", config.to_toml());
    let mut bar = laps_bar(config.episode.laps);
    let report = run_evaluation(config, &scenario, controller.as_mut(), out, &mut |p| {
        on_eval_progress(&mut bar, p)
    })?;
    bar.finish();
    print_report(config, &report);
    Ok(report)
}

/// Print the run's tables.
pub fn print_report(config: &EvalConfig, report: &EvalReport) {
    let o = &report.outcome;
    println!(
        "{}: {} laps in {:.0} s of robot time ({} steps), {} interventions{}",
        config.scenario,
        o.laps,
        o.time,
        o.steps,
        o.interventions.len(),
        if o.timed_out {
            " — stopped at the time limit"
        } else {
            ""
        }
    );
    let row = TableRow {
        environment: Some(report.scored.header.scenario.clone()),
        method: report.scored.header.controller.clone(),
        summary: report.scored.summary.summary.clone(),
    };
    println!(
        "\n{}",
        render_markdown_table(std::slice::from_ref(&row), &TABLE_I)
    );
    println!(
        "{}",
        render_markdown_table(std::slice::from_ref(&row), &EXTRAS)
    );
    println!("Run directory: {}", report.out_dir.display());
}

/// `selfi eval`.
pub fn run(args: EvalArgs) -> Result<()> {
    let mut config = EvalConfig::default();
    apply_run_args(&mut config, &args.run)?;
    if let Some(c) = &args.controller {
        config.controller = c.clone();
    }
    if let Some(l) = args.laps {
        config.episode.laps = l;
    }
    if args.no_counterfactual {
        config.counterfactual = false;
    }
    if let (None, Some(path)) = (
        &args.run.preset,
        config.controller.strip_prefix("checkpoint:"),
    ) {
        match_camera_to_policy(&mut config.sim, Path::new(path))
            .with_context(|| format!("--controller {}", config.controller))?;
    }
    config
        .validate()
        .context(invalid_configuration(args.run.config.as_deref()))?;
    evaluate(&config, &args.out, args.force)?;
    Ok(())
}
