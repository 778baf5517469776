//! The SELFI update on the tiny preset: the J terms cancel in the TD error,
//! the actor objective is `J + w Qbar`, TD3's clipped double Q, target
//! smoothing and soft updates, terminated vs truncated, versioned actor
//! export, checkpoint round trip and bit-for-bit resume.

mod online_support;

use std::path::Path;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use selfi_learn::backend::cpu_device;
use selfi_learn::checkpoint::{Checkpoint, CheckpointMeta, CheckpointWriter};
use selfi_learn::objective::SacsonObjectiveConfig;
use selfi_learn::online::{
    Method, ReplayBuffer, SELFI_COLUMNS, Selfi, SelfiConfig, SyntheticShape, Transition,
    TransitionSource, WSchedule, synthetic_transitions,
};
use selfi_learn::pednet::PedNetConfig;
use selfi_learn::pretrain::step_rng;
use selfi_learn::{ActorOutput, Critic, NetworkPreset, PolicyConfig};

use online_support::{F, objective_without_pedestrians, tiny_actor, transitions, weights};

/// The weights and biases of a critic's five layers.
fn linear_params(c: &Critic) -> Vec<f32> {
    [&c.fc0, &c.fc1, &c.fc2, &c.fc3, &c.fc4]
        .into_iter()
        .flat_map(weights)
        .collect()
}

fn config() -> SelfiConfig {
    SelfiConfig {
        objective: objective_without_pedestrians(),
        q_weight: WSchedule::Constant(1.0),
        critic_output_init_scale: 1.0,
        ..SelfiConfig::default()
    }
}

fn selfi(config: SelfiConfig) -> Selfi {
    let (policy_config, actor) = tiny_actor(1);
    Selfi::new(config, &policy_config, &actor, None, &cpu_device()).unwrap()
}

fn refs(t: &[Transition]) -> Vec<&Transition> {
    t.iter().collect()
}

fn column(stats: &selfi_learn::online::UpdateStats, name: &str) -> f32 {
    stats
        .values
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
        .unwrap()
}

#[test]
fn the_critic_target_and_step_do_not_depend_on_j() {
    let data = transitions(16, 3);
    let batch = refs(&data);
    let mut heavy = config();
    heavy.objective.pose_weight = 40.0;
    heavy.objective.geometry_weight = 25.0;
    heavy.objective.regularization_weight = 7.0;
    let mut a = selfi(config());
    let mut b = selfi(heavy);
    assert_eq!(a.td_target(&batch).unwrap(), b.td_target(&batch).unwrap());
    // Update 1 is critic-only, update 2 steps the critic before the actor:
    // the critics (and their losses) stay identical whatever J's weights.
    for _ in 0..2 {
        let (sa, sb) = (a.update(&batch).unwrap(), b.update(&batch).unwrap());
        assert_eq!(column(&sa, "critic_loss"), column(&sb, "critic_loss"));
        assert_eq!(column(&sa, "td_target_mean"), column(&sb, "td_target_mean"));
    }
    // (Qbar_1's batch-norm statistics also saw pi(s) in the actor step, so
    // compare its layers' parameters; Qbar_2 entirely.)
    assert_eq!(linear_params(&a.critic().q1), linear_params(&b.critic().q1));
    assert_eq!(weights(&a.critic().q2), weights(&b.critic().q2));
    // ... while J does drive the actor (the test is not vacuous).
    assert_ne!(weights(a.actor()), weights(b.actor()));
}

#[test]
fn with_w_zero_the_actor_follows_j_towards_the_goal_and_ignores_the_critic() {
    let mut data = transitions(16, 4);
    for t in &mut data {
        t.objective.goal_pose = [3.0, 0.0, 0.0];
    }
    let batch = refs(&data);
    let base = SelfiConfig {
        q_weight: WSchedule::Constant(0.0),
        actor_learning_rate: 1e-3,
        objective: SacsonObjectiveConfig::pose_only(),
        ..config()
    };
    let mut a = selfi(base.clone());
    // Another critic (and smoothing noise) from another seed.
    let mut b = selfi(SelfiConfig { seed: 99, ..base });
    let mut js = Vec::new();
    for _ in 0..40 {
        let stats = a.update(&batch).unwrap();
        b.update(&batch).unwrap();
        let j = column(&stats, "actor_j");
        if !j.is_nan() {
            js.push(j);
        }
    }
    assert_eq!(js.len(), 20);
    assert!(js[19] > js[0] + 0.05, "J {} -> {}", js[0], js[19]);
    assert_ne!(weights(a.critic()), weights(b.critic()));
    assert_eq!(weights(a.actor()), weights(b.actor()));
}

