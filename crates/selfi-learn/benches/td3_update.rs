//! Updates per second of the single-step TD3 baselines' learner (SPEC S9.2–5,
//! `online/td3_agent.rs`) at batch 76 with cached features, on the `cpu`
//! preset (and `tiny` for scale): FastRLAP-shaped (fresh single-step actor
//! and critics) and Residual RL-shaped (the same plus a frozen sequence base
//! evaluated at `s` and `s'`). One thread, as `selfi_update`, whose SELFI
//! numbers it is compared with in docs/baselines.md.
//!
//! Run: `cargo bench -p selfi-learn --bench td3_update`
//!
//! Each sample is two updates (a critic-only one and one with the delayed
//! actor step), counted as two items, so divan's throughput is updates/s.

use divan::Bencher;
use selfi_learn::online::{
    SyntheticShape, Td3Agent, Td3Config, Td3Start, Transition, TransitionSource,
    synthetic_transitions,
};
use selfi_learn::residual_policy::residual_bounds;
use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig, cpu_device};

fn main() {
    divan::main();
}

/// A TD3 learner on `preset` (with a frozen base when `residual`) and 76
/// synthetic transitions.
fn setup(preset: NetworkPreset, residual: bool) -> (Td3Agent, Vec<Transition>) {
    let device = cpu_device();
    let single = PolicyConfig::from_preset(preset, ActorOutput::Single);
    let actor = single.init_seeded(&device, 1).actor;
    let (policy_config, base) = if residual {
        let base_config = preset.actor(ActorOutput::Sequence);
        let base = PolicyConfig::from_preset(preset, ActorOutput::Sequence)
            .init_seeded(&device, 2)
            .actor;
        let residual_actor = single
            .actor
            .clone()
            .with_bounds(residual_bounds(base_config.bounds));
        (
            single.clone().with_residual(residual_actor, base_config),
            Some(base),
        )
    } else {
        (single.clone(), None)
    };
    let start = Td3Start {
        policy_config,
        actor,
        base,
        critic: None,
    };
    let agent = Td3Agent::new("bench", Td3Config::default(), 0, start, &device).unwrap();
    let shape = SyntheticShape::dataset(preset.encoder().feature_dim());
    let transitions = synthetic_transitions(76, shape, TransitionSource::Online, 3);
    (agent, transitions)
}

fn bench(bencher: Bencher, preset: NetworkPreset, residual: bool) {
    let (mut agent, transitions) = setup(preset, residual);
    let batch: Vec<&Transition> = transitions.iter().collect();
    agent.update(&batch).unwrap();
    agent.update(&batch).unwrap();
    bencher
        .counter(divan::counter::ItemsCount::new(2usize))
        .bench_local(|| {
            agent.update(&batch).unwrap();
            agent.update(&batch).unwrap()
        });
}

#[divan::bench(args = [NetworkPreset::Tiny, NetworkPreset::Cpu], sample_count = 20)]
fn fastrlap_update_batch76(bencher: Bencher, preset: NetworkPreset) {
    bench(bencher, preset, false);
}

#[divan::bench(args = [NetworkPreset::Tiny, NetworkPreset::Cpu], sample_count = 20)]
fn residual_rl_update_batch76(bencher: Bencher, preset: NetworkPreset) {
    bench(bencher, preset, true);
}
