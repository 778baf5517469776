//! The wire format (`docs/formats/messages.md`): one message is one
//! safetensors buffer whose tensors hold the numeric payload and whose
//! `__metadata__` is the envelope — `format`, `format_version`,
//! `schema_version`, `kind`, `fleet`, `robot_id` (robot messages and
//! acknowledgements only),
//! `sequence`, `policy_version` and `checksum`.
//!
//! Decoding checks, in this order and before building anything: the buffer
//! and declared header sizes ([`WireLimits`]), the safetensors structure
//! (no integer in the header larger than the buffer, then safetensors' own
//! checks), `format` and `format_version`, the checksum, the metadata keys,
//! the schema version, the kind and its direction, every metadata value,
//! then the tensors against the kind's layout (names, dtypes, shapes,
//! finite floats, 0/1 flags). [`crate::WireReceiver`] adds the fleet, the
//! key expression and the runtime's own validation. Decoding never panics
//! on the content of a buffer (`tests/wire_fuzz.rs`).

use std::collections::HashMap;

use selfi_learn::runtime::{LearnerMessage, RobotMessage, SCHEMA_VERSION};

use crate::ack::TransitionAck;
use crate::checksum::{CHECKSUM_KEY, ChecksumTensor, checksum_hex, message_checksum};
use crate::excerpt::excerpt;
use crate::keys::FleetName;
use crate::layout::{RawTensor, TensorReader, TensorSet, parse};
use crate::message_kind::MessageKind;
use crate::payload;
use crate::wire_error::WireError;
use crate::wire_limits::WireLimits;

/// Value of the `format` metadata key.
pub const WIRE_FORMAT: &str = "selfi-message";

/// Current `format_version` (the layout of the buffer; the messages
/// themselves are versioned by `schema_version`). Readers refuse any other.
pub const WIRE_FORMAT_VERSION: u32 = 1;

/// Metadata keys, in the order the docs list them.
pub mod meta_keys {
    /// `selfi-message`.
    pub const FORMAT: &str = "format";
    /// [`super::WIRE_FORMAT_VERSION`].
    pub const FORMAT_VERSION: &str = "format_version";
    /// `selfi_learn::runtime::SCHEMA_VERSION` of the sender.
    pub const SCHEMA_VERSION: &str = "schema_version";
    /// [`crate::MessageKind::name`].
    pub const KIND: &str = "kind";
    /// The fleet name.
    pub const FLEET: &str = "fleet";
    /// The sending robot (robot messages only).
    pub const ROBOT_ID: &str = "robot_id";
    /// The sender's sequence number on this key expression.
    pub const SEQUENCE: &str = "sequence";
    /// The actor version the message refers to.
    pub const POLICY_VERSION: &str = "policy_version";
    /// See [`crate::checksum`].
    pub const CHECKSUM: &str = crate::checksum::CHECKSUM_KEY;

    /// Every key.
    pub const ALL: [&str; 9] = [
        FORMAT,
        FORMAT_VERSION,
        SCHEMA_VERSION,
        KIND,
        FLEET,
        ROBOT_ID,
        SEQUENCE,
        POLICY_VERSION,
        CHECKSUM,
    ];
}

/// What a sender puts around a message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Envelope {
    /// The fleet.
    pub fleet: FleetName,
    /// The sender's sequence number on the key expression it publishes on
    /// (counted from 0, one per message; a resent message keeps its number,
    /// so the receiver can de-duplicate by (robot id, sequence)).
    pub sequence: u64,
    /// The actor version the message refers to: for a transition, the
    /// version of the actor that chose its plan; for a robot status its
    /// `actor_version`, for weights their `version`, for a learner status
    /// its `latest_version` (the encoder refuses any other value for these).
    pub policy_version: u64,
}

impl Envelope {
    /// An envelope for `fleet`.
    pub fn new(fleet: FleetName, sequence: u64, policy_version: u64) -> Self {
        Self {
            fleet,
            sequence,
            policy_version,
        }
    }
}

