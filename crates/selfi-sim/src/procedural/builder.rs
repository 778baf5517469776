//! The scenario under construction: what has been placed so far and the
//! clearance queries every later stage makes against it.

use nalgebra::{Point2, Vector2};

use crate::scenario::{
    FloorSpec, FurnitureSpec, MarkerSpec, PedestrianSpec, RouteSpec, Scenario, SmallObjectSpec,
    WallSpec,
};
use crate::world::Collider;

use super::config::ProceduralConfig;
use super::geometry::{Xy, collider_distance, dist, polyline_distance};
use super::layout::{Cell, Layout};
use super::passage::Passage;

/// A solid placed so far, for clearance queries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SolidKind {
    Wall,
    Glass,
    Furniture,
    Chair,
}

#[derive(Debug, Clone)]
pub(super) struct Solid {
    pub(super) kind: SolidKind,
    pub(super) collider: Collider,
}

/// The scenario under construction.
#[derive(Debug)]
pub(super) struct Builder<'a> {
    pub(super) cfg: &'a ProceduralConfig,
    pub(super) layout: Layout,
    pub(super) ring: Vec<Cell>,
    pub(super) passages: Vec<Passage>,
    pub(super) route: Vec<Xy>,
    /// Cumulative arc length at each route waypoint (m).
    pub(super) arc: Vec<f32>,
    pub(super) solids: Vec<Solid>,
    /// Opaque wall segments `(a, b, thickness)`: marker hosts.
    pub(super) opaque: Vec<(Xy, Xy, f32)>,
    pub(super) walls: Vec<WallSpec>,
    pub(super) glass: Vec<WallSpec>,
    pub(super) furniture: Vec<FurnitureSpec>,
    pub(super) small_objects: Vec<SmallObjectSpec>,
    pub(super) floors: Vec<FloorSpec>,
    pub(super) markers: Vec<MarkerSpec>,
    pub(super) pedestrians: Vec<PedestrianSpec>,
}

impl<'a> Builder<'a> {
    pub(super) fn new(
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

    pub(super) fn lap(&self) -> f32 {
        *self.arc.last().expect("non-empty route")
    }

    /// Point and unit direction of the route at arc length `s` (wraps around).
    pub(super) fn route_at(&self, s: f32) -> (Point2<f32>, Vector2<f32>) {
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

    pub(super) fn door_centers(&self) -> Vec<Xy> {
        self.passages
            .iter()
            .filter_map(Passage::door_center)
            .collect()
    }

    pub(super) fn clearance(&self, p: Point2<f32>, kinds: &[SolidKind]) -> f32 {
        self.solids
            .iter()
            .filter(|s| kinds.contains(&s.kind))
            .map(|s| s.collider.distance(&p))
            .fold(f32::INFINITY, f32::min)
    }

    pub(super) fn clear_of_solids(&self, c: &Collider, kinds: &[SolidKind], gap: f32) -> bool {
        self.solids
            .iter()
            .filter(|s| kinds.contains(&s.kind))
            .all(|s| collider_distance(c, &s.collider) >= gap)
    }

    pub(super) fn clear_of_pedestrians(&self, c: &Collider, gap: f32) -> bool {
        self.pedestrians
            .iter()
            .all(|p| polyline_distance(c, &p.route) >= gap)
    }

    pub(super) fn clear_of_doors(&self, c: &Collider, gap: f32) -> bool {
        self.door_centers()
            .iter()
            .all(|d| c.distance(&Point2::from(*d)) >= gap)
    }

    pub(super) fn finish(self, seed: u64, appearance_seed: u64) -> Scenario {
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
