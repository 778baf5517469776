//! One simulator control step (10 physics sub-steps, 20 pedestrians, all
//! sensors, rendering on) at `H = 64` and `H = 128`, and without rendering.
//!
//! Run: `cargo bench -p selfi-sim --bench sim_step`
//! (results in `docs/benchmarks.md`; the same numbers with a time breakdown
//! come from `selfi bench-sim`, i.e. `selfi_sim::sim_bench::run_sim_benchmark`).

use divan::Bencher;
use selfi_core::Robot;
use selfi_sim::render::CameraConfig;
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_bench::{RouteDriver, with_pedestrian_count};
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;

fn main() {
    divan::main();
}

const PEDESTRIANS: usize = 20;

/// A simulator on `env1` with at least 20 pedestrians, warmed up 60 steps
/// (20 s) so that the crowd has spawned.
fn warm_simulator(config: SimConfig) -> (Simulator, RouteDriver) {
    let scenario = with_pedestrian_count(&Scenario::builtin("env1").unwrap(), PEDESTRIANS);
    let mut driver = RouteDriver::new(&scenario);
    let mut sim = Simulator::new(scenario, config).unwrap();
    sim.reset(0).unwrap();
    for _ in 0..60 {
        let a = driver.command(sim.truth());
        sim.step(a).unwrap();
    }
    (sim, driver)
}

fn bench_step(bencher: Bencher, config: SimConfig) {
    let (mut sim, mut driver) = warm_simulator(config);
    bencher.bench_local(|| {
        let a = driver.command(sim.truth());
        divan::black_box(sim.step(a).unwrap());
    });
}

#[divan::bench(args = [64, 128])]
fn step_with_render(bencher: Bencher, h: usize) {
    let camera = CameraConfig {
        size: h,
        ..CameraConfig::cpu()
    };
    bench_step(bencher, SimConfig::default().with_camera(camera));
}

#[divan::bench]
fn step_without_render(bencher: Bencher) {
    bench_step(bencher, SimConfig::default().with_render(false));
}
