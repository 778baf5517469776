//! Scenarios: buildings described as data (TOML or JSON).
//!
//! The schema is documented field by field in `docs/formats/scenario.md`.

mod error;
mod schema;
mod validate;
/// Geometry helpers shared with the world builder.
pub mod validate_helpers {
    pub use super::validate::{ROUTE_CLEARANCE, segment_cuboid, wall_segments};
}
pub use validate::{
    APPEARANCE_PERIOD_RANGE, BUILTIN_SCENARIOS, MAX_LIST_ENTRIES, MAX_PEDESTRIANS, MAX_POINTS,
};

pub use error::{ScenarioError, ScenarioErrorKind};
pub use schema::{
    Appearance, FloorSpec, FurnitureSpec, MarkerSpec, ObstacleSet, PatternSpec, PedestrianMode,
    PedestrianSpec, RepeatSpec, RouteSpec, Scenario, ShapeSpec, SmallObjectSet, SmallObjectSpec,
    WallSpec,
};
