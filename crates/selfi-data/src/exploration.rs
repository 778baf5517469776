//! The data-collection driver: the sampling planner with exploration
//! perturbations (SPEC S7.1).
//!
//! Each autonomous step, either
//! - a *random-primitive segment* is running: its constant command (one of
//!   the planner's primitives, drawn uniformly) is repeated for a drawn
//!   number of steps; or
//! - with probability `segment_probability` a new segment starts; or
//! - the planner's command plus independent Gaussian noise on `v` and
//!   `omega` is executed, clamped to the action bounds.
//!
//! The perturbations make the data cover commands and states the planner
//! alone would not visit (near misses, detours, recoveries through the
//! harness's interventions). Seeded: the same seed and inputs give the same
//! commands.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::{Action, ActionBounds};
use selfi_nav::{ControlInput, Controller, SamplingPlanner, SamplingPlannerConfig};
use serde::{Deserialize, Serialize};

use crate::dataset_error::DatasetError;

/// Exploration perturbations of the collection driver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExplorationConfig {
    /// Standard deviation of the Gaussian noise on `v` (default: `0.08` m/s).
    pub v_noise: f32,
    /// Standard deviation of the Gaussian noise on `omega` (default: `0.25` rad/s).
    pub omega_noise: f32,
    /// Probability per autonomous step that a random-primitive segment
    /// starts (default: `0.03`).
    pub segment_probability: f32,
    /// Shortest segment (default: `2` steps).
    pub segment_min_steps: u32,
    /// Longest segment (default: `6` steps).
    pub segment_max_steps: u32,
    /// Bounds the noisy command is clamped to (default: `v` in `[0, 0.5]`
    /// m/s, `|omega| <= 1` rad/s).
    pub bounds: ActionBounds,
}

impl Default for ExplorationConfig {
    fn default() -> Self {
        Self {
            v_noise: 0.08,
            omega_noise: 0.25,
            segment_probability: 0.03,
            segment_min_steps: 2,
            segment_max_steps: 6,
            bounds: ActionBounds::default(),
        }
    }
}

impl ExplorationConfig {
    /// Check every field; the error names the offending one.
    pub fn validate(&self) -> Result<(), DatasetError> {
        for (field, v) in [
            ("ExplorationConfig.v_noise", self.v_noise),
            ("ExplorationConfig.omega_noise", self.omega_noise),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DatasetError::config(
                    field,
                    format!("is {v}, must be a finite, non-negative standard deviation"),
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.segment_probability) {
            return Err(DatasetError::config(
                "ExplorationConfig.segment_probability",
                format!("is {}, must be in [0, 1]", self.segment_probability),
            ));
        }
        if self.segment_min_steps == 0 || self.segment_min_steps > self.segment_max_steps {
            return Err(DatasetError::config(
                "ExplorationConfig.segment_min_steps",
                format!(
                    "is {}, must be in 1..=segment_max_steps ({})",
                    self.segment_min_steps, self.segment_max_steps
                ),
            ));
        }
        let b = self.bounds;
        let valid = b.v_min.is_finite()
            && b.v_max.is_finite()
            && b.v_min <= b.v_max
            && b.omega_max.is_finite()
            && b.omega_max >= 0.0;
        if !valid {
            return Err(DatasetError::config(
                "ExplorationConfig.bounds",
                format!("{b:?} is not a valid range"),
            ));
        }
        Ok(())
    }
}

/// A random-primitive segment in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    action: Action,
    remaining: u32,
}

/// The sampling planner with exploration perturbations.
#[derive(Debug, Clone)]
pub struct ExplorationController {
    planner: SamplingPlanner,
    config: ExplorationConfig,
    rng: ChaCha8Rng,
    segment: Option<Segment>,
    name: String,
}

impl ExplorationController {
    /// The driver with its own random stream from `seed`.
    pub fn new(
        planner: SamplingPlannerConfig,
        config: ExplorationConfig,
        seed: u64,
    ) -> Result<Self, DatasetError> {
        config.validate()?;
        let planner = SamplingPlanner::new(planner)?;
        let name = format!("exploring-{}", planner.name());
        Ok(Self {
            planner,
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            segment: None,
            name,
        })
    }

    /// A standard normal sample (Box–Muller).
    fn standard_normal(&mut self) -> f32 {
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1: f32 = 1.0 - self.rng.random::<f32>();
        let u2: f32 = self.rng.random::<f32>();
        (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
    }
}

impl Controller for ExplorationController {
    fn name(&self) -> &str {
        &self.name
    }

