//! The sampling-based motion planning baseline (SPEC S9.1, paper appendix
//! "Details of sampling-based motion planning").
//!
//! Fifteen constant commands are each held for [`HORIZON`] = 8 steps (2.667 s)
//! and integrated with the unicycle model into virtual poses `p_1..p_8`.
//! Primitive `j` costs (paper Eqn. select)
//!
//! `J_s^j = min_i ||p^g - p_i^j||^2 + C_ob + C_ped`
//!
//! with `C_ob = 1000` if any `p_i^j` is closer than `r_r` to a point of the
//! estimated cloud, and `C_ped = 1000` if any `p_i^j` is closer than
//! `0.5 + r_r` to a predicted pedestrian position *of the same step `i`*.
//! The goal `p^g` is the position of the goal node in the robot frame: the
//! ground-truth one (`*` in the paper's tables) when the input carries
//! privileged data, otherwise the estimated one. The command of the
//! primitive with the least cost is executed.
//!
//! **When every primitive collides.** The paper's rule is kept: the minimum
//! is taken anyway. A primitive with one penalty beats one with two, and
//! among equally penalized primitives the goal term decides; there is no
//! special "stop" rule (stopping is primitive `(0, 0)`, which is chosen only
//! when it costs least). Ties go to the earlier primitive in the list.

use nalgebra::Vector2;
use selfi_core::constants::{FOOTPRINT_RADIUS, HORIZON, INTIMATE_DISTANCE};
use selfi_core::{Action, Pose2};
use serde::{Deserialize, Serialize};

use crate::controller::{ControlInput, Controller};
use crate::error::{NavError, check};
use crate::pedestrian_prediction::{ConstantVelocity, PedestrianPredictor};
use crate::point_cloud::min_distance;
use crate::unicycle::{UnicycleConfig, UnicycleModel};

/// The paper's 15 primitives `(v m/s, omega rad/s)`, in the paper's order.
pub fn paper_primitives() -> Vec<Action> {
    let mut p = vec![Action::new(0.0, 0.0)];
    for v in [0.2, 0.5] {
        for w in [0.0, 0.3, 0.6, 0.9, -0.3, -0.6, -0.9] {
            p.push(Action::new(v, w));
        }
    }
    p
}

/// Parameters of the sampling planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplingPlannerConfig {
    /// Constant commands to evaluate (default: [`paper_primitives`], 15 of them).
    pub primitives: Vec<Action>,
    /// Integration of the primitives (default: `dt = 1/3` s, 3 sub-steps).
    pub unicycle: UnicycleConfig,
    /// `C_ob`, added when a pose comes within `obstacle_radius` of a point
    /// (default: `1000.0`, in units of the goal term, m^2).
    pub obstacle_cost: f32,
    /// `r_r`, robot-centre-to-point collision distance (default:
    /// [`FOOTPRINT_RADIUS`] = `0.5` m).
    pub obstacle_radius: f32,
    /// `C_ped`, added when a pose comes within `pedestrian_radius` of a
    /// predicted pedestrian (default: `1000.0`, m^2).
    pub pedestrian_cost: f32,
    /// Intimate distance `0.5 + r_r` between robot and pedestrian centres
    /// (default: [`INTIMATE_DISTANCE`] = `1.0` m).
    pub pedestrian_radius: f32,
    /// Use the ground-truth goal when the input has privileged data (the
    /// paper's `*` baseline) (default: `true`).
    pub use_privileged_goal: bool,
}

impl Default for SamplingPlannerConfig {
    fn default() -> Self {
        Self {
            primitives: paper_primitives(),
            unicycle: UnicycleConfig::default(),
            obstacle_cost: 1000.0,
            obstacle_radius: FOOTPRINT_RADIUS,
            pedestrian_cost: 1000.0,
            pedestrian_radius: INTIMATE_DISTANCE,
            use_privileged_goal: true,
        }
    }
}

