//! The crowd: spawning, ORCA planning and constrained integration of all
//! pedestrians of a scenario.

use std::borrow::Cow;
use std::collections::VecDeque;

use dodgy_2d::{Agent, AvoidanceOptions, Vec2};
use nalgebra::{Point2, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use selfi_core::PedestrianState;
use selfi_core::constants::{PEDESTRIAN_RADIUS, ROBOT_BODY_RADIUS};

use super::crowd_config::CrowdConfig;
use super::orca_obstacles::{OrcaObstacles, outward_normal, push_out_of_static};
use super::pedestrian::Pedestrian;
use super::robot_agent::RobotAgent;
use super::spawn_schedule::{PedestrianPlan, spawn_schedule};
use crate::scenario::Scenario;
use crate::world::StaticWorld;

/// ChaCha stream of the crowd's random draws (speeds, colours), so that they
/// never depend on robot or sensor randomness.
pub const CROWD_RNG_STREAM: u64 = 101;

/// ChaCha stream of the crowd's attention draws (who is inattentive), apart
/// from [`CROWD_RNG_STREAM`] so that the speeds and colours of a seed are the
/// same whatever [`CrowdConfig::inattentive_share`] is.
pub const ATTENTION_RNG_STREAM: u64 = 102;

/// Surface distance (m) beyond the body radius within which static obstacles
/// are cached for the per-sub-step contact test; the cache is refreshed once
/// the pedestrian has moved `CONTACT_CACHE_MARGIN - 0.05` m from where it was
/// built.
const CONTACT_CACHE_MARGIN: f32 = 0.5;

/// Safety skin on the contact-free radius (m), against rounding.
const FREE_RADIUS_SKIN: f32 = 1e-3;

/// Free space (m) required around an entry point beyond body contact before a
/// pedestrian spawns there.
const SPAWN_CLEARANCE: f32 = 0.1;

/// What blocked a pedestrian's sub-step move.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Blocker {
    Static(usize),
    Robot,
    Pedestrian(usize),
}

/// All pedestrians of a scenario and those still to come.
///
/// Determinism: everything depends only on the scenario, the world, the
/// config, the seed and the robot states passed to [`Crowd::substep`]; with no
/// robot passed, trajectories depend on nothing the robot does.
///
/// Imperfect avoidance (SPEC S2.4): the pedestrians plan against the robot as
/// it was [`CrowdConfig::reaction_time`] ago, the inattentive ones only once
/// they have noticed it, and their walking velocity changes by at most
/// [`CrowdConfig::max_acceleration`]. The hard non-overlap constraint of
/// [`Crowd::substep`] uses the robot's current body, so a pedestrian never
/// walks into the robot; only the robot's own motion can make contact.
#[derive(Debug)]
pub struct Crowd {
    config: CrowdConfig,
    obstacles: OrcaObstacles,
    /// Not yet spawned, by spawn time.
    waiting: Vec<PedestrianPlan>,
    /// In the scene, by id.
    pedestrians: Vec<Pedestrian>,
    substeps: u64,
    time: f64,
    scratch: Vec<usize>,
    /// The robot passed to the last sub-steps, oldest first, as long as the
    /// reaction time needs (`None`: absent in that sub-step).
    robot_history: VecDeque<Option<RobotAgent>>,
}

