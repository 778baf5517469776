//! Writes the procedural building of one episode of a HuRoN-sim dataset as
//! a scenario file, so that `selfi eval --scenario FILE` can drive a policy
//! through a building it was trained in (the training-distribution
//! counterpart of env1–env3).
//!
//! ```text
//! cargo run --release -p selfi-data --example building_scenario -- DATA_DIR EPISODE OUT.toml
//! ```

use std::path::PathBuf;

use selfi_data::{CollectConfig, Manifest};
use selfi_sim::procedural::try_generate_building;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 4 {
        return Err("usage: building_scenario DATA_DIR EPISODE OUT.toml".into());
    }
    let dir = PathBuf::from(&args[1]);
    let episode: u32 = args[2].parse()?;
    let manifest = Manifest::load(&dir.join("manifest.json"))?;
    let record = manifest
        .episode(episode)
        .ok_or_else(|| format!("{} has no episode {episode}", dir.display()))?;
    let config: CollectConfig = serde_json::from_value(manifest.dataset.config.clone())?;
    let scenario = try_generate_building(&config.building, record.building_seed)?;
    std::fs::write(&args[3], scenario.to_toml_string())?;
    println!(
        "{} (seed {}): route {:.1} m -> {}",
        scenario.name,
        record.building_seed,
        scenario.route_length(),
        args[3]
    );
    Ok(())
}
