//! Static colliders of the world as ORCA polygons, and the hard contact
//! queries that keep pedestrians out of them.

use dodgy_2d::{Obstacle as OrcaObstacle, Vec2};
use nalgebra::{Point2, Vector2};
use parry2d::query::PointQuery;

use crate::world::{Collider, StaticWorld};

/// Vertices of the polygon that approximates a disc (circumscribed, so the
/// polygon contains the disc).
const DISC_POLYGON_VERTICES: usize = 8;

/// One ORCA polygon per static obstacle of a world, same indices as
/// [`StaticWorld::obstacles`].
#[derive(Debug, Clone)]
pub struct OrcaObstacles {
    polygons: Vec<OrcaObstacle>,
}

impl OrcaObstacles {
    /// Convert every collider of `world`: boxes to their 4 corners, discs to
    /// a circumscribed octagon, counter-clockwise (solid inside).
    pub fn new(world: &StaticWorld) -> Self {
        let polygons = world
            .obstacles()
            .iter()
            .map(|o| OrcaObstacle::Closed {
                vertices: polygon_of(&o.collider),
            })
            .collect();
        Self { polygons }
    }

    /// The polygon of obstacle `index`.
    pub fn get(&self, index: usize) -> &OrcaObstacle {
        &self.polygons[index]
    }
}

fn polygon_of(c: &Collider) -> Vec<Vec2> {
    match c {
        Collider::Cuboid(iso, cub) => {
            let h = cub.half_extents;
            [(-h.x, -h.y), (h.x, -h.y), (h.x, h.y), (-h.x, h.y)]
                .iter()
                .map(|&(x, y)| {
                    let p = iso * Point2::new(x, y);
                    Vec2::new(p.x, p.y)
                })
                .collect()
        }
        Collider::Ball(iso, ball) => {
            let n = DISC_POLYGON_VERTICES;
            let r = ball.radius / (std::f32::consts::PI / n as f32).cos();
            let c = iso.translation.vector;
            (0..n)
                .map(|k| {
                    let a = std::f32::consts::TAU * k as f32 / n as f32;
                    Vec2::new(c.x + r * a.cos(), c.y + r * a.sin())
                })
                .collect()
        }
    }
}

/// Outward unit normal of collider `c` at `p` (from its surface toward `p`);
/// for a point inside, toward the nearest boundary point.
pub fn outward_normal(c: &Collider, p: &Point2<f32>) -> Vector2<f32> {
    let proj = match c {
        Collider::Cuboid(iso, s) => s.project_point(iso, p, false),
        Collider::Ball(iso, s) => s.project_point(iso, p, false),
    };
    let d = if proj.is_inside {
        proj.point - p
    } else {
        p - proj.point
    };
    d.try_normalize(1e-9)
        .or_else(|| (p - c.center()).try_normalize(1e-9))
        .unwrap_or_else(Vector2::x)
}

/// Move `p` out of every static collider by at least `radius` (plus a 1 mm
/// skin), a few projection rounds at most. `None` if no free point was found
/// nearby.
pub fn push_out_of_static(world: &StaticWorld, p: Point2<f32>, radius: f32) -> Option<Point2<f32>> {
    let mut q = p;
    let mut hits = Vec::new();
    for _ in 0..8 {
        world.overlapping_disc(q, radius, &mut hits);
        let Some(&i) = hits.first() else {
            return Some(q);
        };
        let c = &world.obstacles()[i].collider;
        let d = signed_distance(c, &q);
        q += outward_normal(c, &q) * (radius - d + 1e-3);
    }
    world.overlapping_disc(q, radius, &mut hits);
    hits.is_empty().then_some(q)
}

/// Signed distance from `p` to the surface of `c` (negative inside).
pub fn signed_distance(c: &Collider, p: &Point2<f32>) -> f32 {
    let proj = match c {
        Collider::Cuboid(iso, s) => s.project_point(iso, p, false),
        Collider::Ball(iso, s) => s.project_point(iso, p, false),
    };
    let d = (proj.point - p).norm();
    if proj.is_inside { -d } else { d }
}
