//! The static world built from a scenario: colliders, appearance, floor.

mod appearance;
mod floor;
mod obstacle;
mod static_world;

pub use appearance::seeded_appearance;
pub use floor::FloorRegion;
pub use obstacle::{Collider, Obstacle, ObstacleKind};
pub(crate) use static_world::collider_of as shifted_collider_of;
pub use static_world::{RayHit, StaticWorld};
