//! The `tiny` collection end to end: rows recorded, rewards finite, flags
//! consistent with the trajectory semantics, deterministic per seed, and a
//! stopped collection resumes to the same bytes.

mod common;

use std::ops::ControlFlow;

use common::Scratch;
use selfi_data::{CollectConfig, CollectPreset, Dataset, DatasetStep, collect};

fn config() -> CollectConfig {
    CollectConfig::preset(CollectPreset::Tiny).with_seed(1)
}

fn rows(ds: &Dataset) -> Vec<DatasetStep> {
    let mut out = Vec::new();
    for chunk in ds.chunks() {
        let chunk = chunk.unwrap();
        out.extend((0..chunk.len()).map(|i| chunk.row(i).unwrap()));
    }
    out
}

fn files(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut f: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    f.sort();
    f
}

#[test]
fn tiny_collection_is_consistent_deterministic_and_resumable() {
    let cfg = config();
    let a = Scratch::new("collect-a");
    let mut seen_driving = 0u64;
    let report = collect(&cfg, a.path(), &mut |p| {
        if p.phase == selfi_data::CollectPhase::Driving {
            seen_driving += 1;
            assert!(p.steps_per_second > 0.0);
        }
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(!report.stopped);
    assert_eq!(report.resumed_from, 0);
    assert_eq!(report.new_steps, cfg.target_steps);
    assert_eq!(seen_driving, cfg.target_steps);
    let ds = Dataset::open(a.path()).unwrap();
    ds.verify().unwrap();
    let s = ds.summary();
    assert_eq!(s.steps, cfg.target_steps);
    assert_eq!(s, report.summary);
    assert_eq!(s.camera_size, 16);
    assert!(s.buildings >= 2, "{s}");
    assert_eq!(s.episodes, s.complete_episodes);

    let rows = rows(&ds);
    let mut interventions = 0;
    for (i, r) in rows.iter().enumerate() {
        let next = rows.get(i + 1).filter(|n| n.episode == r.episode);
        assert!(!r.terminated, "a continuing task never terminates");
        assert!(r.reward.total.is_finite() && r.reward.progress.is_finite());
        assert!((r.reward.total - (r.reward.progress + r.reward.c_s + r.reward.c_d)).abs() < 1e-6);
        assert!(r.reward.progress.abs() <= 0.5 + std::f32::consts::PI + 1e-4);
        // C_s follows the events; C_d follows d_h.
        let c_s = if r.events.collision || r.events.bumpy {
            -0.3
        } else {
            0.0
        };
        assert_eq!(r.reward.c_s, c_s, "row {i}");
        let near = r.reward.d_h.is_some_and(|d| d < 1.0);
        assert_eq!(r.reward.c_d, if near { -0.1 } else { 0.0 }, "row {i}");
        assert_eq!(r.frame.len(), 6 * 16 * 16);
        assert!(r.frame.iter().any(|&p| p != 0), "row {i}: a rendered frame");
        assert!(r.cloud.len() <= 256 && r.recon_cloud.len() <= 256);
        if let Some(t) = r.intervention {
            interventions += 1;
            // The trigger step is the last autonomous one before the
            // teleoperator: truncated, not teleoperated.
            assert!(r.truncated && !r.teleoperated, "row {i}: {t:?}");
        }
        match next {
            Some(n) => {
                // A truncation without a trigger only ends an episode.
                if r.truncated {
                    assert!(r.intervention.is_some(), "row {i}");
                }
                // Handing over to the teleoperator is always a truncation.
                if !r.teleoperated && n.teleoperated {
                    assert!(r.truncated, "row {i}");
                }
                assert_eq!(n.step, r.step + 1);
                assert_eq!(n.prev_action, r.action, "row {i}");
            }
            None => assert!(r.truncated, "the last row of an episode is truncated"),
        }
        if r.teleoperated {
            assert!(r.intervention.is_none(), "no trigger during teleoperation");
        }
    }
    assert!(
        interventions > 0,
        "expected an intervention in the tiny collection"
    );
    assert_eq!(s.interventions, interventions);
    let reconstructions_differ = rows
        .iter()
        .any(|r| r.recon_cloud != r.cloud && !r.recon_cloud.is_empty());
    assert!(reconstructions_differ);

    // Same seed, stopped after 100 rows (the rows not in a complete chunk
    // are lost, as in a crash), then resumed: the same bytes as `a`.
    let b = Scratch::new("collect-b");
    let stopped = collect(&cfg, b.path(), &mut |p| {
        if p.new_steps >= 100 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert!(stopped.stopped);
    assert!(stopped.summary.steps < cfg.target_steps);
    assert_eq!(stopped.summary.steps % cfg.chunk_steps as u64, 0);
    let resumed = collect(&cfg, b.path(), &mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!(resumed.resumed_from, stopped.summary.steps);
    assert_eq!(resumed.summary.steps, cfg.target_steps);
    let (fa, fb) = (files(a.path()), files(b.path()));
    assert_eq!(
        fa.iter().map(|(n, _)| n).collect::<Vec<_>>(),
        fb.iter().map(|(n, _)| n).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(
            x == y,
            "{name} differs between the straight and the resumed run"
        );
    }

    // A finished dataset has nothing left to collect; a larger target grows
    // it with new episodes.
    let again = collect(&cfg, a.path(), &mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!(
        (again.new_steps, again.summary.steps),
        (0, cfg.target_steps)
    );
    let mut more = cfg.clone();
    more.target_steps += 50;
    let grown = collect(&more, a.path(), &mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!(
        (grown.new_steps, grown.summary.steps),
        (50, cfg.target_steps + 50)
    );
    assert_eq!(grown.summary.episodes, s.episodes + 1);
    Dataset::open(a.path()).unwrap().verify().unwrap();
}

#[test]
fn another_config_is_refused_on_an_existing_dataset() {
    let dir = Scratch::new("collect-mismatch");
    let mut cfg = config();
    cfg.target_steps = 10;
    collect(&cfg, dir.path(), &mut |_| ControlFlow::Continue(())).unwrap();
    let other = cfg.clone().with_seed(2);
    let err = collect(&other, dir.path(), &mut |_| ControlFlow::Continue(())).unwrap_err();
    assert!(err.to_string().contains("dataset.seed"), "{err}");
}
