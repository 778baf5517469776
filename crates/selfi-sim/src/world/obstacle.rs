//! One static obstacle: its collider, material class, height and look.

use nalgebra::{Point2, Vector2};
use parry2d::bounding_volume::Aabb;
use parry2d::math::Isometry;
use parry2d::query::{PointQuery, Ray, RayCast};
use parry2d::shape::{Ball, Cuboid};

use crate::scenario::Appearance;

/// Material class of a static obstacle (SPEC S2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    /// Opaque wall, 2.5 m.
    Wall,
    /// Glass wall: collides, faint in the image, absent from depth estimates.
    Glass,
    /// Furniture, 0.4–1.0 m.
    Furniture,
    /// Thin-legged chair.
    Chair,
    /// Small object, 0.05–0.35 m.
    SmallObject,
}

impl ObstacleKind {
    /// Probability that the monocular depth estimator sees this kind on a
    /// given ray (live estimate, SPEC S4.1).
    pub fn live_depth_visibility(self) -> f32 {
        match self {
            ObstacleKind::Wall | ObstacleKind::Furniture => 1.0,
            ObstacleKind::Glass => 0.0,
            ObstacleKind::Chair => 0.1,
            ObstacleKind::SmallObject => 0.15,
        }
    }

    /// Probability that the offline 3D reconstruction contains this kind on a
    /// given ray (denser, small objects sparse, glass missing).
    pub fn reconstruction_visibility(self) -> f32 {
        match self {
            ObstacleKind::Wall | ObstacleKind::Furniture => 1.0,
            ObstacleKind::Glass => 0.0,
            ObstacleKind::Chair => 0.4,
            ObstacleKind::SmallObject => 0.5,
        }
    }
}

/// A collider shape placed in the world.
#[derive(Debug, Clone, Copy)]
pub enum Collider {
    /// An oriented box (walls are thin boxes along their segment).
    Cuboid(Isometry<f32>, Cuboid),
    /// A disc.
    Ball(Isometry<f32>, Ball),
}

impl Collider {
    /// Axis-aligned bounding box.
    pub fn aabb(&self) -> Aabb {
        match self {
            Collider::Cuboid(iso, c) => c.aabb(iso),
            Collider::Ball(iso, b) => b.aabb(iso),
        }
    }

    /// Distance from `p` to the surface (0 inside).
    pub fn distance(&self, p: &Point2<f32>) -> f32 {
        match self {
            Collider::Cuboid(iso, c) => c.distance_to_point(iso, p, true),
            Collider::Ball(iso, b) => b.distance_to_point(iso, p, true),
        }
    }

    /// First intersection time of a ray (unit direction: metres), from outside.
    pub fn cast_ray(&self, ray: &Ray, max: f32) -> Option<f32> {
        match self {
            Collider::Cuboid(iso, c) => c.cast_ray(iso, ray, max, true),
            Collider::Ball(iso, b) => b.cast_ray(iso, ray, max, true),
        }
    }

    /// Centre of the shape.
    pub fn center(&self) -> Point2<f32> {
        match self {
            Collider::Cuboid(iso, _) | Collider::Ball(iso, _) => iso.translation.vector.into(),
        }
    }

    /// Surface coordinate (m) of a point on the boundary, used for textures:
    /// along the long axis for boxes, along the circumference for discs.
    pub fn surface_coordinate(&self, p: &Point2<f32>) -> f32 {
        match self {
            Collider::Cuboid(iso, c) => {
                let local = iso.inverse_transform_point(p);
                let he = c.half_extents;
                // Perimeter coordinate, continuous around the box.
                if (local.y - he.y).abs() < 1e-3 || local.y >= he.y {
                    local.x + he.x
                } else if (local.x - he.x).abs() < 1e-3 || local.x >= he.x {
                    2.0 * he.x + (he.y - local.y)
                } else if (local.y + he.y).abs() < 1e-3 || local.y <= -he.y {
                    2.0 * he.x + 2.0 * he.y + (he.x - local.x)
                } else {
                    4.0 * he.x + 2.0 * he.y + (local.y + he.y)
                }
            }
            Collider::Ball(iso, b) => {
                let d: Vector2<f32> = p - Point2::from(iso.translation.vector);
                (d.y.atan2(d.x) + std::f32::consts::PI) * b.radius
            }
        }
    }
}

/// A static obstacle of the world.
#[derive(Debug, Clone)]
pub struct Obstacle {
    /// Material class.
    pub kind: ObstacleKind,
    /// Collider.
    pub collider: Collider,
    /// Height (m).
    pub height: f32,
    /// Look of its surfaces.
    pub appearance: Appearance,
    /// Where it came from in the scenario, e.g. `walls[3]`.
    pub label: String,
}
