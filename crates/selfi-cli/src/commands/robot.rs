//! `selfi robot`: one robot of a fleet. Drives its training episode on the
//! simulator and streams transitions to the fleet's learner over Zenoh
//! ([`selfi_transport::ZenohRobotLink`]); free running by default (it uses
//! the newest weights that arrived and keeps driving without a learner),
//! in lock step with `--lock-step` (it waits for the learner's schedule).
//! Every transition goes through a crash-safe spool (`--spool`, default
//! `<out>/spool`) until the learner reports it durable, so a learner that
//! is away, restarted or killed loses nothing.

use std::time::Duration;

use anyhow::{Context, Result};
use selfi_learn::runtime::robot_run::SPOOL_DIR;
use selfi_learn::runtime::{
    MessageLimits, OnlineConfig, OnlineMethod, RobotPaths, RobotProgress, RobotReport, WeightSync,
    load_robot_policy, run_robot,
};
use selfi_transport::spool::SpoolConfig;
use selfi_transport::{DeliveryStats, ZenohRobotLink};

use crate::cli::RobotArgs;
use crate::commands::eval::{camera_preset, match_camera_to_policy};
use crate::commands::learner::unix_seconds;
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
    if let Some(m) = &args.method {
        config.method = m.parse::<OnlineMethod>().context("--method")?;
    }
    config.robot.robot_id = args.robot_id;
    match &args.preset {
        Some(p) => config.sim = config.sim.clone().with_camera(camera_preset(p)?),
        None => match_camera_to_policy(&mut config.sim, &args.init)?,
    }
    config
        .validate()
        .context(invalid_configuration(args.config.as_deref()))?;
    for (flag, v) in [
        ("--wait-for-learner", args.wait_for_learner),
        ("--deliver-timeout", args.deliver_timeout),
    ] {
        if !(v.is_finite() && v > 0.0) {
            anyhow::bail!("{flag}: must be > 0 s (got {v})");
        }
    }
    if args.spool_max_mb == 0 {
        anyhow::bail!("--spool-max-mb: must be at least 1");
    }
    if let Some(hz) = args.rate_hz
        && !(hz.is_finite() && hz > 0.0)
    {
        anyhow::bail!("--rate-hz: must be > 0 (got {hz})");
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
                "robot {}: lap {}/{of_laps} ({:.0}%), step {step}, {interventions} interventions, actor v{actor_version}, learner {updates} updates, {} messages sent, {} queued, {} spooled",
                link.robot_id(),
                (laps + 1).min(of_laps),
                lap_fraction * 100.0,
                selfi_learn::runtime::RobotLink::stats(link).sent,
                link.unsent(),
                link.delivery().kept
            )
        }),
        RobotProgress::Scoring => bar.set_message("scoring the laps"),
    }
}

fn print_report(args: &RobotArgs, report: &RobotReport, delivery: &DeliveryStats) {
    let per_lap: Vec<String> = report.laps.laps.iter().map(|l| l.int.to_string()).collect();
    println!(
        "robot {} of fleet `{}`: {} laps, {} steps, {} transitions sent ({} undelivered, {} lost past the spool's bound, {} resyncs), {} weight swaps (last v{}), {} messages dropped",
        args.robot_id,
        args.network.fleet,
        report.laps.laps.len(),
        report.outcome.steps,
        report.stats.transitions_sent,
        report.undelivered,
        delivery.lost,
        delivery.resyncs,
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
    let spool = SpoolConfig {
        max_bytes: args.spool_max_mb << 20,
        ..SpoolConfig::in_dir(
            args.spool
                .clone()
                .unwrap_or_else(|| args.out.join(SPOOL_DIR)),
        )
    };
    let spool_dir = spool.dir.clone();
    let (mut link, recovered) =
        ZenohRobotLink::open(&options, fleet.clone(), args.robot_id, limits)
            .context("robot link")?
            .with_initial_version(0)
            .with_spool(spool)
            .with_context(|| format!("--spool {}", spool_dir.display()))?;
    if recovered.records > 0 {
        eprintln!(
            "robot {}: {} transition(s) in the spool {} from an earlier run: sending what the learner lacks first",
            args.robot_id,
            recovered.records,
            spool_dir.display()
        );
    }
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
        deliver_timeout: Duration::from_secs_f32(args.deliver_timeout),
    };
    let mut bar = laps_bar(config.episode.laps);
    let mut delivery = DeliveryStats::default();
    let mut swaps: Vec<(u64, u64, f64)> = Vec::new();
    let started = std::time::Instant::now();
    let report = run_robot(&config, &paths, loaded, link, sync, &mut |p, link| {
        delivery = link.delivery();
        if let RobotProgress::Driving {
            step,
            actor_version,
            ..
        } = p
        {
            if actor_version > swaps.last().map_or(0, |s| s.1) {
                swaps.push((step, actor_version, unix_seconds()));
            }
            if let Some(hz) = args.rate_hz {
                let due = started + Duration::from_secs_f64(step as f64 / f64::from(hz));
                std::thread::sleep(due.saturating_duration_since(std::time::Instant::now()));
            }
        }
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
    write_swaps(&args.out, &swaps)?;
    print_report(&args, &report, &delivery);
    Ok(())
}

/// `swaps.csv`: when (wall clock) the robot first drove with each actor
/// version, for the fleet benchmark's publish-to-swap latency.
fn write_swaps(out: &std::path::Path, swaps: &[(u64, u64, f64)]) -> Result<()> {
    let mut text = String::from("step,version,swapped_unix_s\n");
    for (step, v, t) in swaps {
        text.push_str(&format!("{step},{v},{t:.3}\n"));
    }
    let path = out.join("swaps.csv");
    selfi_eval::atomic_write(&path, text.as_bytes()).with_context(|| path.display().to_string())?;
    Ok(())
}
