//! The static world built from a scenario: colliders, appearance, floor.

mod appearance;
mod floor;
mod obstacle;
mod static_world;

pub use appearance::seeded_appearance;
pub use floor::FloorRegion;
pub use obstacle::{Collider, Obstacle, ObstacleKind};
pub use static_world::{RayHit, StaticWorld};