#[test]
fn with_zero_j_weights_the_actor_climbs_the_critic() {
    let data = transitions(16, 5);
    let batch = refs(&data);
    let zero_j = SacsonObjectiveConfig {
        pose_weight: 0.0,
        geometry_weight: 0.0,
        pedestrian_weight: 0.0,
        regularization_weight: 0.0,
        ..SacsonObjectiveConfig::default()
    };
    let mut s = selfi(SelfiConfig {
        objective: zero_j,
        actor_learning_rate: 1e-2,
        // A critic that (practically) stands still.
        critic_learning_rate: 1e-12,
        ..config()
    });
    let mut qs = Vec::new();
    for _ in 0..60 {
        let stats = s.update(&batch).unwrap();
        let q = column(&stats, "actor_q");
        if !q.is_nan() {
            assert_eq!(column(&stats, "actor_j"), 0.0);
            qs.push(q);
        }
    }
    assert!(
        qs[qs.len() - 1] > qs[0] + 0.05,
        "Qbar {} -> {}",
        qs[0],
        qs[qs.len() - 1]
    );
}

#[test]
fn the_target_is_the_min_of_the_twin_target_critics_at_the_smoothed_plan() {
    let data = transitions(32, 6);
    let batch = refs(&data);
    let device = cpu_device();
    let next: Vec<f32> = data.iter().flat_map(|t| t.next_features.clone()).collect();
    let next = Tensor::<2>::from_data(TensorData::new(next, [32, F]), &device);
    // The critics' previous-action input at s' is the action executed at t.
    let executed: Vec<f32> = data.iter().flat_map(|t| t.action()).collect();
    let executed = Tensor::<2>::from_data(TensorData::new(executed, [32, 2]), &device);
    let (mut first_smaller, mut second_smaller) = (0, 0);
    // Fresh critics are offset from each other by their output biases, so
    // look at a few seeds to see both orders.
    for seed in 0..6 {
        let s = selfi(SelfiConfig { seed, ..config() });
        let td = s.td_target(&batch).unwrap();
        let plan = Tensor::<3>::from_data(
            TensorData::new(td.smoothed_plan.clone(), [32, 8, 2]),
            &device,
        );
        let target = s.target_critic();
        let q1 = target
            .q1
            .forward(next.clone(), executed.clone(), plan.clone());
        let q2 = target.q2.forward(next.clone(), executed.clone(), plan);
        let (q1, q2) = (
            q1.try_into_vec_as::<f32>().unwrap(),
            q2.try_into_vec_as::<f32>().unwrap(),
        );
        let gamma = s.config().gamma;
        for i in 0..32 {
            assert!((q1[i] - td.target_q1[i]).abs() < 1e-6);
            assert!((q2[i] - td.target_q2[i]).abs() < 1e-6);
            let expected = data[i].reward + gamma * q1[i].min(q2[i]);
            assert!(
                (td.y[i] - expected).abs() < 1e-5,
                "{i}: {} vs {expected}",
                td.y[i]
            );
            if q1[i] < q2[i] - 1e-4 {
                first_smaller += 1;
            } else if q2[i] < q1[i] - 1e-4 {
                second_smaller += 1;
            }
        }
    }
    // Both orders occur, so a max (or a single critic) would fail above.
    assert!(
        first_smaller > 0 && second_smaller > 0,
        "{first_smaller} / {second_smaller}"
    );
}

