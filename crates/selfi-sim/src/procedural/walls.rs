//! Walls with their doorways, glass walls, and free-standing glass
//! partitions.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::scenario::WallSpec;
use crate::scenario::validate_helpers::segment_cuboid;
use crate::world::Collider;

use super::builder::{Builder, Solid, SolidKind};
use super::geometry::{Xy, dist, polyline_distance};
use super::layout::Cell;

impl Builder<'_> {
    pub(super) fn push_wall(&mut self, a: Xy, b: Xy, glass: bool) {
        if dist(a, b) < 1e-2 {
            return;
        }
        let t = if glass { 0.05 } else { self.layout.t };
        let (iso, cub) = segment_cuboid(a, b, t);
        let spec = WallSpec {
            points: vec![a, b],
            closed: false,
            thickness: (!glass).then_some(t),
            height: None,
            appearance: None,
        };
        if glass {
            self.glass.push(spec);
        } else {
            self.walls.push(spec);
            self.opaque.push((a, b, t));
        }
        self.solids.push(Solid {
            kind: if glass {
                SolidKind::Glass
            } else {
                SolidKind::Wall
            },
            collider: Collider::Cuboid(iso, cub),
        });
    }

    /// One wall piece per cell side: outer walls, doorways with their jambs,
    /// open corridor boundaries, and glass or opaque walls elsewhere.
    pub(super) fn build_walls(&mut self, rng: &mut ChaCha8Rng) {
        let (c, r) = (self.layout.cols(), self.layout.rows());
        let p_glass = f64::from(self.cfg.glass_wall_probability);
        // Vertical boundaries x = xs[i] between cells (i-1, j) and (i, j).
        let mut pieces: Vec<(Xy, Xy, Option<Cell>, Option<Cell>)> = Vec::new();
        for i in 0..=c {
            for j in 0..r {
                let x = self.layout.xs[i];
                let a = (i > 0).then(|| Cell { i: i - 1, j });
                let b = (i < c).then_some(Cell { i, j });
                pieces.push(([x, self.layout.ys[j]], [x, self.layout.ys[j + 1]], a, b));
            }
        }
        for j in 0..=r {
            for i in 0..c {
                let y = self.layout.ys[j];
                let a = (j > 0).then(|| Cell { i, j: j - 1 });
                let b = (j < r).then_some(Cell { i, j });
                pieces.push(([self.layout.xs[i], y], [self.layout.xs[i + 1], y], a, b));
            }
        }
        for (a, b, ca, cb) in pieces {
            match (ca, cb) {
                (Some(ca), Some(cb)) => {
                    let passage = self.passages.iter().find(|p| p.joins(ca, cb)).cloned();
                    match passage {
                        Some(p) => {
                            if let Some(w) = p.door {
                                let (lo, hi) =
                                    (p.point(p.at - 0.5 * w, 0.0), p.point(p.at + 0.5 * w, 0.0));
                                // Wall ends ordered along the boundary.
                                let (first, second) = if dist(a, lo) < dist(a, hi) {
                                    (lo, hi)
                                } else {
                                    (hi, lo)
                                };
                                self.push_wall(a, first, false);
                                self.push_wall(second, b, false);
                            }
                        }
                        None => {
                            let seen = self.layout.on_ring(ca) || self.layout.on_ring(cb);
                            let glass = seen && rng.random_bool(p_glass);
                            self.push_wall(a, b, glass);
                        }
                    }
                }
                _ => {
                    let glass = rng.random_bool(0.5 * p_glass);
                    self.push_wall(a, b, glass);
                }
            }
        }
    }

    /// Rooms on the loop that can hold a free-standing glass partition.
    pub(super) fn place_glass_partitions(&mut self, rng: &mut ChaCha8Rng) {
        let count = rng.random_range(self.cfg.glass_partitions.min..=self.cfg.glass_partitions.max);
        let rooms: Vec<Cell> = self
            .ring
            .iter()
            .copied()
            .filter(|c| {
                let f = self.layout.free(*c);
                self.layout.is_room(*c) && f.size(0) >= 3.5 && f.size(1) >= 3.5
            })
            .collect();
        if rooms.is_empty() {
            return;
        }
        let gap = self.cfg.furniture_clearance.max(1.0);
        for _ in 0..count {
            for _attempt in 0..30 {
                let cell = rooms[rng.random_range(0..rooms.len())];
                let area = self.layout.free(cell).shrink(0.5);
                let axis = rng.random_range(0..2usize);
                let max_len = (area.size(axis) - 0.2).min(3.0);
                if max_len < 1.5 {
                    continue;
                }
                let len = rng.random_range(1.5..=max_len);
                let mut a = [0.0; 2];
                a[axis] = rng.random_range(area.min[axis]..=area.max[axis] - len);
                a[1 - axis] = rng.random_range(area.min[1 - axis]..=area.max[1 - axis]);
                let mut b = a;
                b[axis] += len;
                let (iso, cub) = segment_cuboid(a, b, 0.05);
                let collider = Collider::Cuboid(iso, cub);
                if polyline_distance(&collider, &self.route) >= gap
                    && self.clear_of_pedestrians(&collider, 0.6)
                    && self.clear_of_doors(&collider, 1.2)
                    && self.clear_of_solids(&collider, &[SolidKind::Glass], 0.6)
                {
                    self.glass.push(WallSpec {
                        points: vec![a, b],
                        closed: false,
                        thickness: None,
                        height: None,
                        appearance: None,
                    });
                    self.solids.push(Solid {
                        kind: SolidKind::Glass,
                        collider,
                    });
                    break;
                }
            }
        }
    }
}
