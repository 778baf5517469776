//! `selfi train --transport zenoh`: the same training run as two child
//! processes, `selfi learner` and `selfi robot`, in lock step over Zenoh on
//! a free loopback port — one command for a networked run. It writes
//! `learner/` and `robot/` under `--out`; in lock step they hold the
//! in-process run's trajectory, replay buffer, update log and final actor.
//! The evaluation laps are not run here: evaluate `learner/policy.safetensors`
//! with `selfi eval --controller checkpoint:PATH`.

use std::net::TcpListener;
use std::path::Path;
use std::process::{Child, Command};
use std::time::Duration;

use anyhow::{Context, Result, bail};

use crate::cli::TrainArgs;

/// Runs `selfi train --transport zenoh`.
pub fn run(args: &TrainArgs) -> Result<()> {
    if args.resume {
        bail!("--resume: a run with --transport zenoh cannot resume yet");
    }
    if args.out.exists() && std::fs::read_dir(&args.out)?.next().is_some() {
        bail!(
            "run directory {} exists and is not empty: choose another --out",
            args.out.display()
        );
    }
    let port = TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .context("finding a free loopback port")?
        .port();
    // With --security, mutual TLS with access control (the learner's
    // certificate must name 127.0.0.1).
    let protocol = if args.security.is_some() {
        "tls"
    } else {
        "tcp"
    };
    let endpoint = format!("{protocol}/127.0.0.1:{port}");
    let fleet = format!("train-{}", std::process::id());
    let exe = std::env::current_exe().context("finding the selfi executable")?;

    let mut learner = Command::new(&exe);
    learner
        .args([
            "learner",
            "--fleet",
            &fleet,
            "--listen",
            &endpoint,
            "--lock-step",
        ])
        .arg("--out")
        .arg(args.out.join("learner"));
    let mut robot = Command::new(&exe);
    robot
        .args([
            "robot",
            "--fleet",
            &fleet,
            "--connect",
            &endpoint,
            "--lock-step",
        ])
        .args(["--robot-id", "0"])
        .arg("--out")
        .arg(args.out.join("robot"));
    for c in [&mut learner, &mut robot] {
        c.arg("--init").arg(&args.init);
        if let Some(seed) = args.seed {
            c.args(["--seed", &seed.to_string()]);
        }
        if let Some(cfg) = &args.config {
            c.arg("--config").arg(cfg);
        }
        if let Some(security) = &args.security {
            c.arg("--security").arg(security);
        }
    }
    if let Some(p) = &args.pednet {
        learner.arg("--pednet").arg(p);
    }
    if let Some(d) = &args.data {
        learner.arg("--data").arg(d);
    }
    if let Some(m) = &args.method {
        learner.args(["--method", m]);
        robot.args(["--method", m]);
    }
    if let Some(s) = &args.scenario {
        robot.args(["--scenario", s]);
    }
    if let Some(l) = args.laps {
        robot.args(["--laps", &l.to_string()]);
    }
    if let Some(p) = &args.preset {
        robot.args(["--preset", p]);
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    // The learner's status line goes to a log; the robot's bar to the terminal.
    let log = std::fs::File::create(args.out.join("learner.log"))
        .with_context(|| format!("creating {}", args.out.join("learner.log").display()))?;
    learner.stdout(log.try_clone()?).stderr(log);
    eprintln!(
        "learner and robot over Zenoh on {endpoint} (fleet `{fleet}`); the learner logs to {}",
        args.out.join("learner.log").display()
    );
    let learner = learner.spawn().context("starting `selfi learner`")?;
    let robot = robot.spawn().context("starting `selfi robot`")?;
    wait_both(learner, robot, &args.out)
}

/// Waits for both; if one fails, stops the other.
fn wait_both(mut learner: Child, mut robot: Child, out: &Path) -> Result<()> {
    let mut learner_status = None;
    let mut robot_status = None;
    loop {
        if learner_status.is_none() {
            learner_status = learner.try_wait()?;
        }
        if robot_status.is_none() {
            robot_status = robot.try_wait()?;
        }
        match (learner_status, robot_status) {
            (Some(l), Some(r)) => {
                if !l.success() {
                    bail!(
                        "`selfi learner` failed ({l}): see {}",
                        out.join("learner.log").display()
                    );
                }
                if !r.success() {
                    bail!("`selfi robot` failed ({r})");
                }
                println!(
                    "learner: {}, robot: {}; evaluate with `selfi eval --controller checkpoint:{}`",
                    out.join("learner").display(),
                    out.join("robot").display(),
                    out.join("learner/policy.safetensors").display()
                );
                return Ok(());
            }
            (Some(l), None) if !l.success() => {
                let _ = robot.kill();
            }
            (None, Some(r)) if !r.success() => {
                let _ = learner.kill();
            }
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}
