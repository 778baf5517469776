//! `selfi render`: the map of a scenario (SVG and PNG) and what the robot
//! sees (camera PNGs) at points along its route.

use std::path::Path;

use anyhow::{Context, Result};
use selfi_core::{Robot, pose_from_xyt};
use selfi_eval::figures::{
    CameraPngOptions, TrajectoryFigureConfig, save_camera_png_with, trajectory_svg,
};
use selfi_eval::route_progress::RoutePolyline;
use selfi_eval::trajectory_log::{LogKind, PoseRecord};
use selfi_eval::world_map::{floor_plan_image, map_drawing};
use selfi_eval::{EvalConfig, TrajectoryHeader, atomic_write};
use selfi_sim::scenario::Scenario;
use selfi_sim::simulator::Simulator;

use crate::cli::RenderArgs;

/// Write `map.svg`, `map.png`, `camera_front.png` (route start) and
/// `camera_NN.png` at four points along the route into `out`.
pub fn write_views(config: &EvalConfig, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let scenario = Scenario::resolve(&config.scenario)?;
    let mut sim = Simulator::new(scenario.clone(), config.sim.clone())?;
    sim.reset(config.seed)?;
    let world = sim.world();
    let drawing = map_drawing(&scenario, world);
    let header = TrajectoryHeader::new(
        LogKind::Robot,
        scenario.name.clone(),
        String::new(),
        config.sim.obstacle_set,
        config.seed,
        "none",
    )
    .with_start_pose(PoseRecord::from(&sim.truth().robot_pose))
    .with_route(world.route.clone());
    let fig = TrajectoryFigureConfig {
        title: Some(format!(
            "{} — {} obstacles",
            scenario.name, config.sim.obstacle_set
        )),
        draw_pedestrians: false,
        ..TrajectoryFigureConfig::default()
    };
    let svg = trajectory_svg(&drawing, &header, &[], &fig)?;
    if !out.join("map.svg").exists() {
        atomic_write(out.join("map.svg"), svg.as_bytes())?;
    }
    let png = floor_plan_image(world, 20.0);
    let mut bytes = Vec::new();
    png.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .context("encode map.png")?;
    atomic_write(out.join("map.png"), &bytes)?;

    let options = CameraPngOptions {
        scale: (256 / config.sim.camera.size.max(1)).max(1) as u32,
        ..CameraPngOptions::default()
    };
    let route = RoutePolyline::new(world.route.clone());
    for k in 0..5 {
        let s = route.length() * k as f32 / 5.0;
        let p = route.point_at(s);
        let q = route.point_at(s + 0.5);
        let pose = pose_from_xyt(p.x, p.y, (q.y - p.y).atan2(q.x - p.x));
        let frame = sim
            .render_at(&pose)
            .context("the simulator renders views")?;
        let name = if k == 0 {
            "camera_front.png".to_string()
        } else {
            format!("camera_{k:02}.png")
        };
        save_camera_png_with(&frame, out.join(name), &options)?;
    }
    Ok(())
}

/// `selfi render`.
pub fn run(args: RenderArgs) -> Result<()> {
    let mut config = EvalConfig::default();
    super::eval::apply_run_args(&mut config, &args.run)?;
    write_views(&config, &args.out)?;
    println!(
        "wrote {0}/map.svg, {0}/map.png and camera_*.png (panoramas along the route, straight ahead in the middle)",
        args.out.display()
    );
    Ok(())
}
