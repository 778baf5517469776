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
//! building passes [`Scenario::validate`]. The same `(config, seed)` always
//! gives the same building; each stage draws from its own random stream.

use nalgebra::{Point2, Vector2};
use parry2d::math::Isometry;
use parry2d::query;
use parry2d::shape::{Ball, Cuboid, Segment, Shape};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::scenario::validate_helpers::segment_cuboid;
use crate::scenario::{
    FloorSpec, FurnitureSpec, MarkerSpec, PedestrianMode, PedestrianSpec, RepeatSpec, RouteSpec,
    Scenario, ShapeSpec, SmallObjectSet, SmallObjectSpec, WallSpec,
};
use crate::world::Collider;

/// A 2D point `[x, y]` in metres.
type Xy = [f32; 2];

/// Colours of the training set of small objects (cardboard, bins, crates).
/// The built-in scenarios use these for their `train` set and none of them
/// for their `unseen` set; the generator uses only these.
pub const TRAIN_SMALL_OBJECT_COLORS: [[u8; 3]; 6] = [
    [156, 112, 68],
    [40, 80, 170],
    [230, 120, 30],
    [40, 130, 70],
    [200, 180, 140],
    [96, 96, 104],
];

/// Clearance the route keeps from every wall face (m).
pub const WALL_MARGIN: f32 = 0.6;
/// Minimum length of wall beside a doorway (m).
const JAMB: f32 = 0.3;
/// Depth of the points in front of and behind a doorway that make the route
/// cross it perpendicularly (m).
const APPROACH_DEPTH: f32 = 0.8;
/// Range (m) within which a marker must be seen from the route.
const MARKER_RANGE: f32 = 3.0;
/// Band-size blend factors are drawn in `[BLEND_MIN, 1]`.
const BLEND_MIN: f32 = 0.15;
/// Layout draws before falling back to a plain grid of rooms.
const LAYOUT_ATTEMPTS: usize = 64;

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

fn config_error(field: &str, message: String) -> ProceduralConfigError {
    ProceduralConfigError {
        field: field.to_string(),
        message,
    }
}

fn check_value(field: &str, v: f32, lo: f32, hi: f32) -> Result<(), ProceduralConfigError> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(config_error(
            field,
            format!("must be in [{lo}, {hi}] (got {v})"),
        ))
    }
}

fn check_interval_f32(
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

fn check_interval_u32(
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

/// A random building for the offline dataset, from `config` and `seed`.
///
/// # Panics
/// If `config` is invalid; use [`try_generate_building`] to get the error.
pub fn generate_building(config: &ProceduralConfig, seed: u64) -> Scenario {
    try_generate_building(config, seed).unwrap_or_else(|e| panic!("{e}"))
}

/// A random building for the offline dataset, or the configuration error.
pub fn try_generate_building(
    config: &ProceduralConfig,
    seed: u64,
) -> Result<Scenario, ProceduralConfigError> {
    config.validate()?;
    let stream = |s: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(s);
        rng
    };
    let layout = draw_layout(config, &mut stream(1));
    let (ring, passages, route) = plan_route(config, &layout, &mut stream(2));
    let mut b = Builder::new(config, layout, ring, passages, route);
    b.build_walls(&mut stream(3));
    b.place_pedestrians(&mut stream(4));
    b.place_glass_partitions(&mut stream(5));
    b.place_furniture(&mut stream(6));
    b.place_small_objects(&mut stream(7));
    b.place_mats(&mut stream(8));
    b.paint_floors(&mut stream(9));
    b.place_markers();
    Ok(b.finish(seed, stream(10).random()))
}

// ------------------------------------------------------------ layout ----

/// A cell of the grid: column `i`, row `j`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Cell {
    i: usize,
    j: usize,
}

/// An axis-aligned rectangle (m).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    min: Xy,
    max: Xy,
}

impl Rect {
    /// Shrunk by `m` on every side; an axis too short collapses to its centre.
    fn shrink(self, m: f32) -> Rect {
        let mut r = self;
        for k in 0..2 {
            if self.max[k] - self.min[k] >= 2.0 * m {
                r.min[k] = self.min[k] + m;
                r.max[k] = self.max[k] - m;
            } else {
                let c = 0.5 * (self.min[k] + self.max[k]);
                r.min[k] = c;
                r.max[k] = c;
            }
        }
        r
    }

    fn size(&self, k: usize) -> f32 {
        self.max[k] - self.min[k]
    }

    fn center(&self) -> Xy {
        [
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
        ]
    }

    fn polygon(&self) -> Vec<Xy> {
        vec![
            self.min,
            [self.max[0], self.min[1]],
            self.max,
            [self.min[0], self.max[1]],
        ]
    }
}

/// The grid: wall centre lines and which bands are corridors.
#[derive(Debug, Clone)]
struct Layout {
    /// Wall thickness (m).
    t: f32,
    /// Vertical grid lines `x_0 = 0 < ... < x_C` (m).
    xs: Vec<f32>,
    /// Horizontal grid lines `y_0 = 0 < ... < y_R` (m).
    ys: Vec<f32>,
    col_corridor: Vec<bool>,
    row_corridor: Vec<bool>,
}

impl Layout {
    fn cols(&self) -> usize {
        self.xs.len() - 1
    }

    fn rows(&self) -> usize {
        self.ys.len() - 1
    }

    fn on_ring(&self, c: Cell) -> bool {
        c.i == 0 || c.j == 0 || c.i + 1 == self.cols() || c.j + 1 == self.rows()
    }

    /// The ring of border cells, counter-clockwise from the south-west corner.
    fn ring(&self) -> Vec<Cell> {
        let (c, r) = (self.cols(), self.rows());
        let mut ring = Vec::with_capacity(2 * (c + r) - 4);
        ring.extend((0..c).map(|i| Cell { i, j: 0 }));
        ring.extend((1..r).map(|j| Cell { i: c - 1, j }));
        ring.extend((0..c - 1).rev().map(|i| Cell { i, j: r - 1 }));
        ring.extend((1..r - 1).rev().map(|j| Cell { i: 0, j }));
        ring
    }

    /// Cell rectangle between wall centre lines.
    fn rect(&self, c: Cell) -> Rect {
        Rect {
            min: [self.xs[c.i], self.ys[c.j]],
            max: [self.xs[c.i + 1], self.ys[c.j + 1]],
        }
    }

    /// Free rectangle of a cell, between wall faces.
    fn free(&self, c: Cell) -> Rect {
        self.rect(c).shrink(0.5 * self.t)
    }

    /// Where the route may go in a cell: [`WALL_MARGIN`] from every wall face.
    fn safe(&self, c: Cell) -> Rect {
        self.free(c).shrink(WALL_MARGIN)
    }

    fn is_room(&self, c: Cell) -> bool {
        !self.col_corridor[c.i] && !self.row_corridor[c.j]
    }
}

/// Band sizes, blended between their smallest and largest by `s * u`.
fn band_sizes(cfg: &ProceduralConfig, corridor: &[bool], u: &[f32], s: f32) -> Vec<f32> {
    corridor
        .iter()
        .zip(u)
        .map(|(&c, &u)| {
            let iv = if c { cfg.corridor_width } else { cfg.room_size };
            let w = (s * u).clamp(0.0, 1.0);
            iv.min + (iv.max - iv.min) * w + cfg.wall_thickness
        })
        .collect()
}

fn grid_lines(sizes: &[f32]) -> Vec<f32> {
    let mut lines = vec![0.0];
    for s in sizes {
        let last = *lines.last().expect("starts with 0");
        lines.push(last + s);
    }
    lines
}

