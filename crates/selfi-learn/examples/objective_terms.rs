//! Diagnostic: how each term of `J_sacson` responds to the speed of a
//! policy's own plans on dataset states.
//!
//! ```text
//! cargo run --release -p selfi-learn --example objective_terms -- \
//!     POLICY.safetensors PEDNET.safetensors DATA_DIR [BATCHES [PREV_V]]
//! ```
//!
//! With `PREV_V`, every sample's previous action is replaced by `(PREV_V, 0)`
//! (actor input and `r^reg`), e.g. `0` for the state after a stop.
//!
//! For hindsight batches drawn as in pre-training, the policy's plan `tau`
//! has its linear velocities scaled by `s` in {0, 0.5, 1, 1.5} (clamped to
//! the bounds); the mean of each weighted term of J is printed per scale. A
//! term that grows less negative as `s` falls pushes the policy to slow down.

use std::path::PathBuf;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use selfi_learn::objective::{SacsonObjective, SacsonObjectiveConfig};
use selfi_learn::pretrain::{
    DeviceBatch, HindsightConfig, HindsightSampler, LoadedDataset, host_batch, load_pednet,
    step_rng,
};
use selfi_learn::{Policy, cpu_device};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        return Err("usage: objective_terms POLICY PEDNET DATA_DIR [BATCHES [PREV_V]]".into());
    }
    let batches: u64 = args.get(4).map(|s| s.parse()).transpose()?.unwrap_or(8);
    // Optional 5th argument: replace every previous action by (v, 0).
    let prev_v: Option<f32> = args.get(5).map(|s| s.parse()).transpose()?;
    let device = cpu_device();
    let (policy, config) = Policy::load(&PathBuf::from(&args[1]), &device)?;
    let policy = policy.valid();
    let (pednet, _) = load_pednet(&PathBuf::from(&args[2]), &device)?;
    let data = LoadedDataset::load(&PathBuf::from(&args[3]))?;
    let sampler = HindsightSampler::new(&data, HindsightConfig::default(), false)?;
    let objective = SacsonObjective::new(SacsonObjectiveConfig::default())?;
    let bounds = config.actor.bounds;
    let scales = [0.0f32, 0.5, 1.0, 1.5];
    let mut sums = vec![[0.0f64; 5]; scales.len()];
    let mut mean_v = 0.0f64;
    for b in 0..batches {
        let mut rng = step_rng(12345, b);
        let picks = sampler.draw(&mut rng, 32);
        let mut host = host_batch(&data, &picks, config.input_size(), false);
        if let Some(v) = prev_v {
            // Counterfactual previous action (v, 0), e.g. 0 as after a stop.
            for (i, sample) in host.objective.iter_mut().enumerate() {
                sample.prev_action = [v, 0.0];
                host.prev_action[2 * i] = v;
                host.prev_action[2 * i + 1] = 0.0;
            }
        }
        let inputs = DeviceBatch::new(&host, 0.5, &device)?;
        let objective_inputs = DeviceBatch::objective_inputs(&host, &device)?;
        let tau = policy.forward(inputs.images, inputs.prev_action, inputs.robot_radius);
        let values: Vec<f32> = tau.clone().into_data().try_to_vec()?;
        mean_v += values.iter().step_by(2).map(|v| f64::from(*v)).sum::<f64>()
            / (values.len() / 2) as f64;
        for (i, s) in scales.iter().enumerate() {
            let scaled: Vec<f32> = values
                .chunks_exact(2)
                .flat_map(|a| [(a[0] * s).clamp(bounds.v_min, bounds.v_max), a[1]])
                .collect();
            let tau_s = Tensor::<3>::from_data(TensorData::new(scaled, tau.dims()), &device);
            let terms = objective.evaluate(tau_s, &objective_inputs, Some(&pednet))?;
            let m = |t: Tensor<1>| f64::from(t.mean().into_scalar::<f32>());
            let row = [
                m(terms.pose),
                m(terms.geometry),
                m(terms.pedestrian),
                m(terms.regularization),
                m(terms.total),
            ];
            for (acc, v) in sums[i].iter_mut().zip(row) {
                *acc += v;
            }
        }
    }
    println!(
        "policy mean planned v = {:.3} m/s over {batches} batches of 32",
        mean_v / batches as f64
    );
    println!("scale   pose     geom     ped      reg      J");
    for (s, row) in scales.iter().zip(&sums) {
        let r: Vec<String> = row
            .iter()
            .map(|v| format!("{:8.3}", v / batches as f64))
            .collect();
        println!("{s:5.1} {}", r.join(" "));
    }
    Ok(())
}
