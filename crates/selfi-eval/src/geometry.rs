//! Small 2D primitives with point distance and containment (m), shared by
//! [`crate::PrimitiveMap`] and the figures' [`crate::figures::MapDrawing`].

use nalgebra::{Point2, Rotation2, Vector2};
use serde::{Deserialize, Serialize};

/// A line segment from `a` to `b` (m): a wall or a glass wall of zero thickness.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// First end point (m).
    pub a: Point2<f32>,
    /// Second end point (m).
    pub b: Point2<f32>,
}

impl Segment {
    /// Segment from `a` to `b`.
    pub fn new(a: Point2<f32>, b: Point2<f32>) -> Self {
        Self { a, b }
    }

    /// Euclidean distance (m) from `p` to the closest point of the segment.
    pub fn distance(&self, p: Point2<f32>) -> f32 {
        (p - self.closest_point(p)).norm()
    }

    /// Closest point of the segment to `p`.
    pub fn closest_point(&self, p: Point2<f32>) -> Point2<f32> {
        let ab = self.b - self.a;
        let len2 = ab.norm_squared();
        if len2 <= f32::EPSILON {
            return self.a;
        }
        let t = ((p - self.a).dot(&ab) / len2).clamp(0.0, 1.0);
        self.a + ab * t
    }

    /// Length (m).
    pub fn length(&self) -> f32 {
        (self.b - self.a).norm()
    }
}

/// A disc (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    /// Centre (m).
    pub centre: Point2<f32>,
    /// Radius (m).
    pub radius: f32,
}

impl Circle {
    /// Distance (m) from `p` to the disc's surface; `0` inside.
    pub fn distance(&self, p: Point2<f32>) -> f32 {
        ((p - self.centre).norm() - self.radius).max(0.0)
    }
}

/// A rectangle of half extents `half_extents` rotated by `angle` about its centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrientedBox {
    /// Centre (m).
    pub centre: Point2<f32>,
    /// Half width along the box's local x and y axes (m).
    pub half_extents: Vector2<f32>,
    /// Rotation of the local x axis from the world x axis (rad, CCW).
    pub angle: f32,
}

impl OrientedBox {
    /// Distance (m) from `p` to the box's surface; `0` inside.
    pub fn distance(&self, p: Point2<f32>) -> f32 {
        let q = Rotation2::new(-self.angle) * (p - self.centre);
        let d = Vector2::new(
            (q.x.abs() - self.half_extents.x).max(0.0),
            (q.y.abs() - self.half_extents.y).max(0.0),
        );
        d.norm()
    }

    /// The four corners, counter-clockwise from `(-hx, -hy)`.
    pub fn corners(&self) -> [Point2<f32>; 4] {
        let r = Rotation2::new(self.angle);
        let (hx, hy) = (self.half_extents.x, self.half_extents.y);
        [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
            .map(|(x, y)| self.centre + r * Vector2::new(x, y))
    }
}

/// A simple polygon given by its vertices in order (either orientation, not closed explicitly).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Polygon {
    /// Vertices (m); the last connects back to the first.
    pub vertices: Vec<Point2<f32>>,
}

impl Polygon {
    /// Polygon from its vertices.
    pub fn new(vertices: Vec<Point2<f32>>) -> Self {
        Self { vertices }
    }

    /// Axis-aligned rectangle between two corners.
    pub fn rectangle(min: Point2<f32>, max: Point2<f32>) -> Self {
        Self::new(vec![
            min,
            Point2::new(max.x, min.y),
            max,
            Point2::new(min.x, max.y),
        ])
    }

    /// Whether `p` is inside (even-odd rule; points on an edge may go either way).
    pub fn contains(&self, p: Point2<f32>) -> bool {
        let v = &self.vertices;
        let n = v.len();
        if n < 3 {
            return false;
        }
        let mut inside = false;
        let mut j = n - 1;
        for i in 0..n {
            let (a, b) = (v[i], v[j]);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if p.x < x {
                    inside = !inside;
                }
            }
            j = i;
        }
        inside
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn segment_distance_to_interior_and_end() {
        let s = Segment::new(Point2::new(0.0, 0.0), Point2::new(4.0, 0.0));
        assert_relative_eq!(s.distance(Point2::new(2.0, 3.0)), 3.0);
        assert_relative_eq!(s.distance(Point2::new(7.0, 4.0)), 5.0);
    }

    #[test]
    fn circle_distance_is_zero_inside() {
        let c = Circle {
            centre: Point2::new(1.0, 1.0),
            radius: 0.5,
        };
        assert_relative_eq!(c.distance(Point2::new(4.0, 5.0)), 4.5);
        assert_eq!(c.distance(Point2::new(1.2, 1.0)), 0.0);
    }

    #[test]
    fn rotated_box_distance() {
        // A 2 x 1 box rotated by 90 degrees: it spans x in [-0.5, 0.5], y in [-1, 1].
        let b = OrientedBox {
            centre: Point2::origin(),
            half_extents: Vector2::new(1.0, 0.5),
            angle: std::f32::consts::FRAC_PI_2,
        };
        assert_relative_eq!(b.distance(Point2::new(2.5, 0.0)), 2.0, epsilon = 1e-5);
        assert_relative_eq!(b.distance(Point2::new(0.0, 3.0)), 2.0, epsilon = 1e-5);
        assert_eq!(b.distance(Point2::new(0.4, 0.9)), 0.0);
    }

    proptest::proptest! {
        #[test]
        fn segment_distance_is_at_most_the_end_point_distances(
            ax in -10.0f32..10.0, ay in -10.0f32..10.0, bx in -10.0f32..10.0, by in -10.0f32..10.0,
            px in -10.0f32..10.0, py in -10.0f32..10.0,
        ) {
            let s = Segment::new(Point2::new(ax, ay), Point2::new(bx, by));
            let p = Point2::new(px, py);
            let d = s.distance(p);
            proptest::prop_assert!(d >= 0.0);
            proptest::prop_assert!(d <= (p - s.a).norm() + 1e-4 && d <= (p - s.b).norm() + 1e-4);
        }

        #[test]
        fn box_distance_is_invariant_under_rotation_of_the_scene(
            px in -5.0f32..5.0, py in -5.0f32..5.0, angle in -3.0f32..3.0,
        ) {
            // Rotating the box and the query point together about the box centre changes nothing.
            let b0 = OrientedBox { centre: Point2::origin(), half_extents: Vector2::new(1.0, 0.4), angle: 0.0 };
            let b1 = OrientedBox { angle, ..b0 };
            let p = Point2::new(px, py);
            let q = Point2::from(Rotation2::new(angle) * p.coords);
            proptest::prop_assert!((b0.distance(p) - b1.distance(q)).abs() < 1e-4);
        }
    }

    #[test]
    fn polygon_contains() {
        let p = Polygon::rectangle(Point2::new(0.0, 0.0), Point2::new(2.0, 1.0));
        assert!(p.contains(Point2::new(1.0, 0.5)));
        assert!(!p.contains(Point2::new(2.5, 0.5)));
        assert!(!p.contains(Point2::new(1.0, -0.1)));
    }
}