/// Band kinds and blend factors of a layout family; `at(s)` picks its member.
#[derive(Debug, Clone)]
struct LayoutFamily {
    col_corridor: Vec<bool>,
    row_corridor: Vec<bool>,
    col_u: Vec<f32>,
    row_u: Vec<f32>,
}

impl LayoutFamily {
    fn at(&self, cfg: &ProceduralConfig, s: f32) -> Layout {
        Layout {
            t: cfg.wall_thickness,
            xs: grid_lines(&band_sizes(cfg, &self.col_corridor, &self.col_u, s)),
            ys: grid_lines(&band_sizes(cfg, &self.row_corridor, &self.row_u, s)),
            col_corridor: self.col_corridor.clone(),
            row_corridor: self.row_corridor.clone(),
        }
    }

    /// Lap lengths of the straight (no wander) route over the family.
    fn length_range(&self, cfg: &ProceduralConfig) -> (f32, f32) {
        (
            straight_lap_length(cfg, &self.at(cfg, 0.0)),
            straight_lap_length(cfg, &self.at(cfg, 1.0 / BLEND_MIN)),
        )
    }

    /// The member whose straight lap is `target` long (bisection: the length
    /// grows monotonically with every band size).
    fn solve(&self, cfg: &ProceduralConfig, target: f32) -> Layout {
        let (mut lo, mut hi) = (0.0f32, 1.0 / BLEND_MIN);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if straight_lap_length(cfg, &self.at(cfg, mid)) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        self.at(cfg, 0.5 * (lo + hi))
    }
}

/// Lap lengths the generator aims at, inside `lap_length` with room for the
/// route's wander.
fn target_range(cfg: &ProceduralConfig) -> (f32, f32) {
    let span = cfg.lap_length.max - cfg.lap_length.min;
    (
        cfg.lap_length.min + 0.1 * span,
        cfg.lap_length.max - 0.2 * span,
    )
}

fn draw_layout(cfg: &ProceduralConfig, rng: &mut ChaCha8Rng) -> Layout {
    let (lo, hi) = target_range(cfg);
    for _ in 0..LAYOUT_ATTEMPTS {
        let c = rng.random_range(cfg.columns.min..=cfg.columns.max) as usize;
        let r = rng.random_range(cfg.rows.min..=cfg.rows.max) as usize;
        let mut border = |n: usize, k: usize| {
            (k == 0 || k + 1 == n) && rng.random_bool(f64::from(cfg.corridor_probability))
        };
        let col_corridor: Vec<bool> = (0..c).map(|k| border(c, k)).collect();
        let row_corridor: Vec<bool> = (0..r).map(|k| border(r, k)).collect();
        let family = LayoutFamily {
            col_corridor,
            row_corridor,
            col_u: (0..c).map(|_| rng.random_range(BLEND_MIN..=1.0)).collect(),
            row_u: (0..r).map(|_| rng.random_range(BLEND_MIN..=1.0)).collect(),
        };
        let (l0, l1) = family.length_range(cfg);
        let (a, b) = (lo.max(l0), hi.min(l1));
        if a <= b {
            let target = rng.random_range(a..=b);
            return family.solve(cfg, target);
        }
    }
    fallback_layout(cfg).expect("validate() checked that a plain grid of rooms fits the lap length")
}

/// The first plain grid of rooms (no corridors, equal blend) whose lap can
/// hit the target range, sized to the middle of what it can reach.
fn fallback_layout(cfg: &ProceduralConfig) -> Option<Layout> {
    let (lo, hi) = target_range(cfg);
    for c in cfg.columns.min..=cfg.columns.max {
        for r in cfg.rows.min..=cfg.rows.max {
            let family = LayoutFamily {
                col_corridor: vec![false; c as usize],
                row_corridor: vec![false; r as usize],
                col_u: vec![1.0; c as usize],
                row_u: vec![1.0; r as usize],
            };
            let (l0, l1) = family.length_range(cfg);
            let (a, b) = (lo.max(l0), hi.min(l1));
            if a <= b {
                return Some(family.solve(cfg, 0.5 * (a + b)));
            }
        }
    }
    None
}

// ------------------------------------------------------------- route ----

/// A side of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    East,
    North,
    West,
    South,
}

impl Side {
    /// The side of `a` that faces its neighbour `b`.
    fn between(a: Cell, b: Cell) -> Side {
        if b.i > a.i {
            Side::East
        } else if b.i < a.i {
            Side::West
        } else if b.j > a.j {
            Side::North
        } else {
            Side::South
        }
    }

    /// Whether the boundary on this side is a vertical line (`x` = const).
    fn is_vertical(self) -> bool {
        matches!(self, Side::East | Side::West)
    }

    /// Unit normal pointing out of the cell through this side.
    fn normal(self) -> Vector2<f32> {
        match self {
            Side::East => Vector2::new(1.0, 0.0),
            Side::North => Vector2::new(0.0, 1.0),
            Side::West => Vector2::new(-1.0, 0.0),
            Side::South => Vector2::new(0.0, -1.0),
        }
    }
}

/// Where the route passes from one ring cell to the next.
#[derive(Debug, Clone)]
struct Passage {
    from: Cell,
    to: Cell,
    /// Side of `from` facing `to`.
    side: Side,
    /// `x` (vertical boundary) or `y` (horizontal boundary) of the shared wall line.
    line: f32,
    /// Extent of the shared boundary along the line, grid line to grid line.
    lo: f32,
    hi: f32,
    /// Doorway width (between wall-end centre lines); `None`: open corridor.
    door: Option<f32>,
    /// Coordinate along the line where the route crosses (door centre).
    at: f32,
    /// Approach depths into `from` and `to` for a doorway (m).
    depth_from: f32,
    depth_to: f32,
}

impl Passage {
    fn new(layout: &Layout, from: Cell, to: Cell) -> Passage {
        let side = Side::between(from, to);
        let (line, lo, hi) = match side {
            Side::East => (
                layout.xs[from.i + 1],
                layout.ys[from.j],
                layout.ys[from.j + 1],
            ),
            Side::West => (layout.xs[from.i], layout.ys[from.j], layout.ys[from.j + 1]),
            Side::North => (
                layout.ys[from.j + 1],
                layout.xs[from.i],
                layout.xs[from.i + 1],
            ),
            Side::South => (layout.ys[from.j], layout.xs[from.i], layout.xs[from.i + 1]),
        };
        let corridor = if side.is_vertical() {
            layout.row_corridor[from.j]
        } else {
            layout.col_corridor[from.i]
        };
        let across = |c: Cell| {
            let r = layout.rect(c);
            if side.is_vertical() {
                r.size(0)
            } else {
                r.size(1)
            }
        };
        Passage {
            from,
            to,
            side,
            line,
            lo,
            hi,
            door: (!corridor).then_some(0.0),
            at: 0.5 * (lo + hi),
            depth_from: APPROACH_DEPTH.min(0.5 * across(from)),
            depth_to: APPROACH_DEPTH.min(0.5 * across(to)),
        }
    }

    /// Point at coordinate `along` on the line, moved `offset` towards `to`.
    fn point(&self, along: f32, offset: f32) -> Xy {
        let n = self.side.normal();
        let base = if self.side.is_vertical() {
            [self.line, along]
        } else {
            [along, self.line]
        };
        [base[0] + n.x * offset, base[1] + n.y * offset]
    }

    /// Half-range within which the crossing may move off the boundary's centre.
    fn wander_range(&self, t: f32) -> f32 {
        let free = self.hi - self.lo - t;
        match self.door {
            Some(w) => (0.5 * (free - w) - JAMB).max(0.0),
            None => (0.5 * free - WALL_MARGIN).max(0.0),
        }
    }

