//! `selfi demo`: the main job on the embedded simulator. For now: one lap of
//! the paper's sampling-based motion planner (`*`) around env1 with the
//! unseen small obstacles, its metrics and its figures.

use anyhow::Result;
use selfi_eval::EvalConfig;

use crate::cli::DemoArgs;

/// `selfi demo`.
pub fn run(args: DemoArgs) -> Result<()> {
    let started = std::time::Instant::now();
    let mut config = EvalConfig {
        seed: args.seed,
        ..EvalConfig::default()
    };
    config.episode.laps = 1;
    println!("SELFI-rs demo: the sampling-based motion planner* drives one lap of env1");
    println!(
        "(its point cloud misses glass and most small objects: the model error SELFI corrects)\n"
    );
    let report = super::eval::evaluate(&config, &args.out, args.force)?;
    super::render::write_views(&config, &args.out)?;
    println!(
        "Figures: {0}/map.svg (top-down run), {0}/camera_front.png (what the robot sees)",
        report.out_dir.display()
    );
    println!("Demo wall time: {:.1} s", started.elapsed().as_secs_f64());
    Ok(())
}
