//! Small worlds for the unit tests of the camera and the sensors.

use crate::scenario::{ObstacleSet, Scenario};
use crate::world::StaticWorld;

/// Build a world from scenario TOML without validating the route (the
/// test scenes only need geometry). A dummy route is appended.
pub(crate) fn world_from_toml(body: &str) -> StaticWorld {
    let text = format!(
        "name = \"test\"\n{body}\n[route]\nwaypoints = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]]\n"
    );
    let scenario: Scenario = toml::from_str(&text).expect("test scene parses");
    StaticWorld::build(&scenario, ObstacleSet::Train, 0)
}

/// A plain wall of colour `rgb` along `x = x` from `y = -half` to `y = half`.
pub(crate) fn wall_toml(kind: &str, x: f32, half: f32, rgb: [u8; 3]) -> String {
    format!(
        "[[{kind}]]\npoints = [[{x}, {}], [{x}, {half}]]\nappearance = {{ color = [{}, {}, {}], accent = [30, 30, 30], pattern = \"plain\" }}\n",
        -half, rgb[0], rgb[1], rgb[2]
    )
}