#[test]
fn smoothing_noise_is_clipped_and_the_target_plan_stays_within_the_bounds() {
    let data = transitions(32, 7);
    let batch = refs(&data);
    // Huge noise: almost every component hits the clip.
    let s = selfi(SelfiConfig {
        target_noise: 10.0,
        noise_clip: 0.5,
        ..config()
    });
    let td = s.td_target(&batch).unwrap();
    // pi'(s') recomputed from the target actor (previous action a_t).
    let device = cpu_device();
    let next: Vec<f32> = data.iter().flat_map(|t| t.next_features.clone()).collect();
    let prev: Vec<f32> = data.iter().flat_map(|t| t.action()).collect();
    let pi = s
        .target_actor()
        .forward(
            Tensor::from_data(TensorData::new(next, [32, F]), &device),
            Tensor::from_data(TensorData::new(prev, [32, 2]), &device),
            Tensor::ones([32, 1], &device) * 0.5,
        )
        .try_into_vec_as::<f32>()
        .unwrap();
    let (low, high) = (s.actor().low, s.actor().high);
    let mut at_clip = 0;
    for (i, (&a, &smoothed)) in td.target_plan.iter().zip(&td.smoothed_plan).enumerate() {
        let k = i % 2;
        assert!((a - pi[i]).abs() < 1e-6);
        let bound = 0.5 * 0.5 * (high[k] - low[k]);
        assert!(
            (smoothed - a).abs() <= bound + 1e-6,
            "{i}: {a} -> {smoothed}"
        );
        assert!((low[k]..=high[k]).contains(&smoothed));
        let clipped = (a + bound).min(high[k]);
        let clipped_low = (a - bound).max(low[k]);
        if (smoothed - clipped).abs() < 1e-6 || (smoothed - clipped_low).abs() < 1e-6 {
            at_clip += 1;
        }
    }
    assert!(at_clip > 32 * 16 * 9 / 10, "{at_clip}");
    // Without noise the target plan is the target actor's.
    let quiet = selfi(SelfiConfig {
        target_noise: 0.0,
        ..config()
    });
    let td = quiet.td_target(&batch).unwrap();
    assert_eq!(td.smoothed_plan, td.target_plan);
}

#[test]
fn targets_move_by_the_soft_update_rate_after_each_actor_update() {
    let data = transitions(16, 8);
    let batch = refs(&data);
    let rate = 0.1;
    // Polyak: every value of `target` is (1 - rate) old + rate online.
    let check = |target: Vec<f32>, old: &[f32], online: Vec<f32>| {
        assert_eq!(target.len(), online.len());
        let mut moved = 0;
        for i in 0..target.len() {
            let expected = (1.0 - rate) * old[i] + rate * online[i];
            assert!(
                (target[i] - expected).abs() <= 1e-6 * (1.0 + expected.abs()),
                "{i}"
            );
            moved += usize::from(target[i] != old[i]);
        }
        assert!(moved > target.len() / 2, "{moved} of {}", target.len());
    };
    // Default: the critic targets follow every critic update, the actor
    // target every actor update.
    let mut s = selfi(SelfiConfig {
        target_update_rate: rate,
        ..config()
    });
    let (actor0, critic0) = (weights(s.target_actor()), weights(s.target_critic()));
    assert_eq!(actor0, weights(s.actor()));
    s.update(&batch).unwrap();
    assert_eq!(weights(s.target_actor()), actor0, "critic-only update");
    check(weights(s.target_critic()), &critic0, weights(s.critic()));
    let critic1 = weights(s.target_critic());
    s.update(&batch).unwrap();
    check(weights(s.target_actor()), &actor0, weights(s.actor()));
    check(weights(s.target_critic()), &critic1, weights(s.critic()));

    // TD3's schedule: both targets move only with the actor.
    let mut td3 = selfi(SelfiConfig {
        target_update_rate: rate,
        critic_target_every_update: false,
        ..config()
    });
    td3.update(&batch).unwrap();
    assert_eq!(weights(td3.target_actor()), actor0);
    assert_eq!(weights(td3.target_critic()), critic0);
    td3.update(&batch).unwrap();
    check(weights(td3.target_actor()), &actor0, weights(td3.actor()));
    check(
        weights(td3.target_critic()),
        &critic0,
        weights(td3.critic()),
    );
}

