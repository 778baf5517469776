//! One pedestrian: body state, route progress, attention and how they yield
//! to the robot.

use nalgebra::{Point2, Vector2};
use selfi_core::PedestrianState;
use selfi_core::constants::{PEDESTRIAN_RADIUS, ROBOT_BODY_RADIUS};

use super::crowd_config::CrowdConfig;
use super::orca_obstacles::outward_normal;
use super::robot_agent::RobotAgent;
use super::route_follower::RouteFollower;
use super::spawn_schedule::PedestrianPlan;
use crate::world::StaticWorld;

/// How a pedestrian currently deals with the robot (paper, appendix
/// "Reproducible comparisons": slow down or stop when it blocks the way, go
/// around it when it does not give way, then come back to the route).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum YieldState {
    /// Walking the route; the robot is not in the way.
    Walking,
    /// The robot blocks the way: slowing down or stopped, for `waited` seconds.
    Waiting {
        /// Time spent waiting so far (s).
        waited: f32,
    },
    /// Patience ran out: walking around the robot at full speed, on `side`
    /// (`+1` left, `-1` right of the route direction), until it is behind.
    Passing {
        /// Passing side: `+1.0` left, `-1.0` right.
        side: f32,
    },
}

/// A pedestrian in the scene.
#[derive(Debug, Clone)]
pub struct Pedestrian {
    pub(crate) id: u32,
    pub(crate) position: Point2<f32>,
    /// Actual velocity over the last sub-step (m/s).
    pub(crate) velocity: Vector2<f32>,
    /// Velocity chosen by the last ORCA plan, held until the next (m/s).
    pub(crate) planned_velocity: Vector2<f32>,
    pub(crate) speed: f32,
    pub(crate) color: [u8; 3],
    pub(crate) follower: RouteFollower,
    pub(crate) yield_state: YieldState,
    /// Ignores the robot until noticing it (drawn at spawn).
    pub(crate) inattentive: bool,
    /// An inattentive pedestrian has noticed the robot and is avoiding it.
    pub(crate) noticed: bool,
    /// Static obstacles near `contact_cache_centre`, for the hard contact test.
    pub(crate) contact_cache: Vec<usize>,
    pub(crate) contact_cache_centre: Point2<f32>,
    /// No static collider is within the body radius of a point closer than
    /// this to `contact_cache_centre` (m).
    pub(crate) contact_free_radius: f32,
    /// Walking around a static obstacle: the side and the seconds left on it.
    detour: Option<Detour>,
    /// Time spent nearly stopped while wanting to walk (s).
    stalled: f32,
}

/// A committed way around a static obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Detour {
    /// `+1` along the obstacle surface to the left, `-1` to the right.
    side: f32,
    /// Seconds left on this side.
    time_left: f32,
}

impl Pedestrian {
    /// A pedestrian entering the scene at `position` (at rest).
    pub(crate) fn spawn(plan: &PedestrianPlan, position: Point2<f32>) -> Self {
        Self {
            id: plan.id,
            position,
            velocity: Vector2::zeros(),
            planned_velocity: Vector2::zeros(),
            speed: plan.speed,
            color: plan.color,
            follower: RouteFollower::new(&plan.route, plan.mode, plan.dwell),
            yield_state: YieldState::Walking,
            inattentive: plan.inattentive,
            noticed: false,
            contact_cache: Vec::new(),
            // Far away, so the first sub-step refreshes the cache.
            contact_cache_centre: Point2::new(f32::INFINITY, f32::INFINITY),
            contact_free_radius: 0.0,
            detour: None,
            stalled: 0.0,
        }
    }

    /// Stable identity within the scenario.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Centre of the body in the world frame (m).
    pub fn position(&self) -> Point2<f32> {
        self.position
    }

    /// Velocity over the last sub-step (m/s).
    pub fn velocity(&self) -> Vector2<f32> {
        self.velocity
    }

    /// Preferred walking speed (m/s).
    pub fn preferred_speed(&self) -> f32 {
        self.speed
    }

    /// Clothing colour (sRGB).
    pub fn color(&self) -> [u8; 3] {
        self.color
    }

    /// How the pedestrian currently deals with the robot.
    pub fn yield_state(&self) -> YieldState {
        self.yield_state
    }

    /// Whether this pedestrian is one of the inattentive share
    /// ([`CrowdConfig::inattentive_share`]).
    pub fn inattentive(&self) -> bool {
        self.inattentive
    }

    /// Whether the pedestrian currently takes the robot into account: always
    /// for the attentive, after noticing it for the inattentive.
    pub fn attends_to_robot(&self) -> bool {
        !self.inattentive || self.noticed
    }

    /// Progress along the scripted route.
    pub fn route(&self) -> &RouteFollower {
        &self.follower
    }

    /// Ground-truth state.
    pub fn state(&self) -> PedestrianState {
        PedestrianState {
            id: self.id,
            position: self.position.coords,
            velocity: self.velocity,
        }
    }

