//! Behaviour of `J_sacson` on scenes whose values can be worked out by hand.

use burn::nn::{Initializer, LinearConfig};
use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::Action;
use selfi_learn::objective::{
    ObjectiveError, ObjectiveInputs, ObjectiveSample, SacsonObjective, SacsonObjectiveConfig,
};
use selfi_learn::pednet::{PedNet, PedNetConfig};
use selfi_learn::{cpu_device, cpu_training_device};
use selfi_nav::UnicycleModel;

fn tau(actions: &[(f32, f32)], device: &Device) -> Tensor<3> {
    let flat: Vec<f32> = actions.iter().flat_map(|&(v, w)| [v, w]).collect();
    Tensor::from_data(TensorData::new(flat, [1, actions.len(), 2]), device)
}

fn scalar(t: Tensor<1>) -> f32 {
    t.into_scalar::<f32>()
}

fn resting_past() -> [[f32; 3]; 8] {
    [[0.0; 3]; 8]
}

/// A PedNet whose pedestrians never move (zero velocity layer): the
/// counterfactual perturbation is exactly zero and only the intimate-distance
/// hinge remains.
fn standing_pednet(device: &Device) -> PedNet {
    let mut net = PedNetConfig::default().init(device, 0).unwrap();
    net.decoder_velocity = LinearConfig::new(64, 16)
        .with_initializer(Initializer::Zeros)
        .init(device);
    net
}

#[test]
fn driving_through_an_obstacle_scores_lower_than_around_it() {
    let device = cpu_device();
    let objective = SacsonObjective::new(SacsonObjectiveConfig::default()).unwrap();
    let sample = ObjectiveSample {
        goal_pose: [1.33, 0.0, 0.0],
        point_cloud: vec![[1.0, 0.0]],
        robot_past: resting_past(),
        prev_action: [0.5, 0.0],
        ..ObjectiveSample::default()
    };
    let inputs = ObjectiveInputs::from_samples(&[sample], &device).unwrap();
    let through = [(0.5, 0.0); 8];
    // Swerve left, then back right: clears the point by 0.55 m.
    let mut around = [(0.5, -0.7); 8];
    around[..3].fill((0.5, 1.0));
    let j_through = objective
        .evaluate(tau(&through, &device), &inputs, None)
        .unwrap();
    let j_around = objective
        .evaluate(tau(&around, &device), &inputs, None)
        .unwrap();
    // Straight: positions x = t/6 m, distances to the point 5/6, 4/6, ...,
    // 0, ..., 2/6: squared hinges 0 + 0 + 0 + 1/36 + 4/36 + 9/36 + 4/36 + 1/36
    // (on the point the distance floor of 1e-4 m takes 1e-3 off the total).
    let expected_geometry = -10.0 * 19.0 / 36.0;
    let g_through = scalar(j_through.geometry);
    assert!((g_through - expected_geometry).abs() < 2e-3, "{g_through}");
    assert_eq!(scalar(j_around.geometry), 0.0);
    // The straight plan reaches the goal exactly; the swerve ends 0.58 m
    // short and is jerky, and still wins.
    assert!(scalar(j_through.pose.clone()) > scalar(j_around.pose.clone()));
    assert!(scalar(j_through.regularization.clone()) > scalar(j_around.regularization.clone()));
    let (t, a) = (scalar(j_through.total), scalar(j_around.total));
    assert!(t < a, "through {t} vs around {a}");
}