/// The envelope of a received message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireHeader {
    /// Which message.
    pub kind: MessageKind,
    /// The fleet it was sent in.
    pub fleet: FleetName,
    /// The sending robot, or the robot a `transition_ack` addresses
    /// (`None` for the learner's weights and status).
    pub robot_id: Option<u32>,
    /// See [`Envelope::sequence`].
    pub sequence: u64,
    /// See [`Envelope::policy_version`].
    pub policy_version: u64,
}

/// A decoded message and its envelope.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded<M> {
    /// The envelope.
    pub header: WireHeader,
    /// The message.
    pub message: M,
}

/// Encodes a robot → learner message.
///
/// # Errors
///
/// [`WireError::SchemaVersion`] if the message is not of this build's
/// schema version, [`WireError::InconsistentVersion`] if
/// `envelope.policy_version` is not a status's `actor_version`.
pub fn encode_robot_message(
    envelope: &Envelope,
    message: &RobotMessage,
) -> Result<Vec<u8>, WireError> {
    let (kind, robot_id, tensors) = match message {
        RobotMessage::Transition(t) => (
            MessageKind::Transition,
            t.transition.robot_id,
            payload::transition_tensors(&t.transition),
        ),
        RobotMessage::Status(s) => {
            consistent(MessageKind::RobotStatus, envelope, s.actor_version)?;
            (
                MessageKind::RobotStatus,
                s.robot_id,
                payload::robot_status_tensors(s),
            )
        }
    };
    encode(
        envelope,
        kind,
        message.schema_version(),
        Some(robot_id),
        &tensors,
    )
}

/// Encodes a learner → robot message.
///
/// # Errors
///
/// [`WireError::SchemaVersion`] if the message is not of this build's
/// schema version, [`WireError::InconsistentVersion`] if
/// `envelope.policy_version` is not the weights' `version` or the status's
/// `latest_version`.
pub fn encode_learner_message(
    envelope: &Envelope,
    message: &LearnerMessage,
) -> Result<Vec<u8>, WireError> {
    let (kind, tensors) = match message {
        LearnerMessage::Weights(w) => {
            consistent(MessageKind::ActorWeights, envelope, w.weights.version)?;
            (MessageKind::ActorWeights, payload::weights_tensors(w))
        }
        LearnerMessage::Status(s) => {
            consistent(MessageKind::LearnerStatus, envelope, s.latest_version)?;
            (
                MessageKind::LearnerStatus,
                payload::learner_status_tensors(s),
            )
        }
    };
    encode(envelope, kind, message.schema_version(), None, &tensors)
}

/// Decodes a robot → learner message (no fleet, key or runtime validation:
/// see [`crate::WireReceiver`]).
///
/// # Errors
///
/// The first [`WireError`] found, in the order of the module docs;
/// [`WireError::WrongDirection`] for a learner message.
pub fn decode_robot_message(
    bytes: &[u8],
    limits: &WireLimits,
) -> Result<Decoded<RobotMessage>, WireError> {
    let frame = Frame::decode(bytes, limits, "robot → learner")?;
    let h = &frame.header;
    let robot_id = h.robot_id.ok_or(WireError::MissingMetadata {
        key: meta_keys::ROBOT_ID,
    })?;
    let message =
        match h.kind {
            MessageKind::Transition => RobotMessage::Transition(Box::new(
                payload::transition_from(&frame.tensors, frame.schema_version, robot_id)?,
            )),
            MessageKind::RobotStatus => RobotMessage::Status(payload::robot_status_from(
                &frame.tensors,
                frame.schema_version,
                robot_id,
                h.policy_version,
            )?),
            other => return Err(wrong_direction(other, "robot → learner")),
        };
    Ok(Decoded {
        header: frame.header,
        message,
    })
}

