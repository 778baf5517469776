//! The static world a trajectory log describes: the scenario embedded in its
//! header, with the small objects as the header lists them.
//!
//! A log written by the episode harness (version 2) lists its small objects as placed (after the episode's
//! jitter, [`crate::trajectory_log::PlacedObject`]); the world is the
//! scenario's walls, glass, furniture and floors plus exactly those objects,
//! without drawing any jitter. A log without the list (version 1, or a
//! producer that did not set it) has its world
//! is rebuilt from the scenario, obstacle set and seed, which is the same
//! world only as long as the simulator's placement code is unchanged.

use selfi_sim::scenario::Scenario;
use selfi_sim::world::StaticWorld;

use crate::harness_error::HarnessError;
use crate::trajectory_log::{PlacedObject, TrajectoryHeader};

/// The scenario and world of the run logged under `header`; `origin` names
/// the log in error messages.
pub fn world_of_log(
    header: &TrajectoryHeader,
    origin: &str,
) -> Result<(Scenario, StaticWorld), HarnessError> {
    let mut scenario = Scenario::from_toml_str(
        &header.scenario_source,
        &format!("{} (embedded in {origin})", header.scenario),
    )?;
    if let Some(placed) = &header.placed_objects {
        scenario.small_objects = placed.iter().map(PlacedObject::to_spec).collect();
    }
    let world = StaticWorld::build(&scenario, header.obstacle_set, header.seed);
    Ok((scenario, world))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::StaticMap;
    use crate::trajectory_log::{LogKind, ObstacleSet};
    use nalgebra::Point2;

    /// The world rebuilt from a header's placed objects is the placed world:
    /// same distances everywhere, bit for bit, and the jitter really moved
    /// objects (so the header is not just the scenario's list).
    #[test]
    fn placed_objects_rebuild_the_jittered_world_exactly() {
        for (name, set) in [
            ("env1", ObstacleSet::Train),
            ("env3", ObstacleSet::Train),
            ("env2", ObstacleSet::Unseen),
        ] {
            let scenario = Scenario::resolve(name).unwrap();
            let placed = StaticWorld::build(&scenario, set, 11);
            let objects = PlacedObject::small_objects_of(&scenario, &placed);
            assert!(!objects.is_empty(), "{name} has small objects");
            let header = TrajectoryHeader::new(
                LogKind::Robot,
                name,
                scenario.to_toml_string(),
                set,
                11,
                "test",
            )
            .with_placed_objects(objects.clone());
            let (_, rebuilt) = world_of_log(&header, "test").unwrap();
            let (lo, hi) = StaticMap::bounds(&placed);
            assert_eq!((lo, hi), StaticMap::bounds(&rebuilt));
            for i in 0..60 {
                for j in 0..30 {
                    let p = Point2::new(
                        lo.x + (hi.x - lo.x) * i as f32 / 59.0,
                        lo.y + (hi.y - lo.y) * j as f32 / 29.0,
                    );
                    assert_eq!(
                        placed.distance_to_static(p, 50.0),
                        rebuilt.distance_to_static(p, 50.0),
                        "{name} at {p:?}"
                    );
                }
            }
            // The shipped scenarios jitter their training set only.
            if set == ObstacleSet::Train {
                let other = StaticWorld::build(&scenario, set, 12);
                assert_ne!(
                    PlacedObject::small_objects_of(&scenario, &other),
                    objects,
                    "{name}: another seed places the objects elsewhere"
                );
            }
        }
    }
}
