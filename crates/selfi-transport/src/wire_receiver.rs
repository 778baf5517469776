//! What a networked link does with every buffer it receives (SPEC S12): the
//! size limits, the wire decoder, the fleet, the key expression it arrived
//! on, then the runtime's own validation
//! (`selfi_learn::runtime::message_validation`). A link counts and logs the
//! [`WireError`] of a refused buffer and drops it; only an `Ok` message may
//! reach the replay buffer or the robot's actor.

use selfi_learn::runtime::message_validation::{validate_learner_message, validate_robot_message};
use selfi_learn::runtime::{LearnerMessage, MessageLimits, RobotMessage};

use crate::ack::TransitionAck;
use crate::excerpt::excerpt;
use crate::keys::{FleetName, Key};
use crate::message_kind::MessageKind;
use crate::wire::{
    Decoded, WireHeader, decode_learner_message, decode_robot_message, decode_transition_ack,
};
use crate::wire_error::WireError;
use crate::wire_limits::WireLimits;

/// Decodes and validates the buffers one end of a link receives.
#[derive(Debug, Clone, PartialEq)]
pub struct WireReceiver {
    fleet: FleetName,
    message_limits: MessageLimits,
    wire_limits: WireLimits,
}

impl WireReceiver {
    /// A receiver for `fleet` with these limits.
    pub fn new(fleet: FleetName, message_limits: MessageLimits, wire_limits: WireLimits) -> Self {
        Self {
            fleet,
            message_limits,
            wire_limits,
        }
    }

    /// The learner's receiver: robot messages within
    /// [`WireLimits::for_robot_messages`].
    pub fn at_learner(fleet: FleetName, message_limits: MessageLimits) -> Self {
        let wire = WireLimits::for_robot_messages(&message_limits);
        Self::new(fleet, message_limits, wire)
    }

    /// A robot's receiver: learner messages within
    /// [`WireLimits::for_learner_messages`].
    pub fn at_robot(fleet: FleetName, message_limits: MessageLimits) -> Self {
        let wire = WireLimits::for_learner_messages(&message_limits);
        Self::new(fleet, message_limits, wire)
    }

    /// The fleet it serves.
    pub fn fleet(&self) -> &FleetName {
        &self.fleet
    }

    /// The size limits it enforces before parsing.
    pub fn wire_limits(&self) -> &WireLimits {
        &self.wire_limits
    }

    /// A robot → learner buffer received on key expression `key`.
    ///
    /// # Errors
    ///
    /// A [`WireError`] naming the first problem: the key, the wire format,
    /// the fleet, a key that is not the message's (another robot's id, or
    /// another kind), or [`WireError::Rejected`] by the validation.
    pub fn robot_message(
        &self,
        key: &str,
        bytes: &[u8],
    ) -> Result<Decoded<RobotMessage>, WireError> {
        let key = self.key(key)?;
        let decoded = decode_robot_message(bytes, &self.wire_limits)?;
        self.check_header(&key, &decoded.header)?;
        validate_robot_message(&decoded.message, &self.message_limits)?;
        Ok(decoded)
    }

    /// A learner → robot buffer received on key expression `key`; `newest`
    /// is the newest weights version already received (older or equal
    /// weights are refused as stale).
    ///
    /// # Errors
    ///
    /// As [`WireReceiver::robot_message`].
    pub fn learner_message(
        &self,
        key: &str,
        bytes: &[u8],
        newest: Option<u64>,
    ) -> Result<Decoded<LearnerMessage>, WireError> {
        let key = self.key(key)?;
        let decoded = decode_learner_message(bytes, &self.wire_limits)?;
        self.check_header(&key, &decoded.header)?;
        validate_learner_message(&decoded.message, newest, &self.message_limits)?;
        Ok(decoded)
    }

    /// The learner's acknowledgement received on key expression `key` (the
    /// caller checks that it addresses its own robot).
    ///
    /// # Errors
    ///
    /// As [`WireReceiver::robot_message`] (there is no runtime validation:
    /// every field is a plain counter).
    pub fn transition_ack(
        &self,
        key: &str,
        bytes: &[u8],
    ) -> Result<Decoded<TransitionAck>, WireError> {
        let key = self.key(key)?;
        let decoded = decode_transition_ack(bytes, &self.wire_limits)?;
        self.check_header(&key, &decoded.header)?;
        Ok(decoded)
    }

    fn key(&self, key: &str) -> Result<Key, WireError> {
        let parsed = Key::parse(key).map_err(WireError::Key)?;
        if parsed.fleet() != &self.fleet {
            return Err(self.wrong_fleet(parsed.fleet().as_str()));
        }
        Ok(parsed)
    }

    fn wrong_fleet(&self, found: &str) -> WireError {
        WireError::WrongFleet {
            found: excerpt(found),
            expected: self.fleet.to_string(),
        }
    }

    fn check_header(&self, key: &Key, header: &WireHeader) -> Result<(), WireError> {
        if header.fleet != self.fleet {
            return Err(self.wrong_fleet(header.fleet.as_str()));
        }
        let kind_matches = matches!(
            (key, header.kind),
            (Key::Transitions { .. }, MessageKind::Transition)
                | (Key::RobotStatus { .. }, MessageKind::RobotStatus)
                | (Key::Actor { .. }, MessageKind::ActorWeights)
                | (Key::LearnerStatus { .. }, MessageKind::LearnerStatus)
                | (Key::Ack { .. }, MessageKind::TransitionAck)
        );
        if !kind_matches || key.named_robot() != header.robot_id {
            return Err(WireError::WrongKey {
                key: excerpt(&key.to_string()),
                kind: header.kind.name(),
                sender: match header.robot_id {
                    Some(id) if header.kind == MessageKind::TransitionAck => {
                        format!("the learner to robot {id}")
                    }
                    Some(id) => format!("robot {id}"),
                    None => "the learner".to_string(),
                },
            });
        }
        Ok(())
    }
}
