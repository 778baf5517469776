//! A careful, hostile user's set of bad inputs, run through the real binary:
//! every one must be refused with a non-zero exit that is not a crash
//! (no panic, no abort, no signal), with a message naming the file, flag or
//! field at fault, and with nothing written where the output would have
//! gone. The test prints a table (case, outcome, first line of the message)
//! and the counts `refused cleanly / unclear / crashed / silently accepted`;
//! it fails unless every case is refused cleanly.
//!
//! Kills, interrupts and full disks are covered where the behaviour lives:
//! `train_cli.rs` (Ctrl-C during `train`), `selfi-learn/tests/runtime_resume.rs`
//! (killed before the first checkpoint, a learner that cannot write its
//! checkpoint, an interrupted run resumed bit for bit, a diverging learner),
//! `selfi-learn/tests/nonfinite.rs` (diverging pre-training), and the resume
//! tests of `collect` and `pretrain`.

use std::path::{Path, PathBuf};
use std::process::Command;

use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig, cpu_device};

fn selfi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_selfi"))
}

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("selfi-hostile-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(path: &Path, text: impl AsRef<[u8]>) -> PathBuf {
    std::fs::write(path, text).unwrap();
    path.to_path_buf()
}

/// A scenario that parses and validates: a square room and a route.
const ROOM: &str = r#"
name = "room"
[[walls]]
points = [[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]]
closed = true
[route]
waypoints = [[3.0, 3.0], [17.0, 3.0], [17.0, 17.0], [3.0, 17.0], [3.0, 3.0]]
"#;

/// The files the cases start from, all valid.
struct Fixture {
    dir: PathBuf,
    policy: PathBuf,
    pednet: PathBuf,
    data: PathBuf,
    room: PathBuf,
}

impl Fixture {
    fn new(dir: PathBuf) -> Self {
        let policy = dir.join("policy.safetensors");
        let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
        config
            .init_seeded(&cpu_device(), 5)
            .save(&policy, config.checkpoint_meta("sacson"))
            .unwrap();
        let pednet =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo/pednet.safetensors");
        let data = dir.join("data");
        let o = selfi()
            .args(["collect", "--preset", "tiny", "--seed", "3", "--out"])
            .arg(&data)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let room = write(&dir.join("room.toml"), ROOM);
        Self {
            dir,
            policy,
            pednet,
            data,
            room,
        }
    }

    fn file(&self, name: &str, text: impl AsRef<[u8]>) -> PathBuf {
        write(&self.dir.join(name), text)
    }

    /// A copy of the dataset with `edit` applied to it.
    fn data_copy(&self, name: &str, edit: impl FnOnce(&Path)) -> PathBuf {
        let copy = self.dir.join(name);
        std::fs::create_dir_all(&copy).unwrap();
        for entry in std::fs::read_dir(&self.data).unwrap() {
            let entry = entry.unwrap();
            std::fs::copy(entry.path(), copy.join(entry.file_name())).unwrap();
        }
        edit(&copy);
        copy
    }

    /// The policy checkpoint with its bytes changed by `edit`.
    fn policy_copy(&self, name: &str, edit: impl FnOnce(&mut Vec<u8>)) -> PathBuf {
        let mut bytes = std::fs::read(&self.policy).unwrap();
        edit(&mut bytes);
        self.file(name, bytes)
    }
}

/// One bad input: the arguments (with `{out}` for the output path, which
/// must not exist afterwards), and what the message must name.
struct Case {
    name: String,
    args: Vec<String>,
    names: Vec<String>,
}

fn p(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Refused,
    Unclear,
    Crashed,
    Accepted,
}

