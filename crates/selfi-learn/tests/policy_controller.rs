//! The learned-policy controller: bounds, determinism, episode reset.

use std::path::PathBuf;

use burn::module::Module;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::constants::TRACK_LENGTH;
use selfi_core::{Action, CameraFrame, Observation, Pose2};
use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig, PolicyController, cpu_device};
use selfi_nav::{ControlInput, Controller};

fn random_frame(rng: &mut ChaCha8Rng, size: usize) -> CameraFrame {
    CameraFrame {
        size,
        data: (0..6 * size * size).map(|_| rng.random()).collect(),
    }
}

fn input(rng: &mut ChaCha8Rng, size: usize, previous_action: Action) -> ControlInput {
    ControlInput {
        observation: Observation {
            frame: random_frame(rng, size),
            ..Observation::empty(size)
        },
        pose: Pose2::identity(),
        current_node: 0,
        goal_index: 1,
        goal_image: random_frame(rng, size),
        local_goal: Pose2::identity(),
        point_cloud: vec![],
        pedestrian_tracks: vec![],
        robot_past: [Pose2::identity(); TRACK_LENGTH],
        previous_action,
        privileged: None,
    }
}

/// A fresh checkpoint per test (`tag`), so parallel tests never share a file.
fn checkpoint(output: ActorOutput, tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("selfi-learn-ctrl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{tag}-{}.safetensors", output.name()));
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, output);
    let policy = config.init_seeded(&cpu_device(), 31).valid();
    policy
        .save(&path, config.checkpoint_meta("sacson"))
        .unwrap();
    path
}

fn run(controller: &mut PolicyController, seed: u64, steps: usize, size: usize) -> Vec<Action> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut previous = Action::STOP;
    (0..steps)
        .map(|_| {
            let a = controller.act(&input(&mut rng, size, previous));
            previous = a;
            a
        })
        .collect()
}

#[test]
fn actions_are_bounded_and_deterministic() {
    for output in [ActorOutput::Sequence, ActorOutput::Single] {
        let path = checkpoint(output, "bounded");
        let mut a = PolicyController::from_checkpoint(&path, &cpu_device()).unwrap();
        let mut b = PolicyController::from_checkpoint(&path, &cpu_device()).unwrap();
        assert_eq!(a.name(), "checkpoint:sacson");
        let run_a = run(&mut a, 1, 12, 16);
        let run_b = run(&mut b, 1, 12, 16);
        assert_eq!(run_a, run_b);
        for action in &run_a {
            assert!((0.0..=0.5).contains(&action.v), "{action:?}");
            assert!((-1.0..=1.0).contains(&action.omega), "{action:?}");
        }
        // Different observations give different actions (the policy looks).
        let run_c = run(&mut b, 2, 12, 16);
        assert_ne!(run_a, run_c);
        // After a reset, the same episode gives the same actions.
        a.reset();
        assert_eq!(run(&mut a, 1, 12, 16), run_a);
    }
}

#[test]
fn executes_the_first_action_of_the_plan() {
    let path = checkpoint(ActorOutput::Sequence, "first");
    let mut planner = PolicyController::from_checkpoint(&path, &cpu_device()).unwrap();
    let mut actor = PolicyController::from_checkpoint(&path, &cpu_device()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let step = input(&mut rng, 16, Action::new(0.2, 0.1));
    let plan = planner.plan(&step);
    assert_eq!(plan.len(), 8);
    let action = actor.act(&step);
    assert_eq!([action.v, action.omega], plan[0]);
}

#[test]
fn frames_of_another_size_are_resampled() {
    let path = checkpoint(ActorOutput::Sequence, "resample");
    let mut controller = PolicyController::from_checkpoint(&path, &cpu_device()).unwrap();
    let actions = run(&mut controller, 4, 3, 32);
    assert!(actions.iter().all(|a| a.is_finite()));
}
