//! The panorama renderer (SPEC S2.3): one ray per column of the `H x 2H`
//! equirectangular panorama. Along it, every static obstacle up to the first
//! wall as tall as the tallest thing in view, and every pedestrian, becomes a
//! layer (exact ray/shape intervals; candidates per column come from
//! [`ColumnCandidates`], which gives the same hits as a per-column
//! `StaticWorld::cast_ray_all` at a fraction of the cost). Layers are painted
//! far to near over the floor and ceiling, each over the rows its height
//! spans at its distance, so low objects take the lower part of a column and
//! taller things behind show above them. The panorama is written straight
//! into the `6 x H x H` frame (front half on channels 0..3, back half on 3..6).

use nalgebra::{Point2, Vector2};
use selfi_core::{CameraFrame, Pose2};

use super::camera::CameraConfig;
use super::column_candidates::ColumnCandidates;
use super::floor_column::{FloorColumn, ceiling_color, floor_color, texture_fade};
use super::pedestrian_appearance::PedestrianAppearance;
use super::ray_interval::{ray_circle, ray_interval};
use super::surface::{PEDESTRIAN_SHOULDER, Rgb, Shade, SurfaceColumn, mix, rgb, scale};
use crate::world::{Collider, Obstacle, ObstacleKind, StaticWorld};

/// Colour everything fades to with distance, and of the void beyond
/// `max_range`.
const FOG_COLOR: Rgb = [196.0, 196.0, 190.0];
/// Fog distance as a fraction of `max_range`: transmission is
/// `exp(-d / (FOG_FRACTION * max_range))` (18 m at the default 30 m).
const FOG_FRACTION: f32 = 0.6;
/// Surfaces nearer than this are drawn at this distance (m).
const NEAR_CLIP: f32 = 0.05;
/// Opacity of glass: the tint blended over what lies behind it.
const GLASS_ALPHA: f32 = 0.14;
/// Height of the glass frame at the top and bottom, and half width of the
/// mullion at the segment ends (m).
const GLASS_FRAME: f32 = 0.06;
/// Radius of a chair leg (m); legs are drawn at least one column wide.
const CHAIR_LEG_RADIUS: f32 = 0.015;
/// Height of a chair's seat top, capped at `0.6` of the chair's height (m).
const CHAIR_SEAT_HEIGHT: f32 = 0.46;
/// Thickness of a chair's seat (m).
const CHAIR_SEAT_THICKNESS: f32 = 0.05;
/// Inset of a chair's legs from its footprint (m, boxes; discs: 0.7 r).
const CHAIR_LEG_INSET: f32 = 0.03;
/// Height of a chair's backrest board (m).
const CHAIR_BACKREST: f32 = 0.16;
/// Head radius as a fraction of a pedestrian's body radius.
const HEAD_FRACTION: f32 = 0.45;
/// Lowest ceiling drawn (m); the ceiling is at the tallest wall otherwise.
const MIN_CEILING_HEIGHT: f32 = 2.5;
/// Fixed direction of the key light in the world frame (unit vector), so
/// walls facing different directions differ in brightness.
const KEY_LIGHT: [f32; 2] = [0.6, 0.8];

/// What a layer of a column is.
#[derive(Debug, Clone, Copy)]
enum LayerKind {
    /// Obstacle index in the world.
    Static(usize),
    /// Index into the culled pedestrian list.
    Pedestrian(usize),
}

/// Something the column ray passes through, from `d_in` to `d_out` (m).
#[derive(Debug, Clone, Copy)]
struct Layer {
    d_in: f32,
    d_out: f32,
    kind: LayerKind,
}

/// Floor or ceiling as seen by one row: distance, shading, texture contrast.
#[derive(Debug, Clone, Copy)]
struct RowSample {
    distance: f32,
    shade: Shade,
    fade: f32,
}

/// Renders camera frames. Owns per-row and per-column tables and scratch
/// buffers, so that rendering does not allocate once warm.
#[derive(Debug, Clone)]
pub struct PanoramaRenderer {
    config: CameraConfig,
    /// Azimuth of each panorama column (rad, robot frame).
    azimuths: Vec<f32>,
    /// Unit direction of each panorama column (robot frame).
    directions: Vec<Vector2<f32>>,
    /// `(first channel, frame column)` of each panorama column.
    targets: Vec<(usize, usize)>,
    /// `tan(elevation)` of each row's centre, decreasing from the top row.
    tan_rows: Vec<f32>,
    /// `tan` of half a column's angular width.
    half_column_tan: f32,
    /// Floor seen by rows `H/2..H`.
    floor_rows: Vec<RowSample>,
    /// Ceiling seen by rows `0..H/2`, for the ceiling height `ceiling_rise`
    /// above the camera.
    ceiling_rows: Vec<RowSample>,
    ceiling_rise: f32,
    candidates: ColumnCandidates,
    layers: Vec<Layer>,
    pedestrians: Vec<PedestrianAppearance>,
    floor: FloorColumn,
    column: Vec<Rgb>,
}

