//! `selfi pretrain --method pednet --resume` continues bit-for-bit: N steps
//! straight equal N/2 + resume + N/2, and a run killed after its last
//! periodic checkpoint resumes to the same weights.

mod pretrain_support;

use std::path::Path;

use selfi_learn::NetworkPreset;
use selfi_learn::backend::cpu_device;
use selfi_learn::checkpoint::Checkpoint;
use selfi_learn::pretrain::{
    PretrainConfig, PretrainError, PretrainMethod, latest_checkpoint, load_pednet, run_pretrain,
};

fn config(steps: u64) -> PretrainConfig {
    let mut c = PretrainConfig::new(PretrainMethod::Pednet, NetworkPreset::Tiny);
    c.steps = steps;
    c.batch_size = 16;
    c.learning_rate = 1e-3;
    c.checkpoint_every = 4;
    c.log_every = 2;
    c.seed = 5;
    c
}

/// Every tensor of a checkpoint as raw bits, by name.
fn tensors(path: &Path) -> Vec<(String, Vec<u32>)> {
    let ck = Checkpoint::read(path).unwrap();
    ck.tensor_names()
        .into_iter()
        .map(|n| {
            let bits = ck.tensor(n).unwrap().values.iter().map(|v| v.to_bits());
            (n.to_string(), bits.collect())
        })
        .collect()
}

/// The `pednet.*` weights of both training states and of both trained
/// networks are bitwise equal; returns how many tensors were compared.
fn assert_same_weights(a: &Path, b: &Path) -> usize {
    let mut compared = 0;
    for file in [latest_checkpoint(a), a.join("pednet.safetensors")] {
        let other = b.join(file.file_name().unwrap());
        let (ta, tb) = (tensors(&file), tensors(&other));
        assert_eq!(
            ta.iter().map(|(n, _)| n).collect::<Vec<_>>(),
            tb.iter().map(|(n, _)| n).collect::<Vec<_>>()
        );
        for ((name, va), (_, vb)) in ta.iter().zip(&tb) {
            if name.starts_with("pednet.") {
                assert!(va == vb, "{}: tensor `{name}` differs", file.display());
                compared += 1;
            }
        }
    }
    compared
}

fn counter(path: &Path, name: &str) -> u64 {
    Checkpoint::read(path).unwrap().meta().counters[name]
}

#[test]
fn pednet_n_steps_straight_equal_half_plus_resume_plus_half_bitwise() {
    let data = pretrain_support::scratch("pednet-resume-data");
    pretrain_support::write_dataset(&data, 3, 50);
    let straight = pretrain_support::scratch("pednet-resume-straight");
    let split = pretrain_support::scratch("pednet-resume-split");
    run_pretrain(&config(12), &data, &straight, false, &mut |_| {}).unwrap();
    let first = run_pretrain(&config(6), &data, &split, false, &mut |_| {}).unwrap();
    assert_eq!((first.start_step, first.steps), (0, 6));
    // The training state holds weights, Adam and the counters.
    let state = Checkpoint::read(&latest_checkpoint(&split)).unwrap();
    assert!(state.tensor("optimizer.pednet").is_some());
    assert_eq!(state.meta().counters["step"], 6);
    assert_eq!(state.meta().counters["samples"], 6 * 16);
    assert!(state.meta().counters["batch_rng_word_pos"] > 0);
    let second = run_pretrain(&config(12), &data, &split, true, &mut |_| {}).unwrap();
    assert_eq!((second.start_step, second.steps), (6, 12));
    assert!(assert_same_weights(&straight, &split) >= 8);
    let text = |d: &Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    assert_eq!(text(&straight, "loss.csv"), text(&split, "loss.csv"));
    assert_eq!(text(&straight, "loss.csv").lines().count(), 1 + 6);
    assert_eq!(
        text(&straight, "pednet_eval.json"),
        text(&split, "pednet_eval.json")
    );
    // burn may serialise Adam's per-parameter state in another order; that
    // its content is the same shows in continuing both runs.
    run_pretrain(&config(16), &data, &straight, true, &mut |_| {}).unwrap();
    run_pretrain(&config(16), &data, &split, true, &mut |_| {}).unwrap();
    assert_same_weights(&straight, &split);
    assert_eq!(counter(&latest_checkpoint(&split), "step"), 16);
    // Both files load as a PedNet.
    load_pednet(&latest_checkpoint(&split), &cpu_device()).unwrap();
    load_pednet(&split.join("pednet.safetensors"), &cpu_device()).unwrap();
    // Another config (not only `steps`) is refused, naming the field, and
    // nothing changes on disk.
    let before = std::fs::read(latest_checkpoint(&split)).unwrap();
    let mut other = config(20);
    other.pednet.near_weight = 3.0;
    let err = run_pretrain(&other, &data, &split, true, &mut |_| {}).unwrap_err();
    assert!(
        matches!(err, PretrainError::Resume { .. }) && err.to_string().contains("near_weight"),
        "{err}"
    );
    assert_eq!(std::fs::read(latest_checkpoint(&split)).unwrap(), before);
    for d in [data, straight, split] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_killed_pednet_run_resumes_from_its_last_periodic_checkpoint() {
    let data = pretrain_support::scratch("pednet-kill-data");
    pretrain_support::write_dataset(&data, 3, 50);
    let straight = pretrain_support::scratch("pednet-kill-straight");
    let killed = pretrain_support::scratch("pednet-kill-killed");
    run_pretrain(&config(10), &data, &straight, false, &mut |_| {}).unwrap();
    // Dies during step 7: the last checkpoint is the one of step 4.
    let crash = std::panic::catch_unwind(|| {
        let _ = run_pretrain(&config(10), &data, &killed, false, &mut |p| {
            assert!(p.step < 7, "simulated crash");
        });
    });
    assert!(crash.is_err());
    assert_eq!(counter(&latest_checkpoint(&killed), "step"), 4);
    assert!(!killed.join("pednet.safetensors").exists());
    let report = run_pretrain(&config(10), &data, &killed, true, &mut |_| {}).unwrap();
    assert_eq!(report.start_step, 4);
    assert_same_weights(&straight, &killed);
    let csv = |d: &Path| std::fs::read_to_string(d.join("loss.csv")).unwrap();
    assert_eq!(csv(&straight), csv(&killed));
    // A policy checkpoint is not a PedNet training state.
    let mut sacson = config(10);
    sacson.method = PretrainMethod::PoseOnly;
    let policy_run = pretrain_support::scratch("pednet-kill-policy");
    run_pretrain(&sacson, &data, &policy_run, false, &mut |_| {}).unwrap();
    let err = run_pretrain(&config(12), &data, &policy_run, true, &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("not a PedNet"), "{err}");
    for d in [data, straight, killed, policy_run] {
        let _ = std::fs::remove_dir_all(d);
    }
}
