//! Offline transitions from the synthetic HuRoN-sim dataset with the tiny
//! preset's frozen encoder: which rows (pre-training's goal floor, truncated
//! collision rows kept), the features of `s_t` and `s_{t+1}` (same goal), the
//! repeated recorded action, the live point cloud, the hindsight goal pose
//! and the robot's reward function towards that goal.

mod pretrain_support;

use burn::module::Module;
use selfi_core::pose::pose_xyt;
use selfi_learn::backend::cpu_device;
use selfi_learn::encoder::images_to_input;
use selfi_learn::online::{
    OfflineTransitionConfig, TransitionSource, offline_reward, offline_rows, offline_transitions,
};
use selfi_learn::pretrain::{LoadedDataset, host_batch};
use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig};
use selfi_nav::OnlineReward;

#[test]
fn offline_transitions_carry_the_frozen_features_the_recorded_action_and_the_live_cloud() {
    let dir = pretrain_support::scratch("offline-transitions");
    pretrain_support::write_dataset(&dir, 2, 40);
    let data = LoadedDataset::load(&dir).unwrap();
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let device = cpu_device();
    let policy = config.init_seeded(&device, 4);
    let options = OfflineTransitionConfig {
        encoder_batch: 7,
        ..OfflineTransitionConfig::default()
    };
    let reward = OnlineReward::default();
    let mut calls = Vec::new();
    let transitions = offline_transitions(
        &data,
        &policy.encoder,
        &options,
        &reward,
        &device,
        &mut |d, t| calls.push((d, t)),
    )
    .unwrap();

    // Episode 0: one 40-row trajectory; episode 1: two of 20 (odometry
    // reboot). Rows 6..len-1 of each (history and a successor) give 33 + 13
    // + 13 candidates; those whose every goal row (15..=24 ahead, cut to the
    // segment) is closer than 0.3 m are left out: the last rows of each
    // segment, where the robot (0.2-0.4 m/s) covers less than 0.3 m.
    let picks = offline_rows(&data, &options);
    let no_floor = OfflineTransitionConfig {
        min_goal_distance: 0.0,
        ..options
    };
    assert_eq!(offline_rows(&data, &no_floor).len(), 33 + 13 + 13);
    let dropped = 33 + 13 + 13 - picks.len();
    assert!(
        (3..=9).contains(&dropped),
        "{dropped} rows without a goal 0.3 m away"
    );
    for seg in data.segments() {
        let last = seg.first + seg.len - 1;
        // The row just before the last has a single candidate goal 0.07-0.13 m away.
        assert!(picks.iter().all(|p| p.row != last - 1));
        assert!(picks.iter().any(|p| p.row == last - 4 || p.row == last - 5));
    }
    assert_eq!(picks.len(), transitions.len());
    let n = transitions.len();
    assert_eq!(calls.last(), Some(&(n, n)));
    assert_eq!(calls.len(), n.div_ceil(7));
    assert!(calls.windows(2).all(|w| w[0].0 < w[1].0));

    // Features: the eval-mode encoder on s_t and on s_{t+1}, both with the goal of t.
    let encoder = policy.encoder.valid();
    for &i in &[0usize, 20, n - 1] {
        let (t, pick) = (&transitions[i], picks[i]);
        let batch = host_batch(&data, &[pick], 16, true);
        let x = images_to_input(&batch.images, 2, 16, &device).unwrap();
        let f = encoder.forward(x).try_into_vec_as::<f32>().unwrap();
        for (a, b) in t.features.iter().chain(&t.next_features).zip(&f) {
            assert!((a - b).abs() < 1e-5, "row {}: {a} vs {b}", pick.row);
        }
        assert_ne!(t.features, t.next_features);
        // The goal row is 15 ahead (or the segment's last), or the first
        // after it at least 0.3 m away.
        let seg = data.segment_of(pick.row);
        assert!(pick.goal_row >= (pick.row + 15).min(seg.first + seg.len - 1));
        assert!(pick.goal_row < seg.first + seg.len);
        let relative = data.relative(pick.row, pick.goal_row);
        assert!(relative.translation.vector.norm() >= 0.3);
        let goal = pose_xyt(&relative);
        assert_eq!(t.objective.goal_pose, goal);
        // What the chunk recorded at row t.
        let (c, r) = data.locate(pick.row);
        let action = [c.action[2 * r], c.action[2 * r + 1]];
        assert!(t.plan.iter().all(|a| *a == action));
        assert_eq!(
            t.prev_action,
            [c.prev_action[2 * r], c.prev_action[2 * r + 1]]
        );
        // The robot's reward function towards the hindsight goal (the
        // fixture records v as the reward, towards a goal 1 m ahead).
        assert_eq!(
            t.reward,
            offline_reward(&data, &reward, pick.row, pick.goal_row)
        );
        let direct = reward
            .compute_with_distance(
                &relative,
                selfi_core::Action::new(action[0], action[1]),
                selfi_core::Events::default(),
                None,
            )
            .total;
        assert_eq!(t.reward, direct);
        assert_ne!(t.reward, c.reward[r]);
        assert_eq!(t.episode, u64::from(data.episode(pick.row)));
        // The live cloud (16 points in the fixture), not the 64-point reconstruction.
        assert_eq!(t.objective.point_cloud.len(), 16);
        assert_eq!(t.objective.pedestrians.len(), 2);
    }
    assert!(
        transitions
            .iter()
            .all(|t| t.source == TransitionSource::Offline
                && !t.terminated
                && !t.truncated
                && !t.intervention)
    );
    // Goal offsets are cut at the end of a trajectory.
    assert!(picks.iter().any(|p| p.goal_row - p.row < 15));
    assert!(picks.iter().any(|p| p.goal_row - p.row == 15));

    // Deterministic.
    let again = offline_transitions(
        &data,
        &policy.encoder,
        &options,
        &reward,
        &device,
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(again, transitions);
    // The recorded reward on request.
    let recorded = OfflineTransitionConfig {
        recompute_reward: false,
        ..options
    };
    let kept = offline_transitions(
        &data,
        &policy.encoder,
        &recorded,
        &reward,
        &device,
        &mut |_, _| {},
    )
    .unwrap();
    for (t, p) in kept.iter().zip(&picks) {
        let (c, r) = data.locate(p.row);
        assert_eq!(t.reward, c.reward[r]);
    }
    for (bad, field) in [
        (
            OfflineTransitionConfig {
                goal_offset: 0,
                ..options
            },
            "goal_offset",
        ),
        (
            OfflineTransitionConfig {
                max_goal_offset: 10,
                ..options
            },
            "max_goal_offset",
        ),
        (
            OfflineTransitionConfig {
                min_goal_distance: f32::NAN,
                ..options
            },
            "min_goal_distance",
        ),
    ] {
        let err = offline_transitions(
            &data,
            &policy.encoder,
            &bad,
            &reward,
            &device,
            &mut |_, _| {},
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains(field), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_collision_row_is_kept_truncated_with_the_collision_penalty() {
    let dir = pretrain_support::scratch("offline-collision");
    let at = 20;
    pretrain_support::write_dataset_with_collision(&dir, 1, 40, Some(at));
    let data = LoadedDataset::load(&dir).unwrap();
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let device = cpu_device();
    let policy = config.init_seeded(&device, 4);
    let reward = OnlineReward::default();
    let options = OfflineTransitionConfig::default();
    let transitions = offline_transitions(
        &data,
        &policy.encoder,
        &options,
        &reward,
        &device,
        &mut |_, _| {},
    )
    .unwrap();
    let hit: Vec<_> = transitions.iter().filter(|t| t.truncated).collect();
    assert_eq!(
        hit.len(),
        1,
        "the collision row is the one truncated transition"
    );
    let hit = hit[0];
    assert_eq!(hit.step, u64::from(at));
    assert!(hit.intervention && !hit.terminated);
    // Progress towards the hindsight goal minus C_c = 0.3.
    let picks = offline_rows(&data, &options);
    let pick = picks
        .iter()
        .find(|p| data.step(p.row) == at as i32)
        .unwrap();
    let (c, r) = data.locate(pick.row);
    let progress = reward
        .compute_with_distance(
            &data.relative(pick.row, pick.goal_row),
            selfi_core::Action::new(c.action[2 * r], c.action[2 * r + 1]),
            selfi_core::Events::default(),
            None,
        )
        .total;
    assert!(
        (hit.reward - (progress - 0.3)).abs() < 1e-6,
        "{} vs {}",
        hit.reward,
        progress - 0.3
    );
    // The teleoperated rows after it give no transition.
    assert!(
        transitions
            .iter()
            .all(|t| t.step <= u64::from(at)
                || t.step > u64::from(at + pretrain_support::TELEOP_ROWS))
    );
    // The earlier rule dropped it: no offline transition carried the penalty.
    let old = OfflineTransitionConfig {
        keep_truncated: false,
        ..options
    };
    let without = offline_transitions(
        &data,
        &policy.encoder,
        &old,
        &reward,
        &device,
        &mut |_, _| {},
    )
    .unwrap();
    assert!(without.iter().all(|t| !t.truncated));
    assert_eq!(without.len() + 1, transitions.len());
    let _ = std::fs::remove_dir_all(&dir);
}
