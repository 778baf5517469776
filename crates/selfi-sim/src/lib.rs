//! The embedded simulator of SELFI-rs: a building with walls, glass, furniture,
//! small obstacles, uneven floor and reactive pedestrians, seen through an
//! omnidirectional camera. Deterministic from a seed.

pub mod scenario;
pub mod world;
