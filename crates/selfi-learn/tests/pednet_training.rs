//! PedNet learns how pedestrians react to the robot's plan (SPEC S6.3).
//!
//! Synthetic interactions: pedestrians walk at constant velocity (with small
//! detection noise) and, within 2 m of where the robot *will be* at each
//! step, are pushed away from it — a reaction to the robot's future that a
//! constant-velocity predictor cannot know and PedNet, which sees the robot's
//! planned poses, can learn.

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::constants::CONTROL_DT;
use selfi_core::{Action, Pose2, pose_theta};
use selfi_learn::cpu_device;
use selfi_learn::objective::{
    ObjectiveError, ObjectiveInputs, ObjectiveSample, SacsonObjective, SacsonObjectiveConfig,
};
use selfi_learn::pednet_training::{
    PedNetSample, PedNetTrainingConfig, train_pednet, train_pednet_with_dropout,
};
use selfi_nav::UnicycleModel;

/// Radius within which pedestrians react to the robot's future position (m).
const REACTION_RADIUS: f32 = 2.0;
/// Peak speed of the reaction, at zero distance (m/s).
const REACTION_SPEED: f32 = 1.2;

fn synthetic_sample(rng: &mut ChaCha8Rng, episode: u64) -> PedNetSample {
    let dt = CONTROL_DT;
    // Robot: straight past at v0, a constant-command future.
    let v0: f32 = rng.random_range(0.0..0.5);
    let robot_past: [[f32; 3]; 8] = std::array::from_fn(|k| [-v0 * dt * (7 - k) as f32, 0.0, 0.0]);
    let command = Action::new(rng.random_range(0.0..0.5), rng.random_range(-0.8..0.8));
    let future_poses: [Pose2; 8] = UnicycleModel::default().primitive(command);
    let robot_future = future_poses.map(|p| [p.translation.x, p.translation.y, pose_theta(&p)]);
    // Pedestrian: half start close to a random point of the robot's path.
    let anchor = if rng.random_bool(0.6) {
        let r = robot_future[rng.random_range(0..8)];
        Vector2::new(
            r[0] + rng.random_range(-1.8..1.8),
            r[1] + rng.random_range(-1.8..1.8),
        )
    } else {
        Vector2::new(rng.random_range(-2.0..6.0), rng.random_range(-4.0..4.0))
    };
    let heading: f32 = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
    let speed: f32 = rng.random_range(0.5..1.3);
    let u = Vector2::new(heading.cos(), heading.sin()) * speed;
    let noise = |rng: &mut ChaCha8Rng| {
        Vector2::new(rng.random_range(-0.02..0.02), rng.random_range(-0.02..0.02))
    };
    let ped_past: [[f32; 2]; 8] = std::array::from_fn(|k| {
        let p = anchor - u * (dt * (7 - k) as f32) + noise(rng);
        [p.x, p.y]
    });
    let mut q = anchor;
    let ped_future: [[f32; 2]; 8] = std::array::from_fn(|j| {
        let r = Vector2::new(robot_future[j][0], robot_future[j][1]);
        let away = q - r;
        let d = away.norm().max(1e-3);
        let push = away / d * (REACTION_SPEED * (1.0 - d / REACTION_RADIUS).max(0.0));
        let mut vel = u + push;
        if vel.norm() > 1.5 {
            vel *= 1.5 / vel.norm();
        }
        q += vel * dt;
        [q.x, q.y]
    });
    PedNetSample {
        episode,
        ped_past,
        ped_past_valid: [true; 8],
        robot_past,
        robot_future,
        robot_removed: false,
        ped_future,
        near_robot: false,
    }
    .with_near_flag()
}

fn synthetic(n: usize, seed: u64) -> Vec<PedNetSample> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| synthetic_sample(&mut rng, (i / 25) as u64))
        .collect()
}