/// Decodes a learner → robot message (no fleet, key or runtime validation:
/// see [`crate::WireReceiver`]).
///
/// # Errors
///
/// The first [`WireError`] found, in the order of the module docs;
/// [`WireError::WrongDirection`] for a robot message.
pub fn decode_learner_message(
    bytes: &[u8],
    limits: &WireLimits,
) -> Result<Decoded<LearnerMessage>, WireError> {
    let frame = Frame::decode(bytes, limits, "learner → robot")?;
    let h = &frame.header;
    let message = match h.kind {
        MessageKind::ActorWeights => LearnerMessage::Weights(payload::weights_from(
            &frame.tensors,
            frame.schema_version,
            h.policy_version,
        )?),
        MessageKind::LearnerStatus => LearnerMessage::Status(payload::learner_status_from(
            &frame.tensors,
            frame.schema_version,
            h.policy_version,
        )?),
        MessageKind::TransitionAck => {
            return Err(wrong_direction(h.kind, "weights or learner-status"));
        }
        other => return Err(wrong_direction(other, "learner → robot")),
    };
    Ok(Decoded {
        header: frame.header,
        message,
    })
}

/// Encodes the learner's acknowledgement `ack` of robot `robot_id`'s
/// transitions (`envelope.policy_version`: the learner's newest version).
///
/// # Errors
///
/// [`WireError::Encode`] if the buffer cannot be written.
pub fn encode_transition_ack(
    envelope: &Envelope,
    robot_id: u32,
    ack: &TransitionAck,
) -> Result<Vec<u8>, WireError> {
    encode(
        envelope,
        MessageKind::TransitionAck,
        SCHEMA_VERSION,
        Some(robot_id),
        &ack.tensors(),
    )
}

/// Decodes a `transition_ack` (no fleet or key check: see
/// [`crate::WireReceiver::transition_ack`]).
///
/// # Errors
///
/// The first [`WireError`] found, in the order of the module docs;
/// [`WireError::WrongDirection`] for any other kind.
pub fn decode_transition_ack(
    bytes: &[u8],
    limits: &WireLimits,
) -> Result<Decoded<TransitionAck>, WireError> {
    let frame = Frame::decode(bytes, limits, "learner → robot")?;
    if frame.header.kind != MessageKind::TransitionAck {
        return Err(wrong_direction(frame.header.kind, "transition_ack"));
    }
    let ack = TransitionAck::from_tensors(&frame.tensors)?;
    Ok(Decoded {
        header: frame.header,
        message: ack,
    })
}

fn wrong_direction(kind: MessageKind, expected: &'static str) -> WireError {
    WireError::WrongDirection {
        kind: kind.name(),
        expected,
    }
}

fn consistent(kind: MessageKind, envelope: &Envelope, payload: u64) -> Result<(), WireError> {
    if envelope.policy_version == payload {
        Ok(())
    } else {
        Err(WireError::InconsistentVersion {
            kind: kind.name(),
            envelope: envelope.policy_version,
            payload,
        })
    }
}

