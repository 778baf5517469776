//! The scenario schema: plain data, deserialised with unknown fields refused.
//!
//! Coordinates are metres in the building frame (`x` east, `y` north),
//! angles radians, heights metres, colours sRGB bytes.

use serde::{Deserialize, Serialize};

/// A 2D point `[x, y]` in metres.
pub type Xy = [f32; 2];

/// A whole building: static geometry, floor, markers, the robot's route and
/// the pedestrians. Each list holds at most
/// [`MAX_LIST_ENTRIES`](crate::scenario::MAX_LIST_ENTRIES) entries and each
/// polyline at most [`MAX_POINTS`](crate::scenario::MAX_POINTS) points
/// (`10_000`), checked by [`Scenario::validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (e.g. `env1`).
    pub name: String,
    /// Free text describing the building.
    #[serde(default)]
    pub description: String,
    /// Seed for procedural appearance (wall colours, patterns) (default: `0`).
    #[serde(default)]
    pub appearance_seed: u64,
    /// Opaque walls.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Glass walls: collide, nearly invisible, missing from depth estimates.
    #[serde(default)]
    pub glass: Vec<WallSpec>,
    /// Furniture (tables, counters, shelves): 0.4–1.0 m high, seen by depth.
    #[serde(default)]
    pub furniture: Vec<FurnitureSpec>,
    /// Thin-legged chairs and small objects, in sets (always / train / unseen).
    #[serde(default)]
    pub small_objects: Vec<SmallObjectSpec>,
    /// Floor regions (tiling, colour) and uneven mats.
    #[serde(default)]
    pub floors: Vec<FloorSpec>,
    /// AR markers for localization (about one every 15 m along the route).
    #[serde(default)]
    pub markers: Vec<MarkerSpec>,
    /// The robot's closed-loop route.
    pub route: RouteSpec,
    /// Pedestrians with scripted routes.
    #[serde(default)]
    pub pedestrians: Vec<PedestrianSpec>,
}

/// A polyline of wall (or glass) segments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Polyline vertices, at least 2.
    pub points: Vec<Xy>,
    /// Also join the last vertex back to the first (default: `false`).
    #[serde(default)]
    pub closed: bool,
    /// Wall thickness (default: `0.15` m; glass `0.05` m).
    #[serde(default)]
    pub thickness: Option<f32>,
    /// Wall height (default: `2.5` m).
    #[serde(default)]
    pub height: Option<f32>,
    /// Surface appearance; seeded from `appearance_seed` when absent.
    #[serde(default)]
    pub appearance: Option<Appearance>,
}

/// A geometric footprint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "snake_case")]
pub enum ShapeSpec {
    /// An oriented box.
    Box {
        /// Centre (m).
        center: Xy,
        /// Full extents `[length along heading, width]` (m).
        size: Xy,
        /// Orientation (rad, default `0`).
        #[serde(default)]
        angle: f32,
    },
    /// A disc.
    Circle {
        /// Centre (m).
        center: Xy,
        /// Radius (m).
        radius: f32,
    },
}

impl ShapeSpec {
    /// Centre of the footprint.
    pub fn center(&self) -> Xy {
        match self {
            ShapeSpec::Box { center, .. } | ShapeSpec::Circle { center, .. } => *center,
        }
    }
}

/// A piece of furniture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FurnitureSpec {
    /// Footprint.
    pub shape: ShapeSpec,
    /// Height (m), 0.4–1.0 (default: `0.75` m).
    #[serde(default)]
    pub height: Option<f32>,
    /// Surface appearance; seeded when absent.
    #[serde(default)]
    pub appearance: Option<Appearance>,
}

/// Which small-object set an object belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SmallObjectSet {
    /// Always present (e.g. the café's thin-legged chairs).
    #[default]
    Always,
    /// Placed during training / data collection only.
    Train,
    /// Placed during evaluation only (disjoint shapes and colours).
    Unseen,
}

/// Which small-object set a run places.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleSet {
    /// Objects of the `train` set (online training, data collection).
    Train,
    /// Objects of the `unseen` set (evaluation).
    Unseen,
    /// Neither set (only `always` objects).
    None,
}

impl ObstacleSet {
    /// Whether an object of `set` is placed in a run with this selection.
    pub fn places(self, set: SmallObjectSet) -> bool {
        matches!(
            (self, set),
            (_, SmallObjectSet::Always)
                | (ObstacleSet::Train, SmallObjectSet::Train)
                | (ObstacleSet::Unseen, SmallObjectSet::Unseen)
        )
    }
}

