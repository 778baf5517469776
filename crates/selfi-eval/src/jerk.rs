//! Robot jerk from the measured body velocity (S10.2).
//!
//! Definition: with `v_k` the measured linear velocity of record `k`
//! (`velocity.v`, m/s) and `dt` the control period, the acceleration is the
//! backward difference `a_k = (v_k - v_{k-1}) / dt` and the jerk
//! `j_k = (a_k - a_{k-1}) / dt = (v_k - 2 v_{k-1} + v_{k-2}) / dt^2` (m/s^3).
//! The same on `velocity.omega` gives the angular jerk (rad/s^3). Samples
//! exist from the third record of the run on (no velocity is assumed before
//! the first record). The jerk of a lap is the root mean square of the
//! samples of the records in that lap: `sqrt(mean(j_k^2))`; `None` when the
//! lap has no sample.

use selfi_core::Action;

/// Jerk of one record: `(linear m/s^3, angular rad/s^3)`.
pub type JerkSample = (f32, f32);

/// Jerk per record from the measured velocities; `None` for the first two.
pub fn jerk_series(velocities: &[Action], dt: f32) -> Vec<Option<JerkSample>> {
    let inv_dt2 = 1.0 / (dt * dt);
    (0..velocities.len())
        .map(|k| {
            (k >= 2).then(|| {
                let (a, b, c) = (velocities[k], velocities[k - 1], velocities[k - 2]);
                (
                    (a.v - 2.0 * b.v + c.v) * inv_dt2,
                    (a.omega - 2.0 * b.omega + c.omega) * inv_dt2,
                )
            })
        })
        .collect()
}

/// Root mean square of `values`; `None` when empty.
pub fn rms(values: impl IntoIterator<Item = f32>) -> Option<f32> {
    let (sum, n) = values.into_iter().fold((0.0f64, 0usize), |(s, n), x| {
        (s + f64::from(x) * f64::from(x), n + 1)
    });
    (n > 0).then(|| (sum / n as f64).sqrt() as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn constant_jerk_of_a_quadratic_velocity_profile() {
        // v(t) = 0.5 c t^2 has jerk c exactly under second differences.
        let dt = 1.0 / 3.0;
        let c = 0.3;
        let v: Vec<Action> = (0..10)
            .map(|k| Action::new(0.5 * c * (k as f32 * dt).powi(2), 0.0))
            .collect();
        let j = jerk_series(&v, dt);
        assert!(j[0].is_none() && j[1].is_none());
        for s in j.iter().skip(2) {
            assert_relative_eq!(s.unwrap().0, c, epsilon = 1e-4);
        }
        assert_relative_eq!(
            rms(j.iter().flatten().map(|s| s.0)).unwrap(),
            c,
            epsilon = 1e-4
        );
    }

    #[test]
    fn angular_impulse_by_hand() {
        // omega = 0, 0, 1, 0, 0 at dt = 1/3: second differences 1, -2, 1 times 9.
        let v: Vec<Action> = [0.0, 0.0, 1.0, 0.0, 0.0]
            .iter()
            .map(|&w| Action::new(0.0, w))
            .collect();
        let j: Vec<f32> = jerk_series(&v, 1.0 / 3.0)
            .into_iter()
            .flatten()
            .map(|s| s.1)
            .collect();
        assert_eq!(j.len(), 3);
        assert_relative_eq!(j[0], 9.0, epsilon = 1e-4);
        assert_relative_eq!(j[1], -18.0, epsilon = 1e-4);
        assert_relative_eq!(j[2], 9.0, epsilon = 1e-4);
        // sqrt((81 + 324 + 81) / 3) = sqrt(162).
        assert_relative_eq!(rms(j).unwrap(), 162f32.sqrt(), epsilon = 1e-3);
        assert_eq!(rms(std::iter::empty()), None);
    }
}
