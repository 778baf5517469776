//! `selfi train`: bad input is refused naming the path or field and writes
//! nothing; a tiny run trains, evaluates and writes its run directory; a
//! finished run resumes straight to its evaluation; a used directory is
//! not overwritten.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig, cpu_device};

fn selfi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_selfi"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("selfi-train-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A tiny (H = 16) SACSoN-shaped policy checkpoint.
fn tiny_checkpoint(path: &Path) {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let policy = config.init_seeded(&cpu_device(), 5);
    policy.save(path, config.checkpoint_meta("sacson")).unwrap();
}

/// A short run: 20 s of training, one 8 s evaluation lap, no PedNet term.
const TINY_RUN: &str = r#"
checkpoint_every_steps = 30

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

/// `selfi train` of SELFI on env1, seed 1, one evaluation lap without the
/// counterfactual, from `init` with config `cfg` into `out`, then `extra`.
fn tiny_train(init: &Path, cfg: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = selfi();
    c.args([
        "train",
        "--scenario",
        "env1",
        "--method",
        "selfi",
        "--seed",
        "1",
    ])
    .args(["--eval-laps", "1", "--no-counterfactual", "--init"])
    .arg(init)
    .arg("--config")
    .arg(cfg)
    .arg("--out")
    .arg(out)
    .args(extra);
    c
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_inputs_are_refused_naming_them_and_write_nothing() {
    let dir = tmp("bad");
    let out = dir.join("run");
    let o = selfi()
        .args(["train", "--init"])
        .arg(dir.join("missing.safetensors"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--init") && stderr(&o).contains("missing.safetensors"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "nothing may be written");

    let init = dir.join("sacson.safetensors");
    tiny_checkpoint(&init);
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "[schedule]\nupdatez = 3\n").unwrap();
    let o = selfi()
        .args(["train", "--init"])
        .arg(&init)
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("updatez") && stderr(&o).contains("c.toml"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());

    let o = selfi()
        .args(["train", "--method", "td3", "--init"])
        .arg(&init)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--method") && stderr(&o).contains("td3"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tiny_run_trains_evaluates_and_resumes_when_finished() {
    let dir = tmp("run");
    let init = dir.join("sacson.safetensors");
    tiny_checkpoint(&init);
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY_RUN).unwrap();
    let out = dir.join("run");
    let train = |extra: &[&str]| tiny_train(&init, &cfg, &out, extra).output().unwrap();
    let o = train(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(stdout.contains("# resolved configuration"), "{stdout}");
    assert!(
        stdout.contains("interventions per training lap:"),
        "{stdout}"
    );
    assert!(
        stderr(&o).contains("`tiny` camera preset"),
        "{}",
        stderr(&o)
    );
    for f in [
        "config.toml",
        "trajectory.jsonl",
        "laps.csv",
        "summary.json",
        "updates.csv",
        "interventions.svg",
        "checkpoint.safetensors",
        "policy.safetensors",
        "report.json",
        "eval/laps.csv",
        "eval/summary.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["steps"], 60);
    assert_eq!(report["updates"], 16, "(60 - 12) / 3 updates");
    // The resolved config was saved and reads back.
    let saved = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(saved.contains("seed = 1"), "{saved}");
    // The final policy is an ordinary checkpoint for `selfi eval`.
    let policy = selfi_learn::Checkpoint::read(&out.join("policy.safetensors")).unwrap();
    assert_eq!(policy.meta().method, "selfi");

    let row = |s: &str| {
        s.lines()
            .find(|l| l.starts_with("| env1"))
            .map(str::to_owned)
    };
    let again = train(&["--resume"]);
    assert!(again.status.success(), "{}", stderr(&again));
    let again_out = String::from_utf8_lossy(&again.stdout).into_owned();
    assert!(
        again_out.contains("resumed from robot step 60"),
        "{again_out}"
    );
    assert_eq!(row(&again_out), row(&stdout));
    assert!(row(&stdout).is_some());

    let refused = train(&[]);
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains("--resume"),
        "{}",
        stderr(&refused)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn eval_takes_the_camera_preset_from_the_checkpoint() {
    let dir = tmp("eval-preset");
    std::fs::create_dir_all(&dir).unwrap();
    let init = dir.join("tiny.safetensors");
    tiny_checkpoint(&init);
    let out = dir.join("run");
    let o = selfi()
        .args(["eval", "--laps", "1", "--no-counterfactual", "--controller"])
        .arg(format!("checkpoint:{}", init.display()))
        .arg("--out")
        .arg(&out)
        .args(["--config"])
        .arg({
            let cfg = dir.join("short.toml");
            std::fs::write(&cfg, "[episode]\nmax_time = 8.0\n").unwrap();
            cfg
        })
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("`tiny` camera preset"),
        "{}",
        stderr(&o)
    );
    let saved = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(saved.contains("size = 16"), "{saved}");
    // An explicit, different preset is still refused, naming both sizes.
    let o = selfi()
        .args(["eval", "--laps", "1", "--preset", "cpu", "--controller"])
        .arg(format!("checkpoint:{}", init.display()))
        .arg("--out")
        .arg(dir.join("refused"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("16x16"), "{}", stderr(&o));
    assert!(!dir.join("refused").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ctrl_c_during_train_checkpoints_exits_130_and_resumes() {
    let dir = tmp("sigint");
    let init = dir.join("sacson.safetensors");
    tiny_checkpoint(&init);
    let cfg = dir.join("long.toml");
    // Long enough that the signal lands mid-run.
    std::fs::write(
        &cfg,
        TINY_RUN.replace("max_time = 20.0", "max_time = 600.0"),
    )
    .unwrap();
    let out = dir.join("run");
    let command = |extra: &[&str]| tiny_train(&init, &cfg, &out, extra);
    let mut child = command(&[])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Signal once the progress (plain lines on a pipe) shows the robot
    // driving with the learner updating: mid-run, long before its end.
    let (lines_tx, lines_rx) = std::sync::mpsc::channel::<String>();
    let pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        use std::io::BufRead;
        let mut all = String::new();
        for line in std::io::BufReader::new(pipe).lines().map_while(Result::ok) {
            all.push_str(&line);
            all.push('\n');
            let _ = lines_tx.send(line);
        }
        all
    });
    let started = std::time::Instant::now();
    loop {
        let line = lines_rx
            .recv_timeout(std::time::Duration::from_secs(300))
            .expect("the run printed no progress");
        if line.contains("training lap") && !line.contains(" 0 updates") {
            break;
        }
        assert!(started.elapsed().as_secs() < 300, "the run never started");
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    let err = reader.join().unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted: robot step"), "{err}");
    assert!(err.contains("--resume"), "{err}");
    assert!(out.join("checkpoint.safetensors").is_file());
    let state = selfi_learn::runtime::read_run_checkpoint(&out).unwrap();
    assert!(state.robot.steps > 12, "{}", state.robot.steps);
    assert!(!state.robot.finished);

    let resumed = command(&["--resume"]).output().unwrap();
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let text = String::from_utf8_lossy(&resumed.stdout).into_owned();
    assert!(
        text.contains(&format!("resumed from robot step {}", state.robot.steps)),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_td3_baseline_refuses_a_sacson_checkpoint_as_init_naming_what_it_is() {
    let dir = tmp("td3-init");
    let init = dir.join("sacson.safetensors");
    tiny_checkpoint(&init);
    let out = dir.join("run");
    let o = selfi()
        .args(["train", "--method", "td3", "--init"])
        .arg(&init)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("`sacson` checkpoint") && e.contains("selfi pretrain --method td3bc"),
        "{e}"
    );
    assert!(!out.exists(), "nothing may be written");
    let _ = std::fs::remove_dir_all(&dir);
}