    /// Route points crossing the passage: in front of and behind a doorway,
    /// or one point on an open corridor boundary.
    fn crossing(&self) -> Vec<Xy> {
        match self.door {
            Some(_) => vec![
                self.point(self.at, -self.depth_from),
                self.point(self.at, self.depth_to),
            ],
            None => vec![self.point(self.at, 0.0)],
        }
    }

    /// Centre of the doorway on the wall line, if it is one.
    fn door_center(&self) -> Option<Xy> {
        self.door.map(|_| self.point(self.at, 0.0))
    }

    fn joins(&self, a: Cell, b: Cell) -> bool {
        (self.from == a && self.to == b) || (self.from == b && self.to == a)
    }
}

/// Passages of a ring; `rng` moves crossings and sizes doors, `None` centres them.
fn passages(
    cfg: &ProceduralConfig,
    layout: &Layout,
    ring: &[Cell],
    mut rng: Option<&mut ChaCha8Rng>,
    wander: f32,
) -> Vec<Passage> {
    let n = ring.len();
    (0..n)
        .map(|k| {
            let mut p = Passage::new(layout, ring[k], ring[(k + 1) % n]);
            if let Some(rng) = rng.as_deref_mut() {
                if p.door.is_some() {
                    p.door = Some(rng.random_range(cfg.door_width.min..=cfg.door_width.max));
                }
                let u: f32 = rng.random_range(-1.0..=1.0);
                p.at += wander * u * p.wander_range(layout.t);
            } else if p.door.is_some() {
                p.door = Some(cfg.door_width.min);
            }
            p
        })
        .collect()
}

/// A route point, remembering the safe rectangle of the corner it turns in.
#[derive(Debug, Clone, Copy)]
struct RoutePoint {
    p: Xy,
    corner: Option<Rect>,
}

/// The closed route through the ring (last point = first).
///
/// `wander_points[k]` is an optional extra point in the k-th ring cell when
/// the route goes straight through it.
fn route_through(
    layout: &Layout,
    ring: &[Cell],
    passages: &[Passage],
    wander_points: &[Option<Xy>],
) -> Vec<Xy> {
    let n = ring.len();
    let mut pts: Vec<RoutePoint> = Vec::new();
    let plain = |p: Xy| RoutePoint { p, corner: None };
    for k in 0..n {
        let pin = &passages[(k + n - 1) % n];
        let pout = &passages[k];
        if pin.side == pout.side {
            // Straight through (entered from the side opposite the exit).
            if let Some(p) = wander_points[k] {
                pts.push(plain(p));
            }
        } else {
            // Turn inside the cell: go on the entry's perpendicular to where it
            // meets the exit's perpendicular.
            let q = if pin.side.is_vertical() {
                [pout.at, pin.at]
            } else {
                [pin.at, pout.at]
            };
            pts.push(RoutePoint {
                p: q,
                corner: Some(layout.safe(ring[k])),
            });
        }
        pts.extend(pout.crossing().into_iter().map(plain));
    }
    simplify(&mut pts);
    chamfer(&mut pts);
    let mut route: Vec<Xy> = pts.iter().map(|r| r.p).collect();
    dedup(&mut route);
    route.push(route[0]);
    route
}

/// Drop (cyclically) points that repeat their predecessor or lie on the line
/// through their neighbours; the remaining path covers the same lines.
fn simplify(pts: &mut Vec<RoutePoint>) {
    let mut changed = true;
    while changed && pts.len() > 3 {
        changed = false;
        let m = pts.len();
        for k in 0..m {
            let a = Point2::from(pts[(k + m - 1) % m].p);
            let b = Point2::from(pts[k].p);
            let c = Point2::from(pts[(k + 1) % m].p);
            let (ab, bc) = (b - a, c - b);
            let cross = ab.x * bc.y - ab.y * bc.x;
            if ab.norm() < 1e-2 || cross.abs() <= 1e-4 * ab.norm() * bc.norm() {
                pts.remove(k);
                changed = true;
                break;
            }
        }
    }
}

/// Cut each corner turn diagonally, staying inside the corner's safe rectangle.
fn chamfer(pts: &mut Vec<RoutePoint>) {
    let mut k = 0;
    while k < pts.len() {
        let m = pts.len();
        if let Some(safe) = pts[k].corner {
            let q = Point2::from(pts[k].p);
            let a = Point2::from(pts[(k + m - 1) % m].p);
            let c = Point2::from(pts[(k + 1) % m].p);
            let (ua, uc) = ((a - q).normalize(), (c - q).normalize());
            let room = |u: Vector2<f32>| {
                let mut t = f32::INFINITY;
                for axis in 0..2 {
                    if u[axis] > 1e-6 {
                        t = t.min((safe.max[axis] - q[axis]) / u[axis]);
                    } else if u[axis] < -1e-6 {
                        t = t.min((safe.min[axis] - q[axis]) / u[axis]);
                    }
                }
                t.max(0.0)
            };
            let cut = (0.5 * (a - q).norm())
                .min(0.5 * (c - q).norm())
                .min(room(ua))
                .min(room(uc))
                .min(1.0);
            if cut > 0.05 {
                let p1 = q + ua * cut;
                let p2 = q + uc * cut;
                pts[k] = RoutePoint {
                    p: [p1.x, p1.y],
                    corner: None,
                };
                pts.insert(
                    k + 1,
                    RoutePoint {
                        p: [p2.x, p2.y],
                        corner: None,
                    },
                );
                k += 1;
            } else {
                pts[k].corner = None;
            }
        }
        k += 1;
    }
}

fn dedup(route: &mut Vec<Xy>) {
    route.dedup_by(|b, a| dist(*a, *b) < 1e-2);
    while route.len() > 1 && dist(route[0], route[route.len() - 1]) < 1e-2 {
        route.pop();
    }
}

/// Lap length of the route with centred crossings and no wander (m).
fn straight_lap_length(cfg: &ProceduralConfig, layout: &Layout) -> f32 {
    let ring = layout.ring();
    let ps = passages(cfg, layout, &ring, None, 0.0);
    path_length(&route_through(layout, &ring, &ps, &vec![None; ring.len()]))
}

/// Orient the ring, place the crossings and the wander points; the wander is
/// halved until the lap fits `lap_length` (the straight lap always does).
fn plan_route(
    cfg: &ProceduralConfig,
    layout: &Layout,
    rng: &mut ChaCha8Rng,
) -> (Vec<Cell>, Vec<Passage>, Vec<Xy>) {
    let mut ring = layout.ring();
    if rng.random_bool(0.5) {
        ring.reverse();
    }
    let start = rng.random_range(0..ring.len());
    ring.rotate_left(start);
    let mut last = None;
    for wander in [1.0, 0.5, 0.25, 0.0].map(|f| f * cfg.route_wander) {
        let ps = passages(cfg, layout, &ring, Some(rng), wander);
        let n = ring.len();
        let wander_points: Vec<Option<Xy>> = (0..n)
            .map(|k| {
                let (pin, pout) = (&ps[(k + n - 1) % n], &ps[k]);
                let safe = layout.safe(ring[k]);
                let travel = if pout.side.is_vertical() { 0 } else { 1 };
                let (u, v): (f32, f32) =
                    (rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0));
                if pin.side != pout.side || layout.rect(ring[k]).size(travel) < 3.0 {
                    return None;
                }
                let c = safe.center();
                let mut p = c;
                p[travel] = c[travel] + 0.25 * u * safe.size(travel);
                p[1 - travel] = c[1 - travel] + 0.5 * wander * v * safe.size(1 - travel);
                Some(p)
            })
            .collect();
        let route = route_through(layout, &ring, &ps, &wander_points);
        let length = path_length(&route);
        let fits = length >= cfg.lap_length.min && length <= cfg.lap_length.max;
        last = Some((ps, route));
        if fits {
            break;
        }
    }
    let (ps, route) = last.expect("at least one attempt");
    (ring, ps, route)
}

