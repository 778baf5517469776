//! Helpers shared by the integration tests: scratch directories and
//! synthetic dataset rows.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::{Action, Events};
use selfi_data::{
    DatasetHeader, DatasetStep, DatasetWriter, EpisodeInfo, GroundTruthRow, TrackRow,
};
use selfi_eval::intervention::InterventionTrigger;
use selfi_nav::RewardTerms;

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A fresh, empty directory, removed when dropped (kept with `SELFI_KEEP_TEST_FILES`).
#[derive(Debug)]
pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Self {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("selfi-data-test-{}-{name}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("SELFI_KEEP_TEST_FILES").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Camera size of the synthetic rows.
pub const H: usize = 4;

/// A header for synthetic data.
pub fn header() -> DatasetHeader {
    DatasetHeader::new("tiny", 11, H, serde_json::json!({"synthetic": true}))
}

/// Episode info of synthetic episode `id`.
pub fn episode_info(id: u32) -> EpisodeInfo {
    EpisodeInfo {
        id,
        building: format!("procedural-{id}"),
        building_seed: 100 + u64::from(id),
        episode_seed: 200 + u64::from(id),
    }
}

/// A synthetic row with every field filled from `rng` (variable counts,
/// some empty, some at capacity).
pub fn random_step(rng: &mut ChaCha8Rng, episode: u32, step: u32) -> DatasetStep {
    let mut f = |scale: f32| (rng.random::<f32>() - 0.5) * 2.0 * scale;
    let v3 = |f: &mut dyn FnMut(f32) -> f32| [f(10.0), f(10.0), f(3.0)];
    let odom_pose = v3(&mut f);
    let pose_estimate = v3(&mut f);
    let local_goal = v3(&mut f);
    let local_goal_gt = v3(&mut f);
    let action = Action::new(f(0.5), f(1.0));
    let prev_action = Action::new(f(0.5), f(1.0));
    let robot_past = std::array::from_fn(|_| v3(&mut f));
    let gt_pose = v3(&mut f);
    let gt_velocity = [f(0.5), f(1.0)];
    let nearest_static = f(5.0).abs();
    let progress = f(1.0);
    let mut rng2 = ChaCha8Rng::seed_from_u64(u64::from(episode) * 1000 + u64::from(step));
    let n_cloud = [0, 1, 17, 256][rng2.random_range(0..4)];
    let n_recon = rng2.random_range(0..=256);
    let n_tracks = rng2.random_range(0..=8);
    let n_peds = [0, 3, 32][rng2.random_range(0..3)];
    let mut g = |scale: f32| (rng2.random::<f32>() - 0.5) * 2.0 * scale;
    let cloud = (0..n_cloud).map(|_| [g(8.0), g(8.0)]).collect();
    let recon_cloud = (0..n_recon).map(|_| [g(8.0), g(8.0)]).collect();
    let tracks = (0..n_tracks)
        .map(|k| TrackRow {
            id: 7 + k as u32,
            positions: std::array::from_fn(|_| [g(5.0), g(5.0)]),
            valid: std::array::from_fn(|j| (j + k) % 3 != 0),
        })
        .collect();
    let pedestrians = (0..n_peds)
        .map(|_| [g(20.0), g(20.0), g(1.5), g(1.5)])
        .collect();
    let collision = step % 7 == 3;
    let bumpy = step % 5 == 1;
    let d_h = step.is_multiple_of(2).then(|| g(3.0).abs());
    let c_s = if collision || bumpy { -0.3 } else { 0.0 };
    let c_d = if d_h.is_some_and(|d| d < 1.0) {
        -0.1
    } else {
        0.0
    };
    let frame = (0..6 * H * H)
        .map(|i| (i as u32 * 31 + step * 7 + episode) as u8)
        .collect();
    DatasetStep {
        episode,
        step,
        frame,
        action,
        prev_action,
        odom_pose,
        odom_session: step / 4,
        pose_estimate,
        local_goal,
        goal_index: step % 13,
        local_goal_gt,
        cloud,
        recon_cloud,
        tracks,
        robot_past,
        reward: RewardTerms {
            progress,
            c_s,
            c_d,
            total: progress + c_s + c_d,
            d_h,
        },
        events: Events { collision, bumpy },
        terminated: false,
        truncated: collision,
        teleoperated: step % 7 == 4,
        intervention: collision.then_some(InterventionTrigger::Collision),
        ground_truth: GroundTruthRow {
            pose: gt_pose,
            velocity: gt_velocity,
            pedestrians,
            nearest_static,
        },
    }
}

/// Write `episodes` synthetic episodes of `steps` rows each into `dir` with
/// `chunk_steps` rows per chunk; returns the rows in order.
pub fn write_synthetic(
    dir: &Path,
    episodes: u32,
    steps: u32,
    chunk_steps: usize,
) -> Vec<DatasetStep> {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut writer = DatasetWriter::open(dir, header(), chunk_steps).unwrap();
    let mut rows = Vec::new();
    for e in 0..episodes {
        assert_eq!(writer.begin_episode(episode_info(e)).unwrap(), 0);
        for s in 0..steps {
            let row = random_step(&mut rng, e, s);
            writer.push(&row).unwrap();
            rows.push(row);
        }
        writer.end_episode(e);
    }
    writer.finish().unwrap();
    rows
}
