//! The generator's parameters, their defaults and their validation.

use serde::{Deserialize, Serialize};

use super::layout::{WALL_MARGIN, fallback_layout};
use super::passage::JAMB;

/// An inclusive range `[min, max]` of a configuration value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interval<T> {
    /// Smallest value.
    pub min: T,
    /// Largest value.
    pub max: T,
}

impl<T> Interval<T> {
    /// The range `[min, max]`.
    pub const fn new(min: T, max: T) -> Self {
        Self { min, max }
    }
}

/// Parameters of the building generator. Sizes are metres; counts are drawn
/// uniformly from their interval per building.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProceduralConfig {
    /// Columns of the cell grid (default: `2..=5`).
    pub columns: Interval<u32>,
    /// Rows of the cell grid (default: `2..=4`).
    pub rows: Interval<u32>,
    /// Free size of a room band, wall face to wall face (m) (default: `4.0..=8.0`).
    pub room_size: Interval<f32>,
    /// Free width of a corridor band, wall face to wall face (m) (default: `1.6..=3.0`).
    pub corridor_width: Interval<f32>,
    /// Probability that a border band of the grid is a corridor (default: `0.5`).
    pub corridor_probability: f32,
    /// Width of a doorway between rooms on the loop, between the wall ends'
    /// centre lines; the free opening is this minus `wall_thickness` (m)
    /// (default: `1.3..=1.9`).
    pub door_width: Interval<f32>,
    /// Thickness of opaque walls (m) (default: `0.15`); glass is `0.05` m.
    pub wall_thickness: f32,
    /// Length of one lap of the robot's route (m) (default: `40.0..=120.0`).
    pub lap_length: Interval<f32>,
    /// How far the route wanders from the cells' centre lines, as a fraction
    /// of the room it has; `0` gives straight legs (default: `0.6`).
    pub route_wander: f32,
    /// Probability that a wall without a doorway next to the loop, or an
    /// outer wall (half this), is glass (default: `0.25`).
    pub glass_wall_probability: f32,
    /// Free-standing glass partitions in rooms on the loop (default: `0..=3`).
    pub glass_partitions: Interval<u32>,
    /// Furniture pieces tried per room cell (default: `0..=3`).
    pub furniture_per_cell: Interval<u32>,
    /// Thin-legged chairs tried around each table (default: `0..=4`).
    pub chairs_per_table: Interval<u32>,
    /// Train-set small objects on the route (default: `3..=8`).
    pub small_objects: Interval<u32>,
    /// Per-episode displacement of each small object (m) (default: `0.3`).
    pub small_object_jitter: f32,
    /// Uneven mats across the route (default: `1..=3`).
    pub mats: Interval<u32>,
    /// Pedestrians, a stream counting each of its members (default: `0..=20`).
    pub pedestrians: Interval<u32>,
    /// Target spacing of AR markers along the route (m) (default: `15.0`).
    pub marker_spacing: f32,
    /// Clearance between the route and furniture or glass partitions (m) (default: `0.8`).
    pub furniture_clearance: f32,
    /// Clearance between the route and thin-legged chairs (m) (default: `0.55`).
    pub chair_clearance: f32,
}

impl Default for ProceduralConfig {
    fn default() -> Self {
        Self {
            columns: Interval::new(2, 5),
            rows: Interval::new(2, 4),
            room_size: Interval::new(4.0, 8.0),
            corridor_width: Interval::new(1.6, 3.0),
            corridor_probability: 0.5,
            door_width: Interval::new(1.3, 1.9),
            wall_thickness: 0.15,
            lap_length: Interval::new(40.0, 120.0),
            route_wander: 0.6,
            glass_wall_probability: 0.25,
            glass_partitions: Interval::new(0, 3),
            furniture_per_cell: Interval::new(0, 3),
            chairs_per_table: Interval::new(0, 4),
            small_objects: Interval::new(3, 8),
            small_object_jitter: 0.3,
            mats: Interval::new(1, 3),
            pedestrians: Interval::new(0, 20),
            marker_spacing: 15.0,
            furniture_clearance: 0.8,
            chair_clearance: 0.55,
        }
    }
}

/// A [`ProceduralConfig`] field has an invalid value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("procedural config: field `{field}`: {message}")]
pub struct ProceduralConfigError {
    /// Path of the field, e.g. `room_size.min`.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

pub(super) fn config_error(field: &str, message: String) -> ProceduralConfigError {
    ProceduralConfigError {
        field: field.to_string(),
        message,
    }
}

pub(super) fn check_value(
    field: &str,
    v: f32,
    lo: f32,
    hi: f32,
) -> Result<(), ProceduralConfigError> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(config_error(
            field,
            format!("must be in [{lo}, {hi}] (got {v})"),
        ))
    }
}

