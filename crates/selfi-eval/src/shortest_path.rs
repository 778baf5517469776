//! Shortest collision-free path `l` of a lap, the reference of SPL and STL (S10.1).
//!
//! The static map is rasterised into an 8-connected occupancy grid for a
//! disc of radius `clearance` ([`OccupancyGrid`]); A* (`pathfinding`) finds
//! the shortest grid path between consecutive route nodes, and the path is
//! then shortened by line-of-sight smoothing on the same grid (greedy string
//! pulling), which removes most of the 8-connectivity's length bias (up to
//! 8 % on raw grid paths). The lap length is the sum over the legs of the
//! closed loop `node 0 -> node 1 -> ... -> node 0`; a route whose last node
//! equals its first (within half a cell) is already closed, otherwise the
//! closing leg is added.

use nalgebra::Point2;
use pathfinding::prelude::astar;
use serde::{Deserialize, Serialize};

use crate::StaticMap;
use crate::occupancy_grid::{Cell, OccupancyGrid};

/// Grid cost of a straight step; costs are integers for A*'s `Ord` bound.
const STRAIGHT_COST: u64 = 1_000_000;
/// Grid cost of a diagonal step, `sqrt(2) * STRAIGHT_COST` rounded.
const DIAGONAL_COST: u64 = 1_414_214;

/// Configuration of the grid planner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShortestPathConfig {
    /// Side of a grid cell (default: `0.1` m).
    pub cell_size: f32,
    /// Radius of the disc that must stay free of static obstacles (default:
    /// `0.3` m, the robot body radius).
    pub clearance: f32,
    /// Shorten the grid path by line-of-sight smoothing (default: `true`).
    pub smooth: bool,
    /// A route node inside an obstacle's clearance is moved to the nearest
    /// free cell within this distance (default: `1.0` m).
    pub snap_radius: f32,
    /// Largest grid the planner allocates (default: `25_000_000` cells, e.g.
    /// 500 m x 500 m at 0.1 m).
    pub max_cells: usize,
}

impl Default for ShortestPathConfig {
    fn default() -> Self {
        Self {
            cell_size: 0.1,
            clearance: selfi_core::constants::ROBOT_BODY_RADIUS,
            smooth: true,
            snap_radius: 1.0,
            max_cells: 25_000_000,
        }
    }
}

impl ShortestPathConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ShortestPathError> {
        let bad = |field: &'static str, reason: String| {
            Err(ShortestPathError::InvalidConfig { field, reason })
        };
        if !(self.cell_size.is_finite() && self.cell_size > 0.0) {
            return bad(
                "cell_size",
                format!("must be finite and > 0 m, found {}", self.cell_size),
            );
        }
        if !(self.snap_radius.is_finite() && self.snap_radius >= 0.0) {
            return bad(
                "snap_radius",
                format!("must be finite and >= 0 m, found {}", self.snap_radius),
            );
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return bad(
                "clearance",
                format!("must be finite and >= 0 m, found {}", self.clearance),
            );
        }
        if self.max_cells == 0 {
            return bad("max_cells", "must be > 0".to_owned());
        }
        Ok(())
    }
}

/// Why no lap length could be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShortestPathError {
    /// A configuration value is out of range.
    #[error("shortest-path config: field `{field}`: {reason}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The route has fewer than two distinct nodes.
    #[error("the route needs at least 2 nodes, found {found}")]
    TooFewNodes {
        /// Number of nodes given.
        found: usize,
    },
    /// The map is too large for the grid resolution.
    #[error(
        "the map needs {cells} grid cells at {cell_size} m, more than the limit of {max_cells} (field `max_cells`)"
    )]
    GridTooLarge {
        /// Cells needed.
        cells: f64,
        /// Cell size (m).
        cell_size: f32,
        /// Configured limit.
        max_cells: usize,
    },
    /// A route node lies outside the map or too close to an obstacle.
    #[error(
        "route node {index} at ({x:.2}, {y:.2}) is not free for a robot of clearance {clearance} m"
    )]
    NodeNotFree {
        /// Index of the node in the route.
        index: usize,
        /// x (m).
        x: f32,
        /// y (m).
        y: f32,
        /// Clearance used (m).
        clearance: f32,
    },
    /// No collision-free path joins two consecutive nodes.
    #[error("route node {to} at ({x:.2}, {y:.2}) is unreachable from route node {from}")]
    Unreachable {
        /// Index of the start node.
        from: usize,
        /// Index of the unreachable node.
        to: usize,
        /// x of the unreachable node (m).
        x: f32,
        /// y of the unreachable node (m).
        y: f32,
    },
}