impl PanoramaRenderer {
    /// A renderer for `config`.
    ///
    /// # Panics
    /// If `config` is invalid ([`CameraConfig::validate`]).
    pub fn new(config: CameraConfig) -> Self {
        if let Err(e) = config.validate() {
            panic!("invalid camera configuration: {e}");
        }
        let h = config.size;
        let pi = std::f32::consts::PI;
        let azimuths: Vec<f32> = (0..2 * h)
            .map(|c| pi - (c as f32 + 0.5) * pi / h as f32)
            .collect();
        let directions = azimuths
            .iter()
            .map(|a| Vector2::new(a.cos(), a.sin()))
            .collect();
        let targets = (0..2 * h)
            .map(|c| {
                if (h / 2..3 * h / 2).contains(&c) {
                    (0, c - h / 2)
                } else if c >= 3 * h / 2 {
                    (3, c - 3 * h / 2)
                } else {
                    (3, c + h / 2)
                }
            })
            .collect();
        let step = config.vertical_fov / h as f32;
        let tan_rows: Vec<f32> = (0..h)
            .map(|r| (0.5 * config.vertical_fov - (r as f32 + 0.5) * step).tan())
            .collect();
        let fog = FOG_FRACTION * config.max_range;
        let floor_rows = tan_rows[h / 2..]
            .iter()
            .map(|t| row_sample(-config.height / t, 0.9, fog))
            .collect();
        Self {
            config,
            azimuths,
            directions,
            targets,
            tan_rows,
            half_column_tan: (0.5 * pi / h as f32).tan(),
            floor_rows,
            ceiling_rows: Vec::with_capacity(h / 2),
            ceiling_rise: f32::NAN,
            candidates: ColumnCandidates::new(h),
            layers: Vec::new(),
            pedestrians: Vec::new(),
            floor: FloorColumn::default(),
            column: vec![[0.0; 3]; h],
        }
    }

    /// The camera configuration.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// Azimuth (rad, robot frame) of each of the `2H` panorama columns:
    /// `pi - (c + 0.5) pi / H` (see [`CameraFrame`]).
    pub fn column_azimuths(&self) -> &[f32] {
        &self.azimuths
    }

    /// Render the `6 x H x H` frame seen from `pose` (the camera is at the
    /// pose's position, `config.height` above the floor); `frame.size` must
    /// equal `config.size`. Deterministic: the same inputs give the same bytes.
    pub fn render(
        &mut self,
        world: &StaticWorld,
        pedestrians: &[PedestrianAppearance],
        pose: &Pose2,
        frame: &mut CameraFrame,
    ) {
        let h = self.config.size;
        assert_eq!(frame.size, h, "frame size must equal the camera size");
        assert_eq!(frame.data.len(), CameraFrame::CHANNELS * h * h);
        let origin = Point2::from(pose.translation.vector);
        let max_range = self.config.max_range;
        // Nothing is taller than the tallest obstacle: a wall at least that
        // tall hides everything behind it.
        let mut tallest = MIN_CEILING_HEIGHT.max(self.config.height + 0.1);
        for o in world.obstacles() {
            tallest = tallest.max(o.height);
        }
        self.pedestrians.clear();
        for p in pedestrians {
            tallest = tallest.max(p.height);
            let d = (p.position - origin).norm();
            if d > p.radius && d - p.radius < max_range {
                self.pedestrians.push(*p);
            }
        }
        self.candidates
            .prepare(world, &self.pedestrians, pose, max_range);
        let rise = tallest - self.config.height;
        if rise != self.ceiling_rise {
            let fog = self.fog_distance();
            self.ceiling_rise = rise;
            self.ceiling_rows.clear();
            for r in 0..h / 2 {
                self.ceiling_rows
                    .push(row_sample(rise / self.tan_rows[r], 0.95, fog));
            }
        }
        for c in 0..2 * h {
            let dir = pose.rotation * self.directions[c];
            self.render_column(c, world, origin, dir, tallest);
            let (base, col) = self.targets[c];
            let planes = &mut frame.data[base * h * h..(base + 3) * h * h];
            let (red, rest) = planes.split_at_mut(h * h);
            let (green, blue) = rest.split_at_mut(h * h);
            for (i, px) in (col..h * h).step_by(h).zip(&self.column) {
                red[i] = (px[0] + 0.5) as u8;
                green[i] = (px[1] + 0.5) as u8;
                blue[i] = (px[2] + 0.5) as u8;
            }
        }
    }

