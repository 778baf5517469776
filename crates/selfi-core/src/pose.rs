//! SE(2) poses, as nalgebra isometries.
//!
//! A pose maps points from its local frame to the parent frame:
//! `p_parent = T * p_local`. Composition is `T_a_c = T_a_b * T_b_c`.

use nalgebra::{Isometry2, Vector2};

/// A rigid SE(2) transform (translation in m, rotation in rad).
pub type Pose2 = Isometry2<f32>;

/// Build a pose from `x`, `y` (m) and heading `theta` (rad).
pub fn pose_from_xyt(x: f32, y: f32, theta: f32) -> Pose2 {
    Isometry2::new(Vector2::new(x, y), theta)
}

/// Heading of a pose (rad, in `(-pi, pi]`).
pub fn pose_theta(p: &Pose2) -> f32 {
    p.rotation.angle()
}

/// `(x, y, theta)` of a pose.
pub fn pose_xyt(p: &Pose2) -> [f32; 3] {
    [p.translation.x, p.translation.y, p.rotation.angle()]
}

/// Pose of `target` expressed in the frame of `base`: `base^{-1} * target`.
pub fn relative_pose(base: &Pose2, target: &Pose2) -> Pose2 {
    base.inv_mul(target)
}

/// Wrap an angle to `(-pi, pi]`.
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut r = (a + std::f32::consts::PI).rem_euclid(two_pi) - std::f32::consts::PI;
    if r <= -std::f32::consts::PI {
        r += two_pi;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn arb_pose() -> impl Strategy<Value = Pose2> {
        (-50.0f32..50.0, -50.0f32..50.0, -3.1f32..3.1).prop_map(|(x, y, t)| pose_from_xyt(x, y, t))
    }

    proptest! {
        #[test]
        fn composition_is_associative(a in arb_pose(), b in arb_pose(), c in arb_pose()) {
            let l = (a * b) * c;
            let r = a * (b * c);
            prop_assert!((l.translation.vector - r.translation.vector).norm() < 1e-2);
            prop_assert!(wrap_angle(l.rotation.angle() - r.rotation.angle()).abs() < 1e-4);
        }

        #[test]
        fn inverse_composes_to_identity(a in arb_pose()) {
            let i = a * a.inverse();
            prop_assert!(i.translation.vector.norm() < 1e-3);
            prop_assert!(i.rotation.angle().abs() < 1e-5);
        }

        #[test]
        fn relative_pose_recovers_target(a in arb_pose(), b in arb_pose()) {
            let rel = relative_pose(&a, &b);
            let back = a * rel;
            prop_assert!((back.translation.vector - b.translation.vector).norm() < 1e-2);
        }

        #[test]
        fn wrap_angle_in_range(a in -100.0f32..100.0) {
            let w = wrap_angle(a);
            prop_assert!(w > -std::f32::consts::PI - 1e-6 && w <= std::f32::consts::PI + 1e-6);
            prop_assert!((w.sin() - a.sin()).abs() < 1e-3 && (w.cos() - a.cos()).abs() < 1e-3);
        }
    }

    #[test]
    fn xyt_round_trip() {
        let p = pose_from_xyt(1.0, -2.0, 0.5);
        let [x, y, t] = pose_xyt(&p);
        assert_relative_eq!(x, 1.0);
        assert_relative_eq!(y, -2.0);
        assert_relative_eq!(t, 0.5, epsilon = 1e-6);
    }
}
