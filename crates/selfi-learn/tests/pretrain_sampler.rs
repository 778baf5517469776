//! Hindsight sampling stays inside one trajectory (episode + odometry session)
//! and never draws a goal closer than the minimum goal distance.

mod pretrain_support;

use selfi_learn::observation_stack::PAST_FRAMES;
use selfi_learn::pretrain::{
    HindsightConfig, HindsightSampler, LoadedDataset, objective_sample, step_rng,
};

#[test]
fn hindsight_sampler_never_crosses_episodes_or_sessions() {
    let dir = pretrain_support::scratch("sampler");
    pretrain_support::write_dataset(&dir, 3, 40);
    let data = LoadedDataset::load(&dir).unwrap();
    // Episodes 0 and 2 are one trajectory each; episode 1 reboots odometry at step 20.
    let lens: Vec<usize> = data.segments().iter().map(|s| s.len).collect();
    assert_eq!(lens, vec![40, 20, 20, 40]);
    let config = HindsightConfig {
        min_steps: 3,
        max_steps: 12,
        min_goal_distance: 0.0,
    };
    let sampler = HindsightSampler::new(&data, config, false).unwrap();
    // Anchors per trajectory of n rows: rows 6..n-1-3 -> n - 9.
    assert_eq!(sampler.anchors(), 31 + 11 + 11 + 31);
    let mut seen_offsets = std::collections::BTreeSet::new();
    for step in 0..50 {
        let mut rng = step_rng(7, step);
        for p in sampler.draw(&mut rng, 64) {
            let seg = data.segment_of(p.row);
            for g in p.row - PAST_FRAMES..=p.goal_row {
                assert_eq!(data.segment_of(g), seg, "row {g} of pick {p:?}");
                assert_eq!(data.episode(g), seg.episode);
                assert_eq!(data.session(g), seg.session);
            }
            assert!((3..=12).contains(&p.offset()), "{p:?}");
            seen_offsets.insert(p.offset());
            let sample = objective_sample(&data, p.row, p.goal_row);
            // Odometry goal: the robot drives forwards, so the goal is ahead.
            assert!(sample.goal_pose[0] > 0.0, "{sample:?}");
            assert_eq!(sample.point_cloud.len(), 64);
            assert_eq!(sample.pedestrians.len(), 2);
        }
    }
    assert_eq!(seen_offsets.len(), 10);
    // The same (seed, step) draws the same batch.
    let a = sampler.draw(&mut step_rng(7, 3), 16);
    let b = sampler.draw(&mut step_rng(7, 3), 16);
    let c = sampler.draw(&mut step_rng(7, 4), 16);
    assert_eq!(a, b);
    assert_ne!(a, c);
    // Too long a goal horizon for every trajectory is an error, not a panic.
    let too_far = HindsightConfig {
        min_steps: 40,
        max_steps: 50,
        min_goal_distance: 0.0,
    };
    let err = HindsightSampler::new(&data, too_far, false).unwrap_err();
    assert!(err.to_string().contains("longest 40 rows"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn goals_closer_than_the_minimum_distance_are_never_drawn() {
    let dir = pretrain_support::scratch("sampler-distance");
    pretrain_support::write_dataset(&dir, 3, 40);
    let data = LoadedDataset::load(&dir).unwrap();
    let distance = |row: usize, goal: usize| data.relative(row, goal).translation.vector.norm();
    let all = HindsightConfig {
        min_steps: 3,
        max_steps: 12,
        min_goal_distance: 0.0,
    };
    let far = HindsightConfig {
        min_goal_distance: 0.8,
        ..all
    };
    let all_sampler = HindsightSampler::new(&data, all, false).unwrap();
    let far_sampler = HindsightSampler::new(&data, far, false).unwrap();
    // The robot drives 0.07-0.13 m a step: some goals 3-12 steps ahead are
    // within 0.8 m, and anchors near a trajectory's end have no goal that far.
    let close: Vec<f32> = (0..20)
        .flat_map(|step| all_sampler.draw(&mut step_rng(1, step), 64))
        .map(|p| distance(p.row, p.goal_row))
        .filter(|d| *d < 0.8)
        .collect();
    assert!(!close.is_empty(), "the test needs goals within 0.8 m");
    assert!(far_sampler.anchors() < all_sampler.anchors());
    let mut offsets = std::collections::BTreeSet::new();
    for step in 0..50 {
        for p in far_sampler.draw(&mut step_rng(1, step), 64) {
            assert!(distance(p.row, p.goal_row) >= 0.8, "{p:?}");
            assert!((3..=12).contains(&p.offset()), "{p:?}");
            offsets.insert(p.offset());
        }
    }
    // Every offset that can reach 0.8 m is still drawn, not only the largest.
    assert!(offsets.len() >= 4, "{offsets:?}");
    // No goal far enough anywhere: an error naming the distance.
    let unreachable = HindsightConfig {
        min_goal_distance: 100.0,
        ..all
    };
    let err = HindsightSampler::new(&data, unreachable, false).unwrap_err();
    assert!(err.to_string().contains("100 m ahead"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_missing_dataset_is_an_error_naming_it() {
    let dir = pretrain_support::scratch("missing").join("nothing-here");
    let err = LoadedDataset::load(&dir).unwrap_err();
    assert!(err.to_string().contains("nothing-here"), "{err}");
}
