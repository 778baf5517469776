//! `selfi train`: online training of a pre-trained policy with SELFI (or
//! SACSoN fine-tuning) on the embedded simulator, then the evaluation laps
//! of the final policy (SPEC S8, S10.3). Parses the flags into a validated
//! [`OnlineConfig`], prints it, and runs
//! [`selfi_learn::runtime::run_online_training`] with a progress bar.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use selfi_eval::paper_table::{EXTRAS, TABLE_I, TableRow, render_markdown_table};
use selfi_learn::runtime::{
    OnlineConfig, OnlineMethod, OnlinePaths, OnlineProgress, OnlineReport, RunControl,
    RuntimeError, run_online_training_with,
};

use crate::cli::TrainArgs;
use crate::commands::eval::{camera_preset, match_camera_to_policy};
use crate::config_file::{invalid_configuration, load_toml, refuse_out_inside_data};
use crate::progress::{StepProgress, lap_position, laps_bar};

/// The resolved configuration: `--config`, then the flags.
fn resolve(args: &TrainArgs) -> Result<OnlineConfig> {
    let mut config: OnlineConfig = match &args.config {
        Some(path) => load_toml(path)?,
        None => OnlineConfig::default(),
    };
    if let Some(m) = &args.method {
        config.method = m.parse::<OnlineMethod>().context("--method")?;
    }
    if let Some(s) = &args.scenario {
        config.scenario = s.clone();
    }
    if let Some(l) = args.laps {
        config.episode.laps = l;
    }
    if let Some(seed) = args.seed {
        // One seed for the run: episode, exploration, batches, and SELFI's
        // critic initialisation and smoothing noise.
        config.seed = seed;
        config.selfi.seed = seed;
    }
    if let Some(n) = args.eval_laps {
        config.evaluation.laps = n;
    }
    if args.no_counterfactual {
        config.evaluation.counterfactual = false;
    }
    match &args.preset {
        Some(p) => config.sim = config.sim.clone().with_camera(camera_preset(p)?),
        None => match_camera_to_policy(&mut config.sim, &args.init)?,
    }
    config
        .validate()
        .context(invalid_configuration(args.config.as_deref()))?;
    refuse_out_inside_data(&args.out, args.data.as_deref())?;
    Ok(config)
}

fn on_progress(bar: &mut StepProgress, p: OnlineProgress) {
    match p {
        OnlineProgress::OfflineTransitions(done, total) => {
            bar.set_message(format!("encoding the offline dataset: {done}/{total}"));
        }
        OnlineProgress::Mapping => bar.set_message("recording the topological map"),
        OnlineProgress::Replaying(step, of) => {
            bar.set_message(format!("replaying to the checkpoint: step {step}/{of}"));
        }
        OnlineProgress::Training {
            step,
            laps,
            of_laps,
            lap_fraction,
            robot_time,
            interventions,
            actor_version,
            updates,
        } => {
            bar.update(lap_position(laps, lap_fraction), || {
                format!(
                    "training lap {}/{of_laps} ({:.0}%), step {step}, robot time {:.0} s, {interventions} interventions, {updates} updates, actor v{actor_version}",
                    (laps + 1).min(of_laps),
                    lap_fraction * 100.0,
                    robot_time
                )
            });
        }
        OnlineProgress::Scoring => bar.set_message("scoring the training laps"),
        OnlineProgress::Evaluation(e) => crate::progress::on_eval_progress(bar, e),
    }
}

fn print_report(config: &OnlineConfig, report: &OnlineReport) {
    if let Some(step) = report.resumed_from {
        println!("resumed from robot step {step}");
    }
    println!(
        "{} on {}: {} training laps, {} robot steps, {} updates, final actor v{}, {} messages dropped",
        config.method,
        config.scenario,
        report.training.laps.len(),
        report.steps,
        report.updates,
        report.final_version,
        report.dropped_messages
    );
    let per_lap: Vec<String> = report
        .training
        .laps
        .iter()
        .map(|l| l.int.to_string())
        .collect();
    println!("interventions per training lap: {}", per_lap.join(" "));
    let row = TableRow {
        environment: Some(report.evaluation.scored.header.scenario.clone()),
        method: config.method.name().to_string(),
        summary: report.evaluation.scored.summary.summary.clone(),
    };
    println!(
        "\nEvaluation of the final policy: {} lap(s), {} obstacles, no exploration noise\n\n{}",
        report.evaluation.scored.laps.len(),
        report.evaluation.scored.header.obstacle_set,
        render_markdown_table(std::slice::from_ref(&row), &TABLE_I)
    );
    println!(
        "{}",
        render_markdown_table(std::slice::from_ref(&row), &EXTRAS)
    );
    if let Some(e) = report.encounter {
        println!(
            "closest encounter: {:.2} m at t = {:.1} s (eval/encounter.svg)",
            e.distance, e.time
        );
    }
    println!("Run directory: {}", report.out_dir.display());
}

/// Runs `selfi train`.
pub fn run(args: TrainArgs) -> Result<()> {
    match args.transport.as_str() {
        "in-process" if args.security.is_some() => {
            anyhow::bail!(
                "--security: only with --transport zenoh (in process nothing goes over a network)"
            )
        }
        "in-process" => train(&args).map(|_| ()),
        "zenoh" => crate::commands::train_over_zenoh::run(&args),
        other => anyhow::bail!("--transport `{other}`: expected `in-process` or `zenoh`"),
    }
}

/// `selfi train` as a library call (the demo uses it): the resolved
/// configuration and the run's report, after printing them.
pub fn train(args: &TrainArgs) -> Result<(OnlineConfig, OnlineReport)> {
    let config = resolve(args)?;
    let paths = OnlinePaths {
        init: args.init.clone(),
        pednet: args.pednet.clone(),
        data: args.data.clone(),
        out: args.out.clone(),
        resume: args.resume,
    };
    println!(
        "# resolved configuration (saved to {})",
        args.out.join("config.toml").display()
    );
    println!("{}", config.to_toml());
    let control = RunControl {
        interrupt: Some(interrupt_flag()?),
        ..RunControl::default()
    };
    let mut bar = laps_bar(config.episode.laps);
    let report =
        run_online_training_with(&config, &paths, control, &mut |p| on_progress(&mut bar, p));
    bar.finish();
    if let Err(RuntimeError::Interrupted { step }) = &report {
        let mut again: Vec<String> = std::env::args().collect();
        if !again.iter().any(|a| a == "--resume") {
            again.push("--resume".into());
        }
        eprintln!(
            "interrupted: robot step {step} and the learner's state are saved in {}; continue with\n  {}",
            args.out.join("checkpoint.safetensors").display(),
            again.join(" ")
        );
        std::process::exit(130);
    }
    let report = report.with_context(|| {
        format!(
            "train {} on {} into {}",
            config.method,
            config.scenario,
            args.out.display()
        )
    })?;
    print_report(&config, &report);
    Ok((config, report))
}

/// A flag raised by the first Ctrl-C or SIGTERM (the run then checkpoints
/// its next step and stops); a second one exits at once with status 130.
fn interrupt_flag() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Registered first, so it sees the flag as the previous signal left it.
        signal_hook::flag::register_conditional_shutdown(signal, 130, flag.clone())
            .context("installing the Ctrl-C handler")?;
        signal_hook::flag::register(signal, flag.clone())
            .context("installing the Ctrl-C handler")?;
    }
    Ok(flag)
}
