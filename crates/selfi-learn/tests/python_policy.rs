//! `scripts/policy_numpy.py` computes the actions `selfi_learn::Policy`
//! computes, from the checkpoint alone (tiny preset, f32 and f16 files; the
//! shipped cpu-preset f16 policy).
//!
//! Runs when the environment variable `SELFI_PYTHON` names a Python with
//! `numpy` and `safetensors` installed (it prints a skip message otherwise):
//!
//! ```text
//! SELFI_PYTHON=/path/to/python cargo test -p selfi-learn --test python_policy
//! ```

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::CameraFrame;
use selfi_core::constants::FOOTPRINT_RADIUS;
use selfi_learn::encoder::images_to_input;
use selfi_learn::{
    ActorOutput, Checkpoint, NetworkPreset, ObservationStack, Policy, PolicyConfig, StorageDtype,
    cpu_device, cpu_training_device,
};

/// How far the script's actions may be from the Rust ones (m/s, rad/s).
const TOLERANCE: f32 = 1e-4;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("selfi-learn-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/policy_numpy.py")
}

/// Uniform random values in `[lo, hi)`.
fn uniform(rng: &mut ChaCha8Rng, n: usize, lo: f32, hi: f32) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(lo..hi)).collect()
}

/// A tiny sequence policy whose batch-norm running statistics have moved
/// away from (0, 1), in eval mode.
fn trained_policy() -> (Policy, PolicyConfig) {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let device = cpu_training_device();
    let policy = config.init_seeded(&device, 21);
    let h = config.input_size();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..3 {
        let x = uniform(&mut rng, 8 * 48 * h * h, 0.0, 1.0);
        let p = uniform(&mut rng, 16, 0.0, 0.5);
        let _ = policy.forward(
            Tensor::from_data(TensorData::new(x, [8, 48, h, h]), &device),
            Tensor::from_data(TensorData::new(p, [8, 2]), &device),
            Tensor::ones([8, 1], &device) * 0.5,
        );
    }
    (policy.valid(), config)
}

