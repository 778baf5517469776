//! The grid of rooms and corridors: cells, bands and their sizes, the ring
//! of border cells the route runs through.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::ProceduralConfig;
use super::geometry::Xy;
use super::route::straight_lap_length;

/// Clearance the route keeps from every wall face (m).
pub const WALL_MARGIN: f32 = 0.6;

/// Band-size blend factors are drawn in `[BLEND_MIN, 1]`.
pub(super) const BLEND_MIN: f32 = 0.15;

/// Layout draws before falling back to a plain grid of rooms.
pub(super) const LAYOUT_ATTEMPTS: usize = 64;

/// A cell of the grid: column `i`, row `j`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Cell {
    pub(super) i: usize,
    pub(super) j: usize,
}

/// An axis-aligned rectangle (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Rect {
    pub(super) min: Xy,
    pub(super) max: Xy,
}

impl Rect {
    /// Shrunk by `m` on every side; an axis too short collapses to its centre.
    pub(super) fn shrink(self, m: f32) -> Rect {
        let mut r = self;
        for k in 0..2 {
            if self.max[k] - self.min[k] >= 2.0 * m {
                r.min[k] = self.min[k] + m;
                r.max[k] = self.max[k] - m;
            } else {
                let c = 0.5 * (self.min[k] + self.max[k]);
                r.min[k] = c;
                r.max[k] = c;
            }
        }
        r
    }

    pub(super) fn size(&self, k: usize) -> f32 {
        self.max[k] - self.min[k]
    }

    pub(super) fn center(&self) -> Xy {
        [
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
        ]
    }

    pub(super) fn polygon(&self) -> Vec<Xy> {
        vec![
            self.min,
            [self.max[0], self.min[1]],
            self.max,
            [self.min[0], self.max[1]],
        ]
    }
}

/// The grid: wall centre lines and which bands are corridors.
#[derive(Debug, Clone)]
pub(super) struct Layout {
    /// Wall thickness (m).
    pub(super) t: f32,
    /// Vertical grid lines `x_0 = 0 < ... < x_C` (m).
    pub(super) xs: Vec<f32>,
    /// Horizontal grid lines `y_0 = 0 < ... < y_R` (m).
    pub(super) ys: Vec<f32>,
    pub(super) col_corridor: Vec<bool>,
    pub(super) row_corridor: Vec<bool>,
}

impl Layout {
    pub(super) fn cols(&self) -> usize {
        self.xs.len() - 1
    }

    pub(super) fn rows(&self) -> usize {
        self.ys.len() - 1
    }

    pub(super) fn on_ring(&self, c: Cell) -> bool {
        c.i == 0 || c.j == 0 || c.i + 1 == self.cols() || c.j + 1 == self.rows()
    }

    /// The ring of border cells, counter-clockwise from the south-west corner.
    pub(super) fn ring(&self) -> Vec<Cell> {
        let (c, r) = (self.cols(), self.rows());
        let mut ring = Vec::with_capacity(2 * (c + r) - 4);
        ring.extend((0..c).map(|i| Cell { i, j: 0 }));
        ring.extend((1..r).map(|j| Cell { i: c - 1, j }));
        ring.extend((0..c - 1).rev().map(|i| Cell { i, j: r - 1 }));
        ring.extend((1..r - 1).rev().map(|j| Cell { i: 0, j }));
        ring
    }

    /// Cell rectangle between wall centre lines.
    pub(super) fn rect(&self, c: Cell) -> Rect {
        Rect {
            min: [self.xs[c.i], self.ys[c.j]],
            max: [self.xs[c.i + 1], self.ys[c.j + 1]],
        }
    }

    /// Free rectangle of a cell, between wall faces.
    pub(super) fn free(&self, c: Cell) -> Rect {
        self.rect(c).shrink(0.5 * self.t)
    }