#[test]
fn gradient_ascent_on_j_steers_around_an_obstacle() {
    let device = cpu_training_device();
    let objective = SacsonObjective::new(SacsonObjectiveConfig::default()).unwrap();
    let sample = ObjectiveSample {
        goal_pose: [1.33, 0.0, 0.0],
        point_cloud: vec![[0.9, -0.1], [1.0, -0.1]],
        robot_past: resting_past(),
        prev_action: [0.5, 0.0],
        ..ObjectiveSample::default()
    };
    let inputs = ObjectiveInputs::from_samples(&[sample], &device).unwrap();
    let mut plan: Vec<f32> = [0.5f32, 0.0].repeat(8);
    let start = scalar(
        objective
            .evaluate(tau(&[(0.5, 0.0); 8], &device), &inputs, None)
            .unwrap()
            .geometry,
    );
    for _ in 0..300 {
        let t = Tensor::<3>::from_data(TensorData::new(plan.clone(), [1, 8, 2]), &device)
            .require_grad();
        let j = objective.evaluate(t.clone(), &inputs, None).unwrap();
        let grads = j.total.sum().backward();
        let g = t.grad(&grads).unwrap().try_into_vec_as::<f32>().unwrap();
        for (p, g) in plan.iter_mut().zip(g) {
            *p += 0.02 * g;
        }
        for a in plan.chunks_mut(2) {
            a[0] = a[0].clamp(0.0, 0.5);
            a[1] = a[1].clamp(-1.0, 1.0);
        }
    }
    let actions: Vec<Action> = plan.chunks(2).map(|a| Action::new(a[0], a[1])).collect();
    let poses = UnicycleModel::default().integrate(&selfi_core::Pose2::identity(), &actions);
    let clearance = poses
        .iter()
        .flat_map(|p| {
            [[0.9f32, -0.1], [1.0, -0.1]].map(|q| {
                ((p.translation.x - q[0]).powi(2) + (p.translation.y - q[1]).powi(2)).sqrt()
            })
        })
        .fold(f32::INFINITY, f32::min);
    let end = scalar(
        objective
            .evaluate(
                Tensor::from_data(TensorData::new(plan.clone(), [1, 8, 2]), &device),
                &inputs,
                None,
            )
            .unwrap()
            .geometry,
    );
    assert!(start < -1.0, "{start}");
    assert!(end > 0.05 * start, "geometry {start} -> {end}");
    assert!(clearance > 0.4, "clearance {clearance} m, plan {plan:?}");
}

#[test]
fn intimate_distance_hinge_by_hand_and_zero_when_far() {
    let device = cpu_device();
    let objective = SacsonObjective::new(SacsonObjectiveConfig::default()).unwrap();
    let pednet = standing_pednet(&device);
    let near = ObjectiveSample {
        goal_pose: [1.0, 0.0, 0.0],
        pedestrians: vec![[[0.8, 0.0]; 8]],
        robot_past: resting_past(),
        ..ObjectiveSample::default()
    };
    let far = ObjectiveSample {
        pedestrians: vec![[[20.0, 20.0]; 8]],
        ..near.clone()
    };
    let inputs = ObjectiveInputs::from_samples(&[near, far], &device).unwrap();
    // 0.3 m/s: positions x = 0.1 t, distances 0.7, 0.6, ..., 0.0 to the
    // standing pedestrian: hinges (1 - d)^2 = 0.09 + 0.16 + ... + 1.0 = 3.8,
    // times the intrusion weight 10 and the term weight.
    let plan = Tensor::cat(vec![tau(&[(0.3, 0.0); 8], &device); 2], 0);
    let j = objective.evaluate(plan, &inputs, Some(&pednet)).unwrap();
    let ped = j.pedestrian.try_into_vec_as::<f32>().unwrap();
    let w = objective.config().pedestrian_weight;
    assert_eq!(w, 0.25, "the default pedestrian weight");
    assert!((ped[0] + w * 10.0 * 3.8).abs() < 1e-2, "{ped:?}");
    assert_eq!(ped[1], 0.0);
}

