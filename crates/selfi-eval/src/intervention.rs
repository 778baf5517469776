//! Intervention triggers (SPEC S2.7).
//!
//! An intervention is triggered when the robot (a) collides (bumper), (b)
//! makes less than `stuck_progress` route progress within `stuck_window`, or
//! (c) is more than `off_route_distance` from the route. A trigger counts
//! once: after a hand-back the monitor starts afresh.

use serde::{Deserialize, Serialize};

/// Why a human (here: the scripted teleoperator) took over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterventionTrigger {
    /// The bumper fired.
    Collision,
    /// Too little route progress in the stuck window.
    Stuck,
    /// Too far from the route.
    OffRoute,
}

impl InterventionTrigger {
    /// Name used in logs.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Collision => "collision",
            Self::Stuck => "stuck",
            Self::OffRoute => "off_route",
        }
    }
}

/// Thresholds of the triggers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InterventionConfig {
    /// Minimum route progress expected within `stuck_window` (default: `0.2` m).
    pub stuck_progress: f32,
    /// Window of the stuck trigger (default: `10.0` s).
    pub stuck_window: f32,
    /// Maximum distance from the route (default: `2.0` m).
    pub off_route_distance: f32,
}

impl Default for InterventionConfig {
    fn default() -> Self {
        Self {
            stuck_progress: 0.2,
            stuck_window: 10.0,
            off_route_distance: 2.0,
        }
    }
}

impl InterventionConfig {
    /// Check the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.stuck_progress >= 0.0 && self.stuck_progress.is_finite()) {
            return Err(format!(
                "intervention.stuck_progress: must be >= 0 m (got {})",
                self.stuck_progress
            ));
        }
        if !(self.stuck_window > 0.0 && self.stuck_window.is_finite()) {
            return Err(format!(
                "intervention.stuck_window: must be > 0 s (got {})",
                self.stuck_window
            ));
        }
        if !(self.off_route_distance > 0.0 && self.off_route_distance.is_finite()) {
            return Err(format!(
                "intervention.off_route_distance: must be > 0 m (got {})",
                self.off_route_distance
            ));
        }
        Ok(())
    }
}

/// Watches autonomous driving and raises a trigger.
#[derive(Debug, Clone)]
pub struct InterventionMonitor {
    config: InterventionConfig,
    /// `(time, cumulative progress)` samples of the current autonomous stretch.
    history: std::collections::VecDeque<(f32, f32)>,
}

impl InterventionMonitor {
    /// A monitor with the given thresholds.
    pub fn new(config: InterventionConfig) -> Self {
        Self {
            config,
            history: std::collections::VecDeque::new(),
        }
    }

    /// Forget the history (after a hand-back, or at a reset).
    pub fn restart(&mut self) {
        self.history.clear();
    }

    /// Feed one autonomous step: time (s), bumper event, cumulative route
    /// progress (m) and distance to the route (m). Returns the trigger, if any
    /// (collision first, then off-route, then stuck).
    pub fn check(
        &mut self,
        time: f32,
        collision: bool,
        progress: f32,
        distance_to_route: f32,
    ) -> Option<InterventionTrigger> {
        self.history.push_back((time, progress));
        if collision {
            return Some(InterventionTrigger::Collision);
        }
        if distance_to_route > self.config.off_route_distance {
            return Some(InterventionTrigger::OffRoute);
        }
        // Keep exactly the samples needed to look back one window.
        while self.history.len() >= 2 && time - self.history[1].0 >= self.config.stuck_window {
            self.history.pop_front();
        }
        let (t0, p0) = *self.history.front().expect("just pushed");
        if time - t0 >= self.config.stuck_window - 1e-4
            && progress - p0 < self.config.stuck_progress
        {
            return Some(InterventionTrigger::Stuck);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f32 = 1.0 / 3.0;

    #[test]
    fn collision_triggers_immediately() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        assert_eq!(m.check(0.0, false, 0.0, 0.1), None);
        assert_eq!(
            m.check(DT, true, 0.1, 0.1),
            Some(InterventionTrigger::Collision)
        );
    }

    #[test]
    fn off_route_triggers_beyond_threshold() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        assert_eq!(m.check(0.0, false, 0.0, 1.99), None);
        assert_eq!(
            m.check(DT, false, 0.1, 2.01),
            Some(InterventionTrigger::OffRoute)
        );
    }

    #[test]
    fn stuck_after_ten_seconds_without_progress() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        let mut fired_at = None;
        for k in 0..60 {
            let t = k as f32 * DT;
            // 0.015 m/s: 0.15 m in 10 s, below the 0.2 m threshold.
            if let Some(tr) = m.check(t, false, 0.015 * t, 0.2) {
                fired_at = Some((t, tr));
                break;
            }
        }
        let (t, tr) = fired_at.expect("must trigger");
        assert_eq!(tr, InterventionTrigger::Stuck);
        assert!((t - 10.0).abs() < DT + 1e-4, "fired at {t}");
    }

    #[test]
    fn slow_but_sufficient_progress_never_triggers() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        for k in 0..300 {
            let t = k as f32 * DT;
            // 0.025 m/s: 0.25 m per 10 s, above the threshold.
            assert_eq!(m.check(t, false, 0.025 * t, 0.2), None, "t = {t}");
        }
    }

    #[test]
    fn restart_forgets_history() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        for k in 0..29 {
            assert_eq!(m.check(k as f32 * DT, false, 0.0, 0.0), None);
        }
        m.restart();
        // Only 1 s of fresh history: not stuck yet.
        for k in 29..32 {
            assert_eq!(m.check(k as f32 * DT, false, 0.0, 0.0), None);
        }
    }
}
