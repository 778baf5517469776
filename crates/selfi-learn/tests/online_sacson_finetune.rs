//! SACSoN with fine-tuning (SPEC S9.6) on the tiny preset: the actor keeps
//! climbing `J_sacson` without reward or critic, ignores the reward, exports
//! versioned weights, and resumes bit for bit.

mod online_support;

use std::path::Path;

use burn::module::Module;
use selfi_learn::ActorOutput;
use selfi_learn::backend::cpu_device;
use selfi_learn::checkpoint::{Checkpoint, CheckpointMeta, CheckpointWriter};
use selfi_learn::online::{
    Method, SacsonFinetune, SacsonFinetuneConfig, SyntheticShape, Transition, TransitionSource,
    synthetic_transitions,
};
use selfi_learn::pednet::PedNetConfig;
use selfi_learn::pretrain::SACSON_COLUMNS;

use online_support::{objective_without_pedestrians, tiny_actor, transitions, weights};

fn method(config: SacsonFinetuneConfig) -> SacsonFinetune {
    let (policy_config, actor) = tiny_actor(1);
    SacsonFinetune::new(config, &policy_config, &actor, None, &cpu_device()).unwrap()
}

fn config() -> SacsonFinetuneConfig {
    SacsonFinetuneConfig {
        learning_rate: 1e-3,
        objective: objective_without_pedestrians(),
        ..SacsonFinetuneConfig::default()
    }
}

#[test]
fn fine_tuning_climbs_j_and_ignores_the_reward() {
    let data = transitions(16, 1);
    let batch: Vec<&Transition> = data.iter().collect();
    let mut rewarded = data.clone();
    for t in &mut rewarded {
        t.reward = 100.0;
        t.terminated = true;
    }
    let rewarded: Vec<&Transition> = rewarded.iter().collect();
    let (mut a, mut b) = (method(config()), method(config()));
    let mut losses = Vec::new();
    for _ in 0..30 {
        let stats = a.update(&batch).unwrap();
        b.update(&rewarded).unwrap();
        let names: Vec<&str> = stats.values.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, SACSON_COLUMNS);
        assert!(stats.values.iter().all(|(_, v)| v.is_finite()));
        losses.push(stats.values[0].1);
    }
    assert!(
        losses[29] < losses[0] - 0.05,
        "-J {} -> {}",
        losses[0],
        losses[29]
    );
    assert_eq!(weights(&a.actor().valid()), weights(&b.actor().valid()));
    assert_eq!(a.updates(), 30);
}

#[test]
fn fine_tuning_exports_versioned_actors_and_resumes_bit_for_bit() {
    let data = transitions(16, 2);
    let batch: Vec<&Transition> = data.iter().collect();
    let mut straight = method(config());
    for _ in 0..4 {
        straight.update(&batch).unwrap();
    }
    let mut first = method(config());
    for _ in 0..2 {
        first.update(&batch).unwrap();
    }
    let meta = CheckpointMeta::new(
        "tiny",
        16,
        "sacson-ft",
        ActorOutput::Sequence,
        serde_json::Value::Null,
    );
    let mut writer = CheckpointWriter::new(meta);
    first.save(&mut writer).unwrap();
    let checkpoint = Checkpoint::from_bytes(Path::new("mem"), &writer.to_bytes().unwrap()).unwrap();
    let mut resumed = method(config());
    resumed.load(&checkpoint).unwrap();
    for _ in 0..2 {
        resumed.update(&batch).unwrap();
    }
    assert_eq!(
        weights(&straight.actor().valid()),
        weights(&resumed.actor().valid())
    );
    let exported = resumed.export_actor().unwrap();
    assert_eq!(exported.version, 4);
    let (actor, _) = exported.load_actor(&cpu_device()).unwrap();
    assert_eq!(weights(&actor.valid()), weights(&resumed.actor().valid()));
    assert_eq!(resumed.name(), "sacson-ft");
}

#[test]
fn the_pedestrian_term_needs_a_pednet_and_runs_with_one() {
    let (policy_config, actor) = tiny_actor(1);
    let full = SacsonFinetuneConfig::default();
    let err = SacsonFinetune::new(full.clone(), &policy_config, &actor, None, &cpu_device())
        .unwrap_err()
        .to_string();
    assert!(err.contains("pedestrian_weight"), "{err}");
    let pednet = PedNetConfig::default().init(&cpu_device(), 2).unwrap();
    let mut m =
        SacsonFinetune::new(full, &policy_config, &actor, Some(pednet), &cpu_device()).unwrap();
    let shape = SyntheticShape {
        feature_dim: 32,
        points: 32,
        pedestrians: 4,
    };
    let data = synthetic_transitions(8, shape, TransitionSource::Online, 3);
    let batch: Vec<&Transition> = data.iter().collect();
    let stats = m.update(&batch).unwrap();
    let pedestrian = stats.values[3].1;
    assert!(pedestrian.is_finite() && pedestrian < 0.0, "{pedestrian}");
}

#[test]
fn the_matched_reading_steps_the_actor_every_second_update_on_selfis_batches() {
    use selfi_learn::runtime::{BatchComposition, OnlineConfig, OnlineMethod};
    let data = transitions(16, 2);
    let batch: Vec<&Transition> = data.iter().collect();
    let mut every_second = method(SacsonFinetuneConfig {
        actor_step_every: 2,
        ..config()
    });
    let start = weights(every_second.actor());
    let first = every_second.update(&batch).unwrap();
    assert_eq!(
        weights(every_second.actor()),
        start,
        "update 1: no actor step"
    );
    assert!(first.values.iter().all(|(_, v)| v.is_nan()));
    let second = every_second.update(&batch).unwrap();
    assert_ne!(
        weights(every_second.actor()),
        start,
        "update 2: an actor step"
    );
    assert!(second.values.iter().all(|(_, v)| v.is_finite()));
    // Its one actor step is the paper reading's first (same batch, same start).
    let mut paper = method(config());
    paper.update(&batch).unwrap();
    assert_eq!(weights(paper.actor()), weights(every_second.actor()));
    assert_eq!(every_second.updates(), 2);

    // The run config: SELFI's 38 + 38 and policy delay for the matched method.
    let mut run = OnlineConfig {
        method: OnlineMethod::SacsonFtMatched,
        ..OnlineConfig::default()
    };
    assert_eq!(
        run.batch(),
        BatchComposition {
            online: 38,
            offline: 38
        }
    );
    assert_eq!(run.sacson_ft_config().actor_step_every, 2);
    assert_eq!(
        "sacson-ft-matched".parse::<OnlineMethod>().unwrap(),
        run.method
    );
    run.method = OnlineMethod::SacsonFt;
    assert_eq!(
        run.batch(),
        BatchComposition {
            online: 76,
            offline: 0
        }
    );
    assert_eq!(run.sacson_ft_config().actor_step_every, 1);
    let bad = SacsonFinetuneConfig {
        actor_step_every: 0,
        ..config()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("actor_step_every")
    );
}
