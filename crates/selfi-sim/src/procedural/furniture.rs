//! Furniture in the rooms beside the route, and thin-legged chairs around
//! the tables.

use rand::Rng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::scenario::{FurnitureSpec, ShapeSpec, SmallObjectSet, SmallObjectSpec};

use super::builder::{Builder, Solid, SolidKind};
use super::geometry::{Xy, collider_of, polyline_distance};
use super::layout::{Cell, Rect};

impl Builder<'_> {
    /// Furniture in every cell, tables with thin-legged chairs around them.
    pub(super) fn place_furniture(&mut self, rng: &mut ChaCha8Rng) {
        let cells: Vec<Cell> = (0..self.layout.rows())
            .flat_map(|j| (0..self.layout.cols()).map(move |i| Cell { i, j }))
            .collect();
        for cell in cells {
            let free = self.layout.free(cell);
            if free.size(0) < 2.4 || free.size(1) < 2.4 {
                continue;
            }
            let count =
                rng.random_range(self.cfg.furniture_per_cell.min..=self.cfg.furniture_per_cell.max);
            for _ in 0..count {
                for _attempt in 0..30 {
                    let Some((piece, table)) = draw_furniture(rng, free) else {
                        continue;
                    };
                    let collider = collider_of(&piece.shape);
                    if polyline_distance(&collider, &self.route) >= self.cfg.furniture_clearance
                        && self.clear_of_pedestrians(&collider, 0.55)
                        && self.clear_of_doors(&collider, 1.0)
                        && self.clear_of_solids(
                            &collider,
                            &[SolidKind::Furniture, SolidKind::Glass, SolidKind::Chair],
                            0.6,
                        )
                    {
                        self.furniture.push(piece.clone());
                        self.solids.push(Solid {
                            kind: SolidKind::Furniture,
                            collider,
                        });
                        if table {
                            self.place_chairs(rng, &piece.shape, free);
                        }
                        break;
                    }
                }
            }
        }
    }

    pub(super) fn place_chairs(&mut self, rng: &mut ChaCha8Rng, table: &ShapeSpec, free: Rect) {
        let count = rng.random_range(self.cfg.chairs_per_table.min..=self.cfg.chairs_per_table.max);
        let mut slots: Vec<(Xy, f32)> = match *table {
            ShapeSpec::Box {
                center,
                size,
                angle,
            } => {
                let (hx, hy) = (0.5 * size[0] + 0.3, 0.5 * size[1] + 0.3);
                let mut local = vec![(hx, 0.0), (-hx, 0.0), (0.0, hy), (0.0, -hy)];
                if size[0] > 1.3 {
                    let q = 0.25 * size[0];
                    local = vec![
                        (hx, 0.0),
                        (-hx, 0.0),
                        (q, hy),
                        (-q, hy),
                        (q, -hy),
                        (-q, -hy),
                    ];
                }
                let (c, s) = (angle.cos(), angle.sin());
                local
                    .into_iter()
                    .map(|(x, y)| {
                        let p = [center[0] + c * x - s * y, center[1] + s * x + c * y];
                        (p, (center[1] - p[1]).atan2(center[0] - p[0]))
                    })
                    .collect()
            }
            ShapeSpec::Circle { center, radius } => {
                let offset: f32 = rng.random_range(0.0..std::f32::consts::TAU);
                (0..4)
                    .map(|k| {
                        let a = offset + k as f32 * std::f32::consts::FRAC_PI_2;
                        let d = radius + 0.3;
                        (
                            [center[0] + d * a.cos(), center[1] + d * a.sin()],
                            a + std::f32::consts::PI,
                        )
                    })
                    .collect()
            }
        };
        slots.shuffle(rng);
        for (p, facing) in slots.into_iter().take(count as usize) {
            let side = rng.random_range(0.42..=0.48);
            let shape = ShapeSpec::Box {
                center: p,
                size: [side, side],
                angle: facing + rng.random_range(-0.3..=0.3),
            };
            let collider = collider_of(&shape);
            let inside = (0..2).all(|k| p[k] - 0.4 >= free.min[k] && p[k] + 0.4 <= free.max[k]);
            if inside
                && polyline_distance(&collider, &self.route) >= self.cfg.chair_clearance
                && self.clear_of_pedestrians(&collider, 0.5)
                && self.clear_of_doors(&collider, 0.9)
                && self.clear_of_solids(
                    &collider,
                    &[
                        SolidKind::Furniture,
                        SolidKind::Chair,
                        SolidKind::Wall,
                        SolidKind::Glass,
                    ],
                    0.03,
                )
            {
                self.small_objects.push(SmallObjectSpec {
                    shape,
                    set: SmallObjectSet::Always,
                    height: Some(rng.random_range(0.75..=0.95)),
                    thin_legged: true,
                    color: None,
                    jitter: 0.0,
                });
                self.solids.push(Solid {
                    kind: SolidKind::Chair,
                    collider,
                });
            }
        }
    }
}

