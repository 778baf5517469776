//! Gradients of every term of `J_sacson` with respect to `tau`, by autodiff,
//! against central finite differences (SPEC S6: "Test gradients against
//! finite differences").
//!
//! The backend computes in f32, so the check uses a step `h = 5e-3` (rad/s,
//! m/s) and a mixed tolerance `|g - fd| <= 1e-3 + 1e-2 |fd|`. The scene puts
//! every hinge in its active region (an obstacle point and a pedestrian
//! inside the footprint / intimate distance of the plan) so that no term is
//! trivially zero.

use burn::module::Module;
use burn::nn::LinearConfig;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_learn::objective::{
    ObjectiveInputs, ObjectiveSample, SacsonObjective, SacsonObjectiveConfig, SacsonTerms,
};
use selfi_learn::pednet::{PedNet, PedNetConfig};
use selfi_learn::{cpu_device, cpu_training_device, reseed};

const STEP: f32 = 5e-3;
const ABS_TOL: f32 = 1e-3;
const REL_TOL: f32 = 1e-2;

/// Two states: obstacle points and a pedestrian on or near each plan.
fn samples() -> Vec<ObjectiveSample> {
    let robot_past: [[f32; 3]; 8] = std::array::from_fn(|k| [-0.12 * (7 - k) as f32, 0.0, 0.0]);
    vec![
        ObjectiveSample {
            goal_pose: [1.2, 0.3, 0.4],
            point_cloud: vec![[0.55, 0.1], [0.9, -0.25], [3.0, 3.0]],
            pedestrians: vec![
                std::array::from_fn(|k| [1.0, -1.6 + 0.15 * k as f32]),
                std::array::from_fn(|k| [4.0 - 0.1 * k as f32, 2.0]),
            ],
            robot_past,
            prev_action: [0.3, 0.1],
        },
        ObjectiveSample {
            goal_pose: [0.8, -0.6, -0.8],
            point_cloud: vec![[0.4, -0.35]],
            pedestrians: vec![std::array::from_fn(|k| [0.9 - 0.05 * k as f32, -0.2])],
            robot_past,
            prev_action: [0.0, 0.0],
        },
    ]
}

fn plan(seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..2 * 8)
        .flat_map(|_| [rng.random_range(0.15..0.45), rng.random_range(-0.9..0.9)])
        .collect()
}

fn tau_on(values: &[f32], device: &Device) -> Tensor<3> {
    Tensor::from_data(TensorData::new(values.to_vec(), [2, 8, 2]), device)
}

type Term = fn(&SacsonTerms) -> Tensor<1>;

const TERMS: [(&str, Term); 5] = [
    ("pose", |t| t.pose.clone()),
    ("geometry", |t| t.geometry.clone()),
    ("pedestrian", |t| t.pedestrian.clone()),
    ("regularization", |t| t.regularization.clone()),
    ("total", |t| t.total.clone()),
];

fn scalar(
    objective: &SacsonObjective,
    tau: &[f32],
    inputs: &ObjectiveInputs,
    pednet: &PedNet,
    term: Term,
    device: &Device,
) -> f32 {
    let terms = objective
        .evaluate(tau_on(tau, device), inputs, Some(pednet))
        .unwrap();
    term(&terms).sum().into_scalar::<f32>()
}

