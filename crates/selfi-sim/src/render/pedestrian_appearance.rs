//! What the renderer needs of a pedestrian, shared by the panorama and its
//! column culling.

use nalgebra::Point2;

/// How a pedestrian looks to the camera: an opaque cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PedestrianAppearance {
    /// Centre in the world frame (m).
    pub position: Point2<f32>,
    /// Body radius (m).
    pub radius: f32,
    /// Height (m).
    pub height: f32,
    /// Shirt colour (sRGB); trousers, skin and hair are derived from it.
    pub color: [u8; 3],
}
