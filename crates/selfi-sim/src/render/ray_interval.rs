//! Entry and exit distances of a ray through a convex collider.

use nalgebra::{Point2, Vector2};

use crate::world::Collider;

/// The interval `(t_in, t_out)` (m) along the ray `origin + t * dir`, `dir`
/// a unit vector, inside `collider`; `t_in` is clamped to 0 when the origin
/// is inside. `None` when the ray misses or the shape lies behind.
pub(crate) fn ray_interval(
    collider: &Collider,
    origin: Point2<f32>,
    dir: Vector2<f32>,
) -> Option<(f32, f32)> {
    match collider {
        Collider::Ball(iso, ball) => ray_circle(
            origin,
            dir,
            Point2::from(iso.translation.vector),
            ball.radius,
        ),
        Collider::Cuboid(iso, cuboid) => {
            let o = iso.inverse_transform_point(&origin);
            let d = iso.inverse_transform_vector(&dir);
            let he = cuboid.half_extents;
            let mut t0 = f32::NEG_INFINITY;
            let mut t1 = f32::INFINITY;
            for k in 0..2 {
                if d[k].abs() < 1e-9 {
                    if o[k].abs() > he[k] {
                        return None;
                    }
                } else {
                    let inv = 1.0 / d[k];
                    let a = (-he[k] - o[k]) * inv;
                    let b = (he[k] - o[k]) * inv;
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                }
            }
            (t1 >= t0.max(0.0)).then(|| (t0.max(0.0), t1))
        }
    }
}

/// Interval of the ray `origin + t * dir` (unit `dir`) inside the disc of
/// `center` and `radius`, as [`ray_interval`].
pub(crate) fn ray_circle(
    origin: Point2<f32>,
    dir: Vector2<f32>,
    center: Point2<f32>,
    radius: f32,
) -> Option<(f32, f32)> {
    let oc = center - origin;
    let along = oc.dot(&dir);
    let lateral_sq = oc.norm_squared() - along * along;
    let r2 = radius * radius;
    if lateral_sq > r2 {
        return None;
    }
    let half = (r2 - lateral_sq).sqrt();
    let t1 = along + half;
    (t1 >= 0.0).then(|| ((along - half).max(0.0), t1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use parry2d::math::{Isometry, Vector};
    use parry2d::shape::{Ball, Cuboid};
    use proptest::prelude::*;

    #[test]
    fn box_interval_matches_geometry() {
        let c = Collider::Cuboid(
            Isometry::new(Vector::new(5.0, 0.0), 0.0),
            Cuboid::new(Vector::new(1.0, 2.0)),
        );
        let (a, b) = ray_interval(&c, Point2::origin(), Vector2::x()).unwrap();
        assert_relative_eq!(a, 4.0, epsilon = 1e-5);
        assert_relative_eq!(b, 6.0, epsilon = 1e-5);
        assert!(ray_interval(&c, Point2::origin(), -Vector2::x()).is_none());
        assert!(ray_interval(&c, Point2::new(0.0, 3.0), Vector2::x()).is_none());
    }

    #[test]
    fn ball_interval_matches_geometry() {
        let c = Collider::Ball(Isometry::translation(0.0, 3.0), Ball::new(0.5));
        let (a, b) = ray_interval(&c, Point2::origin(), Vector2::y()).unwrap();
        assert_relative_eq!(a, 2.5, epsilon = 1e-5);
        assert_relative_eq!(b, 3.5, epsilon = 1e-5);
    }

    proptest! {
        #[test]
        fn entry_agrees_with_parry(x in -5.0f32..5.0, y in -5.0f32..5.0, angle in -3.1f32..3.1,
                                   hx in 0.05f32..2.0, hy in 0.05f32..2.0, ray_angle in -3.1f32..3.1) {
            let c = Collider::Cuboid(Isometry::new(Vector::new(x, y), angle), Cuboid::new(Vector::new(hx, hy)));
            let origin = Point2::new(0.0, 0.0);
            prop_assume!(c.distance(&origin) > 0.01);
            let dir = Vector2::new(ray_angle.cos(), ray_angle.sin());
            let ray = parry2d::query::Ray::new(origin, dir);
            let ours = ray_interval(&c, origin, dir).map(|(a, _)| a);
            let theirs = c.cast_ray(&ray, 100.0);
            match (ours, theirs) {
                (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-3, "{a} vs {b}"),
                (None, None) => {}
                (a, b) => prop_assert!(false, "ours {a:?} parry {b:?}"),
            }
        }
    }
}
