//! The scripted teleoperator (SPEC S2.7): after an intervention trigger it
//! drives the robot, with ground truth, back onto the route past the trouble
//! spot and hands control back.
//!
//! It plans on the ground-truth occupancy grid (A*, see
//! [`crate::shortest_path::plan_path`]) from the robot to the first free route
//! point at least `recovery_distance` ahead of the robot's route progress, and
//! follows the path with a pure-pursuit law that turns in place when the path
//! bends sharply (the robot cannot reverse). It waits while a pedestrian
//! stands in its way. A real robot replaces this with a human operator.
//!
//! The grid is built from the episode's world as placed (after the
//! per-episode jitter of small objects, with the run's obstacle set), for the
//! body radius plus a margin (`EpisodeConfig::teleop_clearance`). Every
//! command it sends first passes a [`CommandGuard`]
//! ([`crate::teleop_safety::StoppingCheck`] in the episode loop): when the
//! pure-pursuit command is refused it tracks the path more tightly
//! (`tight_lookahead`), then turns in place, then stops. So it never makes
//! contact itself (SPEC S2.7).

use nalgebra::{Point2, Vector2};
use selfi_core::pose::wrap_angle;
use selfi_core::{Action, ActionBounds, GroundTruth, pose_theta};
use serde::{Deserialize, Serialize};

use crate::occupancy_grid::OccupancyGrid;
use crate::route_progress::RoutePolyline;
use crate::shortest_path::plan_path;
use crate::teleop_safety::CommandGuard;

/// Parameters of the scripted teleoperator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeleopConfig {
    /// How far past the robot's route progress to rejoin the route (default: `2.0` m).
    pub recovery_distance: f32,
    /// Cruise speed (default: `0.4` m/s).
    pub speed: f32,
    /// Pure-pursuit look-ahead along the path (default: `0.6` m).
    pub lookahead: f32,
    /// Heading error above which the teleoperator turns in place (default: `0.7` rad).
    pub turn_in_place: f32,
    /// Proportional gain on the heading error (default: `1.5` 1/s).
    pub heading_gain: f32,
    /// Distance to the rejoin point at which control is handed back (default: `0.35` m).
    pub handback_distance: f32,
    /// Wait while a pedestrian is closer than this ahead (default: `0.9` m).
    pub pedestrian_wait_distance: f32,
    /// Give up driving after this long and re-plan (default: `40.0` s).
    pub max_duration: f32,
    /// Look-ahead used when the guard refuses the pure-pursuit command
    /// (default: `0.2` m).
    pub tight_lookahead: f32,
    /// Margin on the body radius of the guard's stop-in-time check (default: `0.03` m).
    pub safety_margin: f32,
}

impl Default for TeleopConfig {
    fn default() -> Self {
        Self {
            recovery_distance: 2.0,
            speed: 0.4,
            lookahead: 0.6,
            turn_in_place: 0.7,
            heading_gain: 1.5,
            handback_distance: 0.35,
            pedestrian_wait_distance: 0.9,
            max_duration: 40.0,
            tight_lookahead: 0.2,
            safety_margin: 0.03,
        }
    }
}

impl TeleopConfig {
    /// Check the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("teleop.recovery_distance", self.recovery_distance),
            ("teleop.speed", self.speed),
            ("teleop.lookahead", self.lookahead),
            ("teleop.turn_in_place", self.turn_in_place),
            ("teleop.heading_gain", self.heading_gain),
            ("teleop.handback_distance", self.handback_distance),
            ("teleop.max_duration", self.max_duration),
            ("teleop.tight_lookahead", self.tight_lookahead),
        ];
        for (name, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{name}: must be > 0 (got {v})"));
            }
        }
        if !(self.pedestrian_wait_distance.is_finite() && self.pedestrian_wait_distance >= 0.0) {
            return Err(format!(
                "teleop.pedestrian_wait_distance: must be >= 0 m (got {})",
                self.pedestrian_wait_distance
            ));
        }
        if !(self.safety_margin.is_finite() && (0.0..=0.2).contains(&self.safety_margin)) {
            return Err(format!(
                "teleop.safety_margin: must be in [0, 0.2] m (got {})",
                self.safety_margin
            ));
        }
        Ok(())
    }
}

/// Follows a polyline path with pure pursuit (shared by the teleoperator and
/// the map-recording pass).
#[derive(Debug, Clone)]
pub struct PathFollower {
    path: Vec<Point2<f32>>,
    /// Index of the path segment being followed.
    segment: usize,
    config: TeleopConfig,
    /// The first path point is an escape point out of an obstacle's
    /// clearance: head straight for it (turning in place first) before
    /// following the path.
    escape_first: bool,
}

