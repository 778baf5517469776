//! The embedded simulator of SELFI-rs: a building with walls, glass, furniture,
//! small obstacles, uneven floor and reactive pedestrians, seen through an
//! omnidirectional camera. Deterministic from a seed.

pub mod crowd;
pub mod parse_excerpt;
pub mod procedural;
pub mod render;
pub mod robot_dynamics;
pub mod scenario;
pub mod sensors;
pub mod sim_bench;
pub mod sim_config;
pub mod sim_error;
pub mod simulator;
pub mod step_timings;
pub mod world;
