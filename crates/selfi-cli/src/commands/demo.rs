//! `selfi demo`: the whole SELFI pipeline on env1 of the embedded simulator.
//!
//! 1. collect a HuRoN-sim dataset in procedural buildings (never env1);
//! 2. the offline stage: PedNet and the SACSoN policy — by default the
//!    checkpoints shipped in `assets/demo/` (made by `selfi pretrain`, the
//!    commands are in `assets/demo/README.md`), with `--from-scratch`
//!    pre-trained here on the default dataset;
//! 3. evaluate SACSoN on env1 (unseen small obstacles, no noise);
//! 4. SELFI online training on env1 for a few laps (robot and learner in one
//!    process, interventions by the scripted teleoperator), then the SELFI
//!    policy is evaluated exactly like SACSoN (same seed, same pedestrians,
//!    same obstacles);
//! 5. print the before/after table of the S10 metrics and list the figures.
//!
//! It reports what it measured, whatever that is: a few laps of online
//! training are far fewer than the paper's 15, and the table says so.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use selfi_eval::paper_table::{EXTRAS, TABLE_I, TableRow, render_markdown_table};
use selfi_learn::runtime::{OnlineConfig, evaluation_config};

use crate::cli::{CollectArgs, DemoArgs, PretrainArgs, TrainArgs};

/// Dataset steps the demo collects when it starts from the shipped
/// checkpoints: the offline half of SELFI's batches (about 17 min of robot
/// time, a few seconds to collect and encode).
pub const DEMO_DATA_STEPS: u64 = 3000;

/// The paper's online training laps ("15 laps or two hours").
pub const PAPER_TRAIN_LAPS: usize = 15;

/// File names in the assets directory.
pub const SHIPPED_SACSON: &str = "sacson-cpu-f16.safetensors";
/// PedNet shipped beside it.
pub const SHIPPED_PEDNET: &str = "pednet.safetensors";

/// The shipped-checkpoint directory of this source tree.
fn default_assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo")
}

fn stage(n: usize, what: &str, started: &Instant) {
    println!(
        "\n=== [{n}/5] {what} (t = {:.0} s) ===",
        started.elapsed().as_secs_f64()
    );
}