    /// Paint `self.column` for the ray `origin + t dir`.
    fn render_column(
        &mut self,
        c: usize,
        world: &StaticWorld,
        origin: Point2<f32>,
        dir: Vector2<f32>,
        tallest: f32,
    ) {
        let max_range = self.config.max_range;
        self.layers.clear();
        // Nearest wall as tall as the tallest thing: nothing behind it shows.
        let mut d_occluder = max_range;
        for &i in self.candidates.obstacles(c) {
            let o = &world.obstacles()[i as usize];
            if let Some((t_in, t_out)) = ray_interval(&o.collider, origin, dir)
                && t_in < max_range
            {
                if matches!(o.kind, ObstacleKind::Wall | ObstacleKind::Furniture)
                    && o.height >= tallest
                {
                    d_occluder = d_occluder.min(t_in.max(NEAR_CLIP));
                }
                let d_in = t_in.max(NEAR_CLIP);
                self.layers.push(Layer {
                    d_in,
                    d_out: t_out.max(d_in),
                    kind: LayerKind::Static(i as usize),
                });
            }
        }
        let cutoff = d_occluder + 1e-3;
        self.layers.retain(|l| l.d_in <= cutoff);
        // The floor is hidden beyond the first solid thing standing on it.
        let mut floor_end = d_occluder;
        for l in &self.layers {
            if let LayerKind::Static(i) = l.kind
                && !matches!(
                    world.obstacles()[i].kind,
                    ObstacleKind::Glass | ObstacleKind::Chair
                )
            {
                floor_end = floor_end.min(l.d_in);
            }
        }
        for &i in self.candidates.pedestrians(c) {
            let p = &self.pedestrians[i as usize];
            if let Some((d_in, d_out)) = ray_circle(origin, dir, p.position, p.radius)
                && d_in <= d_occluder
            {
                let d_in = d_in.max(NEAR_CLIP);
                floor_end = floor_end.min(d_in);
                self.layers.push(Layer {
                    d_in,
                    d_out,
                    kind: LayerKind::Pedestrian(i as usize),
                });
            }
        }
        // Painter's order: far to near (stable, so ties keep their order).
        self.layers.sort_by(|a, b| b.d_in.total_cmp(&a.d_in));
        self.paint_background(world, origin, dir, d_occluder, floor_end);
        for i in 0..self.layers.len() {
            let layer = self.layers[i];
            match layer.kind {
                LayerKind::Static(k) => {
                    self.paint_obstacle(&world.obstacles()[k], origin, dir, &layer)
                }
                LayerKind::Pedestrian(k) => {
                    let p = self.pedestrians[k];
                    self.paint_pedestrian(&p, origin, dir, &layer);
                }
            }
        }
    }

    /// Ceiling above the horizon up to the occluder, floor below it up to
    /// `floor_end`, fog elsewhere (what is there is painted over later).
    fn paint_background(
        &mut self,
        world: &StaticWorld,
        origin: Point2<f32>,
        dir: Vector2<f32>,
        d_occluder: f32,
        floor_end: f32,
    ) {
        let h = self.config.size;
        let ceiling_end = d_occluder.min(self.config.max_range);
        for (px, row) in self.column[..h / 2].iter_mut().zip(&self.ceiling_rows) {
            *px = if row.distance < ceiling_end {
                row.shade
                    .apply(ceiling_color(origin + dir * row.distance, row.fade))
            } else {
                FOG_COLOR
            };
        }
        let floor_end = floor_end.min(self.config.max_range);
        self.floor.prepare(world, origin, dir, floor_end);
        for (px, row) in self.column[h / 2..].iter_mut().zip(&self.floor_rows) {
            *px = if row.distance < floor_end {
                let region = self
                    .floor
                    .region_at(row.distance)
                    .map(|i| &world.floors()[i]);
                row.shade.apply(floor_color(
                    world,
                    region,
                    origin + dir * row.distance,
                    row.fade,
                ))
            } else {
                FOG_COLOR
            };
        }
    }

