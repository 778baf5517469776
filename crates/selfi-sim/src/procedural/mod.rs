//! Procedural buildings for the offline dataset (SPEC S2.1, S7.1), so that the
//! offline data never comes from the evaluation buildings `env1`–`env3`.
//!
//! A building is a grid of `columns x rows` cells separated by walls. The
//! cells on the border of the grid form a ring; the robot's closed-loop route
//! runs through it cell by cell, through doorways between rooms and along open
//! corridor sections. The inner cells are closed rooms, seen through walls and
//! glass. Each column and row of the grid is a *band*: a room band
//! (`room_size` wide) or, on the border, possibly a corridor band
//! (`corridor_width` wide), so the loop alternates between rooms and
//! corridors. The building is then fitted out: glass walls and free-standing
//! glass partitions, furniture with thin-legged chairs beside the route,
//! train-set small objects on the route, uneven mats across it, a distinct
//! floor region per room and corridor, AR markers along the route, and
//! pedestrians walking along and across it.
//!
//! The route keeps at least [`WALL_MARGIN`] from every wall face by
//! construction (inside each cell it stays in the cell's rectangle shrunk by
//! that margin, and it crosses doorways perpendicularly at their centre), and
//! everything placed later keeps its own clearance from the route, so every
//! building passes
//! [`Scenario::validate`](crate::scenario::Scenario::validate). The same
//! `(config, seed)` always gives the same building; each stage draws from
//! its own random stream.
//!
//! One file per stage or concept: [`config`](ProceduralConfig) (parameters
//! and validation), `generator` (the stages in order), `layout` (the grid),
//! `passage` (doorways and open corridor crossings), `route`, `builder` (the
//! scenario under construction and its clearance queries), `walls`,
//! `pedestrians`, `furniture`, `small_objects`, `floors`, `markers` and
//! `geometry`.

mod builder;
mod config;
mod floors;
mod furniture;
mod generator;
mod geometry;
mod layout;
mod markers;
mod passage;
mod pedestrians;
mod route;
mod small_objects;
mod walls;

pub use config::{Interval, ProceduralConfig, ProceduralConfigError};
pub use generator::{generate_building, try_generate_building};
pub use layout::WALL_MARGIN;
pub use small_objects::TRAIN_SMALL_OBJECT_COLORS;
