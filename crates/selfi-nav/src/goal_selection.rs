//! Current node, goal node and lap counting on the closed route (SPEC S2.5, S3.1).
//!
//! The current node is `i_c = argmin_i ||p^g_i - p||` (paper, "Robotic
//! system"), but searched only in a window around the previous current node
//! so that the estimate cannot jump to a distant part of the loop that
//! happens to pass close by. The goal is node `i_c + 1`, wrapping: at the last
//! node the goal is node 0 again. (`goal_offset` moves the goal further
//! ahead, `i_c + k`, for experiments; the default `1` is the paper's.)
//!
//! **Laps.** The tracker keeps an *unwrapped* node index `u` (the current
//! index plus `L` per forward wrap, minus `L` per backward wrap). A lap is
//! completed when `u` reaches the next multiple of `L`, i.e. when the current
//! node wraps from the end of the route to node 0, *and* the robot has made
//! at least `min_lap_fraction * L` nodes of net progress since the previous
//! lap boundary (or the reset). Because `u` counts net progress, jitter
//! between the last node and node 0 moves `u` back and forth across the
//! boundary but counts the lap once, and a reset just before node 0 does not
//! count a lap on the first crossing.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::error::{NavError, check};
use crate::topological_map::TopologicalMap;

/// Parameters of the goal tracker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoalTrackerConfig {
    /// Nodes searched behind the previous current node (default: `2`).
    pub window_back: usize,
    /// Nodes searched ahead of the previous current node (default: `6`).
    pub window_ahead: usize,
    /// Net progress, as a fraction of the route's nodes, needed before a wrap
    /// to node 0 counts as a lap (default: `0.75`).
    pub min_lap_fraction: f32,
    /// The goal is node `i_c + goal_offset` (default: `1`, SPEC S2.5 and the
    /// paper; `1..=8`, clipped to the route's length minus one). A larger
    /// offset puts the goal further ahead, e.g. to match a policy's training
    /// goals (hindsight goals lie 6–24 steps, 0.6–2.4 m, ahead).
    pub goal_offset: usize,
}

impl Default for GoalTrackerConfig {
    fn default() -> Self {
        Self {
            window_back: 2,
            window_ahead: 6,
            min_lap_fraction: 0.75,
            goal_offset: 1,
        }
    }
}

impl GoalTrackerConfig {
    /// Check that the window looks ahead and the lap fraction is in `(0, 1]`.
    pub fn validate(&self) -> Result<(), NavError> {
        check(
            self.window_ahead >= 1,
            "GoalTrackerConfig.window_ahead",
            self.window_ahead,
            "must be at least 1 so the robot can advance",
        )?;
        check(
            self.min_lap_fraction > 0.0 && self.min_lap_fraction <= 1.0,
            "GoalTrackerConfig.min_lap_fraction",
            self.min_lap_fraction,
            "must be in (0, 1]",
        )?;
        check(
            (1..=8).contains(&self.goal_offset),
            "GoalTrackerConfig.goal_offset",
            self.goal_offset,
            "must be in 1..=8 (the goal is node i_c + goal_offset)",
        )
    }
}

/// Tracks the current node, the goal node and the completed laps.
#[derive(Debug, Clone)]
pub struct GoalTracker {
    config: GoalTrackerConfig,
    positions: Vec<Vector2<f32>>,
    /// Search offsets `-back ..= ahead`, clipped so that no node appears twice.
    back: usize,
    ahead: usize,
    /// Unwrapped current node index.
    unwrapped: i64,
    /// Unwrapped fractional position along the route (nodes).
    progress: f64,
    /// Arc length from node 0 to node `i` along the route (m); the last
    /// entry (index `L`) is the length of the closed lap.
    cumulative: Vec<f64>,
    /// Unwrapped index at which the next lap completes.
    next_lap_at: i64,
    laps: usize,
}

