//! The mutation families of `wire_fuzz.rs`: the valid messages they start
//! from, and how each family turns one into a case.

use std::collections::{BTreeSet, HashMap};

use rand::seq::index::sample;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safetensors::Dtype;
use selfi_learn::runtime::{LearnerMessage, RobotMessage};
use selfi_transport::layout::{self, Dim};
use selfi_transport::wire::meta_keys;
use selfi_transport::{
    Envelope, MessageKind, WireLimits, encode_learner_message, encode_robot_message, keys,
};

use crate::Family;
use crate::common::*;
use crate::generators::*;

/// A valid message to mutate.
#[derive(Debug)]
pub(crate) struct Base {
    bytes: Vec<u8>,
    raw: Raw,
    key: String,
    kind: MessageKind,
    robot_id: Option<u32>,
    /// Version of weights (`actor_weights` only).
    weights_version: Option<u64>,
}

/// One buffer, where it arrives, and the receiving robot's newest weights.
#[derive(Debug)]
pub(crate) struct Case {
    pub(crate) bytes: Vec<u8>,
    pub(crate) key: String,
    pub(crate) to_learner: bool,
    pub(crate) newest: Option<u64>,
}

// ---- the valid messages that are mutated ----

pub(crate) fn bases() -> Vec<Base> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut out = Vec::new();
    let mut push = |bytes: Vec<u8>, key: String, kind, robot_id, weights_version| {
        let raw = Raw::split(&bytes);
        out.push(Base {
            bytes,
            raw,
            key,
            kind,
            robot_id,
            weights_version,
        });
    };
    for i in 0..24 {
        let id = [0, 1, 3, 17, u32::MAX, rng.random()][i % 6];
        let points = if i == 5 { 64 } else { rng.random_range(0..=8) };
        let tracks = rng.random_range(0..=2);
        let t = transition(&mut rng, id, points, tracks);
        let envelope = Envelope::new(fleet(), rng.random(), rng.random());
        let bytes = encode_robot_message(&envelope, &transition_message(t)).unwrap();
        let key = keys::transitions(&fleet(), id);
        push(bytes, key, MessageKind::Transition, Some(id), None);
    }
    for id in [0, 2, 9, u32::MAX, 4, 5, 6, 7] {
        let s = robot_status(&mut rng, id);
        let envelope = Envelope::new(fleet(), rng.random(), s.actor_version);
        let bytes = encode_robot_message(&envelope, &RobotMessage::Status(s)).unwrap();
        let key = keys::robot_status(&fleet(), id);
        push(bytes, key, MessageKind::RobotStatus, Some(id), None);
    }
    for len in [0, 1, 7, 8, 16, 33, 64, 64] {
        let w = weights(&mut rng, len);
        let version = w.weights.version;
        let envelope = Envelope::new(fleet(), rng.random(), version);
        let bytes = encode_learner_message(&envelope, &LearnerMessage::Weights(w)).unwrap();
        let key = keys::actor(&fleet());
        push(bytes, key, MessageKind::ActorWeights, None, Some(version));
    }
    for _ in 0..8 {
        let s = learner_status(&mut rng);
        let envelope = Envelope::new(fleet(), rng.random(), s.latest_version);
        let bytes = encode_learner_message(&envelope, &LearnerMessage::Status(s)).unwrap();
        let key = keys::learner_status(&fleet());
        push(bytes, key, MessageKind::LearnerStatus, None, None);
    }
    out
}

// ---- the mutations ----

