//! Floor regions: colour, tiling and uneven mats.

use nalgebra::Point2;
use parry2d::utils::point_in_poly2d;

/// A floor region (later regions are on top of earlier ones).
#[derive(Debug, Clone)]
pub struct FloorRegion {
    /// Polygon vertices (m).
    pub polygon: Vec<Point2<f32>>,
    /// Base colour.
    pub color: [u8; 3],
    /// Tile size of the checker pattern (m); `0` for none.
    pub tile: f32,
    /// Uneven floor (triggers IMU bumpiness).
    pub uneven: bool,
    /// Bounding box of the polygon, for a quick reject.
    pub(crate) min: Point2<f32>,
    pub(crate) max: Point2<f32>,
}

impl FloorRegion {
    /// Build a region from its polygon.
    pub fn new(polygon: Vec<Point2<f32>>, color: [u8; 3], tile: f32, uneven: bool) -> Self {
        let mut min = Point2::new(f32::INFINITY, f32::INFINITY);
        let mut max = Point2::new(f32::NEG_INFINITY, f32::NEG_INFINITY);
        for p in &polygon {
            min = min.inf(p);
            max = max.sup(p);
        }
        Self {
            polygon,
            color,
            tile,
            uneven,
            min,
            max,
        }
    }

    /// Whether `p` lies inside the region.
    pub fn contains(&self, p: &Point2<f32>) -> bool {
        p.x >= self.min.x
            && p.y >= self.min.y
            && p.x <= self.max.x
            && p.y <= self.max.y
            && point_in_poly2d(p, &self.polygon)
    }
}
