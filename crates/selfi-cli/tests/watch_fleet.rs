//! `scripts/watch_fleet.py`, the stock Python client of a fleet's Zenoh
//! network, against a real one: `selfi learner` and one `selfi robot` on
//! loopback (tiny preset, 20 s of robot time), the script joined as a third
//! peer. It must decode every status the Rust encoder wrote (checksum,
//! schema version and layout checked in Python), see both liveliness tokens,
//! and report step counts that only grow and end where the run's reports do.
//! Its offline `--self-test` (valid and damaged messages through the Python
//! decoder) runs first.
//!
//! Uses the interpreter in `SELFI_PYTHON`, else `python3`; skips (with the
//! reason printed) when it cannot import `zenoh` (`pip install
//! eclipse-zenoh==1.10.2`; `.ci/run` installs it in its venv).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

mod fleet_support;

use fleet_support::{free_endpoint, selfi, tiny_checkpoint, tmp};
use serde_json::Value;

/// The longest the networked run may take.
const DEADLINE: Duration = Duration::from_secs(180);

/// `tests/fleet_cli.rs`'s tiny run: 20 s of robot time (60 steps), an
/// update every 3 steps after 12, weights every 4 updates.
const TINY_RUN: &str = r#"
checkpoint_every_steps = 30
robot_timeout_s = 120.0

[robot]
sync_timeout_s = 120.0

[episode]
max_time = 20.0

[schedule]
updates = 1
per_robot_steps = 3
learning_starts = 12
publish_every = 4
weight_latency_steps = 2

[selfi]
online_batch = 8
offline_batch = 0

[selfi.objective]
pedestrian_weight = 0.0
"#;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn script() -> PathBuf {
    repo_root().join("scripts/watch_fleet.py")
}

/// The interpreter, or why there is none.
fn python() -> Result<String, String> {
    let python = std::env::var("SELFI_PYTHON").unwrap_or_else(|_| "python3".into());
    match Command::new(&python).args(["-c", "import zenoh"]).output() {
        Ok(o) if o.status.success() => Ok(python),
        Ok(o) => Err(format!(
            "`{python}` cannot import zenoh: {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
                .trim()
        )),
        Err(e) => Err(format!("cannot run `{python}`: {e}")),
    }
}

