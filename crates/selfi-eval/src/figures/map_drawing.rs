//! What a top-down figure draws of the static world.

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::PrimitiveMap;
use crate::geometry::{Polygon, Segment};
use crate::primitive_map::{Object, ObjectShape};

/// A labelled point of interest (e.g. an AR marker `"AR3"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Position (m).
    pub position: Point2<f32>,
    /// Label drawn next to it.
    pub label: String,
}

/// Static geometry as drawing primitives (world frame, m).
///
/// The simulator's world converts its scenario into this; [`PrimitiveMap`]
/// converts with `MapDrawing::from(&map)`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MapDrawing {
    /// Opaque walls (black).
    pub walls: Vec<Segment>,
    /// Glass walls (light blue).
    pub glass: Vec<Segment>,
    /// Furniture, chairs and small objects, coloured by kind.
    pub objects: Vec<Object>,
    /// Uneven-floor mats (sand-coloured areas).
    pub mats: Vec<Polygon>,
    /// Route polyline (dashed grey).
    pub route: Vec<Point2<f32>>,
    /// Markers (small squares with labels).
    pub markers: Vec<Marker>,
}

impl MapDrawing {
    /// Set the route polyline.
    pub fn with_route(mut self, route: Vec<Point2<f32>>) -> Self {
        self.route = route;
        self
    }

    /// Set the markers.
    pub fn with_markers(mut self, markers: Vec<Marker>) -> Self {
        self.markers = markers;
        self
    }

    /// Bounding box of everything drawn, `None` when empty.
    pub fn extent(&self) -> Option<(Point2<f32>, Point2<f32>)> {
        let mut pts: Vec<Point2<f32>> = Vec::new();
        for s in self.walls.iter().chain(&self.glass) {
            pts.extend([s.a, s.b]);
        }
        for o in &self.objects {
            match o.shape {
                ObjectShape::Circle(c) => {
                    let r = nalgebra::Vector2::new(c.radius, c.radius);
                    pts.extend([c.centre - r, c.centre + r]);
                }
                ObjectShape::Box(b) => pts.extend(b.corners()),
            }
        }
        for m in &self.mats {
            pts.extend(m.vertices.iter().copied());
        }
        pts.extend(self.route.iter().copied());
        pts.extend(self.markers.iter().map(|m| m.position));
        bounding_box(&pts)
    }
}

impl From<&PrimitiveMap> for MapDrawing {
    fn from(map: &PrimitiveMap) -> Self {
        Self {
            walls: map.walls.clone(),
            glass: map.glass.clone(),
            objects: map.objects.clone(),
            mats: map.mats.clone(),
            route: Vec::new(),
            markers: Vec::new(),
        }
    }
}

/// Bounding box of points, `None` when there are none.
pub(crate) fn bounding_box(pts: &[Point2<f32>]) -> Option<(Point2<f32>, Point2<f32>)> {
    let first = *pts.first()?;
    Some(pts.iter().fold((first, first), |(lo, hi), p| {
        (
            Point2::new(lo.x.min(p.x), lo.y.min(p.y)),
            Point2::new(hi.x.max(p.x), hi.y.max(p.y)),
        )
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ObjectKind;

    #[test]
    fn extent_covers_every_primitive() {
        let map = PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(4.0, 3.0))
            .with_wall(Point2::new(0.0, 0.0), Point2::new(4.0, 0.0))
            .with_circle(Point2::new(5.0, 1.0), 0.5, ObjectKind::Chair);
        let d = MapDrawing::from(&map).with_route(vec![Point2::new(1.0, 4.0)]);
        assert_eq!(
            d.extent(),
            Some((Point2::new(0.0, 0.0), Point2::new(5.5, 4.0)))
        );
        assert_eq!(MapDrawing::default().extent(), None);
    }
}
