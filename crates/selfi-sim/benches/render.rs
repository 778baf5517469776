//! Camera render benchmark: one `6 x H x H` frame of a furnished interior
//! with 20 pedestrians, at H = 16, 64 and 128, plus the depth estimator.
//!
//! Run: `cargo bench -p selfi-sim --bench render`

use divan::Bencher;
use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::{CameraFrame, Pose2, pose_from_xyt};
use selfi_sim::render::{CameraConfig, PanoramaRenderer, PedestrianAppearance};
use selfi_sim::scenario::{ObstacleSet, Scenario};
use selfi_sim::sensors::{DepthEstimator, DepthEstimatorConfig, DepthSource};
use selfi_sim::world::StaticWorld;

fn main() {
    divan::main();
}

fn scene() -> (StaticWorld, Vec<PedestrianAppearance>, Vec<Pose2>) {
    let scenario: Scenario =
        toml::from_str(include_str!("render_scene.toml")).expect("bench scene parses");
    let world = StaticWorld::build(&scenario, ObstacleSet::Train, 0);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pedestrians = (0..20)
        .map(|_| PedestrianAppearance {
            position: Point2::new(rng.random_range(-9.0..9.0), rng.random_range(-6.5..6.5)),
            radius: 0.25,
            height: 1.7,
            color: [rng.random(), rng.random(), rng.random()],
        })
        .collect();
    let poses = (0..32)
        .map(|i| {
            let t = i as f32 / 32.0;
            pose_from_xyt(-3.0 + 6.0 * t, -1.5 + 0.5 * t, std::f32::consts::TAU * t)
        })
        .collect();
    (world, pedestrians, poses)
}

#[divan::bench(args = [16, 64, 128])]
fn render_frame(bencher: Bencher, size: usize) {
    let (world, pedestrians, poses) = scene();
    let mut renderer = PanoramaRenderer::new(CameraConfig {
        size,
        ..CameraConfig::cpu()
    });
    let mut frame = CameraFrame::black(size);
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % poses.len();
        renderer.render(&world, &pedestrians, &poses[i], &mut frame);
        divan::black_box(&frame);
    });
}

/// Poses along a built-in scenario's route (heading along it) and 20
/// pedestrians beside the route.
fn scenario_scene(name: &str) -> (StaticWorld, Vec<PedestrianAppearance>, Vec<Pose2>) {
    let scenario = Scenario::builtin(name).expect("built-in scenario");
    let world = StaticWorld::build(&scenario, ObstacleSet::Train, 0);
    let route = &world.route;
    let mut poses = Vec::new();
    for w in route.windows(2) {
        let d = w[1] - w[0];
        for k in 0..4 {
            let p = w[0] + d * (k as f32 / 4.0);
            poses.push(pose_from_xyt(p.x, p.y, d.y.atan2(d.x)));
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pedestrians = (0..20)
        .map(|i| {
            let p = route[i % route.len()];
            PedestrianAppearance {
                position: Point2::new(
                    p.x + rng.random_range(-1.5..1.5),
                    p.y + rng.random_range(-1.5..1.5),
                ),
                radius: 0.25,
                height: 1.7,
                color: [rng.random(), rng.random(), rng.random()],
            }
        })
        .collect();
    (world, pedestrians, poses)
}

/// H = 64 along the route of each built-in scenario.
#[divan::bench(args = ["env1", "env2", "env3"])]
fn render_scenario(bencher: Bencher, name: &str) {
    let (world, pedestrians, poses) = scenario_scene(name);
    let mut renderer = PanoramaRenderer::new(CameraConfig::cpu());
    let mut frame = CameraFrame::black(64);
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % poses.len();
        renderer.render(&world, &pedestrians, &poses[i], &mut frame);
        divan::black_box(&frame);
    });
}

#[divan::bench(args = ["live", "reconstruction"])]
fn depth_scan(bencher: Bencher, source: &str) {
    let (world, _, poses) = scene();
    let source = match source {
        "live" => DepthSource::Live,
        _ => DepthSource::Reconstruction,
    };
    let estimator = DepthEstimator::new(DepthEstimatorConfig::default());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % poses.len();
        divan::black_box(estimator.estimate(&world, &poses[i], source, &mut rng))
    });
}
