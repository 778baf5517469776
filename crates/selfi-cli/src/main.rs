//! `selfi`: the command line of SELFI-rs. Thin: it parses arguments into
//! typed configs, then calls the libraries.

mod cli;
mod commands;
mod config_file;
mod progress;

use clap::Parser;

/// The log filter without `--log` or RUST_LOG: ours at `info`, Zenoh's
/// session chatter only from `warn` up.
const DEFAULT_LOG: &str = "info,zenoh=warn,zenoh_transport=warn,zenoh_link_tcp=warn";

fn main() {
    let cli = cli::Cli::parse();
    let filter = cli
        .log
        .clone()
        .or_else(|| std::env::var("RUST_LOG").ok())
        .unwrap_or_else(|| DEFAULT_LOG.to_string());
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
        cli::Command::Learner(a) => commands::learner::run(a),
        cli::Command::Robot(a) => commands::robot::run(a),
        cli::Command::Grid(a) => commands::grid::run(a),
        cli::Command::Report(a) => commands::report::run(a),
        cli::Command::Export(a) => commands::export::run(a),
        cli::Command::Probe(a) => commands::probe::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {}", error_chain(&e));
        std::process::exit(1);
    }
}

/// The error and its causes joined by `: `, leaving out a cause whose text
/// the message before it already ends with (our error types print their
/// source, e.g. an I/O error after the path, and also expose it as the
/// source), a repeated prefix such as `invalid configuration`, and the
/// `invalid ... config` labels that each layer adds after the first one
/// (`invalid configuration (...): invalid online config: invalid config:
/// x` reads `invalid configuration (...): x`).
fn error_chain(e: &anyhow::Error) -> String {
    collapse_config_labels(&chain_text(e))
}

/// Whether `segment` is only a label like `invalid config`, `invalid online
/// config` or `invalid configuration (config file ...)`.
fn is_config_label(segment: &str) -> bool {
    let Some(rest) = segment.strip_prefix("invalid ") else {
        return false;
    };
    let words = rest.split_once(" (").map_or(rest, |(w, _)| w);
    let mut last = "";
    for w in words.split(' ') {
        if !matches!(w, "online" | "pretrain" | "config" | "configuration") {
            return false;
        }
        last = w;
    }
    matches!(last, "config" | "configuration")
}

fn collapse_config_labels(text: &str) -> String {
    let mut kept: Vec<&str> = Vec::new();
    for segment in text.split(": ") {
        if is_config_label(segment) && kept.last().is_some_and(|s| is_config_label(s)) {
            continue;
        }
        kept.push(segment);
    }
    kept.join(": ")
}

fn chain_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.ends_with(&text) {
            continue;
        }
        let text = match out.rsplit(": ").next() {
            Some(last) if !last.is_empty() => text
                .strip_prefix(last)
                .and_then(|rest| rest.strip_prefix(": "))
                .map_or(text.clone(), str::to_owned),
            _ => text,
        };
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::error_chain;

    /// Like the project's I/O errors: prints its source and exposes it.
    #[derive(Debug)]
    struct Io {
        path: String,
        source: std::io::Error,
    }

    impl std::fmt::Display for Io {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "{}: {}", self.path, self.source)
        }
    }

    impl std::error::Error for Io {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.source)
        }
    }

    #[test]
    fn a_cause_already_printed_is_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file (os error 2)");
        let e = anyhow::Error::new(Io {
            path: "/x.safetensors".into(),
            source: io,
        })
        .context("--controller checkpoint:/x.safetensors");
        assert_eq!(
            error_chain(&e),
            "--controller checkpoint:/x.safetensors: /x.safetensors: No such file (os error 2)"
        );
    }

    #[test]
    fn layered_config_labels_are_said_once() {
        let e = anyhow::anyhow!("invalid config: selfi.critic_learning_rate is -1")
            .context("invalid online config")
            .context("invalid configuration (config file t.toml with the command-line flags)");
        assert_eq!(
            error_chain(&e),
            "invalid configuration (config file t.toml with the command-line flags): \
             selfi.critic_learning_rate is -1"
        );
        // A label inside the message proper is left alone.
        let e = anyhow::anyhow!("field `x`: invalid config").context("reading a.toml");
        assert_eq!(error_chain(&e), "reading a.toml: field `x`: invalid config");
    }

    #[test]
    fn a_repeated_prefix_is_said_once() {
        let e = anyhow::anyhow!("invalid configuration: `seed`: must be finite")
            .context("invalid configuration");
        assert_eq!(
            error_chain(&e),
            "invalid configuration: `seed`: must be finite"
        );
    }
}
