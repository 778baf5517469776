//! `selfi`: the command line of SELFI-rs. Thin: it parses arguments into
//! typed configs, then calls the libraries.

mod cli;
mod commands;
mod config_file;
mod progress;

use clap::Parser;

fn main() {
    let cli = cli::Cli::parse();
    let filter = cli
        .log
        .clone()
        .or_else(|| std::env::var("RUST_LOG").ok())
        .unwrap_or_else(|| "info".to_string());
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::new(filter))
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
    let result = match cli.command {
        cli::Command::Demo(a) => commands::demo::run(a),
        cli::Command::Eval(a) => commands::eval::run(a),
        cli::Command::Score(a) => commands::score::run(a),
        cli::Command::Render(a) => commands::render::run(a),
        cli::Command::BenchSim(a) => commands::bench_sim::run(a),
        cli::Command::Collect(a) => commands::collect::run(a),
        cli::Command::Pretrain(a) => commands::pretrain::run(a),
        cli::Command::Train(a) => commands::train::run(a),
        cli::Command::Export(a) => commands::export::run(a),
        cli::Command::Probe(a) => commands::probe::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
