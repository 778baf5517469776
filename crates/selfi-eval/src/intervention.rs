//! Intervention triggers (SPEC S2.7).
//!
//! The paper counts collisions (CO, CP) and interventions (Int) apart, and
//! Int is well below CO: a bump into a small object is penalised and
//! counted, but the robot keeps control. So under the default rule,
//! [`InterventionRule::Paper`], a static contact fires the bumper (reward
//! `-C_c`, counted in CO) without handing over, and an intervention is
//! triggered when the robot
//!
//! - (a) touches a pedestrian ([`InterventionTrigger::PedestrianContact`]);
//! - (b) is stuck: it is in continuous contact with a static object for more
//!   than `stuck_contact_duration` ([`InterventionTrigger::StuckInContact`]),
//!   or it made less than `stuck_progress` route progress within
//!   `stuck_window` ([`InterventionTrigger::Stuck`]);
//! - (c) is more than `off_route_distance` from the route
//!   ([`InterventionTrigger::OffRoute`]).
//!
//! The older rule, [`InterventionRule::EveryContact`], hands over at every
//! bumper contact, static or pedestrian ([`InterventionTrigger::Collision`]),
//! and keeps (b, progress) and (c).
//!
//! Each trigger counts once: one step raises at most one trigger (in the
//! order above: contact, stuck in contact, off route, stuck), the
//! teleoperator then drives, and after the hand-back the monitor starts
//! afresh ([`InterventionMonitor::restart`]).

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

/// Why a human (here: the scripted teleoperator) took over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterventionTrigger {
    /// A bumper contact, static or pedestrian, under
    /// [`InterventionRule::EveryContact`].
    Collision,
    /// The robot touched a pedestrian ([`InterventionRule::Paper`]).
    PedestrianContact,
    /// The robot was in continuous contact with a static object for longer
    /// than `stuck_contact_duration` ([`InterventionRule::Paper`]).
    StuckInContact,
    /// Too little route progress in the stuck window.
    Stuck,
    /// Too far from the route.
    OffRoute,
}

impl InterventionTrigger {
    /// Every trigger, in the order of the log documentation.
    pub const ALL: [Self; 5] = [
        Self::Collision,
        Self::PedestrianContact,
        Self::StuckInContact,
        Self::Stuck,
        Self::OffRoute,
    ];

    /// Name used in logs.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Collision => "collision",
            Self::PedestrianContact => "pedestrian_contact",
            Self::StuckInContact => "stuck_in_contact",
            Self::Stuck => "stuck",
            Self::OffRoute => "off_route",
        }
    }
}

/// Which contacts hand control over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterventionRule {
    /// The paper's rule (default): pedestrian contact, stuck (no progress,
    /// or in continuous static contact), off route. A static contact alone
    /// does not hand over.
    #[default]
    Paper,
    /// The older rule: every bumper contact hands over (plus stuck without
    /// progress and off route).
    EveryContact,
}

/// Thresholds of the triggers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InterventionConfig {
    /// Which contacts hand over (default: `paper`).
    pub rule: InterventionRule,
    /// Minimum route progress expected within `stuck_window` (default: `0.2` m).
    pub stuck_progress: f32,
    /// Window of the stuck trigger (default: `10.0` s).
    pub stuck_window: f32,
    /// Continuous static contact longer than this is being stuck (rule
    /// `paper` only) (default: `3.0` s).
    pub stuck_contact_duration: f32,
    /// Maximum distance from the route (default: `2.0` m).
    pub off_route_distance: f32,
}