impl PathFollower {
    /// Follow `path` (at least one point).
    pub fn new(path: Vec<Point2<f32>>, config: TeleopConfig) -> Self {
        Self {
            path,
            segment: 0,
            config,
            escape_first: false,
        }
    }

    /// Follow `path` whose second point is an escape point: the robot first
    /// drives straight to it (e.g. away from the obstacle it touches).
    pub fn with_escape(path: Vec<Point2<f32>>, config: TeleopConfig) -> Self {
        let escape_first = path.len() > 2;
        Self {
            escape_first,
            ..Self::new(path, config)
        }
    }

    /// The last point of the path.
    pub fn goal(&self) -> Point2<f32> {
        *self.path.last().expect("non-empty path")
    }

    /// The command that follows the path from the ground-truth state; `None`
    /// once within `handback_distance` of the goal on the last segment.
    pub fn act(&mut self, gt: &GroundTruth) -> Option<Action> {
        self.act_with_lookahead(gt, self.config.lookahead)
    }

    /// [`PathFollower::act`] with another pure-pursuit look-ahead (m).
    pub fn act_with_lookahead(&mut self, gt: &GroundTruth, lookahead: f32) -> Option<Action> {
        let p: Point2<f32> = gt.robot_pose.translation.vector.into();
        if self.escape_first && (self.path[1] - p).norm() < 0.05 {
            self.escape_first = false;
            self.segment = 1;
        }
        if self.escape_first {
            return Some(self.escape(gt, p));
        }
        self.advance(p);
        // The goal counts only on the last segment: a closed loop starts at its goal.
        let last = self.path.len() < 2 || self.segment + 2 >= self.path.len();
        if last && (self.goal() - p).norm() < self.config.handback_distance {
            return None;
        }
        let target = self.lookahead_point(p, lookahead);
        let heading = pose_theta(&gt.robot_pose);
        let d = target - p;
        let err = wrap_angle(d.y.atan2(d.x) - heading);
        let bounds = ActionBounds::default();
        let omega = (self.config.heading_gain * err).clamp(-bounds.omega_max, bounds.omega_max);
        // Keep the angular command out of the dead zone while turning.
        let omega = if err.abs() > 0.05 && omega.abs() < 0.15 {
            0.15f32.copysign(err)
        } else {
            omega
        };
        let mut v = if err.abs() > self.config.turn_in_place {
            0.0
        } else {
            self.config.speed * err.cos().max(0.0)
        };
        // Slow down close to the goal, but stay above the dead zone.
        let to_goal = (self.goal() - p).norm();
        if v > 0.0 && last {
            v = v.min((0.5 * to_goal).max(0.1));
        }
        // Wait for pedestrians in the way.
        let forward = Vector2::new(heading.cos(), heading.sin());
        let blocked = gt.pedestrians.iter().any(|ped| {
            let rel = ped.position - p.coords;
            rel.norm() < self.config.pedestrian_wait_distance + 0.55 && rel.dot(&forward) > 0.0
        });
        if blocked {
            v = 0.0;
        }
        Some(bounds.clamp(Action::new(v, omega)))
    }

    /// Turn in place towards the escape point, then drive straight to it.
    fn escape(&self, gt: &GroundTruth, p: Point2<f32>) -> Action {
        let d = self.path[1] - p;
        let err = wrap_angle(d.y.atan2(d.x) - pose_theta(&gt.robot_pose));
        let omega = (self.config.heading_gain * err).clamp(-1.0, 1.0);
        if err.abs() > 0.15 {
            Action::new(
                0.0,
                if omega.abs() < 0.15 {
                    0.15f32.copysign(err)
                } else {
                    omega
                },
            )
        } else {
            Action::new(0.1, omega)
        }
    }

    /// Index of the path segment being followed.
    pub fn segment(&self) -> usize {
        self.segment
    }

    /// Move to the next segment while it is at least as close as the current one.
    fn advance(&mut self, p: Point2<f32>) {
        while self.segment + 2 < self.path.len() {
            let here = segment_projection(self.path[self.segment], self.path[self.segment + 1], p);
            let next =
                segment_projection(self.path[self.segment + 1], self.path[self.segment + 2], p);
            if (next - p).norm() <= (here - p).norm() {
                self.segment += 1;
            } else {
                break;
            }
        }
    }

    /// The point `lookahead` metres along the path past the robot's
    /// projection on the current segment.
    fn lookahead_point(&self, p: Point2<f32>, lookahead: f32) -> Point2<f32> {
        if self.path.len() < 2 {
            return self.goal();
        }
        let mut from = segment_projection(self.path[self.segment], self.path[self.segment + 1], p);
        let mut left = lookahead;
        for i in self.segment + 1..self.path.len() {
            let to = self.path[i];
            let len = (to - from).norm();
            if len >= left {
                return from + (to - from) * (left / len);
            }
            left -= len;
            from = to;
        }
        self.goal()
    }
}

