//! The linear probe (SPEC S4.1): ridge regression recovers a known linear
//! relation; on a tiny dataset the targets are the recorded ground truth,
//! the split is by episode, features do not depend on batching, and the
//! whole probe is deterministic.

mod pretrain_support;

use std::num::NonZeroUsize;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_learn::backend::cpu_device;
use selfi_learn::pretrain::{LoadedDataset, PretrainError};
use selfi_learn::probe::{
    Features, FrozenEncoder, ProbeConfig, RidgeProbe, encoder_features, episode_split,
    fit_and_score, probe_rows, run_probe,
};
use selfi_learn::{ActorOutput, NetworkPreset, PolicyConfig};

/// `n` rows of `dim` features (feature 3 constant), 10 episodes, and the
/// target `y = 1.5 + sum_j a_j x_j + noise`.
fn synthetic(n: usize, dim: usize, noise: f64) -> (Features, Vec<f32>, Vec<u32>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let a: Vec<f64> = (0..dim).map(|j| (j as f64 * 0.7).sin()).collect();
    let mut values = Vec::with_capacity(n * dim);
    let mut y = Vec::with_capacity(n);
    for _ in 0..n {
        let x: Vec<f32> = (0..dim)
            .map(|j| {
                if j == 3 {
                    4.0
                } else {
                    rng.random_range(-2.0f32..2.0) + j as f32
                }
            })
            .collect();
        let t = 1.5
            + x.iter()
                .zip(&a)
                .map(|(x, a)| f64::from(*x) * a)
                .sum::<f64>()
            + noise * rng.random_range(-1.0..1.0);
        values.extend(&x);
        y.push(t as f32);
    }
    let episodes = (0..n as u32).map(|i| i * 10 / n as u32).collect();
    (Features::new(dim, values), y, episodes, a)
}

#[test]
fn ridge_probe_recovers_a_known_linear_relation() {
    let (features, y, episodes, a) = synthetic(800, 12, 0.01);
    let split = episode_split(&episodes, 0.2, 0);
    assert_eq!(split.held_out_episodes.len(), 2);
    assert!(
        split
            .held_out
            .iter()
            .all(|&i| split.held_out_episodes.contains(&episodes[i]))
    );
    assert!(
        split
            .train
            .iter()
            .all(|&i| !split.held_out_episodes.contains(&episodes[i]))
    );
    assert_eq!(split.train.len() + split.held_out.len(), 800);
    // Nearly unpenalised: the raw weights are the true ones.
    let probe = RidgeProbe::fit(&features, &y, &split.train, 1e-9).unwrap();
    let (w, c) = probe.raw_weights();
    for (j, (w, a)) in w.iter().zip(&a).enumerate() {
        if j == 3 {
            // The constant feature is ignored; its contribution is in `c`.
            assert_eq!(*w, 0.0);
        } else {
            assert!((w - a).abs() < 2e-3, "weight {j}: {w} vs {a}");
        }
    }
    assert!((c - (1.5 + 4.0 * a[3])).abs() < 2e-2, "{c}");
    // The default penalty still fits: held-out R^2 ~ 1, RMSE ~ the noise.
    let lambda = ProbeConfig::default().ridge_lambda;
    let score = fit_and_score(&features, &y, &split, lambda).unwrap();
    let r2 = score.r2.unwrap();
    assert!(r2 > 0.999, "{score:?}");
    assert!(score.rmse < 0.05, "{score:?}");
    assert!(score.rmse_mean_predictor > 20.0 * score.rmse, "{score:?}");
    // A larger penalty shrinks the weights and costs accuracy.
    let strong = RidgeProbe::fit(&features, &y, &split.train, 10.0).unwrap();
    let norm = |p: &RidgeProbe| p.weights.iter().map(|w| w * w).sum::<f64>();
    assert!(norm(&strong) < 0.1 * norm(&probe));
    let worse = fit_and_score(&features, &y, &split, 10.0).unwrap();
    assert!(worse.rmse > 5.0 * score.rmse, "{worse:?}");
}

#[test]
fn probe_on_uninformative_features_is_no_better_than_the_mean() {
    let (features, _, episodes, _) = synthetic(800, 12, 0.0);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let y: Vec<f32> = (0..800).map(|_| rng.random_range(0.0f32..3.0)).collect();
    let split = episode_split(&episodes, 0.2, 1);
    let score = fit_and_score(&features, &y, &split, 1e-2).unwrap();
    assert!(score.r2.unwrap() < 0.05, "{score:?}");
    assert!(score.rmse > 0.95 * score.rmse_mean_predictor, "{score:?}");
    // Mean predictor of a uniform [0, 3) target: RMSE ~ 3 / sqrt(12).
    assert!((score.rmse_mean_predictor - 0.866).abs() < 0.1, "{score:?}");
}

fn tiny_checkpoint(dir: &std::path::Path) -> std::path::PathBuf {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let path = dir.join("policy.safetensors");
    config
        .init_seeded(&cpu_device(), 9)
        .save(&path, config.checkpoint_meta("sacson"))
        .unwrap();
    path
}

