//! The static part of a world: obstacles in a BVH, floor regions, markers, route.

use nalgebra::{Point2, Vector2};
use parry2d::math::{Isometry, Vector};
use parry2d::partitioning::{Bvh, BvhBuildStrategy};
use parry2d::query::{PointProjection, PointQuery, Ray};
use parry2d::shape::{Ball, Cuboid};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::appearance::{hsv, seeded_appearance};
use super::floor::FloorRegion;
use super::obstacle::{Collider, Obstacle, ObstacleKind};
use crate::scenario::validate_helpers::{segment_cuboid, wall_segments};
use crate::scenario::{Appearance, MarkerSpec, ObstacleSet, PatternSpec, Scenario, ShapeSpec};

/// A ray hit on a static obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Index of the obstacle in [`StaticWorld::obstacles`].
    pub obstacle: usize,
    /// Distance along the ray (m).
    pub distance: f32,
}

/// Static geometry of a building, ready for queries.
#[derive(Debug)]
pub struct StaticWorld {
    obstacles: Vec<Obstacle>,
    bvh: Bvh,
    floors: Vec<FloorRegion>,
    /// Colour of floor outside every region.
    pub default_floor: [u8; 3],
    /// AR markers.
    pub markers: Vec<MarkerSpec>,
    /// Route waypoints (closed loop).
    pub route: Vec<Point2<f32>>,
    min: Point2<f32>,
    max: Point2<f32>,
}