#[test]
fn pose_term_is_maximal_at_the_goal() {
    let device = cpu_device();
    let config = SacsonObjectiveConfig {
        pose: selfi_learn::objective::PoseRewardConfig {
            intermediate_weight: 0.0,
            ..Default::default()
        },
        ..SacsonObjectiveConfig::pose_only()
    };
    let objective = SacsonObjective::new(config).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let plan: Vec<(f32, f32)> = (0..8)
        .map(|_| (rng.random_range(0.1..0.5), rng.random_range(-0.8..0.8)))
        .collect();
    // Goal = where the plan ends.
    let actions: Vec<Action> = plan.iter().map(|&(v, w)| Action::new(v, w)).collect();
    let end = *UnicycleModel::default()
        .integrate(&selfi_core::Pose2::identity(), &actions)
        .last()
        .unwrap();
    let sample = ObjectiveSample {
        goal_pose: [end.translation.x, end.translation.y, end.rotation.angle()],
        ..ObjectiveSample::default()
    };
    let inputs = ObjectiveInputs::from_samples(&[sample], &device).unwrap();
    let at_goal = scalar(
        objective
            .evaluate(tau(&plan, &device), &inputs, None)
            .unwrap()
            .pose,
    );
    assert!(at_goal.abs() < 1e-4, "{at_goal}");
    for _ in 0..20 {
        let other: Vec<(f32, f32)> = plan
            .iter()
            .map(|&(v, w)| {
                (
                    v + rng.random_range(-0.05..0.05),
                    w + rng.random_range(-0.2..0.2),
                )
            })
            .collect();
        let j = scalar(
            objective
                .evaluate(tau(&other, &device), &inputs, None)
                .unwrap()
                .pose,
        );
        assert!(j < at_goal, "{j} >= {at_goal}");
    }
}

#[test]
fn missing_pedestrian_model_and_bad_shapes_are_errors() {
    let device = cpu_device();
    let objective = SacsonObjective::new(SacsonObjectiveConfig::default()).unwrap();
    let sample = ObjectiveSample {
        pedestrians: vec![[[1.0, 1.0]; 8]],
        ..ObjectiveSample::default()
    };
    let inputs = ObjectiveInputs::from_samples(&[sample], &device).unwrap();
    let plan = tau(&[(0.3, 0.0); 8], &device);
    assert!(matches!(
        objective.evaluate(plan.clone(), &inputs, None),
        Err(ObjectiveError::MissingPedestrianModel { pedestrians: 1, .. })
    ));
    // The pose-only objective needs no pedestrian model.
    let pose_only = SacsonObjective::new(SacsonObjectiveConfig::pose_only()).unwrap();
    let j = pose_only.evaluate(plan, &inputs, None).unwrap();
    assert_eq!(scalar(j.geometry), 0.0);
    assert!(scalar(j.total.clone()) < 0.0);
    // Seven actions instead of eight.
    let short = tau(&[(0.3, 0.0); 7], &device);
    assert!(matches!(
        objective.evaluate(short, &inputs, None),
        Err(ObjectiveError::Shape { tensor: "tau", .. })
    ));
    // Batch of two plans for one state.
    let two = Tensor::cat(vec![tau(&[(0.3, 0.0); 8], &device); 2], 0);
    assert!(matches!(
        objective.evaluate(two, &inputs, None),
        Err(ObjectiveError::Shape {
            tensor: "goal_pose",
            ..
        })
    ));
}

#[test]
fn discount_weights_later_steps_less() {
    let device = cpu_device();
    let sample = ObjectiveSample {
        goal_pose: [5.0, 0.0, 0.0],
        ..ObjectiveSample::default()
    };
    let inputs = ObjectiveInputs::from_samples(&[sample], &device).unwrap();
    let plan = tau(&[(0.0, 0.0); 8], &device);
    let j = |gamma: f32| {
        let cfg = SacsonObjectiveConfig {
            gamma,
            ..SacsonObjectiveConfig::pose_only()
        };
        scalar(
            SacsonObjective::new(cfg)
                .unwrap()
                .evaluate(plan.clone(), &inputs, None)
                .unwrap()
                .pose,
        )
    };
    // Standing still 5 m from the goal: every step costs d = sqrt(25 + 0.05^2) - 0.05.
    let d = (25.0f32 + 0.0025).sqrt() - 0.05;
    assert!((j(1.0) + d * (7.0 * 0.1 + 1.0)).abs() < 1e-4);
    let g = 0.5f32;
    let expected: f32 = (0..7).map(|t| 0.1 * g.powi(t)).sum::<f32>() + g.powi(7);
    assert!((j(0.5) + d * expected).abs() < 1e-4);
}
