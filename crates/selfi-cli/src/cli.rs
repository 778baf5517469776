//! Command-line arguments (parsed into typed configs before anything runs).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// SELFI-rs: self-improving social navigation (SACSoN + online model-free RL).
#[derive(Debug, Parser)]
#[command(name = "selfi", version, about, long_about = None)]
pub struct Cli {
    /// Log filter, e.g. `info`, `debug`, `selfi_eval=debug` (default: `info`, or RUST_LOG).
    #[arg(long, global = true)]
    pub log: Option<String>,
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The main job on env1: SACSoN (shipped or pre-trained here) evaluated, fine-tuned online with SELFI, evaluated again.
    Demo(DemoArgs),
    /// Evaluation laps of a controller in a scenario, with interventions and metrics.
    Eval(EvalArgs),
    /// Recompute the metrics of a run from its trajectory log alone.
    Score(ScoreArgs),
    /// Write the map (SVG, PNG) and camera frames (PNG) of a scenario.
    Render(RenderArgs),
    /// Simulator control steps per second with rendering (H = 64 and 128, 20 pedestrians).
    BenchSim(BenchSimArgs),
    /// Collect the HuRoN-sim offline dataset in procedural buildings (or resume a collection).
    Collect(CollectArgs),
    /// Offline pre-training on a HuRoN-sim dataset: pednet, sacson, pose-only, td3bc.
    Pretrain(PretrainArgs),
    /// Online training (SELFI or SACSoN fine-tuning) on the simulator, then evaluation laps.
    Train(TrainArgs),
    /// The learner of a fleet over Zenoh: robots in other processes or on other machines stream to it.
    Learner(LearnerArgs),
    /// One robot of a fleet over Zenoh: drives on the simulator, streams to the fleet's learner.
    Robot(RobotArgs),
    /// Run a grid of methods x scenarios x seeds from a TOML file (resumable), one run directory per cell.
    Grid(GridArgs),
    /// The paper's tables, training curves, contacts and claim verdicts of a grid directory.
    Report(ReportArgs),
    /// Write a small inference copy of a checkpoint (chosen tensor groups, f16 or f32).
    Export(ExportArgs),
    /// Linear probe of a policy checkpoint's frozen encoder: distance to the nearest obstacle and pedestrian.
    Probe(ProbeArgs),
}

/// `selfi export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Checkpoint to read (e.g. `runs/sacson/latest.safetensors`).
    pub checkpoint: PathBuf,
    /// File to write (atomically; must differ from the input).
    pub out: PathBuf,
    /// Tensor groups to keep, comma-separated (default: `encoder,actor`, the
    /// inference policy; optimizer state is dropped).
    #[arg(long, default_value = "encoder,actor", value_delimiter = ',')]
    pub groups: Vec<String>,
    /// Store half-precision values (half the size; read back as f32).
    #[arg(long)]
    pub f16: bool,
}

