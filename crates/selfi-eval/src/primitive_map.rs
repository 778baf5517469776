//! A [`StaticMap`] made of explicit primitives: walls, glass walls, circles,
//! boxes and mat polygons.
//!
//! Used by the tests of this crate and for hand-built scenes; the simulator's
//! world is the production implementation of [`StaticMap`].

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::StaticMap;
use crate::geometry::{Circle, OrientedBox, Polygon, Segment};

/// What a solid obstacle is (for drawing; every kind collides).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    /// Furniture 0.4–1.0 m high (tables, shelves).
    Furniture,
    /// Thin-legged chair.
    Chair,
    /// Small object (0.05–0.35 m high), from the training set.
    SmallObject,
    /// Small object from the disjoint "unseen" evaluation set.
    UnseenObject,
}

/// A solid obstacle shape.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectShape {
    /// A disc.
    Circle(Circle),
    /// A rotated rectangle.
    Box(OrientedBox),
}

impl ObjectShape {
    /// Distance (m) from `p` to the surface; `0` inside.
    pub fn distance(&self, p: Point2<f32>) -> f32 {
        match self {
            ObjectShape::Circle(c) => c.distance(p),
            ObjectShape::Box(b) => b.distance(p),
        }
    }
}

/// A solid obstacle: a shape and its kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Object {
    /// Geometry.
    pub shape: ObjectShape,
    /// Kind (drawing colour).
    pub kind: ObjectKind,
}

/// Static geometry from explicit primitives (world frame, m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveMap {
    /// Minimum corner of the navigable area (m).
    pub min: Point2<f32>,
    /// Maximum corner of the navigable area (m).
    pub max: Point2<f32>,
    /// Opaque walls (zero thickness).
    pub walls: Vec<Segment>,
    /// Glass walls (zero thickness; collide like walls).
    pub glass: Vec<Segment>,
    /// Furniture, chairs and small objects.
    pub objects: Vec<Object>,
    /// Uneven-floor regions (do not collide).
    pub mats: Vec<Polygon>,
}

impl PrimitiveMap {
    /// An empty area between `min` and `max` (m), without walls.
    pub fn new(min: Point2<f32>, max: Point2<f32>) -> Self {
        Self {
            min,
            max,
            walls: Vec::new(),
            glass: Vec::new(),
            objects: Vec::new(),
            mats: Vec::new(),
        }
    }

    /// Add the four walls of the bounding box.
    pub fn with_boundary_walls(mut self) -> Self {
        let (lo, hi) = (self.min, self.max);
        let c = [lo, Point2::new(hi.x, lo.y), hi, Point2::new(lo.x, hi.y)];
        for i in 0..4 {
            self.walls.push(Segment::new(c[i], c[(i + 1) % 4]));
        }
        self
    }

    /// Add a wall from `a` to `b`.
    pub fn with_wall(mut self, a: Point2<f32>, b: Point2<f32>) -> Self {
        self.walls.push(Segment::new(a, b));
        self
    }

    /// Add a glass wall from `a` to `b`.
    pub fn with_glass(mut self, a: Point2<f32>, b: Point2<f32>) -> Self {
        self.glass.push(Segment::new(a, b));
        self
    }

    /// Add a disc of radius `radius` (m) at `centre`.
    pub fn with_circle(mut self, centre: Point2<f32>, radius: f32, kind: ObjectKind) -> Self {
        self.objects.push(Object {
            shape: ObjectShape::Circle(Circle { centre, radius }),
            kind,
        });
        self
    }

    /// Add a box of half extents `half_extents` (m) rotated by `angle` (rad).
    pub fn with_box(
        mut self,
        centre: Point2<f32>,
        half_extents: Vector2<f32>,
        angle: f32,
        kind: ObjectKind,
    ) -> Self {
        self.objects.push(Object {
            shape: ObjectShape::Box(OrientedBox {
                centre,
                half_extents,
                angle,
            }),
            kind,
        });
        self
    }

    /// Add an uneven-floor polygon.
    pub fn with_mat(mut self, mat: Polygon) -> Self {
        self.mats.push(mat);
        self
    }
}

impl StaticMap for PrimitiveMap {
    fn distance_to_static(&self, p: Point2<f32>) -> f32 {
        let segments = self.walls.iter().chain(&self.glass).map(|s| s.distance(p));
        let objects = self.objects.iter().map(|o| o.shape.distance(p));
        segments.chain(objects).fold(f32::INFINITY, f32::min)
    }

    fn on_uneven_floor(&self, p: Point2<f32>) -> bool {
        self.mats.iter().any(|m| m.contains(p))
    }

    fn bounds(&self) -> (Point2<f32>, Point2<f32>) {
        (self.min, self.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn room() -> PrimitiveMap {
        PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(10.0, 4.0))
            .with_boundary_walls()
            .with_glass(Point2::new(5.0, 0.0), Point2::new(5.0, 1.0))
            .with_circle(Point2::new(8.0, 2.0), 0.25, ObjectKind::SmallObject)
            .with_mat(Polygon::rectangle(
                Point2::new(1.0, 1.0),
                Point2::new(2.0, 3.0),
            ))
    }

    #[test]
    fn distance_takes_nearest_of_walls_glass_and_objects() {
        let m = room();
        assert_relative_eq!(m.distance_to_static(Point2::new(2.0, 2.0)), 2.0);
        // Glass tip at (5, 1): 0.5 m above it.
        assert_relative_eq!(m.distance_to_static(Point2::new(5.0, 1.5)), 0.5);
        // Object surface: 1.0 - 0.25 from its centre.
        assert_relative_eq!(m.distance_to_static(Point2::new(7.0, 2.0)), 0.75);
    }

    #[test]
    fn free_respects_clearance_and_bounds() {
        let m = room();
        assert!(m.is_free(Point2::new(2.0, 2.0), 0.3));
        assert!(!m.is_free(Point2::new(7.0, 2.0), 0.8));
        assert!(!m.is_free(Point2::new(-1.0, 2.0), 0.0));
    }

    #[test]
    fn mats_are_uneven_but_not_obstacles() {
        let m = room();
        assert!(m.on_uneven_floor(Point2::new(1.5, 2.0)));
        assert!(!m.on_uneven_floor(Point2::new(2.5, 2.0)));
        assert_relative_eq!(m.distance_to_static(Point2::new(1.5, 2.0)), 1.5);
    }
}
