//! Ground-truth progress of the robot along its closed-loop route.
//!
//! Progress is the arc length (m) of the robot's projection on the route
//! polyline, searched only in a window ahead of and behind the last
//! projection so that a loop that passes near itself cannot jump. Cumulative
//! progress counts laps: `laps = floor(cumulative / route_length)`.

use nalgebra::Point2;

/// The route polyline with cumulative arc lengths.
#[derive(Debug, Clone)]
pub struct RoutePolyline {
    points: Vec<Point2<f32>>,
    /// `cumulative[i]` = arc length from the start to `points[i]` (m).
    cumulative: Vec<f32>,
}

impl RoutePolyline {
    /// Build from closed-loop waypoints (last equals first), at least 2.
    pub fn new(points: Vec<Point2<f32>>) -> Self {
        assert!(points.len() >= 2, "a route needs at least 2 points");
        let mut cumulative = Vec::with_capacity(points.len());
        let mut s = 0.0;
        cumulative.push(0.0);
        for w in points.windows(2) {
            s += (w[1] - w[0]).norm();
            cumulative.push(s);
        }
        Self { points, cumulative }
    }

    /// Length of one lap (m).
    pub fn length(&self) -> f32 {
        *self.cumulative.last().expect("non-empty")
    }

    /// Waypoints.
    pub fn points(&self) -> &[Point2<f32>] {
        &self.points
    }

    /// Point at arc length `s` (wrapped into one lap).
    pub fn point_at(&self, s: f32) -> Point2<f32> {
        let s = s.rem_euclid(self.length());
        let i = match self.cumulative.binary_search_by(|c| c.total_cmp(&s)) {
            Ok(i) => i.min(self.points.len() - 2),
            Err(i) => i.saturating_sub(1).min(self.points.len() - 2),
        };
        let seg = self.cumulative[i + 1] - self.cumulative[i];
        let t = if seg > 0.0 {
            (s - self.cumulative[i]) / seg
        } else {
            0.0
        };
        self.points[i] + (self.points[i + 1] - self.points[i]) * t
    }

    /// Projection of `p` on segment `i`: `(arc length, distance)`.
    fn project_on_segment(&self, i: usize, p: Point2<f32>) -> (f32, f32) {
        let a = self.points[i];
        let b = self.points[i + 1];
        let ab = b - a;
        let len2 = ab.norm_squared();
        let t = if len2 > 0.0 {
            ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = a + ab * t;
        (self.cumulative[i] + t * len2.sqrt(), (p - q).norm())
    }

    /// Global projection (no window): `(arc length in [0, L), distance)`.
    pub fn project(&self, p: Point2<f32>) -> (f32, f32) {
        (0..self.points.len() - 1)
            .map(|i| self.project_on_segment(i, p))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("at least one segment")
    }

    /// Distance from `p` to the route (m).
    pub fn distance(&self, p: Point2<f32>) -> f32 {
        self.project(p).1
    }
}

/// Tracks cumulative (multi-lap) progress along a route.
#[derive(Debug, Clone)]
pub struct ProgressTracker {
    route: RoutePolyline,
    /// Cumulative arc length (m), may exceed one lap.
    cumulative: f32,
    /// Laps completed: the most whole laps `cumulative` has reached. Driving
    /// back across the start line does not take a completed lap back, so the
    /// count (and the `lap` field of the trajectory log) never decreases.
    laps: usize,
    /// Search window around the last projection (m).
    window: f32,
}

impl ProgressTracker {
    /// Start at arc length 0 (the route start). `window` (m) bounds how far the
    /// projection may move per update (default use: 3 m).
    pub fn new(route: RoutePolyline, window: f32) -> Self {
        Self {
            route,
            cumulative: 0.0,
            laps: 0,
            window,
        }
    }

    /// The route.
    pub fn route(&self) -> &RoutePolyline {
        &self.route
    }

    /// Cumulative progress (m).
    pub fn cumulative(&self) -> f32 {
        self.cumulative
    }

    /// Completed laps: the highest `floor(cumulative / L)` reached so far
    /// (never decreases).
    pub fn laps(&self) -> usize {
        self.laps
    }

