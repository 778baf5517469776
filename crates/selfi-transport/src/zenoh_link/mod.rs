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

pub mod endpoint;
pub mod inbox;
pub mod learner_link;
pub mod robot_link;
pub mod zenoh_link_error;
pub mod zenoh_options;

pub use endpoint::Endpoint;
pub use learner_link::ZenohLearnerLink;
pub use robot_link::ZenohRobotLink;
pub use zenoh_link_error::ZenohLinkError;
pub use zenoh_options::{SessionMode, ZenohOptions};
