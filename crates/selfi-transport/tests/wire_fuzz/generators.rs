//! Small random generators for `wire_fuzz.rs`: bytes, text, numbers in
//! and out of canonical form, fleet names, dtypes and shapes, keys.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use safetensors::Dtype;
use selfi_transport::{MessageKind, keys};

use crate::common::*;

/// The fleet of every base message (and of both receivers).
pub(crate) const FLEET: &str = "lab-1";

pub(crate) type Tensor = (String, Dtype, Vec<usize>, Vec<u8>);

/// Dtypes of whole bytes, for tensor edits.
pub(crate) const BYTE_DTYPES: [Dtype; 15] = [
    Dtype::F64,
    Dtype::F32,
    Dtype::F16,
    Dtype::BF16,
    Dtype::I64,
    Dtype::I32,
    Dtype::I16,
    Dtype::I8,
    Dtype::U64,
    Dtype::U32,
    Dtype::U16,
    Dtype::U8,
    Dtype::BOOL,
    Dtype::F8_E4M3,
    Dtype::F8_E5M2,
];

pub(crate) fn header_len(bytes: &[u8]) -> usize {
    u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize
}

pub(crate) fn with_header(header: &[u8], data: &[u8]) -> Vec<u8> {
    let mut out = (header.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(header);
    out.extend_from_slice(data);
    out
}

pub(crate) fn random_bytes(rng: &mut ChaCha8Rng, len: usize) -> Vec<u8> {
    let mut v = vec![0; len];
    rng.fill(&mut v[..]);
    v
}

pub(crate) fn random_text(rng: &mut ChaCha8Rng, max_len: usize) -> String {
    const POOL: &[char] = &[
        'a', 'k', 'z', 'A', 'Z', '0', '1', '9', '-', '_', '/', '*', '$', '?', '#', ' ', '"', '\\',
        '\n', '\0', '.', '+', 'é', '✓', '{', ',',
    ];
    let len = rng.random_range(0..=max_len);
    (0..len)
        .map(|_| POOL[rng.random_range(0..POOL.len())])
        .collect()
}

/// `text` with one character replaced, inserted or removed.
pub(crate) fn mangle(rng: &mut ChaCha8Rng, text: &str) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    let extra = random_text(rng, 1).chars().next().unwrap_or('x');
    let at = rng.random_range(0..=chars.len());
    match rng.random_range(0..3) {
        0 if at < chars.len() => chars[at] = extra,
        1 if at < chars.len() => {
            chars.remove(at);
        }
        _ => chars.insert(at, extra),
    }
    chars.into_iter().collect()
}

/// A spelling of `value` that is not canonical decimal.
pub(crate) fn non_canonical(rng: &mut ChaCha8Rng, value: u64) -> String {
    match rng.random_range(0..9) {
        0 => format!("0{value}"),
        1 => format!("+{value}"),
        2 => format!(" {value}"),
        3 => format!("{value} "),
        4 => format!("-{value}"),
        5 => format!("{value}.0"),
        6 => format!("{value}e0"),
        7 => format!("0x{value:x}"),
        _ => String::new(),
    }
}

/// A value for a `u32` metadata key other than `current`: another
/// canonical number, a non-canonical spelling, one past `u32::MAX`, or text.
pub(crate) fn other_u32_value(rng: &mut ChaCha8Rng, current: &str) -> String {
    loop {
        let v = match rng.random_range(0..5) {
            0 => rng.random::<u32>().to_string(),
            1 => ["0", "2", "3", "4294967295"][rng.random_range(0..4)].to_string(),
            2 => non_canonical(rng, current.parse().unwrap_or(1)),
            3 => "4294967296".to_string(),
            _ => random_text(rng, 12),
        };
        if v != current {
            return v;
        }
    }
}

pub(crate) fn other_valid_fleet(rng: &mut ChaCha8Rng) -> String {
    const FIRST: &[u8] = b"abcxyz0189";
    const REST: &[u8] = b"abcxyz0189-_";
    loop {
        let mut name = String::new();
        name.push(FIRST[rng.random_range(0..FIRST.len())] as char);
        for _ in 0..rng.random_range(0..=20) {
            name.push(REST[rng.random_range(0..REST.len())] as char);
        }
        if name != FLEET {
            return name;
        }
    }
}

pub(crate) fn bad_fleet(rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..8) {
        0 => String::new(),
        1 => "Lab-1".into(),
        2 => "-lab".into(),
        3 => "lab/1".into(),
        4 => "lab*".into(),
        5 => "läb".into(),
        6 => "x".repeat(65),
        _ => format!("{FLEET} "),
    }
}

pub(crate) fn random_dtype(rng: &mut ChaCha8Rng) -> Dtype {
    BYTE_DTYPES[rng.random_range(0..BYTE_DTYPES.len())]
}

/// Resizes a tensor's data to what its dtype and shape need, filling with
/// small finite floats (F32) or random bytes.
pub(crate) fn refit(t: &mut Tensor, rng: &mut ChaCha8Rng) {
    let elements: usize = t.2.iter().product();
    let want = elements * t.1.bitsize() / 8;
    t.3.truncate(want);
    while t.3.len() < want {
        if t.1 == Dtype::F32 && t.3.len().is_multiple_of(4) {
            t.3.extend(rng.random_range(-1.0f32..1.0).to_le_bytes());
        } else {
            t.3.push(rng.random());
        }
    }
}

pub(crate) fn random_shape(rng: &mut ChaCha8Rng) -> Vec<usize> {
    (0..rng.random_range(0..=3))
        .map(|_| rng.random_range(0..=12))
        .collect()
}

/// The key that a robot message of `kind` from `robot_id` belongs on.
pub(crate) fn key_of(kind: MessageKind, robot_id: u32) -> String {
    let f = fleet();
    match kind {
        MessageKind::Transition => keys::transitions(&f, robot_id),
        MessageKind::RobotStatus => keys::robot_status(&f, robot_id),
        MessageKind::ActorWeights => keys::actor(&f),
        MessageKind::LearnerStatus => keys::learner_status(&f),
        MessageKind::TransitionAck => keys::ack(&f, robot_id),
    }
}

pub(crate) fn pick<'a, T>(rng: &mut ChaCha8Rng, items: &'a [T]) -> &'a T {
    &items[rng.random_range(0..items.len())]
}
