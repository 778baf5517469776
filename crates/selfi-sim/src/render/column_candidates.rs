//! Which obstacles and pedestrians each panorama column may see, found once
//! per frame from their angular extent around the camera. This replaces a
//! BVH traversal per column: every column then tests only the few shapes
//! whose silhouette covers its azimuth.

use std::f32::consts::{PI, TAU};

use nalgebra::Point2;
use selfi_core::Pose2;

use super::pedestrian_appearance::PedestrianAppearance;
use crate::world::{Collider, StaticWorld};

/// Per-column candidate lists; reused between frames (no allocation once warm).
#[derive(Debug, Clone)]
pub(crate) struct ColumnCandidates {
    /// Panorama size `H` (there are `2H` columns).
    size: usize,
    obstacles: Vec<Vec<u32>>,
    pedestrians: Vec<Vec<u32>>,
    nearby: Vec<usize>,
}

impl ColumnCandidates {
    /// Empty lists for an `H x 2H` panorama.
    pub fn new(size: usize) -> Self {
        Self {
            size,
            obstacles: vec![Vec::new(); 2 * size],
            pedestrians: vec![Vec::new(); 2 * size],
            nearby: Vec::new(),
        }
    }

    /// Fill the lists for the camera at `pose`: every obstacle within
    /// `max_range` and every pedestrian of `pedestrians`, in the columns
    /// whose azimuth falls in its silhouette (plus one column each side).
    /// Lists are in increasing index order.
    pub fn prepare(
        &mut self,
        world: &StaticWorld,
        pedestrians: &[PedestrianAppearance],
        pose: &Pose2,
        max_range: f32,
    ) {
        for list in self.obstacles.iter_mut().chain(self.pedestrians.iter_mut()) {
            list.clear();
        }
        let origin = Point2::from(pose.translation.vector);
        let heading = pose.rotation.angle();
        world.overlapping_disc(origin, max_range, &mut self.nearby);
        for &i in &self.nearby {
            let extent = match &world.obstacles()[i].collider {
                Collider::Ball(iso, b) => {
                    disc_extent(origin, Point2::from(iso.translation.vector), b.radius)
                }
                Collider::Cuboid(iso, c) => {
                    let he = c.half_extents;
                    let local = iso.inverse_transform_point(&origin);
                    if local.x.abs() <= he.x && local.y.abs() <= he.y {
                        None
                    } else {
                        let centre = Point2::from(iso.translation.vector) - origin;
                        let mid = centre.y.atan2(centre.x);
                        let (mut lo, mut hi) = (0.0f32, 0.0f32);
                        for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                            let corner = iso * Point2::new(sx * he.x, sy * he.y) - origin;
                            let rel = wrap(corner.y.atan2(corner.x) - mid);
                            lo = lo.min(rel);
                            hi = hi.max(rel);
                        }
                        Some((mid + lo, mid + hi))
                    }
                }
            };
            push_span(&mut self.obstacles, self.size, extent, heading, i as u32);
        }
        for (i, p) in pedestrians.iter().enumerate() {
            let extent = disc_extent(origin, p.position, p.radius);
            push_span(&mut self.pedestrians, self.size, extent, heading, i as u32);
        }
    }

    /// Obstacle indices column `c` may see.
    pub fn obstacles(&self, c: usize) -> &[u32] {
        &self.obstacles[c]
    }

    /// Pedestrian indices column `c` may see.
    pub fn pedestrians(&self, c: usize) -> &[u32] {
        &self.pedestrians[c]
    }
}

/// World azimuth interval `(lo, hi)` of a disc seen from `origin`, `None`
/// when the origin is inside it (it is in every column).
fn disc_extent(origin: Point2<f32>, center: Point2<f32>, radius: f32) -> Option<(f32, f32)> {
    let v = center - origin;
    let d = v.norm();
    if d <= radius {
        return None;
    }
    let mid = v.y.atan2(v.x);
    let half = (radius / d).asin();
    Some((mid - half, mid + half))
}

/// Push `index` into the lists of the columns covering the world azimuth
/// interval `extent` (all columns for `None`), camera heading `heading`.
fn push_span(
    lists: &mut [Vec<u32>],
    size: usize,
    extent: Option<(f32, f32)>,
    heading: f32,
    index: u32,
) {
    let columns = 2 * size;
    let Some((lo, hi)) = extent else {
        lists.iter_mut().for_each(|l| l.push(index));
        return;
    };
    // Column c looks at robot azimuth pi - (c + 0.5) pi / H, so the
    // continuous column of azimuth a is (pi - a) H / pi - 0.5 (decreasing).
    let scale = size as f32 / PI;
    let first = ((PI - (hi - heading)) * scale - 0.5).floor() as i64 - 1;
    let last = ((PI - (lo - heading)) * scale - 0.5).ceil() as i64 + 1;
    let count = (last - first + 1).min(columns as i64);
    for k in 0..count {
        let c = (first + k).rem_euclid(columns as i64) as usize;
        lists[c].push(index);
    }
}

/// Wrap an angle to `[-pi, pi)`.
fn wrap(a: f32) -> f32 {
    (a + PI).rem_euclid(TAU) - PI
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::test_scene::{wall_toml, world_from_toml};
    use crate::render::{CameraConfig, PanoramaRenderer, ray_interval};
    use nalgebra::Vector2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use selfi_core::pose_from_xyt;

    /// Every column ray that hits a shape has it among its candidates.
    #[test]
    fn candidates_contain_every_hit() {
        let mut body = String::new();
        body.push_str("[[walls]]\npoints = [[-8.0, -8.0], [8.0, -8.0], [8.0, 8.0], [-8.0, 8.0]]\nclosed = true\n");
        body.push_str(&wall_toml("glass", 3.0, 4.0, [170, 205, 215]));
        body.push_str("[[furniture]]\nshape = { type = \"box\", center = [-3.0, 3.0], size = [1.5, 0.6], angle = 0.7 }\n");
        body.push_str("[[small_objects]]\nshape = { type = \"circle\", center = [1.0, 2.0], radius = 0.25 }\n");
        let world = world_from_toml(&body);
        let h = 64;
        let renderer = PanoramaRenderer::new(CameraConfig::cpu());
        let mut cand = ColumnCandidates::new(h);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..200 {
            let pose = pose_from_xyt(
                rng.random_range(-7.5..7.5),
                rng.random_range(-7.5..7.5),
                rng.random_range(-10.0..10.0),
            );
            let peds = [PedestrianAppearance {
                position: Point2::new(rng.random_range(-7.0..7.0), rng.random_range(-7.0..7.0)),
                radius: 0.25,
                height: 1.7,
                color: [1, 2, 3],
            }];
            cand.prepare(&world, &peds, &pose, 30.0);
            let origin = Point2::from(pose.translation.vector);
            for (c, a) in renderer.column_azimuths().iter().enumerate() {
                let dir = pose.rotation * Vector2::new(a.cos(), a.sin());
                for (i, o) in world.obstacles().iter().enumerate() {
                    if ray_interval(&o.collider, origin, dir).is_some() {
                        assert!(
                            cand.obstacles(c).contains(&(i as u32)),
                            "column {c} obstacle {i}"
                        );
                    }
                }
                let v: Vector2<f32> = peds[0].position - origin;
                let lateral = (dir.x * v.y - dir.y * v.x).abs();
                if v.dot(&dir) > 0.0 && lateral < 0.25 {
                    assert!(cand.pedestrians(c).contains(&0), "column {c}");
                }
            }
        }
    }
}