/// Worst absolute error and worst error relative to the mixed tolerance.
fn check_term(name: &str, term: Term, pednet: &PedNet) -> (f32, f32) {
    let objective = SacsonObjective::new(SacsonObjectiveConfig::default()).unwrap();
    let plain = cpu_device();
    let ad = cpu_training_device();
    let values = plan(3);
    let inputs_plain = ObjectiveInputs::from_samples(&samples(), &plain).unwrap();
    let inputs_ad = ObjectiveInputs::from_samples(&samples(), &ad).unwrap();

    let tau = tau_on(&values, &ad).require_grad();
    let terms = objective
        .evaluate(tau.clone(), &inputs_ad, Some(pednet))
        .unwrap();
    let value = term(&terms).sum();
    let value_f = value.clone().into_scalar::<f32>();
    assert!(
        value_f < 0.0,
        "{name}: the scene must activate the term, got {value_f}"
    );
    let grads = value.backward();
    let grad = tau
        .grad(&grads)
        .expect("tau has a gradient")
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();

    let mut worst_abs = 0.0f32;
    let mut worst_ratio = 0.0f32;
    for i in 0..values.len() {
        let mut plus = values.clone();
        let mut minus = values.clone();
        plus[i] += STEP;
        minus[i] -= STEP;
        let fd = (scalar(&objective, &plus, &inputs_plain, pednet, term, &plain)
            - scalar(&objective, &minus, &inputs_plain, pednet, term, &plain))
            / (2.0 * STEP);
        let err = (grad[i] - fd).abs();
        worst_abs = worst_abs.max(err);
        worst_ratio = worst_ratio.max(err / (ABS_TOL + REL_TOL * fd.abs()));
        assert!(
            err <= ABS_TOL + REL_TOL * fd.abs(),
            "{name}: d/dtau[{i}] autodiff {} vs finite difference {fd}",
            grad[i]
        );
    }
    println!(
        "{name}: J = {value_f:.5}, max |autodiff - fd| = {worst_abs:.2e}, max error / tolerance = {worst_ratio:.3}"
    );
    (worst_abs, worst_ratio)
}

#[test]
fn every_term_matches_finite_differences() {
    // A random (untrained) PedNet is as good as a trained one for checking
    // gradients; its weights are plain (frozen) tensors.
    let pednet = PedNetConfig::default().init(&cpu_device(), 17).unwrap();
    for (name, term) in TERMS {
        check_term(name, term, &pednet);
    }
}

#[test]
fn gradients_flow_through_a_frozen_autodiff_pednet() {
    // A PedNet that lives on the training device but is frozen.
    let pednet = PedNetConfig::default()
        .init(&cpu_training_device(), 17)
        .unwrap()
        .no_grad();
    let (_, ratio) = check_term("pedestrian (autodiff PedNet)", TERMS[2].1, &pednet);
    assert!(ratio <= 1.0);
}

#[test]
fn gradients_reach_the_parameters_of_an_actor() {
    // A one-layer "actor": feature -> tau, tanh-bounded like the real one.
    let ad = cpu_training_device();
    let layer = reseed(LinearConfig::new(4, 16).init(&ad), 5);
    let features = Tensor::<2>::from_data(
        TensorData::new(vec![0.5f32, -0.2, 0.1, 0.9, -0.4, 0.3, 0.8, -0.7], [2, 4]),
        &ad,
    );
    let raw = layer.forward(features).tanh().reshape([2, 8, 2]);
    let v = raw.clone().narrow(2, 0, 1).add_scalar(1.0).mul_scalar(0.25);
    let omega = raw.narrow(2, 1, 1);
    let tau = Tensor::cat(vec![v, omega], 2);
    let pednet = PedNetConfig::default().init(&cpu_device(), 1).unwrap();
    let inputs = ObjectiveInputs::from_samples(&samples(), &ad).unwrap();
    let objective = SacsonObjective::new(SacsonObjectiveConfig::default()).unwrap();
    let j = objective.evaluate(tau, &inputs, Some(&pednet)).unwrap();
    let loss = j.total.mean().neg();
    let grads = loss.backward();
    let weight_grad = layer
        .weight
        .val()
        .grad(&grads)
        .expect("the actor's weight has a gradient")
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    assert!(weight_grad.iter().all(|g| g.is_finite()));
    assert!(
        weight_grad.iter().any(|g| g.abs() > 1e-4),
        "{weight_grad:?}"
    );
    assert_eq!(layer.num_params(), 4 * 16 + 16);
}
