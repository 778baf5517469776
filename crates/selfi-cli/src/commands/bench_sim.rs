//! `selfi bench-sim`: simulator control steps per second including
//! rendering, single-threaded, at H = 64 and H = 128.

use anyhow::Result;
use selfi_sim::render::CameraConfig;
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_bench::run_sim_benchmark;

use crate::cli::BenchSimArgs;

/// `selfi bench-sim`.
pub fn run(args: BenchSimArgs) -> Result<()> {
    let scenario = Scenario::resolve(&args.scenario)?;
    if cfg!(debug_assertions) {
        eprintln!(
            "warning: debug build; run `cargo run --release -p selfi -- bench-sim` for real numbers"
        );
    }
    let mut reports = Vec::new();
    println!(
        "| H | pedestrians | steps | steps/s | µs/step | robot | crowd | render | sensors |\n|---|---|---|---|---|---|---|---|---|"
    );
    for camera in [CameraConfig::cpu(), CameraConfig::paper()] {
        let r = run_sim_benchmark(&scenario, camera, args.pedestrians, args.steps, args.seed)?;
        println!(
            "| {} | {} | {} | {:.0} | {:.1} | {:.0}% | {:.0}% | {:.0}% | {:.0}% |",
            r.camera_size,
            r.pedestrians,
            r.steps,
            r.steps_per_second,
            r.mean_step_micros,
            100.0 * r.robot_fraction,
            100.0 * r.crowd_fraction,
            100.0 * r.render_fraction,
            100.0 * r.sensors_fraction
        );
        reports.push(r);
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&reports)?;
        selfi_eval::atomic_write(path, text.as_bytes())?;
    }
    Ok(())
}