impl SamplingPlannerConfig {
    /// Check that there is at least one finite primitive and that costs and
    /// radii are non-negative and finite.
    pub fn validate(&self) -> Result<(), NavError> {
        check(
            !self.primitives.is_empty(),
            "SamplingPlannerConfig.primitives",
            "[]",
            "must hold at least one command",
        )?;
        if let Some(bad) = self.primitives.iter().find(|a| !a.is_finite()) {
            check(
                false,
                "SamplingPlannerConfig.primitives",
                format!("({}, {})", bad.v, bad.omega),
                "every command must be finite",
            )?;
        }
        self.unicycle.validate()?;
        let non_negative = |x: f32| x.is_finite() && x >= 0.0;
        for (ok, field, value) in [
            (
                non_negative(self.obstacle_cost),
                "SamplingPlannerConfig.obstacle_cost",
                self.obstacle_cost,
            ),
            (
                non_negative(self.obstacle_radius),
                "SamplingPlannerConfig.obstacle_radius",
                self.obstacle_radius,
            ),
            (
                non_negative(self.pedestrian_cost),
                "SamplingPlannerConfig.pedestrian_cost",
                self.pedestrian_cost,
            ),
            (
                non_negative(self.pedestrian_radius),
                "SamplingPlannerConfig.pedestrian_radius",
                self.pedestrian_radius,
            ),
        ] {
            check(ok, field, value, "must be a non-negative finite number")?;
        }
        Ok(())
    }
}

/// Cost breakdown of one primitive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrimitiveEvaluation {
    /// The constant command.
    pub action: Action,
    /// Virtual poses `p_1..p_8` in the robot frame.
    pub poses: [Pose2; HORIZON],
    /// `min_i ||p^g - p_i||^2` (m^2).
    pub goal_cost: f32,
    /// `C_ob` or `0`.
    pub obstacle_cost: f32,
    /// `C_ped` or `0`.
    pub pedestrian_cost: f32,
}

impl PrimitiveEvaluation {
    /// `J_s = goal_cost + obstacle_cost + pedestrian_cost`.
    pub fn total(&self) -> f32 {
        self.goal_cost + self.obstacle_cost + self.pedestrian_cost
    }
}

/// The sampling-based motion planner, generic over its pedestrian predictor.
#[derive(Debug, Clone)]
pub struct SamplingPlanner<P = ConstantVelocity> {
    config: SamplingPlannerConfig,
    /// Each primitive with its virtual poses (constant, computed once).
    primitives: Vec<(Action, [Pose2; HORIZON])>,
    predictor: P,
}

impl SamplingPlanner<ConstantVelocity> {
    /// Planner with the constant-velocity pedestrian predictor.
    pub fn new(config: SamplingPlannerConfig) -> Result<Self, NavError> {
        Self::with_predictor(config, ConstantVelocity::default())
    }
}