/// A furniture piece for a cell with free rectangle `free`, and whether it is
/// a table (gets chairs). `None` when it does not fit.
pub(super) fn draw_furniture(rng: &mut ChaCha8Rng, free: Rect) -> Option<(FurnitureSpec, bool)> {
    let kind = rng.random_range(0..6u32);
    // (length, depth, height, against a wall, table)
    let (len, depth, height, against_wall, table) = match kind {
        0 => (
            rng.random_range(1.2..=1.8),
            rng.random_range(0.7..=0.9),
            0.74,
            false,
            true,
        ),
        1 => {
            let r: f32 = rng.random_range(0.35..=0.5);
            (2.0 * r, 2.0 * r, 0.74, false, true)
        }
        2 => (
            rng.random_range(0.8..=2.0),
            rng.random_range(0.35..=0.5),
            rng.random_range(0.9..=1.0),
            true,
            false,
        ),
        3 => (
            rng.random_range(1.2..=2.2),
            rng.random_range(0.45..=0.8),
            rng.random_range(0.42..=0.5),
            rng.random_bool(0.5),
            false,
        ),
        4 => (
            rng.random_range(1.5..=3.0),
            0.6,
            rng.random_range(0.9..=1.0),
            true,
            false,
        ),
        _ => {
            let r: f32 = rng.random_range(0.25..=0.5);
            (2.0 * r, 2.0 * r, rng.random_range(0.6..=0.9), false, false)
        }
    };
    let round = kind == 1 || kind == 5;
    let shape = if against_wall {
        let side = rng.random_range(0..4u32);
        let along_x = side < 2;
        let (axis, other) = if along_x { (0, 1) } else { (1, 0) };
        if free.size(axis) < len + 0.2 {
            return None;
        }
        let mut c = [0.0; 2];
        c[axis] =
            rng.random_range(free.min[axis] + 0.5 * len + 0.1..=free.max[axis] - 0.5 * len - 0.1);
        c[other] = if side % 2 == 0 {
            free.min[other] + 0.5 * depth + 0.03
        } else {
            free.max[other] - 0.5 * depth - 0.03
        };
        ShapeSpec::Box {
            center: c,
            size: [len, depth],
            angle: if along_x {
                0.0
            } else {
                std::f32::consts::FRAC_PI_2
            },
        }
    } else {
        let half = 0.5 * len.hypot(depth) + 0.1;
        if free.size(0) < 2.0 * half || free.size(1) < 2.0 * half {
            return None;
        }
        let c = [
            rng.random_range(free.min[0] + half..=free.max[0] - half),
            rng.random_range(free.min[1] + half..=free.max[1] - half),
        ];
        if round {
            ShapeSpec::Circle {
                center: c,
                radius: 0.5 * len,
            }
        } else {
            let angle = if rng.random_bool(0.7) {
                if rng.random_bool(0.5) {
                    0.0
                } else {
                    std::f32::consts::FRAC_PI_2
                }
            } else {
                rng.random_range(0.0..std::f32::consts::PI)
            };
            ShapeSpec::Box {
                center: c,
                size: [len, depth],
                angle,
            }
        }
    };
    Some((
        FurnitureSpec {
            shape,
            height: Some(height),
            appearance: None,
        },
        table,
    ))
}
