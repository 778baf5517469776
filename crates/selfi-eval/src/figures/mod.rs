//! Figures: top-down run plots (SVG), camera frames (PNG) and
//! interventions-per-lap curves (SVG).
//!
//! Every figure is rendered in memory and written atomically
//! ([`crate::atomic_write`]). SVG text uses the viewer's sans-serif font.

pub mod camera_png;
pub mod colormap;
pub mod error;
pub mod interventions_svg;
pub mod map_drawing;
pub mod trajectory_svg;

pub use camera_png::{
    CameraPngOptions, PanoramaLayout, camera_image, save_camera_png, save_camera_png_with,
};
pub use colormap::viridis;
pub use error::FigureError;
pub use interventions_svg::{
    InterventionCurve, InterventionFigureConfig, interventions_svg, render_interventions_svg,
};
pub use map_drawing::{MapDrawing, Marker};
pub use trajectory_svg::{TrajectoryFigureConfig, render_trajectory_svg, trajectory_svg};
