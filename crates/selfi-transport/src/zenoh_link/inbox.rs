//! What Zenoh's callbacks hand to a link: received buffers (already
//! checked against the size limit, so an oversized one is never copied) and
//! liveliness changes, on one std channel in arrival order.

use std::sync::mpsc::Sender;

use zenoh::sample::{Sample, SampleKind};

/// One event for a link's owner.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Inbound {
    /// A buffer received on key expression `key`.
    Message {
        /// The sample's key expression.
        key: String,
        /// The payload.
        bytes: Vec<u8>,
    },
    /// A buffer longer than the receiver's limit (dropped unread).
    Oversized {
        /// The sample's key expression.
        key: String,
        /// Its length.
        bytes: usize,
    },
    /// A liveliness token appeared (`alive`) or went away.
    Liveliness {
        /// The token's key expression.
        key: String,
        /// Whether it is alive now.
        alive: bool,
    },
}

/// A subscriber callback: forwards samples of at most `max_bytes`.
pub(crate) fn message_callback(
    tx: Sender<Inbound>,
    max_bytes: usize,
) -> impl Fn(Sample) + Send + Sync + 'static {
    move |sample: Sample| {
        let key = sample.key_expr().as_str().to_string();
        let len = sample.payload().len();
        let event = if len > max_bytes {
            Inbound::Oversized { key, bytes: len }
        } else {
            Inbound::Message {
                key,
                bytes: sample.payload().to_bytes().into_owned(),
            }
        };
        // The link is gone: nothing to deliver to.
        let _ = tx.send(event);
    }
}

/// A liveliness subscriber callback.
pub(crate) fn liveliness_callback(tx: Sender<Inbound>) -> impl Fn(Sample) + Send + Sync + 'static {
    move |sample: Sample| {
        let event = Inbound::Liveliness {
            key: sample.key_expr().as_str().to_string(),
            alive: sample.kind() == SampleKind::Put,
        };
        let _ = tx.send(event);
    }
}
