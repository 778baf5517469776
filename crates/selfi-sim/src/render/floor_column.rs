//! The floor along one column ray: which floor region is under each
//! distance, found once per column by clipping the ray against the region
//! polygons (instead of a point-in-polygon test per pixel), and the floor's
//! texture (checker tiles, ribbed rubber mats).

use nalgebra::{Point2, Vector2};

use super::surface::{Rgb, floor_is_odd, fract, rgb, scale};
use crate::world::{FloorRegion, StaticWorld};

/// Distance over which floor and ceiling textures fade to their mean
/// colour, to limit aliasing far away (m).
const TEXTURE_FADE_DISTANCE: f32 = 10.0;

/// Contrast left of a floor or ceiling texture seen `distance` m away (0..=1).
pub(crate) fn texture_fade(distance: f32) -> f32 {
    (1.0 - distance / TEXTURE_FADE_DISTANCE).max(0.0)
}

/// Region intervals of one column ray; reused between columns.
#[derive(Debug, Clone, Default)]
pub(crate) struct FloorColumn {
    /// `(t_in, t_out, region)`, in region order (bottom to top).
    intervals: Vec<(f32, f32, usize)>,
    crossings: Vec<f32>,
}

impl FloorColumn {
    /// Find the parts of the ray `origin + t dir`, `t` in `[0, t_max]`, that
    /// lie in each floor region of `world`.
    pub fn prepare(
        &mut self,
        world: &StaticWorld,
        origin: Point2<f32>,
        dir: Vector2<f32>,
        t_max: f32,
    ) {
        self.intervals.clear();
        let end = origin + dir * t_max;
        let seg_min = origin.inf(&end);
        let seg_max = origin.sup(&end);
        for (i, region) in world.floors().iter().enumerate() {
            if seg_max.x < region.min.x
                || seg_max.y < region.min.y
                || seg_min.x > region.max.x
                || seg_min.y > region.max.y
            {
                continue;
            }
            self.crossings.clear();
            let poly = &region.polygon;
            let n = poly.len();
            for k in 0..n {
                let a = poly[k] - origin;
                let b = poly[(k + 1) % n] - origin;
                // Coordinates along the ray (u) and to its left (v); the
                // half-open rule matches `point_in_poly2d`'s crossing test.
                let va = dir.x * a.y - dir.y * a.x;
                let vb = dir.x * b.y - dir.y * b.x;
                if (va > 0.0) != (vb > 0.0) {
                    let ua = a.dot(&dir);
                    let ub = b.dot(&dir);
                    self.crossings.push(ua + (ub - ua) * va / (va - vb));
                }
            }
            self.crossings.sort_unstable_by(f32::total_cmp);
            for pair in self.crossings.chunks_exact(2) {
                let t0 = pair[0].max(0.0);
                let t1 = pair[1].min(t_max);
                if t1 > t0 {
                    self.intervals.push((t0, t1, i));
                }
            }
        }
    }

    /// The topmost region under distance `t` along the prepared ray.
    #[inline]
    pub fn region_at(&self, t: f32) -> Option<usize> {
        self.intervals
            .iter()
            .rev()
            .find(|&&(a, b, _)| t >= a && t < b)
            .map(|&(_, _, i)| i)
    }
}

/// Floor colour at world point `p` on `region` (or the world's default
/// floor), with texture contrast `fade` ([`texture_fade`]).
#[inline]
pub(crate) fn floor_color(
    world: &StaticWorld,
    region: Option<&FloorRegion>,
    p: Point2<f32>,
    fade: f32,
) -> Rgb {
    match region {
        None => {
            let base = rgb(world.default_floor);
            let odd = checker(p, 0.6);
            scale(base, 1.0 + if odd { 0.06 } else { -0.06 } * fade)
        }
        Some(r) => {
            let base = rgb(r.color);
            if r.uneven {
                // Ribbed rubber: narrow ribs across the mat.
                let rib = fract((p.x + p.y) * (1.0 / 0.12)) < 0.5;
                scale(base, 1.0 + if rib { 0.15 } else { -0.15 } * fade)
            } else if r.tile > 0.0 {
                let odd = checker(p, r.tile);
                scale(base, 1.0 + if odd { 0.08 } else { -0.08 } * fade)
            } else {
                base
            }
        }
    }
}

/// Ceiling colour at world point `p`: light panels on a 2.4 m grid over an
/// off-white ceiling, with texture contrast `fade` ([`texture_fade`]).
#[inline]
pub(crate) fn ceiling_color(p: Point2<f32>, fade: f32) -> Rgb {
    let u = fract(p.x * (1.0 / 2.4));
    let v = fract(p.y * (1.0 / 2.4));
    let light = (0.35..0.65).contains(&u) && (0.4..0.6).contains(&v);
    let base: Rgb = [214.0, 214.0, 208.0];
    if light {
        scale(base, 1.0 + 0.18 * fade)
    } else {
        base
    }
}

fn checker(p: Point2<f32>, tile: f32) -> bool {
    let inv = 1.0 / tile;
    floor_is_odd(p.x * inv) != floor_is_odd(p.y * inv)
}
