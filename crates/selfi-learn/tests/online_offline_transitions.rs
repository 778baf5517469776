//! Offline transitions from the synthetic HuRoN-sim dataset with the tiny
//! preset's frozen encoder: which rows, the features of `s_t` and `s_{t+1}`
//! (same goal), the repeated recorded action, the live point cloud and the
//! hindsight goal pose.

mod pretrain_support;

use burn::module::Module;
use selfi_core::pose::pose_xyt;
use selfi_learn::backend::cpu_device;
use selfi_learn::encoder::images_to_input;
use selfi_learn::online::{
    OfflineTransitionConfig, TransitionSource, offline_rows, offline_transitions,
};
use selfi_learn::pretrain::{LoadedDataset, host_batch};
use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig};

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
    let mut calls = Vec::new();
    let transitions =
        offline_transitions(&data, &policy.encoder, &options, &device, &mut |d, t| {
            calls.push((d, t))
        })
        .unwrap();

    // Episode 0: one 40-row trajectory; episode 1: two of 20 (odometry
    // reboot). Rows 6..len-1 of each (history and a successor); only the
    // last row of an episode is truncated.
    assert_eq!(transitions.len(), 33 + 13 + 13);
    let picks = offline_rows(&data, &options);
    assert_eq!(picks.len(), transitions.len());
    assert_eq!(calls.last(), Some(&(59, 59)));
    assert_eq!(calls.len(), 59usize.div_ceil(7));
    assert!(calls.windows(2).all(|w| w[0].0 < w[1].0));

    // Features: the eval-mode encoder on s_t and on s_{t+1}, both with the goal of t.
    let encoder = policy.encoder.valid();
    for &i in &[0usize, 20, 58] {
        let (t, pick) = (&transitions[i], picks[i]);
        let batch = host_batch(&data, &[pick], 16, true);
        let x = images_to_input(&batch.images, 2, 16, &device).unwrap();
        let f = encoder.forward(x).try_into_vec_as::<f32>().unwrap();
        for (a, b) in t.features.iter().chain(&t.next_features).zip(&f) {
            assert!((a - b).abs() < 1e-5, "row {}: {a} vs {b}", pick.row);
        }
        assert_ne!(t.features, t.next_features);
        // The segment goes on for at least 15 rows, or the goal is its last row.
        let seg = data.segment_of(pick.row);
        assert_eq!(pick.goal_row, (pick.row + 15).min(seg.first + seg.len - 1));
        let goal = pose_xyt(&data.relative(pick.row, pick.goal_row));
        assert_eq!(t.objective.goal_pose, goal);
        // What the chunk recorded at row t.
        let (c, r) = data.locate(pick.row);
        let action = [c.action[2 * r], c.action[2 * r + 1]];
        assert!(t.plan.iter().all(|a| *a == action));
        assert_eq!(
            t.prev_action,
            [c.prev_action[2 * r], c.prev_action[2 * r + 1]]
        );
        assert_eq!(t.reward, c.reward[r]);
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
    let again =
        offline_transitions(&data, &policy.encoder, &options, &device, &mut |_, _| {}).unwrap();
    assert_eq!(again, transitions);
    let bad = OfflineTransitionConfig {
        goal_offset: 0,
        ..options
    };
    let err = offline_transitions(&data, &policy.encoder, &bad, &device, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("goal_offset"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
