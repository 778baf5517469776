//! The learner's acknowledgement of one robot's transitions: the link's own
//! message (kind `transition_ack`, key `selfi/<fleet>/learner/ack/<robot_id>`),
//! which makes delivery survive a learner that is unreachable, restarted or
//! killed (SPEC S12, issue 12 item 5).
//!
//! The protocol is go-back-N over the robot's spool
//! ([`crate::spool::TransitionSpool`]):
//!
//! - The learner takes a robot's transitions strictly in sequence order:
//!   the next expected number is accepted, a lower one is a duplicate, a
//!   higher one (something before it was lost) is dropped and answered
//!   with `resend = 1`. So the buffer holds each transition once, in order.
//! - It acknowledges each robot about every
//!   [`ACK_INTERVAL_MS`] and at once when the robot's liveliness token
//!   appears: `next_transition` (the next number it expects),
//!   `durable_transition` (every number below it is in a learner
//!   checkpoint, or in the buffer of a learner that keeps none),
//!   `next_status`, and `incarnation` (a number drawn when the learner's
//!   link opens: a restarted learner has another).
//! - The robot appends each transition to its spool, publishes only while
//!   it is in sync, and releases what is durable. It falls out of sync when
//!   the learner's token goes, and gets back into sync on the first
//!   acknowledgement after that, on one of a new incarnation, or on
//!   `resend = 1`: it then goes back to `next_transition` and publishes
//!   everything from there again. A fresh robot takes its first number from
//!   the learner's first acknowledgement, so a restarted robot process
//!   continues its id's numbering.

use crate::layout::{TensorReader, TensorSet};
use crate::wire_error::WireError;

/// How often the learner acknowledges each live robot (ms).
pub const ACK_INTERVAL_MS: u64 = 200;

/// What the learner has of one robot's messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TransitionAck {
    /// The transition sequence number it expects next.
    pub next_transition: u64,
    /// Every transition below this number is durable (in a checkpoint).
    pub durable_transition: u64,
    /// The status sequence number it expects next (at least).
    pub next_status: u64,
    /// Drawn when the learner's link opened; a new value means a new learner process.
    pub incarnation: u64,
    /// The learner dropped a transition ahead of `next_transition`: go back to it.
    pub resend: bool,
}

impl TransitionAck {
    pub(crate) fn tensors(&self) -> TensorSet {
        let mut s = TensorSet::default();
        s.u64("next_transition", self.next_transition);
        s.u64("durable_transition", self.durable_transition);
        s.u64("next_status", self.next_status);
        s.u64("incarnation", self.incarnation);
        s.u8s("resend", vec![], vec![u8::from(self.resend)]);
        s
    }

    pub(crate) fn from_tensors(r: &TensorReader<'_>) -> Result<Self, WireError> {
        let [resend] = r.flags::<1>("resend")?;
        Ok(Self {
            next_transition: r.u64("next_transition")?,
            durable_transition: r.u64("durable_transition")?,
            next_status: r.u64("next_status")?,
            incarnation: r.u64("incarnation")?,
            resend,
        })
    }
}