/// One leg of the lap, between consecutive route nodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathLeg {
    /// Index of the start node in the route.
    pub from: usize,
    /// Index of the end node in the route (0 for the closing leg).
    pub to: usize,
    /// Collision-free path length (m).
    pub length: f32,
    /// Waypoints from the start node to the end node (m).
    pub waypoints: Vec<Point2<f32>>,
}

/// The shortest collision-free closed loop through the route nodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoutePlan {
    /// Legs in route order; the last one ends at node 0.
    pub legs: Vec<PathLeg>,
}

impl RoutePlan {
    /// Lap length `l` (m): the sum of the legs.
    pub fn lap_length(&self) -> f32 {
        self.legs.iter().map(|l| l.length).sum()
    }

    /// All waypoints of the lap as one polyline (m).
    pub fn polyline(&self) -> Vec<Point2<f32>> {
        let mut out: Vec<Point2<f32>> = Vec::new();
        for leg in &self.legs {
            let skip = usize::from(!out.is_empty());
            out.extend(leg.waypoints.iter().skip(skip));
        }
        out
    }
}

/// Plan the shortest collision-free closed loop through `route` on `map`.
pub fn plan_route(
    map: &(impl StaticMap + ?Sized),
    route: &[Point2<f32>],
    config: &ShortestPathConfig,
) -> Result<RoutePlan, ShortestPathError> {
    config.validate()?;
    let nodes = closed_route(route, config.cell_size);
    if nodes.len() < 3 {
        return Err(ShortestPathError::TooFewNodes { found: route.len() });
    }
    let cells = OccupancyGrid::cell_count(map.bounds(), config.cell_size);
    if cells > config.max_cells as f64 {
        return Err(ShortestPathError::GridTooLarge {
            cells,
            cell_size: config.cell_size,
            max_cells: config.max_cells,
        });
    }
    let grid = OccupancyGrid::from_map(map, config.cell_size, config.clearance);
    let n_distinct = nodes.len() - 1;
    // A node covered by an obstacle's clearance (e.g. a small object placed
    // on the route) moves to the nearest free cell within `snap_radius`.
    let mut nodes = nodes;
    for (index, p) in nodes[..n_distinct].iter_mut().enumerate() {
        match grid
            .cell_of(*p)
            .and_then(|c| nearest_free_cell(&grid, c, config.snap_radius))
        {
            Some(c) if c == grid.cell_of(*p).expect("checked") => {}
            Some(c) => *p = grid.centre(c),
            None => {
                return Err(ShortestPathError::NodeNotFree {
                    index,
                    x: p.x,
                    y: p.y,
                    clearance: config.clearance,
                });
            }
        }
    }
    nodes[n_distinct] = nodes[0];
    let mut legs = Vec::with_capacity(n_distinct);
    for from in 0..n_distinct {
        let to = (from + 1) % n_distinct;
        let (a, b) = (nodes[from], nodes[to]);
        let waypoints =
            grid_leg(&grid, a, b, config.smooth).ok_or(ShortestPathError::Unreachable {
                from,
                to,
                x: b.x,
                y: b.y,
            })?;
        legs.push(PathLeg {
            from,
            to,
            length: polyline_length(&waypoints),
            waypoints,
        });
    }
    Ok(RoutePlan { legs })
}

/// The free cell nearest to `c` (itself if free) within `radius` metres.
fn nearest_free_cell(grid: &OccupancyGrid, c: Cell, radius: f32) -> Option<Cell> {
    if grid.is_free_cell(c) {
        return Some(c);
    }
    let r = (radius / grid.cell_size()).ceil() as i64;
    let mut best: Option<(i64, Cell)> = None;
    for dy in -r..=r {
        for dx in -r..=r {
            let d2 = dx * dx + dy * dy;
            if d2 > r * r || best.is_some_and(|(b, _)| d2 >= b) {
                continue;
            }
            let (x, y) = (c.0 as i64 + dx, c.1 as i64 + dy);
            if x < 0 || y < 0 {
                continue;
            }
            let n = (x as usize, y as usize);
            if grid.is_free_cell(n) {
                best = Some((d2, n));
            }
        }
    }
    best.map(|(_, n)| n)
}