impl GoalTracker {
    /// Build a tracker over the node positions of a closed route (map frame, m),
    /// positioned at node 0.
    pub fn new(positions: Vec<Vector2<f32>>, config: GoalTrackerConfig) -> Result<Self, NavError> {
        config.validate()?;
        let n = positions.len();
        if n < TopologicalMap::MIN_NODES {
            return Err(NavError::MapTooSmall {
                nodes: n,
                min: TopologicalMap::MIN_NODES,
            });
        }
        let back = config.window_back.min((n - 1) / 2);
        let ahead = config.window_ahead.min(n - 1 - back);
        let mut cumulative = Vec::with_capacity(n + 1);
        let mut length = 0.0f64;
        cumulative.push(length);
        for i in 0..n {
            length += f64::from((positions[(i + 1) % n] - positions[i]).norm());
            cumulative.push(length);
        }
        let mut tracker = Self {
            config,
            positions,
            back,
            ahead,
            unwrapped: 0,
            progress: 0.0,
            cumulative,
            next_lap_at: 0,
            laps: 0,
        };
        tracker.reset_to(0);
        Ok(tracker)
    }

    /// Build a tracker over a map's nodes.
    pub fn from_map(map: &TopologicalMap, config: GoalTrackerConfig) -> Result<Self, NavError> {
        Self::new(map.positions(), config)
    }

    /// Number of nodes `L` of the route.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Always `false`: a tracker has at least two nodes.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Restart at node `node` (taken modulo `L`) with zero laps.
    pub fn reset_to(&mut self, node: usize) {
        let n = self.len() as i64;
        self.unwrapped = (node % self.len()) as i64;
        self.progress = self.unwrapped as f64;
        self.laps = 0;
        let needed = (f64::from(self.config.min_lap_fraction) * n as f64).ceil() as i64;
        let min_lap_at = self.unwrapped + needed.max(1);
        // Smallest multiple of L that is at least `min_lap_at`.
        self.next_lap_at = (min_lap_at + n - 1).div_euclid(n) * n;
    }

    /// Restart at the node nearest to `position` over the whole route (no
    /// window), with zero laps. Use at the start of an episode.
    pub fn reset(&mut self, position: &Vector2<f32>) {
        let nearest = (0..self.len())
            .min_by(|&a, &b| {
                let da = (self.positions[a] - position).norm_squared();
                let db = (self.positions[b] - position).norm_squared();
                da.total_cmp(&db)
            })
            .unwrap_or(0);
        self.reset_to(nearest);
        self.progress = self.fractional_progress(position);
    }

    /// Update with the estimated robot position (map frame, m); returns the
    /// new current node `i_c`.
    pub fn update(&mut self, position: &Vector2<f32>) -> usize {
        let n = self.len() as i64;
        let mut best = (0i64, f32::INFINITY);
        for offset in -(self.back as i64)..=(self.ahead as i64) {
            let idx = (self.unwrapped + offset).rem_euclid(n) as usize;
            let d = (self.positions[idx] - position).norm_squared();
            if d < best.1 {
                best = (offset, d);
            }
        }
        self.unwrapped += best.0;
        self.progress = self.fractional_progress(position);
        while self.unwrapped >= self.next_lap_at {
            self.laps += 1;
            self.next_lap_at += n;
        }
        self.current()
    }

    /// Unwrapped fractional progress of `position` near the current node:
    /// its projection on the segment `i_c -> i_c + 1`, or on `i_c - 1 -> i_c`
    /// when it lies behind `i_c`.
    fn fractional_progress(&self, position: &Vector2<f32>) -> f64 {
        let n = self.len() as i64;
        let node = |u: i64| self.positions[u.rem_euclid(n) as usize];
        let here = node(self.unwrapped);
        let project = |a: Vector2<f32>, b: Vector2<f32>| {
            let seg = b - a;
            let len2 = seg.norm_squared();
            if len2 > 0.0 {
                (position - a).dot(&seg) / len2
            } else {
                0.0
            }
        };
        let t_fwd = project(here, node(self.unwrapped + 1));
        let u = self.unwrapped as f64;
        if t_fwd >= 0.0 {
            u + f64::from(t_fwd.min(1.0))
        } else {
            let t_back = project(node(self.unwrapped - 1), here).clamp(0.0, 1.0);
            u - 1.0 + f64::from(t_back)
        }
    }

