//! TD3's target policy smoothing (Fujimoto et al. 2018, "Addressing Function
//! Approximation Error in Actor-Critic Methods", Eqn. 14):
//!
//! ```text
//! a' = clip(pi'(s') + clip(eps, -c, c), low, high),   eps ~ N(0, sigma^2)
//! ```
//!
//! drawn independently for every action component of every step of the
//! plan. `sigma` and `c` are fractions of each component's half range
//! (`(high - low) / 2`: 0.25 m/s for `v`, 1 rad/s for `omega` with the
//! default bounds), so one setting fits both components.
//!
//! Shared by every TD3-style online method (SELFI, TD3, FastRLAP, Residual RL).
//! `pretrain::td3bc_trainer` has a private copy of the same two helpers.

use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A standard normal draw (Box-Muller, one draw per two uniforms).
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// `count` actions' worth of clipped smoothing noise, `[count, 2]` row-major:
/// `clip(N(0, std^2), -clip, clip) * half_range[k]` for component `k`.
///
/// Every value satisfies `|noise[2 i + k]| <= clip * (high[k] - low[k]) / 2`.
pub fn smoothing_noise(
    rng: &mut ChaCha8Rng,
    count: usize,
    low: [f32; 2],
    high: [f32; 2],
    std: f32,
    clip: f32,
) -> Vec<f32> {
    let half = [0.5 * (high[0] - low[0]), 0.5 * (high[1] - low[1])];
    (0..count)
        .flat_map(|_| [0usize, 1])
        .map(|k| (standard_normal(rng) * std).clamp(-clip, clip) * half[k])
        .collect()
}

/// Clamps `[B, T, 2]` actions to `[low, high]` per component.
///
/// # Shapes
///
/// - `actions`: `[B, T, 2]`; output: the same
pub fn clamp_actions(actions: Tensor<3>, low: [f32; 2], high: [f32; 2]) -> Tensor<3> {
    let device = actions.device();
    let lo = Tensor::<3>::from_data(TensorData::new(low.to_vec(), [1, 1, 2]), &device);
    let hi = Tensor::<3>::from_data(TensorData::new(high.to_vec(), [1, 1, 2]), &device);
    let [b, t, _] = actions.dims();
    actions
        .max_pair(lo.expand([b, t, 2]))
        .min_pair(hi.expand([b, t, 2]))
}

/// The smoothed target action `clip(pi'(s') + clip(eps, -c, c), low, high)`
/// for a batch of target-policy outputs, noise drawn from `rng` in row-major
/// order (sample, step, component).
///
/// # Shapes
///
/// - `target_actions`: `[B, T, 2]` (`pi'(s')`); output: the same
pub fn smoothed_target_actions(
    target_actions: Tensor<3>,
    rng: &mut ChaCha8Rng,
    low: [f32; 2],
    high: [f32; 2],
    std: f32,
    clip: f32,
) -> Tensor<3> {
    let [b, t, two] = target_actions.dims();
    debug_assert_eq!(two, 2, "actions are (v, omega)");
    let device: Device = target_actions.device();
    let noise = smoothing_noise(rng, b * t, low, high, std, clip);
    let noise = Tensor::<3>::from_data(TensorData::new(noise, [b, t, 2]), &device);
    clamp_actions(target_actions + noise, low, high)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn noise_is_clipped_per_component_and_reaches_the_clip() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (low, high) = ([0.0, -1.0], [0.5, 1.0]);
        // std 2 with clip 0.5: most draws are clipped.
        let noise = smoothing_noise(&mut rng, 500, low, high, 2.0, 0.5);
        let bound = [0.5 * 0.25, 0.5 * 1.0];
        for (i, n) in noise.iter().enumerate() {
            assert!(n.abs() <= bound[i % 2] + 1e-7, "{i}: {n}");
        }
        let at_clip = noise
            .iter()
            .enumerate()
            .filter(|(i, n)| (n.abs() - bound[i % 2]).abs() < 1e-7)
            .count();
        assert!(at_clip > 400, "{at_clip} of 1000 at the clip");
        assert!(noise.iter().any(|n| *n > 0.0) && noise.iter().any(|n| *n < 0.0));
    }

    #[test]
    fn standard_normal_has_unit_moments() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let x: Vec<f32> = (0..20_000).map(|_| standard_normal(&mut rng)).collect();
        let mean = x.iter().sum::<f32>() / x.len() as f32;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / x.len() as f32;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }

    #[test]
    fn clamp_keeps_actions_within_the_bounds() {
        let device = crate::backend::cpu_device();
        let a = Tensor::<3>::from_data(
            TensorData::new(vec![-1.0, 3.0, 0.2, -0.4, 0.9, -2.0], [1, 3, 2]),
            &device,
        );
        let c = clamp_actions(a, [0.0, -1.0], [0.5, 1.0])
            .try_into_vec_as::<f32>()
            .unwrap();
        assert_eq!(c, vec![0.0, 1.0, 0.2, -0.4, 0.5, -1.0]);
    }
}
