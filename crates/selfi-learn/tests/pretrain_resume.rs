//! `--resume` continues bit-for-bit, and refuses a checkpoint of another preset.

mod pretrain_support;

use selfi_learn::checkpoint::Checkpoint;
use selfi_learn::pretrain::{
    LearningRateDecay, PretrainConfig, PretrainError, PretrainMethod, latest_checkpoint,
    run_pretrain,
};
use selfi_learn::{LearnError, NetworkPreset, PolicyController, cpu_device};

fn config(steps: u64) -> PretrainConfig {
    let mut c = PretrainConfig::new(PretrainMethod::PoseOnly, NetworkPreset::Tiny);
    c.steps = steps;
    c.batch_size = 8;
    c.checkpoint_every = 5;
    c.log_every = 2;
    c.seed = 3;
    c
}

fn tensors(path: &std::path::Path) -> Vec<(String, Vec<u32>)> {
    let ck = Checkpoint::read(path).unwrap();
    ck.tensor_names()
        .into_iter()
        .map(|n| {
            (
                n.to_string(),
                ck.tensor(n)
                    .unwrap()
                    .values
                    .iter()
                    .map(|v| v.to_bits())
                    .collect(),
            )
        })
        .collect()
}

fn assert_same_networks(a: &std::path::Path, b: &std::path::Path) {
    let a = tensors(&latest_checkpoint(a));
    let b = tensors(&latest_checkpoint(b));
    assert!(a.iter().any(|(n, _)| n == "optimizer.policy"));
    assert!(a.iter().any(|(n, _)| n.starts_with("encoder.bn")));
    assert_eq!(a.len(), b.len());
    let mut compared = 0;
    for ((na, va), (nb, vb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        if !na.starts_with("optimizer.") {
            assert!(va == vb, "tensor `{na}` differs after resume");
            compared += 1;
        }
    }
    assert!(compared > 20, "{compared}");
}

#[test]
fn n_steps_straight_equal_half_plus_resume_plus_half_bitwise() {
    let data = pretrain_support::scratch("resume-data");
    pretrain_support::write_dataset(&data, 2, 40);
    let straight = pretrain_support::scratch("resume-straight");
    let split = pretrain_support::scratch("resume-split");
    run_pretrain(&config(12), &data, &straight, false, &mut |_| {}).unwrap();
    let first = run_pretrain(&config(6), &data, &split, false, &mut |_| {}).unwrap();
    assert_eq!(first.steps, 6);
    let second = run_pretrain(&config(12), &data, &split, true, &mut |_| {}).unwrap();
    assert_eq!(second.start_step, 6);
    assert_same_networks(&straight, &split);
    // burn serialises Adam's per-parameter state in hash-map order, so the
    // optimizer bytes may be permuted; that their content is the same shows
    // in continuing both runs: the weights stay bitwise equal.
    run_pretrain(&config(16), &data, &straight, true, &mut |_| {}).unwrap();
    run_pretrain(&config(16), &data, &split, true, &mut |_| {}).unwrap();
    assert_same_networks(&straight, &split);
    let csv_a = std::fs::read_to_string(straight.join("loss.csv")).unwrap();
    let csv_b = std::fs::read_to_string(split.join("loss.csv")).unwrap();
    assert_eq!(csv_a, csv_b);
    // The checkpoint drives: the controller loads it.
    PolicyController::from_checkpoint(&latest_checkpoint(&split), &cpu_device()).unwrap();
    // Another config (not only `steps`) is refused, naming the field.
    let mut other = config(18);
    other.learning_rate = 1e-3;
    let err = run_pretrain(&other, &data, &split, true, &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("learning_rate"), "{err}");
    for d in [data, straight, split] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_finished_run_annealed_by_resume_equals_the_decayed_run_bitwise() {
    let data = pretrain_support::scratch("decay-data");
    pretrain_support::write_dataset(&data, 2, 40);
    let constant = |steps| {
        let mut c = config(steps);
        c.learning_rate = 3e-3;
        c
    };
    let decayed = |steps| {
        let mut c = constant(steps);
        c.learning_rate_decay = LearningRateDecay {
            start_step: Some(6),
            final_fraction: 0.0,
        };
        c
    };
    // Straight: 12 steps, the rate decayed over steps 6..12.
    let straight = pretrain_support::scratch("decay-straight");
    run_pretrain(&decayed(12), &data, &straight, false, &mut |_| {}).unwrap();
    // Annealed: 6 steps at a constant rate, then `--resume` with the decay
    // (a changed schedule is accepted, like a changed `steps`).
    let annealed = pretrain_support::scratch("decay-annealed");
    run_pretrain(&constant(6), &data, &annealed, false, &mut |_| {}).unwrap();
    let report = run_pretrain(&decayed(12), &data, &annealed, true, &mut |_| {}).unwrap();
    assert_eq!(report.start_step, 6);
    assert_same_networks(&straight, &annealed);
    // Without the decay the last 6 steps move the weights further.
    let kept = pretrain_support::scratch("decay-kept");
    run_pretrain(&constant(6), &data, &kept, false, &mut |_| {}).unwrap();
    let at6 = tensors(&latest_checkpoint(&kept));
    run_pretrain(&constant(12), &data, &kept, true, &mut |_| {}).unwrap();
    let moved = |dir: &std::path::Path| -> f64 {
        tensors(&latest_checkpoint(dir))
            .iter()
            .zip(&at6)
            .filter(|((n, _), _)| n.starts_with("actor.") || n.starts_with("encoder."))
            .filter(|((n, _), _)| !n.contains("running"))
            .flat_map(|((_, v), (_, w))| v.iter().zip(w))
            .map(|(v, w)| (f64::from(f32::from_bits(*v)) - f64::from(f32::from_bits(*w))).powi(2))
            .sum()
    };
    let (m_constant, m_annealed) = (moved(&kept), moved(&annealed));
    assert!(
        m_annealed > 0.0 && m_annealed < m_constant,
        "annealed moved {m_annealed}, constant {m_constant}"
    );
    // A decay that cannot run is refused by name, before anything is written.
    let mut bad = decayed(12);
    bad.learning_rate_decay.start_step = Some(12);
    let err = bad.validate().unwrap_err();
    assert!(
        err.to_string().contains("learning_rate_decay.start_step"),
        "{err}"
    );
    for d in [data, straight, annealed, kept] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_checkpoint_of_another_preset_is_refused() {
    let data = pretrain_support::scratch("preset-data");
    pretrain_support::write_dataset(&data, 2, 30);
    let out = pretrain_support::scratch("preset-out");
    run_pretrain(&config(2), &data, &out, false, &mut |_| {}).unwrap();
    let before = std::fs::read(latest_checkpoint(&out)).unwrap();
    let mut cpu = config(4);
    cpu.preset = NetworkPreset::Cpu;
    let err = run_pretrain(&cpu, &data, &out, true, &mut |_| {}).unwrap_err();
    match &err {
        PretrainError::Learn(LearnError::CheckpointMismatch {
            expected, found, ..
        }) => {
            assert!(expected.contains("cpu") && found.contains("tiny"), "{err}");
        }
        other => panic!("expected a mismatch, got {other}"),
    }
    // Nothing changed on disk.
    assert_eq!(std::fs::read(latest_checkpoint(&out)).unwrap(), before);
    for d in [data, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn td3bc_trains_resumes_bitwise_and_drives() {
    let data = pretrain_support::scratch("td3-data");
    pretrain_support::write_dataset(&data, 2, 40);
    let td3 = |steps| {
        let mut c = config(steps);
        c.method = PretrainMethod::Td3bc;
        c
    };
    let straight = pretrain_support::scratch("td3-straight");
    let split = pretrain_support::scratch("td3-split");
    let report = run_pretrain(&td3(8), &data, &straight, false, &mut |_| {}).unwrap();
    assert!(report.final_loss.is_some_and(f32::is_finite), "{report:?}");
    run_pretrain(&td3(5), &data, &split, false, &mut |_| {}).unwrap();
    run_pretrain(&td3(8), &data, &split, true, &mut |_| {}).unwrap();
    let names: Vec<String> = tensors(&latest_checkpoint(&split))
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    for group in [
        "critic.q1.",
        "target.encoder.",
        "target.actor.",
        "target.critic.q2.",
    ] {
        assert!(names.iter().any(|n| n.starts_with(group)), "no {group}*");
    }
    assert!(
        names.iter().any(|n| n == "optimizer.actor")
            && names.iter().any(|n| n == "optimizer.critic")
    );
    run_pretrain(&td3(10), &data, &straight, true, &mut |_| {}).unwrap();
    run_pretrain(&td3(10), &data, &split, true, &mut |_| {}).unwrap();
    let a = tensors(&latest_checkpoint(&straight));
    let b = tensors(&latest_checkpoint(&split));
    for ((na, va), (_, vb)) in a.iter().zip(&b) {
        if !na.starts_with("optimizer.") {
            assert!(va == vb, "tensor `{na}` differs after resume");
        }
    }
    let controller =
        PolicyController::from_checkpoint(&latest_checkpoint(&split), &cpu_device()).unwrap();
    assert_eq!(
        controller.config().actor.output,
        selfi_learn::ActorOutput::Single
    );
    for d in [data, straight, split] {
        let _ = std::fs::remove_dir_all(d);
    }
}
