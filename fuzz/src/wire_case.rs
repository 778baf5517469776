//! One case of the `wire_decode` fuzz target: arbitrary bytes through the
//! wire decoders (`decode_robot_message`, `decode_learner_message`) and
//! `WireReceiver` (key, fleet, then the runtime's validation), the checks
//! of `crates/selfi-transport/tests/wire_fuzz.rs` asserted on each:
//!
//! - nothing panics (a panic is libFuzzer's crash);
//! - the receiver agrees with the decoder (same error, or a key, fleet or
//!   validation error the decoder does not check);
//! - an accepted buffer is a real message: it passes the runtime's
//!   validation, and re-encoding it gives the same tensors and metadata and
//!   decodes to the same message.
//!
//! # The input
//!
//! [`ROUTE_BYTES`] bytes of route, then the buffer:
//!
//! | bytes | meaning |
//! |---|---|
//! | 0, bits 0-1 | the key it arrives on: `0` `selfi/lab-1/<R>/transitions`, `1` `selfi/lab-1/<R>/status`, `2` `selfi/lab-1/policy/actor`, `3` `selfi/lab-1/learner/status` |
//! | 0, bit 2 | the robot already holds weights of version `V` (else none) |
//! | 0, bit 3 | the key's fleet is `lab-2`, not the receiver's `lab-1` |
//! | 0, bit 4 | the other end receives it (a robot key at a robot, a learner key at the learner) |
//! | 0, bit 5 | repair the checksum first: a buffer that its receiver's decoder refuses for its checksum (and for nothing before it) is rewritten with the checksum of its content, so that mutations reach the checks behind the checksum |
//! | 1..5 | `R`, the robot id of the key, `u32` little-endian |
//! | 5..13 | `V`, `u64` little-endian |
//! | 13.. | the buffer |
//!
//! The receivers are those of the in-test fuzzer: fleet `lab-1`, feature
//! size [`FEATURE_DIM`], the robot's default action bounds, the default
//! limits. An input shorter than the route is skipped.

use std::collections::HashMap;

use safetensors::SafeTensors;
use safetensors::tensor::Dtype;
use selfi_core::ActionBounds;
use selfi_learn::runtime::MessageLimits;
use selfi_learn::runtime::message_validation::{validate_learner_message, validate_robot_message};
use selfi_transport::{
    ChecksumTensor, Decoded, Envelope, FleetName, WireError, WireReceiver, checksum_hex,
    decode_learner_message, decode_robot_message, encode_learner_message, encode_robot_message,
    keys, message_checksum, write_buffer,
};

/// Bytes of route before the buffer.
pub const ROUTE_BYTES: usize = 13;

/// Feature size `F` of the receivers (as in the in-test fuzzer).
pub const FEATURE_DIM: usize = 16;

/// The receivers' fleet.
pub const FLEET: &str = "lab-1";

/// The key a case's buffer arrives on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RouteKey {
    /// `selfi/<fleet>/<robot_id>/transitions`.
    Transitions,
    /// `selfi/<fleet>/<robot_id>/status`.
    RobotStatus,
    /// `selfi/<fleet>/policy/actor`.
    Actor,
    /// `selfi/<fleet>/learner/status`.
    LearnerStatus,
}

/// Where a case's buffer arrives, and how (the input's first
/// [`ROUTE_BYTES`] bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Route {
    /// The key.
    pub key: RouteKey,
    /// The robot id of a robot key.
    pub robot_id: u32,
    /// The newest weights version the receiving robot holds.
    pub newest: Option<u64>,
    /// The key names fleet `lab-2`.
    pub other_fleet: bool,
    /// The end that does not read this key receives it.
    pub other_end: bool,
    /// Recompute the checksum before decoding.
    pub repair_checksum: bool,
}

impl Route {
    /// The route of a valid message on its own key, to its own end.
    pub fn of(key: RouteKey, robot_id: u32, newest: Option<u64>) -> Self {
        Self {
            key,
            robot_id,
            newest,
            other_fleet: false,
            other_end: false,
            repair_checksum: false,
        }
    }