#[test]
fn pednet_learns_the_reaction_and_beats_constant_velocity_near_the_robot() {
    let samples = synthetic(8000, 1);
    let config = PedNetTrainingConfig {
        steps: 1500,
        seed: 3,
        ..PedNetTrainingConfig::default()
    };
    let device = cpu_device();
    // 25 % of the training samples also seen with the robot removed, as
    // `selfi pretrain --method pednet` trains it.
    let (net, report) = train_pednet_with_dropout(&samples, &config, 0.25, &device).unwrap();
    let head: f32 = report.losses[..50].iter().sum::<f32>() / 50.0;
    let tail: f32 = report.losses[report.losses.len() - 50..]
        .iter()
        .sum::<f32>()
        / 50.0;
    let v = report.validation;
    println!(
        "PedNet synthetic: loss {head:.4} -> {tail:.4} m^2; held-out {} samples ({} near)\n\
         all:  PedNet ADE {:.3} FDE {:.3} | constant velocity ADE {:.3} FDE {:.3}\n\
         near: PedNet ADE {:.3} FDE {:.3} | constant velocity ADE {:.3} FDE {:.3}",
        v.pednet.count,
        v.pednet_near.count,
        v.pednet.ade,
        v.pednet.fde,
        v.constant_velocity.ade,
        v.constant_velocity.fde,
        v.pednet_near.ade,
        v.pednet_near.fde,
        v.constant_velocity_near.ade,
        v.constant_velocity_near.fde,
    );
    assert!(tail < 0.2 * head, "loss {head} -> {tail}");
    assert!(report.validation_samples > 1000 && v.pednet_near.count > 300);
    assert!(v.pednet_near.ade < v.constant_velocity_near.ade, "{v:?}");
    assert!(v.pednet_near.fde < v.constant_velocity_near.fde, "{v:?}");

    // The counterfactual term with the trained model: a plan that drives
    // into a pedestrian's way perturbs it; the same pedestrian far away is
    // left alone.
    let objective = SacsonObjective::new(SacsonObjectiveConfig {
        pedestrian_weight: 1.0,
        pedestrian: selfi_learn::objective::PedestrianRewardConfig {
            intrusion_weight: 0.0,
            ..Default::default()
        },
        ..SacsonObjectiveConfig::default()
    })
    .unwrap();
    // Walking +y at 0.6 m/s, 1.6 m ahead: the plan (straight at 0.5 m/s)
    // ends 0.3 m from its path. The same walk 4 m further left meets nobody.
    let walk =
        |x: f32, y0: f32| -> [[f32; 2]; 8] { std::array::from_fn(|k| [x, y0 + 0.2 * k as f32]) };
    let crossing = walk(1.6, -2.9);
    let far = walk(1.6, 1.1);
    let state = |track| ObjectiveSample {
        goal_pose: [1.3, 0.0, 0.0],
        pedestrians: vec![track],
        robot_past: [[0.0; 3]; 8],
        ..ObjectiveSample::default()
    };
    let inputs = ObjectiveInputs::from_samples(&[state(crossing), state(far)], &device).unwrap();
    let plan: Vec<f32> = [0.5f32, 0.0].repeat(16);
    let tau = burn::tensor::Tensor::<3>::from_data(
        burn::tensor::TensorData::new(plan, [2, 8, 2]),
        &device,
    );
    let j = objective.evaluate(tau, &inputs, Some(&net)).unwrap();
    let ped = j.pedestrian.try_into_vec_as::<f32>().unwrap();
    println!(
        "counterfactual perturbation: crossing {:.4}, far {:.6}",
        ped[0], ped[1]
    );
    assert!(ped[0] < -0.05, "{ped:?}");
    assert!(ped[1].abs() < 0.2 * ped[0].abs(), "{ped:?}");
}

#[test]
fn training_is_deterministic_and_validates_its_inputs() {
    let samples = synthetic(600, 2);
    let config = PedNetTrainingConfig {
        steps: 20,
        batch_size: 32,
        ..PedNetTrainingConfig::default()
    };
    let device = cpu_device();
    let (_, a) = train_pednet(&samples, &config, &device).unwrap();
    let (_, b) = train_pednet(&samples, &config, &device).unwrap();
    assert_eq!(a.losses, b.losses);
    assert_eq!(a.validation, b.validation);
    // One episode cannot be split.
    let one_episode: Vec<PedNetSample> = samples
        .iter()
        .map(|s| PedNetSample { episode: 0, ..*s })
        .collect();
    assert!(train_pednet(&one_episode, &config, &device).is_err());
    let mut bad = samples.clone();
    bad[7].ped_future[3][1] = f32::NAN;
    assert!(matches!(
        train_pednet(&bad, &config, &device),
        Err(ObjectiveError::NonFiniteSample {
            index: 7,
            what: "ped_future"
        })
    ));
}
