//! The ground-truth static geometry that the metrics and the shortest-path
//! planner need.
//!
//! The simulator's world implements this trait; a real deployment can
//! implement it from a floor plan. [`crate::PrimitiveMap`] is a small
//! implementation from circles, boxes, segments and mat polygons, used by the
//! tests and handy for hand-built scenes.

use nalgebra::Point2;

/// Static geometry of a building in the world frame (m).
pub trait StaticMap {
    /// Distance (m) from point `p` (the robot centre) to the nearest static
    /// obstacle surface: walls, glass walls, furniture, chairs and small
    /// objects (every static thing the robot can collide with; not mats and
    /// not pedestrians). Non-negative; `0` when `p` is inside an obstacle.
    fn distance_to_static(&self, p: Point2<f32>) -> f32;

    /// Whether `p` lies on an uneven-floor region (rubber mat).
    fn on_uneven_floor(&self, p: Point2<f32>) -> bool;

    /// Whether a disc of radius `clearance` (m) centred at `p` is free of
    /// static obstacles and inside [`StaticMap::bounds`].
    ///
    /// The default is `inside bounds && distance_to_static(p) >= clearance`.
    fn is_free(&self, p: Point2<f32>, clearance: f32) -> bool {
        let (lo, hi) = self.bounds();
        p.x >= lo.x
            && p.y >= lo.y
            && p.x <= hi.x
            && p.y <= hi.y
            && self.distance_to_static(p) >= clearance
    }

    /// Axis-aligned bounding box of the navigable area: `(min corner, max corner)` (m).
    fn bounds(&self) -> (Point2<f32>, Point2<f32>);
}

impl<T: StaticMap + ?Sized> StaticMap for &T {
    fn distance_to_static(&self, p: Point2<f32>) -> f32 {
        (**self).distance_to_static(p)
    }
    fn on_uneven_floor(&self, p: Point2<f32>) -> bool {
        (**self).on_uneven_floor(p)
    }
    fn is_free(&self, p: Point2<f32>, clearance: f32) -> bool {
        (**self).is_free(p, clearance)
    }
    fn bounds(&self) -> (Point2<f32>, Point2<f32>) {
        (**self).bounds()
    }
}