    fn paint_obstacle(
        &mut self,
        o: &Obstacle,
        origin: Point2<f32>,
        dir: Vector2<f32>,
        layer: &Layer,
    ) {
        let d = layer.d_in;
        let p = origin + dir * d;
        let shade = self.shade(light(&normal(&o.collider, &p), &dir), d);
        match o.kind {
            ObstacleKind::Wall => {
                let s = o.collider.surface_coordinate(&p);
                let col = SurfaceColumn::wall(&o.appearance, s);
                self.paint_face(d, 0.0, o.height, |z| shade.apply(col.at(z)));
            }
            ObstacleKind::Furniture => {
                let s = o.collider.surface_coordinate(&p);
                let col = SurfaceColumn::furniture(&o.appearance, s, o.height);
                let top = mix(rgb(o.appearance.accent), rgb(o.appearance.color), 0.3);
                let top_shade = self.shade(1.0, d);
                self.paint_top(d, layer.d_out, o.height, top_shade.apply(top));
                self.paint_face(d, 0.0, o.height, |z| shade.apply(col.at(z)));
            }
            ObstacleKind::SmallObject => {
                let col = SurfaceColumn::small_object(&o.appearance);
                let top = self
                    .shade(1.0, d)
                    .apply(scale(rgb(o.appearance.color), 1.12));
                self.paint_top(d, layer.d_out, o.height, top);
                self.paint_face(d, 0.0, o.height, |z| shade.apply(col.at(z)));
            }
            ObstacleKind::Glass => self.paint_glass(o, &p, d),
            ObstacleKind::Chair => self.paint_chair(o, origin, dir, layer),
        }
    }

    fn paint_glass(&mut self, o: &Obstacle, p: &Point2<f32>, d: f32) {
        let lit = self.shade(1.0, d);
        let frame = lit.apply(rgb(o.appearance.accent));
        let tint = lit.apply(rgb(o.appearance.color));
        // A mullion at each end of the pane, at least one column wide.
        let at_end = match &o.collider {
            Collider::Cuboid(iso, c) => {
                let local = iso.inverse_transform_point(p);
                c.half_extents.x - local.x.abs() < GLASS_FRAME.max(d * self.half_column_tan)
            }
            Collider::Ball(..) => false,
        };
        let rows = self.face_rows(d, 0.0, o.height);
        let ch = self.config.height;
        for r in rows.clone() {
            let z = ch + d * self.tan_rows[r];
            let edge = r == rows.start
                || r + 1 == rows.end
                || z < GLASS_FRAME
                || z > o.height - GLASS_FRAME;
            self.column[r] = if at_end || edge {
                frame
            } else {
                mix(self.column[r], tint, GLASS_ALPHA)
            };
        }
    }

    /// A thin-legged chair: legs (the back two rising to a backrest board)
    /// and a seat slab, painted far to near.
    fn paint_chair(&mut self, o: &Obstacle, origin: Point2<f32>, dir: Vector2<f32>, layer: &Layer) {
        let (iso, legs) = match &o.collider {
            Collider::Cuboid(iso, c) => {
                let x = (c.half_extents.x - CHAIR_LEG_INSET).max(0.0);
                let y = (c.half_extents.y - CHAIR_LEG_INSET).max(0.0);
                (iso, [[x, y], [x, -y], [-x, -y], [-x, y]])
            }
            Collider::Ball(iso, b) => {
                let r = 0.7 * b.radius * std::f32::consts::FRAC_1_SQRT_2;
                (iso, [[r, r], [r, -r], [-r, -r], [-r, r]])
            }
        };
        let legs = legs.map(|l| iso * Point2::new(l[0], l[1]));
        let base = rgb(o.appearance.color);
        let seat_top = CHAIR_SEAT_HEIGHT.min(0.6 * o.height);
        let seat_bottom = seat_top - CHAIR_SEAT_THICKNESS;
        let back_bottom = (o.height - CHAIR_BACKREST).max(seat_top + 0.1);
        // Parts: (distance, part) with part 0..4 = legs, 4 = backrest, 5 = seat.
        let mut parts = [(0.0f32, 0usize); 6];
        let mut n = 0;
        for (k, leg) in legs.iter().enumerate() {
            let v = leg - origin;
            let along = v.dot(&dir);
            let lateral = (dir.x * v.y - dir.y * v.x).abs();
            if along > NEAR_CLIP && lateral <= CHAIR_LEG_RADIUS.max(along * self.half_column_tan) {
                parts[n] = (along, k);
                n += 1;
            }
        }
        if back_bottom < o.height
            && let Some(t) = ray_segment(origin, dir, legs[2], legs[3])
        {
            parts[n] = (t.max(NEAR_CLIP), 4);
            n += 1;
        }
        parts[n] = (layer.d_in, 5);
        n += 1;
        let parts = &mut parts[..n];
        parts.sort_by(|a, b| b.0.total_cmp(&a.0));
        for &(d, part) in parts.iter() {
            let shade = self.shade(0.85, d);
            match part {
                0..=3 => {
                    // The back legs (2, 3) rise to the backrest.
                    let top = if part >= 2 && back_bottom < o.height {
                        o.height
                    } else {
                        seat_bottom
                    };
                    let coverage = (CHAIR_LEG_RADIUS / (d * self.half_column_tan)).clamp(0.6, 1.0);
                    let c = shade.apply(scale(base, 0.55));
                    for r in self.face_rows(d, 0.0, top) {
                        self.column[r] = mix(self.column[r], c, coverage);
                    }
                }
                4 => {
                    let c = shade.apply(scale(base, 0.9));
                    self.paint_face(d, back_bottom, o.height, |_| c);
                }
                _ => {
                    let c = shade.apply(base);
                    self.paint_top(d, layer.d_out, seat_top, shade.apply(scale(base, 1.1)));
                    self.paint_face(d, seat_bottom, seat_top, |_| c);
                }
            }
        }
    }

