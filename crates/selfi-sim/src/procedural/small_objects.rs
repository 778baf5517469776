//! Train-set small objects on the route.

use nalgebra::{Point2, Vector2};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::scenario::{ShapeSpec, SmallObjectSet, SmallObjectSpec};

use super::builder::{Builder, SolidKind};
use super::geometry::extent;

/// Colours of the training set of small objects (cardboard, bins, crates).
/// The built-in scenarios use these for their `train` set and none of them
/// for their `unseen` set; the generator uses only these.
pub const TRAIN_SMALL_OBJECT_COLORS: [[u8; 3]; 6] = [
    [156, 112, 68],
    [40, 80, 170],
    [230, 120, 30],
    [40, 130, 70],
    [200, 180, 140],
    [96, 96, 104],
];

impl Builder<'_> {
    /// Train-set small objects on the route, each with a way around it.
    pub(super) fn place_small_objects(&mut self, rng: &mut ChaCha8Rng) {
        let count = rng.random_range(self.cfg.small_objects.min..=self.cfg.small_objects.max);
        let lap = self.lap();
        let spacing = (lap / (count as f32 + 1.0)).min(4.0);
        let jitter = self.cfg.small_object_jitter;
        let doors = self.door_centers();
        let all = [
            SolidKind::Wall,
            SolidKind::Glass,
            SolidKind::Furniture,
            SolidKind::Chair,
        ];
        let mut placed: Vec<f32> = Vec::new();
        for _attempt in 0..count * 12 {
            if placed.len() == count as usize {
                break;
            }
            let s = rng.random_range(0.0..lap);
            let (q, dir) = self.route_at(s);
            let normal = Vector2::new(-dir.y, dir.x);
            let c = q + normal * rng.random_range(-0.25..=0.25);
            let shape = if rng.random_bool(0.6) {
                ShapeSpec::Box {
                    center: [c.x, c.y],
                    size: [rng.random_range(0.25..=0.5), rng.random_range(0.2..=0.45)],
                    angle: rng.random_range(0.0..std::f32::consts::PI),
                }
            } else {
                ShapeSpec::Circle {
                    center: [c.x, c.y],
                    radius: rng.random_range(0.1..=0.25),
                }
            };
            let height = rng.random_range(0.1..=0.35);
            let color =
                TRAIN_SMALL_OBJECT_COLORS[rng.random_range(0..TRAIN_SMALL_OBJECT_COLORS.len())];
            let e = extent(&shape);
            let spaced = placed.iter().all(|&o| {
                let d = (o - s).abs();
                d.min(lap - d) >= spacing
            });
            let off_doors = doors
                .iter()
                .all(|d| (Point2::from(*d) - c).norm() >= 1.2 + e);
            let clear = self.clearance(c, &all) >= e + jitter + 0.05;
            let passable = [1.0f32, -1.0]
                .iter()
                .any(|side| self.clearance(c + normal * (side * (e + 0.35)), &all) >= 0.4);
            if spaced && off_doors && clear && passable {
                placed.push(s);
                self.small_objects.push(SmallObjectSpec {
                    shape,
                    set: SmallObjectSet::Train,
                    height: Some(height),
                    thin_legged: false,
                    color: Some(color),
                    jitter,
                });
            }
        }
    }
}
