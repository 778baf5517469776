//! `selfi learner` and `selfi robot` as separate processes over Zenoh on
//! loopback (tiny preset, 20 s of robot time each): in lock step, one robot
//! and its learner produce the in-process run of the same seed bit for bit
//! (trajectory, replay buffer, update log, final actor), started by hand or
//! by `selfi train --transport zenoh`; three free-running
//! robots and one learner complete with no transition lost; bad fleet names
//! and endpoints are refused before anything runs.
//!
//! Every test takes its own free port (bound to port 0, then released), so
//! the tests run in parallel.

use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

mod fleet_support;

use fleet_support::{free_endpoint, selfi, tiny_checkpoint, tmp};

/// The longest any process of these tests may run.
const DEADLINE: Duration = Duration::from_secs(240);

/// `selfi train`'s tiny run (tests/train_cli.rs): 20 s of training (60
/// steps), 16 updates, weights every 4.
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

[evaluation]
max_time = 8.0
"#;

struct Fixture {
    dir: PathBuf,
    init: PathBuf,
    cfg: PathBuf,
}

fn fixture(name: &str) -> Fixture {
    let dir = tmp("fleet-cli", name);
    let init = dir.join("sacson.safetensors");
    tiny_checkpoint(&init);
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY_RUN).unwrap();
    Fixture { dir, init, cfg }
}