pub(crate) fn mutate(family: Family, bases: &[Base], rng: &mut ChaCha8Rng) -> Case {
    let robot: Vec<&Base> = bases.iter().filter(|b| b.robot_id.is_some()).collect();
    let weights: Vec<&Base> = bases
        .iter()
        .filter(|b| b.weights_version.is_some())
        .collect();
    let all: Vec<&Base> = bases.iter().collect();
    let base = *match family {
        Family::NonFinite | Family::RobotIdInMetadata => pick(rng, &robot),
        Family::StaleWeights => pick(rng, &weights),
        _ => pick(rng, &all),
    };
    let mut case = Case {
        bytes: base.bytes.clone(),
        key: base.key.clone(),
        to_learner: base.kind.from_robot(),
        newest: None,
    };
    let mut raw = base.raw.clone();
    let n = header_len(&base.bytes);
    let len = base.bytes.len();
    match family {
        Family::BitFlipPrefix => {
            let mut mask = 0u64;
            let flips = rng.random_range(1..=4);
            for bit in sample(rng, 64, flips) {
                mask |= 1 << bit;
            }
            let flipped = (header_len(&case.bytes) as u64) ^ mask;
            case.bytes[..8].copy_from_slice(&flipped.to_le_bytes());
        }
        Family::BitFlipHeader => flip_bits(rng, &mut case.bytes[8..8 + n]),
        Family::BitFlipData => flip_bits(rng, &mut case.bytes[8 + n..]),
        Family::ByteOverwrite => {
            for _ in 0..rng.random_range(1..=16) {
                let at = rng.random_range(0..len);
                case.bytes[at] = rng.random();
            }
        }
        Family::Truncate => case.bytes.truncate(rng.random_range(0..len)),
        Family::Extend => {
            let limit = WireLimits::for_robot_messages(&limits()).max_message_bytes;
            if case.to_learner && rng.random_bool(0.05) {
                let extra = limit - len + 1 + rng.random_range(0..64);
                case.bytes.resize(len + extra, 0);
            } else {
                let extra = rng.random_range(1..=64);
                case.bytes.extend(random_bytes(rng, extra));
            }
        }
        Family::HugeHeaderLength => {
            let declared = match rng.random_range(0..5) {
                0 => u64::MAX,
                1 => u64::MAX - 7,
                2 => 1 << 63,
                3 => (16 << 10) + 1,
                _ => rng.random_range((16 << 10) + 1..=u64::MAX),
            };
            case.bytes[..8].copy_from_slice(&declared.to_le_bytes());
        }
        Family::NonFinite => {
            let floats: Vec<usize> = (0..raw.tensors.len())
                .filter(|&i| raw.tensors[i].1 == Dtype::F32 && !raw.tensors[i].3.is_empty())
                .collect();
            let t = &mut raw.tensors[*pick(rng, &floats)];
            let at = 4 * rng.random_range(0..t.3.len() / 4);
            let sign = if rng.random() { 0x8000_0000 } else { 0 };
            let bits = match rng.random_range(0..4) {
                0 => 0x7fc0_0000 | rng.random_range(0..1 << 22), // quiet NaNs
                1 => 0x7f80_0000 | rng.random_range(1..1 << 22), // NaNs, some signalling
                _ => 0x7f80_0000,                                // infinity
            } | sign;
            t.3[at..at + 4].copy_from_slice(&f32::from_bits(bits).to_le_bytes());
            case.bytes = raw.join();
        }
        Family::FormatVersion | Family::SchemaVersion => {
            let key = if family == Family::FormatVersion {
                meta_keys::FORMAT_VERSION
            } else {
                meta_keys::SCHEMA_VERSION
            };
            let value = other_u32_value(rng, &raw.metadata[key]);
            raw.metadata.insert(key.into(), value);
            case.bytes = raw.join();
        }
        Family::FleetInMetadata => {
            let fleet = if rng.random() {
                other_valid_fleet(rng)
            } else {
                bad_fleet(rng)
            };
            raw.metadata.insert(meta_keys::FLEET.into(), fleet);
            case.bytes = raw.join();
        }
        Family::FleetInKey => {
            let other = other_valid_fleet(rng);
            case.key = case
                .key
                .replacen(&format!("selfi/{FLEET}/"), &format!("selfi/{other}/"), 1);
        }
        Family::RobotIdInMetadata => {
            let value = other_u32_value(rng, &raw.metadata[meta_keys::ROBOT_ID]);
            raw.metadata.insert(meta_keys::ROBOT_ID.into(), value);
            case.bytes = raw.join();
        }
        Family::KeyOfAnother => {
            case.key = loop {
                let kind = *pick(rng, &MessageKind::ALL[..]);
                let id = if rng.random() {
                    rng.random()
                } else {
                    base.robot_id.unwrap_or(0)
                };
                let key = key_of(kind, id);
                if key != base.key {
                    break key;
                }
            };
        }
        Family::BadKey => {
            case.key = loop {
                let key = match rng.random_range(0..4) {
                    0 | 1 => mangle(rng, &base.key),
                    2 => random_text(rng, 40),
                    _ => [
                        "selfi/lab-1/*/transitions",
                        "selfi/lab-1/**",
                        "selfi/lab-1/$*/status",
                        "selfi/lab-1/policy/actor/extra",
                        "/selfi/lab-1/policy/actor",
                    ][rng.random_range(0..5)]
                    .to_string(),
                };
                if key != base.key {
                    break key;
                }
            };
        }
        Family::Direction => case.to_learner = !case.to_learner,
        Family::StaleWeights => {
            let version = base.weights_version.unwrap();
            case.newest = Some(if rng.random_bool(0.1) {
                u64::MAX
            } else {
                version.saturating_add(rng.random_range(0..3))
            });
        }
        Family::ConsistentForgery => {
            raw.metadata
                .insert(meta_keys::SEQUENCE.into(), rng.random::<u64>().to_string());
            raw.metadata.insert(
                meta_keys::POLICY_VERSION.into(),
                rng.random::<u64>().to_string(),
            );
            if base.robot_id.is_some() {
                let id: u32 = rng.random();
                raw.metadata
                    .insert(meta_keys::ROBOT_ID.into(), id.to_string());
                case.key = key_of(base.kind, id);
            }
            case.bytes = raw.join();
        }
        Family::JsonWhitespace => {
            let mut header = base.bytes[8..8 + n].to_vec();
            if rng.random() {
                while header.last() == Some(&b' ') {
                    header.pop();
                }
            }
            // Base headers have no `,` `:` `{` `[` inside strings.
            let spots: Vec<usize> = (0..header.len())
                .filter(|&i| matches!(header[i], b',' | b':' | b'{' | b'['))
                .map(|i| i + 1)
                .collect();
            let mut chosen: Vec<usize> = (0..rng.random_range(1..=8))
                .map(|_| *pick(rng, &spots))
                .collect();
            chosen.sort_unstable_by(|a, b| b.cmp(a));
            for at in chosen {
                header.insert(at, *pick(rng, &b" \t\n\r"[..]));
            }
            case.bytes = with_header(&header, &base.bytes[8 + n..]);
        }
        Family::MetadataEdit => case.bytes = edit_metadata(rng, raw),
        Family::TensorEdit => {
            edit_tensors(rng, &mut raw);
            case.bytes = raw.join();
        }
        Family::ValueEdit => {
            let filled: Vec<usize> = (0..raw.tensors.len())
                .filter(|&i| !raw.tensors[i].3.is_empty())
                .collect();
            let t = &mut raw.tensors[*pick(rng, &filled)];
            for _ in 0..rng.random_range(1..=4) {
                let at = rng.random_range(0..t.3.len());
                t.3[at] = rng.random();
            }
            case.bytes = raw.join();
        }
        Family::HugeOffsets => case.bytes = huge_offsets(rng, &raw),
        Family::RandomSafetensors => {
            (case.bytes, case.key, case.to_learner) = random_safetensors(rng, bases);
        }
        Family::Garbage => case.bytes = garbage(rng),
    }
    case
}