// ---------------------------------------------------------- building ----

/// A solid placed so far, for clearance queries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SolidKind {
    Wall,
    Glass,
    Furniture,
    Chair,
}

#[derive(Debug, Clone)]
struct Solid {
    kind: SolidKind,
    collider: Collider,
}

/// The scenario under construction.
#[derive(Debug)]
struct Builder<'a> {
    cfg: &'a ProceduralConfig,
    layout: Layout,
    ring: Vec<Cell>,
    passages: Vec<Passage>,
    route: Vec<Xy>,
    /// Cumulative arc length at each route waypoint (m).
    arc: Vec<f32>,
    solids: Vec<Solid>,
    /// Opaque wall segments `(a, b, thickness)`: marker hosts.
    opaque: Vec<(Xy, Xy, f32)>,
    walls: Vec<WallSpec>,
    glass: Vec<WallSpec>,
    furniture: Vec<FurnitureSpec>,
    small_objects: Vec<SmallObjectSpec>,
    floors: Vec<FloorSpec>,
    markers: Vec<MarkerSpec>,
    pedestrians: Vec<PedestrianSpec>,
}

impl<'a> Builder<'a> {
    fn new(
        cfg: &'a ProceduralConfig,
        layout: Layout,
        ring: Vec<Cell>,
        passages: Vec<Passage>,
        route: Vec<Xy>,
    ) -> Self {
        let mut arc = vec![0.0];
        for w in route.windows(2) {
            let last = *arc.last().expect("starts with 0");
            arc.push(last + dist(w[0], w[1]));
        }
        Self {
            cfg,
            layout,
            ring,
            passages,
            route,
            arc,
            solids: Vec::new(),
            opaque: Vec::new(),
            walls: Vec::new(),
            glass: Vec::new(),
            furniture: Vec::new(),
            small_objects: Vec::new(),
            floors: Vec::new(),
            markers: Vec::new(),
            pedestrians: Vec::new(),
        }
    }

    fn lap(&self) -> f32 {
        *self.arc.last().expect("non-empty route")
    }

    /// Point and unit direction of the route at arc length `s` (wraps around).
    fn route_at(&self, s: f32) -> (Point2<f32>, Vector2<f32>) {
        let s = s.rem_euclid(self.lap());
        let k = self
            .arc
            .partition_point(|&a| a <= s)
            .clamp(1, self.route.len() - 1);
        let (a, b) = (Point2::from(self.route[k - 1]), Point2::from(self.route[k]));
        let len = (b - a).norm();
        let t = ((s - self.arc[k - 1]) / len).clamp(0.0, 1.0);
        (a + (b - a) * t, (b - a) / len)
    }

    fn door_centers(&self) -> Vec<Xy> {
        self.passages
            .iter()
            .filter_map(Passage::door_center)
            .collect()
    }

    fn clearance(&self, p: Point2<f32>, kinds: &[SolidKind]) -> f32 {
        self.solids
            .iter()
            .filter(|s| kinds.contains(&s.kind))
            .map(|s| s.collider.distance(&p))
            .fold(f32::INFINITY, f32::min)
    }

    fn clear_of_solids(&self, c: &Collider, kinds: &[SolidKind], gap: f32) -> bool {
        self.solids
            .iter()
            .filter(|s| kinds.contains(&s.kind))
            .all(|s| collider_distance(c, &s.collider) >= gap)
    }

    fn clear_of_pedestrians(&self, c: &Collider, gap: f32) -> bool {
        self.pedestrians
            .iter()
            .all(|p| polyline_distance(c, &p.route) >= gap)
    }

    fn clear_of_doors(&self, c: &Collider, gap: f32) -> bool {
        self.door_centers()
            .iter()
            .all(|d| c.distance(&Point2::from(*d)) >= gap)
    }

    fn push_wall(&mut self, a: Xy, b: Xy, glass: bool) {
        if dist(a, b) < 1e-2 {
            return;
        }
        let t = if glass { 0.05 } else { self.layout.t };
        let (iso, cub) = segment_cuboid(a, b, t);
        let spec = WallSpec {
            points: vec![a, b],
            closed: false,
            thickness: (!glass).then_some(t),
            height: None,
            appearance: None,
        };
        if glass {
            self.glass.push(spec);
        } else {
            self.walls.push(spec);
            self.opaque.push((a, b, t));
        }
        self.solids.push(Solid {
            kind: if glass {
                SolidKind::Glass
            } else {
                SolidKind::Wall
            },
            collider: Collider::Cuboid(iso, cub),
        });
    }

    /// One wall piece per cell side: outer walls, doorways with their jambs,
    /// open corridor boundaries, and glass or opaque walls elsewhere.
    fn build_walls(&mut self, rng: &mut ChaCha8Rng) {
        let (c, r) = (self.layout.cols(), self.layout.rows());
        let p_glass = f64::from(self.cfg.glass_wall_probability);
        // Vertical boundaries x = xs[i] between cells (i-1, j) and (i, j).
        let mut pieces: Vec<(Xy, Xy, Option<Cell>, Option<Cell>)> = Vec::new();
        for i in 0..=c {
            for j in 0..r {
                let x = self.layout.xs[i];
                let a = (i > 0).then(|| Cell { i: i - 1, j });
                let b = (i < c).then_some(Cell { i, j });
                pieces.push(([x, self.layout.ys[j]], [x, self.layout.ys[j + 1]], a, b));
            }
        }
        for j in 0..=r {
            for i in 0..c {
                let y = self.layout.ys[j];
                let a = (j > 0).then(|| Cell { i, j: j - 1 });
                let b = (j < r).then_some(Cell { i, j });
                pieces.push(([self.layout.xs[i], y], [self.layout.xs[i + 1], y], a, b));
            }
        }
        for (a, b, ca, cb) in pieces {
            match (ca, cb) {
                (Some(ca), Some(cb)) => {
                    let passage = self.passages.iter().find(|p| p.joins(ca, cb)).cloned();
                    match passage {
                        Some(p) => {
                            if let Some(w) = p.door {
                                let (lo, hi) =
                                    (p.point(p.at - 0.5 * w, 0.0), p.point(p.at + 0.5 * w, 0.0));
                                // Wall ends ordered along the boundary.
                                let (first, second) = if dist(a, lo) < dist(a, hi) {
                                    (lo, hi)
                                } else {
                                    (hi, lo)
                                };
                                self.push_wall(a, first, false);
                                self.push_wall(second, b, false);
                            }
                        }
                        None => {
                            let seen = self.layout.on_ring(ca) || self.layout.on_ring(cb);
                            let glass = seen && rng.random_bool(p_glass);
                            self.push_wall(a, b, glass);
                        }
                    }
                }
                _ => {
                    let glass = rng.random_bool(0.5 * p_glass);
                    self.push_wall(a, b, glass);
                }
            }
        }
    }