    fn paint_pedestrian(
        &mut self,
        p: &PedestrianAppearance,
        origin: Point2<f32>,
        dir: Vector2<f32>,
        layer: &Layer,
    ) {
        let d = layer.d_in;
        let hit = origin + dir * d;
        let n = (hit - p.position) / p.radius;
        let shade = self.shade(light(&n, &dir), d);
        let v = p.position - origin;
        let lateral = (dir.x * v.y - dir.y * v.x).abs();
        let top = if lateral < HEAD_FRACTION * p.radius {
            p.height
        } else {
            PEDESTRIAN_SHOULDER * p.height
        };
        let col = SurfaceColumn::pedestrian(p.color, p.height);
        self.paint_face(d, 0.0, top, |z| shade.apply(col.at(z)));
    }

    /// Rows showing a vertical face at distance `d` between heights `z0`
    /// and `z1` (m).
    fn face_rows(&self, d: f32, z0: f32, z1: f32) -> std::ops::Range<usize> {
        let ch = self.config.height;
        self.tan_range((z0 - ch) / d, (z1 - ch) / d)
    }

    /// Rows whose `tan(elevation)` is in `[lo, hi]`.
    fn tan_range(&self, lo: f32, hi: f32) -> std::ops::Range<usize> {
        let r0 = self.tan_rows.partition_point(|&t| t > hi);
        let r1 = self.tan_rows.partition_point(|&t| t >= lo);
        r0..r1.max(r0)
    }

    /// Paint a vertical face at distance `d` from height `z0` to `z1`, the
    /// colour given per height.
    #[inline]
    fn paint_face(&mut self, d: f32, z0: f32, z1: f32, color: impl Fn(f32) -> Rgb) {
        let ch = self.config.height;
        for r in self.face_rows(d, z0, z1) {
            self.column[r] = color(ch + d * self.tan_rows[r]);
        }
    }

    /// Paint the horizontal top at height `z` (below the camera) of
    /// something spanning `d_in..d_out` along the ray.
    fn paint_top(&mut self, d_in: f32, d_out: f32, z: f32, color: Rgb) {
        let rise = z - self.config.height;
        if rise >= 0.0 || d_out <= d_in {
            return;
        }
        for r in self.tan_range(rise / d_in, rise / d_out) {
            self.column[r] = color;
        }
    }

    fn fog_distance(&self) -> f32 {
        FOG_FRACTION * self.config.max_range
    }

    fn shade(&self, light: f32, d: f32) -> Shade {
        Shade::new(light, (-d / self.fog_distance()).exp(), FOG_COLOR)
    }
}

/// The floor or ceiling `distance` m away with lighting `light`.
fn row_sample(distance: f32, light: f32, fog: f32) -> RowSample {
    RowSample {
        distance,
        shade: Shade::new(light, (-distance / fog).exp(), FOG_COLOR),
        fade: texture_fade(distance),
    }
}

