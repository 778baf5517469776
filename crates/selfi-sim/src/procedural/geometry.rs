//! Distances, path lengths and colliders of footprints.

use nalgebra::{Point2, Vector2};
use parry2d::math::Isometry;
use parry2d::query;
use parry2d::shape::{Segment, Shape};

use crate::scenario::ShapeSpec;
use crate::world::{Collider, shifted_collider_of};

/// A 2D point `[x, y]` in metres.
pub(super) type Xy = [f32; 2];

pub(super) fn dist(a: Xy, b: Xy) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

pub(super) fn path_length(path: &[Xy]) -> f32 {
    path.windows(2).map(|w| dist(w[0], w[1])).sum()
}

/// Arc length of the point of `path` closest to `q`.
pub(super) fn project_on_path(path: &[Xy], q: Xy) -> f32 {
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
pub(super) fn extent(shape: &ShapeSpec) -> f32 {
    match *shape {
        ShapeSpec::Circle { radius, .. } => radius,
        ShapeSpec::Box { size, .. } => 0.5 * size[0].hypot(size[1]),
    }
}

pub(super) fn collider_of(shape: &ShapeSpec) -> Collider {
    shifted_collider_of(shape, Vector2::zeros())
}

pub(super) fn parts(c: &Collider) -> (&Isometry<f32>, &dyn Shape) {
    match c {
        Collider::Cuboid(iso, s) => (iso, s),
        Collider::Ball(iso, s) => (iso, s),
    }
}

pub(super) fn collider_distance(a: &Collider, b: &Collider) -> f32 {
    let (ia, sa) = parts(a);
    let (ib, sb) = parts(b);
    query::distance(ia, sa, ib, sb).unwrap_or(f32::INFINITY)
}

pub(super) fn segment_collider_distance(seg: &Segment, c: &Collider) -> f32 {
    let (iso, shape) = parts(c);
    query::distance(&Isometry::identity(), seg, iso, shape).unwrap_or(f32::INFINITY)
}

/// Distance from a collider to a polyline (m).
pub(super) fn polyline_distance(c: &Collider, path: &[Xy]) -> f32 {
    path.windows(2)
        .map(|w| {
            segment_collider_distance(&Segment::new(Point2::from(w[0]), Point2::from(w[1])), c)
        })
        .fold(f32::INFINITY, f32::min)
}
