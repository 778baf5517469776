//! The deterministic schedule of online training (SPEC S8): how many
//! updates the learner has done, and which actor version the robot drives
//! with, as functions of the robot's control-step count alone.
//!
//! The simulator runs faster than real time, so nothing here looks at a
//! clock. Let `n` be the number of control steps the robot has completed
//! (the `steps` of its [`crate::runtime::RobotStatus`] tick).
//!
//! - **Updates.** When the learner processes the tick `n` it brings its
//!   update count to `U(n) = floor(max(0, n - learning_starts) * updates /
//!   per_robot_steps)` — by default 50 updates per 180 robot steps (one
//!   minute at 3 Hz), the paper's real-time ratio.
//! - **Publishing.** Right after each update whose count is a multiple of
//!   `publish_every` (50), the learner publishes the actor with
//!   `version = updates`, tagged with the tick `m` it was processing.
//! - **Swapping.** Weights published at tick `m` are used from control step
//!   `m + weight_latency_steps` on: before acting at step `n`, the robot
//!   waits until the learner has processed tick `n - weight_latency_steps`
//!   and swaps to the newest weights published at a tick `<= n -
//!   weight_latency_steps`. The swap happens between control steps, so the
//!   actor version of every step is [`UpdateSchedule::version_due`].
//!
//! The learner sees transitions and ticks in the robot's sending order, so
//! the batch of every update, and with it every weight, is the same in every
//! run of one seed, however the two threads are scheduled. Should the replay
//! buffer be unable to form a batch when an update is due (too few online
//! transitions), the learner defers it to the next tick and the published
//! versions lag `version_due` — still deterministically.

use serde::{Deserialize, Serialize};

/// Update-to-data ratio, publishing period and weight latency.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UpdateSchedule {
    /// Gradient updates per `per_robot_steps` robot control steps (default:
    /// `50`; `0` trains nothing and keeps the initial actor).
    pub updates: u32,
    /// Robot control steps per `updates` updates (default: `180`, one minute
    /// of robot time at 3 Hz: the paper's "every 50 training steps (approx. 1
    /// minute)").
    pub per_robot_steps: u32,
    /// Robot steps before the first update (default: `180`, one minute), so
    /// the replay buffer holds online data for the first batch.
    pub learning_starts: u64,
    /// Publish the actor every this many updates (default: `50`, SPEC S8).
    pub publish_every: u64,
    /// Control steps between the learner's tick at which weights are
    /// published and the first robot step that uses them (default: `3`, one
    /// second for transfer and loading).
    pub weight_latency_steps: u64,
}

impl Default for UpdateSchedule {
    fn default() -> Self {
        Self {
            updates: 50,
            per_robot_steps: 180,
            learning_starts: 180,
            publish_every: 50,
            weight_latency_steps: 3,
        }
    }
}

impl UpdateSchedule {
    /// Checks the values; the error names the field.
    ///
    /// # Errors
    ///
    /// A message naming the offending field.
    pub fn validate(&self) -> Result<(), String> {
        if self.per_robot_steps == 0 {
            return Err("schedule.per_robot_steps: must be at least 1".into());
        }
        if self.publish_every == 0 {
            return Err("schedule.publish_every: must be at least 1".into());
        }
        if self.weight_latency_steps > 1_000_000 {
            return Err(format!(
                "schedule.weight_latency_steps: must be at most 1000000 (got {})",
                self.weight_latency_steps
            ));
        }
        Ok(())
    }

    /// `U(n)`: updates done once the learner has processed tick `steps`.
    pub fn updates_due(&self, steps: u64) -> u64 {
        let active = u128::from(steps.saturating_sub(self.learning_starts));
        let due = active * u128::from(self.updates) / u128::from(self.per_robot_steps.max(1));
        u64::try_from(due).unwrap_or(u64::MAX)
    }

    /// Whether the learner publishes after its `update`-th update.
    pub fn publishes_after(&self, update: u64) -> bool {
        update > 0 && update.is_multiple_of(self.publish_every.max(1))
    }

    /// The learner tick whose weights robot step `step` may use, `None`
    /// before the first `weight_latency_steps` steps.
    pub fn usable_tick(&self, step: u64) -> Option<u64> {
        step.checked_sub(self.weight_latency_steps)
    }

    /// The actor version the robot drives with at control step `step`
    /// (`0`: the initial actor), when no update is deferred.
    pub fn version_due(&self, step: u64) -> u64 {
        match self.usable_tick(step) {
            Some(m) => {
                let p = self.publish_every.max(1);
                self.updates_due(m) / p * p
            }
            None => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_ratio_is_fifty_per_hundred_eighty() {
        let s = UpdateSchedule::default();
        s.validate().unwrap();
        assert_eq!(s.updates_due(0), 0);
        assert_eq!(s.updates_due(180), 0);
        assert_eq!(s.updates_due(180 + 180), 50);
        assert_eq!(s.updates_due(180 + 360), 100);
        // Monotone, never more than one update per tick at this ratio.
        for n in 1..2000 {
            let d = s.updates_due(n) - s.updates_due(n - 1);
            assert!(d <= 1, "step {n}");
        }
    }

    #[test]
    fn versions_are_multiples_of_publish_every_and_lag_by_the_latency() {
        let s = UpdateSchedule::default();
        // Update 50 is due at tick 360: usable from step 363.
        assert_eq!(s.version_due(362), 0);
        assert_eq!(s.version_due(363), 50);
        assert_eq!(s.version_due(363 + 180), 100);
        assert_eq!(s.version_due(2), 0);
        let mut last = 0;
        for n in 0..5000 {
            let v = s.version_due(n);
            assert_eq!(v % 50, 0);
            assert!(v >= last);
            last = v;
        }
    }

    #[test]
    fn zero_publish_period_is_refused_naming_the_field() {
        let s = UpdateSchedule {
            publish_every: 0,
            ..UpdateSchedule::default()
        };
        assert!(s.validate().unwrap_err().contains("publish_every"));
    }
}