/// Closest point to `p` on the segment `a b`.
fn segment_projection(a: Point2<f32>, b: Point2<f32>, p: Point2<f32>) -> Point2<f32> {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 <= f32::EPSILON {
        return a;
    }
    a + ab * ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
}

/// The scripted teleoperator.
#[derive(Debug, Clone)]
pub struct ScriptedTeleoperator {
    config: TeleopConfig,
    grid: OccupancyGrid,
    route: RoutePolyline,
    follower: Option<PathFollower>,
    engaged_at: f32,
    rejoin_progress: f32,
}

impl ScriptedTeleoperator {
    /// A teleoperator planning on `grid` (ground-truth occupancy for the robot
    /// body with margin) to rejoin `route`.
    pub fn new(config: TeleopConfig, grid: OccupancyGrid, route: RoutePolyline) -> Self {
        Self {
            config,
            grid,
            route,
            follower: None,
            engaged_at: 0.0,
            rejoin_progress: 0.0,
        }
    }

    /// Whether the teleoperator is driving.
    pub fn is_active(&self) -> bool {
        self.follower.is_some()
    }

    /// Cumulative route progress (m) at which the robot rejoins the route.
    pub fn rejoin_progress(&self) -> f32 {
        self.rejoin_progress
    }

    /// Take over at ground-truth state `gt`, with the robot at cumulative
    /// route progress `progress` (m). Returns `false` if no path was found
    /// (the caller may then place the robot by hand).
    pub fn engage(&mut self, gt: &GroundTruth, progress: f32) -> bool {
        let p: Point2<f32> = gt.robot_pose.translation.vector.into();
        self.engaged_at = gt.time;
        let mut s = progress + self.config.recovery_distance;
        // First free route point past the trouble spot.
        let mut tries = 0;
        while !self.grid.is_free_point(self.route.point_at(s)) && tries < 200 {
            s += 0.25;
            tries += 1;
        }
        self.rejoin_progress = s;
        let target = self.route.point_at(s);
        let start = self.nearest_free(p);
        match plan_path(&self.grid, start, target) {
            Some(mut path) => {
                let escape = (path[0] - p).norm() > 1e-3;
                if escape {
                    path.insert(0, p);
                    self.follower = Some(PathFollower::with_escape(path, self.config));
                } else {
                    self.follower = Some(PathFollower::new(path, self.config));
                }
                true
            }
            None => {
                self.follower = None;
                false
            }
        }
    }

    /// The teleoperator's command, or `None` when it hands control back
    /// (goal reached) or gives up (`max_duration`, the caller re-engages).
    /// The command is one `guard` allows: the pure-pursuit command, else the
    /// one with the tight look-ahead, else turning in place, else stop.
    pub fn act(&mut self, gt: &GroundTruth, guard: &dyn CommandGuard) -> Option<Action> {
        if gt.time - self.engaged_at > self.config.max_duration {
            self.follower = None;
            return None;
        }
        let follower = self.follower.as_mut()?;
        let Some(nominal) = follower.act(gt) else {
            self.follower = None;
            return None;
        };
        if guard.allows(nominal) {
            return Some(nominal);
        }
        let tight = follower
            .act_with_lookahead(gt, self.config.tight_lookahead)
            .unwrap_or(Action::STOP);
        if guard.allows(tight) {
            return Some(tight);
        }
        let omega = if tight.omega.abs() >= 0.15 {
            tight.omega
        } else if nominal.omega.abs() >= 0.15 {
            nominal.omega
        } else {
            0.0
        };
        let turn = Action::new(0.0, omega);
        if omega != 0.0 && guard.allows(turn) {
            return Some(turn);
        }
        Some(Action::STOP)
    }

    /// Whether the last hand-back reached the rejoin point (vs. a time-out).
    pub fn reached(&self, gt: &GroundTruth) -> bool {
        let p: Point2<f32> = gt.robot_pose.translation.vector.into();
        (self.route.point_at(self.rejoin_progress) - p).norm()
            < self.config.handback_distance + 0.05
    }

    /// The closest free grid point to `p` (the robot may touch an obstacle,
    /// which puts its own cell inside the inflated grid).
    fn nearest_free(&self, p: Point2<f32>) -> Point2<f32> {
        if self.grid.is_free_point(p) {
            return p;
        }
        let step = self.grid.cell_size();
        for ring in 1..20 {
            let r = ring as f32 * step;
            let n = 8 * ring;
            for k in 0..n {
                let a = k as f32 / n as f32 * std::f32::consts::TAU;
                let q = p + Vector2::new(a.cos(), a.sin()) * r;
                if self.grid.is_free_point(q) {
                    return q;
                }
            }
        }
        p
    }
}