fn encode(
    envelope: &Envelope,
    kind: MessageKind,
    schema_version: u32,
    robot_id: Option<u32>,
    tensors: &TensorSet,
) -> Result<Vec<u8>, WireError> {
    if schema_version != SCHEMA_VERSION {
        return Err(WireError::SchemaVersion {
            found: schema_version,
            supported: SCHEMA_VERSION,
        });
    }
    let mut meta: HashMap<String, String> = [
        (meta_keys::FORMAT, WIRE_FORMAT.to_string()),
        (meta_keys::FORMAT_VERSION, WIRE_FORMAT_VERSION.to_string()),
        (meta_keys::SCHEMA_VERSION, schema_version.to_string()),
        (meta_keys::KIND, kind.name().to_string()),
        (meta_keys::FLEET, envelope.fleet.to_string()),
        (meta_keys::SEQUENCE, envelope.sequence.to_string()),
        (
            meta_keys::POLICY_VERSION,
            envelope.policy_version.to_string(),
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    if let Some(id) = robot_id {
        meta.insert(meta_keys::ROBOT_ID.into(), id.to_string());
    }
    let sum = message_checksum(&tensors.checksum_view(), &meta);
    meta.insert(CHECKSUM_KEY.into(), checksum_hex(sum));
    tensors.serialize(&meta)
}

/// A buffer whose envelope and tensors have passed every check.
struct Frame<'a> {
    header: WireHeader,
    schema_version: u32,
    tensors: TensorReader<'a>,
}

impl<'a> Frame<'a> {
    fn decode(
        bytes: &'a [u8],
        limits: &WireLimits,
        direction: &'static str,
    ) -> Result<Self, WireError> {
        limits.check_frame(bytes)?;
        let raw = parse(bytes)?;
        let meta = &raw.metadata;
        let get = |key: &'static str| {
            meta.get(key)
                .map(String::as_str)
                .ok_or(WireError::MissingMetadata { key })
        };

        let format = get(meta_keys::FORMAT)?;
        if format != WIRE_FORMAT {
            return Err(WireError::NotAMessage {
                found: excerpt(format),
            });
        }
        let format_version: u32 = canonical(meta_keys::FORMAT_VERSION, get)?;
        if format_version != WIRE_FORMAT_VERSION {
            return Err(WireError::FormatVersion {
                found: format_version,
                supported: WIRE_FORMAT_VERSION,
            });
        }

        let header_sum = get(meta_keys::CHECKSUM)?;
        let view: Vec<ChecksumTensor<'_>> =
            raw.tensors.iter().map(RawTensor::checksum_view).collect();
        let content_sum = checksum_hex(message_checksum(&view, meta));
        if header_sum != content_sum {
            return Err(WireError::ChecksumMismatch {
                header: excerpt(header_sum),
                content: content_sum,
            });
        }

        let mut keys: Vec<&String> = meta.keys().collect();
        keys.sort();
        if let Some(unknown) = keys.iter().find(|k| !meta_keys::ALL.contains(&k.as_str())) {
            return Err(WireError::UnexpectedMetadata {
                key: excerpt(unknown),
                kind: WIRE_FORMAT,
            });
        }
        let schema_version: u32 = canonical(meta_keys::SCHEMA_VERSION, get)?;
        if schema_version != SCHEMA_VERSION {
            return Err(WireError::SchemaVersion {
                found: schema_version,
                supported: SCHEMA_VERSION,
            });
        }
        let kind_name = get(meta_keys::KIND)?;
        let kind = MessageKind::from_name(kind_name).ok_or_else(|| WireError::UnknownKind {
            found: excerpt(kind_name),
        })?;
        let robot_direction = direction == "robot → learner";
        if kind.from_robot() != robot_direction {
            return Err(wrong_direction(kind, direction));
        }
        let robot_id = if kind.names_robot() {
            Some(canonical::<u32>(meta_keys::ROBOT_ID, get)?)
        } else if meta.contains_key(meta_keys::ROBOT_ID) {
            return Err(WireError::UnexpectedMetadata {
                key: meta_keys::ROBOT_ID.into(),
                kind: kind.name(),
            });
        } else {
            None
        };
        let fleet_name = get(meta_keys::FLEET)?;
        let fleet = FleetName::new(fleet_name).map_err(|_| WireError::BadMetadata {
            key: meta_keys::FLEET,
            value: excerpt(fleet_name),
            expected: "a fleet name (a-z, 0-9, `-`, `_`, at most 64 characters)",
        })?;
        let header = WireHeader {
            kind,
            fleet,
            robot_id,
            sequence: canonical(meta_keys::SEQUENCE, get)?,
            policy_version: canonical(meta_keys::POLICY_VERSION, get)?,
        };
        Ok(Self {
            header,
            schema_version,
            tensors: TensorReader::new(kind, raw.tensors)?,
        })
    }
}

/// An unsigned integer metadata value in canonical decimal (no sign, no
/// leading zero, no whitespace), so that one value has one spelling.
fn canonical<'m, T>(
    key: &'static str,
    get: impl Fn(&'static str) -> Result<&'m str, WireError>,
) -> Result<T, WireError>
where
    T: std::str::FromStr + ToString,
{
    let value = get(key)?;
    let bad = || WireError::BadMetadata {
        key,
        value: excerpt(value),
        expected: "an unsigned integer in canonical decimal",
    };
    let parsed: T = value.parse().map_err(|_| bad())?;
    if parsed.to_string() == value {
        Ok(parsed)
    } else {
        Err(bad())
    }
}
