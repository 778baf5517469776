//! AR markers along the route, each seen from it.

use nalgebra::{Point2, Vector2};
use parry2d::shape::Segment;

use crate::scenario::MarkerSpec;
use crate::world::Collider;

use super::builder::{Builder, SolidKind};
use super::geometry::{Xy, dist, project_on_path, segment_collider_distance};

/// Range (m) within which a marker must be seen from the route.
pub(super) const MARKER_RANGE: f32 = 3.0;

impl Builder<'_> {
    /// AR markers on opaque walls facing the route, about every
    /// `marker_spacing` metres; gaps over 1.25 spacings are filled where a
    /// wall allows it.
    pub(super) fn place_markers(&mut self) {
        let lap = self.lap();
        let n = (lap / self.cfg.marker_spacing).ceil().max(1.0) as usize;
        let step = lap / n as f32;
        let reach = (0.5 * step - 0.5).max(0.0);
        let mut found: Vec<(f32, Xy, f32)> = Vec::new();
        for k in 0..n {
            if let Some(m) = self.marker_near(k as f32 * step, reach, &found) {
                found.push(m);
            }
        }
        let max_gap = 1.25 * self.cfg.marker_spacing;
        'fill: for _ in 0..4 * n {
            found.sort_by(|a, b| a.0.total_cmp(&b.0));
            let gaps: Vec<(f32, f32)> = if found.is_empty() {
                vec![(lap, 0.0)]
            } else {
                (0..found.len())
                    .map(|i| {
                        let next = found.get(i + 1).map_or(found[0].0 + lap, |m| m.0);
                        (next - found[i].0, found[i].0)
                    })
                    .filter(|(g, _)| *g > max_gap)
                    .collect()
            };
            for (g, from) in gaps {
                if let Some(m) = self.marker_near(from + 0.5 * g, 0.5 * g - 0.5, &found) {
                    found.push(m);
                    continue 'fill;
                }
            }
            break;
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        self.markers = found
            .into_iter()
            .enumerate()
            .map(|(id, (_, position, heading))| MarkerSpec {
                id: id as u32,
                position,
                heading,
            })
            .collect();
    }

    /// A marker seen from the route near arc length `target`, searching up to
    /// `reach` either way: `(arc length of its nearest route point, position,
    /// heading)`.
    pub(super) fn marker_near(
        &self,
        target: f32,
        reach: f32,
        found: &[(f32, Xy, f32)],
    ) -> Option<(f32, Xy, f32)> {
        let mut offsets = vec![0.0f32];
        let mut d = 0.5;
        while d <= reach {
            offsets.push(d);
            offsets.push(-d);
            d += 0.5;
        }
        let lap = self.lap();
        offsets.into_iter().find_map(|o| {
            let s = (target + o).rem_euclid(lap);
            self.marker_seen_from(s, found)
        })
    }

    /// The best spot on an opaque wall face within [`MARKER_RANGE`] of the
    /// route point at arc length `s`, facing it within 60°, in sight of it,
    /// whose nearest route point is near `s`, and away from `found` markers.
    pub(super) fn marker_seen_from(
        &self,
        s: f32,
        found: &[(f32, Xy, f32)],
    ) -> Option<(f32, Xy, f32)> {
        let lap = self.lap();
        let (q, _) = self.route_at(s);
        let blockers: Vec<&Collider> = self
            .solids
            .iter()
            .filter(|s| matches!(s.kind, SolidKind::Wall | SolidKind::Furniture))
            .map(|s| &s.collider)
            .collect();
        let mut best: Option<(f32, f32, Xy, f32)> = None;
        for &(a, b, t) in &self.opaque {
            let (a, b) = (Point2::from(a), Point2::from(b));
            let len = (b - a).norm();
            if len < 0.7 {
                continue;
            }
            let u = (b - a) / len;
            let mut nrm = Vector2::new(-u.y, u.x);
            let side = nrm.dot(&(q - a));
            if side.abs() < 0.5 * t + 0.1 {
                continue;
            }
            if side < 0.0 {
                nrm = -nrm;
            }
            let foot = (q - a).dot(&u).clamp(0.3, len - 0.3);
            let f = a + u * foot + nrm * (0.5 * t + 0.02);
            let to_q = q - f;
            let d = to_q.norm();
            let facing = nrm.dot(&to_q) / d;
            if !(0.3..=MARKER_RANGE).contains(&d) || facing < 0.5 {
                continue;
            }
            let position = [f.x, f.y];
            if found.iter().any(|m| dist(m.1, position) < 2.0) {
                continue;
            }
            let arc = project_on_path(&self.route, position).rem_euclid(lap);
            let off = (arc - s).abs();
            if off.min(lap - off) > MARKER_RANGE {
                continue;
            }
            let sight = Segment::new(q, f);
            if blockers
                .iter()
                .any(|c| segment_collider_distance(&sight, c) < 1e-3)
            {
                continue;
            }
            let score = d / facing;
            if best.is_none_or(|(b, ..)| score < b) {
                best = Some((score, arc, position, nrm.y.atan2(nrm.x)));
            }
        }
        best.map(|(_, arc, p, h)| (arc, p, h))
    }
}
