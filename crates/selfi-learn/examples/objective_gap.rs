//! Diagnostic: how far a policy's plans are from the optimum of `J_sacson`
//! on dataset states, term by term.
//!
//! ```text
//! cargo run --release -p selfi-learn --example objective_gap -- \
//!     POLICY.safetensors PEDNET.safetensors DATA_DIR [BATCHES [ITERS [V,OMEGA]]]
//! ```
//!
//! With `V,OMEGA`, every sample's previous action (actor input and `r^reg`)
//! is replaced by that action. The printed mean first action of each plan
//! then shows how much the policy follows its previous action against how
//! much `J` itself asks for it (through the smoothness term).
//!
//! For hindsight batches drawn as in pre-training, three plans are scored:
//!
//! - `policy`: the policy's plan `tau` (eval-mode batch norm);
//! - `straight`: constant `(v_max / 2, 0)`, a plan that ignores the images;
//! - `oracle`: `tau` optimised directly on each sample's `J` by projected
//!   gradient ascent from the policy's plan (`ITERS` steps, default 300). It
//!   knows the goal pose, the cloud and the tracks, which the policy only
//!   sees through images, so `oracle - policy` is what a perfect encoder
//!   could still gain and `oracle` itself is the floor the horizon sets.
//!
//! The pose term is also split by the hindsight goal's distance.

use std::path::PathBuf;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use selfi_learn::objective::{SacsonObjective, SacsonObjectiveConfig};
use selfi_learn::pretrain::{
    DeviceBatch, HindsightConfig, HindsightSampler, LoadedDataset, host_batch, load_pednet,
    step_rng,
};
use selfi_learn::{Policy, cpu_device, cpu_training_device};