impl<P: PedestrianPredictor> SamplingPlanner<P> {
    /// Planner with a given pedestrian predictor (e.g. a learned one).
    pub fn with_predictor(config: SamplingPlannerConfig, predictor: P) -> Result<Self, NavError> {
        config.validate()?;
        let model = UnicycleModel::new(config.unicycle)?;
        let primitives = config
            .primitives
            .iter()
            .map(|&a| (a, model.primitive::<HORIZON>(a)))
            .collect();
        Ok(Self {
            config,
            primitives,
            predictor,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SamplingPlannerConfig {
        &self.config
    }

    /// The goal pose used for `input`: privileged (ground truth) if present
    /// and allowed, otherwise the estimated local goal.
    pub fn goal(&self, input: &ControlInput) -> Pose2 {
        match (&input.privileged, self.config.use_privileged_goal) {
            (Some(p), true) => p.local_goal_gt,
            _ => input.local_goal,
        }
    }

    /// Cost of every primitive, in the order of the configuration.
    pub fn evaluate(&self, input: &ControlInput) -> Vec<PrimitiveEvaluation> {
        let goal = self.goal(input).translation.vector;
        self.primitives
            .iter()
            .map(|(action, poses)| {
                let positions: [Vector2<f32>; HORIZON] =
                    std::array::from_fn(|i| poses[i].translation.vector);
                let goal_cost = positions
                    .iter()
                    .map(|p| (goal - p).norm_squared())
                    .fold(f32::INFINITY, f32::min);
                let hits_obstacle = positions.iter().any(|p| {
                    min_distance(&input.point_cloud, p)
                        .is_some_and(|d| d < self.config.obstacle_radius)
                });
                let predictions =
                    self.predictor
                        .predict(&input.pedestrian_tracks, &input.robot_past, poses);
                let hits_pedestrian = predictions.iter().any(|future| {
                    future
                        .iter()
                        .zip(&positions)
                        .any(|(q, p)| (q - p).norm() < self.config.pedestrian_radius)
                });
                PrimitiveEvaluation {
                    action: *action,
                    poses: *poses,
                    goal_cost,
                    obstacle_cost: if hits_obstacle {
                        self.config.obstacle_cost
                    } else {
                        0.0
                    },
                    pedestrian_cost: if hits_pedestrian {
                        self.config.pedestrian_cost
                    } else {
                        0.0
                    },
                }
            })
            .collect()
    }

    /// The primitive of least cost (the first one on ties).
    pub fn plan(&self, input: &ControlInput) -> PrimitiveEvaluation {
        let evaluations = self.evaluate(input);
        let mut best = evaluations[0];
        for e in &evaluations[1..] {
            if e.total().total_cmp(&best.total()).is_lt() {
                best = *e;
            }
        }
        best
    }
}

impl<P: PedestrianPredictor> Controller for SamplingPlanner<P> {
    fn name(&self) -> &str {
        if self.config.use_privileged_goal {
            "sampling-planner*"
        } else {
            "sampling-planner"
        }
    }

    /// Stateless: nothing to forget.
    fn reset(&mut self) {}

    fn act(&mut self, input: &ControlInput) -> Action {
        self.plan(input).action
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::Privileged;
    use crate::pedestrian_tracks::PedestrianTrack;
    use crate::test_fixtures::control_input;
    use approx::assert_relative_eq;
    use selfi_core::constants::{CONTROL_DT, TRACK_LENGTH};
    use selfi_core::pose_from_xyt;

    fn planner() -> SamplingPlanner {
        SamplingPlanner::new(SamplingPlannerConfig::default()).unwrap()
    }

    fn goal_ahead() -> Pose2 {
        pose_from_xyt(3.0, 0.0, 0.0)
    }

    fn cost_of(evals: &[PrimitiveEvaluation], a: Action) -> PrimitiveEvaluation {
        *evals.iter().find(|e| e.action == a).unwrap()
    }

    #[test]
    fn default_primitives_are_the_papers_fifteen() {
        let p = paper_primitives();
        assert_eq!(p.len(), 15);
        assert_eq!(p[0], Action::STOP);
        assert!(p.contains(&Action::new(0.5, -0.9)));
        assert!(p.contains(&Action::new(0.2, 0.6)));
    }

    #[test]
    fn goal_ahead_in_free_space_goes_straight_at_full_speed() {
        let mut planner = planner();
        let input = control_input(goal_ahead(), vec![], vec![], None);
        assert_eq!(planner.act(&input), Action::new(0.5, 0.0));
        // 8 steps at 0.5 m/s of 1/3 s: the last pose is at x = 4/3 m,
        // (3 - 4/3)^2 = 25/9 m^2 from the goal.
        let best = planner.plan(&input);
        assert_relative_eq!(best.poses[7].translation.x, 4.0 / 3.0, epsilon = 1e-5);
        assert_relative_eq!(best.total(), 25.0 / 9.0, epsilon = 1e-4);
        // Standing still costs the full 9 m^2.
        assert_relative_eq!(
            cost_of(&planner.evaluate(&input), Action::STOP).total(),
            9.0,
            epsilon = 1e-5
        );
    }

    #[test]
    fn goal_at_the_robot_stops() {
        let input = control_input(Pose2::identity(), vec![], vec![], None);
        assert_eq!(planner().plan(&input).action, Action::STOP);
    }

    #[test]
    fn goal_to_the_left_turns_left() {
        let input = control_input(pose_from_xyt(0.5, 1.0, 0.0), vec![], vec![], None);
        let a = planner().plan(&input).action;
        assert!(a.omega > 0.0, "chose {a:?}");
    }

    /// A wall of points across the path at x = 1.2 m, y in [-0.6, 0.6].
    fn wall() -> Vec<Vector2<f32>> {
        (0..=24)
            .map(|i| Vector2::new(1.2, -0.6 + 0.05 * i as f32))
            .collect()
    }

    #[test]
    fn wall_ahead_is_avoided() {
        let input = control_input(goal_ahead(), wall(), vec![], None);
        let p = planner();
        let evals = p.evaluate(&input);
        // Full speed straight ends at x = 1.33, on the wall.
        assert_eq!(cost_of(&evals, Action::new(0.5, 0.0)).obstacle_cost, 1000.0);
        // Slow straight ends at x = 0.533, 0.667 m from the wall: free.
        let slow = cost_of(&evals, Action::new(0.2, 0.0));
        assert_eq!(slow.obstacle_cost, 0.0);
        assert_relative_eq!(slow.goal_cost, (3.0f32 - 1.6 / 3.0).powi(2), epsilon = 1e-4);

        let best = p.plan(&input);
        assert_ne!(best.action, Action::new(0.5, 0.0));
        assert_eq!(best.obstacle_cost, 0.0);
        assert!(best.total() <= slow.total());
        for pose in &best.poses {
            let d = min_distance(&input.point_cloud, &pose.translation.vector).unwrap();
            assert!(d >= 0.5, "pose {pose:?} is {d} m from the wall");
        }
    }

    /// A pedestrian walking +y at 1 m/s that reaches (1, 0) in 6 steps (2 s):
    /// slot k (step t-7+k) at y = -2 - (7 - k)/3.
    fn crossing_pedestrian() -> PedestrianTrack {
        PedestrianTrack {
            id: 5,
            positions: std::array::from_fn(|k| {
                Vector2::new(1.0, -2.0 - (7 - k) as f32 * CONTROL_DT)
            }),
            valid: [true; TRACK_LENGTH],
            steps_since_seen: 0,
        }
    }

    #[test]
    fn crossing_pedestrian_is_avoided() {
        let p = planner();
        let input = control_input(goal_ahead(), vec![], vec![crossing_pedestrian()], None);
        let evals = p.evaluate(&input);
        // Straight at 0.5 m/s reaches x = 1 at step 6, when the pedestrian is
        // at (1, 0): inside the intimate distance.
        let straight = cost_of(&evals, Action::new(0.5, 0.0));
        assert_relative_eq!(straight.poses[5].translation.x, 1.0, epsilon = 1e-5);
        assert_eq!(straight.pedestrian_cost, 1000.0);
        let best = p.plan(&input);
        assert_eq!(best.pedestrian_cost, 0.0);
        assert_eq!(best.obstacle_cost, 0.0);
        assert_ne!(best.action, Action::new(0.5, 0.0));
        // The chosen plan keeps 1 m from the predicted pedestrian at every step.
        for (i, pose) in best.poses.iter().enumerate() {
            let ped = Vector2::new(1.0, -2.0 + (i + 1) as f32 * CONTROL_DT);
            assert!((pose.translation.vector - ped).norm() >= 1.0);
        }
        // Without the pedestrian it would go straight.
        let free = control_input(goal_ahead(), vec![], vec![], None);
        assert_eq!(p.plan(&free).action, Action::new(0.5, 0.0));
    }

    #[test]
    fn everything_colliding_still_takes_the_minimum() {
        // Points on a ring of radius 0.3 m: the first pose of every primitive
        // (at most 0.17 m from the centre), standing still included, is
        // within 0.5 m of a point.
        let ring: Vec<Vector2<f32>> = (0..36)
            .map(|i| {
                let a = i as f32 * std::f32::consts::TAU / 36.0;
                Vector2::new(0.3 * a.cos(), 0.3 * a.sin())
            })
            .collect();
        let p = planner();
        let input = control_input(goal_ahead(), ring, vec![], None);
        assert!(p.evaluate(&input).iter().all(|e| e.obstacle_cost == 1000.0));
        let best = p.plan(&input);
        // The goal term decides: full speed straight, 1000 + 25/9.
        assert_eq!(best.action, Action::new(0.5, 0.0));
        assert_relative_eq!(best.total(), 1000.0 + 25.0 / 9.0, epsilon = 1e-3);
    }

    #[test]
    fn privileged_goal_is_preferred_and_estimated_goal_is_the_fallback() {
        let mut p = planner();
        // Estimated goal ahead, true goal to the right.
        let privileged = Some(Privileged {
            local_goal_gt: pose_from_xyt(0.5, -1.0, 0.0),
        });
        let input = control_input(goal_ahead(), vec![], vec![], privileged);
        assert!(p.act(&input).omega < 0.0);
        assert_eq!(p.name(), "sampling-planner*");
        let no_gt = control_input(goal_ahead(), vec![], vec![], None);
        assert_eq!(p.act(&no_gt), Action::new(0.5, 0.0));

        let mut estimated_only = SamplingPlanner::new(SamplingPlannerConfig {
            use_privileged_goal: false,
            ..SamplingPlannerConfig::default()
        })
        .unwrap();
        assert_eq!(estimated_only.act(&input), Action::new(0.5, 0.0));
        assert_eq!(estimated_only.name(), "sampling-planner");
    }

    #[test]
    fn validate_names_the_field() {
        let cfg = SamplingPlannerConfig {
            primitives: vec![],
            ..SamplingPlannerConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(NavError::InvalidConfig {
                field: "SamplingPlannerConfig.primitives",
                ..
            })
        ));
        let cfg = SamplingPlannerConfig {
            pedestrian_radius: -1.0,
            ..SamplingPlannerConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(NavError::InvalidConfig {
                field: "SamplingPlannerConfig.pedestrian_radius",
                ..
            })
        ));
    }
}
