//! Scenarios and command sequences shared by the simulator's integration tests.

#![allow(dead_code)]

pub mod broken_scenario;
pub mod route_geometry;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::Action;
use selfi_sim::scenario::Scenario;

/// A 20 m x 20 m room; the robot's route is a 3 m square starting at the
/// origin heading north; one pedestrian walks once along `y = 0` from
/// `x = -6` to `x = 7` at 1 m/s, right through the robot's start.
pub fn crossing_room() -> Scenario {
    Scenario::from_toml_str(
        r#"
name = "crossing_room"
[[walls]]
points = [[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]]
closed = true
[route]
waypoints = [[0.0, 0.0], [0.0, 3.0], [3.0, 3.0], [3.0, 0.0], [0.0, 0.0]]
[[pedestrians]]
route = [[-6.0, 0.0], [7.0, 0.0]]
speed = 1.0
mode = "once"
"#,
        "crossing_room",
    )
    .unwrap()
}

/// A crowded 16 m x 12 m hall: furniture, a glass partition, chairs and
/// small objects, a rubber mat on the robot's loop, and 26 pedestrians in
/// streams (ping-pong, loop and once) crossing and following the loop.
pub fn crowded_hall() -> Scenario {
    Scenario::from_toml_str(
        r#"
name = "crowded_hall"
[[walls]]
points = [[0.0, 0.0], [16.0, 0.0], [16.0, 12.0], [0.0, 12.0]]
closed = true
[[glass]]
points = [[11.0, 4.6], [11.0, 7.6]]
[[furniture]]
shape = { type = "box", center = [8.0, 6.0], size = [4.0, 2.0] }
[[furniture]]
shape = { type = "circle", center = [5.5, 7.5], radius = 0.4 }
[[small_objects]]
shape = { type = "box", center = [4.0, 10.8], size = [0.45, 0.45] }
thin_legged = true
[[small_objects]]
shape = { type = "circle", center = [6.0, 2.6], radius = 0.15 }
set = "train"
jitter = 0.3
[[small_objects]]
shape = { type = "circle", center = [12.0, 9.2], radius = 0.15 }
set = "unseen"
[[floors]]
polygon = [[4.0, 1.0], [6.0, 1.0], [6.0, 4.0], [4.0, 4.0]]
color = [40, 40, 40]
uneven = true
[[markers]]
id = 0
position = [0.1, 6.0]
heading = 0.0
[route]
waypoints = [[3.0, 2.5], [13.0, 2.5], [13.0, 9.5], [3.0, 9.5], [3.0, 2.5]]
[[pedestrians]]
route = [[1.0, 1.0], [15.0, 1.5]]
repeat = { count = 5, interval = 3.0 }
[[pedestrians]]
route = [[15.0, 11.0], [1.5, 10.5]]
mode = "once"
spawn_time = 1.0
repeat = { count = 5, interval = 2.5 }
[[pedestrians]]
route = [[2.0, 11.0], [2.0, 1.0]]
dwell = 1.0
repeat = { count = 4, interval = 4.0 }
[[pedestrians]]
route = [[3.0, 4.0], [13.0, 4.0], [13.0, 8.2], [3.0, 8.2], [3.0, 4.0]]
mode = "loop"
repeat = { count = 6, interval = 2.0 }
[[pedestrians]]
route = [[14.5, 1.0], [14.5, 11.0]]
spawn_time = 0.5
repeat = { count = 3, interval = 3.0 }
[[pedestrians]]
route = [[10.5, 1.0], [10.5, 4.3], [10.4, 11.0]]
spawn_time = 2.0
repeat = { count = 3, interval = 5.0 }
"#,
        "crowded_hall",
    )
    .unwrap()
}

/// A ring corridor 2 m wide around a 6 m x 2 m block, pedestrians walking
/// it both ways: people met in confined space.
pub fn ring_corridor() -> Scenario {
    Scenario::from_toml_str(
        r#"
name = "ring_corridor"
[[walls]]
points = [[0.0, 0.0], [10.0, 0.0], [10.0, 6.0], [0.0, 6.0]]
closed = true
[[walls]]
points = [[2.0, 2.0], [8.0, 2.0], [8.0, 4.0], [2.0, 4.0]]
closed = true
[route]
waypoints = [[1.0, 1.0], [9.0, 1.0], [9.0, 5.0], [1.0, 5.0], [1.0, 1.0]]
[[pedestrians]]
route = [[9.0, 5.2], [1.0, 5.0], [1.0, 1.0], [9.0, 0.8], [9.0, 5.2]]
mode = "loop"
repeat = { count = 3, interval = 4.0 }
[[pedestrians]]
route = [[5.0, 0.7], [9.2, 1.0], [9.2, 5.0], [5.0, 5.3]]
spawn_time = 1.0
repeat = { count = 2, interval = 6.0 }
"#,
        "ring_corridor",
    )
    .unwrap()
}

/// The test scenarios plus every built-in one.
pub fn all_scenarios() -> Vec<Scenario> {
    let mut v = vec![crowded_hall(), ring_corridor(), crossing_room()];
    for name in ["env1", "env2", "env3"] {
        v.push(Scenario::builtin(name).unwrap());
    }
    v
}

/// `n` random commands from `seed`: each held for 1–6 steps, mostly driving
/// forward, sometimes turning in place or standing, sometimes out of bounds.
pub fn random_commands(seed: u64, n: usize) -> Vec<Action> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let a = match rng.random_range(0..10) {
            0 => Action::STOP,
            1 => Action::new(0.0, rng.random_range(-1.0..1.0)),
            2 => Action::new(rng.random_range(-1.0..2.0), rng.random_range(-3.0..3.0)),
            _ => Action::new(rng.random_range(0.1..0.5), rng.random_range(-0.8..0.8)),
        };
        let hold = rng.random_range(1..=6);
        for _ in 0..hold {
            out.push(a);
        }
    }
    out.truncate(n);
    out
}
