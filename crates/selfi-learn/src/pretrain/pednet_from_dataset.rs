//! PedNet training samples from the HuRoN-sim dataset (SPEC S6.3).
//!
//! For every row `t` with 8 future rows in its trajectory and every track
//! detected at `t` (its newest slot valid, at least two valid slots), the
//! track with the same id at row `t + 8` holds the pedestrian's positions at
//! `t+1..t+8` in the robot frame of `t + 8`; when all eight are detections
//! they are moved into the frame of `t` with the odometry pose of `t + 8`
//! relative to `t` and become the target. The robot's past comes from the row
//! (`robot_past`, localization), its future `t+1..t+8` from odometry. A sample
//! is "near the robot" when the pedestrian comes within 2 m of it
//! ([`PedNetSample::with_near_flag`]).

use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use selfi_core::constants::{HORIZON, TRACK_LENGTH};
use selfi_core::pose::pose_xyt;
use selfi_data::TRACK_CAPACITY;

use crate::pednet_training::PedNetSample;
use crate::pretrain::loaded_dataset::LoadedDataset;

/// A track of one row: `(id, positions, valid)`.
type Track = (i32, [[f32; 2]; TRACK_LENGTH], [bool; TRACK_LENGTH]);

fn tracks(data: &LoadedDataset, g: usize) -> Vec<Track> {
    let (c, r) = data.locate(g);
    let count = (c.ped_track_count[r].max(0) as usize).min(TRACK_CAPACITY);
    (0..count)
        .map(|k| {
            let slot = r * TRACK_CAPACITY + k;
            let pos = &c.ped_tracks[slot * TRACK_LENGTH * 2..(slot + 1) * TRACK_LENGTH * 2];
            let valid = &c.ped_track_valid[slot * TRACK_LENGTH..(slot + 1) * TRACK_LENGTH];
            (
                c.ped_track_id[slot],
                std::array::from_fn(|j| [pos[2 * j], pos[2 * j + 1]]),
                std::array::from_fn(|j| valid[j] != 0),
            )
        })
        .collect()
}

/// Every PedNet sample of `data` (see the module docs), in dataset order.
pub fn pednet_samples(data: &LoadedDataset) -> Vec<PedNetSample> {
    let mut out = Vec::new();
    for s in data.segments() {
        for i in 0..s.len.saturating_sub(HORIZON) {
            let t = s.first + i;
            let f = t + HORIZON;
            let now = tracks(data, t);
            if now.is_empty() {
                continue;
            }
            let later = tracks(data, f);
            let to_t = data.relative(t, f);
            let robot_future: [[f32; 3]; HORIZON] =
                std::array::from_fn(|j| pose_xyt(&data.relative(t, t + j + 1)));
            let (c, r) = data.locate(t);
            let past = &c.robot_past[r * TRACK_LENGTH * 3..(r + 1) * TRACK_LENGTH * 3];
            let robot_past: [[f32; 3]; TRACK_LENGTH] =
                std::array::from_fn(|j| [past[3 * j], past[3 * j + 1], past[3 * j + 2]]);
            for (id, positions, valid) in &now {
                if *id < 0 || !valid[TRACK_LENGTH - 1] || valid.iter().filter(|v| **v).count() < 2 {
                    continue;
                }
                let Some((_, future, future_valid)) = later.iter().find(|(j, _, _)| j == id) else {
                    continue;
                };
                if !future_valid.iter().all(|v| *v) {
                    continue;
                }
                let ped_future = future.map(|p| {
                    let q = to_t * Point2::new(p[0], p[1]);
                    [q.x, q.y]
                });
                out.push(
                    PedNetSample {
                        episode: u64::from(s.episode),
                        ped_past: *positions,
                        ped_past_valid: *valid,
                        robot_past,
                        robot_future,
                        robot_removed: false,
                        ped_future,
                        near_robot: false,
                    }
                    .with_near_flag(),
                );
            }
        }
    }
    out
}

/// Robot-future dropout: appends, for a seeded fraction `fraction` of
/// `samples`, a copy whose `robot_future` is all zeros (target unchanged).
///
/// `J_sacson`'s counterfactual runs PedNet with the robot's future removed
/// (zeros and presence flag `0`, [`crate::pednet`]). Trained with these
/// copies, the flag-`0` prediction is the pedestrian's average behaviour
/// given its past, whatever the robot then does — the "no robot" reference
/// the perturbation is measured against.
pub fn with_robot_future_dropout(
    mut samples: Vec<PedNetSample>,
    fraction: f32,
    seed: u64,
) -> Vec<PedNetSample> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(7);
    let extra: Vec<PedNetSample> = samples
        .iter()
        .filter(|_| rng.random::<f32>() < fraction)
        .map(|s| PedNetSample {
            robot_future: [[0.0; 3]; HORIZON],
            robot_removed: true,
            ..*s
        })
        .collect();
    samples.extend(extra);
    samples
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropout_appends_zeroed_futures_deterministically() {
        let s = PedNetSample {
            robot_future: [[1.0, 0.0, 0.0]; HORIZON],
            ..PedNetSample::default()
        };
        let out = with_robot_future_dropout(vec![s; 1000], 0.25, 3);
        let extra = out.len() - 1000;
        assert!((200..300).contains(&extra), "{extra}");
        assert!(
            out[1000..]
                .iter()
                .all(|x| x.robot_future == [[0.0; 3]; HORIZON] && x.robot_removed)
        );
        assert!(out[..1000].iter().all(|x| !x.robot_removed));
        assert_eq!(out, with_robot_future_dropout(vec![s; 1000], 0.25, 3));
        assert_eq!(with_robot_future_dropout(vec![s; 10], 0.0, 3).len(), 10);
    }
}