    /// Current node `i_c`.
    pub fn current(&self) -> usize {
        self.unwrapped.rem_euclid(self.len() as i64) as usize
    }

    /// Goal node `i_c + goal_offset (mod L)`; `i_c + 1` by default.
    pub fn goal_index(&self) -> usize {
        let offset = self.config.goal_offset.min(self.len() - 1);
        (self.current() + offset) % self.len()
    }

    /// Laps completed since the last reset.
    pub fn laps_completed(&self) -> usize {
        self.laps
    }

    /// Fractional node index along the lap, in `[0, L)`: `i + t` where the
    /// robot's projection lies a fraction `t` of the way from node `i` to
    /// node `i + 1`.
    pub fn progress(&self) -> f32 {
        self.progress.rem_euclid(self.len() as f64) as f32
    }

    /// Unwrapped fractional node index: like [`Self::progress`] plus `L` per
    /// forward wrap since the reset (minus `L` per backward wrap). Its change
    /// over time is the net progress along the route, in nodes.
    pub fn total_progress(&self) -> f64 {
        self.progress
    }

    /// Length of the closed lap through the nodes (m).
    pub fn lap_length(&self) -> f64 {
        self.cumulative[self.len()]
    }

    /// [`Self::total_progress`] converted to metres along the route (linear
    /// between nodes; node 0 of lap 0 is 0 m). Its change over a time window
    /// is the route progress made in that window.
    pub fn total_distance(&self) -> f64 {
        let n = self.len() as f64;
        let laps = (self.progress / n).floor();
        let within = self.progress - laps * n;
        let i = (within.floor() as usize).min(self.len() - 1);
        let t = within - i as f64;
        let segment = self.cumulative[i + 1] - self.cumulative[i];
        laps * self.lap_length() + self.cumulative[i] + t * segment
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// 20 nodes on a circle of radius 5 m, counter-clockwise from (5, 0).
    fn circle(n: usize) -> Vec<Vector2<f32>> {
        (0..n)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / n as f32;
                Vector2::new(5.0 * a.cos(), 5.0 * a.sin())
            })
            .collect()
    }

    fn at_angle(a: f32, r: f32) -> Vector2<f32> {
        Vector2::new(r * a.cos(), r * a.sin())
    }

    #[test]
    fn three_laps_counted_and_goal_wraps() {
        let mut t = GoalTracker::new(circle(20), GoalTrackerConfig::default()).unwrap();
        t.reset(&at_angle(0.0, 5.0));
        let mut last_progress = t.total_progress();
        for k in 1..=(3 * 200) {
            let a = std::f32::consts::TAU * k as f32 / 200.0;
            t.update(&at_angle(a, 5.1));
            assert!(t.total_progress() >= last_progress - 1e-6);
            last_progress = t.total_progress();
            if t.current() == 19 {
                assert_eq!(t.goal_index(), 0);
            }
        }
        assert_eq!(t.laps_completed(), 3);
        assert_eq!(t.current(), 0);
        assert_relative_eq!(t.total_progress(), 60.0, epsilon = 1e-3);
        // 20 chords of 2 * 5 * sin(pi / 20) = 1.5643 m per lap.
        let chord = 10.0 * (std::f64::consts::PI / 20.0).sin();
        assert_relative_eq!(t.lap_length(), 20.0 * chord, epsilon = 1e-4);
        assert_relative_eq!(t.total_distance(), 60.0 * chord, epsilon = 1e-2);
    }

    #[test]
    fn progress_is_fractional_index() {
        let mut t = GoalTracker::new(circle(20), GoalTrackerConfig::default()).unwrap();
        t.reset(&at_angle(0.0, 5.0));
        // Angle of node 3 plus 40 % of a node spacing: the chord projection
        // gives 3 + ~0.4 (exact value of the chord projection is computed here).
        let step = std::f32::consts::TAU / 20.0;
        for k in 1..=3 {
            t.update(&at_angle(step * k as f32, 5.0));
        }
        let p = at_angle(step * 3.4, 5.0);
        t.update(&p);
        assert_eq!(t.current(), 3);
        let a = at_angle(step * 3.0, 5.0);
        let b = at_angle(step * 4.0, 5.0);
        let expected = 3.0 + (p - a).dot(&(b - a)) / (b - a).norm_squared();
        assert_relative_eq!(t.progress(), expected, epsilon = 1e-5);
        assert_relative_eq!(t.progress(), 3.4, epsilon = 0.01);
        let chord = f64::from((b - a).norm());
        assert_relative_eq!(
            t.total_distance(),
            f64::from(expected) * chord,
            epsilon = 1e-4
        );
        // Behind node 3 (at 2.8): projected on the segment 2 -> 3.
        t.update(&at_angle(step * 2.8, 5.0));
        assert_eq!(t.current(), 3);
        assert_relative_eq!(t.progress(), 2.8, epsilon = 0.01);
    }

    #[test]
    fn jitter_at_the_start_node_counts_no_lap() {
        let mut t = GoalTracker::new(circle(20), GoalTrackerConfig::default()).unwrap();
        t.reset(&at_angle(0.0, 5.0));
        let step = std::f32::consts::TAU / 20.0;
        for k in 0..100 {
            // Alternate between just before node 0 (near node 19) and node 0.
            let a = if k % 2 == 0 { -0.9 * step } else { 0.1 * step };
            t.update(&at_angle(a, 5.0));
        }
        assert_eq!(t.laps_completed(), 0);
    }

    #[test]
    fn reset_just_before_the_start_does_not_count_the_first_crossing() {
        let mut t = GoalTracker::new(circle(20), GoalTrackerConfig::default()).unwrap();
        let step = std::f32::consts::TAU / 20.0;
        t.reset(&at_angle(-step, 5.0));
        assert_eq!(t.current(), 19);
        // Cross into node 0, then jitter across the boundary.
        for a in [0.0, -0.9, 0.1, -0.8, 0.2] {
            t.update(&at_angle(a * step, 5.0));
        }
        assert_eq!(t.laps_completed(), 0);
        // A full lap from there counts once, at the next wrap to node 0.
        for k in 1..=200 {
            t.update(&at_angle(
                0.2 * step + std::f32::consts::TAU * k as f32 / 200.0,
                5.0,
            ));
        }
        assert_eq!(t.laps_completed(), 1);
    }

    #[test]
    fn jitter_after_a_lap_counts_it_once() {
        let mut t = GoalTracker::new(circle(20), GoalTrackerConfig::default()).unwrap();
        t.reset(&at_angle(0.0, 5.0));
        let step = std::f32::consts::TAU / 20.0;
        for k in 1..=190 {
            t.update(&at_angle(std::f32::consts::TAU * k as f32 / 200.0, 5.0));
        }
        assert_eq!(t.laps_completed(), 0);
        for k in 0..50 {
            let a = if k % 2 == 0 { 0.1 * step } else { -0.9 * step };
            t.update(&at_angle(a, 5.0));
        }
        assert_eq!(t.laps_completed(), 1);
    }

    #[test]
    fn driving_backwards_counts_no_lap() {
        let mut t = GoalTracker::new(circle(20), GoalTrackerConfig::default()).unwrap();
        t.reset(&at_angle(0.0, 5.0));
        for k in 1..=400 {
            t.update(&at_angle(-std::f32::consts::TAU * k as f32 / 200.0, 5.0));
        }
        assert_eq!(t.laps_completed(), 0);
        assert_relative_eq!(t.total_progress(), -40.0, epsilon = 1e-3);
        assert_relative_eq!(t.total_distance(), -2.0 * t.lap_length(), epsilon = 1e-2);
    }

    #[test]
    fn goal_offset_moves_the_goal_ahead_and_wraps() {
        let config = GoalTrackerConfig {
            goal_offset: 3,
            ..GoalTrackerConfig::default()
        };
        let mut t = GoalTracker::new(circle(20), config).unwrap();
        t.reset(&at_angle(0.0, 5.0));
        assert_eq!((t.current(), t.goal_index()), (0, 3));
        // Node 18 of 20: the goal wraps to node 1.
        t.reset(&at_angle(std::f32::consts::TAU * 18.0 / 20.0, 5.0));
        assert_eq!((t.current(), t.goal_index()), (18, 1));
        // The default is the paper's i_c + 1.
        let mut d = GoalTracker::new(circle(20), GoalTrackerConfig::default()).unwrap();
        d.reset(&at_angle(std::f32::consts::TAU * 18.0 / 20.0, 5.0));
        assert_eq!(d.goal_index(), 19);
    }

    #[test]
    fn goal_offset_out_of_range_is_refused_by_name() {
        for bad in [0, 9] {
            let config = GoalTrackerConfig {
                goal_offset: bad,
                ..GoalTrackerConfig::default()
            };
            let err = GoalTracker::new(circle(20), config)
                .unwrap_err()
                .to_string();
            assert!(err.contains("goal_offset"), "{err}");
        }
    }

    #[test]
    fn window_prevents_jumping_to_a_nearby_leg() {
        // A long thin loop: out along y = 0 (nodes 0..=19 at x = 0..19), back
        // along y = 0.6 (nodes 20..=39 at x = 19..0). The legs are 0.6 m apart.
        let mut pos: Vec<Vector2<f32>> = (0..20).map(|i| Vector2::new(i as f32, 0.0)).collect();
        pos.extend((0..20).map(|i| Vector2::new(19.0 - i as f32, 0.6)));
        let mut t = GoalTracker::new(pos.clone(), GoalTrackerConfig::default()).unwrap();
        t.reset(&Vector2::new(5.0, 0.0));
        assert_eq!(t.current(), 5);
        // Drive out with the estimate drifted towards the return leg
        // (y = 0.4: 0.2 m from the return leg, 0.4 m from the outgoing one).
        for k in 1..=80 {
            let p = Vector2::new(5.0 + k as f32 * 0.1, 0.4);
            t.update(&p);
            assert!(
                t.current() <= 19,
                "jumped to node {} at x = {}",
                t.current(),
                p.x
            );
        }
        assert_eq!(t.current(), 13);
        assert_eq!(t.goal_index(), 14);
        // A global argmin would have picked the return leg's node 26 at (13, 0.6).
        let global = (0..pos.len())
            .min_by(|&a, &b| {
                let p = Vector2::new(13.0, 0.4);
                (pos[a] - p).norm().total_cmp(&(pos[b] - p).norm())
            })
            .unwrap();
        assert_eq!(global, 26);
    }

    #[test]
    fn small_routes_search_every_node_once() {
        let mut t = GoalTracker::new(circle(4), GoalTrackerConfig::default()).unwrap();
        t.reset(&at_angle(0.0, 5.0));
        for k in 1..=40 {
            t.update(&at_angle(std::f32::consts::TAU * k as f32 / 20.0, 5.0));
        }
        assert_eq!(t.laps_completed(), 2);
    }

    #[test]
    fn validate_names_the_field() {
        let cfg = GoalTrackerConfig {
            min_lap_fraction: 1.5,
            ..GoalTrackerConfig::default()
        };
        assert!(matches!(
            cfg.validate(),
            Err(NavError::InvalidConfig {
                field: "GoalTrackerConfig.min_lap_fraction",
                ..
            })
        ));
        assert!(GoalTracker::new(circle(1), GoalTrackerConfig::default()).is_err());
    }
}
