//! Following a scripted pedestrian route: waypoints, modes, dwell, and
//! steering back onto the route after a detour.

use nalgebra::{Point2, Vector2};

use crate::scenario::PedestrianMode;

/// Progress of one pedestrian along its scripted route.
///
/// The preferred direction points at a "carrot" `lookahead` metres ahead of
/// the pedestrian's projection on the current route segment, so a pedestrian
/// pushed off the route (by the robot or a crowd) steers smoothly back onto it.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteFollower {
    /// Waypoints (m). For `loop` a closing duplicate of the first point is dropped.
    waypoints: Vec<Point2<f32>>,
    mode: PedestrianMode,
    /// Pause at the route ends (s).
    dwell: f32,
    /// Index of the waypoint walked toward.
    target: usize,
    /// Index of the waypoint the current segment starts from.
    from: usize,
    /// Walking toward higher indices (ping-pong reverses this).
    forward: bool,
    /// Remaining dwell time (s).
    dwell_left: f32,
    /// The route is done (`once` mode): the pedestrian leaves the scene.
    finished: bool,
}

impl RouteFollower {
    /// Start at the first waypoint, heading to the second. `route` has at least 2 points.
    pub fn new(route: &[Point2<f32>], mode: PedestrianMode, dwell: f32) -> Self {
        let mut waypoints = route.to_vec();
        if mode == PedestrianMode::Loop
            && waypoints.len() > 2
            && (waypoints[0] - waypoints[waypoints.len() - 1]).norm() < 1e-3
        {
            waypoints.pop();
        }
        Self {
            waypoints,
            mode,
            dwell,
            target: 1,
            from: 0,
            forward: true,
            dwell_left: 0.0,
            finished: false,
        }
    }

    /// Where the pedestrian enters the scene.
    pub fn start(&self) -> Point2<f32> {
        self.waypoints[0]
    }

    /// Whether a `once` route has been completed.
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Whether the pedestrian is pausing at a route end.
    pub fn dwelling(&self) -> bool {
        self.dwell_left > 0.0
    }

    /// Unit direction of the current route segment.
    pub fn segment_direction(&self) -> Vector2<f32> {
        let d = self.waypoints[self.target] - self.waypoints[self.from];
        d.try_normalize(1e-9).unwrap_or_else(Vector2::x)
    }

    /// Signed lateral distance (m) of `p` from the current route segment line
    /// (positive to the left of the walking direction).
    pub fn lateral_offset(&self, p: &Point2<f32>) -> f32 {
        let a = self.waypoints[self.from];
        let u = self.segment_direction();
        let r = p - a;
        u.x * r.y - u.y * r.x
    }

    /// Distance (m) from `p` to the route polyline (all segments).
    pub fn distance_to_route(&self, p: &Point2<f32>) -> f32 {
        let n = self.waypoints.len();
        let segments = if self.mode == PedestrianMode::Loop {
            n
        } else {
            n - 1
        };
        (0..segments)
            .map(|i| point_segment_distance(p, &self.waypoints[i], &self.waypoints[(i + 1) % n]))
            .fold(f32::INFINITY, f32::min)
    }

    /// Advance waypoints and dwell timers for a pedestrian at `p` over `dt`
    /// seconds, then return the preferred unit direction (zero while dwelling
    /// or when finished).
    pub fn update(
        &mut self,
        p: &Point2<f32>,
        dt: f32,
        waypoint_radius: f32,
        lookahead: f32,
    ) -> Vector2<f32> {
        if self.finished {
            return Vector2::zeros();
        }
        if self.dwell_left > 0.0 {
            self.dwell_left = (self.dwell_left - dt).max(0.0);
            return Vector2::zeros();
        }
        // Advance past reached waypoints (at most a full lap per call).
        for _ in 0..self.waypoints.len() {
            if !self.reached(p, waypoint_radius) {
                break;
            }
            self.advance();
            if self.finished || self.dwell_left > 0.0 {
                return Vector2::zeros();
            }
        }
        let a = self.waypoints[self.from];
        let b = self.waypoints[self.target];
        let ab = b - a;
        let len = ab.norm();
        let u = ab / len.max(1e-9);
        let t = (p - a).dot(&u).clamp(0.0, len);
        let carrot = if len - t <= lookahead {
            b
        } else {
            a + u * (t + lookahead)
        };
        (carrot - p)
            .try_normalize(1e-6)
            .unwrap_or_else(Vector2::zeros)
    }

    /// Whether the current target counts as reached from `p`: within
    /// `radius`, or past it along the segment and within twice `radius`.
    fn reached(&self, p: &Point2<f32>, radius: f32) -> bool {
        let b = self.waypoints[self.target];
        let d = (p - b).norm();
        if d < radius {
            return true;
        }
        let a = self.waypoints[self.from];
        (p - b).dot(&(b - a)) > 0.0 && d < 2.0 * radius
    }