/// Flips 1 to 8 distinct bits of `bytes`.
fn flip_bits(rng: &mut ChaCha8Rng, bytes: &mut [u8]) {
    let bits = bytes.len() * 8;
    let flips = rng.random_range(1..=8).min(bits);
    for bit in sample(rng, bits, flips) {
        bytes[bit / 8] ^= 1 << (bit % 8);
    }
}

/// Removes, adds, replaces or renames one metadata entry (checksum
/// recomputed unless the entry is the checksum).
fn edit_metadata(rng: &mut ChaCha8Rng, mut raw: Raw) -> Vec<u8> {
    let mut keys: Vec<String> = raw.metadata.keys().cloned().collect();
    keys.sort();
    let key = pick(rng, &keys).clone();
    let value = |rng: &mut ChaCha8Rng, current: &str| match rng.random_range(0..3) {
        0 => rng.random_range(0..1000u64).to_string(),
        1 => random_text(rng, 24),
        _ => mangle(rng, current),
    };
    match rng.random_range(0..4) {
        0 => {
            raw.metadata.remove(&key);
        }
        1 => {
            let name = format!("x{}", random_text(rng, 8));
            let v = value(rng, "");
            raw.metadata.insert(name, v);
        }
        2 => {
            let v = value(rng, &raw.metadata[&key]);
            raw.metadata.insert(key.clone(), v);
        }
        _ => {
            let v = raw.metadata.remove(&key).unwrap();
            let name = if rng.random() {
                pick(rng, &meta_keys::ALL[..]).to_string()
            } else {
                mangle(rng, &key)
            };
            raw.metadata.insert(name, v);
        }
    }
    if key == meta_keys::CHECKSUM {
        raw.join_as_is(raw.metadata.clone())
    } else {
        raw.join()
    }
}