impl Crowd {
    /// The crowd of `scenario` in `world` (built from the same scenario),
    /// drawing speeds and colours from `seed` (stream [`CROWD_RNG_STREAM`])
    /// and who is inattentive from stream [`ATTENTION_RNG_STREAM`].
    pub fn new(scenario: &Scenario, world: &StaticWorld, config: CrowdConfig, seed: u64) -> Self {
        let stream = |s: u64| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(s);
            rng
        };
        let waiting = spawn_schedule(
            scenario,
            &config,
            &mut stream(CROWD_RNG_STREAM),
            &mut stream(ATTENTION_RNG_STREAM),
        );
        Self {
            config,
            obstacles: OrcaObstacles::new(world),
            waiting,
            pedestrians: Vec::new(),
            substeps: 0,
            time: 0.0,
            scratch: Vec::new(),
            robot_history: VecDeque::new(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &CrowdConfig {
        &self.config
    }

    /// Pedestrians in the scene, by id.
    pub fn pedestrians(&self) -> &[Pedestrian] {
        &self.pedestrians
    }

    /// Pedestrians not yet spawned.
    pub fn waiting(&self) -> usize {
        self.waiting.len()
    }

    /// Simulated time since construction (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Ground-truth states of the pedestrians in the scene, by id.
    pub fn states(&self) -> Vec<PedestrianState> {
        self.pedestrians.iter().map(Pedestrian::state).collect()
    }

    /// Positions of the pedestrians in the scene (m), into `out`.
    pub fn positions_into(&self, out: &mut Vec<Point2<f32>>) {
        out.clear();
        out.extend(self.pedestrians.iter().map(|p| p.position));
    }

    /// Advance one physics sub-step of `dt` seconds. `robot` is the robot
    /// after its own sub-step, or `None` for a crowd that does not see it
    /// (counterfactual run).
    ///
    /// The plan sees the robot as it was `reaction_time` ago; the moves are
    /// checked against its current body: a pedestrian blocked by the robot
    /// slides along it or stops, touching at most, never overlapping. That is
    /// not a contact: contacts are the robot's moves into a pedestrian.
    pub fn substep(&mut self, world: &StaticWorld, dt: f32, robot: Option<&RobotAgent>) {
        let perceived = self.perceive(robot, dt);
        let interval = u64::from(self.config.orca_interval_substeps);
        if self.substeps.is_multiple_of(interval) {
            self.plan(world, perceived.as_ref(), dt * interval as f32);
        }
        self.spawn_due(world, robot);
        for i in 0..self.pedestrians.len() {
            self.integrate(i, world, dt, robot);
        }
        self.pedestrians.retain(|p| !p.follower.finished());
        self.substeps += 1;
        self.time += f64::from(dt);
    }

    /// Record `robot` and return the robot as the pedestrians perceive it:
    /// as it was `reaction_time` (rounded to sub-steps of `dt`) ago, or as
    /// first seen when the record is shorter.
    fn perceive(&mut self, robot: Option<&RobotAgent>, dt: f32) -> Option<RobotAgent> {
        let delay = (self.config.reaction_time / dt).round() as usize;
        self.robot_history.push_back(robot.copied());
        while self.robot_history.len() > delay + 1 {
            self.robot_history.pop_front();
        }
        self.robot_history.front().copied().flatten()
    }

    /// Spawn every due pedestrian whose entry point is free.
    fn spawn_due(&mut self, world: &StaticWorld, robot: Option<&RobotAgent>) {
        let now = self.time as f32 + 1e-6;
        let mut k = 0;
        while k < self.waiting.len() {
            if self.waiting[k].spawn_time > now {
                break;
            }
            let entry = self.waiting[k].route[0];
            let free = push_out_of_static(world, entry, PEDESTRIAN_RADIUS).filter(|q| {
                let ped_clear = 2.0 * PEDESTRIAN_RADIUS + SPAWN_CLEARANCE;
                let robot_clear = ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS + SPAWN_CLEARANCE;
                self.pedestrians
                    .iter()
                    .all(|p| (p.position - q).norm() >= ped_clear)
                    && robot.is_none_or(|r| (r.position - q).norm() >= robot_clear)
            });
            match free {
                Some(q) => {
                    let plan = self.waiting.remove(k);
                    let ped = Pedestrian::spawn(&plan, q);
                    let at = self.pedestrians.partition_point(|p| p.id < ped.id);
                    self.pedestrians.insert(at, ped);
                }
                None => k += 1,
            }
        }
    }

    /// ORCA plan for every pedestrian from a snapshot of the current state and
    /// the `perceived` robot (each pedestrian who attends to it avoids it);
    /// the velocities are aimed at for `horizon` seconds.
    fn plan(&mut self, world: &StaticWorld, perceived: Option<&RobotAgent>, horizon: f32) {
        let cfg = &self.config;
        let agents: Vec<Agent> = self
            .pedestrians
            .iter()
            .map(|p| Agent {
                position: vec2(p.position.coords),
                velocity: vec2(p.velocity),
                radius: PEDESTRIAN_RADIUS + cfg.personal_space,
                avoidance_responsibility: 1.0,
            })
            .collect();
        let robot_agent = perceived.map(|r| Agent {
            position: vec2(r.position.coords),
            velocity: vec2(r.velocity),
            radius: ROBOT_BODY_RADIUS + cfg.robot_clearance,
            // Non-cooperating: the pedestrians take full responsibility.
            avoidance_responsibility: 0.0,
        });
        let options = AvoidanceOptions {
            obstacle_margin: PEDESTRIAN_RADIUS + cfg.obstacle_margin,
            time_horizon: cfg.time_horizon,
            obstacle_time_horizon: cfg.obstacle_time_horizon,
        };
        let mut near: Vec<(f32, usize)> = Vec::new();
        let mut neighbours: Vec<Cow<'_, Agent>> = Vec::new();
        let mut obstacles = Vec::new();
        for i in 0..self.pedestrians.len() {
            let robot = self.pedestrians[i].attend(perceived, cfg);
            let pref = self.pedestrians[i].preferred_velocity(robot, world, horizon, cfg);
            let ped = &self.pedestrians[i];
            let max_speed = ped.speed * cfg.max_speed_factor;
            near.clear();
            let r2 = cfg.neighbour_distance * cfg.neighbour_distance;
            for (j, other) in self.pedestrians.iter().enumerate() {
                let d2 = (other.position - ped.position).norm_squared();
                if j != i && d2 < r2 {
                    near.push((d2, j));
                }
            }
            near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            near.truncate(cfg.max_neighbours);
            neighbours.clear();
            neighbours.extend(near.iter().map(|&(_, j)| Cow::Borrowed(&agents[j])));
            if let (Some(r), Some(ra)) = (robot, &robot_agent)
                && (r.position - ped.position).norm_squared() < r2
            {
                neighbours.push(Cow::Borrowed(ra));
            }
            world.overlapping_disc(ped.position, cfg.obstacle_range, &mut self.scratch);
            obstacles.clear();
            obstacles.extend(
                self.scratch
                    .iter()
                    .map(|&k| Cow::Borrowed(self.obstacles.get(k))),
            );
            let v = agents[i].compute_avoiding_velocity(
                &neighbours,
                &obstacles,
                vec2(pref),
                max_speed,
                horizon,
                &options,
            );
            let v = Vector2::new(v.x, v.y);
            let planned = if v.x.is_finite() && v.y.is_finite() {
                v.cap_magnitude(max_speed)
            } else {
                Vector2::zeros()
            };
            self.pedestrians[i].planned_velocity = planned;
        }
    }

    /// Move pedestrian `i` over `dt` toward its planned velocity, changing
    /// its velocity by at most `max_acceleration * dt`, never into a static
    /// collider, another pedestrian or the robot's current body: a blocked
    /// move slides along the blocking surface, or is dropped.
    fn integrate(&mut self, i: usize, world: &StaticWorld, dt: f32, robot: Option<&RobotAgent>) {
        let ped = &self.pedestrians[i];
        let p = ped.position;
        let change =
            (ped.planned_velocity - ped.velocity).cap_magnitude(self.config.max_acceleration * dt);
        let step = (ped.velocity + change) * dt;
        if step == Vector2::zeros() {
            self.pedestrians[i].velocity = Vector2::zeros();
            return;
        }
        self.refresh_contact_cache(i, world, p + step);
        let mut next = p + step;
        if let Some(b) = self.blocker(i, &next, world, robot) {
            let n = self.normal(b, &next, world, robot);
            let into = step.dot(&n).min(0.0);
            let slide = step - n * into;
            next = p + slide;
            if self.blocker(i, &next, world, robot).is_some() {
                next = p;
            }
        }
        let ped = &mut self.pedestrians[i];
        ped.velocity = (next - p) / dt;
        ped.position = next;
    }

    fn refresh_contact_cache(&mut self, i: usize, world: &StaticWorld, target: Point2<f32>) {
        let ped = &mut self.pedestrians[i];
        if (target - ped.contact_cache_centre).norm() < CONTACT_CACHE_MARGIN - 0.05 {
            return;
        }
        world.overlapping_disc(
            target,
            PEDESTRIAN_RADIUS + CONTACT_CACHE_MARGIN,
            &mut ped.contact_cache,
        );
        ped.contact_cache_centre = target;
        // Within this distance of the centre no static collider can be touched.
        ped.contact_free_radius = ped
            .contact_cache
            .iter()
            .map(|&k| world.obstacles()[k].collider.distance(&target) - PEDESTRIAN_RADIUS)
            .fold(CONTACT_CACHE_MARGIN, f32::min)
            - FREE_RADIUS_SKIN;
    }

    /// First thing a body at `q` would overlap (pedestrian `i` excluded).
    fn blocker(
        &self,
        i: usize,
        q: &Point2<f32>,
        world: &StaticWorld,
        robot: Option<&RobotAgent>,
    ) -> Option<Blocker> {
        let ped = &self.pedestrians[i];
        // The cache covers `q` only near its centre; fall back to a full query.
        let moved = (q - ped.contact_cache_centre).norm();
        if moved < ped.contact_free_radius {
            // Closer to the centre than any static surface allows: free.
        } else if moved < CONTACT_CACHE_MARGIN {
            for &k in &ped.contact_cache {
                if world.obstacles()[k].collider.distance(q) < PEDESTRIAN_RADIUS {
                    return Some(Blocker::Static(k));
                }
            }
        } else {
            let mut hits = Vec::new();
            world.overlapping_disc(*q, PEDESTRIAN_RADIUS, &mut hits);
            if let Some(&k) = hits.first() {
                return Some(Blocker::Static(k));
            }
        }
        if let Some(r) = robot {
            let c = ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS;
            if (r.position - q).norm_squared() < c * c {
                return Some(Blocker::Robot);
            }
        }
        let c2 = (2.0 * PEDESTRIAN_RADIUS).powi(2);
        self.pedestrians
            .iter()
            .enumerate()
            .find(|&(j, o)| j != i && (o.position - q).norm_squared() < c2)
            .map(|(j, _)| Blocker::Pedestrian(j))
    }

    /// Unit normal pushing a body at `q` away from `b`.
    fn normal(
        &self,
        b: Blocker,
        q: &Point2<f32>,
        world: &StaticWorld,
        robot: Option<&RobotAgent>,
    ) -> Vector2<f32> {
        let away = |c: Point2<f32>| (q - c).try_normalize(1e-9).unwrap_or_else(Vector2::x);
        match b {
            Blocker::Static(k) => outward_normal(&world.obstacles()[k].collider, q),
            Blocker::Robot => away(robot.map_or(*q, |r| r.position)),
            Blocker::Pedestrian(j) => away(self.pedestrians[j].position),
        }
    }
}

fn vec2(v: Vector2<f32>) -> Vec2 {
    Vec2::new(v.x, v.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hall() -> Scenario {
        Scenario::from_toml_str(
            r#"
name = "hall"
[[walls]]
points = [[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]]
closed = true
[route]
waypoints = [[0.0, 5.0], [0.0, 8.0], [3.0, 8.0], [3.0, 5.0], [0.0, 5.0]]
[[pedestrians]]
route = [[-6.0, 0.0], [7.0, 0.0]]
speed = 1.0
mode = "once"
"#,
            "hall",
        )
        .unwrap()
    }

    const DT: f32 = 1.0 / 30.0;

    #[test]
    fn a_robot_appearing_in_front_blocks_the_move() {
        let s = hall();
        let world = StaticWorld::build(&s, crate::scenario::ObstacleSet::None, 0);
        let mut crowd = Crowd::new(&s, &world, CrowdConfig::default(), 0);
        // Walk up to speed (1 m/s after 0.5 s at 2 m/s^2) with no robot.
        for _ in 0..30 {
            crowd.substep(&world, DT, None);
        }
        let p = crowd.pedestrians()[0].position();
        // Between two plans the robot appears just ahead, touching distance:
        // too late to be perceived, the hard constraint alone stops the move.
        let robot = RobotAgent {
            position: p + Vector2::new(ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS + 0.01, 0.0),
            velocity: Vector2::zeros(),
        };
        for _ in 0..3 {
            crowd.substep(&world, DT, Some(&robot));
            let q = crowd.pedestrians()[0].position();
            assert!((q - robot.position).norm() >= ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS);
        }
        assert!(
            crowd.pedestrians()[0].position().x > p.x,
            "it moved up to the body"
        );
    }

    #[test]
    fn the_robot_is_perceived_one_reaction_time_late() {
        let s = hall();
        let world = StaticWorld::build(&s, crate::scenario::ObstacleSet::None, 0);
        let mut crowd = Crowd::new(&s, &world, CrowdConfig::default(), 0);
        let at = |k: usize| RobotAgent {
            position: Point2::new(k as f32, 0.0),
            velocity: Vector2::new(1.0, 0.0),
        };
        // 0.5 s = 15 sub-steps of 1/30 s.
        for k in 0..40 {
            let seen = crowd.perceive(Some(&at(k)), DT);
            assert_eq!(seen, Some(at(k.saturating_sub(15))), "sub-step {k}");
        }
        // A robot that leaves is still seen for the reaction time.
        for k in 40..70 {
            let seen = crowd.perceive(None, DT);
            assert_eq!(seen, (k < 55).then(|| at(k - 15)), "sub-step {k}");
        }
        let instant = CrowdConfig {
            reaction_time: 0.0,
            ..CrowdConfig::default()
        };
        let mut crowd = Crowd::new(&s, &world, instant, 0);
        assert_eq!(crowd.perceive(Some(&at(3)), DT), Some(at(3)));
    }

    #[test]
    fn walking_velocity_changes_by_at_most_the_acceleration_bound() {
        let s = hall();
        let world = StaticWorld::build(&s, crate::scenario::ObstacleSet::None, 0);
        let cfg = CrowdConfig::default();
        let bound = cfg.max_acceleration * DT;
        let mut crowd = Crowd::new(&s, &world, cfg, 0);
        let mut last = Vector2::zeros();
        let mut fastest = 0.0f32;
        for _ in 0..(10 * 30) {
            crowd.substep(&world, DT, None);
            let Some(p) = crowd.pedestrians().first() else {
                break;
            };
            let v = p.velocity();
            assert!(
                (v - last).norm() <= bound + 1e-5,
                "{} > {bound}",
                (v - last).norm()
            );
            fastest = fastest.max(v.norm());
            last = v;
        }
        assert!(fastest > 0.99, "it reached its speed: {fastest}");
    }

    #[test]
    fn spawn_waits_while_the_entry_point_is_occupied() {
        let s = hall();
        let world = StaticWorld::build(&s, crate::scenario::ObstacleSet::None, 0);
        let mut crowd = Crowd::new(&s, &world, CrowdConfig::default(), 0);
        let robot = RobotAgent {
            position: Point2::new(-6.2, 0.0),
            velocity: Vector2::zeros(),
        };
        for _ in 0..30 {
            crowd.substep(&world, DT, Some(&robot));
        }
        assert_eq!(crowd.pedestrians().len(), 0);
        assert_eq!(crowd.waiting(), 1);
        crowd.substep(&world, DT, None);
        assert_eq!(crowd.pedestrians().len(), 1);
    }

    #[test]
    fn once_pedestrians_leave_at_the_end() {
        let s = hall();
        let world = StaticWorld::build(&s, crate::scenario::ObstacleSet::None, 0);
        let mut crowd = Crowd::new(&s, &world, CrowdConfig::default(), 0);
        // 13 m at 1 m/s.
        for _ in 0..(16 * 30) {
            crowd.substep(&world, DT, None);
        }
        assert!(crowd.pedestrians().is_empty());
        assert_eq!(crowd.waiting(), 0);
    }

    #[test]
    fn pedestrians_near_a_wall_are_pushed_out_at_spawn() {
        // Route validation allows 0.2 m of clearance, less than the body radius.
        let s = Scenario::from_toml_str(
            r#"
name = "tight"
[[walls]]
points = [[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]]
closed = true
[route]
waypoints = [[0.0, 5.0], [0.0, 8.0], [3.0, 8.0], [3.0, 5.0], [0.0, 5.0]]
[[pedestrians]]
route = [[-9.7, -9.7], [5.0, -9.7]]
"#,
            "tight",
        )
        .unwrap();
        let world = StaticWorld::build(&s, crate::scenario::ObstacleSet::None, 0);
        let mut crowd = Crowd::new(&s, &world, CrowdConfig::default(), 0);
        for _ in 0..90 {
            crowd.substep(&world, DT, None);
            let p = crowd.pedestrians()[0].position();
            assert!(world.distance_to_static(p, 5.0) >= PEDESTRIAN_RADIUS);
        }
        assert!(crowd.pedestrians()[0].position().x > -8.5, "it walks");
    }

    #[test]
    fn walks_around_a_box_lying_head_on_on_the_route() {
        // Regression: ORCA alone stops the pedestrian in front of the box.
        let s = Scenario::from_toml_str(
            r#"
name = "bag"
[[walls]]
points = [[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]]
closed = true
[[small_objects]]
shape = { type = "box", center = [0.0, 0.0], size = [0.4, 0.6] }
[route]
waypoints = [[0.0, 5.0], [0.0, 8.0], [3.0, 8.0], [3.0, 5.0], [0.0, 5.0]]
[[pedestrians]]
route = [[-6.0, 0.0], [7.0, 0.0]]
speed = 1.0
mode = "once"
"#,
            "bag",
        )
        .unwrap();
        let world = StaticWorld::build(&s, crate::scenario::ObstacleSet::None, 0);
        let mut crowd = Crowd::new(&s, &world, CrowdConfig::default(), 0);
        let mut passed = false;
        for _ in 0..(12 * 30) {
            crowd.substep(&world, DT, None);
            let Some(p) = crowd.pedestrians().first() else {
                break;
            };
            assert!(world.distance_to_static(p.position(), 5.0) >= PEDESTRIAN_RADIUS);
            passed |= p.position().x > 2.0;
        }
        assert!(passed, "the pedestrian got past the box");
    }
}
