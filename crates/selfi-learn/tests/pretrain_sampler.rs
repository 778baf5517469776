//! Hindsight sampling stays inside one trajectory (episode + odometry session).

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
    };
    let err = HindsightSampler::new(&data, too_far, false).unwrap_err();
    assert!(err.to_string().contains("longest 40 rows"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_missing_dataset_is_an_error_naming_it() {
    let dir = pretrain_support::scratch("missing").join("nothing-here");
    let err = LoadedDataset::load(&dir).unwrap_err();
    assert!(err.to_string().contains("nothing-here"), "{err}");
}
