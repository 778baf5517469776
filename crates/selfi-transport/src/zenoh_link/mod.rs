//! The Zenoh implementation of the runtime's `RobotLink` and `LearnerLink`
//! (SPEC S12): the wire format of [`crate::wire`] on the key expressions of
//! [`crate::keys`], every received buffer through [`crate::WireReceiver`],
//! and liveliness tokens so that each side sees the other come and go.
//!
//! The traits stay synchronous: Zenoh runs its own runtime threads, the
//! links use its blocking API (`Wait`), and subscriber callbacks only move
//! received buffers into a std channel ([`inbox`]) that the link's owner
//! reads. One channel per link keeps the order in which one peer's
//! messages arrived — what the lock-step learner builds on.
//!
//! Who may talk (docs/security.md): with a [`SessionSecurity`] in its
//! [`ZenohOptions`] a session speaks TLS 1.3 with mutual authentication on
//! `tls/` endpoints ([`pem_files`] checks the PEM files first) and installs
//! zenoh access control ([`access_control`]) keyed on the peers'
//! certificate common names, so that a robot publishes only under its own
//! id and only the learner publishes weights. [`FleetSecurity`] reads the
//! fleet's one security file and gives each role its session.

pub mod access_control;
pub mod delivery;
pub mod endpoint;
pub mod fleet_security;
pub mod inbox;
pub mod learner_link;
pub mod outbox;
pub mod pem_files;
pub mod robot_link;
pub mod security_error;
pub mod session_security;
pub mod zenoh_link_error;
pub mod zenoh_options;

pub use access_control::{AccessControl, AccessSide};
pub use delivery::DeliveryStats;
pub use endpoint::{Endpoint, Protocol};
pub use fleet_security::{FleetSecurity, Party};
pub use learner_link::ZenohLearnerLink;
pub use robot_link::ZenohRobotLink;
pub use security_error::SecurityError;
pub use session_security::SessionSecurity;
pub use zenoh_link_error::ZenohLinkError;
pub use zenoh_options::{SessionMode, ZenohOptions};
