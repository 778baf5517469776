//! The simulator's static world seen by the metrics and figures:
//! [`StaticMap`] for [`StaticWorld`] and its [`MapDrawing`].

use nalgebra::{Point2, Vector2};
use selfi_sim::scenario::validate_helpers::wall_segments;
use selfi_sim::scenario::{Scenario, SmallObjectSet};
use selfi_sim::world::{Collider, ObstacleKind, StaticWorld};

use crate::StaticMap;
use crate::figures::{MapDrawing, Marker};
use crate::geometry::{Circle, OrientedBox, Polygon, Segment};
use crate::primitive_map::{Object, ObjectKind, ObjectShape};

/// Range of the nearest-obstacle query (m); farther obstacles read as this.
const DISTANCE_RANGE: f32 = 50.0;

impl StaticMap for StaticWorld {
    fn distance_to_static(&self, p: Point2<f32>) -> f32 {
        StaticWorld::distance_to_static(self, p, DISTANCE_RANGE)
    }

    fn on_uneven_floor(&self, p: Point2<f32>) -> bool {
        self.is_uneven(&p)
    }

    fn bounds(&self) -> (Point2<f32>, Point2<f32>) {
        let (lo, hi) = StaticWorld::bounds(self);
        (lo, hi)
    }
}

/// The drawing of a built world (walls and glass from the scenario's
/// polylines, objects from the placed colliders, mats, route, markers).
pub fn map_drawing(scenario: &Scenario, world: &StaticWorld) -> MapDrawing {
    let seg = |(a, b): ([f32; 2], [f32; 2])| {
        Segment::new(Point2::new(a[0], a[1]), Point2::new(b[0], b[1]))
    };
    let walls = scenario
        .walls
        .iter()
        .flat_map(wall_segments)
        .map(seg)
        .collect();
    let glass = scenario
        .glass
        .iter()
        .flat_map(wall_segments)
        .map(seg)
        .collect();
    let unseen_labels: Vec<String> = scenario
        .small_objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.set == SmallObjectSet::Unseen)
        .map(|(i, _)| format!("small_objects[{i}]"))
        .collect();
    let objects = world
        .obstacles()
        .iter()
        .filter_map(|o| {
            let kind = match o.kind {
                ObstacleKind::Wall | ObstacleKind::Glass => return None,
                ObstacleKind::Furniture => ObjectKind::Furniture,
                ObstacleKind::Chair => ObjectKind::Chair,
                ObstacleKind::SmallObject if unseen_labels.contains(&o.label) => {
                    ObjectKind::UnseenObject
                }
                ObstacleKind::SmallObject => ObjectKind::SmallObject,
            };
            let shape = match o.collider {
                Collider::Ball(iso, b) => ObjectShape::Circle(Circle {
                    centre: iso.translation.vector.into(),
                    radius: b.radius,
                }),
                Collider::Cuboid(iso, c) => ObjectShape::Box(OrientedBox {
                    centre: iso.translation.vector.into(),
                    half_extents: Vector2::new(c.half_extents.x, c.half_extents.y),
                    angle: iso.rotation.angle(),
                }),
            };
            Some(Object { shape, kind })
        })
        .collect();
    let mats = world
        .floors()
        .iter()
        .filter(|f| f.uneven)
        .map(|f| Polygon::new(f.polygon.clone()))
        .collect();
    MapDrawing {
        walls,
        glass,
        objects,
        mats,
        route: world.route.clone(),
        markers: world
            .markers
            .iter()
            .map(|m| Marker {
                position: Point2::new(m.position[0], m.position[1]),
                label: format!("AR{}", m.id),
            })
            .collect(),
    }
}

/// A top-down raster floor plan of `world`: floor colours and tiles, mats,
/// obstacles coloured by kind, the route in red, markers in magenta.
/// `pixels_per_metre` sets the resolution (e.g. `20`).
pub fn floor_plan_image(world: &StaticWorld, pixels_per_metre: f32) -> image::RgbImage {
    let (lo, hi) = StaticWorld::bounds(world);
    let margin = 0.5;
    let (x0, y0) = (lo.x - margin, lo.y - margin);
    let w = (((hi.x - lo.x + 2.0 * margin) * pixels_per_metre).ceil() as u32).max(1);
    let h = (((hi.y - lo.y + 2.0 * margin) * pixels_per_metre).ceil() as u32).max(1);
    let mut img = image::RgbImage::new(w, h);
    let mut hits = Vec::new();
    for py in 0..h {
        for px in 0..w {
            let p = Point2::new(
                x0 + (px as f32 + 0.5) / pixels_per_metre,
                y0 + ((h - 1 - py) as f32 + 0.5) / pixels_per_metre,
            );
            world.overlapping_disc(p, 1e-3, &mut hits);
            let c = if let Some(&i) = hits.last() {
                let o = &world.obstacles()[i];
                match o.kind {
                    ObstacleKind::Glass => [120, 200, 235],
                    ObstacleKind::Wall => [40, 40, 40],
                    _ => o.appearance.color,
                }
            } else if let Some(f) = world.floor_at(&p) {
                let tile = if f.tile > 0.0 {
                    ((p.x / f.tile).floor() as i64 + (p.y / f.tile).floor() as i64).rem_euclid(2)
                } else {
                    0
                };
                let k = if tile == 0 { 1.0 } else { 0.88 };
                let base = if f.uneven { [190, 150, 90] } else { f.color };
                base.map(|v| (v as f32 * k) as u8)
            } else {
                world.default_floor
            };
            img.put_pixel(px, py, image::Rgb(c));
        }
    }
    let to_px = |p: Point2<f32>| {
        (
            ((p.x - x0) * pixels_per_metre) as i64,
            h as i64 - 1 - ((p.y - y0) * pixels_per_metre) as i64,
        )
    };
    for seg in world.route.windows(2) {
        let n = (((seg[1] - seg[0]).norm() * pixels_per_metre * 2.0) as usize).max(1);
        for k in 0..=n {
            let (x, y) = to_px(seg[0] + (seg[1] - seg[0]) * (k as f32 / n as f32));
            if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                img.put_pixel(x as u32, y as u32, image::Rgb([220, 30, 30]));
            }
        }
    }
    for m in &world.markers {
        let (x, y) = to_px(Point2::new(m.position[0], m.position[1]));
        for dx in -2..=2 {
            for dy in -2..=2 {
                let (u, v) = (x + dx, y + dy);
                if u >= 0 && v >= 0 && (u as u32) < w && (v as u32) < h {
                    img.put_pixel(u as u32, v as u32, image::Rgb([230, 0, 230]));
                }
            }
        }
    }
    img
}