    /// Pedestrians walking along stretches of the route, across rooms on the
    /// loop, and around the whole loop.
    fn place_pedestrians(&mut self, rng: &mut ChaCha8Rng) {
        let total = rng.random_range(self.cfg.pedestrians.min..=self.cfg.pedestrians.max);
        // Rooms the route goes straight through, with the axis it travels along.
        let n = self.ring.len();
        let crossing_cells: Vec<(Cell, usize)> = (0..n)
            .filter_map(|k| {
                let (pin, pout) = (&self.passages[(k + n - 1) % n], &self.passages[k]);
                let free = self.layout.free(self.ring[k]);
                let travel = if pout.side.is_vertical() { 0 } else { 1 };
                (pin.side == pout.side && free.size(0) >= 3.0 && free.size(1) >= 3.0)
                    .then_some((self.ring[k], travel))
            })
            .collect();
        let lap = self.lap();
        let mut left = total;
        while left > 0 {
            let count = if left >= 2 && rng.random_bool(0.35) {
                rng.random_range(2..=left.min(4))
            } else {
                1
            };
            let kind = rng.random_range(0..10u32);
            let (route, mode) = if (6..=8).contains(&kind) && !crossing_cells.is_empty() {
                let (cell, travel) = crossing_cells[rng.random_range(0..crossing_cells.len())];
                let safe = self.layout.safe(cell);
                let at = rng.random_range(safe.min[travel]..=safe.max[travel]);
                let mut a = [0.0; 2];
                let mut b = [0.0; 2];
                a[travel] = at;
                b[travel] = at;
                a[1 - travel] = safe.min[1 - travel];
                b[1 - travel] = safe.max[1 - travel];
                if rng.random_bool(0.5) {
                    std::mem::swap(&mut a, &mut b);
                }
                (vec![a, b], PedestrianMode::PingPong)
            } else if kind == 9 {
                let mut r: Vec<Xy> = self.route[..self.route.len() - 1].to_vec();
                if rng.random_bool(0.7) {
                    r.reverse();
                }
                (r, PedestrianMode::Loop)
            } else {
                let s0 = rng.random_range(0.0..lap);
                let longest = (0.6 * lap).clamp(1.0, 30.0);
                let len = rng.random_range(longest.min(6.0)..=longest);
                let mut r = self.sub_route(s0, s0 + len);
                if rng.random_bool(0.5) {
                    r.reverse();
                }
                (r, PedestrianMode::PingPong)
            };
            let spawn_time = rng.random_range(0.0..20.0);
            let speed = rng.random_bool(0.5).then(|| rng.random_range(0.8..=1.4));
            let dwell = if rng.random_bool(0.3) {
                rng.random_range(1.0..6.0)
            } else {
                0.0
            };
            let repeat = (count > 1).then(|| RepeatSpec {
                count,
                interval: rng.random_range(3.0..10.0),
            });
            self.pedestrians.push(PedestrianSpec {
                route,
                spawn_time,
                speed,
                mode,
                dwell,
                repeat,
            });
            left -= count;
        }
    }

    /// The route between arc lengths `s0 < s1` (wrapping around the lap).
    fn sub_route(&self, s0: f32, s1: f32) -> Vec<Xy> {
        let lap = self.lap();
        let n = self.route.len() - 1;
        let (p0, _) = self.route_at(s0);
        let mut out = vec![[p0.x, p0.y]];
        for k in 0..2 * n {
            let s = self.arc[k % n] + (k / n) as f32 * lap;
            if s > s0 && s < s1 {
                out.push(self.route[k % n]);
            }
        }
        let (p1, _) = self.route_at(s1);
        out.push([p1.x, p1.y]);
        out.dedup_by(|b, a| dist(*a, *b) < 1e-2);
        out
    }

    /// Rooms on the loop that can hold a free-standing glass partition.
    fn place_glass_partitions(&mut self, rng: &mut ChaCha8Rng) {
        let count = rng.random_range(self.cfg.glass_partitions.min..=self.cfg.glass_partitions.max);
        let rooms: Vec<Cell> = self
            .ring
            .iter()
            .copied()
            .filter(|c| {
                let f = self.layout.free(*c);
                self.layout.is_room(*c) && f.size(0) >= 3.5 && f.size(1) >= 3.5
            })
            .collect();
        if rooms.is_empty() {
            return;
        }
        let gap = self.cfg.furniture_clearance.max(1.0);
        for _ in 0..count {
            for _attempt in 0..30 {
                let cell = rooms[rng.random_range(0..rooms.len())];
                let area = self.layout.free(cell).shrink(0.5);
                let axis = rng.random_range(0..2usize);
                let max_len = (area.size(axis) - 0.2).min(3.0);
                if max_len < 1.5 {
                    continue;
                }
                let len = rng.random_range(1.5..=max_len);
                let mut a = [0.0; 2];
                a[axis] = rng.random_range(area.min[axis]..=area.max[axis] - len);
                a[1 - axis] = rng.random_range(area.min[1 - axis]..=area.max[1 - axis]);
                let mut b = a;
                b[axis] += len;
                let (iso, cub) = segment_cuboid(a, b, 0.05);
                let collider = Collider::Cuboid(iso, cub);
                if polyline_distance(&collider, &self.route) >= gap
                    && self.clear_of_pedestrians(&collider, 0.6)
                    && self.clear_of_doors(&collider, 1.2)
                    && self.clear_of_solids(&collider, &[SolidKind::Glass], 0.6)
                {
                    self.glass.push(WallSpec {
                        points: vec![a, b],
                        closed: false,
                        thickness: None,
                        height: None,
                        appearance: None,
                    });
                    self.solids.push(Solid {
                        kind: SolidKind::Glass,
                        collider,
                    });
                    break;
                }
            }
        }
    }

    /// Furniture in every cell, tables with thin-legged chairs around them.
    fn place_furniture(&mut self, rng: &mut ChaCha8Rng) {
        let cells: Vec<Cell> = (0..self.layout.rows())
            .flat_map(|j| (0..self.layout.cols()).map(move |i| Cell { i, j }))
            .collect();
        for cell in cells {
            let free = self.layout.free(cell);
            if free.size(0) < 2.4 || free.size(1) < 2.4 {
                continue;
            }
            let count =
                rng.random_range(self.cfg.furniture_per_cell.min..=self.cfg.furniture_per_cell.max);
            for _ in 0..count {
                for _attempt in 0..30 {
                    let Some((piece, table)) = draw_furniture(rng, free) else {
                        continue;
                    };
                    let collider = collider_of(&piece.shape);
                    if polyline_distance(&collider, &self.route) >= self.cfg.furniture_clearance
                        && self.clear_of_pedestrians(&collider, 0.55)
                        && self.clear_of_doors(&collider, 1.0)
                        && self.clear_of_solids(
                            &collider,
                            &[SolidKind::Furniture, SolidKind::Glass, SolidKind::Chair],
                            0.6,
                        )
                    {
                        self.furniture.push(piece.clone());
                        self.solids.push(Solid {
                            kind: SolidKind::Furniture,
                            collider,
                        });
                        if table {
                            self.place_chairs(rng, &piece.shape, free);
                        }
                        break;
                    }
                }
            }
        }
    }