/// Changes one tensor's dtype or shape (data refitted), removes, adds or
/// renames one.
fn edit_tensors(rng: &mut ChaCha8Rng, raw: &mut Raw) {
    let names: BTreeSet<String> = raw.tensors.iter().map(|t| t.0.clone()).collect();
    let fresh = |rng: &mut ChaCha8Rng| loop {
        let name = match rng.random_range(0..3) {
            0 => pick(rng, layout::TRANSITION).name.to_string(),
            1 => pick(rng, layout::ACTOR_WEIGHTS).name.to_string(),
            _ => format!("t{}", random_text(rng, 6)),
        };
        if !names.contains(&name) && name != "__metadata__" {
            break name;
        }
    };
    let i = rng.random_range(0..raw.tensors.len());
    match rng.random_range(0..6) {
        0 => {
            let t = &mut raw.tensors[i];
            let old = t.1;
            while t.1 == old {
                t.1 = random_dtype(rng);
            }
            refit(t, rng);
        }
        1 => {
            let t = &mut raw.tensors[i];
            t.2 = random_shape(rng);
            refit(t, rng);
        }
        2 | 3 => {
            // The first dimension one larger or smaller: a free one may
            // still fit the layout.
            let t = &mut raw.tensors[i];
            if let Some(first) = t.2.first_mut() {
                *first = if *first > 0 && rng.random() {
                    *first - 1
                } else {
                    *first + 1
                };
            } else {
                t.2 = vec![1];
            }
            refit(t, rng);
        }
        4 => {
            if rng.random() {
                raw.tensors.remove(i);
            } else {
                let name = fresh(rng);
                let mut t = (name, random_dtype(rng), random_shape(rng), Vec::new());
                refit(&mut t, rng);
                raw.tensors.push(t);
            }
        }
        _ => raw.tensors[i].0 = fresh(rng),
    }
}

