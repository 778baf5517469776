//! `selfi pretrain`: offline pre-training of PedNet, SACSoN, pose-only (and
//! later TD3+BC) on a HuRoN-sim dataset (SPEC S7.2). Parses the flags into a
//! validated [`PretrainConfig`], prints it, and runs
//! [`selfi_learn::pretrain::run_pretrain`] with a progress bar.

use anyhow::{Context, Result};
use selfi_learn::NetworkPreset;
use selfi_learn::pretrain::{PretrainConfig, PretrainMethod, run_pretrain};

use crate::cli::PretrainArgs;
use crate::config_file::{invalid_configuration, load_toml, refuse_out_inside_data};
use crate::progress::StepProgress;

/// Runs `selfi pretrain`.
pub fn run(args: PretrainArgs) -> Result<()> {
    let mut config: PretrainConfig = match &args.config {
        Some(path) => load_toml(path)?,
        None => PretrainConfig::default(),
    };
    config.method = args.method.parse::<PretrainMethod>().context("--method")?;
    if let Some(p) = &args.preset {
        config.preset = p.parse::<NetworkPreset>().context("--preset")?;
    }
    if let Some(n) = args.steps {
        config.steps = n;
    }
    if let Some(b) = args.batch {
        config.batch_size = b;
    }
    if let Some(s) = args.seed {
        config.seed = s;
    }
    if let Some(lr) = args.lr {
        config.learning_rate = lr;
    }
    if let Some(p) = &args.pednet {
        config.pednet_checkpoint = Some(p.clone());
    }
    config
        .validate()
        .context(invalid_configuration(args.config.as_deref()))?;
    refuse_out_inside_data(&args.out, Some(&args.data))?;
    eprintln!(
        "resolved config:\n{}",
        serde_json::to_string_pretty(&config.to_json())?
    );
    let mut bar = StepProgress::new(
        config.steps,
        "steps",
        "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} steps (eta {eta}) {msg}",
    );
    let report = run_pretrain(&config, &args.data, &args.out, args.resume, &mut |p| {
        bar.update(p.step, || {
            format!("{:.1} samples/s, loss {:.4}", p.samples_per_second, p.loss)
        });
    })
    .with_context(|| format!("pretrain {} on {}", config.method, args.data.display()))?;
    bar.finish();
    println!("{}", serde_json::to_string_pretty(&report)?);
    if let Some(e) = report.pednet {
        println!(
            "PedNet held-out: ADE {:.3} m / FDE {:.3} m (constant velocity {:.3} / {:.3}); near the robot (< 2 m, {} samples): ADE {:.3} / FDE {:.3} (constant velocity {:.3} / {:.3})",
            e.pednet.ade,
            e.pednet.fde,
            e.constant_velocity.ade,
            e.constant_velocity.fde,
            e.pednet_near.count,
            e.pednet_near.ade,
            e.pednet_near.fde,
            e.constant_velocity_near.ade,
            e.constant_velocity_near.fde
        );
    }
    println!("checkpoint: {}", report.checkpoint.display());
    Ok(())
}
