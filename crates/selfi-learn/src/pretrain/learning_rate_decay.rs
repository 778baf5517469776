//! An optional cosine decay of the pre-training learning rates over the last
//! steps of a run.
//!
//! With a constant rate and batches of 32, the SACSoN loss stops falling
//! after about 1,000 steps and then only wanders (the per-step noise of the
//! hindsight batches dominates). Annealing the rate at the end is the usual
//! way to settle such a run into a flatter point. The schedule is a function
//! of the step alone, so a resumed run follows it bit-for-bit:
//!
//! ```text
//! scale(s) = 1                                             s <  start_step
//! scale(s) = f + (1 - f) * (1 + cos(pi * u)) / 2,          u = (s - start_step) / (steps - start_step)
//! lr(s)    = learning_rate * scale(s)   (and critic_learning_rate * scale(s))
//! ```
//!
//! `f` is `final_fraction`. The default is off (a constant rate, as before).

use serde::{Deserialize, Serialize};

/// Cosine decay of every learning rate from `start_step` to the run's last step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearningRateDecay {
    /// First optimiser step (0-based) whose rate is decayed; `None` keeps the
    /// rate constant (default: `None`).
    pub start_step: Option<u64>,
    /// Fraction of the rate reached at the last step, in `[0, 1]` (default: `0.05`).
    pub final_fraction: f64,
}

impl Default for LearningRateDecay {
    fn default() -> Self {
        Self {
            start_step: None,
            final_fraction: 0.05,
        }
    }
}

impl LearningRateDecay {
    /// The factor on the learning rates at optimiser step `step` (0-based) of
    /// a run of `steps` steps in total.
    pub fn scale(&self, step: u64, steps: u64) -> f64 {
        let Some(start) = self.start_step else {
            return 1.0;
        };
        if step < start {
            return 1.0;
        }
        let span = steps.saturating_sub(1).saturating_sub(start).max(1) as f64;
        let u = ((step - start) as f64 / span).min(1.0);
        let f = self.final_fraction;
        f + (1.0 - f) * 0.5 * (1.0 + (std::f64::consts::PI * u).cos())
    }

    /// Why this decay cannot run for `steps` steps, if it cannot: the
    /// returned text is for the `learning_rate_decay.*` field it names.
    pub fn problem(&self, steps: u64) -> Option<(&'static str, String)> {
        if !(self.final_fraction.is_finite() && (0.0..=1.0).contains(&self.final_fraction)) {
            return Some((
                "learning_rate_decay.final_fraction",
                format!("must be in [0, 1], got {}", self.final_fraction),
            ));
        }
        match self.start_step {
            Some(start) if start >= steps => Some((
                "learning_rate_decay.start_step",
                format!("must be below steps ({steps}), got {start}"),
            )),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn off_by_default_and_constant_before_the_start() {
        let off = LearningRateDecay::default();
        assert_eq!(off.scale(0, 100), 1.0);
        assert_eq!(off.scale(99, 100), 1.0);
        let d = LearningRateDecay {
            start_step: Some(60),
            final_fraction: 0.1,
        };
        assert_eq!(d.scale(59, 100), 1.0);
    }

    #[test]
    fn falls_monotonically_from_one_to_the_final_fraction() {
        let d = LearningRateDecay {
            start_step: Some(60),
            final_fraction: 0.1,
        };
        assert_abs_diff_eq!(d.scale(60, 100), 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(d.scale(99, 100), 0.1, epsilon = 1e-12);
        // Half-way through the decay the cosine is at its midpoint.
        let mid = LearningRateDecay {
            start_step: Some(0),
            final_fraction: 0.0,
        };
        assert_abs_diff_eq!(mid.scale(50, 101), 0.5, epsilon = 1e-12);
        let mut last = 1.0;
        for s in 60..100 {
            let v = d.scale(s, 100);
            assert!(v <= last, "step {s}: {v} > {last}");
            last = v;
        }
        // A resumed run with more steps than planned stays at the floor.
        assert_abs_diff_eq!(d.scale(150, 100), 0.1, epsilon = 1e-12);
    }

    #[test]
    fn problems_name_the_field() {
        let d = LearningRateDecay {
            start_step: Some(100),
            final_fraction: 0.05,
        };
        assert_eq!(d.problem(100).unwrap().0, "learning_rate_decay.start_step");
        assert!(d.problem(101).is_none());
        let bad = LearningRateDecay {
            start_step: None,
            final_fraction: 1.5,
        };
        assert_eq!(
            bad.problem(10).unwrap().0,
            "learning_rate_decay.final_fraction"
        );
    }
}
