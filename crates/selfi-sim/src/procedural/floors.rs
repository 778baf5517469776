//! Uneven mats across the route and a distinct floor region per room and
//! corridor.

use nalgebra::Vector2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::scenario::FloorSpec;

use super::builder::{Builder, SolidKind};
use super::layout::{Cell, Rect};

impl Builder<'_> {
    /// Uneven rubber mats across straight stretches of the route.
    pub(super) fn place_mats(&mut self, rng: &mut ChaCha8Rng) {
        let count = rng.random_range(self.cfg.mats.min..=self.cfg.mats.max);
        let lap = self.lap();
        // Stretches at least 0.6 m from a turn: `(start arc, length)`.
        let stretches: Vec<(f32, f32)> = self
            .arc
            .windows(2)
            .filter(|w| w[1] - w[0] >= 1.2)
            .map(|w| (w[0] + 0.6, w[1] - w[0] - 1.2))
            .collect();
        if stretches.is_empty() {
            return;
        }
        let total: f32 = stretches.iter().map(|s| s.1).sum();
        let mut placed: Vec<f32> = Vec::new();
        for _attempt in 0..count * 20 {
            if placed.len() == count as usize {
                break;
            }
            let mut u = rng.random_range(0.0..=total);
            let mut s = stretches[0].0;
            for &(start, len) in &stretches {
                s = start + u.min(len);
                if u <= len {
                    break;
                }
                u -= len;
            }
            let spaced = placed.iter().all(|&o| {
                let d = (o - s).abs();
                d.min(lap - d) >= 4.0
            });
            if !spaced {
                continue;
            }
            let k = self
                .arc
                .partition_point(|&a| a <= s)
                .clamp(1, self.route.len() - 1);
            let to_ends = (s - self.arc[k - 1]).min(self.arc[k] - s);
            let (q, dir) = self.route_at(s);
            let normal = Vector2::new(-dir.y, dir.x);
            let half_len = rng.random_range(0.4..=1.0f32).min(to_ends - 0.1);
            let half_width = rng
                .random_range(0.6..=1.3f32)
                .min(self.clearance(q, &[SolidKind::Wall, SolidKind::Glass]));
            let corner = |a: f32, b: f32| {
                let p = q + dir * a + normal * b;
                [p.x, p.y]
            };
            let mut color = [0u8; 3];
            while color == [0, 0, 0] || self.floors.iter().any(|f| f.color == color) {
                let grey = rng.random_range(36..=62u8);
                color = [grey, grey, grey.saturating_add(rng.random_range(0..=8))];
            }
            placed.push(s);
            self.floors.push(FloorSpec {
                polygon: vec![
                    corner(-half_len, -half_width),
                    corner(half_len, -half_width),
                    corner(half_len, half_width),
                    corner(-half_len, half_width),
                ],
                color,
                tile: Some(0.0),
                uneven: true,
            });
        }
    }

    /// A floor region per room and one per corridor band, in distinct colours;
    /// mats (already placed) stay on top.
    pub(super) fn paint_floors(&mut self, rng: &mut ChaCha8Rng) {
        const PALETTE: [[u8; 3]; 12] = [
            [198, 188, 168],
            [150, 150, 156],
            [150, 105, 65],
            [100, 115, 150],
            [95, 125, 100],
            [185, 130, 100],
            [90, 90, 102],
            [225, 225, 218],
            [150, 70, 65],
            [90, 140, 140],
            [210, 190, 140],
            [110, 120, 132],
        ];
        const TILES: [f32; 9] = [0.0, 0.25, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2];
        let mut regions: Vec<Rect> = Vec::new();
        for j in 0..self.layout.rows() {
            for i in 0..self.layout.cols() {
                let cell = Cell { i, j };
                if self.layout.is_room(cell) {
                    regions.push(self.layout.rect(cell));
                }
            }
        }
        let (w, h) = (
            *self.layout.xs.last().expect("grid"),
            *self.layout.ys.last().expect("grid"),
        );
        for (j, &corridor) in self.layout.row_corridor.iter().enumerate() {
            if corridor {
                regions.push(Rect {
                    min: [0.0, self.layout.ys[j]],
                    max: [w, self.layout.ys[j + 1]],
                });
            }
        }
        for (i, &corridor) in self.layout.col_corridor.iter().enumerate() {
            if corridor {
                regions.push(Rect {
                    min: [self.layout.xs[i], 0.0],
                    max: [self.layout.xs[i + 1], h],
                });
            }
        }
        let mut floors = Vec::with_capacity(regions.len() + self.floors.len());
        let mut used: Vec<[u8; 3]> = self.floors.iter().map(|f| f.color).collect();
        for region in regions {
            let base = PALETTE[rng.random_range(0..PALETTE.len())];
            let mut color = base;
            while used.contains(&color) {
                color = base.map(|c| c.saturating_add_signed(rng.random_range(-14..=14)));
            }
            used.push(color);
            floors.push(FloorSpec {
                polygon: region.polygon(),
                color,
                tile: Some(TILES[rng.random_range(0..TILES.len())]),
                uneven: false,
            });
        }
        floors.append(&mut self.floors);
        self.floors = floors;
    }
}
