//! Fuzzing the wire format: mutated and random buffers through the decoder
//! and through `WireReceiver`, asserting that
//!
//! - nothing panics (each case runs under `catch_unwind`; a panic or a
//!   failed assertion is reported with the seed, the iteration, the key and
//!   the buffer's first bytes);
//! - the receiver agrees with the decoder (same error, or a key, fleet or
//!   validation error the decoder does not check);
//! - every accepted buffer is a real message: it passes the runtime's
//!   validation, and re-encoding it gives the same tensors and metadata
//!   (hence the same checksum) and decodes to the same message;
//! - each mutation family is refused by the check it is built to trip (its
//!   `must_see` outcomes each occur at least once) and, for most families,
//!   by nothing else (`only`).
//!
//! Families: bit flips (length prefix, JSON header, tensor data), byte
//! overwrites, truncations, extensions (also past the size limit), huge
//! declared header lengths, NaN/inf put into a float tensor with the
//! checksum recomputed, other format_version / schema_version values,
//! another fleet (metadata or key), another robot id in the metadata than
//! in the key, another robot's or kind's key, mangled keys, the wrong
//! direction, stale weights, consistent forgeries and JSON whitespace (both
//! must be accepted), metadata and tensor edits, payload byte edits,
//! data offsets summing to nearly 2^64 (they made safetensors 0.8 panic in
//! debug builds before `header_integers.rs`), random safetensors buffers
//! and random garbage.
//!
//! Run: `cargo test -p selfi-transport --test wire_fuzz -- --nocapture`
//! prints the outcomes of every family, its cost per case and the rate. By
//! default it runs 200,000 cases (`DEFAULT_ITERS`, about 9 s) on up to 4
//! threads. Measured in the debug profile (dependencies optimised) on the
//! 2-core development machine while two training runs shared it: 10^6
//! cases took 44.7 s and 48.7 s (22,000 and 21,000 cases/s on 2 threads),
//! but a 10^5 run under heavier load went at 12,000 cases/s (85 s per
//! 10^6), over the ~60 s budget of a routine test. Environment:
//!
//! - `SELFI_FUZZ_ITERS=1000000` (or more; the time is linear) for a longer
//!   run;
//! - `SELFI_FUZZ_SEED=<u64>` for other cases;
//! - `SELFI_FUZZ_CASE=<iteration>` runs that one case again. Iteration `i`
//!   draws from stream `i` of the seed's ChaCha8 generator, so a case is
//!   reproducible alone and the counts do not depend on the thread count.
//!
//! For longer, coverage-guided runs there is a `cargo fuzz` (libFuzzer)
//! target, `wire_decode`, in `fuzz/` (outside the workspace; nightly and
//! `cargo-fuzz`): it asserts the same invariants on arbitrary inputs, and
//! `tests/fuzz_seed_corpus.rs` runs its case logic here on stable and
//! writes its seed corpus (`fuzz/README.md`). These seeded families stay
//! the routine check: each is built to trip one check, so every check is
//! reached in every run, while libFuzzer finds its own way past the
//! structure (and past the checksum only with the target's repair bit).

mod common;
#[path = "wire_fuzz/generators.rs"]
mod generators;
#[path = "wire_fuzz/mutations.rs"]
mod mutations;

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

use common::*;
use generators::pick;
use mutations::{Base, Case, bases, mutate};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use selfi_learn::runtime::message_validation::{validate_learner_message, validate_robot_message};
use selfi_transport::{
    Decoded, Envelope, WireError, WireReceiver, decode_learner_message, decode_robot_message,
    encode_learner_message, encode_robot_message,
};

/// Cases per run without `SELFI_FUZZ_ITERS` (see the header for the rate).
const DEFAULT_ITERS: u64 = 200_000;

/// Seed without `SELFI_FUZZ_SEED`.
const DEFAULT_SEED: u64 = 0x5e1f_f022;

/// Fewest cases for which every family's `must_see` outcomes are asserted.
const MIN_ITERS_FOR_COVERAGE: u64 = 50_000;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Family {
    BitFlipPrefix,
    BitFlipHeader,
    BitFlipData,
    ByteOverwrite,
    Truncate,
    Extend,
    HugeHeaderLength,
    NonFinite,
    FormatVersion,
    SchemaVersion,
    FleetInMetadata,
    FleetInKey,
    RobotIdInMetadata,
    KeyOfAnother,
    BadKey,
    Direction,
    StaleWeights,
    ConsistentForgery,
    JsonWhitespace,
    MetadataEdit,
    TensorEdit,
    ValueEdit,
    HugeOffsets,
    RandomSafetensors,
    Garbage,
}

