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
//!
//! **After a bump** (the project's addition, on by default, off with
//! `bumper_memory.enabled = false`): the bumper's contact is remembered as virtual
//! obstacle points that count towards `C_ob` at the body's radius, and while
//! no driving primitive clears them the planner turns in place. See
//! [`crate::bumper_memory`] for why and how.

use nalgebra::Vector2;
use selfi_core::constants::{FOOTPRINT_RADIUS, HORIZON, INTIMATE_DISTANCE};
use selfi_core::{Action, Pose2};
use serde::{Deserialize, Serialize};

use crate::bumper_memory::{BumperMemory, BumperMemoryConfig};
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
    /// Remember bumps and turn in place away from them (default: on, with
    /// [`BumperMemoryConfig::default`]; `enabled = false` is the planner as
    /// the paper describes it, which pushes on after a bump).
    pub bumper_memory: BumperMemoryConfig,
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
            bumper_memory: BumperMemoryConfig::default(),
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
        self.bumper_memory.validate()?;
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
    /// `C_ob` or `0` (the cloud, or a remembered bump).
    pub obstacle_cost: f32,
    /// Whether a pose comes within the bumper memory's radius of a
    /// remembered bump (then `obstacle_cost` is `C_ob`).
    pub hits_bump: bool,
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
    /// Remembered bumps (empty unless `bumper_memory` is enabled).
    memory: BumperMemory,
    /// The side (`+1` left, `-1` right) of a turn-in-place recovery in
    /// progress; kept until a driving primitive is free, so the robot does not
    /// swing back and forth.
    recovery_side: Option<f32>,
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
            memory: BumperMemory::default(),
            recovery_side: None,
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

    /// The remembered bumps.
    pub fn bumper_memory(&self) -> &BumperMemory {
        &self.memory
    }

    /// Cost of every primitive, in the order of the configuration, against
    /// the cloud, the pedestrians and the bumps remembered so far.
    pub fn evaluate(&self, input: &ControlInput) -> Vec<PrimitiveEvaluation> {
        let goal = self.goal(input).translation.vector;
        let bumps = self.memory.in_robot_frame(&input.pose);
        let bump_radius = self.config.bumper_memory.radius;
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
                let hits_bump = positions
                    .iter()
                    .any(|p| min_distance(&bumps, p).is_some_and(|d| d < bump_radius));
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
                    hits_bump,
                    obstacle_cost: if hits_obstacle || hits_bump {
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
        least_cost(&self.evaluate(input))
    }
}

/// The evaluation of least total cost (the first one on ties).
fn least_cost(evaluations: &[PrimitiveEvaluation]) -> PrimitiveEvaluation {
    let mut best = evaluations[0];
    for e in &evaluations[1..] {
        if e.total().total_cmp(&best.total()).is_lt() {
            best = *e;
        }
    }
    best
}

impl<P: PedestrianPredictor> Controller for SamplingPlanner<P> {
    fn name(&self) -> &str {
        if self.config.use_privileged_goal {
            "sampling-planner*"
        } else {
            "sampling-planner"
        }
    }

    /// Forget the remembered bumps and any recovery in progress.
    fn reset(&mut self) {
        self.memory.clear();
        self.recovery_side = None;
    }

    fn act(&mut self, input: &ControlInput) -> Action {
        let memory = self.config.bumper_memory.clone();
        if !memory.enabled {
            return self.plan(input).action;
        }
        let obs = &input.observation;
        self.memory
            .update(&memory, obs.time, &input.pose, obs.events.collision);
        let evaluations = self.evaluate(input);
        let mut driving = evaluations.iter().filter(|e| e.action.v > 0.0).peekable();
        let boxed_in = driving.peek().is_some() && driving.all(|e| e.hits_bump);
        if !boxed_in {
            self.recovery_side = None;
            return least_cost(&evaluations).action;
        }
        let goal_side = if self.goal(input).translation.y < 0.0 {
            -1.0
        } else {
            1.0
        };
        let side = *self.recovery_side.get_or_insert(goal_side);
        Action::new(0.0, side * memory.turn_rate)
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

    /// The robot at map pose `pose`, the goal 3 m ahead of the origin along
    /// +x, nothing in the cloud, the bumper as given.
    fn bumped_input(pose: Pose2, time: f32, bumped: bool) -> ControlInput {
        let goal = pose.inverse() * pose_from_xyt(3.0, 0.0, 0.0);
        let mut input = control_input(goal, vec![], vec![], None);
        input.pose = pose;
        input.observation.time = time;
        input.observation.events.collision = bumped;
        input
    }

    #[test]
    fn after_a_head_on_bump_it_turns_in_place_then_drives_clear_of_it() {
        let mut p = planner();
        // An unseen obstacle just ahead: the bumper fires, the cloud is empty.
        let start = Pose2::identity();
        let first = p.act(&bumped_input(start, 0.0, true));
        assert_eq!(p.bumper_memory().len(), 5);
        // Goal straight ahead (y = 0): the recovery turns left, in place.
        assert_eq!(first, Action::new(0.0, 0.9));
        // Turn as commanded, 0.3 rad a step, until it drives again.
        let mut heading = 0.0f32;
        let mut turns = 1;
        let driving = loop {
            heading += 0.3;
            let pose = pose_from_xyt(0.0, 0.0, heading);
            // After the first turns the goal lies to the right; the side is
            // kept, so the robot does not swing back into the bump.
            let a = p.act(&bumped_input(pose, 0.33 * turns as f32, false));
            if a.v > 0.0 {
                break (pose, a);
            }
            assert_eq!(a, Action::new(0.0, 0.9), "turn {turns}");
            turns += 1;
            assert!(turns < 12, "still turning after {turns} steps");
        };
        let (pose, _) = driving;
        let best = p.plan(&bumped_input(pose, 0.33 * turns as f32, false));
        assert!(!best.hits_bump);
        assert_eq!(best.obstacle_cost, 0.0);
        let bumps = p.bumper_memory().in_robot_frame(&pose);
        for q in &best.poses {
            let d = min_distance(&bumps, &q.translation.vector).unwrap();
            assert!(d >= 0.3, "planned pose {q:?} is {d} m from the bump");
        }
        // Forgetting: a reset clears the memory.
        p.reset();
        assert!(p.bumper_memory().is_empty());
    }

    #[test]
    fn the_goal_side_chooses_the_turn_and_without_memory_it_pushes_on() {
        let mut p = planner();
        let mut input = bumped_input(Pose2::identity(), 0.0, true);
        input.local_goal = pose_from_xyt(3.0, -0.5, 0.0);
        assert_eq!(p.act(&input), Action::new(0.0, -0.9));

        let mut paper = SamplingPlanner::new(SamplingPlannerConfig {
            bumper_memory: BumperMemoryConfig {
                enabled: false,
                ..BumperMemoryConfig::default()
            },
            ..SamplingPlannerConfig::default()
        })
        .unwrap();
        let input = bumped_input(Pose2::identity(), 0.0, true);
        assert_eq!(paper.act(&input), Action::new(0.5, 0.0));
        assert!(paper.bumper_memory().is_empty());
    }

    #[test]
    fn a_bump_behind_does_not_stop_it() {
        let mut p = planner();
        // Bumped while facing -x, then turned around to face the goal.
        p.act(&bumped_input(
            pose_from_xyt(0.0, 0.0, std::f32::consts::PI),
            0.0,
            true,
        ));
        let a = p.act(&bumped_input(Pose2::identity(), 0.33, false));
        assert_eq!(a, Action::new(0.5, 0.0));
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