impl Default for InterventionConfig {
    fn default() -> Self {
        Self {
            rule: InterventionRule::Paper,
            stuck_progress: 0.2,
            stuck_window: 10.0,
            stuck_contact_duration: 3.0,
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
        if !(self.stuck_contact_duration > 0.0 && self.stuck_contact_duration.is_finite()) {
            return Err(format!(
                "intervention.stuck_contact_duration: must be > 0 s (got {})",
                self.stuck_contact_duration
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

/// What the monitor sees of one autonomous control step (ground truth).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MonitorSample {
    /// Time at the end of the step (s).
    pub time: f32,
    /// The robot touched a static object during the step.
    pub static_contact: bool,
    /// The robot touched a pedestrian during the step.
    pub pedestrian_contact: bool,
    /// Cumulative route progress (m).
    pub progress: f32,
    /// Distance to the route (m).
    pub distance_to_route: f32,
}

/// Watches autonomous driving and raises a trigger.
#[derive(Debug, Clone)]
pub struct InterventionMonitor {
    config: InterventionConfig,
    /// `(time, cumulative progress)` samples of the current autonomous stretch.
    history: VecDeque<(f32, f32)>,
    /// Start (s) of the current run of steps with a static contact: the end
    /// time of the step before the first of them.
    contact_since: Option<f32>,
}

impl InterventionMonitor {
    /// A monitor with the given thresholds.
    pub fn new(config: InterventionConfig) -> Self {
        Self {
            config,
            history: VecDeque::new(),
            contact_since: None,
        }
    }

    /// Forget the history (after a hand-back, or at a reset).
    pub fn restart(&mut self) {
        self.history.clear();
        self.contact_since = None;
    }

    /// Feed one autonomous step. Returns the trigger, if any (contact, then
    /// stuck in contact, then off route, then stuck; see the module docs).
    pub fn check(&mut self, s: &MonitorSample) -> Option<InterventionTrigger> {
        let previous_time = self.history.back().map(|h| h.0);
        self.history.push_back((s.time, s.progress));
        // Continuous static contact: consecutive steps with a static contact,
        // timed from the start of the first one.
        self.contact_since = if s.static_contact {
            self.contact_since.or(Some(previous_time.unwrap_or(s.time)))
        } else {
            None
        };
        match self.config.rule {
            InterventionRule::EveryContact if s.static_contact || s.pedestrian_contact => {
                return Some(InterventionTrigger::Collision);
            }
            InterventionRule::Paper if s.pedestrian_contact => {
                return Some(InterventionTrigger::PedestrianContact);
            }
            InterventionRule::Paper
                if self
                    .contact_since
                    .is_some_and(|t0| s.time - t0 > self.config.stuck_contact_duration + 1e-4) =>
            {
                return Some(InterventionTrigger::StuckInContact);
            }
            _ => {}
        }
        if s.distance_to_route > self.config.off_route_distance {
            return Some(InterventionTrigger::OffRoute);
        }
        // Keep exactly the samples needed to look back one window.
        while self.history.len() >= 2 && s.time - self.history[1].0 >= self.config.stuck_window {
            self.history.pop_front();
        }
        let (t0, p0) = *self.history.front().expect("just pushed");
        if s.time - t0 >= self.config.stuck_window - 1e-4
            && s.progress - p0 < self.config.stuck_progress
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

    fn sample(time: f32, progress: f32, distance_to_route: f32) -> MonitorSample {
        MonitorSample {
            time,
            progress,
            distance_to_route,
            ..MonitorSample::default()
        }
    }

    fn every_contact() -> InterventionConfig {
        InterventionConfig {
            rule: InterventionRule::EveryContact,
            ..InterventionConfig::default()
        }
    }

    #[test]
    fn default_rule_is_the_papers_and_spelled_snake_case() {
        assert_eq!(InterventionConfig::default().rule, InterventionRule::Paper);
        let c: InterventionConfig = toml::from_str("rule = \"every_contact\"").unwrap();
        assert_eq!(c.rule, InterventionRule::EveryContact);
        assert!(toml::from_str::<InterventionConfig>("rule = \"sometimes\"").is_err());
        for t in InterventionTrigger::ALL {
            assert_eq!(
                serde_json::to_value(t).unwrap(),
                serde_json::Value::from(t.as_str())
            );
        }
    }

    #[test]
    fn static_contact_alone_does_not_hand_over_under_the_paper_rule() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        // Bump, leave, bump again: each contact shorter than 3 s.
        for k in 0..20 {
            let s = MonitorSample {
                static_contact: k % 4 != 3,
                ..sample(k as f32 * DT, 0.1 * k as f32, 0.2)
            };
            assert_eq!(m.check(&s), None, "step {k}");
        }
    }

    #[test]
    fn pedestrian_contact_hands_over_at_once() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        assert_eq!(m.check(&sample(0.0, 0.0, 0.1)), None);
        let s = MonitorSample {
            pedestrian_contact: true,
            ..sample(DT, 0.1, 0.1)
        };
        assert_eq!(m.check(&s), Some(InterventionTrigger::PedestrianContact));
    }

    #[test]
    fn continuous_static_contact_for_more_than_three_seconds_is_stuck() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        assert_eq!(m.check(&sample(0.0, 0.0, 0.1)), None);
        // Contact from step 1 on: the stretch starts at t = 0 (end of step 0);
        // 9 steps are exactly 3 s (not more), the 10th is 3.33 s.
        let mut fired = None;
        for k in 1..20 {
            let s = MonitorSample {
                static_contact: true,
                // Progress keeps coming (sliding along): only the contact counts.
                ..sample(k as f32 * DT, 0.1 * k as f32, 0.1)
            };
            if let Some(t) = m.check(&s) {
                fired = Some((k, t));
                break;
            }
        }
        assert_eq!(fired, Some((10, InterventionTrigger::StuckInContact)));
    }

    #[test]
    fn a_break_in_the_contact_restarts_its_clock() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        for k in 0..40 {
            let s = MonitorSample {
                static_contact: k % 9 != 0,
                ..sample(k as f32 * DT, 0.1 * k as f32, 0.1)
            };
            assert_eq!(m.check(&s), None, "step {k}");
        }
    }

    #[test]
    fn every_contact_rule_hands_over_at_each_bump() {
        let mut m = InterventionMonitor::new(every_contact());
        assert_eq!(m.check(&sample(0.0, 0.0, 0.1)), None);
        let bump = MonitorSample {
            static_contact: true,
            ..sample(DT, 0.1, 0.1)
        };
        assert_eq!(m.check(&bump), Some(InterventionTrigger::Collision));
        m.restart();
        let ped = MonitorSample {
            pedestrian_contact: true,
            ..sample(2.0 * DT, 0.2, 0.1)
        };
        assert_eq!(m.check(&ped), Some(InterventionTrigger::Collision));
    }

    #[test]
    fn off_route_triggers_beyond_threshold() {
        for config in [InterventionConfig::default(), every_contact()] {
            let mut m = InterventionMonitor::new(config);
            assert_eq!(m.check(&sample(0.0, 0.0, 1.99)), None);
            assert_eq!(
                m.check(&sample(DT, 0.1, 2.01)),
                Some(InterventionTrigger::OffRoute)
            );
        }
    }

    #[test]
    fn contact_takes_precedence_over_off_route() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        let s = MonitorSample {
            pedestrian_contact: true,
            ..sample(0.0, 0.0, 3.0)
        };
        assert_eq!(m.check(&s), Some(InterventionTrigger::PedestrianContact));
    }

    #[test]
    fn stuck_after_ten_seconds_without_progress() {
        for config in [InterventionConfig::default(), every_contact()] {
            let mut m = InterventionMonitor::new(config);
            let mut fired_at = None;
            for k in 0..60 {
                let t = k as f32 * DT;
                // 0.015 m/s: 0.15 m in 10 s, below the 0.2 m threshold.
                if let Some(tr) = m.check(&sample(t, 0.015 * t, 0.2)) {
                    fired_at = Some((t, tr));
                    break;
                }
            }
            let (t, tr) = fired_at.expect("must trigger");
            assert_eq!(tr, InterventionTrigger::Stuck);
            assert!((t - 10.0).abs() < DT + 1e-4, "fired at {t}");
        }
    }

    #[test]
    fn slow_but_sufficient_progress_never_triggers() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        for k in 0..300 {
            let t = k as f32 * DT;
            // 0.025 m/s: 0.25 m per 10 s, above the threshold.
            assert_eq!(m.check(&sample(t, 0.025 * t, 0.2)), None, "t = {t}");
        }
    }

    #[test]
    fn restart_forgets_history_and_the_contact_clock() {
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        for k in 0..29 {
            assert_eq!(m.check(&sample(k as f32 * DT, 0.0, 0.0)), None);
        }
        m.restart();
        // Only 1 s of fresh history: not stuck yet.
        for k in 29..32 {
            assert_eq!(m.check(&sample(k as f32 * DT, 0.0, 0.0)), None);
        }
        let mut m = InterventionMonitor::new(InterventionConfig::default());
        for k in 0..8 {
            let s = MonitorSample {
                static_contact: true,
                ..sample(k as f32 * DT, 0.1 * k as f32, 0.1)
            };
            assert_eq!(m.check(&s), None);
        }
        m.restart();
        for k in 8..16 {
            let s = MonitorSample {
                static_contact: true,
                ..sample(k as f32 * DT, 0.1 * k as f32, 0.1)
            };
            assert_eq!(m.check(&s), None, "step {k}");
        }
    }
}