#[test]
fn terminated_stops_the_bootstrap_and_truncated_does_not() {
    let data = transitions(2, 9);
    let (mut cut, mut end) = (data[0].clone(), data[1].clone());
    cut.truncated = true;
    end.terminated = true;
    let s = selfi(config());
    let plain = s.td_target(&refs(&data)).unwrap();
    let flagged = s.td_target(&[&cut, &end]).unwrap();
    let gamma = s.config().gamma;
    // Same rows, same noise: the truncated row bootstraps as before ...
    assert_eq!(flagged.y[0], plain.y[0]);
    assert!((plain.y[0] - data[0].reward).abs() > 1e-4);
    // ... the terminated one is the reward alone.
    assert_eq!(flagged.y[1], data[1].reward);
    let expected = data[1].reward + gamma * plain.target_q1[1].min(plain.target_q2[1]);
    assert!((plain.y[1] - expected).abs() < 1e-6);
}

#[test]
fn exported_actor_is_versioned_and_loads_back_with_identical_outputs() {
    let data = transitions(16, 10);
    let batch = refs(&data);
    let mut s = selfi(config());
    assert_eq!(s.export_actor().unwrap().version, 0);
    for _ in 0..3 {
        s.update(&batch).unwrap();
    }
    let weights = s.export_actor().unwrap();
    assert_eq!(weights.version, 3);
    assert_eq!(weights.version, s.updates());
    let header = Checkpoint::from_bytes(Path::new("actor"), &weights.bytes).unwrap();
    assert_eq!(header.meta().method, "selfi");
    assert_eq!(header.meta().preset, "tiny");
    assert_eq!(header.meta().counters.get("version"), Some(&3));
    assert!(
        header
            .tensor_names()
            .iter()
            .all(|n| n.starts_with("actor."))
    );
    let device = cpu_device();
    let (actor, config) = weights.load_actor(&device).unwrap();
    assert_eq!(&config, s.policy_config());
    let input = |seed: u64| {
        let t = transitions(5, seed);
        (
            Tensor::<2>::from_data(
                TensorData::new(t.iter().flat_map(|t| t.features.clone()).collect(), [5, F]),
                &device,
            ),
            Tensor::<2>::from_data(
                TensorData::new(t.iter().flat_map(|t| t.prev_action).collect(), [5, 2]),
                &device,
            ),
            Tensor::<2>::ones([5, 1], &device) * 0.5,
        )
    };
    let (f, p, r) = input(11);
    let robot = actor
        .forward(f.clone(), p.clone(), r.clone())
        .try_into_vec_as::<f32>()
        .unwrap();
    let learner = s
        .actor()
        .valid()
        .forward(f, p, r)
        .try_into_vec_as::<f32>()
        .unwrap();
    assert_eq!(robot, learner);
    // Training moved the actor away from what was published before.
    let (_, fresh) = tiny_actor(1);
    let (f, p, r) = input(11);
    assert_ne!(
        fresh
            .valid()
            .forward(f, p, r)
            .try_into_vec_as::<f32>()
            .unwrap(),
        robot
    );
    let mut damaged = weights.clone();
    damaged.version = 4;
    assert!(
        damaged
            .load_actor(&device)
            .unwrap_err()
            .to_string()
            .contains("version")
    );
}

fn meta() -> CheckpointMeta {
    CheckpointMeta::new(
        "tiny",
        16,
        "selfi",
        ActorOutput::Sequence,
        serde_json::Value::Null,
    )
}

fn run(s: &mut Selfi, buffer: &ReplayBuffer, updates: std::ops::Range<u64>) -> Vec<Vec<f32>> {
    updates
        .map(|u| {
            let batch = buffer.sample(&mut step_rng(0, u), 8, 8);
            let stats = s.update(&batch).unwrap();
            stats.values.iter().map(|(_, v)| *v).collect()
        })
        .collect()
}

