//! The robot ↔ learner transport of SELFI-rs (SPEC S12, issue 12).
//!
//! The roles and the `Link` traits live in `selfi_learn::runtime`; this
//! crate carries their messages between processes and machines. The wire
//! format is language-neutral and specified in `docs/formats/messages.md`
//! (metadata keys, tensor tables, checksum, limits, key expressions, the
//! order of the checks and their errors, versioning):
//!
//! - [`keys`]: the key expressions, namespaced by fleet
//!   (`selfi/<fleet>/<robot_id>/transitions`, `selfi/<fleet>/<robot_id>/status`,
//!   `selfi/<fleet>/policy/actor`, `selfi/<fleet>/learner/status`), and the
//!   validation of fleet names and robot ids.
//! - [`wire`]: every `RobotMessage` and `LearnerMessage` as one safetensors
//!   buffer: tensors for the numbers ([`layout`], one table per
//!   [`MessageKind`]), `__metadata__` for the envelope and a
//!   [`checksum`] (FNV-1a 64 over tensors and metadata). The encoder writes
//!   the same bytes for the same message ([`buffer_writer`]).
//! - [`wire_limits`]: the buffer and header sizes checked before anything
//!   is parsed; then no integer in the header may exceed the buffer length
//!   (`header_integers.rs`, which keeps safetensors 0.8 from an unchecked
//!   addition that panicked in debug builds).
//! - [`wire_receiver`]: the key expression and fleet, the decoder, the
//!   metadata fleet and the key's kind and robot id, then the runtime's
//!   validation (`selfi_learn::runtime::message_validation`) — what a link
//!   runs on every received buffer. Every refusal is a [`WireError`] with a
//!   stable [`WireError::kind`] for drop counters.
//!
//! - [`zenoh_link`]: `RobotLink` and `LearnerLink` over Zenoh (the only
//!   module that uses it): peer mode on explicit `tcp/<host>:<port>`
//!   endpoints by default (multicast scouting off, no router), a router in
//!   client mode by [`ZenohOptions`]; liveliness tokens
//!   (`selfi/<fleet>/learner/alive`, `selfi/<fleet>/<robot_id>/alive`) so
//!   each side sees the other come and go; every received buffer through
//!   [`WireReceiver`], refusals counted in `LinkStats` and logged.
//! - [`ack`] and [`spool`]: delivery that survives a learner that is away,
//!   restarted or killed — the robot appends every transition to a
//!   bounded, crash-safe on-disk spool, the learner takes each robot's
//!   transitions strictly in sequence order and acknowledges them (next
//!   expected, durable), and the robot goes back and sends again what the
//!   learner lacks (go-back-N); see `docs/formats/spool.md`.
//! - Who may talk ([`zenoh_link::FleetSecurity`], docs/security.md): mutual
//!   TLS on `tls/<host>:<port>` endpoints with a certificate per robot
//!   signed by the fleet's CA, and zenoh access control keyed on the
//!   certificates' common names — a robot publishes only under its own id,
//!   only the learner publishes weights, learner status and acks; a peer
//!   without a certificate of the fleet gets no session at all.
//!
//! Fuzzing: `tests/wire_fuzz.rs` runs seeded mutated and random buffers
//! through the decoder and the receiver (see its header for the families,
//! the measured rate and `SELFI_FUZZ_ITERS` for long runs); `fuzz/` holds a
//! `cargo fuzz` target (`wire_decode`) for long coverage-guided runs, see
//! `fuzz/README.md`.

pub mod ack;
mod excerpt;
mod header_integers;

pub mod buffer_writer;
pub mod checksum;
pub mod keys;
pub mod layout;
pub mod message_kind;
mod payload;
pub mod spool;
pub mod wire;
pub mod wire_error;
pub mod wire_limits;
pub mod wire_receiver;
pub mod zenoh_link;

pub use ack::TransitionAck;
pub use buffer_writer::write_buffer;
pub use checksum::{ChecksumTensor, checksum_hex, message_checksum};
pub use excerpt::MAX_QUOTED_CHARS;
pub use keys::{FleetName, Key, KeyError};
pub use message_kind::MessageKind;
pub use wire::{
    Decoded, Envelope, WIRE_FORMAT, WIRE_FORMAT_VERSION, WireHeader, decode_learner_message,
    decode_robot_message, decode_transition_ack, encode_learner_message, encode_robot_message,
    encode_transition_ack,
};
pub use wire_error::WireError;
pub use wire_limits::WireLimits;
pub use wire_receiver::WireReceiver;
pub use zenoh_link::{
    DeliveryStats, Endpoint, FleetSecurity, SecurityError, SessionMode, SessionSecurity,
    ZenohLearnerLink, ZenohLinkError, ZenohOptions, ZenohRobotLink,
};
