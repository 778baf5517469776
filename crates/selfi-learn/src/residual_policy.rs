//! Residual policies (Residual RL, SPEC S9.4–5; Johannink et al. 2019): the
//! executed action is a frozen base policy's action plus a learned
//! single-step residual,
//!
//! ```text
//! a = clip(pi_base(s)_0 + pi_RL(s), low_base, high_base)
//! ```
//!
//! where `pi_base(s)_0` is the first action of the base's output (the
//! pose-only or SACSoN sequence policy executes only its first action, as
//! every policy here does) and the clip is to the base's action bounds (the
//! robot's). The residual actor's own bounds are symmetric about zero
//! ([`residual_bounds`]), so a residual whose output layer is near zero
//! leaves the base's action unchanged.
//!
//! A residual policy is an ordinary [`crate::Policy`] whose
//! [`crate::PolicyConfig::base`] is set: encoder, residual actor (`actor.*`)
//! and the frozen base actor (`base.*`). The learner only ever trains and
//! publishes the residual actor; the base ships once with the encoder.

use burn::tensor::{Device, Tensor, TensorData};
use selfi_core::ActionBounds;

use crate::actor::Actor;

/// The residual actor's bounds for a base with `base` bounds: `v` within
/// `±(v_max - v_min)` and `omega` within `±2 omega_max`, so that from any
/// base action the residual reaches every executable action.
pub fn residual_bounds(base: ActionBounds) -> ActionBounds {
    let span = base.v_max - base.v_min;
    ActionBounds {
        v_min: -span,
        v_max: span,
        omega_max: 2.0 * base.omega_max,
    }
}

/// `clip(base_first + residual, low, high)` per component.
///
/// # Shapes
///
/// - `base_first`: `[B, 1, 2]` (the base's first action)
/// - `residual`: `[B, 1, 2]`
/// - output: `[B, 1, 2]`
pub fn residual_action(
    base_first: Tensor<3>,
    residual: Tensor<3>,
    low: [f32; 2],
    high: [f32; 2],
) -> Tensor<3> {
    debug_assert_eq!(base_first.dims(), residual.dims(), "residual shapes");
    let device: Device = residual.device();
    let [b, t, _] = residual.dims();
    let lo = Tensor::<3>::from_data(TensorData::new(low.to_vec(), [1, 1, 2]), &device);
    let hi = Tensor::<3>::from_data(TensorData::new(high.to_vec(), [1, 1, 2]), &device);
    (base_first + residual)
        .max_pair(lo.expand([b, t, 2]))
        .min_pair(hi.expand([b, t, 2]))
}

/// The first action of `base`'s output, `[B, 1, 2]`, detached (the base is frozen).
pub fn base_first_action(
    base: &Actor,
    feature: Tensor<2>,
    previous_action: Tensor<2>,
    robot_radius: Tensor<2>,
) -> Tensor<3> {
    let plan = base.forward(feature, previous_action, robot_radius);
    let [b, _, _] = plan.dims();
    plan.slice([0..b, 0..1, 0..2]).detach()
}

/// What a policy outputs for a feature: `actor`'s actions, or with a
/// residual `base`, [`residual_action`] of the base's first action and
/// `actor`'s (bounds: the base's). Both networks on the device of the inputs.
///
/// # Shapes
///
/// - `feature`: `[B, F]`, `previous_action`: `[B, 2]`, `robot_radius`: `[B, 1]`
/// - output: `[B, T, 2]` (`T = 1` with a base)
pub fn policy_actions(
    actor: &Actor,
    base: Option<&Actor>,
    feature: Tensor<2>,
    previous_action: Tensor<2>,
    robot_radius: Tensor<2>,
) -> Tensor<3> {
    match base {
        None => actor.forward(feature, previous_action, robot_radius),
        Some(base) => {
            let first = base_first_action(
                base,
                feature.clone(),
                previous_action.clone(),
                robot_radius.clone(),
            );
            let residual = actor.forward(feature, previous_action, robot_radius);
            residual_action(first, residual, base.low, base.high)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::cpu_device;

    #[test]
    fn the_sum_is_clipped_to_the_base_bounds() {
        let d = cpu_device();
        let t = |v: Vec<f32>| Tensor::<3>::from_data(TensorData::new(v, [2, 1, 2]), &d);
        let a = residual_action(
            t(vec![0.4, 0.9, 0.1, -0.5]),
            t(vec![0.3, 0.3, -0.05, 0.2]),
            [0.0, -1.0],
            [0.5, 1.0],
        );
        let got = a.try_into_vec_as::<f32>().unwrap();
        let want = [0.5, 1.0, 0.05, -0.3];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{got:?}");
        }
        let r = residual_bounds(ActionBounds::default());
        assert_eq!((r.v_min, r.v_max, r.omega_max), (-0.5, 0.5, 2.0));
    }
}