    fn place_chairs(&mut self, rng: &mut ChaCha8Rng, table: &ShapeSpec, free: Rect) {
        let count = rng.random_range(self.cfg.chairs_per_table.min..=self.cfg.chairs_per_table.max);
        let mut slots: Vec<(Xy, f32)> = match *table {
            ShapeSpec::Box {
                center,
                size,
                angle,
            } => {
                let (hx, hy) = (0.5 * size[0] + 0.3, 0.5 * size[1] + 0.3);
                let mut local = vec![(hx, 0.0), (-hx, 0.0), (0.0, hy), (0.0, -hy)];
                if size[0] > 1.3 {
                    let q = 0.25 * size[0];
                    local = vec![
                        (hx, 0.0),
                        (-hx, 0.0),
                        (q, hy),
                        (-q, hy),
                        (q, -hy),
                        (-q, -hy),
                    ];
                }
                let (c, s) = (angle.cos(), angle.sin());
                local
                    .into_iter()
                    .map(|(x, y)| {
                        let p = [center[0] + c * x - s * y, center[1] + s * x + c * y];
                        (p, (center[1] - p[1]).atan2(center[0] - p[0]))
                    })
                    .collect()
            }
            ShapeSpec::Circle { center, radius } => {
                let offset: f32 = rng.random_range(0.0..std::f32::consts::TAU);
                (0..4)
                    .map(|k| {
                        let a = offset + k as f32 * std::f32::consts::FRAC_PI_2;
                        let d = radius + 0.3;
                        (
                            [center[0] + d * a.cos(), center[1] + d * a.sin()],
                            a + std::f32::consts::PI,
                        )
                    })
                    .collect()
            }
        };
        slots.shuffle(rng);
        for (p, facing) in slots.into_iter().take(count as usize) {
            let side = rng.random_range(0.42..=0.48);
            let shape = ShapeSpec::Box {
                center: p,
                size: [side, side],
                angle: facing + rng.random_range(-0.3..=0.3),
            };
            let collider = collider_of(&shape);
            let inside = (0..2).all(|k| p[k] - 0.4 >= free.min[k] && p[k] + 0.4 <= free.max[k]);
            if inside
                && polyline_distance(&collider, &self.route) >= self.cfg.chair_clearance
                && self.clear_of_pedestrians(&collider, 0.5)
                && self.clear_of_doors(&collider, 0.9)
                && self.clear_of_solids(
                    &collider,
                    &[
                        SolidKind::Furniture,
                        SolidKind::Chair,
                        SolidKind::Wall,
                        SolidKind::Glass,
                    ],
                    0.03,
                )
            {
                self.small_objects.push(SmallObjectSpec {
                    shape,
                    set: SmallObjectSet::Always,
                    height: Some(rng.random_range(0.75..=0.95)),
                    thin_legged: true,
                    color: None,
                    jitter: 0.0,
                });
                self.solids.push(Solid {
                    kind: SolidKind::Chair,
                    collider,
                });
            }
        }
    }

    /// Train-set small objects on the route, each with a way around it.
    fn place_small_objects(&mut self, rng: &mut ChaCha8Rng) {
        let count = rng.random_range(self.cfg.small_objects.min..=self.cfg.small_objects.max);
        let lap = self.lap();
        let spacing = (lap / (count as f32 + 1.0)).min(4.0);
        let jitter = self.cfg.small_object_jitter;
        let doors = self.door_centers();
        let all = [
            SolidKind::Wall,
            SolidKind::Glass,
            SolidKind::Furniture,
            SolidKind::Chair,
        ];
        let mut placed: Vec<f32> = Vec::new();
        for _attempt in 0..count * 12 {
            if placed.len() == count as usize {
                break;
            }
            let s = rng.random_range(0.0..lap);
            let (q, dir) = self.route_at(s);
            let normal = Vector2::new(-dir.y, dir.x);
            let c = q + normal * rng.random_range(-0.25..=0.25);
            let shape = if rng.random_bool(0.6) {
                ShapeSpec::Box {
                    center: [c.x, c.y],
                    size: [rng.random_range(0.25..=0.5), rng.random_range(0.2..=0.45)],
                    angle: rng.random_range(0.0..std::f32::consts::PI),
                }
            } else {
                ShapeSpec::Circle {
                    center: [c.x, c.y],
                    radius: rng.random_range(0.1..=0.25),
                }
            };
            let height = rng.random_range(0.1..=0.35);
            let color =
                TRAIN_SMALL_OBJECT_COLORS[rng.random_range(0..TRAIN_SMALL_OBJECT_COLORS.len())];
            let e = extent(&shape);
            let spaced = placed.iter().all(|&o| {
                let d = (o - s).abs();
                d.min(lap - d) >= spacing
            });
            let off_doors = doors
                .iter()
                .all(|d| (Point2::from(*d) - c).norm() >= 1.2 + e);
            let clear = self.clearance(c, &all) >= e + jitter + 0.05;
            let passable = [1.0f32, -1.0]
                .iter()
                .any(|side| self.clearance(c + normal * (side * (e + 0.35)), &all) >= 0.4);
            if spaced && off_doors && clear && passable {
                placed.push(s);
                self.small_objects.push(SmallObjectSpec {
                    shape,
                    set: SmallObjectSet::Train,
                    height: Some(height),
                    thin_legged: false,
                    color: Some(color),
                    jitter,
                });
            }
        }
    }

    /// Uneven rubber mats across straight stretches of the route.
    fn place_mats(&mut self, rng: &mut ChaCha8Rng) {
        let count = rng.random_range(self.cfg.mats.min..=self.cfg.mats.max);
        let lap = self.lap();
        // Stretches at least 0.6 m from a turn: `(start arc, length)`.
        let stretches: Vec<(f32, f32)> = self
            .arc
            .windows(2)
            .filter(|w| w[1] - w[0] >= 1.2)
            .map(|w| (w[0] + 0.6, w[1] - w[0] - 1.2))
            .collect();
        if stretches.is_empty() {
            return;
        }
        let total: f32 = stretches.iter().map(|s| s.1).sum();
        let mut placed: Vec<f32> = Vec::new();
        for _attempt in 0..count * 20 {
            if placed.len() == count as usize {
                break;
            }
            let mut u = rng.random_range(0.0..=total);
            let mut s = stretches[0].0;
            for &(start, len) in &stretches {
                s = start + u.min(len);
                if u <= len {
                    break;
                }
                u -= len;
            }
            let spaced = placed.iter().all(|&o| {
                let d = (o - s).abs();
                d.min(lap - d) >= 4.0
            });
            if !spaced {
                continue;
            }
            let k = self
                .arc
                .partition_point(|&a| a <= s)
                .clamp(1, self.route.len() - 1);
            let to_ends = (s - self.arc[k - 1]).min(self.arc[k] - s);
            let (q, dir) = self.route_at(s);
            let normal = Vector2::new(-dir.y, dir.x);
            let half_len = rng.random_range(0.4..=1.0f32).min(to_ends - 0.1);
            let half_width = rng
                .random_range(0.6..=1.3f32)
                .min(self.clearance(q, &[SolidKind::Wall, SolidKind::Glass]));
            let corner = |a: f32, b: f32| {
                let p = q + dir * a + normal * b;
                [p.x, p.y]
            };
            let mut color = [0u8; 3];
            while color == [0, 0, 0] || self.floors.iter().any(|f| f.color == color) {
                let grey = rng.random_range(36..=62u8);
                color = [grey, grey, grey.saturating_add(rng.random_range(0..=8))];
            }
            placed.push(s);
            self.floors.push(FloorSpec {
                polygon: vec![
                    corner(-half_len, -half_width),
                    corner(half_len, -half_width),
                    corner(half_len, half_width),
                    corner(-half_len, half_width),
                ],
                color,
                tile: Some(0.0),
                uneven: true,
            });
        }
    }