/// `selfi pretrain`.
#[derive(Debug, Args)]
pub struct PretrainArgs {
    /// `pednet`, `sacson`, `pose-only` or `td3bc`.
    #[arg(long)]
    pub method: String,
    /// Dataset directory (written by `selfi collect`).
    #[arg(long)]
    pub data: PathBuf,
    /// Checkpoint directory (latest.safetensors, config.json, loss.csv, loss.svg).
    #[arg(long)]
    pub out: PathBuf,
    /// Total optimiser steps (default: 6000).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Samples per step (default: 32).
    #[arg(long)]
    pub batch: Option<usize>,
    /// Seed of weights and batches (default: 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Adam learning rate (default: 3e-4).
    #[arg(long)]
    pub lr: Option<f64>,
    /// Network preset `tiny`, `cpu` (default) or `paper`.
    #[arg(long)]
    pub preset: Option<String>,
    /// Frozen PedNet checkpoint for `sacson` (from `--method pednet`).
    #[arg(long)]
    pub pednet: Option<PathBuf>,
    /// Continue the run in `--out` bit-for-bit.
    #[arg(long)]
    pub resume: bool,
    /// TOML file with a full or partial `PretrainConfig`; flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Arguments shared by commands that run a scenario.
#[derive(Debug, Args, Clone)]
pub struct RunArgs {
    /// Built-in scenario (`env1`, `env2`, `env3`) or a path to a TOML/JSON file.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Episode seed (pedestrians, sensor noise, object placement jitter).
    #[arg(long)]
    pub seed: Option<u64>,
    /// TOML file with a full or partial configuration; flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Small-obstacle set: `train`, `unseen` (evaluation default) or `none`.
    #[arg(long)]
    pub obstacles: Option<String>,
    /// Camera preset: `tiny` (H = 16), `cpu` (H = 64, default) or `paper` (H = 128).
    #[arg(long)]
    pub preset: Option<String>,
}

/// `selfi demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output directory (default: `runs/demo`; replaced if it exists).
    #[arg(long, default_value = "runs/demo")]
    pub out: PathBuf,
    /// Seed of every stage (collection, training episode, evaluation episodes).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Run every stage: collect the default dataset, pre-train PedNet and
    /// SACSoN (about an hour on 2 cores), instead of starting from the
    /// shipped PedNet + SACSoN checkpoints.
    #[arg(long)]
    pub from_scratch: bool,
    /// Directory of the shipped checkpoints (default: `assets/demo` of this
    /// source tree).
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// SELFI online training laps on env1 (default: 15, the paper's; about
    /// 25 s each on 2 cores).
    #[arg(long, default_value_t = 15)]
    pub train_laps: usize,
    /// Evaluation laps before and after (default: 3).
    #[arg(long, default_value_t = 3)]
    pub eval_laps: usize,
}

/// `selfi eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Controller: `sampling` (the paper's sampling-based motion planner, `*`).
    #[arg(long)]
    pub controller: Option<String>,
    /// Number of evaluation laps.
    #[arg(long)]
    pub laps: Option<usize>,
    /// Output run directory (must not exist unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an existing run directory.
    #[arg(long)]
    pub force: bool,
    /// Skip the counterfactual run without the robot (no pedestrian-disturbance metric).
    #[arg(long)]
    pub no_counterfactual: bool,
}

/// `selfi score`.
#[derive(Debug, Args)]
pub struct ScoreArgs {
    /// Run directory written by `selfi eval` (or its trajectory.jsonl).
    pub run: PathBuf,
}

