//! Faults between `selfi learner` and `selfi robot` over Zenoh on loopback
//! (issue 12, fault injection; tiny preset): the learner killed with
//! SIGKILL in the middle of the run and started again with `--resume`,
//! while the robot drives on; the learner ends with every transition the
//! robot produced exactly once (its replay file's (episode, step) pairs are
//! the robot's steps, each once) and the robot reports nothing undelivered.
//! And a robot process killed with SIGKILL and started again on its spool:
//! the learner gets what the first process had spooled, once, then the new
//! process's transitions.

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

mod fleet_support;

use fleet_support::{free_endpoint, selfi, tiny_checkpoint, tmp};

const DEADLINE: Duration = Duration::from_secs(300);

/// 200 s of robot time (600 steps), a checkpoint every 60 fleet steps.
const RUN: &str = r#"
checkpoint_every_steps = 60
robot_timeout_s = 120.0

[robot]
sync_timeout_s = 120.0

[episode]
max_time = 200.0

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

fn learner(dir: &Path, endpoint: &str, out: &Path, resume: bool) -> Child {
    let mut c = selfi();
    c.args([
        "learner", "--fleet", "faults", "--listen", endpoint, "--seed", "1",
    ])
    .arg("--init")
    .arg(dir.join("sacson.safetensors"))
    .arg("--config")
    .arg(dir.join("run.toml"))
    .arg("--out")
    .arg(out)
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    if resume {
        c.arg("--resume");
    }
    c.spawn().unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn u64_column(st: &safetensors::SafeTensors<'_>, name: &str) -> Vec<u64> {
    st.tensor(name)
        .unwrap()
        .data()
        .chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn robot(dir: &Path, endpoint: &str, out: &Path, extra: &[&str]) -> Child {
    selfi()
        .args(["robot", "--fleet", "faults", "--connect", endpoint])
        .args(["--scenario", "env1", "--robot-id", "4", "--seed", "3"])
        .arg("--init")
        .arg(dir.join("sacson.safetensors"))
        .arg("--config")
        .arg(dir.join("run.toml"))
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A fresh directory with the tiny policy and [`RUN`].
fn setup(name: &str) -> PathBuf {
    let dir = tmp("fleet-faults", name);
    tiny_checkpoint(&dir.join("sacson.safetensors"));
    std::fs::write(dir.join("run.toml"), RUN).unwrap();
    dir
}

/// `(episode, step)` of every transition in a replay file, in buffer order.
fn replay_pairs(path: &Path) -> Vec<(u64, u64)> {
    let bytes = std::fs::read(path).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    u64_column(&st, "episode")
        .into_iter()
        .zip(u64_column(&st, "step"))
        .collect()
}

fn wait(mut child: Child, name: &str, start: Instant) -> std::process::Output {
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "{name} failed ({}):\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn a_learner_killed_with_sigkill_resumes_and_nothing_is_lost_or_duplicated() {
    let dir = setup("sigkill");
    let endpoint = free_endpoint();
    let (l_out, r_out) = (dir.join("learner"), dir.join("robot"));
    let start = Instant::now();

    let mut first = learner(&dir, &endpoint, &l_out, false);
    let robot = selfi()
        .args(["robot", "--fleet", "faults", "--connect", &endpoint])
        .args(["--scenario", "env1", "--robot-id", "4", "--seed", "3"])
        .arg("--init")
        .arg(dir.join("sacson.safetensors"))
        .arg("--config")
        .arg(dir.join("run.toml"))
        .arg("--out")
        .arg(&r_out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    // Kill the learner (SIGKILL) once it has written a checkpoint.
    let checkpoint = l_out.join("checkpoint.safetensors");
    while !checkpoint.is_file() {
        assert!(
            first.try_wait().unwrap().is_none(),
            "the learner ended before its first checkpoint"
        );
        assert!(start.elapsed() < DEADLINE, "no learner checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    first.kill().unwrap();
    let _ = first.wait();
    assert!(
        !l_out.join("learner.json").exists(),
        "the learner finished before it was killed: make the run longer"
    );
    // The robot drives on without it for a while.
    std::thread::sleep(Duration::from_secs(2));
    let second = learner(&dir, &endpoint, &l_out, true);
    wait(robot, "robot", start);
    wait(second, "resumed learner", start);

    let r = json(&r_out.join("robot.json"));
    let l = json(&l_out.join("learner.json"));
    assert_eq!(r["undelivered"], 0, "{r}");
    let sent = r["robot"]["transitions_sent"].as_u64().unwrap();
    assert!(sent > 100, "{r}");
    assert_eq!(l["online_transitions"], sent, "{l}");
    let bytes = std::fs::read(l_out.join("replay.safetensors")).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let pairs: Vec<(u64, u64)> = u64_column(&st, "episode")
        .into_iter()
        .zip(u64_column(&st, "step"))
        .collect();
    let mut unique = pairs.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), pairs.len(), "duplicated transitions");
    assert_eq!(pairs.len() as u64, sent, "lost transitions");
    let steps: Vec<u64> = pairs.iter().map(|p| p.1).collect();
    let mut sorted = steps.clone();
    sorted.sort_unstable();
    assert_eq!(steps, sorted, "the buffer is not in the robot's order");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_robot_killed_with_sigkill_and_restarted_on_its_spool_resends_it_once() {
    let dir = setup("robot-kill");
    let endpoint = free_endpoint();
    let (l_out, spool) = (dir.join("learner"), dir.join("spool"));
    let start = Instant::now();
    let learner = learner(&dir, &endpoint, &l_out, false);
    let spool_arg = spool.to_str().unwrap();
    let mut first = robot(
        &dir,
        &endpoint,
        &dir.join("robot-a"),
        &["--spool", spool_arg],
    );
    // Kill the first robot process once the learner has checkpointed some of it.
    while !l_out.join("checkpoint.safetensors").is_file() {
        assert!(
            first.try_wait().unwrap().is_none(),
            "the robot ended too soon"
        );
        assert!(start.elapsed() < DEADLINE, "no learner checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
    first.kill().unwrap();
    let _ = first.wait();
    assert!(
        !dir.join("robot-a/robot.json").exists(),
        "the robot finished before it was killed"
    );
    let second = robot(
        &dir,
        &endpoint,
        &dir.join("robot-b"),
        &["--spool", spool_arg],
    );
    wait(second, "restarted robot", start);
    wait(learner, "learner", start);

    let b = json(&dir.join("robot-b/robot.json"));
    assert_eq!(b["undelivered"], 0, "{b}");
    let sent_b = b["robot"]["transitions_sent"].as_u64().unwrap() as usize;
    let l = json(&l_out.join("learner.json"));
    let pairs = replay_pairs(&l_out.join("replay.safetensors"));
    assert_eq!(l["online_transitions"], pairs.len() as u64);
    assert!(
        pairs.len() > sent_b,
        "nothing of the first process reached the learner"
    );
    // The first process's transitions, then the second's: each part once,
    // in its robot's order (both start at step 0 of episode 0).
    let (a_part, b_part) = pairs.split_at(pairs.len() - sent_b);
    for (name, part) in [("first", a_part), ("second", b_part)] {
        let mut sorted = part.to_vec();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(
            sorted, part,
            "the {name} process's transitions are lost, repeated or reordered"
        );
    }
    assert_eq!(b_part.first().map(|p| p.1), Some(0));
    let _ = std::fs::remove_dir_all(&dir);
}
