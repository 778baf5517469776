//! Robot–pedestrian contacts per lap and the closest approach, for a robot
//! that drives its route blind to pedestrians (the pure-pursuit
//! [`RouteDriver`] of the simulator benchmark, 0.4 m/s).
//!
//! ```text
//! cargo run --release -p selfi-sim --example crowd_contacts -- [scenario] [laps] [seeds...]
//! ```
//!
//! Defaults: `env1`, 3 laps, seeds 0 1 2. A contact is counted once per
//! rising edge of `ContactKind::Pedestrian` in the ground truth (as
//! `selfi-eval` counts CP); the closest approach is the smallest centre
//! distance to any pedestrian (contact at 0.55 m).

use selfi_core::{ContactKind, Robot};
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_bench::RouteDriver;
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;

/// Give up on a lap after this many control steps (10 min of robot time).
const MAX_STEPS_PER_LAP: usize = 1800;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("env1", String::as_str);
    let laps: usize = args.get(1).map_or(Ok(3), |s| s.parse())?;
    let seeds: Vec<u64> = if args.len() > 2 {
        args[2..]
            .iter()
            .map(|s| s.parse())
            .collect::<Result<_, _>>()?
    } else {
        vec![0, 1, 2]
    };
    let scenario = Scenario::builtin(name).ok_or("unknown scenario")?;
    let start = scenario.route.waypoints[0];
    println!("| seed | laps | CP | CP/lap | closest (m) | steps |");
    println!("|---|---|---|---|---|---|");
    let (mut total_cp, mut total_laps, mut closest_all) = (0usize, 0usize, f32::INFINITY);
    for &seed in &seeds {
        let mut sim = Simulator::new(scenario.clone(), SimConfig::tiny().with_render(false))?;
        sim.reset(seed)?;
        let mut driver = RouteDriver::new(&scenario);
        let (mut cp, mut done, mut steps) = (0usize, 0usize, 0usize);
        let mut touching = false;
        let mut left_start = false;
        let mut closest = f32::INFINITY;
        while done < laps && steps < MAX_STEPS_PER_LAP * laps {
            let command = driver.command(sim.truth());
            sim.step(command)?;
            steps += 1;
            let gt = sim.truth();
            let now = gt.contacts.contains(&ContactKind::Pedestrian);
            cp += usize::from(now && !touching);
            touching = now;
            if let Some(d) = gt.nearest_pedestrian {
                closest = closest.min(d);
            }
            let p = gt.robot_pose.translation.vector;
            let from_start = ((p.x - start[0]).powi(2) + (p.y - start[1]).powi(2)).sqrt();
            if from_start > 3.0 {
                left_start = true;
            } else if left_start && from_start < 0.6 {
                left_start = false;
                done += 1;
            }
        }
        println!(
            "| {seed} | {done} | {cp} | {:.2} | {closest:.3} | {steps} |",
            cp as f32 / done.max(1) as f32
        );
        total_cp += cp;
        total_laps += done;
        closest_all = closest_all.min(closest);
    }
    println!(
        "| all | {total_laps} | {total_cp} | {:.2} | {closest_all:.3} | |",
        total_cp as f32 / total_laps.max(1) as f32
    );
    Ok(())
}