fn cases(f: &Fixture) -> Vec<Case> {
    let policy = p(&f.policy);
    let pednet = p(&f.pednet);
    let data = p(&f.data);
    let room = p(&f.room);
    let scenario = |name: &str, text: &str| p(&f.file(name, text));
    let config = |name: &str, text: &str| p(&f.file(name, text));
    let eval_scenario = |file: String| -> Vec<String> {
        [
            "eval",
            "--preset",
            "tiny",
            "--laps",
            "1",
            "--scenario",
            &file,
            "--out",
            "{out}",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let train = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "train",
            "--scenario",
            "env1",
            "--init",
            &policy,
            "--pednet",
            &pednet,
            "--out",
            "{out}",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let pretrain = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = ["pretrain", "--preset", "tiny", "--out", "{out}"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let mut all = Vec::new();
    let mut add = |name: &str, args: Vec<String>, names: &[&str]| {
        all.push(Case {
            name: name.into(),
            args,
            names: names.iter().map(|s| s.to_string()).collect(),
        });
    };

    // --- scenario files (selfi eval --scenario FILE) ---
    let bad_radius = ROOM.replace(
        "[route]",
        "[[small_objects]]\nshape = { type = \"circle\", center = [5.0, 5.0], radius = -0.3 }\n[route]",
    );
    add(
        "scenario: negative radius",
        eval_scenario(scenario("s1.toml", &bad_radius)),
        &["s1.toml", "radius"],
    );
    add(
        "scenario: unterminated string",
        eval_scenario(scenario("s2.toml", "name = \"room\n[[walls]]\n")),
        &["s2.toml"],
    );
    add(
        "scenario: unknown field",
        eval_scenario(scenario(
            "s3.toml",
            &ROOM.replace("name = \"room\"", "name = \"room\"\nwallz = 3"),
        )),
        &["s3.toml", "wallz"],
    );
    add(
        "scenario: route of one point",
        eval_scenario(scenario(
            "s4.toml",
            &ROOM.replace(
                "waypoints = [[3.0, 3.0], [17.0, 3.0], [17.0, 17.0], [3.0, 17.0], [3.0, 3.0]]",
                "waypoints = [[3.0, 3.0]]",
            ),
        )),
        &["s4.toml", "route"],
    );
    add(
        "scenario: NaN coordinate",
        eval_scenario(scenario(
            "s5.toml",
            &ROOM.replace("[17.0, 3.0], [17.0, 17.0]", "[nan, 3.0], [17.0, 17.0]"),
        )),
        &["s5.toml", "route"],
    );
    add(
        "scenario: empty file",
        eval_scenario(scenario("s6.toml", "")),
        &["s6.toml"],
    );
    add(
        "scenario: not UTF-8",
        eval_scenario(p(&f.file("s7.toml", [0xff, 0xfe, 0x00, 0x41]))),
        &["s7.toml"],
    );
    add(
        "scenario: missing file",
        eval_scenario(p(&f.dir.join("nope.toml"))),
        &["nope.toml"],
    );
    let period = ROOM.replace(
        "closed = true",
        "closed = true\nappearance = { color = [200, 200, 200], accent = [10, 10, 10], pattern = \"stripes\", period = 0.0 }",
    );
    add(
        "scenario: appearance period 0",
        eval_scenario(scenario("s8.toml", &period)),
        &["s8.toml", "walls[0].appearance.period"],
    );
    let repeat =
        format!("{ROOM}\n[[pedestrians]]\nroute = [[4.0, 4.0], [4.0, 4.0], [10.0, 4.0]]\n");
    add(
        "scenario: pedestrian route repeats a point",
        eval_scenario(scenario("s9.toml", &repeat)),
        &["s9.toml", "pedestrians[0]"],
    );

    // --- run configs (selfi eval --config FILE) ---
    let eval_config = |file: String| -> Vec<String> {
        [
            "eval", "--preset", "tiny", "--config", &file, "--out", "{out}",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    add(
        "config: unknown field",
        eval_config(config("c1.toml", "[episode]\nlapz = 3\n")),
        &["c1.toml", "lapz"],
    );
    add(
        "config: zero laps",
        eval_config(config("c2.toml", "[episode]\nlaps = 0\n")),
        &["c2.toml", "laps"],
    );
    add(
        "config: a million laps",
        eval_config(config("c3.toml", "[episode]\nlaps = 1000000\n")),
        &["c3.toml", "laps"],
    );
    add(
        "config: negative max_time",
        eval_config(config("c4.toml", "[episode]\nmax_time = -1.0\n")),
        &["c4.toml", "max_time"],
    );
    add(
        "config: NaN max_time",
        eval_config(config("c5.toml", "[episode]\nmax_time = nan\n")),
        &["c5.toml", "max_time"],
    );
    add(
        "config: wrong type",
        eval_config(config("c6.toml", "seed = \"zero\"\n")),
        &["c6.toml", "seed"],
    );
    add(
        "config: not TOML",
        eval_config(config("c7.toml", "{{{{")),
        &["c7.toml"],
    );
    add(
        "config: missing file",
        eval_config(p(&f.dir.join("none.toml"))),
        &["none.toml"],
    );

    // --- eval flags ---
    add(
        "eval: unknown controller",
        vec![
            "eval".into(),
            "--preset".into(),
            "tiny".into(),
            "--controller".into(),
            "magic".into(),
            "--out".into(),
            "{out}".into(),
        ],
        &["magic"],
    );
    add(
        "eval: missing checkpoint controller",
        vec![
            "eval".into(),
            "--preset".into(),
            "tiny".into(),
            "--controller".into(),
            format!("checkpoint:{}", p(&f.dir.join("gone.safetensors"))),
            "--out".into(),
            "{out}".into(),
        ],
        &["gone.safetensors"],
    );
    add(
        "eval: a PedNet given as the policy",
        vec![
            "eval".into(),
            "--preset".into(),
            "tiny".into(),
            "--controller".into(),
            format!("checkpoint:{pednet}"),
            "--out".into(),
            "{out}".into(),
        ],
        &["PedNet"],
    );
    add(
        "eval: unknown obstacle set",
        vec![
            "eval".into(),
            "--preset".into(),
            "tiny".into(),
            "--scenario".into(),
            room.clone(),
            "--obstacles".into(),
            "some".into(),
            "--out".into(),
            "{out}".into(),
        ],
        &["some"],
    );
    add(
        "eval: zero laps",
        vec![
            "eval".into(),
            "--preset".into(),
            "tiny".into(),
            "--laps".into(),
            "0".into(),
            "--out".into(),
            "{out}".into(),
        ],
        &["laps"],
    );
    add(
        "eval: unknown preset",
        vec![
            "eval".into(),
            "--preset".into(),
            "huge".into(),
            "--out".into(),
            "{out}".into(),
        ],
        &["huge"],
    );
    add(
        "eval: unknown scenario name",
        vec![
            "eval".into(),
            "--preset".into(),
            "tiny".into(),
            "--scenario".into(),
            "env9".into(),
            "--out".into(),
            "{out}".into(),
        ],
        &["env9"],
    );

    // --- checkpoints (selfi train --init FILE) ---
    let garbage = p(&f.file("garbage.safetensors", b"this is not a checkpoint"));
    add(
        "train: --init is garbage",
        train_with(&train, &garbage),
        &["garbage.safetensors"],
    );
    let truncated = p(&f.policy_copy("truncated.safetensors", |b| b.truncate(b.len() / 2)));
    add(
        "train: --init truncated",
        train_with(&train, &truncated),
        &["truncated.safetensors"],
    );
    let flipped = p(&f.policy_copy("flipped.safetensors", |b| {
        let at = b.len() - 17;
        b[at] ^= 0x40;
    }));
    add(
        "train: --init with a flipped weight byte",
        train_with(&train, &flipped),
        &["flipped.safetensors", "checksum"],
    );
    let huge_header = p(&f.policy_copy("huge-header.safetensors", |b| {
        b[..8].copy_from_slice(&u64::MAX.to_le_bytes());
    }));
    add(
        "train: --init declares a huge header",
        train_with(&train, &huge_header),
        &["huge-header.safetensors"],
    );
    add(
        "train: --init missing",
        train_with(&train, &p(&f.dir.join("absent.safetensors"))),
        &["absent.safetensors"],
    );
    add(
        "train: --init is a PedNet",
        train_with(&train, &pednet),
        &["PedNet"],
    );
    add(
        "train: --init is a directory",
        train_with(&train, &p(&f.dir)),
        &["--init"],
    );
    let mut policy_as_pednet = train(&[]);
    let at = policy_as_pednet
        .iter()
        .position(|a| a == "--pednet")
        .unwrap();
    policy_as_pednet[at + 1] = policy.clone();
    add(
        "train: --pednet is a policy",
        policy_as_pednet,
        &["--pednet"],
    );
    add(
        "train: --data missing",
        train(&["--data", &p(&f.dir.join("no-data"))]),
        &["no-data"],
    );
    add(
        "train: unknown method",
        train(&["--method", "ppo"]),
        &["ppo"],
    );
    add("train: zero laps", train(&["--laps", "0"]), &["laps"]);
    add(
        "train: batch of 10^12",
        train(&[
            "--config",
            &config("t1.toml", "[selfi]\nonline_batch = 1000000000000\n"),
        ]),
        &["t1.toml", "online_batch", "65536"],
    );
    add(
        "train: batch larger than the replay buffer",
        train(&[
            "--config",
            &config(
                "t5.toml",
                "replay_capacity = 10\n[selfi]\nonline_batch = 38\n",
            ),
        ]),
        &["t5.toml", "replay_capacity"],
    );
    add(
        "train: replay capacity 0",
        train(&["--config", &config("t2.toml", "replay_capacity = 0\n")]),
        &["t2.toml", "replay_capacity"],
    );
    add(
        "train: negative learning rate",
        train(&[
            "--config",
            &config("t3.toml", "[selfi]\ncritic_learning_rate = -1.0\n"),
        ]),
        &["t3.toml", "critic_learning_rate"],
    );
    add(
        "train: max_nonfinite_updates 0",
        train(&[
            "--config",
            &config("t4.toml", "max_nonfinite_updates = 0\n"),
        ]),
        &["t4.toml", "max_nonfinite_updates"],
    );
    add(
        "train: --resume of a directory that does not exist",
        train(&["--resume"]),
        &["resume"],
    );
    let mut onto_data = train(&["--data", &data]);
    let at = onto_data.iter().position(|a| a == "{out}").unwrap();
    onto_data[at] = data.clone();
    add("train: --out is --data", onto_data, &["--out", "--data"]);

    // --- datasets (selfi pretrain --data DIR) ---
    add(
        "pretrain: unknown method",
        pretrain(&["--method", "bc++", "--data", &data]),
        &["bc++"],
    );
    add(
        "pretrain: --data missing",
        pretrain(&["--method", "pednet", "--data", &p(&f.dir.join("nothing"))]),
        &["nothing"],
    );
    let empty = f.dir.join("empty-dir");
    std::fs::create_dir_all(&empty).unwrap();
    add(
        "pretrain: --data is not a dataset",
        pretrain(&["--method", "pednet", "--data", &p(&empty)]),
        &["manifest.json"],
    );
    add(
        "pretrain: zero steps",
        pretrain(&["--method", "pednet", "--data", &data, "--steps", "0"]),
        &["steps"],
    );
    add(
        "pretrain: zero batch",
        pretrain(&["--method", "pednet", "--data", &data, "--batch", "0"]),
        &["batch"],
    );
    add(
        "pretrain: batch of 10^12",
        pretrain(&[
            "--method",
            "pednet",
            "--data",
            &data,
            "--batch",
            "1000000000000",
        ]),
        &["batch_size", "65536"],
    );
    add(
        "pretrain: NaN learning rate",
        pretrain(&["--method", "pednet", "--data", &data, "--lr", "NaN"]),
        &["learning_rate"],
    );
    let newer = f.data_copy("data-v2", |d| {
        let m = d.join("manifest.json");
        let text = std::fs::read_to_string(&m).unwrap();
        std::fs::write(&m, text.replacen("\"version\": 1", "\"version\": 2", 1)).unwrap();
    });
    add(
        "pretrain: manifest of a newer version",
        pretrain(&["--method", "pednet", "--data", &p(&newer)]),
        &["manifest.json", "version"],
    );
    let damaged = f.data_copy("data-damaged", |d| {
        let chunk = d.join("chunk-000000.safetensors");
        let mut b = std::fs::read(&chunk).unwrap();
        let at = b.len() - 100;
        b[at] ^= 0xff;
        std::fs::write(&chunk, b).unwrap();
    });
    add(
        "pretrain: a damaged chunk",
        pretrain(&["--method", "pednet", "--data", &p(&damaged)]),
        &["chunk-000000"],
    );
    let missing_chunk = f.data_copy("data-missing-chunk", |d| {
        std::fs::remove_file(d.join("chunk-000001.safetensors")).unwrap();
    });
    add(
        "pretrain: a missing chunk",
        pretrain(&["--method", "pednet", "--data", &p(&missing_chunk)]),
        &["chunk-000001"],
    );
    add(
        "pretrain: sacson without a PedNet",
        pretrain(&["--method", "sacson", "--data", &data]),
        &["--pednet"],
    );
    add(
        "pretrain: --out is --data",
        [
            "pretrain", "--preset", "tiny", "--method", "pednet", "--data", &data, "--out", &data,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        &["--out", "--data"],
    );

    // --- collect ---
    let collect = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = ["collect", "--out", "{out}"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    add(
        "collect: zero steps",
        collect(&["--preset", "tiny", "--steps", "0"]),
        &["steps"],
    );
    add(
        "collect: 10^12 steps",
        collect(&["--preset", "tiny", "--steps", "1000000000000"]),
        &["steps"],
    );
    add(
        "collect: unknown preset",
        collect(&["--preset", "everything"]),
        &["everything"],
    );
    add(
        "collect: unknown config field",
        collect(&["--config", &config("k1.toml", "stepz = 4\n")]),
        &["k1.toml", "stepz"],
    );

    // --- score / export ---
    add(
        "score: not a run directory",
        vec!["score".into(), p(&f.dir)],
        &["trajectory"],
    );
    let run_dir = f.dir.join("fake-run");
    std::fs::create_dir_all(&run_dir).unwrap();
    write(
        &run_dir.join("trajectory.jsonl"),
        "{\"not\": \"a header\"}\n",
    );
    add(
        "score: a log without a header",
        vec!["score".into(), p(&run_dir)],
        &["trajectory.jsonl"],
    );
    add(
        "export: missing checkpoint",
        vec![
            "export".into(),
            p(&f.dir.join("void.safetensors")),
            "{out}".into(),
        ],
        &["void.safetensors"],
    );
    add(
        "export: unknown group",
        vec![
            "export".into(),
            policy.clone(),
            "{out}".into(),
            "--groups".into(),
            "actor,wheels".into(),
        ],
        &["wheels"],
    );
    all
}

fn train_with(train: &dyn Fn(&[&str]) -> Vec<String>, init: &str) -> Vec<String> {
    let mut args = train(&[]);
    let at = args.iter().position(|a| a == "--init").unwrap();
    args[at + 1] = init.to_string();
    args
}

#[test]
fn every_hostile_input_is_refused_cleanly() {
    let dir = scratch();
    let fixture = Fixture::new(dir.clone());
    let all = cases(&fixture);
    let mut counts = [0usize; 4];
    let mut table = Vec::new();
    let mut bad = Vec::new();
    for (k, c) in all.iter().enumerate() {
        let out = dir.join(format!("out-{k}"));
        let args: Vec<String> = c
            .args
            .iter()
            .map(|a| a.replace("{out}", &p(&out)))
            .collect();
        let o = selfi().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        let outcome = match o.status.code() {
            Some(0) => Outcome::Accepted,
            // 101: a Rust panic; 134: abort; None: killed by a signal.
            None | Some(101) | Some(134) => Outcome::Crashed,
            Some(_) => {
                let named = c
                    .names
                    .iter()
                    .all(|n| err.to_lowercase().contains(&n.to_lowercase()));
                if named && !out.exists() && !err.contains("panicked") {
                    Outcome::Refused
                } else {
                    Outcome::Unclear
                }
            }
        };
        counts[outcome as usize] += 1;
        let first = err
            .lines()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("")
            .chars()
            .take(160)
            .collect::<String>();
        table.push(format!(
            "{:<48} {:<9} {first}",
            c.name,
            format!("{outcome:?}")
        ));
        if outcome != Outcome::Refused {
            bad.push(format!(
                "{} ({outcome:?}; must name {:?}; output written: {}):\n  selfi {}\n  {err}",
                c.name,
                c.names,
                out.exists(),
                args.join(" ")
            ));
        }
    }
    println!("{}", table.join("\n"));
    println!(
        "{} bad inputs: {} refused cleanly, {} unclear, {} crashed, {} silently accepted",
        all.len(),
        counts[0],
        counts[1],
        counts[2],
        counts[3]
    );
    assert!(all.len() >= 50, "the set shrank to {}", all.len());
    assert!(bad.is_empty(), "not refused cleanly:\n{}", bad.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}
