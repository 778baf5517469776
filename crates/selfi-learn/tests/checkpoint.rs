//! Checkpoint round trip, architecture refusal and corruption detection.

use std::path::PathBuf;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_learn::{
    ActorOutput, Checkpoint, LearnError, NetworkPreset, Policy, PolicyConfig, cpu_device,
    cpu_training_device,
};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("selfi-learn-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn inputs(
    batch: usize,
    h: usize,
    seed: u64,
    device: &selfi_learn::Device,
) -> (Tensor<4>, Tensor<2>, Tensor<2>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = batch * 48 * h * h;
    let px: Vec<f32> = (0..n).map(|_| rng.random_range(0.0..1.0)).collect();
    let prev: Vec<f32> = (0..2 * batch).map(|_| rng.random_range(0.0..0.5)).collect();
    (
        Tensor::from_data(TensorData::new(px, [batch, 48, h, h]), device),
        Tensor::from_data(TensorData::new(prev, [batch, 2]), device),
        Tensor::ones([batch, 1], device) * 0.5,
    )
}

/// A tiny policy whose running statistics have moved away from (0, 1).
fn trained_policy(output: ActorOutput) -> (Policy, PolicyConfig) {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, output);
    let device = cpu_training_device();
    let policy = config.init_seeded(&device, 21);
    for step in 0..3 {
        let (x, p, r) = inputs(8, config.input_size(), step, &device);
        let _ = policy.forward(x, p, r);
    }
    (policy.valid(), config)
}

/// A trained sequence policy saved with a `sacson` header, for the tests
/// that read or damage its checkpoint.
struct SavedPolicy {
    /// The test's fresh temporary directory.
    dir: PathBuf,
    /// The checkpoint file inside `dir`.
    path: PathBuf,
    /// The saved policy's architecture.
    config: PolicyConfig,
}

/// Saves [`trained_policy`] (sequence actor) as `file` in a fresh
/// [`temp_dir`] named `name`.
fn saved_policy(name: &str, file: &str) -> SavedPolicy {
    let dir = temp_dir(name);
    let path = dir.join(file);
    let (policy, config) = trained_policy(ActorOutput::Sequence);
    policy
        .save(&path, config.checkpoint_meta("sacson"))
        .unwrap();
    SavedPolicy { dir, path, config }
}

fn outputs(policy: &Policy, h: usize) -> Vec<u32> {
    let device = cpu_device();
    let (x, p, r) = inputs(5, h, 99, &device);
    policy
        .forward(x, p, r)
        .into_data()
        .try_to_vec::<f32>()
        .unwrap()
        .into_iter()
        .map(f32::to_bits)
        .collect()
}

#[test]
fn round_trip_is_bitwise_identical() {
    let dir = temp_dir("roundtrip");
    let path = dir.join("policy.safetensors");
    for output in [ActorOutput::Sequence, ActorOutput::Single] {
        let (policy, config) = trained_policy(output);
        let meta = config
            .checkpoint_meta("sacson")
            .with_counter("step", 1234)
            .with_config(serde_json::json!({"lr": 3e-4}));
        policy.save(&path, meta.clone()).unwrap();
        let (loaded, loaded_config) = Policy::load(&path, &cpu_device()).unwrap();
        assert_eq!(loaded_config, config);
        assert_eq!(outputs(&policy, 16), outputs(&loaded, 16));
        let ckpt = Checkpoint::read(&path).unwrap();
        assert_eq!(ckpt.meta(), &meta);
        assert_eq!(ckpt.meta().counters["step"], 1234);
        // Running statistics are stored and restored exactly.
        let mean = ckpt.tensor("encoder.bn0.running_mean").unwrap();
        let restored = loaded.encoder.bn0.running_mean.value().into_data();
        assert_eq!(mean.values, restored.try_to_vec::<f32>().unwrap());
        // Parameter ids survive (optimizer state keyed by id can be resumed).
        assert_eq!(loaded.actor.fc0.weight.id, policy.actor.fc0.weight.id);
    }
    // No temporary files are left behind.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn tensor_names_are_documented_paths() {
    let SavedPolicy { path, .. } = saved_policy("names", "p.safetensors");
    let ckpt = Checkpoint::read(&path).unwrap();
    let names = ckpt.tensor_names();
    for expected in [
        "encoder.conv0.weight",
        "encoder.conv0.bias",
        "encoder.bn0.gamma",
        "encoder.bn0.beta",
        "encoder.bn0.running_mean",
        "encoder.bn0.running_var",
        "encoder.conv7.weight",
        "actor.fc0.weight",
        "actor.bn1.running_var",
        "actor.fc2.bias",
    ] {
        assert!(
            names.contains(&expected),
            "{expected} missing from {names:?}"
        );
    }
    // 8 convs x (weight, bias) + 8 bns x 4 + actor 3 fcs x 2 + 2 bns x 4.
    assert_eq!(names.len(), 16 + 32 + 6 + 8);
    assert_eq!(ckpt.tensor("actor.fc0.weight").unwrap().shape, [35, 32]);
    assert_eq!(
        ckpt.tensor("encoder.conv0.weight").unwrap().shape,
        [8, 48, 3, 3]
    );
}