/// `selfi render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// `selfi bench-sim`.
#[derive(Debug, Args)]
pub struct BenchSimArgs {
    /// Scenario to step (default: env1).
    #[arg(long, default_value = "env1")]
    pub scenario: String,
    /// Control steps per measurement.
    #[arg(long, default_value_t = 3000)]
    pub steps: usize,
    /// Number of pedestrians (added to the scenario's if it has fewer).
    #[arg(long, default_value_t = 20)]
    pub pedestrians: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the report as JSON here as well.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// `selfi collect`.
#[derive(Debug, Args)]
pub struct CollectArgs {
    /// Size preset: `tiny` (tests, H = 16), `default` (about 3 h of robot
    /// time, H = 64) or `large` (50 h) (default: `default`).
    #[arg(long)]
    pub preset: Option<String>,
    /// TOML file with a full collection configuration (instead of --preset).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Collection seed (default: the preset's, `0`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Total steps of the dataset (default: the preset's).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Dataset directory: created, or resumed if it holds a dataset of the
    /// same configuration; any other non-empty directory is refused.
    #[arg(long)]
    pub out: PathBuf,
}

/// `selfi probe`.
#[derive(Debug, Args)]
pub struct ProbeArgs {
    /// Policy checkpoint whose encoder is probed (e.g. `runs/sacson/latest.safetensors`).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Dataset directory (written by `selfi collect`).
    #[arg(long)]
    pub data: PathBuf,
    /// Also write the report as JSON to this file (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Probe at most this many rows, evenly spaced over the dataset (default: all).
    #[arg(long)]
    pub rows: Option<std::num::NonZeroUsize>,
}

/// `selfi train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Built-in scenario (`env1`, `env2`, `env3`) or a path to a TOML/JSON file (default: env1).
    #[arg(long)]
    pub scenario: Option<String>,
    /// `selfi` (default), `sacson-ft` (SACSoN fine-tuning as the paper describes it: 76 online transitions, an actor step every update) or `sacson-ft-matched` (SELFI's 38 + 38 batches and actor-step rate); the TD3 baselines `td3`, `fastrlap`, `residual-rl`, `residual-rl-sacson` (docs/baselines.md).
    #[arg(long)]
    pub method: Option<String>,
    /// Policy checkpoint to start from (the SACSoN policy from `selfi pretrain --method sacson`; for `td3` and `fastrlap` the `--method td3bc` checkpoint, for `residual-rl` the `pose-only` base policy, for `residual-rl-sacson` the SACSoN one).
    #[arg(long)]
    pub init: PathBuf,
    /// PedNet checkpoint for J's pedestrian term (from `selfi pretrain --method pednet`).
    #[arg(long)]
    pub pednet: Option<PathBuf>,
    /// HuRoN-sim dataset for the offline half of each batch (default: online data only).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Training laps (default: 15).
    #[arg(long)]
    pub laps: Option<usize>,
    /// Run seed: episode, exploration noise, batches, critic initialisation (default: 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run directory (must be new or empty unless --resume).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in --out from its checkpoint, bit-for-bit.
    #[arg(long)]
    pub resume: bool,
    /// TOML file with a full or partial `OnlineConfig`; flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Camera preset `tiny`, `cpu` or `paper` (default: the one matching the policy).
    #[arg(long)]
    pub preset: Option<String>,
    /// Evaluation laps after training (default: 5).
    #[arg(long)]
    pub eval_laps: Option<usize>,
    /// Skip the counterfactual crowd of the evaluation (no pedestrian-disturbance metric).
    #[arg(long)]
    pub no_counterfactual: bool,
    /// `in-process` (default: both roles in this process) or `zenoh`: `selfi learner` and `selfi robot` as child processes in lock step over loopback (no evaluation laps).
    #[arg(long, default_value = "in-process")]
    pub transport: String,
    /// With `--transport zenoh`: the fleet's security file (docs/security.md); learner and robot 0 talk over mutual TLS with access control.
    #[arg(long)]
    pub security: Option<PathBuf>,
}

/// Where a networked command joins the Zenoh network.
#[derive(Debug, Args, Clone)]
pub struct NetworkArgs {
    /// Fleet name: a-z, 0-9, `-`, `_` (namespaces every key, so fleets can share a network).
    #[arg(long)]
    pub fleet: String,
    /// `peer` (default: learner and robots talk directly) or `client` (through a Zenoh router at --connect).
    #[arg(long, default_value = "peer")]
    pub mode: String,
    /// Multicast scouting on the local network (default: off; explicit endpoints only).
    #[arg(long)]
    pub multicast_scouting: bool,
    /// The fleet's security file (TOML; docs/security.md): mutual TLS with a certificate per robot and access control, endpoints `tls/<host>:<port>` (default: none, plain TCP).
    #[arg(long)]
    pub security: Option<PathBuf>,
}

