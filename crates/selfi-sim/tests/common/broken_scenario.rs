//! A small valid scenario that tests break one field at a time, and the
//! refusal every broken copy must get.

use selfi_sim::scenario::{Scenario, ScenarioError};

/// A small valid scenario; the tests below break one field at a time.
pub const BASE: &str = r#"
name = "test"

[[walls]]
points = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
closed = true

[[furniture]]
shape = { type = "box", center = [5.0, 5.0], size = [1.0, 1.0] }

[[small_objects]]
shape = { type = "circle", center = [2.0, 5.0], radius = 0.2 }
set = "train"

[[markers]]
id = 1
position = [0.1, 5.0]
heading = 0.0

[[markers]]
id = 2
position = [9.9, 5.0]
heading = 3.14

[route]
waypoints = [[2.0, 2.0], [8.0, 2.0], [8.0, 8.0], [2.0, 8.0], [2.0, 2.0]]

[[pedestrians]]
route = [[1.0, 1.0], [9.0, 1.0]]
speed = 1.2
"#;

pub fn refuse(text: &str) -> String {
    let err: ScenarioError =
        Scenario::from_toml_str(text, "broken.toml").expect_err("the scenario must be refused");
    let msg = err.to_string();
    assert!(msg.contains("broken.toml"), "names the source: {msg}");
    msg
}