    /// The route bytes followed by `buffer`: an input of the target.
    pub fn frame(&self, buffer: &[u8]) -> Vec<u8> {
        let key = match self.key {
            RouteKey::Transitions => 0,
            RouteKey::RobotStatus => 1,
            RouteKey::Actor => 2,
            RouteKey::LearnerStatus => 3,
        };
        let flags = key
            | u8::from(self.newest.is_some()) << 2
            | u8::from(self.other_fleet) << 3
            | u8::from(self.other_end) << 4
            | u8::from(self.repair_checksum) << 5;
        let mut out = Vec::with_capacity(ROUTE_BYTES + buffer.len());
        out.push(flags);
        out.extend(self.robot_id.to_le_bytes());
        out.extend(self.newest.unwrap_or_default().to_le_bytes());
        out.extend(buffer);
        out
    }

    /// The route and the buffer of an input (`None`: too short).
    pub fn split(data: &[u8]) -> Option<(Self, &[u8])> {
        let (route, buffer) = data.split_at_checked(ROUTE_BYTES)?;
        let flags = route[0];
        let key = match flags & 3 {
            0 => RouteKey::Transitions,
            1 => RouteKey::RobotStatus,
            2 => RouteKey::Actor,
            _ => RouteKey::LearnerStatus,
        };
        let robot_id = u32::from_le_bytes(route[1..5].try_into().ok()?);
        let version = u64::from_le_bytes(route[5..13].try_into().ok()?);
        let route = Self {
            key,
            robot_id,
            newest: (flags & 4 != 0).then_some(version),
            other_fleet: flags & 8 != 0,
            other_end: flags & 16 != 0,
            repair_checksum: flags & 32 != 0,
        };
        Some((route, buffer))
    }

    /// The key expression.
    pub fn key_expr(&self) -> String {
        let fleet = FleetName::new(if self.other_fleet { "lab-2" } else { FLEET })
            .expect("a valid fleet name");
        match self.key {
            RouteKey::Transitions => keys::transitions(&fleet, self.robot_id),
            RouteKey::RobotStatus => keys::robot_status(&fleet, self.robot_id),
            RouteKey::Actor => keys::actor(&fleet),
            RouteKey::LearnerStatus => keys::learner_status(&fleet),
        }
    }

    /// Whether the learner receives it.
    pub fn to_learner(self) -> bool {
        matches!(self.key, RouteKey::Transitions | RouteKey::RobotStatus) != self.other_end
    }
}

/// What became of a case.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Accepted (and checked to be a real message).
    Accepted,
    /// Refused with this `WireError::kind()` (`rejected_<kind>` for the
    /// runtime's validation).
    Refused(String),
}

/// The receivers' content limits.
pub fn limits() -> MessageLimits {
    MessageLimits::new(FEATURE_DIM, ActionBounds::default())
}

fn fleet() -> FleetName {
    FleetName::new(FLEET).expect("a valid fleet name")
}

/// Runs one input (`None`: shorter than the route). Panics when a check
/// of the module docs fails.
pub fn run(data: &[u8]) -> Option<Outcome> {
    let (route, buffer) = Route::split(data)?;
    let repaired;
    let bytes = if route.repair_checksum {
        repaired = repair_checksum(buffer, route.to_learner());
        repaired.as_deref().unwrap_or(buffer)
    } else {
        buffer
    };
    let key = route.key_expr();
    let outcome = if route.to_learner() {
        let rx = WireReceiver::at_learner(fleet(), limits());
        let decoded = decode_robot_message(bytes, rx.wire_limits());
        let received = rx.robot_message(&key, bytes);
        agree(&decoded, &received);
        received.map(|d| {
            validate_robot_message(&d.message, &limits())
                .expect("an accepted message passes validation");
            let h = &d.header;
            let envelope = Envelope::new(h.fleet.clone(), h.sequence, h.policy_version);
            let again = encode_robot_message(&envelope, &d.message).expect("it re-encodes");
            assert_eq!(content(&again), content(bytes), "re-encoding changed it");
            assert_eq!(
                decode_robot_message(&again, rx.wire_limits()).as_ref(),
                Ok(&d)
            );
        })
    } else {
        let rx = WireReceiver::at_robot(fleet(), limits());
        let decoded = decode_learner_message(bytes, rx.wire_limits());
        let received = rx.learner_message(&key, bytes, route.newest);
        agree(&decoded, &received);
        received.map(|d| {
            validate_learner_message(&d.message, route.newest, &limits())
                .expect("an accepted message passes validation");
            let h = &d.header;
            let envelope = Envelope::new(h.fleet.clone(), h.sequence, h.policy_version);
            let again = encode_learner_message(&envelope, &d.message).expect("it re-encodes");
            assert_eq!(content(&again), content(bytes), "re-encoding changed it");
            assert_eq!(
                decode_learner_message(&again, rx.wire_limits()).as_ref(),
                Ok(&d)
            );
        })
    };
    Some(match outcome {
        Ok(()) => Outcome::Accepted,
        Err(WireError::Rejected(r)) => Outcome::Refused(format!("rejected_{}", r.kind())),
        Err(e) => Outcome::Refused(e.kind().to_string()),
    })
}

