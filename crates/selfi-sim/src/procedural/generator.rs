//! A building from a configuration and a seed: the stages in order, each
//! drawing from its own random stream.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::scenario::Scenario;

use super::builder::Builder;
use super::config::{ProceduralConfig, ProceduralConfigError};
use super::layout::draw_layout;
use super::route::plan_route;

/// A random building for the offline dataset, from `config` and `seed`.
///
/// # Panics
/// If `config` is invalid; use [`try_generate_building`] to get the error.
pub fn generate_building(config: &ProceduralConfig, seed: u64) -> Scenario {
    try_generate_building(config, seed).unwrap_or_else(|e| panic!("{e}"))
}

/// A random building for the offline dataset, or the configuration error.
pub fn try_generate_building(
    config: &ProceduralConfig,
    seed: u64,
) -> Result<Scenario, ProceduralConfigError> {
    config.validate()?;
    let stream = |s: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(s);
        rng
    };
    let layout = draw_layout(config, &mut stream(1));
    let (ring, passages, route) = plan_route(config, &layout, &mut stream(2));
    let mut b = Builder::new(config, layout, ring, passages, route);
    b.build_walls(&mut stream(3));
    b.place_pedestrians(&mut stream(4));
    b.place_glass_partitions(&mut stream(5));
    b.place_furniture(&mut stream(6));
    b.place_small_objects(&mut stream(7));
    b.place_mats(&mut stream(8));
    b.paint_floors(&mut stream(9));
    b.place_markers();
    Ok(b.finish(seed, stream(10).random()))
}
