//! Render camera frames of the render-benchmark interior to a PNG, to look
//! at what the policy sees: each row of the image is one frame, front half
//! on the left, back half on the right, magnified.
//!
//! Run: `cargo run -p selfi-sim --example render_png -- [H] [OUT.png] [SCENARIO]`
//! (defaults: `128`, `/tmp/render_check.png`, the benchmark interior; a
//! scenario name or file shows four views along its route instead).

use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::{CameraFrame, pose_from_xyt};
use selfi_sim::render::{CameraConfig, PanoramaRenderer, PedestrianAppearance};
use selfi_sim::scenario::{ObstacleSet, Scenario};
use selfi_sim::world::StaticWorld;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let size: usize = args.next().map_or(Ok(128), |s| s.parse())?;
    let out = args
        .next()
        .unwrap_or_else(|| "/tmp/render_check.png".into());
    let scenario: Scenario = match args.next() {
        Some(name) => Scenario::resolve(&name)?,
        None => toml::from_str(include_str!("../benches/render_scene.toml"))?,
    };
    let world = StaticWorld::build(&scenario, ObstacleSet::Train, 0);
    let (lo, hi) = world.bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pedestrians: Vec<_> = (0..20)
        .map(|_| PedestrianAppearance {
            position: Point2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y)),
            radius: 0.25,
            height: 1.7,
            color: [rng.random(), rng.random(), rng.random()],
        })
        .filter(|p| world.distance_to_static(p.position, 1.0) > p.radius)
        .collect();
    let poses = if scenario.name == "render_bench" {
        vec![
            pose_from_xyt(-3.0, -1.5, 0.0),
            pose_from_xyt(2.0, -1.5, 0.8),
            pose_from_xyt(-2.0, -2.2, -2.2),
            pose_from_xyt(0.0, 1.0, 3.1),
        ]
    } else {
        let route = &world.route;
        (0..4)
            .map(|k| {
                let i = k * (route.len() - 1) / 4;
                let d = route[i + 1] - route[i];
                pose_from_xyt(route[i].x, route[i].y, d.y.atan2(d.x))
            })
            .collect()
    };
    let config = CameraConfig {
        size,
        ..CameraConfig::cpu()
    };
    config.validate()?;
    let mut renderer = PanoramaRenderer::new(config);
    let mut frame = CameraFrame::black(size);
    let zoom = (512 / size).max(1);
    let gap = 4;
    let width = (2 * size * zoom + gap) as u32;
    let height = (poses.len() * (size * zoom + gap)) as u32;
    let mut img = image::RgbImage::from_pixel(width, height, image::Rgb([0, 0, 0]));
    for (i, pose) in poses.iter().enumerate() {
        renderer.render(&world, &pedestrians, pose, &mut frame);
        for half in 0..2 {
            for row in 0..size {
                for col in 0..size {
                    let rgb = [0, 1, 2].map(|k| frame.get(3 * half + k, row, col));
                    for dy in 0..zoom {
                        for dx in 0..zoom {
                            let x = half * (size * zoom + gap) + col * zoom + dx;
                            let y = i * (size * zoom + gap) + row * zoom + dy;
                            img.put_pixel(x as u32, y as u32, image::Rgb(rgb));
                        }
                    }
                }
            }
        }
    }
    img.save(&out)?;
    println!("wrote {out} ({size} px frames, {} views)", poses.len());
    Ok(())
}