/// `selfi demo`.
pub fn run(args: DemoArgs) -> Result<()> {
    let started = Instant::now();
    let out = args.out.clone();
    if args.train_laps == 0 || args.eval_laps == 0 {
        bail!("--train-laps and --eval-laps must be at least 1");
    }
    // Check the inputs before anything is written.
    let shipped = if args.from_scratch {
        None
    } else {
        let dir = args.assets.clone().unwrap_or_else(default_assets);
        let sacson = dir.join(SHIPPED_SACSON);
        let pednet = dir.join(SHIPPED_PEDNET);
        for p in [&sacson, &pednet] {
            if !p.is_file() {
                bail!(
                    "shipped checkpoint {} is missing: pass --assets DIR, or run `selfi demo --from-scratch`",
                    p.display()
                );
            }
        }
        Some((sacson, pednet))
    };
    if out.exists() {
        std::fs::remove_dir_all(&out)
            .with_context(|| format!("cannot replace {}", out.display()))?;
    }
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    println!(
        "SELFI-rs demo: collect -> pre-train -> evaluate SACSoN -> SELFI online -> evaluate SELFI"
    );
    println!("All output under {}", out.display());

    stage(
        1,
        "collect the HuRoN-sim dataset (procedural buildings)",
        &started,
    );
    let data = out.join("data");
    super::collect::run(CollectArgs {
        preset: Some("default".into()),
        config: None,
        seed: Some(args.seed),
        steps: if args.from_scratch {
            None
        } else {
            Some(DEMO_DATA_STEPS)
        },
        out: data.clone(),
    })?;

    let (sacson, pednet) = match shipped {
        Some((sacson, pednet)) => {
            stage(
                2,
                "offline stage: the shipped PedNet and SACSoN checkpoints (--from-scratch trains them)",
                &started,
            );
            println!("SACSoN: {}\nPedNet: {}", sacson.display(), pednet.display());
            (sacson, pednet)
        }
        None => {
            stage(2, "offline stage: pre-train PedNet, then SACSoN", &started);
            let pednet_dir = out.join("pednet");
            super::pretrain::run(pretrain_args("pednet", &data, &pednet_dir, args.seed, None))?;
            let pednet = pednet_dir.join("pednet.safetensors");
            let sacson_dir = out.join("sacson");
            super::pretrain::run(pretrain_args(
                "sacson",
                &data,
                &sacson_dir,
                args.seed,
                Some(pednet.clone()),
            ))?;
            (sacson_dir.join("latest.safetensors"), pednet)
        }
    };

    stage(
        3,
        "evaluate SACSoN on env1 (unseen small obstacles)",
        &started,
    );
    let mut online = OnlineConfig {
        seed: args.seed,
        ..OnlineConfig::default()
    };
    online.evaluation.laps = args.eval_laps;
    let mut before_config = evaluation_config(&online);
    before_config.controller = format!("checkpoint:{}", sacson.display());
    let before = super::eval::evaluate(&before_config, &out.join("sacson-eval"), true)?;

    stage(
        4,
        &format!(
            "SELFI online training on env1 ({} laps, robot + learner in one process), then its evaluation",
            args.train_laps
        ),
        &started,
    );
    let train_dir = out.join("selfi-train");
    let (_, after) = super::train::train(&TrainArgs {
        scenario: Some("env1".into()),
        method: Some("selfi".into()),
        init: sacson.clone(),
        pednet: Some(pednet),
        data: Some(data),
        laps: Some(args.train_laps),
        seed: Some(args.seed),
        out: train_dir.clone(),
        resume: false,
        config: None,
        preset: None,
        eval_laps: Some(args.eval_laps),
        no_counterfactual: false,
        transport: "in-process".into(),
        security: None,
    })?;

    stage(5, "before / after", &started);
    let env = before.scored.header.scenario.clone();
    let rows = [
        TableRow {
            environment: Some(env.clone()),
            method: "SACSoN (before)".into(),
            summary: before.scored.summary.summary.clone(),
        },
        TableRow {
            environment: Some(env),
            method: format!("SELFI (after {} laps)", args.train_laps),
            summary: after.evaluation.scored.summary.summary.clone(),
        },
    ];
    let table = format!(
        "{}\n{}",
        render_markdown_table(&rows, &TABLE_I),
        render_markdown_table(&rows, &EXTRAS)
    );
    println!(
        "{} evaluation laps each, same seed, pedestrians and unseen obstacles; mean ± std over laps.\n",
        args.eval_laps
    );
    println!("{table}");
    let interventions: Vec<String> = after
        .training
        .laps
        .iter()
        .map(|l| l.int.to_string())
        .collect();
    println!(
        "Interventions per SELFI training lap: {} ({} updates, final actor v{})",
        interventions.join(" "),
        after.updates,
        after.final_version
    );
    if args.train_laps < PAPER_TRAIN_LAPS {
        println!(
            "Note: the paper trains {PAPER_TRAIN_LAPS} laps; {} laps measure the start of self-improvement, not its end.",
            args.train_laps
        );
    } else {
        println!(
            "{} training laps, as in the paper; three evaluation laps of one seed are noisy (docs/results.md has the 5-seed grid).",
            args.train_laps
        );
    }
    let table_path = out.join("before_after.md");
    selfi_learn::checkpoint::write_atomic(&table_path, table.as_bytes())?;
    println!("\nFigures and logs:");
    for (what, path) in [
        ("table", table_path),
        ("SACSoN run (top-down)", out.join("sacson-eval/map.svg")),
        ("SELFI training laps", train_dir.join("map.svg")),
        ("interventions per lap", train_dir.join("interventions.svg")),
        ("what the critic learned", train_dir.join("qbar_map.svg")),
        ("SELFI evaluation", train_dir.join("eval/map.svg")),
        ("closest encounter", train_dir.join("eval/encounter.svg")),
    ] {
        if path.exists() {
            println!("  {what:24} {}", path.display());
        }
    }
    println!("Demo wall time: {:.1} s", started.elapsed().as_secs_f64());
    Ok(())
}

fn pretrain_args(
    method: &str,
    data: &Path,
    out: &Path,
    seed: u64,
    pednet: Option<PathBuf>,
) -> PretrainArgs {
    PretrainArgs {
        method: method.into(),
        data: data.to_path_buf(),
        out: out.to_path_buf(),
        steps: None,
        batch: None,
        seed: Some(seed),
        lr: None,
        preset: None,
        pednet,
        resume: false,
        config: None,
    }
}
