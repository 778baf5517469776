//! The small objects of a run as placed, after the episode's jitter (header
//! field `placed_objects`, format version 2).

use selfi_sim::scenario::{Scenario, ShapeSpec, SmallObjectSet, SmallObjectSpec};
use selfi_sim::world::StaticWorld;
use serde::{Deserialize, Serialize};

use super::record::RecordIssue;

/// What a placed small object is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlacedObjectKind {
    /// A thin-legged object (a chair).
    ThinLegged,
    /// Any other small object.
    SmallObject,
}

/// One small object as placed in the run's world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacedObject {
    /// Its entry in the scenario, e.g. `"small_objects[3]"`.
    pub label: String,
    /// Thin-legged or not.
    pub kind: PlacedObjectKind,
    /// The scenario set it belongs to (`always`, `train` or `unseen`).
    pub set: SmallObjectSet,
    /// Footprint in the world frame as placed, in the scenario's spelling:
    /// `{"type": "circle", "center": [x, y], "radius": r}` or
    /// `{"type": "box", "center": [x, y], "size": [length, width], "angle": a}` (m, rad).
    pub shape: ShapeSpec,
    /// Height (m).
    pub height: f32,
}

impl PlacedObject {
    /// The small objects of `world` (built from `scenario`), in world order.
    pub fn small_objects_of(scenario: &Scenario, world: &StaticWorld) -> Vec<Self> {
        world
            .obstacles()
            .iter()
            .filter_map(|o| {
                let index: usize = o
                    .label
                    .strip_prefix("small_objects[")?
                    .strip_suffix(']')?
                    .parse()
                    .ok()?;
                let spec = scenario.small_objects.get(index)?;
                let c = o.collider.center();
                let shape = match spec.shape {
                    ShapeSpec::Box { size, angle, .. } => ShapeSpec::Box {
                        center: [c.x, c.y],
                        size,
                        angle,
                    },
                    ShapeSpec::Circle { radius, .. } => ShapeSpec::Circle {
                        center: [c.x, c.y],
                        radius,
                    },
                };
                Some(Self {
                    label: o.label.clone(),
                    kind: if spec.thin_legged {
                        PlacedObjectKind::ThinLegged
                    } else {
                        PlacedObjectKind::SmallObject
                    },
                    set: spec.set,
                    shape,
                    height: o.height,
                })
            })
            .collect()
    }

    /// The scenario entry that places exactly this object (no jitter).
    pub fn to_spec(&self) -> SmallObjectSpec {
        SmallObjectSpec {
            shape: self.shape,
            set: self.set,
            height: Some(self.height),
            thin_legged: self.kind == PlacedObjectKind::ThinLegged,
            color: None,
            jitter: 0.0,
        }
    }

    /// Check the numbers; `prefix` names the entry (e.g. `placed_objects[2]`).
    pub(crate) fn validate(&self, prefix: &str) -> Result<(), RecordIssue> {
        let (numbers, sizes): (Vec<f32>, Vec<f32>) = match self.shape {
            ShapeSpec::Box {
                center,
                size,
                angle,
            } => (vec![center[0], center[1], angle], size.to_vec()),
            ShapeSpec::Circle { center, radius } => (center.to_vec(), vec![radius]),
        };
        if numbers.iter().any(|v| !v.is_finite()) {
            return Err(RecordIssue::new(
                format!("{prefix}.shape"),
                "coordinates must be finite",
            ));
        }
        if sizes
            .iter()
            .chain([&self.height])
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err(RecordIssue::new(
                format!("{prefix}.shape"),
                "sizes and height must be finite and > 0",
            ));
        }
        Ok(())
    }
}