    /// Where the route may go in a cell: [`WALL_MARGIN`] from every wall face.
    pub(super) fn safe(&self, c: Cell) -> Rect {
        self.free(c).shrink(WALL_MARGIN)
    }

    pub(super) fn is_room(&self, c: Cell) -> bool {
        !self.col_corridor[c.i] && !self.row_corridor[c.j]
    }
}

/// Band sizes, blended between their smallest and largest by `s * u`.
pub(super) fn band_sizes(cfg: &ProceduralConfig, corridor: &[bool], u: &[f32], s: f32) -> Vec<f32> {
    corridor
        .iter()
        .zip(u)
        .map(|(&c, &u)| {
            let iv = if c { cfg.corridor_width } else { cfg.room_size };
            let w = (s * u).clamp(0.0, 1.0);
            iv.min + (iv.max - iv.min) * w + cfg.wall_thickness
        })
        .collect()
}

pub(super) fn grid_lines(sizes: &[f32]) -> Vec<f32> {
    let mut lines = vec![0.0];
    for s in sizes {
        let last = *lines.last().expect("starts with 0");
        lines.push(last + s);
    }
    lines
}

/// Band kinds and blend factors of a layout family; `at(s)` picks its member.
#[derive(Debug, Clone)]
pub(super) struct LayoutFamily {
    pub(super) col_corridor: Vec<bool>,
    pub(super) row_corridor: Vec<bool>,
    pub(super) col_u: Vec<f32>,
    pub(super) row_u: Vec<f32>,
}

impl LayoutFamily {
    pub(super) fn at(&self, cfg: &ProceduralConfig, s: f32) -> Layout {
        Layout {
            t: cfg.wall_thickness,
            xs: grid_lines(&band_sizes(cfg, &self.col_corridor, &self.col_u, s)),
            ys: grid_lines(&band_sizes(cfg, &self.row_corridor, &self.row_u, s)),
            col_corridor: self.col_corridor.clone(),
            row_corridor: self.row_corridor.clone(),
        }
    }

    /// Lap lengths of the straight (no wander) route over the family.
    pub(super) fn length_range(&self, cfg: &ProceduralConfig) -> (f32, f32) {
        (
            straight_lap_length(cfg, &self.at(cfg, 0.0)),
            straight_lap_length(cfg, &self.at(cfg, 1.0 / BLEND_MIN)),
        )
    }

    /// The member whose straight lap is `target` long (bisection: the length
    /// grows monotonically with every band size).
    pub(super) fn solve(&self, cfg: &ProceduralConfig, target: f32) -> Layout {
        let (mut lo, mut hi) = (0.0f32, 1.0 / BLEND_MIN);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if straight_lap_length(cfg, &self.at(cfg, mid)) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        self.at(cfg, 0.5 * (lo + hi))
    }
}

/// Lap lengths the generator aims at, inside `lap_length` with room for the
/// route's wander.
pub(super) fn target_range(cfg: &ProceduralConfig) -> (f32, f32) {
    let span = cfg.lap_length.max - cfg.lap_length.min;
    (
        cfg.lap_length.min + 0.1 * span,
        cfg.lap_length.max - 0.2 * span,
    )
}

pub(super) fn draw_layout(cfg: &ProceduralConfig, rng: &mut ChaCha8Rng) -> Layout {
    let (lo, hi) = target_range(cfg);
    for _ in 0..LAYOUT_ATTEMPTS {
        let c = rng.random_range(cfg.columns.min..=cfg.columns.max) as usize;
        let r = rng.random_range(cfg.rows.min..=cfg.rows.max) as usize;
        let mut border = |n: usize, k: usize| {
            (k == 0 || k + 1 == n) && rng.random_bool(f64::from(cfg.corridor_probability))
        };
        let col_corridor: Vec<bool> = (0..c).map(|k| border(c, k)).collect();
        let row_corridor: Vec<bool> = (0..r).map(|k| border(r, k)).collect();
        let family = LayoutFamily {
            col_corridor,
            row_corridor,
            col_u: (0..c).map(|_| rng.random_range(BLEND_MIN..=1.0)).collect(),
            row_u: (0..r).map(|_| rng.random_range(BLEND_MIN..=1.0)).collect(),
        };
        let (l0, l1) = family.length_range(cfg);
        let (a, b) = (lo.max(l0), hi.min(l1));
        if a <= b {
            let target = rng.random_range(a..=b);
            return family.solve(cfg, target);
        }
    }
    fallback_layout(cfg).expect("validate() checked that a plain grid of rooms fits the lap length")
}

