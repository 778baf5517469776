//! `selfi learner`: the learner of a fleet. Listens for robots over Zenoh
//! ([`selfi_transport::ZenohLearnerLink`]), fills its replay buffer with
//! what they stream, does the updates the schedule prescribes for the
//! fleet's robot steps and publishes the weights to every robot; stops
//! when `--robots` robots have finished, and writes its run directory.

use anyhow::{Context, Result};
use selfi_learn::runtime::{
    FleetConfig, FleetMode, LearnerReport, LearnerRunProgress, OnlineConfig, OnlineMethod,
    OnlinePaths, load_learner_inputs, run_learner,
};
use selfi_transport::ZenohLearnerLink;

use crate::cli::LearnerArgs;
use crate::commands::eval::match_camera_to_policy;
use crate::commands::network::{DEFAULT_ENDPOINT, Role, StatusLine, fleet_name, zenoh_options};
use crate::config_file::{invalid_configuration, load_toml, refuse_out_inside_data};

/// The resolved configuration: `--config`, then the flags.
fn resolve(args: &LearnerArgs) -> Result<OnlineConfig> {
    let mut config: OnlineConfig = match &args.config {
        Some(path) => load_toml(path)?,
        None => OnlineConfig::default(),
    };
    if let Some(m) = &args.method {
        config.method = m.parse::<OnlineMethod>().context("--method")?;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
        config.selfi.seed = seed;
    }
    match_camera_to_policy(&mut config.sim, &args.init)?;
    config
        .validate()
        .context(invalid_configuration(args.config.as_deref()))?;
    refuse_out_inside_data(&args.out, args.data.as_deref())?;
    Ok(config)
}

fn print_report(args: &LearnerArgs, report: &LearnerReport) {
    let robots: Vec<String> = report
        .fleet
        .robots
        .iter()
        .map(|(id, steps)| format!("robot {id}: {steps} steps"))
        .collect();
    println!(
        "learner of fleet `{}`: {} robot(s) ({}), {} fleet steps, {} updates, final actor v{}, {} online transitions, {} messages dropped",
        args.network.fleet,
        report.fleet.robots.len(),
        robots.join(", "),
        report.fleet.fleet_steps,
        report.updates,
        report.final_version,
        report.online,
        report.link.dropped
    );
    println!("Run directory: {}", args.out.display());
}

/// Runs `selfi learner`.
pub fn run(args: LearnerArgs) -> Result<()> {
    let fleet = fleet_name(&args.network)?;
    let options = zenoh_options(
        &args.network,
        Role::Learner,
        &args.listen,
        &args.connect,
        Some(DEFAULT_ENDPOINT),
        None,
    )?;
    let config = resolve(&args)?;
    let paths = OnlinePaths {
        init: args.init.clone(),
        pednet: args.pednet.clone(),
        data: args.data.clone(),
        out: args.out.clone(),
        resume: args.resume,
    };
    let mut line = StatusLine::new("loading the inputs");
    let (inputs, limits) = load_learner_inputs(&config, &paths, &mut |p| {
        if let LearnerRunProgress::OfflineTransitions(done, of) = p {
            line.update(done == of, || {
                format!("encoding the offline dataset: {done}/{of}")
            });
        }
    })?;
    line.finish();
    if let Some(steps) = inputs.resumed_from() {
        println!(
            "resuming from the checkpoint at fleet step {steps} in {}",
            args.out.display()
        );
    }
    println!(
        "# resolved configuration (saved to {})",
        args.out.join("config.toml").display()
    );
    println!("{}", config.to_toml());
    let link = ZenohLearnerLink::open(&options, fleet.clone(), limits).context("learner link")?;
    let mode = if args.lock_step {
        FleetMode::LockStep
    } else {
        FleetMode::FreeRunning
    };
    let fleet_config = FleetConfig {
        robots: args.robots,
        mode,
    };
    let mut line = StatusLine::new(&format!(
        "learner of fleet `{fleet}`: waiting for {} robot(s) ({})",
        args.robots,
        options.describe()
    ));
    let robots = args.robots;
    let mut versions: Vec<(u64, f64)> = Vec::new();
    let per_robot_steps = f64::from(config.schedule.per_robot_steps.max(1));
    let ratio = f64::from(config.schedule.updates) / per_robot_steps;
    let report = run_learner(
        &config,
        &paths,
        inputs,
        link,
        fleet_config,
        &mut |p, link| match p {
            LearnerRunProgress::Fleet {
                fleet,
                updates,
                online,
                offline,
                latest_version,
            } => {
                if latest_version > versions.last().map_or(0, |v: &(u64, f64)| v.0) {
                    versions.push((latest_version, unix_seconds()));
                }
                line.update(false, || {
                let alive = link.alive_robots().len();
                let utd = if fleet.fleet_steps == 0 {
                    0.0
                } else {
                    updates as f64 / fleet.fleet_steps as f64
                };
                format!(
                    "robots seen {}/{robots} ({alive} alive, {} finished), fleet step {}, {updates} updates (UTD {utd:.3}, schedule {ratio:.3}), buffer {online} online + {offline} offline",
                    fleet.robots.len(),
                    fleet.finished,
                    fleet.fleet_steps,
                )
            })
            }
            LearnerRunProgress::Saving => line.update(true, || "writing the run directory".into()),
            LearnerRunProgress::OfflineTransitions(..) => {}
        },
    );
    line.finish();
    let report = report.with_context(|| {
        format!(
            "learner of fleet `{fleet}` ({}) into {}",
            config.method,
            args.out.display()
        )
    })?;
    write_versions(&args.out, &versions)?;
    print_report(&args, &report);
    Ok(())
}

/// Wall-clock time (s since the Unix epoch), for the timing files.
pub(crate) fn unix_seconds() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// `versions.csv`: when this learner process published each version (wall
/// clock), for the fleet benchmark's publish-to-swap latency.
fn write_versions(out: &std::path::Path, versions: &[(u64, f64)]) -> Result<()> {
    let mut text = String::from("version,published_unix_s\n");
    for (v, t) in versions {
        text.push_str(&format!("{v},{t:.3}\n"));
    }
    selfi_eval::atomic_write(out.join("versions.csv"), text.as_bytes())
        .with_context(|| format!("{}", out.join("versions.csv").display()))?;
    Ok(())
}