/// Lap length `l` (m) of the closed loop through `route`: [`plan_route`]'s sum of legs.
pub fn shortest_lap_length(
    map: &(impl StaticMap + ?Sized),
    route: &[Point2<f32>],
    config: &ShortestPathConfig,
) -> Result<f32, ShortestPathError> {
    plan_route(map, route, config).map(|p| p.lap_length())
}

/// Shortest collision-free path on `grid` from `start` to `goal` (m), A* on
/// the free cells then line-of-sight smoothing. The path starts at `start`
/// and ends at `goal` exactly; `None` when either lies outside a free cell
/// or no path joins them.
pub fn plan_path(
    grid: &OccupancyGrid,
    start: Point2<f32>,
    goal: Point2<f32>,
) -> Option<Vec<Point2<f32>>> {
    grid_leg(grid, start, goal, true)
}

/// Waypoints `a, cell centres..., b` of the A* path, optionally smoothed.
fn grid_leg(
    grid: &OccupancyGrid,
    a: Point2<f32>,
    b: Point2<f32>,
    smooth_path: bool,
) -> Option<Vec<Point2<f32>>> {
    let from = grid.cell_of(a).filter(|c| grid.is_free_cell(*c))?;
    let to = grid.cell_of(b).filter(|c| grid.is_free_cell(*c))?;
    let cells = grid_path(grid, from, to)?;
    let mut waypoints = Vec::with_capacity(cells.len() + 2);
    waypoints.push(a);
    waypoints.extend(cells.iter().map(|c| grid.centre(*c)));
    waypoints.push(b);
    Some(if smooth_path {
        smooth(grid, &waypoints)
    } else {
        waypoints
    })
}

/// Length (m) of a polyline.
pub fn polyline_length(points: &[Point2<f32>]) -> f32 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// The route as a closed loop `n0 .. n_{k-1}, n0` without a duplicated end node.
fn closed_route(route: &[Point2<f32>], cell_size: f32) -> Vec<Point2<f32>> {
    let mut nodes = route.to_vec();
    if nodes.len() >= 2 && (nodes[nodes.len() - 1] - nodes[0]).norm() <= 0.5 * cell_size {
        nodes.pop();
    }
    if let Some(&first) = nodes.first() {
        nodes.push(first);
    }
    nodes
}

/// A* over free cells; the path includes both end cells.
fn grid_path(grid: &OccupancyGrid, start: Cell, goal: Cell) -> Option<Vec<Cell>> {
    let heuristic = |&(c, r): &Cell| {
        let dx = c.abs_diff(goal.0) as u64;
        let dy = r.abs_diff(goal.1) as u64;
        let (lo, hi) = (dx.min(dy), dx.max(dy));
        STRAIGHT_COST * hi + (DIAGONAL_COST - STRAIGHT_COST) * lo
    };
    let successors = |c: &Cell| {
        grid.free_neighbours(*c)
            .map(|(n, diagonal)| {
                (
                    n,
                    if diagonal {
                        DIAGONAL_COST
                    } else {
                        STRAIGHT_COST
                    },
                )
            })
            .collect::<Vec<_>>()
    };
    astar(&start, successors, heuristic, |c| *c == goal).map(|(path, _)| path)
}

