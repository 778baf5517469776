//! Wall-clock time spent in each part of a simulator control step
//! ([`selfi_core::Robot::step`] on [`crate::simulator::Simulator`]).

use std::time::Duration;

use serde::Serialize;

/// Accumulated wall-clock time per section of the control step, since the
/// last [`StepTimings::clear`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StepTimings {
    /// Control steps measured.
    pub steps: u64,
    /// Robot dynamics and contact tests, all sub-steps.
    pub robot: Duration,
    /// Crowd: ORCA plans, spawning and constrained integration, all sub-steps.
    pub crowd: Duration,
    /// Camera rendering.
    pub render: Duration,
    /// Depth, IMU, odometry, markers and pedestrian detection.
    pub sensors: Duration,
    /// Whole steps (includes ground truth and bookkeeping).
    pub total: Duration,
}

impl StepTimings {
    /// Forget everything measured so far.
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Fraction of the total spent in `part` (0 when nothing was measured).
    pub fn fraction(&self, part: Duration) -> f64 {
        let total = self.total.as_secs_f64();
        if total > 0.0 {
            part.as_secs_f64() / total
        } else {
            0.0
        }
    }
}