/// What a family must produce: each of `must_see` at least once, and
/// nothing outside `only` (where given). `accepted` is an outcome too.
struct Expect {
    must_see: &'static [&'static str],
    only: Option<&'static [&'static str]>,
}

const fn strict(labels: &'static [&'static str]) -> Expect {
    Expect {
        must_see: labels,
        only: Some(labels),
    }
}

const fn loose(must_see: &'static [&'static str]) -> Expect {
    Expect {
        must_see,
        only: None,
    }
}

impl Family {
    pub(crate) const ALL: [Family; 25] = [
        Family::BitFlipPrefix,
        Family::BitFlipHeader,
        Family::BitFlipData,
        Family::ByteOverwrite,
        Family::Truncate,
        Family::Extend,
        Family::HugeHeaderLength,
        Family::NonFinite,
        Family::FormatVersion,
        Family::SchemaVersion,
        Family::FleetInMetadata,
        Family::FleetInKey,
        Family::RobotIdInMetadata,
        Family::KeyOfAnother,
        Family::BadKey,
        Family::Direction,
        Family::StaleWeights,
        Family::ConsistentForgery,
        Family::JsonWhitespace,
        Family::MetadataEdit,
        Family::TensorEdit,
        Family::ValueEdit,
        Family::HugeOffsets,
        Family::RandomSafetensors,
        Family::Garbage,
    ];

    fn expect(self) -> Expect {
        match self {
            Family::BitFlipPrefix => strict(&[
                "wire_header_too_large",
                "wire_truncated",
                "wire_safetensors",
            ]),
            Family::BitFlipHeader => loose(&["wire_safetensors", "wire_checksum"]),
            Family::BitFlipData => strict(&["wire_checksum"]),
            Family::ByteOverwrite => loose(&["wire_checksum", "wire_safetensors"]),
            Family::Truncate => strict(&["wire_truncated", "wire_safetensors"]),
            Family::Extend => strict(&["wire_safetensors", "wire_too_large"]),
            Family::HugeHeaderLength => strict(&["wire_header_too_large"]),
            Family::NonFinite => strict(&["non_finite"]),
            Family::FormatVersion => strict(&["wire_format_version", "wire_metadata"]),
            Family::SchemaVersion => strict(&["schema_version", "wire_metadata"]),
            Family::FleetInMetadata => strict(&["wire_fleet", "wire_metadata"]),
            Family::FleetInKey => strict(&["wire_fleet"]),
            Family::RobotIdInMetadata => strict(&["wire_key", "wire_metadata"]),
            Family::KeyOfAnother => strict(&["wire_key"]),
            Family::BadKey => Expect {
                must_see: &["wire_key"],
                only: Some(&["wire_key", "wire_fleet"]),
            },
            Family::Direction => strict(&["wire_kind"]),
            Family::StaleWeights => strict(&["rejected_stale_weights"]),
            Family::ConsistentForgery | Family::JsonWhitespace => strict(&["accepted"]),
            Family::MetadataEdit => loose(&[
                "wire_metadata",
                "wire_kind",
                "wire_not_a_message",
                "wire_checksum",
                "accepted",
            ]),
            Family::TensorEdit => loose(&["wire_layout", "rejected_length", "accepted"]),
            Family::ValueEdit => loose(&["wire_flag", "rejected_out_of_bounds", "accepted"]),
            Family::HugeOffsets => strict(&["wire_safetensors"]),
            Family::RandomSafetensors => loose(&["wire_metadata", "wire_layout"]),
            Family::Garbage => strict(&[
                "wire_truncated",
                "wire_header_too_large",
                "wire_safetensors",
            ]),
        }
    }
}

/// The outcome name of an error: its `kind()`, or `rejected_<kind>` for a
/// refusal by the runtime's validation.
fn label(e: &WireError) -> String {
    match e {
        WireError::Rejected(r) => format!("rejected_{}", r.kind()),
        other => other.kind().to_string(),
    }
}

#[derive(Debug)]
struct Receivers {
    learner: WireReceiver,
    robot: WireReceiver,
}