/// The first plain grid of rooms (no corridors, equal blend) whose lap can
/// hit the target range, sized to the middle of what it can reach.
pub(super) fn fallback_layout(cfg: &ProceduralConfig) -> Option<Layout> {
    let (lo, hi) = target_range(cfg);
    for c in cfg.columns.min..=cfg.columns.max {
        for r in cfg.rows.min..=cfg.rows.max {
            let family = LayoutFamily {
                col_corridor: vec![false; c as usize],
                row_corridor: vec![false; r as usize],
                col_u: vec![1.0; c as usize],
                row_u: vec![1.0; r as usize],
            };
            let (l0, l1) = family.length_range(cfg);
            let (a, b) = (lo.max(l0), hi.min(l1));
            if a <= b {
                return Some(family.solve(cfg, 0.5 * (a + b)));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_visits_every_border_cell_once_counter_clockwise() {
        let cfg = ProceduralConfig::default();
        let family = LayoutFamily {
            col_corridor: vec![false; 4],
            row_corridor: vec![false; 3],
            col_u: vec![1.0; 4],
            row_u: vec![1.0; 3],
        };
        let layout = family.at(&cfg, 0.0);
        let ring = layout.ring();
        assert_eq!(ring.len(), 10);
        assert_eq!(ring[0], Cell { i: 0, j: 0 });
        assert_eq!(ring[3], Cell { i: 3, j: 0 });
        assert_eq!(ring[5], Cell { i: 3, j: 2 });
        assert_eq!(ring[9], Cell { i: 0, j: 1 });
        for w in ring.windows(2) {
            assert_eq!(w[0].i.abs_diff(w[1].i) + w[0].j.abs_diff(w[1].j), 1);
        }
    }

    #[test]
    fn straight_lap_of_a_square_ring_of_rooms() {
        let cfg = ProceduralConfig::default();
        let family = LayoutFamily {
            col_corridor: vec![false; 3],
            row_corridor: vec![false; 3],
            col_u: vec![1.0; 3],
            row_u: vec![1.0; 3],
        };
        // 3 x 3 rooms of 4.15 m bands: the centre lines form a square of side
        // 8.3 m, cut at its four corners by chamfers of 1 m legs.
        let layout = family.at(&cfg, 0.0);
        let side = 2.0 * (4.0 + cfg.wall_thickness);
        let expected = 4.0 * side - 4.0 * (2.0 - std::f32::consts::SQRT_2);
        approx::assert_relative_eq!(straight_lap_length(&cfg, &layout), expected, epsilon = 1e-3);
    }

    #[test]
    fn solve_hits_the_target_lap() {
        let cfg = ProceduralConfig::default();
        let family = LayoutFamily {
            col_corridor: vec![true, false, false, true],
            row_corridor: vec![false, false, true],
            col_u: vec![0.3, 0.9, 0.5, 1.0],
            row_u: vec![0.7, 0.2, 0.6],
        };
        let (lo, hi) = family.length_range(&cfg);
        assert!(
            30.0 < lo && lo < 40.0 && 60.0 < hi && hi < 70.0,
            "{lo}..{hi}"
        );
        for target in [lo + 0.5, 50.0, hi - 0.5] {
            let lap = straight_lap_length(&cfg, &family.solve(&cfg, target));
            approx::assert_relative_eq!(lap, target, epsilon = 0.05);
        }
    }
}