    fn note_laps(&mut self) {
        let whole = (self.cumulative / self.route.length()).floor().max(0.0) as usize;
        self.laps = self.laps.max(whole);
    }

    /// Set the cumulative progress (m), e.g. after the robot was carried.
    pub fn jump_to(&mut self, cumulative: f32) {
        self.cumulative = cumulative;
        self.note_laps();
    }

    /// Update with the robot position; returns `(cumulative progress, distance to route)`.
    ///
    /// The projection is the closest point of the route whose arc length lies
    /// within `window` of the previous one (wrapping around the loop).
    pub fn update(&mut self, p: Point2<f32>) -> (f32, f32) {
        let l = self.route.length();
        let here = self.cumulative.rem_euclid(l);
        let mut best: Option<(f32, f32)> = None;
        for i in 0..self.route.points.len() - 1 {
            let (s, d) = self.route.project_on_segment(i, p);
            // Signed arc-length difference to the previous projection, wrapped.
            let mut ds = s - here;
            if ds > l * 0.5 {
                ds -= l;
            } else if ds < -l * 0.5 {
                ds += l;
            }
            if ds.abs() > self.window {
                continue;
            }
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((ds, d));
            }
        }
        match best {
            Some((ds, d)) => {
                self.cumulative += ds;
                self.note_laps();
                (self.cumulative, d)
            }
            None => (self.cumulative, self.route.distance(p)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> RoutePolyline {
        RoutePolyline::new(vec![
            Point2::new(0.0, 0.0),
            Point2::new(10.0, 0.0),
            Point2::new(10.0, 10.0),
            Point2::new(0.0, 10.0),
            Point2::new(0.0, 0.0),
        ])
    }

    #[test]
    fn driving_back_across_the_start_does_not_take_a_lap_back() {
        let mut t = ProgressTracker::new(square(), 3.0);
        // Once around the 40 m square, 1 m past the start...
        let mut path: Vec<Point2<f32>> = (1..=10).map(|i| Point2::new(i as f32, 0.0)).collect();
        path.extend((1..=10).map(|i| Point2::new(10.0, i as f32)));
        path.extend((1..=10).map(|i| Point2::new(10.0 - i as f32, 10.0)));
        path.extend((1..=10).map(|i| Point2::new(0.0, 10.0 - i as f32)));
        path.push(Point2::new(1.0, 0.0));
        for p in &path {
            t.update(*p);
        }
        assert_eq!(t.laps(), 1);
        assert!((t.cumulative() - 41.0).abs() < 1e-3, "{}", t.cumulative());
        // ...then 2 m back across the start line: progress goes down, the lap stays.
        t.update(Point2::new(0.0, 1.0));
        assert!(t.cumulative() < 40.0, "{}", t.cumulative());
        assert_eq!(t.laps(), 1);
        // Forward again: still one lap until the next full loop.
        t.update(Point2::new(2.0, 0.0));
        assert_eq!(t.laps(), 1);
    }

    #[test]
    fn length_and_point_at() {
        let r = square();
        assert_eq!(r.length(), 40.0);
        assert_eq!(r.point_at(15.0), Point2::new(10.0, 5.0));
        assert_eq!(r.point_at(45.0), Point2::new(5.0, 0.0));
    }

    #[test]
    fn tracker_counts_laps_and_offsets() {
        let mut t = ProgressTracker::new(square(), 3.0);
        let mut s = 0.0f32;
        while s < 85.0 {
            let p = t.route().point_at(s) + nalgebra::Vector2::new(0.0, 0.3);
            t.update(p);
            s += 0.4;
        }
        assert_eq!(t.laps(), 2);
        assert!((t.cumulative() - 84.8).abs() < 0.5, "{}", t.cumulative());
    }

    #[test]
    fn tracker_does_not_jump_across_the_loop() {
        // At the start, a point near the end of the loop (0, 1) is 1 m away
        // in arc length backwards: progress goes back by 1 m, not forward 39 m.
        let mut t = ProgressTracker::new(square(), 3.0);
        let (c, d) = t.update(Point2::new(0.0, 1.0));
        assert!((c + 1.0).abs() < 1e-5, "{c}");
        assert!(d < 1e-6);
        assert_eq!(t.laps(), 0);
    }
}