    /// The robot as this pedestrian takes it into account, given the robot
    /// they `perceive` (already delayed by the reaction time): an inattentive
    /// pedestrian notices it within [`CrowdConfig::notice_distance`] of
    /// their body surface and forgets it beyond
    /// [`CrowdConfig::forget_distance`].
    pub(crate) fn attend<'a>(
        &mut self,
        perceived: Option<&'a RobotAgent>,
        cfg: &CrowdConfig,
    ) -> Option<&'a RobotAgent> {
        let Some(robot) = perceived else {
            self.noticed = false;
            return None;
        };
        if !self.inattentive {
            return Some(robot);
        }
        let gap = (robot.position - self.position).norm() - ROBOT_BODY_RADIUS - PEDESTRIAN_RADIUS;
        if gap < cfg.notice_distance {
            self.noticed = true;
        } else if gap > cfg.forget_distance {
            self.noticed = false;
        }
        self.noticed.then_some(robot)
    }

    /// Preferred velocity for the next plan (m/s): along the route, slowed
    /// down or stopped while waiting for a blocking robot, aimed beside the
    /// robot while passing it. Updates the route progress and the yield state
    /// over `dt` seconds.
    pub(crate) fn preferred_velocity(
        &mut self,
        robot: Option<&RobotAgent>,
        world: &StaticWorld,
        dt: f32,
        cfg: &CrowdConfig,
    ) -> Vector2<f32> {
        let dir = self
            .follower
            .update(&self.position, dt, cfg.waypoint_radius, cfg.lookahead);
        let Some(robot) = robot else {
            self.yield_state = YieldState::Walking;
            return self.steer_around_static(dir * self.speed, world, dt, cfg);
        };
        self.update_yield(dir, robot, world, dt, cfg);
        let rel = robot.position - self.position;
        let contact = ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS;
        let pref = match self.yield_state {
            YieldState::Walking => dir * self.speed,
            YieldState::Waiting { .. } if rel.norm() - contact < cfg.stop_gap => Vector2::zeros(),
            YieldState::Waiting { .. } => dir * (self.speed * cfg.yield_speed_factor),
            YieldState::Passing { side } => {
                let aim = self.passing_point(robot, side, cfg);
                (aim - self.position).try_normalize(1e-6).unwrap_or(dir) * self.speed
            }
        };
        self.steer_around_static(pref, world, dt, cfg)
    }

    /// Turn a preferred velocity that runs (nearly) head-on into a close
    /// static obstacle along its surface, so that ORCA, which only removes the
    /// velocity component into the obstacle, does not bring the pedestrian to
    /// a standstill in front of, e.g., a bag lying on their route.
    ///
    /// The side is the one the velocity already leans to, else the shorter way
    /// around the obstacle's centre, else the left; it is kept for
    /// [`DETOUR_COMMIT`] seconds. A pedestrian that still stalls for
    /// [`STALL_TIME`] (wedged between the obstacle and a wall) switches to the
    /// other side.
    fn steer_around_static(
        &mut self,
        pref: Vector2<f32>,
        world: &StaticWorld,
        dt: f32,
        cfg: &CrowdConfig,
    ) -> Vector2<f32> {
        let speed = pref.norm();
        if let Some(d) = &mut self.detour {
            d.time_left -= dt;
            if d.time_left <= 0.0 {
                self.detour = None;
            }
        }
        let walking = speed > 0.0 && !matches!(self.yield_state, YieldState::Waiting { .. });
        if walking && self.velocity.norm() < STALL_SPEED_FRACTION * speed {
            self.stalled += dt;
        } else {
            self.stalled = 0.0;
        }
        if speed == 0.0 {
            return pref;
        }
        let probe = PEDESTRIAN_RADIUS + cfg.obstacle_margin + STATIC_STEER_DISTANCE;
        let Some((k, _)) = world.nearest_static(self.position, probe) else {
            return pref;
        };
        let collider = &world.obstacles()[k].collider;
        let n = outward_normal(collider, &self.position);
        let u = pref / speed;
        if self.stalled >= STALL_TIME {
            self.stalled = 0.0;
            let side = self.detour.map_or(1.0, |d| -d.side);
            self.detour = Some(Detour {
                side,
                time_left: DETOUR_COMMIT,
            });
        }
        if -u.dot(&n) < HEAD_ON_COSINE && self.detour.is_none() {
            return pref;
        }
        let left = Vector2::new(-n.y, n.x);
        let side = match self.detour {
            Some(d) => d.side,
            None => {
                let lean = left.dot(&u);
                let side = if lean.abs() > 0.2 {
                    lean.signum()
                } else if left.dot(&(self.position - collider.center())) < 0.0 {
                    -1.0
                } else {
                    1.0
                };
                self.detour = Some(Detour {
                    side,
                    time_left: DETOUR_COMMIT,
                });
                side
            }
        };
        // Along the surface, leaning slightly away from it.
        (left * side + n * 0.2).normalize() * speed
    }

    /// Where a pedestrian passing the robot on `side` (+1 left, -1 right of the
    /// route direction) aims: beside the robot, clear of its ORCA disc, a
    /// little ahead of it along the route.
    fn passing_point(&self, robot: &RobotAgent, side: f32, cfg: &CrowdConfig) -> Point2<f32> {
        let u = self.follower.segment_direction();
        let left = Vector2::new(-u.y, u.x);
        let offset = passing_offset(cfg);
        robot.position + left * (side * offset) + u * PASSING_LEAD
    }

    /// Advance the yield state machine over `dt` seconds given the route
    /// direction `dir` and the robot.
    fn update_yield(
        &mut self,
        dir: Vector2<f32>,
        robot: &RobotAgent,
        world: &StaticWorld,
        dt: f32,
        cfg: &CrowdConfig,
    ) {
        let rel = robot.position - self.position;
        let dist = rel.norm();
        let contact = ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS;
        // Blocking: ahead along the walking direction and the route, within
        // the corridor the pedestrian sweeps, and not walking away faster than
        // half their speed.
        let ahead = rel.dot(&dir);
        let lateral = (dir.x * rel.y - dir.y * rel.x).abs();
        let along_route = rel.dot(&self.follower.segment_direction());
        let blocking = dir != Vector2::zeros()
            && ahead > 0.0
            && along_route > 0.0
            && ahead < cfg.yield_distance + contact
            && lateral < contact + cfg.yield_lateral_margin
            && robot.velocity.dot(&dir) < 0.5 * self.speed;
        self.yield_state = match self.yield_state {
            YieldState::Walking if blocking => YieldState::Waiting { waited: 0.0 },
            YieldState::Walking => YieldState::Walking,
            YieldState::Waiting { .. } if !blocking => YieldState::Walking,
            YieldState::Waiting { waited } if waited + dt >= cfg.patience => YieldState::Passing {
                side: self.choose_side(robot, world, cfg),
            },
            YieldState::Waiting { waited } => YieldState::Waiting {
                waited: waited + dt,
            },
            YieldState::Passing { side } => {
                if along_route <= 0.0 || dist > cfg.yield_distance + contact + 1.0 {
                    YieldState::Walking
                } else {
                    YieldState::Passing { side }
                }
            }
        };
    }

    /// The side to pass the robot on: the side the pedestrian is already on,
    /// else the right (people keep right); the other side if static geometry
    /// leaves more room there.
    fn choose_side(&self, robot: &RobotAgent, world: &StaticWorld, cfg: &CrowdConfig) -> f32 {
        let u = self.follower.segment_direction();
        let left = Vector2::new(-u.y, u.x);
        let lat = left.dot(&(self.position - robot.position));
        // Already clearly on the left: stay there; otherwise keep right.
        let preferred = if lat > SIDE_DEADBAND { 1.0 } else { -1.0 };
        let room = |side: f32| {
            let p = robot.position + left * (side * passing_offset(cfg));
            world.distance_to_static(p, 2.0)
        };
        let need = PEDESTRIAN_RADIUS + cfg.obstacle_margin;
        if room(preferred) < need && room(-preferred) > room(preferred) {
            -preferred
        } else {
            preferred
        }
    }
}