#[test]
fn another_preset_is_refused_naming_both() {
    let SavedPolicy { path, config, .. } = saved_policy("mismatch", "tiny.safetensors");
    let wanted = PolicyConfig::from_preset(NetworkPreset::Cpu, ActorOutput::Sequence);
    let err = Policy::load_expecting(&path, &wanted, &cpu_device()).unwrap_err();
    assert!(
        matches!(err, LearnError::CheckpointMismatch { .. }),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("`tiny`") && msg.contains("`cpu`"), "{msg}");
    assert!(msg.contains("H = 16") && msg.contains("H = 64"), "{msg}");

    // Same preset, other actor output: refused too.
    let single = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Single);
    let msg = Policy::load_expecting(&path, &single, &cpu_device())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("sequence actor") && msg.contains("single actor"),
        "{msg}"
    );

    // The matching architecture loads.
    Policy::load_expecting(&path, &config, &cpu_device()).unwrap();
}

#[test]
fn loading_into_a_module_of_another_shape_names_the_tensor() {
    let SavedPolicy { path, .. } = saved_policy("shape", "tiny.safetensors");
    let ckpt = Checkpoint::read(&path).unwrap();
    let other = NetworkPreset::Tiny
        .actor(ActorOutput::Single)
        .init(&cpu_device());
    let msg = ckpt.load_module("actor", other).unwrap_err().to_string();
    assert!(msg.contains("actor.fc2.weight"), "{msg}");
}