/// Greedy string pulling: from each anchor, jump to the last waypoint still
/// in line of sight before the first one that is not.
fn smooth(grid: &OccupancyGrid, points: &[Point2<f32>]) -> Vec<Point2<f32>> {
    if points.len() <= 2 {
        return points.to_vec();
    }
    let mut out = vec![points[0]];
    let mut anchor = 0;
    while anchor < points.len() - 1 {
        let mut next = anchor + 1;
        while next + 1 < points.len() && grid.segment_is_free(points[anchor], points[next + 1]) {
            next += 1;
        }
        out.push(points[next]);
        anchor = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ObjectKind, PrimitiveMap};
    use approx::assert_relative_eq;

    /// A 10 m x 2 m corridor with walls on all sides.
    fn corridor() -> PrimitiveMap {
        PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(10.0, 2.0)).with_boundary_walls()
    }

    #[test]
    fn straight_corridor_equals_euclidean_distance() {
        let route = [
            Point2::new(1.0, 1.0),
            Point2::new(9.0, 1.0),
            Point2::new(1.0, 1.0),
        ];
        let plan = plan_route(&corridor(), &route, &ShortestPathConfig::default()).unwrap();
        assert_eq!(plan.legs.len(), 2);
        assert_relative_eq!(plan.legs[0].length, 8.0, epsilon = 1e-4);
        assert_relative_eq!(plan.lap_length(), 16.0, epsilon = 1e-3);
        assert_eq!(plan.legs[1].to, 0);
    }

    #[test]
    fn open_route_is_closed_automatically() {
        // Without the repeated first node the closing leg is added: same loop.
        let route = [Point2::new(1.0, 1.0), Point2::new(9.0, 1.0)];
        let l = shortest_lap_length(&corridor(), &route, &ShortestPathConfig::default()).unwrap();
        assert_relative_eq!(l, 16.0, epsilon = 1e-3);
    }

    #[test]
    fn diagonal_leg_is_not_biased_by_the_grid() {
        // Open room, leg (1, 1) -> (7, 4): Euclidean sqrt(36 + 9) = 6.708 m.
        let map =
            PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(8.0, 5.0)).with_boundary_walls();
        let route = [Point2::new(1.0, 1.0), Point2::new(7.0, 4.0)];
        let plan = plan_route(&map, &route, &ShortestPathConfig::default()).unwrap();
        assert_relative_eq!(plan.legs[0].length, 45f32.sqrt(), epsilon = 0.02);
        // The raw 8-connected path is longer: 3 diagonal + 3 straight m = 7.243 m.
        let raw = ShortestPathConfig {
            smooth: false,
            ..ShortestPathConfig::default()
        };
        let raw_len = plan_route(&map, &route, &raw).unwrap().legs[0].length;
        assert!(raw_len > 7.1, "raw grid path {raw_len}");
    }

    #[test]
    fn circular_obstacle_forces_the_tangent_arc_detour() {
        // Pillar of radius 1 at the origin, clearance 0.3: inflated radius R = 1.3.
        // From (-3, 0) to (3, 0): two tangents sqrt(9 - R^2) and an arc R (pi - 2 acos(R/3)).
        let map = PrimitiveMap::new(Point2::new(-5.0, -4.0), Point2::new(5.0, 4.0)).with_circle(
            Point2::origin(),
            1.0,
            ObjectKind::Furniture,
        );
        let route = [Point2::new(-3.0, 0.0), Point2::new(3.0, 0.0)];
        let plan = plan_route(&map, &route, &ShortestPathConfig::default()).unwrap();
        let r: f32 = 1.3;
        let expected =
            2.0 * (9.0 - r * r).sqrt() + r * (std::f32::consts::PI - 2.0 * (r / 3.0).acos());
        assert_relative_eq!(expected, 6.5725, epsilon = 1e-3);
        let got = plan.legs[0].length;
        assert!((got - expected).abs() < 0.1, "detour {got} vs {expected}");
        assert!(
            got > 6.0 + 0.5,
            "must be clearly longer than the blocked straight line"
        );
        // Every waypoint keeps the clearance (up to half a cell of rasterisation).
        for w in &plan.legs[0].waypoints {
            assert!(map.distance_to_static(*w) >= 0.3 - 0.05, "{w:?}");
        }
    }

    #[test]
    fn enclosed_node_is_unreachable_and_named() {
        // Node 2 sits inside a closed 2 m x 2 m box of walls.
        let map = PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(10.0, 10.0))
            .with_wall(Point2::new(6.0, 6.0), Point2::new(8.0, 6.0))
            .with_wall(Point2::new(8.0, 6.0), Point2::new(8.0, 8.0))
            .with_wall(Point2::new(8.0, 8.0), Point2::new(6.0, 8.0))
            .with_wall(Point2::new(6.0, 8.0), Point2::new(6.0, 6.0));
        let route = [
            Point2::new(1.0, 1.0),
            Point2::new(4.0, 1.0),
            Point2::new(7.0, 7.0),
            Point2::new(1.0, 1.0),
        ];
        let err = plan_route(&map, &route, &ShortestPathConfig::default()).unwrap_err();
        assert_eq!(
            err,
            ShortestPathError::Unreachable {
                from: 1,
                to: 2,
                x: 7.0,
                y: 7.0
            }
        );
        assert!(err.to_string().contains("route node 2"), "{err}");
    }

    #[test]
    fn plan_path_goes_around_a_wall_and_keeps_its_end_points() {
        // A wall from (5, 0) to (5, 3) in a 10 m x 4 m room: the path passes above y = 3.3.
        let map = PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(10.0, 4.0))
            .with_boundary_walls()
            .with_wall(Point2::new(5.0, 0.0), Point2::new(5.0, 3.0));
        let grid = OccupancyGrid::from_map(&map, 0.1, 0.3);
        let (a, b) = (Point2::new(2.0, 1.0), Point2::new(8.0, 1.0));
        let path = plan_path(&grid, a, b).unwrap();
        assert_eq!((path[0], *path.last().unwrap()), (a, b));
        assert!(path.iter().any(|p| p.y >= 3.3 - 0.1), "{path:?}");
        for w in path.windows(2) {
            assert!(grid.segment_is_free(w[0], w[1]));
        }
        // Lower bound: via the wall tip inflated by 0.3 m, 2 * sqrt(3^2 + 2.3^2).
        let len = polyline_length(&path);
        let bound = 2.0 * (9.0f32 + 2.3 * 2.3).sqrt();
        assert!(len >= bound - 0.05 && len < bound + 0.3, "{len} vs {bound}");
        assert_eq!(plan_path(&grid, Point2::new(5.0, 1.0), b), None);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]

        /// A collision-free path is never shorter than the straight line, and
        /// with a pillar in the room never much longer than going around it.
        #[test]
        fn leg_length_is_bounded_by_geometry(
            ax in 0.5f32..3.0, ay in 0.5f32..5.5, bx in 7.0f32..9.5, by in 0.5f32..5.5,
        ) {
            let map = PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(10.0, 6.0))
                .with_circle(Point2::new(5.0, 3.0), 0.8, ObjectKind::Furniture);
            let grid = OccupancyGrid::from_map(&map, 0.1, 0.3);
            let (a, b) = (Point2::new(ax, ay), Point2::new(bx, by));
            let path = plan_path(&grid, a, b).expect("open room");
            let len = polyline_length(&path);
            let straight = (b - a).norm();
            proptest::prop_assert!(len >= straight - 1e-3, "{len} < {straight}");
            // Around the inflated pillar (R = 1.1) costs at most half its circumference extra.
            proptest::prop_assert!(len <= straight + std::f32::consts::PI * 1.1 + 0.2, "{len}");
        }
    }

    #[test]
    fn node_under_an_obstacle_snaps_to_free_space() {
        // Node 1 at y = 0.1 is within the wall's clearance; it snaps to y = 0.35
        // (the first free cell centre), so the leg is about 8 m long.
        let route = [Point2::new(1.0, 1.0), Point2::new(9.0, 0.1)];
        let plan = plan_route(&corridor(), &route, &ShortestPathConfig::default()).unwrap();
        assert!(
            (plan.legs[0].length - 8.02).abs() < 0.1,
            "{}",
            plan.legs[0].length
        );
    }

    #[test]
    fn node_in_an_obstacle_is_named() {
        let route = [Point2::new(1.0, 1.0), Point2::new(9.0, 0.1)];
        let no_snap = ShortestPathConfig {
            snap_radius: 0.0,
            ..ShortestPathConfig::default()
        };
        let err = plan_route(&corridor(), &route, &no_snap).unwrap_err();
        assert!(
            matches!(err, ShortestPathError::NodeNotFree { index: 1, .. }),
            "{err}"
        );
    }

    #[test]
    fn config_and_route_are_validated() {
        let cfg = ShortestPathConfig {
            cell_size: 0.0,
            ..ShortestPathConfig::default()
        };
        let err = plan_route(
            &corridor(),
            &[Point2::new(1.0, 1.0), Point2::new(2.0, 1.0)],
            &cfg,
        )
        .unwrap_err();
        assert!(matches!(
            err,
            ShortestPathError::InvalidConfig {
                field: "cell_size",
                ..
            }
        ));
        let err = plan_route(
            &corridor(),
            &[Point2::new(1.0, 1.0)],
            &ShortestPathConfig::default(),
        )
        .unwrap_err();
        assert_eq!(err, ShortestPathError::TooFewNodes { found: 1 });
        let cfg = ShortestPathConfig {
            max_cells: 100,
            ..ShortestPathConfig::default()
        };
        let err = plan_route(
            &corridor(),
            &[Point2::new(1.0, 1.0), Point2::new(2.0, 1.0)],
            &cfg,
        )
        .unwrap_err();
        assert!(matches!(err, ShortestPathError::GridTooLarge { .. }));
    }
}