fn receivers() -> Receivers {
    Receivers {
        learner: learner_receiver(),
        robot: robot_receiver(),
    }
}

// ---- running a case ----

/// The outcome of `case`, after checking the receiver against the decoder
/// and every accepted message against validation and a re-encoding.
fn outcome(case: &Case, rx: &Receivers) -> String {
    if case.to_learner {
        let limits = rx.learner.wire_limits();
        let decoded = decode_robot_message(&case.bytes, limits);
        let received = rx.learner.robot_message(&case.key, &case.bytes);
        agree(&decoded, &received);
        match received {
            Ok(d) => {
                validate_robot_message(&d.message, &common::limits())
                    .expect("an accepted message passes validation");
                let h = &d.header;
                let envelope = Envelope::new(h.fleet.clone(), h.sequence, h.policy_version);
                let again = encode_robot_message(&envelope, &d.message).expect("it re-encodes");
                same_content(&again, &case.bytes);
                assert_eq!(decode_robot_message(&again, limits).unwrap(), d);
                "accepted".into()
            }
            Err(e) => label(&e),
        }
    } else {
        let limits = rx.robot.wire_limits();
        let decoded = decode_learner_message(&case.bytes, limits);
        let received = rx
            .robot
            .learner_message(&case.key, &case.bytes, case.newest);
        agree(&decoded, &received);
        match received {
            Ok(d) => {
                validate_learner_message(&d.message, case.newest, &common::limits())
                    .expect("an accepted message passes validation");
                let h = &d.header;
                let envelope = Envelope::new(h.fleet.clone(), h.sequence, h.policy_version);
                let again = encode_learner_message(&envelope, &d.message).expect("it re-encodes");
                same_content(&again, &case.bytes);
                assert_eq!(decode_learner_message(&again, limits).unwrap(), d);
                "accepted".into()
            }
            Err(e) => label(&e),
        }
    }
}

/// The receiver refuses what the decoder refuses, with the same error
/// unless its key check came first; what it refuses after decoding is a
/// key, fleet or validation matter.
fn agree<M: PartialEq + std::fmt::Debug>(
    decoded: &Result<Decoded<M>, WireError>,
    received: &Result<Decoded<M>, WireError>,
) {
    match (decoded, received) {
        (Ok(d), Ok(r)) => assert_eq!(d, r),
        (Ok(_), Err(r)) => assert!(
            matches!(
                r,
                WireError::Key(_)
                    | WireError::WrongKey { .. }
                    | WireError::WrongFleet { .. }
                    | WireError::Rejected(_)
            ),
            "decoded, but the receiver refused it: {r}"
        ),
        (Err(d), Err(r)) => assert!(
            r == d || matches!(r, WireError::Key(_) | WireError::WrongFleet { .. }),
            "decoder: {d}; receiver: {r}"
        ),
        (Err(d), Ok(_)) => panic!("the receiver accepted what the decoder refused: {d}"),
    }
}

/// Two buffers hold the same tensors (names, dtypes, shapes, bytes) and the
/// same metadata (the checksum included).
fn same_content(a: &[u8], b: &[u8]) {
    assert_eq!(
        Raw::split(a),
        Raw::split(b),
        "re-encoding an accepted buffer changed its content"
    );
}

type Counts = BTreeMap<(Family, String), u64>;

/// Seconds spent in each family's cases (all threads together).
type Seconds = BTreeMap<Family, f64>;

/// Case `i` of `seed`: its family and buffer.
fn case(seed: u64, i: u64, bases: &[Base]) -> (Family, Case) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i);
    let family = *pick(&mut rng, &Family::ALL);
    (family, mutate(family, bases, &mut rng))
}

fn run_one(seed: u64, i: u64, bases: &[Base], rx: &Receivers) -> (Family, String) {
    let (family, case) = case(seed, i, bases);
    if std::env::var_os("SELFI_FUZZ_CASE").is_some() {
        eprintln!("{family:?}: {case:?}");
    }
    match catch_unwind(AssertUnwindSafe(|| outcome(&case, rx))) {
        Ok(label) => (family, label),
        Err(payload) => {
            let message = payload
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| payload.downcast_ref::<&str>().copied())
                .unwrap_or("(no message)");
            let head = &case.bytes[..case.bytes.len().min(96)];
            panic!(
                "SELFI_FUZZ_SEED={seed} SELFI_FUZZ_CASE={i} ({family:?}, to the {}): {message}\n\
                 key `{}`, newest {:?}, {} bytes, first {}: {head:02x?}",
                if case.to_learner { "learner" } else { "robot" },
                case.key,
                case.newest,
                case.bytes.len(),
                head.len(),
            );
        }
    }
}