fn learner(f: &Fixture, fleet: &str, endpoint: &str, out: &Path, extra: &[&str]) -> Child {
    selfi()
        .args([
            "learner", "--fleet", fleet, "--listen", endpoint, "--seed", "1",
        ])
        .arg("--init")
        .arg(&f.init)
        .arg("--config")
        .arg(&f.cfg)
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn robot(
    f: &Fixture,
    fleet: &str,
    endpoint: &str,
    id: u32,
    seed: u64,
    out: &Path,
    extra: &[&str],
) -> Child {
    selfi()
        .args([
            "robot",
            "--fleet",
            fleet,
            "--connect",
            endpoint,
            "--scenario",
            "env1",
        ])
        .args(["--robot-id", &id.to_string(), "--seed", &seed.to_string()])
        .arg("--init")
        .arg(&f.init)
        .arg("--config")
        .arg(&f.cfg)
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits for every child (killing all of them past [`DEADLINE`]) and
/// asserts that each succeeded.
fn wait_all(children: Vec<(&str, Child)>) -> Vec<Output> {
    let start = Instant::now();
    let mut children: Vec<(&str, Option<Child>)> =
        children.into_iter().map(|(n, c)| (n, Some(c))).collect();
    loop {
        let mut running = 0;
        for (_, c) in &mut children {
            if c.as_mut().is_some_and(|c| c.try_wait().unwrap().is_none()) {
                running += 1;
            }
        }
        if running == 0 {
            break;
        }
        if start.elapsed() > DEADLINE {
            for (_, c) in &mut children {
                let _ = c.as_mut().unwrap().kill();
            }
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    children
        .into_iter()
        .map(|(name, c)| {
            let o = c.unwrap().wait_with_output().unwrap();
            assert!(
                o.status.success(),
                "{name} failed ({}):\n{}",
                o.status,
                String::from_utf8_lossy(&o.stderr)
            );
            o
        })
        .collect()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A safetensors file's tensors whose name starts with `prefix` (name,
/// shape, bytes), sorted by name.
fn tensors(path: &Path, prefix: &str) -> Vec<(String, Vec<usize>, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut out: Vec<_> = st
        .tensors()
        .into_iter()
        .filter(|(name, _)| name.starts_with(prefix))
        .map(|(name, view)| (name, view.shape().to_vec(), view.data().to_vec()))
        .collect();
    out.sort();
    out
}

/// A safetensors file's `__metadata__` (its JSON key order is not fixed).
fn metadata(path: &Path) -> std::collections::HashMap<String, String> {
    let bytes = std::fs::read(path).unwrap();
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    meta.metadata().clone().unwrap_or_default()
}

/// The replay file of the in-process run's last checkpoint.
fn last_replay(run: &Path) -> PathBuf {
    std::fs::read_dir(run)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("replay-"))
        })
        .expect("a replay file")
}

#[test]
fn lock_step_over_zenoh_equals_the_in_process_run() {
    let f = fixture("lock-step");
    let in_process = f.dir.join("in-process");
    let o = selfi()
        .args([
            "train",
            "--scenario",
            "env1",
            "--method",
            "selfi",
            "--seed",
            "1",
        ])
        .args(["--eval-laps", "1", "--no-counterfactual", "--init"])
        .arg(&f.init)
        .arg("--config")
        .arg(&f.cfg)
        .arg("--out")
        .arg(&in_process)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let endpoint = free_endpoint();
    let (l_out, r_out) = (f.dir.join("learner"), f.dir.join("robot"));
    let l = learner(&f, "lockstep", &endpoint, &l_out, &["--lock-step"]);
    let r = robot(&f, "lockstep", &endpoint, 0, 1, &r_out, &["--lock-step"]);
    let outputs = wait_all(vec![("learner", l), ("robot", r)]);
    let learner_stdout = String::from_utf8_lossy(&outputs[0].stdout);
    assert!(learner_stdout.contains("16 updates"), "{learner_stdout}");

    let read = |p: PathBuf| std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert!(
        read(r_out.join("trajectory.jsonl")) == read(in_process.join("trajectory.jsonl")),
        "the robot drove differently"
    );
    let (ours, theirs) = (l_out.join("replay.safetensors"), last_replay(&in_process));
    let transitions = tensors(&ours, "");
    assert!(!transitions.is_empty());
    assert!(
        transitions == tensors(&theirs, ""),
        "the learner's transitions differ"
    );
    assert_eq!(metadata(&ours), metadata(&theirs));
    assert_eq!(
        String::from_utf8(read(l_out.join("updates.csv"))).unwrap(),
        String::from_utf8(read(in_process.join("updates.csv"))).unwrap()
    );
    let (ours, theirs) = (
        tensors(&l_out.join("policy.safetensors"), "actor"),
        tensors(&in_process.join("policy.safetensors"), "actor"),
    );
    assert!(!ours.is_empty());
    assert!(ours == theirs, "the final actors differ");
    let swaps = |p: &Path| json(p)["swaps"].clone();
    assert_eq!(
        swaps(&r_out.join("robot.json")),
        swaps(&in_process.join("report.json"))
    );
    let l_report = json(&l_out.join("learner.json"));
    assert_eq!(l_report["link"]["dropped"], 0);
    assert_eq!(l_report["mode"], "lock-step");

    // One command: `selfi train --transport zenoh` starts both as children.
    let one = f.dir.join("one-command");
    let o = selfi()
        .args(["train", "--transport", "zenoh", "--scenario", "env1"])
        .args(["--method", "selfi", "--seed", "1", "--init"])
        .arg(&f.init)
        .arg("--config")
        .arg(&f.cfg)
        .arg("--out")
        .arg(&one)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        read(one.join("robot/trajectory.jsonl")) == read(in_process.join("trajectory.jsonl")),
        "`train --transport zenoh` drove differently"
    );
    assert!(tensors(&one.join("learner/policy.safetensors"), "actor") == theirs);
    let _ = std::fs::remove_dir_all(&f.dir);
}

#[test]
fn three_free_running_robots_and_a_learner_complete_without_loss() {
    let f = fixture("three");
    let endpoint = free_endpoint();
    let l_out = f.dir.join("learner");
    let mut children = vec![(
        "learner",
        learner(&f, "three", &endpoint, &l_out, &["--robots", "3"]),
    )];
    let names = ["robot 0", "robot 1", "robot 2"];
    for (id, name) in names.iter().enumerate() {
        let out = f.dir.join(format!("robot-{id}"));
        children.push((
            name,
            robot(&f, "three", &endpoint, id as u32, 10 + id as u64, &out, &[]),
        ));
    }
    wait_all(children);

    let l_report = json(&l_out.join("learner.json"));
    assert_eq!(l_report["mode"], "free-running");
    let robots = l_report["robots"].as_object().unwrap();
    assert_eq!(robots.len(), 3, "{l_report}");
    let mut sent = 0;
    let mut steps = 0;
    for id in 0..3 {
        let r = json(&f.dir.join(format!("robot-{id}/robot.json")));
        assert_eq!(r["robot_id"], id);
        assert!(f.dir.join(format!("robot-{id}/laps.csv")).is_file());
        sent += r["robot"]["transitions_sent"].as_u64().unwrap();
        steps += r["steps"].as_u64().unwrap();
        assert_eq!(robots[&id.to_string()], r["steps"], "{l_report}");
    }
    assert_eq!(
        l_report["online_transitions"], sent,
        "transitions lost or duplicated"
    );
    assert_eq!(l_report["fleet_steps"], steps);
    assert_eq!(l_report["link"]["dropped"], 0);
    // The schedule counts the fleet's steps: 1 update per 3 after 12.
    assert_eq!(l_report["updates"], (steps - 12) / 3, "{l_report}");
    let _ = std::fs::remove_dir_all(&f.dir);
}

#[test]
fn bad_fleet_names_and_endpoints_are_refused_before_anything_runs() {
    let f = fixture("bad");
    let out = f.dir.join("out");
    for (args, says) in [
        (
            vec!["learner", "--fleet", "Lab 1", "--listen", "tcp/127.0.0.1:0"],
            "--fleet `Lab 1`",
        ),
        (
            vec![
                "learner",
                "--fleet",
                "lab",
                "--listen",
                "udp/127.0.0.1:7447",
            ],
            "transport `udp` is not built in",
        ),
        (
            vec!["learner", "--fleet", "lab", "--mode", "router"],
            "--mode",
        ),
        (
            vec![
                "robot",
                "--fleet",
                "lab",
                "--robot-id",
                "1",
                "--connect",
                "tcp/127.0.0.1",
            ],
            "port is missing",
        ),
        (
            vec!["robot", "--fleet", "lab", "--robot-id", "-1"],
            "--robot-id",
        ),
    ] {
        let o = selfi()
            .args(&args)
            .arg("--init")
            .arg(&f.init)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote its run directory");
    }
    let _ = std::fs::remove_dir_all(&f.dir);
}