    /// A floor region per room and one per corridor band, in distinct colours;
    /// mats (already placed) stay on top.
    fn paint_floors(&mut self, rng: &mut ChaCha8Rng) {
        const PALETTE: [[u8; 3]; 12] = [
            [198, 188, 168],
            [150, 150, 156],
            [150, 105, 65],
            [100, 115, 150],
            [95, 125, 100],
            [185, 130, 100],
            [90, 90, 102],
            [225, 225, 218],
            [150, 70, 65],
            [90, 140, 140],
            [210, 190, 140],
            [110, 120, 132],
        ];
        const TILES: [f32; 9] = [0.0, 0.25, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2];
        let mut regions: Vec<Rect> = Vec::new();
        for j in 0..self.layout.rows() {
            for i in 0..self.layout.cols() {
                let cell = Cell { i, j };
                if self.layout.is_room(cell) {
                    regions.push(self.layout.rect(cell));
                }
            }
        }
        let (w, h) = (
            *self.layout.xs.last().expect("grid"),
            *self.layout.ys.last().expect("grid"),
        );
        for (j, &corridor) in self.layout.row_corridor.iter().enumerate() {
            if corridor {
                regions.push(Rect {
                    min: [0.0, self.layout.ys[j]],
                    max: [w, self.layout.ys[j + 1]],
                });
            }
        }
        for (i, &corridor) in self.layout.col_corridor.iter().enumerate() {
            if corridor {
                regions.push(Rect {
                    min: [self.layout.xs[i], 0.0],
                    max: [self.layout.xs[i + 1], h],
                });
            }
        }
        let mut floors = Vec::with_capacity(regions.len() + self.floors.len());
        let mut used: Vec<[u8; 3]> = self.floors.iter().map(|f| f.color).collect();
        for region in regions {
            let base = PALETTE[rng.random_range(0..PALETTE.len())];
            let mut color = base;
            while used.contains(&color) {
                color = base.map(|c| c.saturating_add_signed(rng.random_range(-14..=14)));
            }
            used.push(color);
            floors.push(FloorSpec {
                polygon: region.polygon(),
                color,
                tile: Some(TILES[rng.random_range(0..TILES.len())]),
                uneven: false,
            });
        }
        floors.append(&mut self.floors);
        self.floors = floors;
    }

    /// AR markers on opaque walls facing the route, about every
    /// `marker_spacing` metres; gaps over 1.25 spacings are filled where a
    /// wall allows it.
    fn place_markers(&mut self) {
        let lap = self.lap();
        let n = (lap / self.cfg.marker_spacing).ceil().max(1.0) as usize;
        let step = lap / n as f32;
        let reach = (0.5 * step - 0.5).max(0.0);
        let mut found: Vec<(f32, Xy, f32)> = Vec::new();
        for k in 0..n {
            if let Some(m) = self.marker_near(k as f32 * step, reach, &found) {
                found.push(m);
            }
        }
        let max_gap = 1.25 * self.cfg.marker_spacing;
        'fill: for _ in 0..4 * n {
            found.sort_by(|a, b| a.0.total_cmp(&b.0));
            let gaps: Vec<(f32, f32)> = if found.is_empty() {
                vec![(lap, 0.0)]
            } else {
                (0..found.len())
                    .map(|i| {
                        let next = found.get(i + 1).map_or(found[0].0 + lap, |m| m.0);
                        (next - found[i].0, found[i].0)
                    })
                    .filter(|(g, _)| *g > max_gap)
                    .collect()
            };
            for (g, from) in gaps {
                if let Some(m) = self.marker_near(from + 0.5 * g, 0.5 * g - 0.5, &found) {
                    found.push(m);
                    continue 'fill;
                }
            }
            break;
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        self.markers = found
            .into_iter()
            .enumerate()
            .map(|(id, (_, position, heading))| MarkerSpec {
                id: id as u32,
                position,
                heading,
            })
            .collect();
    }

    /// A marker seen from the route near arc length `target`, searching up to
    /// `reach` either way: `(arc length of its nearest route point, position,
    /// heading)`.
    fn marker_near(
        &self,
        target: f32,
        reach: f32,
        found: &[(f32, Xy, f32)],
    ) -> Option<(f32, Xy, f32)> {
        let mut offsets = vec![0.0f32];
        let mut d = 0.5;
        while d <= reach {
            offsets.push(d);
            offsets.push(-d);
            d += 0.5;
        }
        let lap = self.lap();
        offsets.into_iter().find_map(|o| {
            let s = (target + o).rem_euclid(lap);
            self.marker_seen_from(s, found)
        })
    }

    /// The best spot on an opaque wall face within [`MARKER_RANGE`] of the
    /// route point at arc length `s`, facing it within 60°, in sight of it,
    /// whose nearest route point is near `s`, and away from `found` markers.
    fn marker_seen_from(&self, s: f32, found: &[(f32, Xy, f32)]) -> Option<(f32, Xy, f32)> {
        let lap = self.lap();
        let (q, _) = self.route_at(s);
        let blockers: Vec<&Collider> = self
            .solids
            .iter()
            .filter(|s| matches!(s.kind, SolidKind::Wall | SolidKind::Furniture))
            .map(|s| &s.collider)
            .collect();
        let mut best: Option<(f32, f32, Xy, f32)> = None;
        for &(a, b, t) in &self.opaque {
            let (a, b) = (Point2::from(a), Point2::from(b));
            let len = (b - a).norm();
            if len < 0.7 {
                continue;
            }
            let u = (b - a) / len;
            let mut nrm = Vector2::new(-u.y, u.x);
            let side = nrm.dot(&(q - a));
            if side.abs() < 0.5 * t + 0.1 {
                continue;
            }
            if side < 0.0 {
                nrm = -nrm;
            }
            let foot = (q - a).dot(&u).clamp(0.3, len - 0.3);
            let f = a + u * foot + nrm * (0.5 * t + 0.02);
            let to_q = q - f;
            let d = to_q.norm();
            let facing = nrm.dot(&to_q) / d;
            if !(0.3..=MARKER_RANGE).contains(&d) || facing < 0.5 {
                continue;
            }
            let position = [f.x, f.y];
            if found.iter().any(|m| dist(m.1, position) < 2.0) {
                continue;
            }
            let arc = project_on_path(&self.route, position).rem_euclid(lap);
            let off = (arc - s).abs();
            if off.min(lap - off) > MARKER_RANGE {
                continue;
            }
            let sight = Segment::new(q, f);
            if blockers
                .iter()
                .any(|c| segment_collider_distance(&sight, c) < 1e-3)
            {
                continue;
            }
            let score = d / facing;
            if best.is_none_or(|(b, ..)| score < b) {
                best = Some((score, arc, position, nrm.y.atan2(nrm.x)));
            }
        }
        best.map(|(_, arc, p, h)| (arc, p, h))
    }

    fn finish(self, seed: u64, appearance_seed: u64) -> Scenario {
        let people: u32 = self
            .pedestrians
            .iter()
            .map(|p| p.repeat.map_or(1, |r| r.count))
            .sum();
        let corridors = self.layout.col_corridor.iter().filter(|c| **c).count()
            + self.layout.row_corridor.iter().filter(|c| **c).count();
        Scenario {
            name: format!("procedural-{seed}"),
            description: format!(
                "Procedural building (seed {seed}): {} x {} cells, {} on the loop, {corridors} corridor band(s), lap {:.1} m, {people} pedestrian(s).",
                self.layout.cols(),
                self.layout.rows(),
                self.ring.len(),
                self.lap()
            ),
            appearance_seed,
            walls: self.walls,
            glass: self.glass,
            furniture: self.furniture,
            small_objects: self.small_objects,
            floors: self.floors,
            markers: self.markers,
            route: RouteSpec {
                waypoints: self.route,
            },
            pedestrians: self.pedestrians,
        }
    }
}

