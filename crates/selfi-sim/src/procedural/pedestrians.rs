//! Pedestrian streams along and across the route.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::scenario::{PedestrianMode, PedestrianSpec, RepeatSpec};

use super::builder::Builder;
use super::geometry::{Xy, dist};
use super::layout::Cell;

impl Builder<'_> {
    /// Pedestrians walking along stretches of the route, across rooms on the
    /// loop, and around the whole loop.
    pub(super) fn place_pedestrians(&mut self, rng: &mut ChaCha8Rng) {
        let total = rng.random_range(self.cfg.pedestrians.min..=self.cfg.pedestrians.max);
        // Rooms the route goes straight through, with the axis it travels along.
        let n = self.ring.len();
        let crossing_cells: Vec<(Cell, usize)> = (0..n)
            .filter_map(|k| {
                let (pin, pout) = (&self.passages[(k + n - 1) % n], &self.passages[k]);
                let free = self.layout.free(self.ring[k]);
                let travel = if pout.side.is_vertical() { 0 } else { 1 };
                (pin.side == pout.side && free.size(0) >= 3.0 && free.size(1) >= 3.0)
                    .then_some((self.ring[k], travel))
            })
            .collect();
        let lap = self.lap();
        let mut left = total;
        while left > 0 {
            let count = if left >= 2 && rng.random_bool(0.35) {
                rng.random_range(2..=left.min(4))
            } else {
                1
            };
            let kind = rng.random_range(0..10u32);
            let (route, mode) = if (6..=8).contains(&kind) && !crossing_cells.is_empty() {
                let (cell, travel) = crossing_cells[rng.random_range(0..crossing_cells.len())];
                let safe = self.layout.safe(cell);
                let at = rng.random_range(safe.min[travel]..=safe.max[travel]);
                let mut a = [0.0; 2];
                let mut b = [0.0; 2];
                a[travel] = at;
                b[travel] = at;
                a[1 - travel] = safe.min[1 - travel];
                b[1 - travel] = safe.max[1 - travel];
                if rng.random_bool(0.5) {
                    std::mem::swap(&mut a, &mut b);
                }
                (vec![a, b], PedestrianMode::PingPong)
            } else if kind == 9 {
                let mut r: Vec<Xy> = self.route[..self.route.len() - 1].to_vec();
                if rng.random_bool(0.7) {
                    r.reverse();
                }
                (r, PedestrianMode::Loop)
            } else {
                let s0 = rng.random_range(0.0..lap);
                let longest = (0.6 * lap).clamp(1.0, 30.0);
                let len = rng.random_range(longest.min(6.0)..=longest);
                let mut r = self.sub_route(s0, s0 + len);
                if rng.random_bool(0.5) {
                    r.reverse();
                }
                (r, PedestrianMode::PingPong)
            };
            let spawn_time = rng.random_range(0.0..20.0);
            let speed = rng.random_bool(0.5).then(|| rng.random_range(0.8..=1.4));
            let dwell = if rng.random_bool(0.3) {
                rng.random_range(1.0..6.0)
            } else {
                0.0
            };
            let repeat = (count > 1).then(|| RepeatSpec {
                count,
                interval: rng.random_range(3.0..10.0),
            });
            self.pedestrians.push(PedestrianSpec {
                route,
                spawn_time,
                speed,
                mode,
                dwell,
                repeat,
            });
            left -= count;
        }
    }

    /// The route between arc lengths `s0 < s1` (wrapping around the lap).
    pub(super) fn sub_route(&self, s0: f32, s1: f32) -> Vec<Xy> {
        let lap = self.lap();
        let n = self.route.len() - 1;
        let (p0, _) = self.route_at(s0);
        let mut out = vec![[p0.x, p0.y]];
        for k in 0..2 * n {
            let s = self.arc[k % n] + (k / n) as f32 * lap;
            if s > s0 && s < s1 {
                out.push(self.route[k % n]);
            }
        }
        let (p1, _) = self.route_at(s1);
        out.push([p1.x, p1.y]);
        out.dedup_by(|b, a| dist(*a, *b) < 1e-2);
        out
    }
}
