//! Route geometry shared by the scenario and procedural-building tests.

use nalgebra::{Point2, Vector2};
use selfi_sim::scenario::ShapeSpec;

/// Clearance the route keeps from walls, glass and furniture (m): robot radius 0.3 m plus margin.
pub const ROUTE_CLEARANCE: f32 = 0.45;
/// Clearance the route keeps from the always-present chairs (m).
pub const CHAIR_CLEARANCE: f32 = 0.35;
/// Clearance pedestrian routes keep from static geometry and chairs (m).
pub const PEDESTRIAN_CLEARANCE: f32 = 0.3;

/// A scenario point as a nalgebra point.
pub fn p(xy: [f32; 2]) -> Point2<f32> {
    Point2::new(xy[0], xy[1])
}

/// Points every `step` metres along a polyline, both ends included.
pub fn samples(path: &[[f32; 2]], step: f32) -> Vec<Point2<f32>> {
    let mut out = Vec::new();
    for w in path.windows(2) {
        let (a, b) = (p(w[0]), p(w[1]));
        let n = ((b - a).norm() / step).ceil().max(1.0) as usize;
        for i in 0..n {
            out.push(a + (b - a) * (i as f32 / n as f32));
        }
    }
    out.push(p(*path.last().expect("non-empty path")));
    out
}

/// Distance from `q` to a polyline, the arc length of the closest point and
/// the unit direction of the polyline there.
pub fn project_on_path(path: &[[f32; 2]], q: Point2<f32>) -> (f32, f32, Vector2<f32>) {
    let mut best = (f32::INFINITY, 0.0, Vector2::x());
    let mut s0 = 0.0;
    for w in path.windows(2) {
        let (a, b) = (p(w[0]), p(w[1]));
        let ab = b - a;
        let len = ab.norm();
        let t = ((q - a).dot(&ab) / (len * len)).clamp(0.0, 1.0);
        let d = (q - (a + ab * t)).norm();
        if d < best.0 {
            best = (d, s0 + t * len, ab / len);
        }
        s0 += len;
    }
    best
}

/// Radius of a disc that contains the footprint, around its centre (m).
pub fn extent(shape: &ShapeSpec) -> f32 {
    match *shape {
        ShapeSpec::Circle { radius, .. } => radius,
        ShapeSpec::Box { size, .. } => 0.5 * size[0].hypot(size[1]),
    }
}
