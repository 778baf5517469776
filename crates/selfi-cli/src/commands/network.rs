//! What `selfi learner` and `selfi robot` share: the fleet name, the Zenoh
//! endpoints and the fleet's security file (`--security`: mutual TLS and
//! access control, docs/security.md), checked before anything runs, and a
//! status line.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use selfi_transport::{
    Endpoint, FleetName, FleetSecurity, SessionMode, SessionSecurity, ZenohOptions,
};

use crate::cli::NetworkArgs;

/// Where the learner listens by default, and robots connect.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// `--fleet`, checked.
pub fn fleet_name(args: &NetworkArgs) -> Result<FleetName> {
    FleetName::new(args.fleet.as_str()).with_context(|| format!("--fleet `{}`", args.fleet))
}

fn endpoints(flag: &str, values: &[String]) -> Result<Vec<Endpoint>> {
    values
        .iter()
        .map(|v| v.parse::<Endpoint>().with_context(|| format!("--{flag}")))
        .collect()
}

/// Which part of the fleet a networked command plays: what its
/// `--security` file gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `selfi learner`.
    Learner,
    /// `selfi robot --robot-id ID`.
    Robot(u32),
}

/// `role`'s session security from `--security` (none without it).
fn session_security(args: &NetworkArgs, role: Role) -> Result<Option<SessionSecurity>> {
    let Some(path) = &args.security else {
        return Ok(None);
    };
    let fleet = FleetSecurity::load(path).context("--security")?;
    let session = match role {
        Role::Learner => fleet.learner_session(),
        Role::Robot(id) => fleet.robot_session(id),
    };
    Ok(Some(session.context("--security")?))
}

/// The Zenoh options of `--mode`, `--listen`, `--connect`,
/// `--multicast-scouting` and `--security` for `role`; in peer mode an
/// empty side gets `default_listen` or `default_connect` (as `tls/` with
/// `--security`).
pub fn zenoh_options(
    args: &NetworkArgs,
    role: Role,
    listen: &[String],
    connect: &[String],
    default_listen: Option<&str>,
    default_connect: Option<&str>,
) -> Result<ZenohOptions> {
    let mode: SessionMode = args.mode.parse().context("--mode")?;
    let mut security = session_security(args, role)?;
    if mode == SessionMode::Client
        && let Some(s) = security.take()
    {
        eprintln!(
            "--mode client: mutual TLS to the router only; the access-control rules belong in \
             the router's config (docs/security.md)"
        );
        security = Some(s.without_access_control());
    }
    let default = |d: &str| -> Result<Endpoint> {
        let e: Endpoint = d.parse()?;
        Ok(match security {
            Some(_) => Endpoint::tls(e.host(), e.port())?,
            None => e,
        })
    };
    let mut listen = endpoints("listen", listen)?;
    let mut connect = endpoints("connect", connect)?;
    if mode == SessionMode::Peer
        && listen.is_empty()
        && let Some(d) = default_listen
    {
        listen.push(default(d)?);
    }
    if connect.is_empty()
        && let Some(d) = default_connect
    {
        connect.push(default(d)?);
    }
    let options = ZenohOptions {
        mode,
        listen,
        connect,
        multicast_scouting: args.multicast_scouting,
        security,
        ..ZenohOptions::default()
    };
    options.validate().context("--mode/--listen/--connect")?;
    Ok(options)
}

/// A one-line status: a spinner on a terminal, a plain line every 10 s
/// (and at each `force`) otherwise.
pub struct StatusLine {
    bar: Option<ProgressBar>,
    last_print: Option<Instant>,
    started: Instant,
}

impl StatusLine {
    /// A status line starting with `message`.
    pub fn new(message: &str) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new_spinner();
            bar.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg}")
                    .expect("valid template"),
            );
            bar.enable_steady_tick(Duration::from_millis(200));
            bar.set_message(message.to_string());
            bar
        });
        let line = Self {
            bar,
            last_print: None,
            started: Instant::now(),
        };
        if line.bar.is_none() {
            eprintln!("[{:>6.0} s] {message}", 0.0);
        }
        line
    }

    /// Shows `message` (built only when it will be shown).
    pub fn update(&mut self, force: bool, message: impl FnOnce() -> String) {
        match &self.bar {
            Some(bar) => bar.set_message(message()),
            None => {
                if force
                    || self
                        .last_print
                        .is_none_or(|t| t.elapsed() >= Duration::from_secs(10))
                {
                    eprintln!(
                        "[{:>6.0} s] {}",
                        self.started.elapsed().as_secs_f64(),
                        message()
                    );
                    self.last_print = Some(Instant::now());
                }
            }
        }
    }

    /// Removes the spinner.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
