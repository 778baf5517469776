//! The simulator benchmark behind `selfi bench-sim` (SPEC S14): control steps
//! per second with rendering, and where the time goes.

use std::time::Instant;

use selfi_core::{Action, GroundTruth, Robot, pose_theta};
use serde::Serialize;

use crate::render::CameraConfig;
use crate::scenario::{PedestrianMode, PedestrianSpec, Scenario};
use crate::sim_config::SimConfig;
use crate::sim_error::SimError;
use crate::simulator::Simulator;

/// Result of [`run_sim_benchmark`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimBenchReport {
    /// Scenario name.
    pub scenario: String,
    /// Camera height `H` (pixels).
    pub camera_size: usize,
    /// Pedestrians requested (the scenario's plus added streams).
    pub pedestrians: usize,
    /// Mean number of pedestrians in the scene over the measured steps.
    pub mean_pedestrians_in_scene: f64,
    /// Control steps measured (after a warm-up of `steps / 10`).
    pub steps: usize,
    /// Episode seed.
    pub seed: u64,
    /// Wall-clock time of the measured steps (s).
    pub wall_seconds: f64,
    /// Control steps per second, single-threaded.
    pub steps_per_second: f64,
    /// Mean wall-clock time per control step (µs).
    pub mean_step_micros: f64,
    /// Fraction of the step time spent in robot dynamics and contacts.
    pub robot_fraction: f64,
    /// Fraction spent in the crowd (ORCA, spawning, integration).
    pub crowd_fraction: f64,
    /// Fraction spent rendering the camera frame.
    pub render_fraction: f64,
    /// Fraction spent in the other sensors.
    pub sensors_fraction: f64,
}

impl std::fmt::Display for SimBenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: H = {}, {} pedestrians (mean {:.1} in scene), {} steps in {:.2} s: \
             {:.0} steps/s ({:.1} µs/step; robot {:.1}%, crowd {:.1}%, render {:.1}%, sensors {:.1}%)",
            self.scenario,
            self.camera_size,
            self.pedestrians,
            self.mean_pedestrians_in_scene,
            self.steps,
            self.wall_seconds,
            self.steps_per_second,
            self.mean_step_micros,
            100.0 * self.robot_fraction,
            100.0 * self.crowd_fraction,
            100.0 * self.render_fraction,
            100.0 * self.sensors_fraction,
        )
    }
}

/// Number of pedestrians a scenario spawns (streams counted in full).
pub fn pedestrian_count(scenario: &Scenario) -> usize {
    scenario
        .pedestrians
        .iter()
        .map(|p| p.repeat.map_or(1, |r| r.count as usize))
        .sum()
}

/// `scenario` with extra pedestrians so that it spawns at least `count`.
///
/// The extra pedestrians walk the robot's (closed, collision-checked) route in
/// `loop` mode, alternately with and against the robot's direction, entering
/// at successive route waypoints 1.5 s apart: the worst case for the robot,
/// which meets all of them.
pub fn with_pedestrian_count(scenario: &Scenario, count: usize) -> Scenario {
    let mut s = scenario.clone();
    let have = pedestrian_count(&s);
    let wp = &scenario.route.waypoints;
    let n = wp.len() - 1; // closed loop: last == first
    for k in 0..count.saturating_sub(have) {
        let start = (k / 2 + 1) % n;
        let mut route: Vec<[f32; 2]> = (0..=n).map(|i| wp[(start + i) % n]).collect();
        if k % 2 == 1 {
            route.reverse();
        }
        s.pedestrians.push(PedestrianSpec {
            route,
            spawn_time: 1.5 * k as f32,
            speed: None,
            mode: PedestrianMode::Loop,
            dwell: 0.0,
            repeat: None,
        });
    }
    s
}

/// A pure-pursuit driver along the scenario route on ground truth, used to
/// keep the benchmark robot moving through the scene. After a contact it
/// turns left in place for 5 steps and drives straight for 5 steps before
/// pursuing the route again, which gets it around small objects on the route.
#[derive(Debug, Clone)]
pub struct RouteDriver {
    waypoints: Vec<[f32; 2]>,
    next: usize,
    /// Remaining recovery steps after a contact.
    recovery: u32,
}

impl RouteDriver {
    /// Drive `scenario`'s route from its first segment.
    pub fn new(scenario: &Scenario) -> Self {
        Self {
            waypoints: scenario.route.waypoints.clone(),
            next: 1,
            recovery: 0,
        }
    }

    /// Command toward the next waypoint (advanced within 0.6 m), 0.4 m/s.
    pub fn command(&mut self, gt: &GroundTruth) -> Action {
        if !gt.contacts.is_empty() && self.recovery == 0 {
            self.recovery = 10;
        }
        if self.recovery > 0 {
            self.recovery -= 1;
            return if self.recovery >= 5 {
                Action::new(0.0, 1.0)
            } else {
                Action::new(0.3, 0.0)
            };
        }
        let p = gt.robot_pose.translation.vector;
        let mut target = self.waypoints[self.next];
        if ((target[0] - p.x).powi(2) + (target[1] - p.y).powi(2)).sqrt() < 0.6 {
            self.next = (self.next + 1) % self.waypoints.len();
            target = self.waypoints[self.next];
        }
        let bearing = (target[1] - p.y).atan2(target[0] - p.x);
        let err = selfi_core::pose::wrap_angle(bearing - pose_theta(&gt.robot_pose));
        let v = if err.abs() < 0.6 { 0.4 } else { 0.0 };
        Action::new(v, (1.5 * err).clamp(-1.0, 1.0))
    }
}

/// Measure control steps per second of the simulator on `scenario` with
/// `camera` and at least `pedestrians` pedestrians, over `steps` steps after a
/// warm-up of `steps / 10`, single-threaded, the robot driving its route.
pub fn run_sim_benchmark(
    scenario: &Scenario,
    camera: CameraConfig,
    pedestrians: usize,
    steps: usize,
    seed: u64,
) -> Result<SimBenchReport, SimError> {
    let scenario = with_pedestrian_count(scenario, pedestrians);
    let config = SimConfig::default().with_camera(camera);
    let mut sim = Simulator::new(scenario.clone(), config)?;
    sim.reset(seed)?;
    let mut driver = RouteDriver::new(&scenario);
    let mut drive = |sim: &mut Simulator| -> Result<usize, SimError> {
        let command = driver.command(sim.truth());
        sim.step(command)?;
        Ok(sim.crowd().pedestrians().len())
    };
    for _ in 0..steps / 10 {
        drive(&mut sim)?;
    }
    sim.clear_timings();
    let mut in_scene = 0usize;
    let start = Instant::now();
    for _ in 0..steps {
        in_scene += drive(&mut sim)?;
    }
    let wall = start.elapsed().as_secs_f64();
    let t = *sim.timings();
    let n = steps.max(1) as f64;
    Ok(SimBenchReport {
        scenario: scenario.name.clone(),
        camera_size: camera.size,
        pedestrians: pedestrian_count(&scenario),
        mean_pedestrians_in_scene: in_scene as f64 / n,
        steps,
        seed,
        wall_seconds: wall,
        steps_per_second: if wall > 0.0 { steps as f64 / wall } else { 0.0 },
        mean_step_micros: 1e6 * wall / n,
        robot_fraction: t.fraction(t.robot),
        crowd_fraction: t.fraction(t.crowd),
        render_fraction: t.fraction(t.render),
        sensors_fraction: t.fraction(t.sensors),
    })
}