/// Kills a child still running when dropped (a failed assertion must not
/// leave a learner holding its port).
struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Reaped {
    /// Waits for the child to exit on its own, at most until `deadline`.
    fn wait_until(&mut self, name: &str, deadline: Instant) -> String {
        loop {
            if let Some(status) = self.0.try_wait().unwrap() {
                let mut err = String::new();
                if let Some(mut e) = self.0.stderr.take() {
                    let _ = std::io::Read::read_to_string(&mut e, &mut err);
                }
                assert!(status.success(), "{name} failed ({status}):\n{err}");
                return err;
            }
            assert!(
                Instant::now() < deadline,
                "{name} still running at the deadline"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn u64_of(event: &Value, field: &str) -> u64 {
    event[field]
        .as_u64()
        .unwrap_or_else(|| panic!("`{field}` in {event}"))
}

#[test]
fn watch_fleet_script_reads_a_live_fleet() {
    let python = match python() {
        Ok(p) => p,
        Err(why) => {
            println!("skipped: {why} (set SELFI_PYTHON to a Python with eclipse-zenoh==1.10.2)");
            return;
        }
    };
    let started = Instant::now();
    let o = Command::new(&python)
        .arg(script())
        .arg("--self-test")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "--self-test: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );

    let dir = tmp("watch-fleet", "run");
    let init = dir.join("sacson.safetensors");
    tiny_checkpoint(&init);
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY_RUN).unwrap();
    let (fleet, endpoint) = ("watched", free_endpoint());
    let deadline = Instant::now() + DEADLINE;

    let mut learner = Reaped(
        selfi()
            .args(["learner", "--fleet", fleet, "--listen", &endpoint])
            .arg("--init")
            .arg(&init)
            .arg("--config")
            .arg(&cfg)
            .arg("--out")
            .arg(dir.join("learner"))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut watcher = Reaped(
        Command::new(&python)
            .arg(script())
            .args(["--fleet", fleet, "--connect", &endpoint])
            .args(["--json", "--until-finished", "--duration", "170"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let (tx, rx) = mpsc::channel();
    let stdout = watcher.0.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let line = line.unwrap();
            let event: Value =
                serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: `{line}`"));
            if tx.send(event).is_err() {
                break;
            }
        }
    });
    // The robot starts once the script is connected to the learner (it has
    // seen the learner's liveliness token), so that it misses no status.
    let mut events = Vec::new();
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let event = rx
            .recv_timeout(left)
            .expect("the script never saw the learner's liveliness token");
        let is_learner = event["event"] == "alive" && event["who"] == "learner";
        events.push(event);
        if is_learner {
            break;
        }
    }
    let mut robot = Reaped(
        selfi()
            .args(["robot", "--fleet", fleet, "--connect", &endpoint])
            .args(["--robot-id", "0", "--scenario", "env1", "--seed", "3"])
            .arg("--init")
            .arg(&init)
            .arg("--config")
            .arg(&cfg)
            .arg("--out")
            .arg(dir.join("robot"))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    robot.wait_until("robot", deadline);
    learner.wait_until("learner", deadline);
    let err = watcher.wait_until("watch_fleet.py", deadline);
    reader.join().unwrap();
    events.extend(rx.try_iter());
    let elapsed = started.elapsed().as_secs_f64();

    let robot_report = json(&dir.join("robot/robot.json"));
    let learner_report = json(&dir.join("learner/learner.json"));
    let of = |kind: &str| -> Vec<&Value> { events.iter().filter(|e| e["event"] == kind).collect() };
    let robot_status = of("robot_status");
    let learner_status = of("learner_status");
    println!(
        "watch_fleet.py: {} robot and {} learner status messages, {elapsed:.1} s in all",
        robot_status.len(),
        learner_status.len()
    );

    assert!(
        of("alive")
            .iter()
            .any(|e| e["who"] == "robot" && e["robot_id"] == 0 && e["alive"] == true),
        "robot 0's liveliness token was not seen: {events:?}"
    );
    // The robot sends a status every step: the script saw them in order,
    // with steps and sequence numbers that grow, ending at the run's end.
    assert!(robot_status.len() >= 10, "{robot_status:?}");
    for pair in robot_status.windows(2) {
        assert!(u64_of(pair[1], "sequence") > u64_of(pair[0], "sequence"));
        assert!(
            u64_of(pair[1], "steps") >= u64_of(pair[0], "steps"),
            "{pair:?}"
        );
    }
    let last = robot_status.last().unwrap();
    assert_eq!(last["robot_id"], 0);
    assert_eq!(last["finished"], true, "{last}");
    assert_eq!(last["steps"], robot_report["steps"], "{robot_report}");
    assert!(u64_of(last, "steps") > u64_of(robot_status[0], "steps"));
    // The learner's status follows the robot's steps; its updates and
    // weights versions only grow and end where its report says.
    assert!(learner_status.len() >= 10, "{learner_status:?}");
    for pair in learner_status.windows(2) {
        for field in ["processed_steps", "updates", "latest_version"] {
            assert!(
                u64_of(pair[1], field) >= u64_of(pair[0], field),
                "{field}: {pair:?}"
            );
        }
    }
    let last = learner_status.last().unwrap();
    assert_eq!(
        last["updates"], learner_report["updates"],
        "{learner_report}"
    );
    assert!(u64_of(last, "updates") > 0, "{last}");
    assert!(u64_of(last, "latest_version") > 0, "{last}");
    assert!(u64_of(last, "processed_steps") <= u64_of(&robot_report, "steps"));

    let summary = events.last().unwrap();
    assert_eq!(summary["event"], "summary", "{summary}");
    assert_eq!(
        summary["dropped"],
        serde_json::json!({}),
        "the script refused messages the Rust encoder wrote: {err}"
    );
    assert_eq!(
        u64_of(summary, "received"),
        (robot_status.len() + learner_status.len()) as u64
    );
    let _ = std::fs::remove_dir_all(&dir);
}
