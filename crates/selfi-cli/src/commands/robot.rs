//! `selfi robot`: one robot of a fleet. Drives its training episode on the
//! simulator and streams transitions to the fleet's learner over Zenoh
//! ([`selfi_transport::ZenohRobotLink`]); free running by default (it uses
//! the newest weights that arrived and keeps driving without a learner),
//! in lock step with `--lock-step` (it waits for the learner's schedule).

use std::time::Duration;

use anyhow::{Context, Result};
use selfi_learn::runtime::{
    MessageLimits, OnlineConfig, RobotPaths, RobotProgress, RobotReport, WeightSync,
    load_robot_policy, run_robot,
};
use selfi_transport::ZenohRobotLink;

use crate::cli::RobotArgs;
use crate::commands::eval::{camera_preset, match_camera_to_policy};
use crate::commands::network::{DEFAULT_ENDPOINT, Role, fleet_name, zenoh_options};
use crate::config_file::{invalid_configuration, load_toml};
use crate::progress::{StepProgress, lap_position, laps_bar};

/// The resolved configuration: `--config`, then the flags.
fn resolve(args: &RobotArgs) -> Result<OnlineConfig> {
    let mut config: OnlineConfig = match &args.config {
        Some(path) => load_toml(path)?,
        None => OnlineConfig::default(),
    };
    if let Some(s) = &args.scenario {
        config.scenario = s.clone();
    }
    if let Some(l) = args.laps {
        config.episode.laps = l;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    config.robot.robot_id = args.robot_id;
    match &args.preset {
        Some(p) => config.sim = config.sim.clone().with_camera(camera_preset(p)?),
        None => match_camera_to_policy(&mut config.sim, &args.init)?,
    }
    config
        .validate()
        .context(invalid_configuration(args.config.as_deref()))?;
    if !(args.wait_for_learner.is_finite() && args.wait_for_learner > 0.0) {
        anyhow::bail!(
            "--wait-for-learner: must be > 0 s (got {})",
            args.wait_for_learner
        );
    }
    Ok(config)
}

fn on_progress(bar: &mut StepProgress, p: RobotProgress, link: &ZenohRobotLink) {
    match p {
        RobotProgress::Mapping => bar.set_message("recording the topological map"),
        RobotProgress::Driving {
            step,
            laps,
            of_laps,
            lap_fraction,
            interventions,
            actor_version,
            updates,
        } => bar.update(lap_position(laps, lap_fraction), || {
            format!(
                "robot {}: lap {}/{of_laps} ({:.0}%), step {step}, {interventions} interventions, actor v{actor_version}, learner {updates} updates, {} messages sent, {} unsent",
                link.robot_id(),
                (laps + 1).min(of_laps),
                lap_fraction * 100.0,
                selfi_learn::runtime::RobotLink::stats(link).sent,
                link.unsent()
            )
        }),
        RobotProgress::Scoring => bar.set_message("scoring the laps"),
    }
}

fn print_report(args: &RobotArgs, report: &RobotReport, unsent: u64) {
    let per_lap: Vec<String> = report.laps.laps.iter().map(|l| l.int.to_string()).collect();
    println!(
        "robot {} of fleet `{}`: {} laps, {} steps, {} transitions sent, {} unsent, {} weight swaps (last v{}), {} messages dropped",
        args.robot_id,
        args.network.fleet,
        report.laps.laps.len(),
        report.outcome.steps,
        report.stats.transitions_sent,
        unsent,
        report.swaps.len(),
        report.swaps.last().map_or(0, |s| s.version),
        report.link.dropped
    );
    println!("interventions per lap: {}", per_lap.join(" "));
    println!("Run directory: {}", report.out_dir.display());
}

/// Runs `selfi robot`.
pub fn run(args: RobotArgs) -> Result<()> {
    let fleet = fleet_name(&args.network)?;
    let options = zenoh_options(
        &args.network,
        Role::Robot(args.robot_id),
        &[],
        &args.connect,
        None,
        Some(DEFAULT_ENDPOINT),
    )?;
    let config = resolve(&args)?;
    let loaded = load_robot_policy(&config, &args.init)?;
    selfi_learn::runtime::robot_run::refuse_used_dir(&args.out)?;
    println!(
        "# resolved configuration (saved to {})",
        args.out.join("config.toml").display()
    );
    println!("{}", config.to_toml());
    let limits = MessageLimits::for_policy(&loaded.2);
    let link = ZenohRobotLink::open(&options, fleet.clone(), args.robot_id, limits)
        .context("robot link")?
        .with_initial_version(0);
    let mut link = link;
    eprintln!(
        "robot {} of fleet `{fleet}`: waiting for the learner ({})",
        args.robot_id,
        options.describe()
    );
    link.wait_for_learner(Duration::from_secs_f32(args.wait_for_learner))
        .context("is `selfi learner` running with the same --fleet and endpoint?")?;
    let sync = if args.lock_step {
        WeightSync::Scheduled(config.schedule)
    } else {
        WeightSync::Newest
    };
    let paths = RobotPaths {
        init: args.init.clone(),
        out: args.out.clone(),
    };
    let mut bar = laps_bar(config.episode.laps);
    let mut unsent = 0;
    let report = run_robot(&config, &paths, loaded, link, sync, &mut |p, link| {
        unsent = link.unsent();
        on_progress(&mut bar, p, link);
    });
    bar.finish();
    let report = report.with_context(|| {
        format!(
            "robot {} of fleet `{fleet}` on {} into {}",
            args.robot_id,
            config.scenario,
            args.out.display()
        )
    })?;
    print_report(&args, &report, unsent);
    Ok(())
}