/// Runs cases `range` on `threads` threads; the counts do not depend on
/// `threads`.
fn run(seed: u64, range: std::ops::Range<u64>, threads: u64) -> (Counts, Seconds) {
    let bases = bases();
    let chunk = (range.end - range.start).div_ceil(threads.max(1)).max(1);
    let parts: Vec<(Counts, Seconds)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads.max(1))
            .map(|t| {
                let bases = &bases;
                let start = range.start + t * chunk;
                let end = (start + chunk).min(range.end);
                scope.spawn(move || {
                    let rx = receivers();
                    let (mut counts, mut seconds) = (Counts::new(), Seconds::new());
                    for i in start..end {
                        let started = Instant::now();
                        let (family, label) = run_one(seed, i, bases, &rx);
                        *seconds.entry(family).or_default() += started.elapsed().as_secs_f64();
                        *counts.entry((family, label)).or_default() += 1;
                    }
                    (counts, seconds)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let (mut counts, mut seconds) = (Counts::new(), Seconds::new());
    for (part, part_seconds) in parts {
        for (k, v) in part {
            *counts.entry(k).or_default() += v;
        }
        for (k, v) in part_seconds {
            *seconds.entry(k).or_default() += v;
        }
    }
    (counts, seconds)
}

fn env_u64(name: &str) -> Option<u64> {
    let value = std::env::var(name).ok()?;
    Some(
        value
            .trim()
            .replace('_', "")
            .parse()
            .unwrap_or_else(|_| panic!("{name}={value:?} is not a whole number")),
    )
}

#[test]
fn mutated_and_random_buffers_never_panic_and_accepted_ones_are_real_messages() {
    let seed = env_u64("SELFI_FUZZ_SEED").unwrap_or(DEFAULT_SEED);
    let range = match env_u64("SELFI_FUZZ_CASE") {
        Some(i) => i..i + 1,
        None => 0..env_u64("SELFI_FUZZ_ITERS").unwrap_or(DEFAULT_ITERS),
    };
    let iters = range.end - range.start;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get().min(4)) as u64;
    let started = Instant::now();
    let (counts, seconds_by_family) = run(seed, range, threads);
    let seconds = started.elapsed().as_secs_f64();

    let mut by_family: BTreeMap<Family, BTreeMap<&str, u64>> = BTreeMap::new();
    for ((family, label), n) in &counts {
        by_family
            .entry(*family)
            .or_default()
            .insert(label.as_str(), *n);
    }
    eprintln!(
        "wire fuzz: {iters} cases, seed {seed}, {threads} threads, {seconds:.1} s, {:.0} cases/s",
        iters as f64 / seconds
    );
    for (family, seen) in &by_family {
        let cases: u64 = seen.values().sum();
        let micros = 1e6 * seconds_by_family[family] / cases as f64;
        eprintln!("  {family:?} ({micros:.0} us/case): {seen:?}");
    }
    assert_eq!(counts.values().sum::<u64>(), iters);
    for family in Family::ALL {
        let empty = BTreeMap::new();
        let seen = by_family.get(&family).unwrap_or(&empty);
        let expect = family.expect();
        if let Some(only) = expect.only {
            for (label, n) in seen {
                assert!(
                    only.contains(label),
                    "{family:?} gave `{label}` {n} times; expected only {only:?} (all: {seen:?})"
                );
            }
        }
        if iters >= MIN_ITERS_FOR_COVERAGE {
            for label in expect.must_see {
                assert!(
                    seen.contains_key(label),
                    "{family:?} never gave `{label}` in {iters} cases: {seen:?}"
                );
            }
        }
    }
}

#[test]
fn fuzz_cases_are_reproducible_and_independent_of_threads() {
    let seed = 99;
    assert_eq!(run(seed, 0..3000, 1).0, run(seed, 0..3000, 3).0);
    let bases = bases();
    let (f1, c1) = case(seed, 1234, &bases);
    let (f2, c2) = case(seed, 1234, &bases);
    assert_eq!((f1, &c1.bytes, &c1.key), (f2, &c2.bytes, &c2.key));
}