    /// Ends a running segment; the random stream continues.
    fn reset(&mut self) {
        self.segment = None;
    }

    fn act(&mut self, input: &ControlInput) -> Action {
        if let Some(seg) = self.segment.as_mut() {
            let a = seg.action;
            seg.remaining -= 1;
            if seg.remaining == 0 {
                self.segment = None;
            }
            return a;
        }
        let primitives = &self.planner.config().primitives;
        if self.rng.random::<f32>() < self.config.segment_probability {
            let action = primitives[self.rng.random_range(0..primitives.len())];
            let steps = self
                .rng
                .random_range(self.config.segment_min_steps..=self.config.segment_max_steps);
            if steps > 1 {
                self.segment = Some(Segment {
                    action,
                    remaining: steps - 1,
                });
            }
            return action;
        }
        let planned = self.planner.act(input);
        let noisy = Action::new(
            planned.v + self.config.v_noise * self.standard_normal(),
            planned.omega + self.config.omega_noise * self.standard_normal(),
        );
        self.config.bounds.clamp(noisy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;
    use selfi_core::constants::TRACK_LENGTH;
    use selfi_core::{CameraFrame, Observation, Pose2, pose_from_xyt};

    /// The robot at the origin, the goal 3 m ahead, nothing around.
    fn input() -> ControlInput {
        ControlInput {
            observation: Observation::empty(2),
            pose: Pose2::identity(),
            current_node: 0,
            goal_index: 1,
            goal_image: CameraFrame::black(2),
            local_goal: pose_from_xyt(3.0, 0.0, 0.0),
            point_cloud: vec![Vector2::new(20.0, 20.0)],
            pedestrian_tracks: vec![],
            robot_past: [Pose2::identity(); TRACK_LENGTH],
            previous_action: Action::STOP,
            privileged: None,
        }
    }

    fn driver(config: ExplorationConfig, seed: u64) -> ExplorationController {
        ExplorationController::new(SamplingPlannerConfig::default(), config, seed).unwrap()
    }

    #[test]
    fn without_perturbations_it_is_the_planner() {
        let quiet = ExplorationConfig {
            v_noise: 0.0,
            omega_noise: 0.0,
            segment_probability: 0.0,
            ..ExplorationConfig::default()
        };
        let mut d = driver(quiet, 1);
        for _ in 0..20 {
            assert_eq!(d.act(&input()), Action::new(0.5, 0.0));
        }
        assert_eq!(d.name(), "exploring-sampling-planner*");
    }

    #[test]
    fn noise_is_seeded_bounded_and_centred() {
        let mut a = driver(ExplorationConfig::default(), 7);
        let mut b = driver(ExplorationConfig::default(), 7);
        let mut c = driver(ExplorationConfig::default(), 8);
        let bounds = ActionBounds::default();
        let (mut sum_omega, mut differs) = (0.0, false);
        for _ in 0..2000 {
            let x = a.act(&input());
            assert_eq!(x, b.act(&input()), "same seed, same commands");
            differs |= x != c.act(&input());
            assert!((bounds.v_min..=bounds.v_max).contains(&x.v), "{x:?}");
            assert!(x.omega.abs() <= bounds.omega_max, "{x:?}");
            sum_omega += x.omega;
        }
        assert!(differs, "another seed gives other commands");
        // The planner goes straight; noise and random primitives average out.
        assert!((sum_omega / 2000.0).abs() < 0.05, "{}", sum_omega / 2000.0);
    }

    #[test]
    fn a_segment_repeats_one_primitive() {
        let always = ExplorationConfig {
            segment_probability: 1.0,
            segment_min_steps: 4,
            segment_max_steps: 4,
            ..ExplorationConfig::default()
        };
        let mut d = driver(always, 3);
        let primitives = selfi_nav::paper_primitives();
        let first: Vec<Action> = (0..4).map(|_| d.act(&input())).collect();
        assert!(primitives.contains(&first[0]), "{:?}", first[0]);
        assert!(first.iter().all(|&a| a == first[0]), "{first:?}");
        d.reset();
        let next = d.act(&input());
        assert!(primitives.contains(&next));
    }

    #[test]
    fn validate_names_the_field() {
        let bad = ExplorationConfig {
            segment_min_steps: 5,
            segment_max_steps: 2,
            ..ExplorationConfig::default()
        };
        let e = bad.validate().unwrap_err();
        assert!(e.to_string().contains("segment_min_steps"), "{e}");
        let bad = ExplorationConfig {
            omega_noise: f32::NAN,
            ..ExplorationConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("omega_noise")
        );
    }
}