/// The receiver refuses what the decoder refuses, with the same error
/// unless its key check came first; what it refuses after decoding is a
/// key, fleet or validation matter. A safetensors structure error only has
/// to be of the same kind: when several tensors are bad, which one
/// safetensors 0.8 names follows its hash map's order, which changes from
/// one parse to the next (found by this target: two tensors with the same
/// offsets).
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
            r == d
                || matches!(r, WireError::Key(_) | WireError::WrongFleet { .. })
                || matches!(
                    (d, r),
                    (WireError::Safetensors { .. }, WireError::Safetensors { .. })
                ),
            "decoder: {d}; receiver: {r}"
        ),
        (Err(d), Ok(_)) => panic!("the receiver accepted what the decoder refused: {d}"),
    }
}

/// A tensor as (name, dtype, shape, bytes).
type Tensor = (String, Dtype, Vec<usize>, Vec<u8>);

/// The metadata (sorted) and the tensors (by name) of a buffer that
/// safetensors reads.
fn content(bytes: &[u8]) -> (Vec<(String, String)>, Vec<Tensor>) {
    let (_, header) = SafeTensors::read_metadata(bytes).expect("a safetensors buffer");
    let st = SafeTensors::deserialize(bytes).expect("a safetensors buffer");
    let mut metadata: Vec<_> = header
        .metadata()
        .clone()
        .unwrap_or_default()
        .into_iter()
        .collect();
    metadata.sort();
    let mut tensors: Vec<Tensor> = st
        .iter()
        .map(|(n, v)| {
            let shape = v.shape().to_vec();
            (n.to_string(), v.dtype(), shape, v.data().to_vec())
        })
        .collect();
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    (metadata, tensors)
}

/// `buffer` rewritten with the checksum of its content when the decoder
/// of its receiver refuses it for its checksum alone so far (`None`
/// otherwise). So safetensors parses only what passed the decoder's
/// structure checks (step 8 of `docs/formats/messages.md`), which keep
/// safetensors 0.8 from its unchecked offset addition.
fn repair_checksum(buffer: &[u8], to_learner: bool) -> Option<Vec<u8>> {
    let refusal = if to_learner {
        let rx = WireReceiver::at_learner(fleet(), limits());
        decode_robot_message(buffer, rx.wire_limits()).err()
    } else {
        let rx = WireReceiver::at_robot(fleet(), limits());
        decode_learner_message(buffer, rx.wire_limits()).err()
    };
    if !matches!(refusal, Some(WireError::ChecksumMismatch { .. })) {
        return None;
    }
    let (_, header) = SafeTensors::read_metadata(buffer).ok()?;
    let st = SafeTensors::deserialize(buffer).ok()?;
    let mut metadata: HashMap<String, String> = header.metadata().clone()?;
    let views: Vec<_> = st.iter().collect();
    let tensors: Vec<ChecksumTensor<'_>> = views
        .iter()
        .map(|(name, view)| ChecksumTensor {
            name,
            dtype: view.dtype(),
            shape: view.shape(),
            data: view.data(),
        })
        .collect();
    let sum = checksum_hex(message_checksum(&tensors, &metadata));
    metadata.insert("checksum".into(), sum);
    write_buffer(&tensors, &metadata).ok()
}