/// A furniture piece for a cell with free rectangle `free`, and whether it is
/// a table (gets chairs). `None` when it does not fit.
fn draw_furniture(rng: &mut ChaCha8Rng, free: Rect) -> Option<(FurnitureSpec, bool)> {
    let kind = rng.random_range(0..6u32);
    // (length, depth, height, against a wall, table)
    let (len, depth, height, against_wall, table) = match kind {
        0 => (
            rng.random_range(1.2..=1.8),
            rng.random_range(0.7..=0.9),
            0.74,
            false,
            true,
        ),
        1 => {
            let r: f32 = rng.random_range(0.35..=0.5);
            (2.0 * r, 2.0 * r, 0.74, false, true)
        }
        2 => (
            rng.random_range(0.8..=2.0),
            rng.random_range(0.35..=0.5),
            rng.random_range(0.9..=1.0),
            true,
            false,
        ),
        3 => (
            rng.random_range(1.2..=2.2),
            rng.random_range(0.45..=0.8),
            rng.random_range(0.42..=0.5),
            rng.random_bool(0.5),
            false,
        ),
        4 => (
            rng.random_range(1.5..=3.0),
            0.6,
            rng.random_range(0.9..=1.0),
            true,
            false,
        ),
        _ => {
            let r: f32 = rng.random_range(0.25..=0.5);
            (2.0 * r, 2.0 * r, rng.random_range(0.6..=0.9), false, false)
        }
    };
    let round = kind == 1 || kind == 5;
    let shape = if against_wall {
        let side = rng.random_range(0..4u32);
        let along_x = side < 2;
        let (axis, other) = if along_x { (0, 1) } else { (1, 0) };
        if free.size(axis) < len + 0.2 {
            return None;
        }
        let mut c = [0.0; 2];
        c[axis] =
            rng.random_range(free.min[axis] + 0.5 * len + 0.1..=free.max[axis] - 0.5 * len - 0.1);
        c[other] = if side % 2 == 0 {
            free.min[other] + 0.5 * depth + 0.03
        } else {
            free.max[other] - 0.5 * depth - 0.03
        };
        ShapeSpec::Box {
            center: c,
            size: [len, depth],
            angle: if along_x {
                0.0
            } else {
                std::f32::consts::FRAC_PI_2
            },
        }
    } else {
        let half = 0.5 * len.hypot(depth) + 0.1;
        if free.size(0) < 2.0 * half || free.size(1) < 2.0 * half {
            return None;
        }
        let c = [
            rng.random_range(free.min[0] + half..=free.max[0] - half),
            rng.random_range(free.min[1] + half..=free.max[1] - half),
        ];
        if round {
            ShapeSpec::Circle {
                center: c,
                radius: 0.5 * len,
            }
        } else {
            let angle = if rng.random_bool(0.7) {
                if rng.random_bool(0.5) {
                    0.0
                } else {
                    std::f32::consts::FRAC_PI_2
                }
            } else {
                rng.random_range(0.0..std::f32::consts::PI)
            };
            ShapeSpec::Box {
                center: c,
                size: [len, depth],
                angle,
            }
        }
    };
    Some((
        FurnitureSpec {
            shape,
            height: Some(height),
            appearance: None,
        },
        table,
    ))
}

// ---------------------------------------------------------- geometry ----

fn dist(a: Xy, b: Xy) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn path_length(path: &[Xy]) -> f32 {
    path.windows(2).map(|w| dist(w[0], w[1])).sum()
}

/// Arc length of the point of `path` closest to `q`.
fn project_on_path(path: &[Xy], q: Xy) -> f32 {
    let q = Point2::from(q);
    let mut best = (f32::INFINITY, 0.0);
    let mut s0 = 0.0;
    for w in path.windows(2) {
        let (a, b) = (Point2::from(w[0]), Point2::from(w[1]));
        let ab = b - a;
        let len = ab.norm();
        let t = ((q - a).dot(&ab) / (len * len)).clamp(0.0, 1.0);
        let d = (q - (a + ab * t)).norm();
        if d < best.0 {
            best = (d, s0 + t * len);
        }
        s0 += len;
    }
    best.1
}

/// Radius of a disc around the centre that contains the footprint (m).
fn extent(shape: &ShapeSpec) -> f32 {
    match *shape {
        ShapeSpec::Circle { radius, .. } => radius,
        ShapeSpec::Box { size, .. } => 0.5 * size[0].hypot(size[1]),
    }
}

fn collider_of(shape: &ShapeSpec) -> Collider {
    match *shape {
        ShapeSpec::Box {
            center,
            size,
            angle,
        } => Collider::Cuboid(
            Isometry::new(Vector2::new(center[0], center[1]), angle),
            Cuboid::new(Vector2::new(0.5 * size[0], 0.5 * size[1])),
        ),
        ShapeSpec::Circle { center, radius } => Collider::Ball(
            Isometry::translation(center[0], center[1]),
            Ball::new(radius),
        ),
    }
}

fn parts(c: &Collider) -> (&Isometry<f32>, &dyn Shape) {
    match c {
        Collider::Cuboid(iso, s) => (iso, s),
        Collider::Ball(iso, s) => (iso, s),
    }
}

fn collider_distance(a: &Collider, b: &Collider) -> f32 {
    let (ia, sa) = parts(a);
    let (ib, sb) = parts(b);
    query::distance(ia, sa, ib, sb).unwrap_or(f32::INFINITY)
}

fn segment_collider_distance(seg: &Segment, c: &Collider) -> f32 {
    let (iso, shape) = parts(c);
    query::distance(&Isometry::identity(), seg, iso, shape).unwrap_or(f32::INFINITY)
}

/// Distance from a collider to a polyline (m).
fn polyline_distance(c: &Collider, path: &[Xy]) -> f32 {
    path.windows(2)
        .map(|w| {
            segment_collider_distance(&Segment::new(Point2::from(w[0]), Point2::from(w[1])), c)
        })
        .fold(f32::INFINITY, f32::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_visits_every_border_cell_once_counter_clockwise() {
        let cfg = ProceduralConfig::default();
        let family = LayoutFamily {
            col_corridor: vec![false; 4],
            row_corridor: vec![false; 3],
            col_u: vec![1.0; 4],
            row_u: vec![1.0; 3],
        };
        let layout = family.at(&cfg, 0.0);
        let ring = layout.ring();
        assert_eq!(ring.len(), 10);
        assert_eq!(ring[0], Cell { i: 0, j: 0 });
        assert_eq!(ring[3], Cell { i: 3, j: 0 });
        assert_eq!(ring[5], Cell { i: 3, j: 2 });
        assert_eq!(ring[9], Cell { i: 0, j: 1 });
        for w in ring.windows(2) {
            assert_eq!(w[0].i.abs_diff(w[1].i) + w[0].j.abs_diff(w[1].j), 1);
        }
    }

    #[test]
    fn straight_lap_of_a_square_ring_of_rooms() {
        let cfg = ProceduralConfig::default();
        let family = LayoutFamily {
            col_corridor: vec![false; 3],
            row_corridor: vec![false; 3],
            col_u: vec![1.0; 3],
            row_u: vec![1.0; 3],
        };
        // 3 x 3 rooms of 4.15 m bands: the centre lines form a square of side
        // 8.3 m, cut at its four corners by chamfers of 1 m legs.
        let layout = family.at(&cfg, 0.0);
        let side = 2.0 * (4.0 + cfg.wall_thickness);
        let expected = 4.0 * side - 4.0 * (2.0 - std::f32::consts::SQRT_2);
        approx::assert_relative_eq!(straight_lap_length(&cfg, &layout), expected, epsilon = 1e-3);
    }

    #[test]
    fn solve_hits_the_target_lap() {
        let cfg = ProceduralConfig::default();
        let family = LayoutFamily {
            col_corridor: vec![true, false, false, true],
            row_corridor: vec![false, false, true],
            col_u: vec![0.3, 0.9, 0.5, 1.0],
            row_u: vec![0.7, 0.2, 0.6],
        };
        let (lo, hi) = family.length_range(&cfg);
        assert!(
            30.0 < lo && lo < 40.0 && 60.0 < hi && hi < 70.0,
            "{lo}..{hi}"
        );
        for target in [lo + 0.5, 50.0, hi - 0.5] {
            let lap = straight_lap_length(&cfg, &family.solve(&cfg, target));
            approx::assert_relative_eq!(lap, target, epsilon = 0.05);
        }
    }
}