/// `selfi learner`.
#[derive(Debug, Args)]
pub struct LearnerArgs {
    #[command(flatten)]
    pub network: NetworkArgs,
    /// Endpoint to listen on for robots, `tcp/<host>:<port>` (repeatable; default `tcp/127.0.0.1:7447` in peer mode).
    #[arg(long)]
    pub listen: Vec<String>,
    /// Endpoint to connect to: a router (client mode) or another peer (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// Robots in the fleet: the run ends when this many have finished (default: 1).
    #[arg(long, default_value_t = std::num::NonZeroUsize::MIN)]
    pub robots: std::num::NonZeroUsize,
    /// Lock step: take transitions in (robot id, sequence) order at fixed points, bit-for-bit reproducible (robots need --lock-step too).
    #[arg(long)]
    pub lock_step: bool,
    /// `selfi` (default), `sacson-ft` or `sacson-ft-matched` (as `selfi train`).
    #[arg(long)]
    pub method: Option<String>,
    /// Policy checkpoint to start from (the SACSoN policy from `selfi pretrain --method sacson`).
    #[arg(long)]
    pub init: PathBuf,
    /// PedNet checkpoint for J's pedestrian term (from `selfi pretrain --method pednet`).
    #[arg(long)]
    pub pednet: Option<PathBuf>,
    /// HuRoN-sim dataset for the offline half of each batch (default: online data only).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Seed of the batches and the critic initialisation (default: 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run directory (must be new or empty, unless --resume).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the learner whose checkpoint is in --out (after a crash or `kill -9`; same flags and config); its robots carry on and send again what it lacks.
    #[arg(long)]
    pub resume: bool,
    /// TOML file with a full or partial `OnlineConfig` (schedule, method); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// `selfi robot`.
#[derive(Debug, Args)]
pub struct RobotArgs {
    #[command(flatten)]
    pub network: NetworkArgs,
    /// The learner's endpoint (or a router's), `tcp/<host>:<port>` (repeatable; default `tcp/127.0.0.1:7447`).
    #[arg(long)]
    pub connect: Vec<String>,
    /// This robot's id in the fleet (0 to 4294967295, unique in the fleet).
    #[arg(long)]
    pub robot_id: u32,
    /// Built-in scenario (`env1`, `env2`, `env3`) or a path to a TOML/JSON file (default: env1).
    #[arg(long)]
    pub scenario: Option<String>,
    /// Seed of this robot's episode and exploration noise (default: 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Policy checkpoint the robot starts with (frozen encoder + initial actor; the learner's --init).
    #[arg(long)]
    pub init: PathBuf,
    /// The learner's method (default: `selfi`): the TD3-family baselines start the robot with the method's own actor (give the robot the learner's --seed to start with exactly its actor).
    #[arg(long)]
    pub method: Option<String>,
    /// Training laps (default: 15).
    #[arg(long)]
    pub laps: Option<usize>,
    /// Run directory (must be new or empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Lock step: wait at every step for the learner's schedule (the learner needs --lock-step too).
    #[arg(long)]
    pub lock_step: bool,
    /// How long to wait for the learner to appear before giving up (s; default: 120).
    #[arg(long, default_value_t = 120.0)]
    pub wait_for_learner: f32,
    /// Directory of the crash-safe spool of transitions not yet durable at the learner (default: `<out>/spool`; a restarted robot given the same spool sends what it held).
    #[arg(long)]
    pub spool: Option<PathBuf>,
    /// Most megabytes the spool keeps; past it the oldest transitions are dropped and counted (default: 512).
    #[arg(long, default_value_t = 512)]
    pub spool_max_mb: u64,
    /// After the last lap, how long to wait for the learner to have every transition (s; default: 120).
    #[arg(long, default_value_t = 120.0)]
    pub deliver_timeout: f32,
    /// Drive in wall-clock time at this many control steps per second, like a real robot (3 Hz in the paper; default: as fast as the machine allows).
    #[arg(long)]
    pub rate_hz: Option<f32>,
    /// TOML file with a full or partial `OnlineConfig` (schedule, episode, robot); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Camera preset `tiny`, `cpu` or `paper` (default: the one matching the policy).
    #[arg(long)]
    pub preset: Option<String>,
}

/// `selfi grid`.
#[derive(Debug, Args)]
pub struct GridArgs {
    /// Grid file (TOML: name, seeds, scenarios, laps, init/pednet/data, [[methods]]; see `grids/table1.toml`).
    pub grid: PathBuf,
    /// Grid directory: new, empty, or one this grid was started in (then finished cells are skipped and killed ones resumed).
    #[arg(long)]
    pub out: PathBuf,
    /// Cells run at the same time (default: 2).
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Print the command of every cell still to run, and run nothing.
    #[arg(long)]
    pub dry_run: bool,
}

/// `selfi report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Grid directory written by `selfi grid`.
    pub grid_dir: PathBuf,
    /// Where to write the report (default: GRID_DIR/report).
    #[arg(long)]
    pub out: Option<PathBuf>,
}
