//! Transitions on disk: one safetensors file of flat, fixed-capacity tensors
//! (readable with `safetensors.numpy.load_file`), written atomically, read
//! back with every check, so a resumed learner has exactly the transitions,
//! in the order, it had.
//!
//! # Layout
//!
//! `N` rows, features of width `F`, clouds padded to `P` points and tracks to
//! `K` pedestrians (`P = max(CLOUD_CAPACITY, largest cloud)`, `K =
//! max(TRACK_CAPACITY, most tracks)`: the dataset's capacities, 256 and 8,
//! unless a transition holds more), `L = 8` track steps, `H = 8` plan steps:
//!
//! | tensor | dtype | shape | content |
//! |---|---|---|---|
//! | `features` | F32 | `[N, F]` | `g_phi(s_t)` |
//! | `next_features` | F32 | `[N, F]` | `g_phi(s_{t+1})` |
//! | `plan` | F32 | `[N, H, 2]` | executed plan `tau_t` (m/s, rad/s) |
//! | `reward` | F32 | `[N]` | online reward |
//! | `prev_action` | F32 | `[N, 2]` | `a_{t-1}` |
//! | `flags` | U8 | `[N, 4]` | terminated, truncated, intervention, offline source |
//! | `robot_id` | U32 | `[N]` | robot |
//! | `episode` | U64 | `[N]` | episode on that robot |
//! | `step` | U64 | `[N]` | control step on that robot |
//! | `goal_pose` | F32 | `[N, 3]` | local goal `(x, y, theta)` |
//! | `robot_past` | F32 | `[N, L, 3]` | robot poses `t-7..t` |
//! | `objective_prev_action` | F32 | `[N, 2]` | J's previous action |
//! | `cloud` | F32 | `[N, P, 2]` | point cloud, rows past `cloud_count` are 0 |
//! | `cloud_count` | U32 | `[N]` | valid points |
//! | `ped_tracks` | F32 | `[N, K, L, 2]` | tracks, rows past `ped_track_count` are 0 |
//! | `ped_track_count` | U32 | `[N]` | valid tracks |
//!
//! `__metadata__`: `format = "selfi-replay"`, `version`, `rows`,
//! `feature_dim`, `cloud_capacity`, `track_capacity`, `capacity` and `pushed`
//! (the buffer's, see [`ReplayFileHeader`]) and `checksum` (FNV-1a 64 over
//! every tensor's name, a zero byte and its bytes, in name order, hex).
//! Truncation fails the safetensors parse, corruption the checksum; both
//! errors name the file.

use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::{Dtype, TensorView};
use selfi_core::constants::{HORIZON, TRACK_LENGTH};
use selfi_data::{CLOUD_CAPACITY, TRACK_CAPACITY};

use crate::checkpoint::{checksum, parse_safetensors, write_atomic};
use crate::learn_error::LearnError;
use crate::objective::ObjectiveSample;
use crate::online::transition::{Transition, TransitionSource};

/// Value of the `format` metadata key.
pub const REPLAY_FORMAT: &str = "selfi-replay";

/// Current `version`. Readers refuse a newer one.
pub const REPLAY_FORMAT_VERSION: u32 = 1;

/// The buffer state stored next to the transitions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplayFileHeader {
    /// Capacity of the online part when it was saved.
    pub capacity: u64,
    /// Transitions pushed over the buffer's life (evicted ones included).
    pub pushed: u64,
}

