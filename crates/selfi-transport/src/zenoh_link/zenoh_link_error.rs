//! Why a Zenoh link could not be set up.

use thiserror::Error;

use crate::keys::KeyError;
use crate::wire_error::WireError;
use crate::zenoh_link::security_error::SecurityError;

/// A Zenoh link that could not be opened, or a message that could not be
/// put on it.
#[derive(Debug, Error)]
pub enum ZenohLinkError {
    /// An endpoint that is not `tcp/<host>:<port>`.
    #[error("endpoint `{endpoint}`: {reason}")]
    BadEndpoint {
        /// The endpoint as given (capped).
        endpoint: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Options that do not make a usable session (e.g. nothing to listen
    /// on or connect to).
    #[error("zenoh options: {0}")]
    Options(String),
    /// A fleet name or robot id that is not one of ours.
    #[error(transparent)]
    Key(#[from] KeyError),
    /// Zenoh refused to open the session (e.g. the listen port is in use).
    #[error("could not open the zenoh session ({what}): {reason}")]
    Open {
        /// Which side, and its endpoints.
        what: String,
        /// Zenoh's error.
        reason: String,
    },
    /// Zenoh refused a publisher, subscriber or liveliness token.
    #[error("could not declare the zenoh {what} on `{key}`: {reason}")]
    Declare {
        /// `publisher`, `subscriber`, `liveliness token`, ...
        what: &'static str,
        /// Its key expression.
        key: String,
        /// Zenoh's error.
        reason: String,
    },
    /// The other side did not show up in time.
    #[error("no {peer} of fleet `{fleet}` appeared within {seconds} s")]
    PeerAbsent {
        /// `learner` or `robot`.
        peer: &'static str,
        /// The fleet.
        fleet: String,
        /// How long we waited.
        seconds: f32,
    },
    /// A security file, certificate or key that cannot be used (named in
    /// the error).
    #[error(transparent)]
    Security(#[from] SecurityError),
    /// A message this side could not encode.
    #[error(transparent)]
    Wire(#[from] WireError),
}