/// Outward unit normal of `collider` at boundary point `p`.
fn normal(collider: &Collider, p: &Point2<f32>) -> Vector2<f32> {
    match collider {
        Collider::Cuboid(iso, c) => {
            let l = iso.inverse_transform_point(p);
            let he = c.half_extents;
            let local = if he.x - l.x.abs() < he.y - l.y.abs() {
                Vector2::new(l.x.signum(), 0.0)
            } else {
                Vector2::new(0.0, l.y.signum())
            };
            iso.rotation * local
        }
        Collider::Ball(iso, _) => {
            let v = p - Point2::from(iso.translation.vector);
            let n = v.norm();
            if n > 0.0 { v / n } else { Vector2::x() }
        }
    }
}

/// Lighting of a surface with normal `n` seen along `dir`: ambient, a
/// head-on term and a fixed key light, in `0.5..=1`.
fn light(n: &Vector2<f32>, dir: &Vector2<f32>) -> f32 {
    let facing = n.dot(dir).abs();
    let key = 0.5 + 0.5 * (n.x * KEY_LIGHT[0] + n.y * KEY_LIGHT[1]);
    0.5 + 0.3 * facing + 0.2 * key
}

/// Distance along the ray `origin + t dir` to the segment `a b`, if it
/// crosses it in front of the origin.
fn ray_segment(
    origin: Point2<f32>,
    dir: Vector2<f32>,
    a: Point2<f32>,
    b: Point2<f32>,
) -> Option<f32> {
    let e = b - a;
    let denom = dir.x * e.y - dir.y * e.x;
    if denom.abs() < 1e-9 {
        return None;
    }
    let w = a - origin;
    let t = (w.x * e.y - w.y * e.x) / denom;
    let u = (w.x * dir.y - w.y * dir.x) / denom;
    (t > 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::test_scene::{wall_toml, world_from_toml};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use selfi_core::pose_from_xyt;

    const GREEN_FLOOR: &str = "[[floors]]\npolygon = [[-30.0, -30.0], [30.0, -30.0], [30.0, 30.0], [-30.0, 30.0]]\ncolor = [60, 140, 60]\ntile = 0.0\n";

    fn render(world: &StaticWorld, peds: &[PedestrianAppearance], pose: Pose2) -> CameraFrame {
        let mut r = PanoramaRenderer::new(CameraConfig::cpu());
        let mut f = CameraFrame::black(64);
        r.render(world, peds, &pose, &mut f);
        f
    }

    fn px(f: &CameraFrame, half: usize, row: usize, col: usize) -> [i32; 3] {
        [0, 1, 2].map(|k| f.get(3 * half + k, row, col) as i32)
    }

    fn is_red(p: [i32; 3]) -> bool {
        p[0] > 2 * p[1] && p[0] > 2 * p[2]
    }

    #[test]
    fn red_wall_ahead_fills_the_centre_of_the_front_half() {
        let world = world_from_toml(&wall_toml("walls", 4.0, 6.0, [220, 30, 30]));
        let f = render(&world, &[], Pose2::identity());
        for col in 28..36 {
            for row in 26..38 {
                assert!(
                    is_red(px(&f, 0, row, col)),
                    "row {row} col {col}: {:?}",
                    px(&f, 0, row, col)
                );
            }
        }
        // The back half looks away from the wall into the void.
        assert!(!is_red(px(&f, 1, 32, 32)));
    }

    #[test]
    fn rendering_is_deterministic() {
        let mut body = wall_toml("walls", 4.0, 6.0, [220, 30, 30]);
        body.push_str(&wall_toml("glass", 2.0, 1.0, [170, 205, 215]));
        body.push_str(GREEN_FLOOR);
        let world = world_from_toml(&body);
        let peds = [PedestrianAppearance {
            position: Point2::new(3.0, 1.0),
            radius: 0.25,
            height: 1.7,
            color: [10, 90, 200],
        }];
        let pose = pose_from_xyt(0.3, -0.2, 0.4);
        let a = render(&world, &peds, pose);
        let mut r = PanoramaRenderer::new(CameraConfig::cpu());
        let mut b = CameraFrame::black(64);
        r.render(&world, &peds, &pose, &mut b);
        r.render(&world, &peds, &pose, &mut b);
        assert_eq!(a, b);
    }

    #[test]
    fn floor_below_the_horizon_has_the_floor_colour() {
        let mut body = wall_toml("walls", 6.0, 6.0, [200, 200, 200]);
        body.push_str(GREEN_FLOOR);
        let world = world_from_toml(&body);
        let f = render(&world, &[], Pose2::identity());
        for half in 0..2 {
            for col in 0..64 {
                for row in 50..64 {
                    let p = px(&f, half, row, col);
                    assert!(
                        p[1] > p[0] + 40 && p[1] > p[2] + 40,
                        "{half} {row} {col}: {p:?}"
                    );
                }
            }
        }
        // Above the horizon: ceiling, light and nearly grey.
        let top = px(&f, 1, 2, 32);
        assert!(
            top.iter().all(|&c| c > 150) && (top[0] - top[2]).abs() < 20,
            "{top:?}"
        );
    }

    #[test]
    fn mats_and_tiles_differ_from_plain_floor() {
        let body = format!(
            "{}{GREEN_FLOOR}[[floors]]\npolygon = [[1.0, -1.0], [3.0, -1.0], [3.0, 1.0], [1.0, 1.0]]\ncolor = [40, 40, 45]\nuneven = true\n",
            wall_toml("walls", 8.0, 8.0, [200, 200, 200])
        );
        let world = world_from_toml(&body);
        let f = render(&world, &[], Pose2::identity());
        // Row 52 looks at the floor about 1.9 m ahead: on the mat.
        let mat = px(&f, 0, 52, 32);
        assert!(mat[1] < 100, "{mat:?}");
        // Behind the robot: the green floor.
        let green = px(&f, 1, 52, 32);
        assert!(green[1] > 100, "{green:?}");
    }

    #[test]
    fn glass_between_camera_and_red_wall_still_shows_mostly_red() {
        let mut body = wall_toml("walls", 4.0, 6.0, [220, 30, 30]);
        body.push_str(&wall_toml("glass", 2.0, 3.0, [170, 205, 215]));
        let world = world_from_toml(&body);
        let f = render(&world, &[], Pose2::identity());
        let mut red = 0;
        for col in 28..36 {
            for row in 24..40 {
                red += is_red(px(&f, 0, row, col)) as usize;
            }
        }
        assert!(red >= 8 * 16 * 9 / 10, "{red}");
        // The glass frame (at its 2.5 m top, seen at 2 m) is drawn dark.
        let world_no_glass = world_from_toml(&wall_toml("walls", 4.0, 6.0, [220, 30, 30]));
        let g = render(&world_no_glass, &[], Pose2::identity());
        assert_ne!(f, g);
    }

    #[test]
    fn small_object_appears_only_in_the_lower_rows() {
        let mut body = wall_toml("walls", 6.0, 6.0, [200, 200, 200]);
        body.push_str(
            "[[small_objects]]\nshape = { type = \"box\", center = [2.0, 0.0], size = [0.4, 0.4] }\nheight = 0.2\ncolor = [20, 40, 230]\n",
        );
        let world = world_from_toml(&body);
        let f = render(&world, &[], Pose2::identity());
        let mut rows = Vec::new();
        for row in 0..64 {
            for col in 0..64 {
                let p = px(&f, 0, row, col);
                if p[2] > p[0] + 60 && p[2] > p[1] + 40 {
                    rows.push(row);
                }
            }
        }
        assert!(rows.len() >= 6, "{rows:?}");
        // Its top (0.2 m, 1.8 m away) is 24 degrees below the horizon.
        assert!(rows.iter().all(|&r| r >= 45), "{rows:?}");
    }

    #[test]
    fn chair_is_low_and_the_floor_shows_between_its_legs() {
        let mut body = wall_toml("walls", 6.0, 6.0, [200, 200, 200]);
        body.push_str(GREEN_FLOOR);
        body.push_str(
            "[[small_objects]]\nshape = { type = \"box\", center = [1.5, 0.0], size = [0.45, 0.45] }\nthin_legged = true\nheight = 0.8\ncolor = [230, 120, 20]\n",
        );
        let world = world_from_toml(&body);
        let f = render(&world, &[], Pose2::identity());
        let orange = |p: [i32; 3]| p[0] > p[1] + 40 && p[0] > p[2] + 80;
        let mut rows = Vec::new();
        for row in 0..64 {
            for col in 24..40 {
                if orange(px(&f, 0, row, col)) {
                    rows.push(row);
                }
            }
        }
        assert!(!rows.is_empty());
        assert!(rows.iter().all(|&r| r > 32), "{rows:?}");
        // Below the seat (rows showing z < 0.4 m at 1.3 m) the floor is green
        // except at the legs.
        let green = (24..40)
            .filter(|&col| {
                let p = px(&f, 0, 55, col);
                p[1] > p[0] + 40
            })
            .count();
        assert!(green >= 10, "{green}");
    }

    #[test]
    fn pedestrian_shows_its_shirt_and_hides_the_wall() {
        let world = world_from_toml(&wall_toml("walls", 6.0, 6.0, [220, 30, 30]));
        let peds = [PedestrianAppearance {
            position: Point2::new(3.0, 0.0),
            radius: 0.25,
            height: 1.7,
            color: [20, 200, 30],
        }];
        let f = render(&world, &peds, Pose2::identity());
        // Camera at 1.0 m: the shirt (0.8..1.43 m) straddles the horizon.
        let shirt = px(&f, 0, 31, 32);
        assert!(shirt[1] > shirt[0] + 60, "{shirt:?}");
        // Beside the person, the wall.
        assert!(is_red(px(&f, 0, 31, 20)));
        // A person behind the wall is not drawn.
        let hidden = [PedestrianAppearance {
            position: Point2::new(8.0, 0.0),
            ..peds[0]
        }];
        assert_eq!(
            render(&world, &hidden, Pose2::identity()),
            render(&world, &[], Pose2::identity())
        );
    }

    #[test]
    fn halves_follow_the_frame_convention() {
        let mut body = wall_toml("walls", 4.0, 6.0, [220, 30, 30]);
        body.push_str(&wall_toml("walls", -4.0, 6.0, [30, 30, 220]));
        body.push_str("[[walls]]\npoints = [[-6.0, 4.0], [6.0, 4.0]]\nappearance = { color = [30, 220, 30], accent = [0, 0, 0], pattern = \"plain\" }\n");
        let world = world_from_toml(&body);
        // Turned by 90 degrees: the red wall is to the right, green ahead.
        let f = render(
            &world,
            &[],
            pose_from_xyt(0.0, 0.0, std::f32::consts::FRAC_PI_2),
        );
        let green = px(&f, 0, 32, 32);
        assert!(green[1] > 2 * green[0], "{green:?}");
        let red = px(&f, 0, 32, 62);
        assert!(is_red(red), "{red:?}");
        let blue = px(&f, 0, 32, 1);
        assert!(blue[2] > 2 * blue[0], "{blue:?}");
        // Behind (the open south side): void.
        let back = px(&f, 1, 32, 32);
        assert!(!is_red(back) && back[1] < 2 * back[0], "{back:?}");
    }

    #[test]
    fn random_views_of_a_cluttered_scene_render_at_every_size() {
        let mut body = String::new();
        body.push_str("[[walls]]\npoints = [[-8.0, -8.0], [8.0, -8.0], [8.0, 8.0], [-8.0, 8.0]]\nclosed = true\n");
        body.push_str("[[walls]]\npoints = [[0.0, -8.0], [0.0, -1.0]]\n");
        body.push_str(&wall_toml("glass", 3.0, 4.0, [170, 205, 215]));
        body.push_str(
            "[[furniture]]\nshape = { type = \"circle\", center = [-3.0, 3.0], radius = 0.5 }\n",
        );
        body.push_str("[[small_objects]]\nshape = { type = \"circle\", center = [1.0, 2.0], radius = 0.25 }\nthin_legged = true\n");
        body.push_str(GREEN_FLOOR);
        let world = world_from_toml(&body);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for config in [
            CameraConfig::tiny(),
            CameraConfig::cpu(),
            CameraConfig::paper(),
        ] {
            let mut r = PanoramaRenderer::new(config);
            let mut f = CameraFrame::black(config.size);
            for _ in 0..20 {
                let pose = pose_from_xyt(
                    rng.random_range(-7.5..7.5),
                    rng.random_range(-7.5..7.5),
                    rng.random_range(-3.1..3.1),
                );
                let peds: Vec<_> = (0..5)
                    .map(|_| PedestrianAppearance {
                        position: Point2::new(
                            rng.random_range(-7.0..7.0),
                            rng.random_range(-7.0..7.0),
                        ),
                        radius: 0.25,
                        height: 1.7,
                        color: [rng.random(), rng.random(), rng.random()],
                    })
                    .collect();
                r.render(&world, &peds, &pose, &mut f);
                let mut again = CameraFrame::black(config.size);
                PanoramaRenderer::new(config).render(&world, &peds, &pose, &mut again);
                assert_eq!(f, again);
            }
        }
    }

    #[test]
    fn column_azimuths_follow_the_core_convention() {
        let r = PanoramaRenderer::new(CameraConfig::tiny());
        let a = r.column_azimuths();
        assert_eq!(a.len(), 32);
        assert!((a[0] - (std::f32::consts::PI - std::f32::consts::PI / 32.0)).abs() < 1e-6);
        assert!((a[16] + std::f32::consts::PI / 32.0).abs() < 1e-6);
    }
}
