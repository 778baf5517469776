//! The omnidirectional camera: a ray-cast `H x 2H` panorama split into the
//! `6 x H x H` frame the policy sees (SPEC S2.3).

mod camera;
mod column_candidates;
mod floor_column;
mod panorama;
mod pedestrian_appearance;
mod ray_interval;
mod surface;
#[cfg(test)]
pub(crate) mod test_scene;

pub use camera::CameraConfig;
pub use panorama::PanoramaRenderer;
pub use pedestrian_appearance::PedestrianAppearance;
pub(crate) use ray_interval::ray_interval;
