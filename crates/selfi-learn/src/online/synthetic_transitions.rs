//! Synthetic transitions of realistic size, for benchmarks and tests: random
//! features, a plan within the default action bounds, a local goal ahead, a
//! point cloud of `P` points on two walls and `K` pedestrian tracks walking
//! towards the robot. Deterministic in the seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::constants::TRACK_LENGTH;
use selfi_data::{CLOUD_CAPACITY, TRACK_CAPACITY};

use crate::objective::ObjectiveSample;
use crate::online::transition::{Transition, TransitionSource};

/// How big J's inputs are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyntheticShape {
    /// Feature width `F` (the encoder's output).
    pub feature_dim: usize,
    /// Points in each cloud `P`.
    pub points: usize,
    /// Tracked pedestrians `K`.
    pub pedestrians: usize,
}

impl SyntheticShape {
    /// The dataset's capacities (a full live cloud of
    /// [`CLOUD_CAPACITY`] = 256 points, [`TRACK_CAPACITY`] = 8 tracks) on
    /// `feature_dim` features: the worst case a real batch reaches.
    pub fn dataset(feature_dim: usize) -> Self {
        Self {
            feature_dim,
            points: CLOUD_CAPACITY,
            pedestrians: TRACK_CAPACITY,
        }
    }
}

/// `count` transitions of `shape` from `seed` (see the module docs), every
/// one `source` and non-terminal.
pub fn synthetic_transitions(
    count: usize,
    shape: SyntheticShape,
    source: TransitionSource,
    seed: u64,
) -> Vec<Transition> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|i| {
            let mut unit = |lo: f32, hi: f32| rng.random_range(lo..hi);
            let features = (0..shape.feature_dim).map(|_| unit(-1.0, 1.0)).collect();
            let next_features = (0..shape.feature_dim).map(|_| unit(-1.0, 1.0)).collect();
            let plan = std::array::from_fn(|_| [unit(0.0, 0.5), unit(-1.0, 1.0)]);
            let prev_action = [unit(0.0, 0.5), unit(-1.0, 1.0)];
            let goal_pose = [unit(1.0, 4.0), unit(-1.5, 1.5), unit(-1.0, 1.0)];
            let offset = unit(-0.3, 0.3);
            let point_cloud = (0..shape.points)
                .map(|k| {
                    let x = -2.0 + 8.0 * (k / 2) as f32 / (shape.points / 2).max(1) as f32;
                    let y = if k % 2 == 0 { 1.5 } else { -1.5 } + offset;
                    [x, y]
                })
                .collect();
            let pedestrians = (0..shape.pedestrians)
                .map(|_| {
                    let (x0, y0) = (unit(1.0, 6.0), unit(-1.2, 1.2));
                    let v = unit(0.5, 1.4);
                    std::array::from_fn(|s| {
                        let back = (TRACK_LENGTH - 1 - s) as f32 / 3.0;
                        [x0 + v * back, y0]
                    })
                })
                .collect();
            let robot_past = std::array::from_fn(|s| {
                let back = (TRACK_LENGTH - 1 - s) as f32 / 3.0;
                [-0.3 * back, 0.0, 0.0]
            });
            Transition {
                robot_id: 0,
                episode: 0,
                step: i as u64,
                features,
                next_features,
                prev_action,
                plan,
                reward: unit(-0.4, 0.5),
                terminated: false,
                truncated: false,
                intervention: false,
                objective: ObjectiveSample {
                    goal_pose,
                    point_cloud,
                    pedestrians,
                    robot_past,
                    prev_action,
                },
                source,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use selfi_core::constants::HORIZON;

    #[test]
    fn shapes_and_determinism() {
        let shape = SyntheticShape::dataset(32);
        let a = synthetic_transitions(3, shape, TransitionSource::Online, 5);
        let b = synthetic_transitions(3, shape, TransitionSource::Online, 5);
        assert_eq!(a, b);
        assert_ne!(
            a,
            synthetic_transitions(3, shape, TransitionSource::Online, 6)
        );
        assert_eq!(a[0].features.len(), 32);
        assert_eq!(a[0].objective.point_cloud.len(), 256);
        assert_eq!(a[0].objective.pedestrians.len(), 8);
        assert_eq!(a[0].plan.len(), HORIZON);
        assert!(
            a.iter()
                .all(|t| t.plan.iter().all(|p| (0.0..=0.5).contains(&p[0])))
        );
    }
}