const BATCH: usize = 32;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        return Err("usage: objective_gap POLICY PEDNET DATA_DIR [BATCHES [ITERS]]".into());
    }
    let batches: u64 = args.get(4).map(|s| s.parse()).transpose()?.unwrap_or(8);
    let iters: usize = args.get(5).map(|s| s.parse()).transpose()?.unwrap_or(300);
    let prev_override: Option<[f32; 2]> = args
        .get(6)
        .map(|s| -> Result<[f32; 2], Box<dyn std::error::Error>> {
            let (v, w) = s.split_once(',').ok_or("previous action must be V,OMEGA")?;
            Ok([v.parse()?, w.parse()?])
        })
        .transpose()?;
    let device = cpu_device();
    let train_device = cpu_training_device();
    let (policy, config) = Policy::load(&PathBuf::from(&args[1]), &device)?;
    let policy = policy.valid();
    let (pednet, _) = load_pednet(&PathBuf::from(&args[2]), &device)?;
    let (pednet_ad, _) = load_pednet(&PathBuf::from(&args[2]), &train_device)?;
    let data = LoadedDataset::load(&PathBuf::from(&args[3]))?;
    let sampler = HindsightSampler::new(&data, HindsightConfig::default(), false)?;
    let objective = SacsonObjective::new(SacsonObjectiveConfig::default())?;
    let bounds = config.actor.bounds;
    let names = ["policy", "straight", "oracle"];
    // [plan][pose, geom, ped, reg, J]
    let mut sums = [[0.0f64; 5]; 3];
    // Pose term by goal distance bin (< 1, 1-2, 2-3, >= 3 m): [plan][bin] (sum, n).
    let mut by_dist = [[(0.0f64, 0usize); 4]; 3];
    // Mean first action (v, omega) of each plan.
    let mut first = [[0.0f64; 2]; 3];
    for b in 0..batches {
        let mut rng = step_rng(12345, b);
        let picks = sampler.draw(&mut rng, BATCH);
        let mut host = host_batch(&data, &picks, config.input_size(), false);
        if let Some(a) = prev_override {
            for (i, sample) in host.objective.iter_mut().enumerate() {
                sample.prev_action = a;
                host.prev_action[2 * i] = a[0];
                host.prev_action[2 * i + 1] = a[1];
            }
        }
        let inputs = DeviceBatch::new(&host, 0.5, &device)?;
        let objective_inputs = DeviceBatch::objective_inputs(&host, &device)?;
        let tau = policy.forward(inputs.images, inputs.prev_action, inputs.robot_radius);
        let dims = tau.dims();
        let policy_plan: Vec<f32> = tau.into_data().try_to_vec()?;
        let straight: Vec<f32> = policy_plan
            .chunks_exact(2)
            .flat_map(|_| [0.5 * bounds.v_max, 0.0])
            .collect();
        let ad_inputs = DeviceBatch::objective_inputs(&host, &train_device)?;
        let mut oracle = policy_plan.clone();
        let mut m = vec![0.0f32; oracle.len()];
        let mut v = vec![0.0f32; oracle.len()];
        for it in 1..=iters {
            let t = Tensor::<3>::from_data(TensorData::new(oracle.clone(), dims), &train_device)
                .require_grad();
            let j = objective.evaluate(t.clone(), &ad_inputs, Some(&pednet_ad))?;
            let grads = j.total.sum().backward();
            let g: Vec<f32> = t.grad(&grads).ok_or("no gradient")?.try_into_vec_as()?;
            // Adam ascent, lr 0.02, projected on the action bounds.
            let (b1, b2) = (0.9f32, 0.999f32);
            for i in 0..oracle.len() {
                m[i] = b1 * m[i] + (1.0 - b1) * g[i];
                v[i] = b2 * v[i] + (1.0 - b2) * g[i] * g[i];
                let mh = m[i] / (1.0 - b1.powi(it as i32));
                let vh = v[i] / (1.0 - b2.powi(it as i32));
                oracle[i] += 0.02 * mh / (vh.sqrt() + 1e-8);
            }
            for a in oracle.chunks_exact_mut(2) {
                a[0] = a[0].clamp(bounds.v_min, bounds.v_max);
                a[1] = a[1].clamp(-bounds.omega_max, bounds.omega_max);
            }
        }
        for (k, plan) in [&policy_plan, &straight, &oracle].into_iter().enumerate() {
            let steps = dims[1];
            for a in plan.chunks_exact(2 * steps) {
                first[k][0] += f64::from(a[0]) / (BATCH as f64 * batches as f64);
                first[k][1] += f64::from(a[1]) / (BATCH as f64 * batches as f64);
            }
            let t = Tensor::<3>::from_data(TensorData::new(plan.clone(), dims), &device);
            let terms = objective.evaluate(t, &objective_inputs, Some(&pednet))?;
            let pose: Vec<f32> = terms.pose.clone().into_data().try_to_vec()?;
            let mean = |t: Tensor<1>| f64::from(t.mean().into_scalar::<f32>());
            let row = [
                mean(terms.pose),
                mean(terms.geometry),
                mean(terms.pedestrian),
                mean(terms.regularization),
                mean(terms.total),
            ];
            for (acc, v) in sums[k].iter_mut().zip(row) {
                *acc += v;
            }
            for (sample, p) in host.objective.iter().zip(pose) {
                let d = f64::from(sample.goal_pose[0].hypot(sample.goal_pose[1]));
                let bin = (d as usize).min(3);
                by_dist[k][bin].0 += f64::from(p);
                by_dist[k][bin].1 += 1;
            }
        }
    }
    println!("{batches} batches of {BATCH}, oracle {iters} Adam steps");
    println!("plan       pose     geom     ped      reg      J");
    for (name, row) in names.iter().zip(&sums) {
        let r: Vec<String> = row
            .iter()
            .map(|v| format!("{:8.3}", v / batches as f64))
            .collect();
        println!("{name:8} {}", r.join(" "));
    }
    for (name, a) in names.iter().zip(&first) {
        println!(
            "{name:8} mean first action v {:.3} m/s, omega {:+.3} rad/s",
            a[0], a[1]
        );
    }
    println!("pose term by goal distance   <1 m     1-2 m    2-3 m    >=3 m");
    for (name, bins) in names.iter().zip(&by_dist) {
        let r: Vec<String> = bins
            .iter()
            .map(|(s, n)| {
                if *n == 0 {
                    "     -  ".to_string()
                } else {
                    format!("{:8.3}", s / *n as f64)
                }
            })
            .collect();
        println!("{name:28} {}", r.join(" "));
    }
    let counts: Vec<String> = by_dist[0].iter().map(|(_, n)| n.to_string()).collect();
    println!("{:28} {}", "samples", counts.join(" "));
    Ok(())
}