#[test]
fn corrupted_files_give_clear_errors() {
    let SavedPolicy { dir, path, .. } = saved_policy("corrupt", "p.safetensors");
    let bytes = std::fs::read(&path).unwrap();

    let truncated = dir.join("truncated.safetensors");
    std::fs::write(&truncated, &bytes[..bytes.len() - 100]).unwrap();
    let err = Checkpoint::read(&truncated).unwrap_err();
    assert!(
        matches!(err, LearnError::CorruptCheckpoint { .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("truncated.safetensors"), "{err}");

    let flipped = dir.join("flipped.safetensors");
    let mut damaged = bytes.clone();
    let at = damaged.len() - 10;
    damaged[at] ^= 0x40;
    std::fs::write(&flipped, &damaged).unwrap();
    let err = Checkpoint::read(&flipped).unwrap_err().to_string();
    assert!(err.contains("checksum mismatch"), "{err}");

    let garbage = dir.join("garbage.safetensors");
    std::fs::write(&garbage, b"definitely not a checkpoint").unwrap();
    let err = Checkpoint::read(&garbage).unwrap_err();
    assert!(
        matches!(err, LearnError::CorruptCheckpoint { .. }),
        "{err:?}"
    );

    let empty = dir.join("empty.safetensors");
    std::fs::write(&empty, b"").unwrap();
    assert!(matches!(
        Checkpoint::read(&empty).unwrap_err(),
        LearnError::CorruptCheckpoint { .. }
    ));

    let missing = Checkpoint::read(&dir.join("nope.safetensors")).unwrap_err();
    assert!(matches!(missing, LearnError::Io { .. }), "{missing:?}");

    // A header whose metadata is not a map of strings: said in the format's
    // terms, not the safetensors crate's type names.
    let header = br#"{"__metadata__": {"format": 3}}"#;
    let mut odd = (header.len() as u64).to_le_bytes().to_vec();
    odd.extend_from_slice(header);
    let odd_path = dir.join("odd.safetensors");
    std::fs::write(&odd_path, &odd).unwrap();
    let err = Checkpoint::read(&odd_path).unwrap_err().to_string();
    assert!(err.contains("safetensors layout"), "{err}");
    assert!(!err.contains("HashMetadata"), "{err}");
}

#[test]
fn a_pednet_or_an_encoder_alone_is_refused_as_a_policy_saying_what_it_is() {
    let device = cpu_device();
    let dir = temp_dir("not-a-policy");
    let pednet = dir.join("pednet.safetensors");
    let net = selfi_learn::pednet::PedNetConfig::default()
        .init(&device, 4)
        .unwrap();
    selfi_learn::pretrain::save_pednet(
        &pednet,
        &net,
        &selfi_learn::pednet::PedNetConfig::default(),
        serde_json::Value::Null,
        0,
    )
    .unwrap();
    let err = Policy::load(&pednet, &device).unwrap_err().to_string();
    assert!(err.contains("PedNet"), "{err}");
    assert!(err.contains("--pednet"), "{err}");
    assert!(!err.contains("unknown field"), "{err}");

    // An encoder without its actor names the missing part.
    let SavedPolicy { path, .. } = saved_policy("encoder-only", "p.safetensors");
    let full = Checkpoint::read(&path).unwrap();
    let mut writer = selfi_learn::CheckpointWriter::new(full.meta().clone());
    for name in full.tensor_names() {
        if name.starts_with("encoder.") {
            let t = full.tensor(name).unwrap();
            writer.add_tensor(name, t.shape.clone(), t.values.clone());
        }
    }
    let encoder_only = dir.join("encoder-only.safetensors");
    writer.write(&encoder_only).unwrap();
    let err = Policy::load(&encoder_only, &device)
        .unwrap_err()
        .to_string();
    assert!(err.contains("no `actor.*` tensors"), "{err}");
    assert!(!err.contains("encoder.*"), "{err}");
}

#[test]
fn python_reads_the_actor_weights() {
    let Some(python) = std::env::var_os("SELFI_PYTHON") else {
        eprintln!("SELFI_PYTHON is not set: skipping the Python round trip");
        return;
    };
    let SavedPolicy { path, .. } = saved_policy("python", "p.safetensors");
    let ckpt = Checkpoint::read(&path).unwrap();
    let w = &ckpt.tensor("actor.fc0.weight").unwrap().values;
    // The snippet of docs/formats/checkpoint.md.
    let script = r#"
import json, sys
from safetensors import safe_open
from safetensors.numpy import load_file
path = sys.argv[1]
tensors = load_file(path)
actor = {k[len("actor."):]: v for k, v in tensors.items() if k.startswith("actor.")}
with safe_open(path, framework="np") as f:
    meta = f.metadata()
arch = json.loads(meta["architecture"])
print(meta["preset"], meta["input_size"], actor["fc0.weight"].shape[0], actor["fc0.weight"].shape[1],
      repr(float(actor["fc0.weight"][0, 0])), arch["actor"]["hidden"][0])
"#;
    let out = std::process::Command::new(python)
        .arg("-c")
        .arg(script)
        .arg(&path)
        .output()
        .expect("run SELFI_PYTHON");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let fields: Vec<&str> = stdout.split_whitespace().collect();
    assert_eq!(fields[..4], ["tiny", "16", "35", "32"]);
    assert_eq!(fields[4].parse::<f32>().unwrap(), w[0]);
    assert_eq!(fields[5], "32");
}

#[test]
fn f16_export_keeps_the_chosen_groups_and_loads_close_to_f32() {
    let dir = temp_dir("export");
    let full = dir.join("full.safetensors");
    let small = dir.join("small.safetensors");
    let (policy, config) = trained_policy(ActorOutput::Sequence);
    let meta = config.checkpoint_meta("sacson");
    let mut writer = selfi_learn::CheckpointWriter::new(meta.clone());
    writer
        .add_module("encoder", &policy.encoder)
        .add_module("actor", &policy.actor)
        .add_tensor("optimizer.step", vec![1], vec![7.0]);
    writer.write(&full).unwrap();
    let ckpt = Checkpoint::read(&full).unwrap();
    assert_eq!(ckpt.groups(), vec!["actor", "encoder", "optimizer"]);
    ckpt.export(&["encoder", "actor"], selfi_learn::StorageDtype::F16)
        .unwrap()
        .write(&small)
        .unwrap();
    let exported = Checkpoint::read(&small).unwrap();
    assert_eq!(exported.meta(), &meta);
    assert_eq!(exported.groups(), vec!["actor", "encoder"]);
    // Half the bytes of the kept tensors (plus the header).
    let len = |p: &PathBuf| std::fs::metadata(p).unwrap().len() as f64;
    assert!(
        len(&small) < 0.6 * len(&full),
        "{} vs {}",
        len(&small),
        len(&full)
    );
    // Values round to f16: within its relative precision (2^-11) of the original.
    for name in exported.tensor_names() {
        let a = &ckpt.tensor(name).unwrap().values;
        let b = &exported.tensor(name).unwrap().values;
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= x.abs() * 1e-3 + 1e-7, "{name}: {x} vs {y}");
        }
    }
    let (loaded, _) = Policy::load(&small, &cpu_device()).unwrap();
    let to_f32 = |v: Vec<u32>| v.into_iter().map(f32::from_bits).collect::<Vec<_>>();
    let (x, y) = (to_f32(outputs(&policy, 16)), to_f32(outputs(&loaded, 16)));
    let worst = x
        .iter()
        .zip(&y)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(worst < 0.02, "f16 weights change the actions by {worst}");
    // Asking for a group that does not exist names what there is.
    let err = ckpt
        .export(&["critic"], selfi_learn::StorageDtype::F16)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`critic.`") && err.contains("actor, encoder, optimizer"),
        "{err}"
    );
}