/// One tensor to write: name, dtype, shape, little-endian bytes.
type Column = (&'static str, Dtype, Vec<usize>, Vec<u8>);

fn f32_bytes(values: impl IntoIterator<Item = f32>) -> Vec<u8> {
    values.into_iter().flat_map(f32::to_le_bytes).collect()
}

/// The safetensors bytes of `transitions` (see the module docs).
///
/// # Errors
///
/// [`LearnError::InvalidObservation`] if the transitions' feature widths
/// differ; [`LearnError::InvalidConfig`] if serialisation fails.
pub fn transitions_to_bytes(
    transitions: &[&Transition],
    header: ReplayFileHeader,
) -> Result<Vec<u8>, LearnError> {
    let n = transitions.len();
    let f = transitions.first().map_or(0, |t| t.features.len());
    if let Some((i, t)) = transitions
        .iter()
        .enumerate()
        .find(|(_, t)| t.features.len() != f || t.next_features.len() != f)
    {
        return Err(LearnError::InvalidObservation(format!(
            "transition #{i} has {} / {} feature values, the first one {f}",
            t.features.len(),
            t.next_features.len()
        )));
    }
    let p = transitions
        .iter()
        .map(|t| t.objective.point_cloud.len())
        .max()
        .unwrap_or(0)
        .max(CLOUD_CAPACITY);
    let k = transitions
        .iter()
        .map(|t| t.objective.pedestrians.len())
        .max()
        .unwrap_or(0)
        .max(TRACK_CAPACITY);
    let all = |get: &dyn Fn(&Transition) -> Vec<f32>| -> Vec<u8> {
        f32_bytes(transitions.iter().flat_map(|t| get(t)))
    };
    let mut cloud = vec![0.0f32; n * p * 2];
    let mut tracks = vec![0.0f32; n * k * TRACK_LENGTH * 2];
    for (i, t) in transitions.iter().enumerate() {
        for (j, q) in t.objective.point_cloud.iter().enumerate() {
            cloud[(i * p + j) * 2..][..2].copy_from_slice(q);
        }
        for (j, track) in t.objective.pedestrians.iter().enumerate() {
            let o = (i * k + j) * TRACK_LENGTH * 2;
            for (s, q) in track.iter().enumerate() {
                tracks[o + 2 * s..][..2].copy_from_slice(q);
            }
        }
    }
    let u32s = |get: &dyn Fn(&Transition) -> u32| -> Vec<u8> {
        transitions
            .iter()
            .flat_map(|t| get(t).to_le_bytes())
            .collect()
    };
    let u64s = |get: &dyn Fn(&Transition) -> u64| -> Vec<u8> {
        transitions
            .iter()
            .flat_map(|t| get(t).to_le_bytes())
            .collect()
    };
    let flags: Vec<u8> = transitions
        .iter()
        .flat_map(|t| {
            [
                t.terminated,
                t.truncated,
                t.intervention,
                t.source == TransitionSource::Offline,
            ]
            .map(u8::from)
        })
        .collect();
    let columns: Vec<Column> = vec![
        (
            "features",
            Dtype::F32,
            vec![n, f],
            all(&|t| t.features.clone()),
        ),
        (
            "next_features",
            Dtype::F32,
            vec![n, f],
            all(&|t| t.next_features.clone()),
        ),
        (
            "plan",
            Dtype::F32,
            vec![n, HORIZON, 2],
            all(&|t| t.plan.iter().flatten().copied().collect()),
        ),
        ("reward", Dtype::F32, vec![n], all(&|t| vec![t.reward])),
        (
            "prev_action",
            Dtype::F32,
            vec![n, 2],
            all(&|t| t.prev_action.to_vec()),
        ),
        ("flags", Dtype::U8, vec![n, 4], flags),
        ("robot_id", Dtype::U32, vec![n], u32s(&|t| t.robot_id)),
        ("episode", Dtype::U64, vec![n], u64s(&|t| t.episode)),
        ("step", Dtype::U64, vec![n], u64s(&|t| t.step)),
        (
            "goal_pose",
            Dtype::F32,
            vec![n, 3],
            all(&|t| t.objective.goal_pose.to_vec()),
        ),
        (
            "robot_past",
            Dtype::F32,
            vec![n, TRACK_LENGTH, 3],
            all(&|t| t.objective.robot_past.iter().flatten().copied().collect()),
        ),
        (
            "objective_prev_action",
            Dtype::F32,
            vec![n, 2],
            all(&|t| t.objective.prev_action.to_vec()),
        ),
        ("cloud", Dtype::F32, vec![n, p, 2], f32_bytes(cloud)),
        (
            "cloud_count",
            Dtype::U32,
            vec![n],
            u32s(&|t| t.objective.point_cloud.len() as u32),
        ),
        (
            "ped_tracks",
            Dtype::F32,
            vec![n, k, TRACK_LENGTH, 2],
            f32_bytes(tracks),
        ),
        (
            "ped_track_count",
            Dtype::U32,
            vec![n],
            u32s(&|t| t.objective.pedestrians.len() as u32),
        ),
    ];
    let sum = checksum(
        columns
            .iter()
            .map(|(name, _, _, bytes)| (*name, bytes.as_slice())),
    );
    let meta: HashMap<String, String> = [
        ("format", REPLAY_FORMAT.to_string()),
        ("version", REPLAY_FORMAT_VERSION.to_string()),
        ("rows", n.to_string()),
        ("feature_dim", f.to_string()),
        ("cloud_capacity", p.to_string()),
        ("track_capacity", k.to_string()),
        ("capacity", header.capacity.to_string()),
        ("pushed", header.pushed.to_string()),
        ("checksum", format!("{sum:016x}")),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let views = columns
        .iter()
        .map(|(name, dtype, shape, bytes)| {
            TensorView::new(*dtype, shape.clone(), bytes).map(|v| (*name, v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| LearnError::InvalidConfig(format!("replay tensor: {e}")))?;
    safetensors::serialize(views, Some(meta))
        .map_err(|e| LearnError::InvalidConfig(format!("replay serialisation: {e}")))
}

/// Writes `transitions` to `path` atomically (temp file, fsync, rename).
///
/// # Errors
///
/// As [`transitions_to_bytes`]; [`LearnError::Io`] (the target is untouched).
pub fn write_transitions(
    path: &Path,
    transitions: &[&Transition],
    header: ReplayFileHeader,
) -> Result<(), LearnError> {
    write_atomic(path, &transitions_to_bytes(transitions, header)?)
}

/// Reads what [`write_transitions`] wrote.
///
/// # Errors
///
/// [`LearnError::Io`] if the file cannot be read; [`LearnError::CorruptCheckpoint`]
/// naming the file if it is truncated, damaged or not a replay file.
pub fn read_transitions(path: &Path) -> Result<(Vec<Transition>, ReplayFileHeader), LearnError> {
    let bytes = std::fs::read(path).map_err(|e| LearnError::io(path, e))?;
    transitions_from_bytes(path, &bytes)
}

/// Parses replay bytes; `path` names the file in errors.
///
/// # Errors
///
/// As [`read_transitions`].
pub fn transitions_from_bytes(
    path: &Path,
    bytes: &[u8],
) -> Result<(Vec<Transition>, ReplayFileHeader), LearnError> {
    let corrupt = |reason: String| LearnError::CorruptCheckpoint {
        path: path.to_path_buf(),
        reason: format!("replay file: {reason}"),
    };
    let (st, meta) = parse_safetensors(bytes, corrupt)?;
    let meta = meta.ok_or_else(|| corrupt("no metadata header".into()))?;
    let get = |key: &str| {
        meta.get(key)
            .ok_or_else(|| corrupt(format!("metadata key `{key}` is missing")))
    };
    let number = |key: &str| -> Result<u64, LearnError> {
        get(key)?
            .parse()
            .map_err(|_| corrupt(format!("metadata `{key}` is not an integer")))
    };
    if get("format")? != REPLAY_FORMAT {
        return Err(corrupt(format!(
            "metadata `format` is `{}`, not `{REPLAY_FORMAT}`",
            get("format")?
        )));
    }
    let version = number("version")?;
    if version > u64::from(REPLAY_FORMAT_VERSION) {
        return Err(corrupt(format!(
            "version {version} is newer than this build reads ({REPLAY_FORMAT_VERSION})"
        )));
    }
    let named = st.tensors();
    let actual = checksum(named.iter().map(|(n, v)| (n.as_str(), v.data())));
    if *get("checksum")? != format!("{actual:016x}") {
        return Err(corrupt(format!(
            "checksum mismatch (header {}, data {actual:016x}): the file is damaged",
            get("checksum")?
        )));
    }
    let usize_of = |key: &str| -> Result<usize, LearnError> {
        usize::try_from(number(key)?).map_err(|_| corrupt(format!("metadata `{key}` is too large")))
    };
    let (n, f) = (usize_of("rows")?, usize_of("feature_dim")?);
    let (p, k) = (usize_of("cloud_capacity")?, usize_of("track_capacity")?);
    let header = ReplayFileHeader {
        capacity: number("capacity")?,
        pushed: number("pushed")?,
    };
    let tensor = |name: &str, dtype: Dtype, shape: &[usize]| -> Result<&[u8], LearnError> {
        let view = st
            .tensor(name)
            .map_err(|_| corrupt(format!("tensor `{name}` is missing")))?;
        if view.dtype() != dtype || view.shape() != shape {
            return Err(corrupt(format!(
                "tensor `{name}` is {:?} {:?}, expected {dtype:?} {shape:?}",
                view.dtype(),
                view.shape()
            )));
        }
        Ok(view.data())
    };
    let floats = |name: &str, shape: &[usize]| -> Result<Vec<f32>, LearnError> {
        Ok(tensor(name, Dtype::F32, shape)?
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    };
    let u32s = |name: &str| -> Result<Vec<u32>, LearnError> {
        Ok(tensor(name, Dtype::U32, &[n])?
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    };
    let u64s = |name: &str| -> Result<Vec<u64>, LearnError> {
        Ok(tensor(name, Dtype::U64, &[n])?
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect())
    };
    let features = floats("features", &[n, f])?;
    let next_features = floats("next_features", &[n, f])?;
    let plan = floats("plan", &[n, HORIZON, 2])?;
    let reward = floats("reward", &[n])?;
    let prev_action = floats("prev_action", &[n, 2])?;
    let flags = tensor("flags", Dtype::U8, &[n, 4])?;
    let robot_id = u32s("robot_id")?;
    let episode = u64s("episode")?;
    let step = u64s("step")?;
    let goal = floats("goal_pose", &[n, 3])?;
    let robot_past = floats("robot_past", &[n, TRACK_LENGTH, 3])?;
    let objective_prev = floats("objective_prev_action", &[n, 2])?;
    let cloud = floats("cloud", &[n, p, 2])?;
    let cloud_count = u32s("cloud_count")?;
    let tracks = floats("ped_tracks", &[n, k, TRACK_LENGTH, 2])?;
    let track_count = u32s("ped_track_count")?;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let points = cloud_count[i] as usize;
        let peds = track_count[i] as usize;
        if points > p || peds > k {
            return Err(corrupt(format!(
                "row {i} counts {points} points / {peds} tracks, capacity {p} / {k}"
            )));
        }
        let flag = |j: usize| flags[4 * i + j] != 0;
        out.push(Transition {
            robot_id: robot_id[i],
            episode: episode[i],
            step: step[i],
            features: features[i * f..(i + 1) * f].to_vec(),
            next_features: next_features[i * f..(i + 1) * f].to_vec(),
            prev_action: [prev_action[2 * i], prev_action[2 * i + 1]],
            plan: std::array::from_fn(|s| {
                let o = (i * HORIZON + s) * 2;
                [plan[o], plan[o + 1]]
            }),
            reward: reward[i],
            terminated: flag(0),
            truncated: flag(1),
            intervention: flag(2),
            objective: ObjectiveSample {
                goal_pose: [goal[3 * i], goal[3 * i + 1], goal[3 * i + 2]],
                point_cloud: cloud[i * p * 2..][..points * 2]
                    .chunks_exact(2)
                    .map(|c| [c[0], c[1]])
                    .collect(),
                pedestrians: (0..peds)
                    .map(|j| {
                        let o = (i * k + j) * TRACK_LENGTH * 2;
                        std::array::from_fn(|s| [tracks[o + 2 * s], tracks[o + 2 * s + 1]])
                    })
                    .collect(),
                robot_past: std::array::from_fn(|s| {
                    let o = (i * TRACK_LENGTH + s) * 3;
                    [robot_past[o], robot_past[o + 1], robot_past[o + 2]]
                }),
                prev_action: [objective_prev[2 * i], objective_prev[2 * i + 1]],
            },
            source: if flag(3) {
                TransitionSource::Offline
            } else {
                TransitionSource::Online
            },
        });
    }
    Ok((out, header))
}