/// Writes raw little-endian arrays and packs them into `out` (`.npz`) with
/// `python`: each entry is `(key, dtype, shape, bytes)`.
fn write_npz(python: &OsString, out: &Path, arrays: &[(&str, &str, Vec<usize>, Vec<u8>)]) {
    let dir = out.parent().unwrap();
    let mut args = Vec::new();
    for (key, dtype, shape, bytes) in arrays {
        let raw = dir.join(format!("{key}.raw"));
        std::fs::write(&raw, bytes).unwrap();
        let shape: Vec<String> = shape.iter().map(usize::to_string).collect();
        args.extend([
            key.to_string(),
            dtype.to_string(),
            shape.join(","),
            raw.display().to_string(),
        ]);
    }
    let pack = r#"
import sys, numpy as np
out, rest = sys.argv[1], sys.argv[2:]
arrays = {}
for i in range(0, len(rest), 4):
    key, dtype, shape, raw = rest[i:i + 4]
    shape = tuple(int(s) for s in shape.split(",") if s)
    arrays[key] = np.fromfile(raw, dtype=dtype).reshape(shape)
np.savez(out, **arrays)
"#;
    let status = Command::new(python)
        .arg("-c")
        .arg(pack)
        .arg(out)
        .args(args)
        .status()
        .expect("run SELFI_PYTHON");
    assert!(status.success(), "packing {} failed", out.display());
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The script's `(actions [B][T][2], executed [B][2])` for this checkpoint
/// and input.
fn run_script(python: &OsString, checkpoint: &Path, input: &Path) -> (Vec<f32>, Vec<f32>) {
    let out = Command::new(python)
        .arg(script())
        .arg(checkpoint)
        .arg(input)
        .output()
        .expect("run SELFI_PYTHON");
    assert!(
        out.status.success(),
        "policy_numpy.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let flat = |v: &serde_json::Value| -> Vec<f32> {
        let mut values = Vec::new();
        let mut stack = vec![v];
        while let Some(v) = stack.pop() {
            match v {
                serde_json::Value::Array(items) => stack.extend(items.iter().rev()),
                other => values.push(other.as_f64().expect("a number") as f32),
            }
        }
        values
    };
    (flat(&json["actions"]), flat(&json["executed"]))
}

/// The script's `stack_frames` of the `frames` and `goal` in `input`, at
/// size `h` (through its importable API).
fn script_stack(python: &OsString, input: &Path, h: usize) -> Vec<u8> {
    let call = r#"
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from policy_numpy import stack_frames
data = np.load(sys.argv[2])
sys.stdout.buffer.write(stack_frames(list(data["frames"]), data["goal"], int(sys.argv[3])).tobytes())
"#;
    let out = Command::new(python)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .arg("-c")
        .arg(call)
        .arg(script().parent().unwrap())
        .arg(input)
        .arg(h.to_string())
        .output()
        .expect("run SELFI_PYTHON");
    assert!(
        out.status.success(),
        "stack_frames failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// Largest absolute difference; panics unless the lengths match and it is
/// within [`TOLERANCE`].
fn assert_close(what: &str, rust: &[f32], python: &[f32]) -> f32 {
    assert_eq!(rust.len(), python.len(), "{what}: number of values");
    let worst = rust
        .iter()
        .zip(python)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(
        worst <= TOLERANCE,
        "{what}: the script's actions differ from the Rust ones by {worst}\nrust   {rust:?}\npython {python:?}"
    );
    eprintln!("{what}: max |rust - python| = {worst:e}");
    worst
}

/// The comparison means something only if the actions depend on the input
/// and are not pinned at the bounds.
fn assert_informative(what: &str, actions: &[f32]) {
    let spread = actions.iter().fold(f32::MIN, |m, v| m.max(*v))
        - actions.iter().fold(f32::MAX, |m, v| m.min(*v));
    assert!(spread > 1e-2, "{what}: actions barely vary ({actions:?})");
    let interior = actions.iter().filter(|v| v.abs() > 1e-3 && v.abs() < 0.999);
    assert!(
        interior.count() > actions.len() / 2,
        "{what}: actions saturate ({actions:?})"
    );
}

#[test]
fn numpy_policy_matches_rust_actions_f32_batch() {
    let Some(python) = std::env::var_os("SELFI_PYTHON") else {
        eprintln!("SELFI_PYTHON is not set: skipping the numpy policy comparison");
        return;
    };
    let dir = temp_dir("python-policy-f32");
    let path = dir.join("policy.safetensors");
    let (policy, config) = trained_policy();
    policy
        .save(&path, config.checkpoint_meta("sacson"))
        .unwrap();

    // A batch of random float images, previous actions and radii.
    let (batch, h) = (3, config.input_size());
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let images = uniform(&mut rng, batch * 48 * h * h, 0.0, 1.0);
    let previous = uniform(&mut rng, batch * 2, -0.5, 0.5);
    let radius = uniform(&mut rng, batch, 0.3, 0.7);
    let input = dir.join("input.npz");
    write_npz(
        &python,
        &input,
        &[
            ("images", "<f4", vec![batch, 48, h, h], f32_bytes(&images)),
            (
                "previous_action",
                "<f4",
                vec![batch, 2],
                f32_bytes(&previous),
            ),
            ("robot_radius", "<f4", vec![batch], f32_bytes(&radius)),
        ],
    );

    let device = cpu_device();
    let (loaded, _) = Policy::load(&path, &device).unwrap();
    let rust: Vec<f32> = loaded
        .forward(
            Tensor::from_data(TensorData::new(images, [batch, 48, h, h]), &device),
            Tensor::from_data(TensorData::new(previous, [batch, 2]), &device),
            Tensor::from_data(TensorData::new(radius, [batch, 1]), &device),
        )
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    assert_eq!(rust.len(), batch * 8 * 2);
    assert_informative("f32 batch", &rust);

    let (actions, executed) = run_script(&python, &path, &input);
    assert_close("f32 batch", &rust, &actions);
    // `executed` is the first action of each sequence (inside the bounds here).
    let firsts: Vec<f32> = rust.chunks(16).flat_map(|s| [s[0], s[1]]).collect();
    assert_close("f32 batch, executed", &firsts, &executed);
}

#[test]
fn numpy_policy_matches_rust_actions_f16_episode_start() {
    let Some(python) = std::env::var_os("SELFI_PYTHON") else {
        eprintln!("SELFI_PYTHON is not set: skipping the numpy policy comparison");
        return;
    };
    // The shipped kind of file: `selfi export --f16` of a full checkpoint.
    let dir = temp_dir("python-policy-f16");
    let full = dir.join("full.safetensors");
    let path = dir.join("policy-f16.safetensors");
    let (policy, config) = trained_policy();
    policy
        .save(&full, config.checkpoint_meta("sacson"))
        .unwrap();
    Checkpoint::read(&full)
        .unwrap()
        .export(&["encoder", "actor"], StorageDtype::F16)
        .unwrap()
        .write(&path)
        .unwrap();

    // Three camera frames of an episode (the history is padded with the
    // first) and a goal image, as `u8` and rendered at twice the policy's
    // size (both sides resample them); previous action and radius are left
    // to the script's defaults: (0, 0) at an episode start, 0.5 m.
    let h = config.input_size();
    let rendered = 2 * h;
    let mut rng = ChaCha8Rng::seed_from_u64(78);
    let mut frame = || CameraFrame {
        size: rendered,
        data: (0..6 * rendered * rendered).map(|_| rng.random()).collect(),
    };
    let frames: Vec<CameraFrame> = (0..3).map(|_| frame()).collect();
    let goal = frame();
    let mut stack = ObservationStack::new(h);
    for f in &frames {
        stack.push(f);
    }
    let stacked = stack.stacked(&goal).unwrap();
    let input = dir.join("input.npz");
    let frame_bytes: Vec<u8> = frames.iter().flat_map(|f| f.data.clone()).collect();
    write_npz(
        &python,
        &input,
        &[
            ("frames", "u1", vec![3, 6, rendered, rendered], frame_bytes),
            ("goal", "u1", vec![6, rendered, rendered], goal.data.clone()),
        ],
    );
    // The script stacks (pads, orders, resamples) byte for byte as
    // `ObservationStack` does.
    let script_stacked = script_stack(&python, &input, h);
    assert_eq!(script_stacked.len(), stacked.len(), "stacked input length");
    if let Some(i) = (0..stacked.len()).find(|&i| script_stacked[i] != stacked[i]) {
        panic!(
            "stack_frames differs from ObservationStack at channel {}, pixel {}: {} vs {}",
            i / (h * h),
            i % (h * h),
            script_stacked[i],
            stacked[i]
        );
    }

    // What `PolicyController::plan` runs.
    let device = cpu_device();
    let (loaded, _) = Policy::load(&path, &device).unwrap();
    let images = images_to_input(&stacked, 1, h, &device).unwrap();
    let rust: Vec<f32> = loaded
        .act_one(images, [0.0, 0.0], FOOTPRINT_RADIUS)
        .into_iter()
        .flatten()
        .collect();
    assert_eq!(FOOTPRINT_RADIUS, 0.5, "the script's default radius");
    assert_eq!(rust.len(), 8 * 2);
    assert_informative("f16 episode start", &rust);

    let (actions, executed) = run_script(&python, &path, &input);
    assert_close("f16 episode start", &rust, &actions);
    assert_close("f16 episode start, executed", &rust[..2], &executed);
}

#[test]
fn numpy_policy_matches_rust_actions_of_the_shipped_policy() {
    let Some(python) = std::env::var_os("SELFI_PYTHON") else {
        eprintln!("SELFI_PYTHON is not set: skipping the numpy policy comparison");
        return;
    };
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo/sacson-cpu-f16.safetensors");
    let device = cpu_device();
    let (policy, config) = Policy::load(&path, &device).unwrap();

    // Two stacked `u8` inputs with their previous actions.
    let (batch, h) = (2, config.input_size());
    let mut rng = ChaCha8Rng::seed_from_u64(79);
    let pixels: Vec<u8> = (0..batch * 48 * h * h).map(|_| rng.random()).collect();
    let previous = uniform(&mut rng, batch * 2, -0.5, 0.5);
    let dir = temp_dir("python-policy-shipped");
    let input = dir.join("input.npz");
    write_npz(
        &python,
        &input,
        &[
            ("images", "u1", vec![batch, 48, h, h], pixels.clone()),
            (
                "previous_action",
                "<f4",
                vec![batch, 2],
                f32_bytes(&previous),
            ),
        ],
    );
    let rust: Vec<f32> = policy
        .forward(
            images_to_input(&pixels, batch, h, &device).unwrap(),
            Tensor::from_data(TensorData::new(previous, [batch, 2]), &device),
            Tensor::ones([batch, 1], &device) * FOOTPRINT_RADIUS,
        )
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    let (actions, _) = run_script(&python, &path, &input);
    assert_close("shipped cpu-preset f16 policy", &rust, &actions);
}