impl std::str::FromStr for ObstacleSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "train" => Ok(Self::Train),
            "unseen" => Ok(Self::Unseen),
            "none" => Ok(Self::None),
            other => Err(format!(
                "unknown obstacle set `{other}` (expected train, unseen or none)"
            )),
        }
    }
}

impl std::fmt::Display for ObstacleSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Train => "train",
            Self::Unseen => "unseen",
            Self::None => "none",
        })
    }
}

/// A thin-legged chair or a small object (0.05–0.35 m high, or thin).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmallObjectSpec {
    /// Footprint.
    pub shape: ShapeSpec,
    /// Set membership (default: `always`).
    #[serde(default)]
    pub set: SmallObjectSet,
    /// Height (m) (default: `0.25` m; chairs `0.8` m).
    #[serde(default)]
    pub height: Option<f32>,
    /// Thin-legged (a chair): only legs and a seat are solid to the eye and the
    /// depth estimator (default: `false`).
    #[serde(default)]
    pub thin_legged: bool,
    /// Colour (default: seeded).
    #[serde(default)]
    pub color: Option<[u8; 3]>,
    /// Random displacement of the placement per episode seed, uniform in a
    /// disc of this radius (default: `0.0` m).
    #[serde(default)]
    pub jitter: f32,
}

/// A floor region: a tiled colour, or an uneven rubber mat.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorSpec {
    /// Simple polygon (counter-clockwise or clockwise), at least 3 vertices.
    pub polygon: Vec<Xy>,
    /// Base colour.
    pub color: [u8; 3],
    /// Tile size of the checker pattern (default: `0.6` m; `0` disables tiling).
    #[serde(default)]
    pub tile: Option<f32>,
    /// Uneven floor (rubber mat): triggers IMU bumpiness (default: `false`).
    #[serde(default)]
    pub uneven: bool,
}

/// An AR marker on a wall or post.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerSpec {
    /// Unique identifier.
    pub id: u32,
    /// Position (m).
    pub position: Xy,
    /// Direction the marker faces (rad).
    pub heading: f32,
}

/// The robot's closed-loop route.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteSpec {
    /// Waypoints; the last equals the first (closed loop). At least 4.
    pub waypoints: Vec<Xy>,
}

/// How a pedestrian walks its route.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PedestrianMode {
    /// Back and forth along the route (default).
    #[default]
    PingPong,
    /// Around the route, last waypoint back to the first.
    Loop,
    /// Once, then leave the scene.
    Once,
}

/// Spawn a stream of pedestrians on the same route.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RepeatSpec {
    /// Number of pedestrians in the stream, `1..=10_000`; all streams of a
    /// scenario together count at most [`MAX_PEDESTRIANS`](crate::scenario::MAX_PEDESTRIANS).
    pub count: u32,
    /// Time between spawns (s), > 0.
    pub interval: f32,
}

/// A pedestrian (or a stream of them) with a scripted route.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PedestrianSpec {
    /// Waypoints, 2 to [`MAX_POINTS`](crate::scenario::MAX_POINTS), none
    /// repeating the previous one.
    pub route: Vec<Xy>,
    /// Time of the (first) spawn after reset (default: `0.0` s).
    #[serde(default)]
    pub spawn_time: f32,
    /// Preferred walking speed (m/s) in 0.8–1.4; drawn from the episode seed when absent.
    #[serde(default)]
    pub speed: Option<f32>,
    /// Walking mode (default: `ping_pong`).
    #[serde(default)]
    pub mode: PedestrianMode,
    /// Pause at each end of the route (default: `0.0` s).
    #[serde(default)]
    pub dwell: f32,
    /// Optional stream of several pedestrians on this route.
    #[serde(default)]
    pub repeat: Option<RepeatSpec>,
}

/// A surface pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PatternSpec {
    /// Uniform colour.
    Plain,
    /// Vertical stripes.
    Stripes,
    /// Rectangular panels with dark seams.
    Panels,
    /// Posters (coloured rectangles at eye height).
    Posters,
    /// Door frames every few metres.
    Doors,
}

/// The look of a wall or furniture surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Appearance {
    /// Base colour.
    pub color: [u8; 3],
    /// Accent colour used by the pattern.
    pub accent: [u8; 3],
    /// Pattern kind.
    pub pattern: PatternSpec,
    /// Pattern period along the surface (m), finite in `[0.2, 100]`
    /// ([`APPEARANCE_PERIOD_RANGE`](crate::scenario::APPEARANCE_PERIOD_RANGE))
    /// (default: `1.5` m).
    #[serde(default = "default_period")]
    pub period: f32,
}

fn default_period() -> f32 {
    1.5
}