#[test]
fn a_resumed_run_is_bit_for_bit_the_uninterrupted_one() {
    let mut buffer = ReplayBuffer::new(
        std::num::NonZeroUsize::new(64).unwrap(),
        synthetic_transitions(
            40,
            SyntheticShape {
                feature_dim: F,
                points: 24,
                pedestrians: 0,
            },
            TransitionSource::Offline,
            12,
        ),
    );
    for t in transitions(40, 13) {
        buffer.push(t);
    }
    let mut straight = selfi(config());
    let all = run(&mut straight, &buffer, 0..6);

    let mut first = selfi(config());
    let head = run(&mut first, &buffer, 0..3);
    let mut writer = CheckpointWriter::new(meta());
    first.save(&mut writer).unwrap();
    let checkpoint = Checkpoint::from_bytes(Path::new("mem"), &writer.to_bytes().unwrap()).unwrap();
    let mut resumed = selfi(config());
    resumed.load(&checkpoint).unwrap();
    assert_eq!(resumed.updates(), 3);
    let tail = run(&mut resumed, &buffer, 3..6);

    // Bitwise (NaN marks the actor columns of critic-only updates).
    let bits = |rows: Vec<Vec<f32>>| -> Vec<Vec<u32>> {
        rows.into_iter()
            .map(|r| r.into_iter().map(f32::to_bits).collect())
            .collect()
    };
    assert_eq!(bits([head, tail].concat()), bits(all));
    assert_eq!(resumed.updates(), straight.updates());
    for (a, b) in [
        (
            weights(&straight.actor().valid()),
            weights(&resumed.actor().valid()),
        ),
        (
            weights(&straight.critic().valid()),
            weights(&resumed.critic().valid()),
        ),
        (
            weights(straight.target_actor()),
            weights(resumed.target_actor()),
        ),
        (
            weights(straight.target_critic()),
            weights(resumed.target_critic()),
        ),
    ] {
        assert_eq!(a, b);
    }
    // The published actors hold the same tensors (the headers' JSON order
    // and batch-norm state ids may differ).
    let published = |s: &Selfi| {
        let w = s.export_actor().unwrap();
        let c = Checkpoint::from_bytes(Path::new("actor"), &w.bytes).unwrap();
        let names: Vec<String> = c.tensor_names().iter().map(|n| n.to_string()).collect();
        let values: Vec<Vec<f32>> = names
            .iter()
            .map(|n| c.tensor(n).unwrap().values.clone())
            .collect();
        (w.version, names, values)
    };
    assert_eq!(published(&straight), published(&resumed));
}

#[test]
fn save_and_load_round_trip_and_a_foreign_checkpoint_changes_nothing() {
    let data = transitions(16, 14);
    let batch = refs(&data);
    let mut s = selfi(config());
    for _ in 0..2 {
        s.update(&batch).unwrap();
    }
    let mut writer = CheckpointWriter::new(meta());
    s.save(&mut writer).unwrap();
    let names = writer.tensor_names();
    for prefix in [
        "selfi.actor.",
        "selfi.target_actor.",
        "selfi.critic.q1.",
        "selfi.target_critic.q2.",
    ] {
        assert!(names.iter().any(|n| n.starts_with(prefix)), "{prefix}");
    }
    assert!(names.contains(&"optimizer.selfi.actor") && names.contains(&"optimizer.selfi.critic"));
    let checkpoint = Checkpoint::from_bytes(Path::new("mem"), &writer.to_bytes().unwrap()).unwrap();
    let mut other = selfi(SelfiConfig {
        seed: 5,
        ..config()
    });
    other.load(&checkpoint).unwrap();
    assert_eq!(
        weights(&other.critic().valid()),
        weights(&s.critic().valid())
    );
    assert_eq!(weights(other.target_critic()), weights(s.target_critic()));
    assert_eq!(other.updates(), 2);

    let empty = Checkpoint::from_bytes(
        Path::new("foreign.safetensors"),
        &CheckpointWriter::new(meta()).to_bytes().unwrap(),
    )
    .unwrap();
    let before = weights(s.actor());
    let err = s.load(&empty).unwrap_err().to_string();
    assert!(
        err.contains("foreign.safetensors") && err.contains("selfi.actor"),
        "{err}"
    );
    assert_eq!(weights(s.actor()), before);
    assert_eq!(s.updates(), 2);
}