/// A header by hand: up to 12 `U8` tensors whose data offsets run to
/// nearly `2^64` (or are random), with the base's metadata and a few bytes
/// of data.
fn huge_offsets(rng: &mut ChaCha8Rng, raw: &Raw) -> Vec<u8> {
    let largest = (1u64 << 61) - 1; // largest U8 tensor safetensors sizes
    let mut spans: Vec<(u64, u64)> = Vec::new();
    match rng.random_range(0..3) {
        0 => {
            let mut end = 0u64;
            for i in 0..rng.random_range(8..=12) {
                let size = match i {
                    0 => largest - rng.random_range(0..=1000),
                    1..8 => largest,
                    _ => 0,
                };
                spans.push((end, end + size));
                end += size;
            }
        }
        1 => {
            let size = rng.random_range(1 << 20..=largest);
            spans.push((0, size));
        }
        _ => {
            for _ in 0..rng.random_range(1..=4) {
                let (a, b) = (rng.random::<u64>(), rng.random::<u64>());
                spans.push((a.min(b), a.max(b)));
            }
        }
    }
    let mut meta: Vec<String> = raw
        .metadata
        .iter()
        .map(|(k, v)| format!("\"{k}\":\"{v}\""))
        .collect();
    meta.sort();
    let mut entries = vec![format!("\"__metadata__\":{{{}}}", meta.join(","))];
    for (i, (start, end)) in spans.into_iter().enumerate() {
        entries.push(format!(
            r#""t{i}":{{"dtype":"U8","shape":[{}],"data_offsets":[{start},{end}]}}"#,
            end - start
        ));
    }
    let header = format!("{{{}}}", entries.join(","));
    let data_len = rng.random_range(0..=32);
    let data = random_bytes(rng, data_len);
    with_header(header.as_bytes(), &data)
}

/// A well-formed safetensors buffer with random tensors (often of the
/// layouts' names, dtypes and shapes) and random or borrowed metadata;
/// the key it arrives on and whether it goes to the learner.
fn random_safetensors(rng: &mut ChaCha8Rng, bases: &[Base]) -> (Vec<u8>, String, bool) {
    let specs: Vec<&layout::TensorSpec> = MessageKind::ALL
        .into_iter()
        .flat_map(layout::layout)
        .collect();
    let mut names = BTreeSet::new();
    let mut tensors: Vec<Tensor> = Vec::new();
    for _ in 0..rng.random_range(0..=14) {
        let spec = *pick(rng, &specs);
        let name = if rng.random_bool(0.9) {
            spec.name.to_string()
        } else {
            format!("x{}", random_text(rng, 4))
        };
        if !names.insert(name.clone()) {
            continue;
        }
        let mut t = if rng.random_bool(0.6) {
            let shape = spec
                .shape
                .iter()
                .map(|d| match d {
                    Dim::Fixed(m) => *m,
                    Dim::Free => rng.random_range(0..=4),
                })
                .collect();
            (name, spec.dtype, shape, Vec::new())
        } else {
            (name, random_dtype(rng), random_shape(rng), Vec::new())
        };
        refit(&mut t, rng);
        tensors.push(t);
    }
    let mut metadata = if rng.random_bool(0.7) {
        pick(rng, bases).raw.metadata.clone()
    } else {
        let mut m = HashMap::new();
        for key in meta_keys::ALL {
            if rng.random() {
                m.insert(key.to_string(), random_text(rng, 6));
            }
        }
        m
    };
    if rng.random() {
        let kind = pick(rng, &MessageKind::ALL[..]).name();
        metadata.insert(meta_keys::KIND.into(), kind.into());
    }
    let raw = Raw { metadata, tensors };
    let bytes = if rng.random_bool(0.8) {
        raw.join()
    } else {
        raw.join_as_is(raw.metadata.clone())
    };
    let to_learner: bool = rng.random();
    let on_side: Vec<&Base> = bases
        .iter()
        .filter(|b| b.kind.from_robot() == to_learner)
        .collect();
    let key = pick(rng, &on_side).key.clone();
    (bytes, key, to_learner)
}

/// Random bytes: wholly random, or behind a plausible header length, or a
/// plausible length and a brace-delimited header of random text.
fn garbage(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let len = rng.random_range(0..=2048);
    let mut bytes = random_bytes(rng, len);
    match rng.random_range(0..3) {
        0 => {}
        variant if len >= 8 => {
            let declared = rng.random_range(0..=len - 8 + 64);
            bytes[..8].copy_from_slice(&(declared as u64).to_le_bytes());
            if variant == 2 && declared >= 2 && 8 + declared <= len {
                let text = random_text(rng, declared);
                let mut header: Vec<u8> = format!("{{{text}").into_bytes();
                header.resize(declared - 1, b' ');
                header.push(b'}');
                bytes[8..8 + declared].copy_from_slice(&header);
            }
        }
        _ => {}
    }
    bytes
}