    /// Move to the next waypoint according to the mode.
    fn advance(&mut self) {
        let n = self.waypoints.len();
        let reached = self.target;
        match self.mode {
            PedestrianMode::Once => {
                if reached == n - 1 {
                    self.finished = true;
                    return;
                }
                self.from = reached;
                self.target = reached + 1;
            }
            PedestrianMode::Loop => {
                self.from = reached;
                self.target = (reached + 1) % n;
                if reached == 0 {
                    self.dwell_left = self.dwell;
                }
            }
            PedestrianMode::PingPong => {
                let at_end = if self.forward {
                    reached == n - 1
                } else {
                    reached == 0
                };
                if at_end {
                    self.forward = !self.forward;
                    self.dwell_left = self.dwell;
                }
                self.from = reached;
                self.target = if self.forward {
                    reached + 1
                } else {
                    reached - 1
                };
            }
        }
    }
}

fn point_segment_distance(p: &Point2<f32>, a: &Point2<f32>, b: &Point2<f32>) -> f32 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(f: &mut RouteFollower, p: &mut Point2<f32>, steps: usize) -> Vec<Point2<f32>> {
        let mut out = Vec::new();
        for _ in 0..steps {
            let d = f.update(p, 0.1, 0.5, 1.0);
            *p += d * 0.1;
            out.push(*p);
        }
        out
    }

    #[test]
    fn ping_pong_returns_to_start() {
        let route = [Point2::new(0.0, 0.0), Point2::new(5.0, 0.0)];
        let mut f = RouteFollower::new(&route, PedestrianMode::PingPong, 0.0);
        let mut p = f.start();
        let path = walk(&mut f, &mut p, 100);
        let (turn, max_x) = path
            .iter()
            .enumerate()
            .map(|(i, q)| (i, q.x))
            .fold((0, f32::MIN), |a, b| if b.1 > a.1 { b } else { a });
        assert!(max_x > 4.4 && max_x < 5.1, "max x {max_x}");
        let min_after = path[turn..].iter().map(|q| q.x).fold(f32::MAX, f32::min);
        assert!(min_after < 0.6, "walked back to {min_after}");
        // ... and turned around again at the start.
        assert!(path.last().unwrap().x > min_after + 0.5);
    }

    #[test]
    fn once_finishes_at_the_end() {
        let route = [
            Point2::new(0.0, 0.0),
            Point2::new(2.0, 0.0),
            Point2::new(2.0, 2.0),
        ];
        let mut f = RouteFollower::new(&route, PedestrianMode::Once, 0.0);
        let mut p = f.start();
        walk(&mut f, &mut p, 60);
        assert!(f.finished());
        assert!((p - Point2::new(2.0, 2.0)).norm() < 0.6);
    }

    #[test]
    fn loop_goes_round() {
        let route = [
            Point2::new(0.0, 0.0),
            Point2::new(3.0, 0.0),
            Point2::new(3.0, 3.0),
            Point2::new(0.0, 0.0),
        ];
        let mut f = RouteFollower::new(&route, PedestrianMode::Loop, 0.0);
        let mut p = f.start();
        let path = walk(&mut f, &mut p, 300);
        assert!(!f.finished());
        // It kept circulating: visited near every corner.
        for c in &route[..3] {
            assert!(path.iter().any(|q| (q - c).norm() < 0.6), "missed {c}");
        }
    }

    #[test]
    fn dwell_pauses_at_the_ends() {
        let route = [Point2::new(0.0, 0.0), Point2::new(1.0, 0.0)];
        let mut f = RouteFollower::new(&route, PedestrianMode::PingPong, 1.0);
        let mut p = f.start();
        let mut paused = 0;
        for _ in 0..60 {
            let d = f.update(&p, 0.1, 0.5, 1.0);
            if d == Vector2::zeros() {
                paused += 1;
            }
            p += d * 0.1;
        }
        // Two pauses of 1 s (10 updates each) fit in 6 s of walking a 1 m route.
        assert!(paused >= 10, "paused {paused} updates");
    }

    #[test]
    fn steers_back_after_a_lateral_push() {
        let route = [Point2::new(0.0, 0.0), Point2::new(20.0, 0.0)];
        let mut f = RouteFollower::new(&route, PedestrianMode::Once, 0.0);
        let mut p = Point2::new(2.0, 1.0);
        assert!((f.lateral_offset(&p) - 1.0).abs() < 1e-6);
        walk(&mut f, &mut p, 40);
        assert!(
            f.lateral_offset(&p).abs() < 0.05,
            "offset {}",
            f.lateral_offset(&p)
        );
        assert!(f.distance_to_route(&p) < 0.05);
    }
}