#[test]
fn the_full_objective_with_a_pednet_stays_finite_and_the_columns_are_stable() {
    let shape = SyntheticShape {
        feature_dim: F,
        points: 64,
        pedestrians: 3,
    };
    let data = synthetic_transitions(12, shape, TransitionSource::Online, 15);
    let batch = refs(&data);
    let (policy_config, actor) = tiny_actor(2);
    let pednet = PedNetConfig::default().init(&cpu_device(), 3).unwrap();
    let c = SelfiConfig {
        objective: SacsonObjectiveConfig::default(),
        ..SelfiConfig::default()
    };
    assert!(Selfi::new(c.clone(), &policy_config, &actor, None, &cpu_device()).is_err());
    let mut s = Selfi::new(c, &policy_config, &actor, Some(pednet), &cpu_device()).unwrap();
    for u in 0..6 {
        let stats = s.update(&batch).unwrap();
        let names: Vec<&str> = stats.values.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, SELFI_COLUMNS);
        for (name, v) in &stats.values {
            let actor_column = name.starts_with("actor_");
            if actor_column && u % 2 == 0 {
                assert!(v.is_nan(), "{name} on a critic-only update");
            } else {
                assert!(v.is_finite(), "update {u}: {name} = {v}");
            }
        }
        // The default ramp starts small and grows.
        assert!((column(&stats, "w") - WSchedule::default().weight(u)).abs() < 1e-7);
    }
}

#[test]
fn bad_batches_are_refused_with_the_transition_named() {
    let mut s = selfi(config());
    assert!(s.update(&[]).unwrap_err().to_string().contains("empty"));
    let mut data = transitions(3, 16);
    data[2].next_features.pop();
    data[2].step = 77;
    let err = s.update(&refs(&data)).unwrap_err().to_string();
    assert!(
        err.contains("#2") && err.contains("step 77") && err.contains("next_features"),
        "{err}"
    );
    assert_eq!(s.updates(), 0);
    let single = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Single);
    let actor = single.init_seeded(&cpu_device(), 1).actor;
    assert!(Selfi::new(config(), &single, &actor, None, &cpu_device()).is_err());
}

#[test]
fn selfi_starts_from_the_actor_of_a_policy_checkpoint() {
    let dir = std::env::temp_dir().join(format!("selfi-online-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sacson.safetensors");
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let sacson = config.init_seeded(&cpu_device(), 21);
    sacson
        .save(&path, config.checkpoint_meta("sacson"))
        .unwrap();
    let checkpoint = Checkpoint::read(&path).unwrap();
    let s = Selfi::from_policy_checkpoint(SelfiConfig::default(), &checkpoint, None, &cpu_device());
    // The default objective has the pedestrian term: it needs a PedNet.
    assert!(s.unwrap_err().to_string().contains("PedNet"));
    let s =
        Selfi::from_policy_checkpoint(config_for_checkpoint(), &checkpoint, None, &cpu_device())
            .unwrap();
    let (actor, _) = s.export_actor().unwrap().load_actor(&cpu_device()).unwrap();
    let device = cpu_device();
    let t = transitions(4, 22);
    let f = Tensor::<2>::from_data(
        TensorData::new(t.iter().flat_map(|t| t.features.clone()).collect(), [4, F]),
        &device,
    );
    let p = Tensor::<2>::zeros([4, 2], &device);
    let r = Tensor::<2>::ones([4, 1], &device) * 0.5;
    let ours = actor.forward(f.clone(), p.clone(), r.clone());
    let theirs = sacson.actor.valid().forward(f, p, r);
    assert_eq!(
        ours.try_into_vec_as::<f32>().unwrap(),
        theirs.try_into_vec_as::<f32>().unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn config_for_checkpoint() -> SelfiConfig {
    SelfiConfig {
        objective: objective_without_pedestrians(),
        ..SelfiConfig::default()
    }
}

#[test]
fn the_update_benchmark_times_full_size_batches() {
    let (selfi, transitions) =
        selfi_learn::learn_bench::selfi_update_setup(NetworkPreset::Tiny, &cpu_device()).unwrap();
    assert_eq!(transitions.len(), 76);
    assert_eq!(selfi.config().batch_size(), 76);
    assert!(
        transitions
            .iter()
            .all(|t| t.objective.point_cloud.len() == 256 && t.objective.pedestrians.len() == 8)
    );
    let bench =
        selfi_learn::learn_bench::measure_selfi_updates(NetworkPreset::Tiny, 2, &cpu_device())
            .unwrap();
    assert_eq!((bench.batch, bench.updates), (76, 2));
    assert!(bench.updates_per_s().is_finite() && bench.updates_per_s() > 0.0);
    assert!(bench.to_string().contains("updates/s"));
}
