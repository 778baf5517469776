//! The "teleoperated" pass that records the topological map (SPEC S2.5):
//! a scripted driver follows the route with ground truth while the robot's
//! own sensors record goal images, poses and AR-marker sightings at 0.5 Hz.

use nalgebra::Point2;
use selfi_core::Robot;
use selfi_nav::{MapRecorder, MapRecorderConfig, TopologicalMap};
use selfi_sim::scenario::{ObstacleSet, Scenario};
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;

use crate::harness_error::HarnessError;
use crate::shortest_path::{ShortestPathConfig, plan_route};
use crate::teleoperator::{PathFollower, TeleopConfig};

/// Seed offset of the mapping run, so that its pedestrians differ from the
/// evaluation episode's.
pub const MAPPING_SEED_OFFSET: u64 = 0x4D41_5000;

/// Clearance of the mapping driver's path (m): body radius plus a margin, so
/// the recorded poses stay comfortably inside free space.
pub const MAPPING_CLEARANCE: f32 = 0.45;

/// Longest mapping pass before giving up (s).
pub const MAPPING_TIME_LIMIT: f32 = 3600.0;

/// Record the topological map of `scenario` by driving its route once.
///
/// The pass happens "before deployment", as the paper's teleoperated mapping
/// run: no small obstacles of the train or unseen sets are placed and the
/// building is empty of pedestrians (a narrow corridor with people standing
/// in it would otherwise stall a scripted driver that cannot reverse).
pub fn record_map(
    scenario: &Scenario,
    sim_config: &SimConfig,
    seed: u64,
    teleop: &TeleopConfig,
    recorder: MapRecorderConfig,
) -> Result<TopologicalMap, HarnessError> {
    let mut config = sim_config.clone();
    config.obstacle_set = ObstacleSet::None;
    config.vo_reboot_period = None;
    config.render = true;
    let mut empty = scenario.clone();
    empty.pedestrians.clear();
    let mut sim = Simulator::new(empty, config)?;
    let mut obs = sim.reset(seed.wrapping_add(MAPPING_SEED_OFFSET))?;
    let route: Vec<Point2<f32>> = sim.world().route.clone();
    let plan = plan_route(
        sim.world(),
        &route,
        &ShortestPathConfig {
            clearance: MAPPING_CLEARANCE,
            ..ShortestPathConfig::default()
        },
    )?;
    let mut follower = PathFollower::new(plan.polyline(), *teleop);
    let mut rec = MapRecorder::new(recorder)?;
    rec.record_observation(&obs, Some(sim.truth()))?;
    while let Some(action) = follower.act(sim.truth()) {
        obs = sim.step(action)?;
        rec.record_observation(&obs, Some(sim.truth()))?;
        if sim.time() > MAPPING_TIME_LIMIT {
            return Err(HarnessError::MappingTimeout(MAPPING_TIME_LIMIT));
        }
    }
    Ok(rec.finish()?)
}
