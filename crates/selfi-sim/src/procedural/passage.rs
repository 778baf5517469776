//! Where the route passes from one ring cell to the next: a doorway in the
//! shared wall, or an open corridor section.

use nalgebra::Vector2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::ProceduralConfig;
use super::geometry::Xy;
use super::layout::{Cell, Layout, WALL_MARGIN};

/// Minimum length of wall beside a doorway (m).
pub(super) const JAMB: f32 = 0.3;

/// Depth of the points in front of and behind a doorway that make the route
/// cross it perpendicularly (m).
pub(super) const APPROACH_DEPTH: f32 = 0.8;

/// A side of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Side {
    East,
    North,
    West,
    South,
}

impl Side {
    /// The side of `a` that faces its neighbour `b`.
    pub(super) fn between(a: Cell, b: Cell) -> Side {
        if b.i > a.i {
            Side::East
        } else if b.i < a.i {
            Side::West
        } else if b.j > a.j {
            Side::North
        } else {
            Side::South
        }
    }

    /// Whether the boundary on this side is a vertical line (`x` = const).
    pub(super) fn is_vertical(self) -> bool {
        matches!(self, Side::East | Side::West)
    }

    /// Unit normal pointing out of the cell through this side.
    pub(super) fn normal(self) -> Vector2<f32> {
        match self {
            Side::East => Vector2::new(1.0, 0.0),
            Side::North => Vector2::new(0.0, 1.0),
            Side::West => Vector2::new(-1.0, 0.0),
            Side::South => Vector2::new(0.0, -1.0),
        }
    }
}

/// Where the route passes from one ring cell to the next.
#[derive(Debug, Clone)]
pub(super) struct Passage {
    pub(super) from: Cell,
    pub(super) to: Cell,
    /// Side of `from` facing `to`.
    pub(super) side: Side,
    /// `x` (vertical boundary) or `y` (horizontal boundary) of the shared wall line.
    pub(super) line: f32,
    /// Extent of the shared boundary along the line, grid line to grid line.
    pub(super) lo: f32,
    pub(super) hi: f32,
    /// Doorway width (between wall-end centre lines); `None`: open corridor.
    pub(super) door: Option<f32>,
    /// Coordinate along the line where the route crosses (door centre).
    pub(super) at: f32,
    /// Approach depths into `from` and `to` for a doorway (m).
    pub(super) depth_from: f32,
    pub(super) depth_to: f32,
}

impl Passage {
    pub(super) fn new(layout: &Layout, from: Cell, to: Cell) -> Passage {
        let side = Side::between(from, to);
        let (line, lo, hi) = match side {
            Side::East => (
                layout.xs[from.i + 1],
                layout.ys[from.j],
                layout.ys[from.j + 1],
            ),
            Side::West => (layout.xs[from.i], layout.ys[from.j], layout.ys[from.j + 1]),
            Side::North => (
                layout.ys[from.j + 1],
                layout.xs[from.i],
                layout.xs[from.i + 1],
            ),
            Side::South => (layout.ys[from.j], layout.xs[from.i], layout.xs[from.i + 1]),
        };
        let corridor = if side.is_vertical() {
            layout.row_corridor[from.j]
        } else {
            layout.col_corridor[from.i]
        };
        let across = |c: Cell| {
            let r = layout.rect(c);
            if side.is_vertical() {
                r.size(0)
            } else {
                r.size(1)
            }
        };
        Passage {
            from,
            to,
            side,
            line,
            lo,
            hi,
            door: (!corridor).then_some(0.0),
            at: 0.5 * (lo + hi),
            depth_from: APPROACH_DEPTH.min(0.5 * across(from)),
            depth_to: APPROACH_DEPTH.min(0.5 * across(to)),
        }
    }

    /// Point at coordinate `along` on the line, moved `offset` towards `to`.
    pub(super) fn point(&self, along: f32, offset: f32) -> Xy {
        let n = self.side.normal();
        let base = if self.side.is_vertical() {
            [self.line, along]
        } else {
            [along, self.line]
        };
        [base[0] + n.x * offset, base[1] + n.y * offset]
    }

    /// Half-range within which the crossing may move off the boundary's centre.
    pub(super) fn wander_range(&self, t: f32) -> f32 {
        let free = self.hi - self.lo - t;
        match self.door {
            Some(w) => (0.5 * (free - w) - JAMB).max(0.0),
            None => (0.5 * free - WALL_MARGIN).max(0.0),
        }
    }

    /// Route points crossing the passage: in front of and behind a doorway,
    /// or one point on an open corridor boundary.
    pub(super) fn crossing(&self) -> Vec<Xy> {
        match self.door {
            Some(_) => vec![
                self.point(self.at, -self.depth_from),
                self.point(self.at, self.depth_to),
            ],
            None => vec![self.point(self.at, 0.0)],
        }
    }

    /// Centre of the doorway on the wall line, if it is one.
    pub(super) fn door_center(&self) -> Option<Xy> {
        self.door.map(|_| self.point(self.at, 0.0))
    }

    pub(super) fn joins(&self, a: Cell, b: Cell) -> bool {
        (self.from == a && self.to == b) || (self.from == b && self.to == a)
    }
}

/// Passages of a ring; `rng` moves crossings and sizes doors, `None` centres them.
pub(super) fn passages(
    cfg: &ProceduralConfig,
    layout: &Layout,
    ring: &[Cell],
    mut rng: Option<&mut ChaCha8Rng>,
    wander: f32,
) -> Vec<Passage> {
    let n = ring.len();
    (0..n)
        .map(|k| {
            let mut p = Passage::new(layout, ring[k], ring[(k + 1) % n]);
            if let Some(rng) = rng.as_deref_mut() {
                if p.door.is_some() {
                    p.door = Some(rng.random_range(cfg.door_width.min..=cfg.door_width.max));
                }
                let u: f32 = rng.random_range(-1.0..=1.0);
                p.at += wander * u * p.wander_range(layout.t);
            } else if p.door.is_some() {
                p.door = Some(cfg.door_width.min);
            }
            p
        })
        .collect()
}