impl StaticWorld {
    /// Build the world of `scenario` with the small-object set `set`;
    /// `episode_seed` draws the placement jitter of small objects.
    pub fn build(scenario: &Scenario, set: ObstacleSet, episode_seed: u64) -> Self {
        let mut look = ChaCha8Rng::seed_from_u64(scenario.appearance_seed);
        let mut jitter_rng = ChaCha8Rng::seed_from_u64(episode_seed);
        jitter_rng.set_stream(7);
        let mut obstacles = Vec::new();
        for (kind, list, default_t) in [
            (ObstacleKind::Wall, &scenario.walls, 0.15),
            (ObstacleKind::Glass, &scenario.glass, 0.05),
        ] {
            for (i, w) in list.iter().enumerate() {
                let appearance = w.appearance.unwrap_or_else(|| {
                    if kind == ObstacleKind::Glass {
                        Appearance {
                            color: [170, 205, 215],
                            accent: [90, 100, 110],
                            pattern: PatternSpec::Plain,
                            period: 1.5,
                        }
                    } else {
                        seeded_appearance(&mut look, true)
                    }
                });
                for (a, b) in wall_segments(w) {
                    let (iso, cub) = segment_cuboid(a, b, w.thickness.unwrap_or(default_t));
                    obstacles.push(Obstacle {
                        kind,
                        collider: Collider::Cuboid(iso, cub),
                        height: w.height.unwrap_or(2.5),
                        appearance,
                        label: format!(
                            "{}[{i}]",
                            if kind == ObstacleKind::Glass {
                                "glass"
                            } else {
                                "walls"
                            }
                        ),
                    });
                }
            }
        }
        for (i, f) in scenario.furniture.iter().enumerate() {
            let appearance = f
                .appearance
                .unwrap_or_else(|| seeded_appearance(&mut look, false));
            obstacles.push(Obstacle {
                kind: ObstacleKind::Furniture,
                collider: collider_of(&f.shape, Vector2::zeros()),
                height: f.height.unwrap_or(0.75),
                appearance,
                label: format!("furniture[{i}]"),
            });
        }
        for (i, o) in scenario.small_objects.iter().enumerate() {
            // Draw the jitter for every object so that placements do not depend
            // on which set is selected.
            let r = o.jitter * jitter_rng.random::<f32>().sqrt();
            let phi = jitter_rng.random_range(0.0..std::f32::consts::TAU);
            if !set.places(o.set) {
                continue;
            }
            let color = o.color.unwrap_or_else(|| {
                hsv(
                    look.random_range(0.0..360.0),
                    look.random_range(0.5..0.9),
                    look.random_range(0.4..0.9),
                )
            });
            let kind = if o.thin_legged {
                ObstacleKind::Chair
            } else {
                ObstacleKind::SmallObject
            };
            obstacles.push(Obstacle {
                kind,
                collider: collider_of(&o.shape, Vector2::new(r * phi.cos(), r * phi.sin())),
                height: o.height.unwrap_or(if o.thin_legged { 0.8 } else { 0.25 }),
                appearance: Appearance {
                    color,
                    accent: [40, 40, 40],
                    pattern: PatternSpec::Plain,
                    period: 1.0,
                },
                label: format!("small_objects[{i}]"),
            });
        }
        let floors: Vec<FloorRegion> = scenario
            .floors
            .iter()
            .map(|f| {
                FloorRegion::new(
                    f.polygon.iter().map(|p| Point2::new(p[0], p[1])).collect(),
                    f.color,
                    f.tile.unwrap_or(0.6),
                    f.uneven,
                )
            })
            .collect();
        let aabbs: Vec<_> = obstacles.iter().map(|o| o.collider.aabb()).collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::default(), &aabbs);
        let mut min = Point2::new(f32::INFINITY, f32::INFINITY);
        let mut max = Point2::new(f32::NEG_INFINITY, f32::NEG_INFINITY);
        for a in &aabbs {
            min = min.inf(&a.mins);
            max = max.sup(&a.maxs);
        }
        let route: Vec<Point2<f32>> = scenario
            .route
            .waypoints
            .iter()
            .map(|p| Point2::new(p[0], p[1]))
            .collect();
        for p in &route {
            min = min.inf(p);
            max = max.sup(p);
        }
        Self {
            obstacles,
            bvh,
            floors,
            default_floor: [150, 145, 135],
            markers: scenario.markers.clone(),
            route,
            min,
            max,
        }
    }

    /// All static obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Floor regions, bottom to top.
    pub fn floors(&self) -> &[FloorRegion] {
        &self.floors
    }

    /// Axis-aligned bounds of all geometry and the route (m).
    pub fn bounds(&self) -> (Point2<f32>, Point2<f32>) {
        (self.min, self.max)
    }

    /// Nearest hit of a ray among the obstacles accepted by `filter`.
    /// `dir` must be a unit vector; `max` is the range (m).
    pub fn cast_ray(
        &self,
        origin: Point2<f32>,
        dir: Vector2<f32>,
        max: f32,
        filter: impl Fn(&Obstacle) -> bool,
    ) -> Option<RayHit> {
        let ray = Ray::new(origin, dir);
        self.bvh
            .cast_ray(&ray, max, |i, best| {
                let o = &self.obstacles[i as usize];
                if !filter(o) {
                    return None;
                }
                o.collider.cast_ray(&ray, best)
            })
            .map(|(i, d)| RayHit {
                obstacle: i as usize,
                distance: d,
            })
    }

    /// Every obstacle hit by a ray within `max`, sorted by distance (near first).
    pub fn cast_ray_all(
        &self,
        origin: Point2<f32>,
        dir: Vector2<f32>,
        max: f32,
        out: &mut Vec<RayHit>,
    ) {
        out.clear();
        let ray = Ray::new(origin, dir);
        for i in self.bvh.leaves(|n| n.cast_ray(&ray, max) < max) {
            if let Some(d) = self.obstacles[i as usize].collider.cast_ray(&ray, max) {
                out.push(RayHit {
                    obstacle: i as usize,
                    distance: d,
                });
            }
        }
        out.sort_by(|a, b| {
            a.distance
                .total_cmp(&b.distance)
                .then(a.obstacle.cmp(&b.obstacle))
        });
    }

    /// Distance from `p` to the nearest static obstacle surface (m), capped at `max`.
    pub fn distance_to_static(&self, p: Point2<f32>, max: f32) -> f32 {
        self.nearest_static(p, max).map_or(max, |(_, d)| d)
    }

    /// Nearest obstacle to `p` within `max`: `(index, distance)`.
    pub fn nearest_static(&self, p: Point2<f32>, max: f32) -> Option<(usize, f32)> {
        self.bvh
            .project_point(&p, max, |i, _| {
                Some(project(&self.obstacles[i as usize].collider, &p))
            })
            .map(|(i, (d, _))| (i as usize, d))
    }

    /// Obstacles whose surface is closer than `radius` to `p` (a disc overlap test).
    pub fn overlapping_disc(&self, p: Point2<f32>, radius: f32, out: &mut Vec<usize>) {
        out.clear();
        let aabb = parry2d::bounding_volume::Aabb::new(
            p - Vector2::new(radius, radius),
            p + Vector2::new(radius, radius),
        );
        for i in self.bvh.intersect_aabb(&aabb) {
            if self.obstacles[i as usize].collider.distance(&p) < radius {
                out.push(i as usize);
            }
        }
        out.sort_unstable();
    }

    /// The topmost floor region containing `p`, if any.
    pub fn floor_at(&self, p: &Point2<f32>) -> Option<&FloorRegion> {
        self.floors.iter().rev().find(|f| f.contains(p))
    }

    /// Whether `p` is on uneven floor.
    pub fn is_uneven(&self, p: &Point2<f32>) -> bool {
        self.floor_at(p).is_some_and(|f| f.uneven)
    }
}

fn project(c: &Collider, p: &Point2<f32>) -> PointProjection {
    match c {
        Collider::Cuboid(iso, s) => s.project_point(iso, p, true),
        Collider::Ball(iso, s) => s.project_point(iso, p, true),
    }
}

/// The collider of `shape`, shifted by `offset` (the procedural generator
/// uses it unshifted for its placement checks).
pub(crate) fn collider_of(shape: &ShapeSpec, offset: Vector2<f32>) -> Collider {
    match *shape {
        ShapeSpec::Box {
            center,
            size,
            angle,
        } => Collider::Cuboid(
            Isometry::new(
                Vector::new(center[0] + offset.x, center[1] + offset.y),
                angle,
            ),
            Cuboid::new(Vector::new(size[0] * 0.5, size[1] * 0.5)),
        ),
        ShapeSpec::Circle { center, radius } => Collider::Ball(
            Isometry::translation(center[0] + offset.x, center[1] + offset.y),
            Ball::new(radius),
        ),
    }
}
