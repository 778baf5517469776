//! Why a buffer is not a message this build accepts (or could not be
//! encoded). Every variant names what is wrong; quoted strings from the
//! buffer are capped (see [`crate::excerpt`]).

use selfi_learn::runtime::Rejection;
use thiserror::Error;

use crate::excerpt::capped;
use crate::keys::KeyError;

/// Most characters of a parser's message quoted in a [`WireError`] (the
/// parser may quote the buffer).
const MAX_PARSER_MESSAGE_CHARS: usize = 200;

/// A message refused by the wire decoder or the validation behind it.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WireError {
    /// The buffer is longer than [`crate::WireLimits::max_message_bytes`]
    /// (checked before anything is parsed).
    #[error("the message has {bytes} bytes, at most {max} allowed")]
    TooLarge {
        /// Its length.
        bytes: usize,
        /// The limit.
        max: usize,
    },
    /// Shorter than the 8-byte header-length prefix, or the header it
    /// declares runs past the end of the buffer.
    #[error("the message is truncated: {bytes} bytes, {reason}")]
    Truncated {
        /// Its length.
        bytes: usize,
        /// What is cut off.
        reason: String,
    },
    /// The declared JSON header is longer than
    /// [`crate::WireLimits::max_header_bytes`] (checked before it is parsed).
    #[error("the message declares a {declared}-byte header, at most {max} allowed")]
    HeaderTooLarge {
        /// Header length in the 8-byte prefix.
        declared: u64,
        /// The limit.
        max: usize,
    },
    /// Not a safetensors buffer (bad JSON header, offsets, sizes).
    #[error("not a safetensors buffer: {reason}")]
    Safetensors {
        /// What the parser found.
        reason: String,
    },
    /// A required `__metadata__` key is absent.
    #[error("metadata key `{key}` is missing")]
    MissingMetadata {
        /// The key.
        key: &'static str,
    },
    /// A `__metadata__` key this format does not define (or one that this
    /// kind of message does not carry, such as `robot_id` on weights).
    #[error("metadata key `{key}` is not part of a {kind} message")]
    UnexpectedMetadata {
        /// The key (capped).
        key: String,
        /// The message kind, or `selfi-message` before the kind is known.
        kind: &'static str,
    },
    /// A metadata value that does not parse.
    #[error("metadata `{key}` = `{value}` is not {expected}")]
    BadMetadata {
        /// The key.
        key: &'static str,
        /// The value (capped).
        value: String,
        /// What it must be.
        expected: &'static str,
    },
    /// `format` is not `selfi-message`.
    #[error("metadata `format` is `{found}`, not `selfi-message`")]
    NotAMessage {
        /// The value (capped).
        found: String,
    },
    /// A `format_version` this build does not read.
    #[error("wire format version {found}, this build reads version {supported}")]
    FormatVersion {
        /// Version in the message.
        found: u32,
        /// [`crate::WIRE_FORMAT_VERSION`].
        supported: u32,
    },
    /// A message `schema_version` this build does not speak.
    #[error("message schema version {found}, this build speaks version {supported}")]
    SchemaVersion {
        /// Version in the message.
        found: u32,
        /// [`selfi_learn::runtime::SCHEMA_VERSION`].
        supported: u32,
    },
    /// A `kind` this format does not define.
    #[error(
        "unknown message kind `{found}` (transition, robot_status, actor_weights, learner_status, transition_ack)"
    )]
    UnknownKind {
        /// The value (capped).
        found: String,
    },
    /// A learner message where a robot message was expected, or the reverse.
    #[error("a {kind} message is not a {expected} message")]
    WrongDirection {
        /// Kind in the message.
        kind: &'static str,
        /// `robot → learner`, `learner → robot`, or which kinds (a
        /// `transition_ack` where weights or a status were expected, or the
        /// reverse).
        expected: &'static str,
    },
    /// The checksum does not match the content: damaged in transit.
    #[error("checksum mismatch (metadata {header}, content {content}): the message is damaged")]
    ChecksumMismatch {
        /// Value in the metadata.
        header: String,
        /// Value computed over the buffer.
        content: String,
    },
    /// A tensor of the layout is absent.
    #[error("tensor `{tensor}` is missing from a {kind} message")]
    MissingTensor {
        /// The tensor.
        tensor: &'static str,
        /// The message kind.
        kind: &'static str,
    },
    /// A tensor the layout does not define.
    #[error("tensor `{tensor}` is not part of a {kind} message")]
    UnexpectedTensor {
        /// The tensor (capped).
        tensor: String,
        /// The message kind.
        kind: &'static str,
    },
    /// A tensor stored with another dtype than the layout's.
    #[error("tensor `{tensor}` has dtype {found}, expected {expected}")]
    WrongDtype {
        /// The tensor.
        tensor: &'static str,
        /// Its dtype.
        found: String,
        /// The layout's.
        expected: &'static str,
    },
    /// A tensor of another shape than the layout's.
    #[error("tensor `{tensor}` has shape {found:?}, expected {expected}")]
    WrongShape {
        /// The tensor.
        tensor: &'static str,
        /// Its shape.
        found: Vec<usize>,
        /// The layout's, e.g. `[8, 2]` or `[P, 2]`.
        expected: &'static str,
    },
    /// A NaN or infinity in a float tensor.
    #[error("tensor `{tensor}` holds a NaN or infinity")]
    NonFinite {
        /// The tensor.
        tensor: &'static str,
    },
    /// A boolean stored as another byte than 0 or 1.
    #[error("tensor `{tensor}` holds {value} at index {index}, a flag must be 0 or 1")]
    BadFlag {
        /// The tensor.
        tensor: &'static str,
        /// The index in the flattened tensor.
        index: usize,
        /// The byte.
        value: u8,
    },
    /// A message of another fleet.
    #[error("the message is for fleet `{found}`, this link serves fleet `{expected}`")]
    WrongFleet {
        /// Fleet in the message.
        found: String,
        /// This receiver's fleet.
        expected: String,
    },
    /// The key expression it arrived on is not one of ours.
    #[error("received on a bad key expression: {0}")]
    Key(KeyError),
    /// The key expression it arrived on is for another kind or robot.
    #[error("a {kind} message from {sender} arrived on key `{key}`")]
    WrongKey {
        /// The key expression (capped).
        key: String,
        /// Kind in the message.
        kind: &'static str,
        /// `robot N` or `the learner`, as the message says.
        sender: String,
    },
    /// A metadata version that disagrees with the payload (encoding only:
    /// the envelope's `policy_version` must be the payload's own version
    /// where the payload has one).
    #[error(
        "envelope policy_version {envelope} differs from the {kind} message's version {payload}"
    )]
    InconsistentVersion {
        /// The message kind.
        kind: &'static str,
        /// Envelope's `policy_version`.
        envelope: u64,
        /// The payload's version.
        payload: u64,
    },
    /// Decoded, but refused by `selfi_learn::runtime::message_validation`.
    #[error("invalid message: {0}")]
    Rejected(Rejection),
    /// The buffer could not be written (encoding only; see
    /// [`crate::write_buffer`]).
    #[error("could not encode the message: {reason}")]
    Encode {
        /// What failed.
        reason: String,
    },
}