pub(super) fn check_interval_f32(
    field: &str,
    iv: Interval<f32>,
    lo: f32,
    hi: f32,
) -> Result<(), ProceduralConfigError> {
    check_value(&format!("{field}.min"), iv.min, lo, hi)?;
    check_value(&format!("{field}.max"), iv.max, lo, hi)?;
    if iv.min > iv.max {
        return Err(config_error(
            &format!("{field}.max"),
            format!("must be >= {field}.min (got {} < {})", iv.max, iv.min),
        ));
    }
    Ok(())
}

pub(super) fn check_interval_u32(
    field: &str,
    iv: Interval<u32>,
    lo: u32,
    hi: u32,
) -> Result<(), ProceduralConfigError> {
    for (name, v) in [("min", iv.min), ("max", iv.max)] {
        if v < lo || v > hi {
            return Err(config_error(
                &format!("{field}.{name}"),
                format!("must be in [{lo}, {hi}] (got {v})"),
            ));
        }
    }
    if iv.min > iv.max {
        return Err(config_error(
            &format!("{field}.max"),
            format!("must be >= {field}.min (got {} < {})", iv.max, iv.min),
        ));
    }
    Ok(())
}

impl ProceduralConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ProceduralConfigError> {
        check_interval_u32("columns", self.columns, 2, 8)?;
        check_interval_u32("rows", self.rows, 2, 8)?;
        check_value("wall_thickness", self.wall_thickness, 0.05, 0.5)?;
        check_interval_f32(
            "corridor_width",
            self.corridor_width,
            2.0 * WALL_MARGIN,
            6.0,
        )?;
        check_interval_f32("door_width", self.door_width, 0.5, 4.0)?;
        if self.door_width.min - self.wall_thickness < 1.0 {
            return Err(config_error(
                "door_width.min",
                format!(
                    "the free opening (door width minus wall thickness) must be at least 1.0 m (got {})",
                    self.door_width.min - self.wall_thickness
                ),
            ));
        }
        check_interval_f32("room_size", self.room_size, 3.0, 20.0)?;
        if self.room_size.min < self.door_width.max + 2.0 * JAMB {
            return Err(config_error(
                "room_size.min",
                format!(
                    "must leave {JAMB} m of wall on both sides of the widest door (at least {} m, got {})",
                    self.door_width.max + 2.0 * JAMB,
                    self.room_size.min
                ),
            ));
        }
        check_value("corridor_probability", self.corridor_probability, 0.0, 1.0)?;
        check_value("route_wander", self.route_wander, 0.0, 1.0)?;
        check_value(
            "glass_wall_probability",
            self.glass_wall_probability,
            0.0,
            1.0,
        )?;
        check_interval_u32("glass_partitions", self.glass_partitions, 0, 20)?;
        check_interval_u32("furniture_per_cell", self.furniture_per_cell, 0, 12)?;
        check_interval_u32("chairs_per_table", self.chairs_per_table, 0, 8)?;
        check_interval_u32("small_objects", self.small_objects, 0, 50)?;
        check_value("small_object_jitter", self.small_object_jitter, 0.0, 1.0)?;
        check_interval_u32("mats", self.mats, 0, 20)?;
        check_interval_u32("pedestrians", self.pedestrians, 0, 200)?;
        check_value("marker_spacing", self.marker_spacing, 3.0, 100.0)?;
        check_value("furniture_clearance", self.furniture_clearance, 0.5, 3.0)?;
        check_value("chair_clearance", self.chair_clearance, 0.4, 3.0)?;
        check_interval_f32("lap_length", self.lap_length, 10.0, 1000.0)?;
        if self.lap_length.max - self.lap_length.min < 1.0 {
            return Err(config_error(
                "lap_length.max",
                format!(
                    "must exceed lap_length.min by at least 1 m (got {} and {})",
                    self.lap_length.min, self.lap_length.max
                ),
            ));
        }
        if fallback_layout(self).is_none() {
            return Err(config_error(
                "lap_length",
                format!(
                    "no grid within `columns`, `rows` and `room_size` gives a lap of {}–{} m",
                    self.lap_length.min, self.lap_length.max
                ),
            ));
        }
        Ok(())
    }
}
