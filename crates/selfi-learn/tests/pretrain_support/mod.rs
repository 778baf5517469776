//! A small synthetic HuRoN-sim dataset written through the dataset crate's
//! writer: a robot driving a unicycle along a corridor (walls at `y = ±2` m in
//! the reconstruction cloud), two pedestrians walking towards it, frames that
//! depend on the robot pose. Episode 1 reboots its odometry half-way (a new
//! session).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use nalgebra::{Isometry2, Point2};
use selfi_core::pose::{pose_from_xyt, pose_xyt, relative_pose};
use selfi_core::{Action, Events};
use selfi_data::{
    DatasetHeader, DatasetStep, DatasetWriter, EpisodeInfo, GroundTruthRow, TrackRow,
};
use selfi_nav::RewardTerms;

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// Camera size of the synthetic frames (the `tiny` network preset's).
pub const H: usize = 16;

/// A fresh scratch directory under the system temp dir.
pub fn scratch(name: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir =
        std::env::temp_dir().join(format!("selfi-pretrain-{}-{name}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn frame(pose: &Isometry2<f32>, step: u32) -> Vec<u8> {
    let [x, y, th] = pose_xyt(pose);
    (0..6 * H * H)
        .map(|i| {
            let c = i / (H * H);
            let col = i % H;
            let v = 40.0 * x
                + 25.0 * y
                + 60.0 * th
                + 9.0 * col as f32
                + 31.0 * c as f32
                + (step % 3) as f32;
            v.rem_euclid(256.0) as u8
        })
        .collect()
}

/// Writes `episodes` episodes of `steps` rows into `dir`; episode 1 (if any)
/// starts odometry session 1 at step `steps / 2`.
pub fn write_dataset(dir: &Path, episodes: u32, steps: u32) {
    write_dataset_with_collision(dir, episodes, steps, None);
}

/// Rows teleoperated after the collision of [`write_dataset_with_collision`].
pub const TELEOP_ROWS: u32 = 3;

/// As [`write_dataset`]; with `collision_at = Some(s)`, row `s` of episode 0
/// has the bumper event, the collision penalty and an intervention
/// (truncated, as under the every-contact rule) and the next
/// [`TELEOP_ROWS`] rows are teleoperated.
pub fn write_dataset_with_collision(
    dir: &Path,
    episodes: u32,
    steps: u32,
    collision_at: Option<u32>,
) {
    let header = DatasetHeader::new("tiny", 3, H, serde_json::json!({"synthetic": true}));
    let mut writer = DatasetWriter::open(dir, header, 64).unwrap();
    let dt = selfi_core::constants::CONTROL_DT;
    for e in 0..episodes {
        let id = e;
        writer
            .begin_episode(EpisodeInfo {
                id: e,
                building: format!("synthetic-{e}"),
                building_seed: u64::from(e),
                episode_seed: u64::from(e),
            })
            .unwrap();
        let mut pose = pose_from_xyt(0.0, 0.2 * e as f32 - 0.2, 0.0);
        let mut history: Vec<Isometry2<f32>> = vec![pose; 8];
        let mut peds: Vec<[f32; 4]> = vec![[8.0, 0.6, -0.6, 0.0], [12.0, -0.8, -0.5, 0.05]];
        let mut ped_hist: Vec<Vec<[f32; 2]>> = peds.iter().map(|p| vec![[p[0], p[1]]; 8]).collect();
        let mut prev = Action::new(0.0, 0.0);
        let mut odom_offset = pose_from_xyt(0.0, 0.0, 0.0);
        let mut session = 0;
        for s in 0..steps {
            if e == 1 && s == steps / 2 {
                session = 1;
                odom_offset = pose_from_xyt(3.0, -1.0, 0.7);
            }
            let v = 0.3 + 0.1 * (s as f32 / 5.0 + e as f32).sin();
            let w = 0.25 * (s as f32 / 7.0 + e as f32).sin() - 0.3 * pose.translation.y;
            let action = Action::new(v, w);
            let odom = odom_offset * pose;
            let to_robot = |p: [f32; 2]| {
                let q = pose.inverse() * Point2::new(p[0], p[1]);
                [q.x, q.y]
            };
            let recon: Vec<[f32; 2]> = (0..32)
                .flat_map(|k| {
                    let x = pose.translation.x - 3.0 + 0.25 * k as f32;
                    [to_robot([x, 2.0]), to_robot([x, -2.0])]
                })
                .collect();
            let tracks = ped_hist
                .iter()
                .enumerate()
                .map(|(k, h)| TrackRow {
                    id: k as u32 + 1,
                    positions: std::array::from_fn(|j| to_robot(h[h.len() - 8 + j])),
                    valid: [true; 8],
                })
                .collect();
            let robot_past = std::array::from_fn(|j| {
                pose_xyt(&relative_pose(&pose, &history[history.len() - 8 + j]))
            });
            let last = s + 1 == steps;
            let hit = e == 0 && collision_at == Some(s);
            let teleoperated =
                e == 0 && collision_at.is_some_and(|c| s > c && s <= c + TELEOP_ROWS);
            let c_s = if hit { -0.3 } else { 0.0 };
            writer
                .push(&DatasetStep {
                    episode: id,
                    step: s,
                    frame: frame(&pose, s),
                    action,
                    prev_action: prev,
                    odom_pose: pose_xyt(&odom),
                    odom_session: session,
                    pose_estimate: pose_xyt(&pose),
                    local_goal: [1.0, 0.0, 0.0],
                    goal_index: 1,
                    local_goal_gt: [1.0, 0.0, 0.0],
                    cloud: recon.iter().take(16).copied().collect(),
                    recon_cloud: recon,
                    tracks,
                    robot_past,
                    reward: RewardTerms {
                        progress: v,
                        c_s,
                        c_d: 0.0,
                        total: v + c_s,
                        d_h: None,
                    },
                    events: Events {
                        collision: hit,
                        bumpy: false,
                    },
                    terminated: false,
                    truncated: last || hit,
                    teleoperated,
                    intervention: hit
                        .then_some(selfi_eval::intervention::InterventionTrigger::Collision),
                    ground_truth: GroundTruthRow {
                        pose: pose_xyt(&pose),
                        velocity: [v, w],
                        pedestrians: peds.clone(),
                        nearest_static: 2.0 - pose.translation.y.abs(),
                    },
                })
                .unwrap();
            // Advance the world.
            let [x, y, th] = pose_xyt(&pose);
            pose = pose_from_xyt(x + v * th.cos() * dt, y + v * th.sin() * dt, th + w * dt);
            history.push(pose);
            for (p, h) in peds.iter_mut().zip(ped_hist.iter_mut()) {
                // Pedestrians step aside when the robot is within 2 m.
                let (dx, dy) = (p[0] - pose.translation.x, p[1] - pose.translation.y);
                let d = (dx * dx + dy * dy).sqrt();
                let side = if d < 2.0 { 0.4 * dy.signum() } else { 0.0 };
                p[0] += p[2] * dt;
                p[1] += (p[3] + side) * dt;
                h.push([p[0], p[1]]);
            }
            prev = action;
        }
        writer.end_episode(id);
    }
    writer.finish().unwrap();
}