/// Lateral distance between the robot's centre and a passing pedestrian's
/// aim point: their ORCA discs plus 0.15 m (m).
fn passing_offset(cfg: &CrowdConfig) -> f32 {
    ROBOT_BODY_RADIUS + cfg.robot_clearance + PEDESTRIAN_RADIUS + cfg.personal_space + 0.15
}

/// Surface gap beyond the ORCA obstacle margin within which a head-on
/// static obstacle is walked around (m).
const STATIC_STEER_DISTANCE: f32 = 0.25;

/// A preferred velocity within `acos(0.5)` = 60 degrees of straight into a
/// close obstacle counts as head-on.
const HEAD_ON_COSINE: f32 = 0.5;

/// Seconds a pedestrian keeps walking around a static obstacle on one side.
const DETOUR_COMMIT: f32 = 1.5;

/// Seconds nearly stopped (below [`STALL_SPEED_FRACTION`] of the preferred
/// speed) after which a pedestrian tries the other way around an obstacle.
const STALL_TIME: f32 = 1.0;

/// Fraction of the preferred speed below which a pedestrian counts as stalled.
const STALL_SPEED_FRACTION: f32 = 0.15;

/// How far ahead of the robot, along the route, a passing pedestrian aims (m).
const PASSING_LEAD: f32 = 0.5;

/// Lateral offsets smaller than this (m) count as "straight behind" the robot
/// when choosing a passing side.
const SIDE_DEADBAND: f32 = 0.05;
