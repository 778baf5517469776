//! The `cargo fuzz` target `wire_decode` (`fuzz/`, outside the workspace)
//! on the stable toolchain: its case logic (`fuzz/src/wire_case.rs`,
//! included here by path, so CI compiles it against the current API) runs
//! on its seed corpus, valid messages of every kind framed with their
//! route, which it must accept, and on seeded mutations of them, which it
//! must survive, the checksum repair letting some reach the checks behind
//! the checksum.
//!
//! `SELFI_FUZZ_CORPUS=DIR` also writes the seeds to `DIR` (the corpus of a
//! fuzzing run; see `fuzz/README.md`):
//!
//! ```sh
//! SELFI_FUZZ_CORPUS=$PWD/fuzz/corpus/wire_decode \
//!   cargo test -p selfi-transport --test fuzz_seed_corpus
//! ```

mod common;
#[path = "../../../fuzz/src/wire_case.rs"]
mod wire_case;

use std::collections::BTreeMap;

use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_learn::runtime::{LearnerMessage, RobotMessage};
use selfi_transport::{Envelope, encode_learner_message, encode_robot_message};
use wire_case::{FEATURE_DIM, Outcome, Route, RouteKey, run};

/// The seeds: (file name, input).
fn seeds() -> Vec<(String, Vec<u8>)> {
    assert_eq!(FEATURE_DIM, common::FEATURE_DIM);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut out = Vec::new();
    for (i, (id, points, tracks)) in [(0, 0, 0), (3, 5, 2), (u32::MAX, 64, 1)]
        .into_iter()
        .enumerate()
    {
        let t = transition(&mut rng, id, points, tracks);
        let envelope = Envelope::new(fleet(), rng.random(), rng.random());
        let bytes = encode_robot_message(&envelope, &transition_message(t)).unwrap();
        let route = Route::of(RouteKey::Transitions, id, None);
        out.push((format!("transition-{i}"), route.frame(&bytes)));
    }
    for (i, id) in [0, 17].into_iter().enumerate() {
        let s = robot_status(&mut rng, id);
        let envelope = Envelope::new(fleet(), rng.random(), s.actor_version);
        let bytes = encode_robot_message(&envelope, &RobotMessage::Status(s)).unwrap();
        let route = Route::of(RouteKey::RobotStatus, id, None);
        out.push((format!("robot-status-{i}"), route.frame(&bytes)));
    }
    for (i, len) in [0, 33].into_iter().enumerate() {
        let w = weights(&mut rng, len);
        let version = w.weights.version;
        let envelope = Envelope::new(fleet(), rng.random(), version);
        let bytes = encode_learner_message(&envelope, &LearnerMessage::Weights(w)).unwrap();
        let newest = (i == 1).then(|| version - 1);
        let route = Route::of(RouteKey::Actor, 0, newest);
        out.push((format!("actor-weights-{i}"), route.frame(&bytes)));
    }
    let s = learner_status(&mut rng);
    let envelope = Envelope::new(fleet(), rng.random(), s.latest_version);
    let bytes = encode_learner_message(&envelope, &LearnerMessage::Status(s)).unwrap();
    let route = Route::of(RouteKey::LearnerStatus, 0, None);
    out.push(("learner-status-0".into(), route.frame(&bytes)));
    // The same inputs with the checksum repair on, for mutations to start from.
    let repaired: Vec<_> = out
        .iter()
        .map(|(name, input)| {
            let mut input = input.clone();
            input[0] |= 32;
            (format!("{name}-repair"), input)
        })
        .collect();
    out.extend(repaired);
    out
}

#[test]
fn the_fuzz_target_accepts_its_seeds_and_survives_their_mutations() {
    let seeds = seeds();
    for (name, input) in &seeds {
        let (route, _) = Route::split(input).unwrap();
        assert_eq!(route.frame(&input[wire_case::ROUTE_BYTES..]), *input);
        assert_eq!(run(input), Some(Outcome::Accepted), "seed {name}");
    }
    assert_eq!(run(&[0; wire_case::ROUTE_BYTES - 1]), None);

    // Byte edits and route edits: the checks inside `run` must hold.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut outcomes: BTreeMap<(bool, String), u64> = BTreeMap::new();
    for _ in 0..4000 {
        let (_, seed) = &seeds[rng.random_range(0..seeds.len())];
        let mut input = seed.clone();
        for _ in 0..rng.random_range(1..=3) {
            let at = rng.random_range(wire_case::ROUTE_BYTES..input.len());
            input[at] = rng.random();
        }
        if rng.random_bool(0.1) {
            input[0] ^= 1 << rng.random_range(0..5);
        }
        let repair = input[0] & 32 != 0;
        let outcome = match run(&input).unwrap() {
            Outcome::Accepted => "accepted".to_string(),
            Outcome::Refused(kind) => kind,
        };
        *outcomes.entry((repair, outcome)).or_default() += 1;
    }
    eprintln!("fuzz target on 4000 mutated seeds (repair, outcome): {outcomes:?}");
    let seen = |repair: bool, kind: &str| outcomes.contains_key(&(repair, kind.to_string()));
    assert!(seen(false, "wire_checksum"), "{outcomes:?}");
    assert!(!seen(true, "wire_checksum"), "{outcomes:?}");
    assert!(
        [
            "wire_layout",
            "non_finite",
            "wire_metadata",
            "rejected_out_of_bounds"
        ]
        .iter()
        .any(|k| seen(true, k)),
        "the repair reached no check behind the checksum: {outcomes:?}"
    );

    if let Some(dir) = std::env::var_os("SELFI_FUZZ_CORPUS") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, input) in &seeds {
            std::fs::write(dir.join(format!("seed-{name}")), input).unwrap();
        }
        eprintln!("wrote {} seeds to {}", seeds.len(), dir.display());
    }
}
