//! Hindsight-goal sampling (SPEC S7.2): which rows a batch is made of.
//!
//! An **anchor** is a row `t` with a full frame history `t-6..t` and at least
//! one admissible goal offset `k`: `min_steps <= k <= max_steps`, the row
//! `t + k` in the same trajectory ([`Segment`]: same episode, same odometry
//! session, consecutive steps), and its odometry position at least
//! `min_goal_distance` from that of `t`. A draw picks an anchor uniformly,
//! then `k` uniformly among its admissible offsets; the goal image is the
//! frame of `t + k`, the goal pose the odometry pose of `t + k` in the robot
//! frame of `t`.
//!
//! **Determinism**: the batch of optimiser step `s` depends only on
//! `(seed, s)` ([`step_rng`]), so a resumed run draws exactly the batches the
//! uninterrupted run would have drawn, without storing RNG state.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::observation_stack::PAST_FRAMES;
use crate::pretrain::loaded_dataset::{LoadedDataset, Segment};
use crate::pretrain::pretrain_config::HindsightConfig;
use crate::pretrain::pretrain_error::PretrainError;

/// Stream salt of the batch RNG (distinct from weight initialisation).
const BATCH_STREAM_SALT: u64 = 0x5e1f_1ba7_c4e5_0000;

/// The RNG of optimiser step `step` of a run seeded with `seed`: ChaCha8
/// seeded from `seed ^ salt`, stream `step`.
pub fn step_rng(seed: u64, step: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ BATCH_STREAM_SALT);
    rng.set_stream(step);
    rng
}

/// One drawn sample: the anchor row `t` and its goal row `t + k` (global indices).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HindsightPick {
    /// Row `t`.
    pub row: usize,
    /// Row `t + k`, same trajectory.
    pub goal_row: usize,
}

impl HindsightPick {
    /// The goal offset `k` (steps).
    pub fn offset(&self) -> usize {
        self.goal_row - self.row
    }
}

/// The anchors of a dataset and the goal-offset range.
#[derive(Debug, Clone)]
pub struct HindsightSampler {
    /// `(row, admissible offsets)` of each anchor: bit `k` set when `t + k`
    /// may be the goal.
    anchors: Vec<(usize, u64)>,
    config: HindsightConfig,
}

impl HindsightSampler {
    /// Indexes the anchors of `data`; `require_next` additionally asks for a
    /// non-truncated transition `t -> t+1` (TD3+BC; terminated rows stay,
    /// the trainer does not bootstrap from them).
    ///
    /// # Errors
    ///
    /// [`PretrainError::NotEnoughData`] when no trajectory is long enough
    /// (`6 + min_steps + 1` rows).
    pub fn new(
        data: &LoadedDataset,
        config: HindsightConfig,
        require_next: bool,
    ) -> Result<Self, PretrainError> {
        let min = config.min_steps as usize;
        let max = (config.max_steps as usize).min(63);
        let min_distance = config.min_goal_distance;
        let mut anchors = Vec::new();
        let mut short_goals = 0usize;
        for s in data.segments() {
            for i in PAST_FRAMES..s.len {
                let left = s.len - 1 - i;
                if left < min {
                    break;
                }
                let row = s.first + i;
                if require_next && truncated(data, row) {
                    continue;
                }
                let mut offsets = 0u64;
                for k in min..=left.min(max) {
                    let d = data.relative(row, row + k).translation.vector.norm();
                    if d >= min_distance {
                        offsets |= 1 << k;
                    }
                }
                if offsets == 0 {
                    short_goals += 1;
                } else {
                    anchors.push((row, offsets));
                }
            }
        }
        if anchors.is_empty() {
            return Err(PretrainError::NotEnoughData {
                dir: data.dir().to_path_buf(),
                reason: format!(
                    "no trajectory has the {} rows a sample needs ({PAST_FRAMES} past frames, the current one, a goal {min} steps and {min_distance} m ahead; {short_goals} rows have no goal that far); {} trajectories, the longest {} rows",
                    PAST_FRAMES + 1 + min,
                    data.segments().len(),
                    data.segments()
                        .iter()
                        .map(|s: &Segment| s.len)
                        .max()
                        .unwrap_or(0)
                ),
            });
        }
        Ok(Self { anchors, config })
    }

    /// Number of anchors (samples per epoch).
    pub fn anchors(&self) -> usize {
        self.anchors.len()
    }

    /// The goal-offset range.
    pub fn config(&self) -> HindsightConfig {
        self.config
    }

    /// Draws `batch` picks (with replacement) from `rng`.
    pub fn draw(&self, rng: &mut ChaCha8Rng, batch: usize) -> Vec<HindsightPick> {
        (0..batch)
            .map(|_| {
                let (row, offsets) = self.anchors[rng.random_range(0..self.anchors.len())];
                let k = nth_set_bit(offsets, rng.random_range(0..offsets.count_ones()));
                HindsightPick {
                    row,
                    goal_row: row + k,
                }
            })
            .collect()
    }
}

/// The position of the `n`-th (0-based) set bit of `bits`.
fn nth_set_bit(mut bits: u64, n: u32) -> usize {
    for _ in 0..n {
        bits &= bits - 1;
    }
    bits.trailing_zeros() as usize
}

/// Whether row `g` is truncated: the next row is not its successor state
/// (an intervention or the episode end follows), so `t -> t+1` is no transition.
fn truncated(data: &LoadedDataset, g: usize) -> bool {
    let (c, r) = data.locate(g);
    c.truncated[r] != 0
}