impl WireError {
    /// A short stable name, for drop counters (a rejection by validation
    /// counts under its own [`Rejection::kind`]).
    pub fn kind(&self) -> &'static str {
        match self {
            WireError::TooLarge { .. } => "wire_too_large",
            WireError::Truncated { .. } => "wire_truncated",
            WireError::HeaderTooLarge { .. } => "wire_header_too_large",
            WireError::Safetensors { .. } => "wire_safetensors",
            WireError::MissingMetadata { .. }
            | WireError::UnexpectedMetadata { .. }
            | WireError::BadMetadata { .. } => "wire_metadata",
            WireError::NotAMessage { .. } => "wire_not_a_message",
            WireError::FormatVersion { .. } => "wire_format_version",
            WireError::SchemaVersion { .. } => "schema_version",
            WireError::UnknownKind { .. } | WireError::WrongDirection { .. } => "wire_kind",
            WireError::ChecksumMismatch { .. } => "wire_checksum",
            WireError::MissingTensor { .. }
            | WireError::UnexpectedTensor { .. }
            | WireError::WrongDtype { .. }
            | WireError::WrongShape { .. } => "wire_layout",
            WireError::NonFinite { .. } => "non_finite",
            WireError::BadFlag { .. } => "wire_flag",
            WireError::WrongFleet { .. } => "wire_fleet",
            WireError::Key(_) | WireError::WrongKey { .. } => "wire_key",
            WireError::InconsistentVersion { .. } => "wire_inconsistent_version",
            WireError::Rejected(r) => r.kind(),
            WireError::Encode { .. } => "wire_encode",
        }
    }
}

impl From<Rejection> for WireError {
    fn from(r: Rejection) -> Self {
        WireError::Rejected(r)
    }
}

/// The safetensors parser's error in the user's terms (its own messages
/// name internal types).
pub(crate) fn safetensors_error(e: &safetensors::SafeTensorError) -> WireError {
    use safetensors::SafeTensorError as E;
    let reason = match e {
        E::HeaderTooSmall | E::InvalidHeaderLength | E::MetadataIncompleteBuffer => {
            "the tensor data does not match the length of the buffer".to_string()
        }
        E::HeaderTooLarge => "its header length is implausibly large".to_string(),
        E::InvalidHeader(_) => "its header is not UTF-8".to_string(),
        E::InvalidHeaderDeserialization(inner) => format!(
            "its JSON header does not have the safetensors layout: {}",
            capped(
                &inner
                    .to_string()
                    .replace("struct HashMetadata", "the header object"),
                MAX_PARSER_MESSAGE_CHARS
            )
        ),
        other => capped(&other.to_string(), MAX_PARSER_MESSAGE_CHARS),
    };
    WireError::Safetensors { reason }
}