#[test]
fn probe_on_a_tiny_dataset_uses_the_ground_truth_and_is_deterministic() {
    let dir = pretrain_support::scratch("probe-data");
    pretrain_support::write_dataset(&dir, 3, 50);
    let data = LoadedDataset::load(&dir).unwrap();
    let config = ProbeConfig::default();
    let rows = probe_rows(&data, &config);
    // Rows with 6 past frames and a goal 12 rows ahead: 50 - 18 per
    // episode, and 25 - 18 in each of the two odometry sessions of episode 1.
    assert_eq!(rows.len(), 32 + 2 * 7 + 32);
    for (k, &g) in rows.rows.iter().enumerate() {
        let seg = data.segment_of(g);
        assert!(g >= seg.first + 6 && g + 12 < seg.first + seg.len);
        // The synthetic corridor has walls at y = +-2 m.
        let (c, r) = data.locate(g);
        let y = c.gt_pose[3 * r + 1];
        assert!((rows.obstacle[k] - (2.0 - y.abs())).abs() < 1e-6);
        assert!(rows.pedestrian[k] > 0.0 && rows.pedestrian[k] <= 5.0);
    }
    // The pedestrians walk towards the robot: far (capped) first, then near.
    assert_eq!(rows.pedestrian[0], 5.0);
    assert!(
        rows.pedestrian.iter().any(|&d| d < 2.0),
        "{:?}",
        rows.pedestrian
    );
    // `max_rows` thins evenly and keeps every episode.
    let thinned = probe_rows(
        &data,
        &ProbeConfig {
            max_rows: NonZeroUsize::new(20),
            ..config.clone()
        },
    );
    assert_eq!(thinned.len(), 20);
    assert!(thinned.rows.windows(2).all(|w| w[0] < w[1]));
    assert!((0..3).all(|e| thinned.episodes.contains(&e)));

    let encoder = FrozenEncoder::load(&tiny_checkpoint(&dir), &cpu_device()).unwrap();
    // Eval mode: the features of a row do not depend on its batch.
    let some = &rows.rows[..20];
    let f = |batch| {
        encoder_features(
            &encoder.encoder,
            &data,
            some,
            12,
            batch,
            &cpu_device(),
            &mut |_| {},
        )
        .unwrap()
    };
    let (one, many) = (f(1), f(64));
    assert_eq!((one.len(), one.dim), (20, 32));
    let max_diff = one
        .values
        .iter()
        .zip(&many.values)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(max_diff < 1e-4, "{max_diff}");
    assert!(one.values.iter().all(|v| v.is_finite()));
    // Different rows give different features.
    assert_ne!(one.row(0), one.row(19));

    let mut calls = Vec::new();
    let report = run_probe(&encoder, &data, &config, &cpu_device(), &mut |d, t| {
        calls.push((d, t));
    })
    .unwrap();
    assert_eq!(calls.last(), Some(&(2 * rows.len(), 2 * rows.len())));
    assert_eq!(
        (report.rows, report.episodes, report.feature_dim),
        (78, 3, 32)
    );
    assert_eq!(report.train_rows + report.held_out_rows, 78);
    assert_eq!(report.held_out_episodes.len(), 1);
    assert_eq!(report.preset, "tiny");
    assert_eq!(report.method, "sacson");
    assert!(report.rows_with_pedestrian_in_range > 0);
    for s in [
        report.trained.obstacle,
        report.trained.pedestrian,
        report.random_init.obstacle,
        report.random_init.pedestrian,
    ] {
        assert!(s.rmse.is_finite() && s.rmse_mean_predictor > 0.0, "{s:?}");
        assert!(s.r2.is_some_and(f64::is_finite), "{s:?}");
    }
    let again = run_probe(&encoder, &data, &config, &cpu_device(), &mut |_, _| {}).unwrap();
    assert_eq!(report, again);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn probe_refuses_a_missing_checkpoint_naming_it_and_a_one_episode_dataset() {
    let dir = pretrain_support::scratch("probe-refuse");
    let missing = dir.join("no-such-checkpoint.safetensors");
    let err = FrozenEncoder::load(&missing, &cpu_device()).unwrap_err();
    assert!(
        err.to_string().contains("no-such-checkpoint.safetensors"),
        "{err}"
    );
    pretrain_support::write_dataset(&dir, 1, 40);
    let data = LoadedDataset::load(&dir).unwrap();
    let encoder = FrozenEncoder::load(&tiny_checkpoint(&dir), &cpu_device()).unwrap();
    let err = run_probe(
        &encoder,
        &data,
        &ProbeConfig::default(),
        &cpu_device(),
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(
        matches!(err, PretrainError::NotEnoughData { .. })
            && err.to_string().contains("two episodes"),
        "{err}"
    );
    let bad = ProbeConfig {
        ridge_lambda: 0.0,
        ..ProbeConfig::default()
    };
    let err = run_probe(&encoder, &data, &bad, &cpu_device(), &mut |_, _| {}).unwrap_err();
    assert!(err.to_string().contains("probe.ridge_lambda"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
