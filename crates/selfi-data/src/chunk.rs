//! A chunk in memory: `N` rows stored as one flat, row-major array per
//! tensor of the schema ([`crate::dataset_format::TENSORS`]).
//!
//! The fields are the tensors, named and shaped as on disk (`[N, ...]`,
//! flattened): a learner can slice them directly, e.g. the frame of row `i`
//! is `frame[i * 6 * H * H .. (i + 1) * 6 * H * H]`. Padding is zero (and
//! `-1` for track ids); counts and validity flags say what is real.
//! [`Chunk::push`] pads a [`DatasetStep`] in, [`Chunk::row`] gives it back.

use selfi_core::{Action, Events};
use selfi_nav::RewardTerms;

use crate::dataset_error::DatasetError;
use crate::dataset_format::{
    CLOUD_CAPACITY, FRAME_CHANNELS, PEDESTRIAN_CAPACITY, TRACK_CAPACITY, TRACK_LENGTH,
};
use crate::dataset_step::{
    DatasetStep, GroundTruthRow, TrackRow, intervention_code, intervention_from_code,
};

/// A borrowed tensor of a chunk, flat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColumnRef<'a> {
    /// `U8` elements.
    U8(&'a [u8]),
    /// `I32` elements.
    I32(&'a [i32]),
    /// `F32` elements.
    F32(&'a [f32]),
}

impl ColumnRef<'_> {
    /// Number of elements.
    pub fn len(&self) -> usize {
        match self {
            Self::U8(v) => v.len(),
            Self::I32(v) => v.len(),
            Self::F32(v) => v.len(),
        }
    }

    /// Whether there are no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// An owned tensor of a chunk, flat.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// `U8` elements.
    U8(Vec<u8>),
    /// `I32` elements.
    I32(Vec<i32>),
    /// `F32` elements.
    F32(Vec<f32>),
}

/// `N` rows of the dataset, one flat vector per tensor (see the module docs
/// and `docs/formats/dataset.md` for shapes and units).
#[derive(Debug, Clone, PartialEq, Default)]
#[allow(missing_docs)]
pub struct Chunk {
    /// Camera size `H` (px).
    pub camera_size: usize,
    pub episode: Vec<i32>,
    pub step: Vec<i32>,
    pub frame: Vec<u8>,
    pub action: Vec<f32>,
    pub prev_action: Vec<f32>,
    pub odom_pose: Vec<f32>,
    pub odom_session: Vec<i32>,
    pub pose_estimate: Vec<f32>,
    pub local_goal: Vec<f32>,
    pub goal_index: Vec<i32>,
    pub local_goal_gt: Vec<f32>,
    pub cloud: Vec<f32>,
    pub cloud_count: Vec<i32>,
    pub recon_cloud: Vec<f32>,
    pub recon_cloud_count: Vec<i32>,
    pub ped_tracks: Vec<f32>,
    pub ped_track_valid: Vec<u8>,
    pub ped_track_id: Vec<i32>,
    pub ped_track_count: Vec<i32>,
    pub robot_past: Vec<f32>,
    pub reward: Vec<f32>,
    pub reward_progress: Vec<f32>,
    pub reward_c_s: Vec<f32>,
    pub reward_c_d: Vec<f32>,
    pub collision: Vec<u8>,
    pub bumpy: Vec<u8>,
    pub d_h: Vec<f32>,
    pub d_h_valid: Vec<u8>,
    pub terminated: Vec<u8>,
    pub truncated: Vec<u8>,
    pub teleoperated: Vec<u8>,
    pub intervention: Vec<u8>,
    pub gt_pose: Vec<f32>,
    pub gt_velocity: Vec<f32>,
    pub gt_pedestrians: Vec<f32>,
    pub gt_pedestrian_count: Vec<i32>,
    pub gt_nearest_static: Vec<f32>,
}

/// A value out of range, found by [`Chunk::check_values`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ValueIssue {
    pub tensor: &'static str,
    pub row: usize,
    pub reason: String,
}

impl Chunk {
    /// An empty chunk for frames of size `H = camera_size`.
    pub fn new(camera_size: usize) -> Self {
        Self {
            camera_size,
            ..Self::default()
        }
    }

    /// Number of rows `N`.
    pub fn len(&self) -> usize {
        self.episode.len()
    }

    /// Whether the chunk has no rows.
    pub fn is_empty(&self) -> bool {
        self.episode.is_empty()
    }

    /// Bytes of one frame, `6 * H * H`.
    pub fn frame_len(&self) -> usize {
        FRAME_CHANNELS * self.camera_size * self.camera_size
    }

    /// Camera frame of row `i` (`6 x H x H`, CHW); `None` past the end.
    pub fn frame(&self, i: usize) -> Option<&[u8]> {
        let n = self.frame_len();
        self.frame.get(i * n..(i + 1) * n)
    }

    /// Remove every row.
    pub fn clear(&mut self) {
        *self = Self::new(self.camera_size);
    }

    /// Append one row, padded. Checks sizes, capacities, the integer range
    /// and that every number is finite; on error nothing is appended.
    pub fn push(&mut self, s: &DatasetStep) -> Result<(), DatasetError> {
        check_step(s, self.frame_len())?;
        self.episode.push(s.episode as i32);
        self.step.push(s.step as i32);
        self.frame.extend_from_slice(&s.frame);
        self.action.extend([s.action.v, s.action.omega]);
        self.prev_action
            .extend([s.prev_action.v, s.prev_action.omega]);
        self.odom_pose.extend(s.odom_pose);
        self.odom_session.push(s.odom_session as i32);
        self.pose_estimate.extend(s.pose_estimate);
        self.local_goal.extend(s.local_goal);
        self.goal_index.push(s.goal_index as i32);
        self.local_goal_gt.extend(s.local_goal_gt);
        push_points(&mut self.cloud, &s.cloud);
        self.cloud_count.push(s.cloud.len() as i32);
        push_points(&mut self.recon_cloud, &s.recon_cloud);
        self.recon_cloud_count.push(s.recon_cloud.len() as i32);
        for k in 0..TRACK_CAPACITY {
            match s.tracks.get(k) {
                Some(t) => {
                    self.ped_tracks.extend(t.positions.as_flattened());
                    self.ped_track_valid
                        .extend(t.valid.iter().map(|&v| u8::from(v)));
                    self.ped_track_id.push(t.id as i32);
                }
                None => {
                    self.ped_tracks.extend([0.0; TRACK_LENGTH * 2]);
                    self.ped_track_valid.extend([0; TRACK_LENGTH]);
                    self.ped_track_id.push(-1);
                }
            }
        }
        self.ped_track_count.push(s.tracks.len() as i32);
        self.robot_past.extend(s.robot_past.as_flattened());
        self.reward.push(s.reward.total);
        self.reward_progress.push(s.reward.progress);
        self.reward_c_s.push(s.reward.c_s);
        self.reward_c_d.push(s.reward.c_d);
        self.collision.push(u8::from(s.events.collision));
        self.bumpy.push(u8::from(s.events.bumpy));
        self.d_h.push(s.reward.d_h.unwrap_or(0.0));
        self.d_h_valid.push(u8::from(s.reward.d_h.is_some()));
        self.terminated.push(u8::from(s.terminated));
        self.truncated.push(u8::from(s.truncated));
        self.teleoperated.push(u8::from(s.teleoperated));
        self.intervention.push(intervention_code(s.intervention));
        let gt = &s.ground_truth;
        self.gt_pose.extend(gt.pose);
        self.gt_velocity.extend(gt.velocity);
        self.gt_pedestrians.extend(gt.pedestrians.as_flattened());
        self.gt_pedestrians.extend(std::iter::repeat_n(
            0.0,
            (PEDESTRIAN_CAPACITY - gt.pedestrians.len()) * 4,
        ));
        self.gt_pedestrian_count.push(gt.pedestrians.len() as i32);
        self.gt_nearest_static.push(gt.nearest_static);
        Ok(())
    }

    /// Row `i` as typed values, padding removed; `None` past the end.
    ///
    /// Rows of a chunk built with [`Chunk::push`] or read by the dataset
    /// reader are always valid; in a chunk edited by hand, counts are clamped
    /// to the capacities and an unknown intervention code reads as none.
    pub fn row(&self, i: usize) -> Option<DatasetStep> {
        if i >= self.len() {
            return None;
        }
        let v2 = |v: &[f32]| [v[2 * i], v[2 * i + 1]];
        let v3 = |v: &[f32]| [v[3 * i], v[3 * i + 1], v[3 * i + 2]];
        let count = |v: &[i32], cap: usize| (v[i].max(0) as usize).min(cap);
        let points = |v: &[f32], n: usize| -> Vec<[f32; 2]> {
            let row = &v[i * CLOUD_CAPACITY * 2..(i + 1) * CLOUD_CAPACITY * 2];
            row.chunks_exact(2).take(n).map(|p| [p[0], p[1]]).collect()
        };
        let tracks = (0..count(&self.ped_track_count, TRACK_CAPACITY))
            .map(|k| {
                let slot = i * TRACK_CAPACITY + k;
                let pos = &self.ped_tracks[slot * TRACK_LENGTH * 2..(slot + 1) * TRACK_LENGTH * 2];
                let valid = &self.ped_track_valid[slot * TRACK_LENGTH..(slot + 1) * TRACK_LENGTH];
                TrackRow {
                    id: self.ped_track_id[slot].max(0) as u32,
                    positions: std::array::from_fn(|j| [pos[2 * j], pos[2 * j + 1]]),
                    valid: std::array::from_fn(|j| valid[j] != 0),
                }
            })
            .collect();
        let past = &self.robot_past[i * TRACK_LENGTH * 3..(i + 1) * TRACK_LENGTH * 3];
        let peds =
            &self.gt_pedestrians[i * PEDESTRIAN_CAPACITY * 4..(i + 1) * PEDESTRIAN_CAPACITY * 4];
        let [v, omega] = v2(&self.action);
        let [pv, pomega] = v2(&self.prev_action);
        Some(DatasetStep {
            episode: self.episode[i].max(0) as u32,
            step: self.step[i].max(0) as u32,
            frame: self.frame(i)?.to_vec(),
            action: Action::new(v, omega),
            prev_action: Action::new(pv, pomega),
            odom_pose: v3(&self.odom_pose),
            odom_session: self.odom_session[i].max(0) as u32,
            pose_estimate: v3(&self.pose_estimate),
            local_goal: v3(&self.local_goal),
            goal_index: self.goal_index[i].max(0) as u32,
            local_goal_gt: v3(&self.local_goal_gt),
            cloud: points(&self.cloud, count(&self.cloud_count, CLOUD_CAPACITY)),
            recon_cloud: points(
                &self.recon_cloud,
                count(&self.recon_cloud_count, CLOUD_CAPACITY),
            ),
            tracks,
            robot_past: std::array::from_fn(|j| [past[3 * j], past[3 * j + 1], past[3 * j + 2]]),
            reward: RewardTerms {
                progress: self.reward_progress[i],
                c_s: self.reward_c_s[i],
                c_d: self.reward_c_d[i],
                total: self.reward[i],
                d_h: (self.d_h_valid[i] != 0).then_some(self.d_h[i]),
            },
            events: Events {
                collision: self.collision[i] != 0,
                bumpy: self.bumpy[i] != 0,
            },
            terminated: self.terminated[i] != 0,
            truncated: self.truncated[i] != 0,
            teleoperated: self.teleoperated[i] != 0,
            intervention: intervention_from_code(self.intervention[i]).unwrap_or(None),
            ground_truth: GroundTruthRow {
                pose: v3(&self.gt_pose),
                velocity: v2(&self.gt_velocity),
                pedestrians: peds
                    .chunks_exact(4)
                    .take(count(&self.gt_pedestrian_count, PEDESTRIAN_CAPACITY))
                    .map(|p| [p[0], p[1], p[2], p[3]])
                    .collect(),
                nearest_static: self.gt_nearest_static[i],
            },
        })
    }

    /// Every tensor with its schema name, in schema order.
    pub fn columns(&self) -> Vec<(&'static str, ColumnRef<'_>)> {
        use ColumnRef::{F32, I32, U8};
        vec![
            ("episode", I32(&self.episode)),
            ("step", I32(&self.step)),
            ("frame", U8(&self.frame)),
            ("action", F32(&self.action)),
            ("prev_action", F32(&self.prev_action)),
            ("odom_pose", F32(&self.odom_pose)),
            ("odom_session", I32(&self.odom_session)),
            ("pose_estimate", F32(&self.pose_estimate)),
            ("local_goal", F32(&self.local_goal)),
            ("goal_index", I32(&self.goal_index)),
            ("local_goal_gt", F32(&self.local_goal_gt)),
            ("cloud", F32(&self.cloud)),
            ("cloud_count", I32(&self.cloud_count)),
            ("recon_cloud", F32(&self.recon_cloud)),
            ("recon_cloud_count", I32(&self.recon_cloud_count)),
            ("ped_tracks", F32(&self.ped_tracks)),
            ("ped_track_valid", U8(&self.ped_track_valid)),
            ("ped_track_id", I32(&self.ped_track_id)),
            ("ped_track_count", I32(&self.ped_track_count)),
            ("robot_past", F32(&self.robot_past)),
            ("reward", F32(&self.reward)),
            ("reward_progress", F32(&self.reward_progress)),
            ("reward_c_s", F32(&self.reward_c_s)),
            ("reward_c_d", F32(&self.reward_c_d)),
            ("collision", U8(&self.collision)),
            ("bumpy", U8(&self.bumpy)),
            ("d_h", F32(&self.d_h)),
            ("d_h_valid", U8(&self.d_h_valid)),
            ("terminated", U8(&self.terminated)),
            ("truncated", U8(&self.truncated)),
            ("teleoperated", U8(&self.teleoperated)),
            ("intervention", U8(&self.intervention)),
            ("gt_pose", F32(&self.gt_pose)),
            ("gt_velocity", F32(&self.gt_velocity)),
            ("gt_pedestrians", F32(&self.gt_pedestrians)),
            ("gt_pedestrian_count", I32(&self.gt_pedestrian_count)),
            ("gt_nearest_static", F32(&self.gt_nearest_static)),
        ]
    }

    /// Build a chunk from one column per schema tensor: `take` returns the
    /// column of a tensor name (its length already checked by the caller);
    /// a column of the wrong element type is reported as `mismatch(name)`.
    pub(crate) fn from_columns<E>(
        camera_size: usize,
        take: impl FnMut(&'static str) -> Result<Column, E>,
        mismatch: impl Fn(&'static str) -> E,
    ) -> Result<Self, E> {
        let mut take = Taker { take, mismatch };
        Ok(Self {
            camera_size,
            episode: take.i32("episode")?,
            step: take.i32("step")?,
            frame: take.u8("frame")?,
            action: take.f32("action")?,
            prev_action: take.f32("prev_action")?,
            odom_pose: take.f32("odom_pose")?,
            odom_session: take.i32("odom_session")?,
            pose_estimate: take.f32("pose_estimate")?,
            local_goal: take.f32("local_goal")?,
            goal_index: take.i32("goal_index")?,
            local_goal_gt: take.f32("local_goal_gt")?,
            cloud: take.f32("cloud")?,
            cloud_count: take.i32("cloud_count")?,
            recon_cloud: take.f32("recon_cloud")?,
            recon_cloud_count: take.i32("recon_cloud_count")?,
            ped_tracks: take.f32("ped_tracks")?,
            ped_track_valid: take.u8("ped_track_valid")?,
            ped_track_id: take.i32("ped_track_id")?,
            ped_track_count: take.i32("ped_track_count")?,
            robot_past: take.f32("robot_past")?,
            reward: take.f32("reward")?,
            reward_progress: take.f32("reward_progress")?,
            reward_c_s: take.f32("reward_c_s")?,
            reward_c_d: take.f32("reward_c_d")?,
            collision: take.u8("collision")?,
            bumpy: take.u8("bumpy")?,
            d_h: take.f32("d_h")?,
            d_h_valid: take.u8("d_h_valid")?,
            terminated: take.u8("terminated")?,
            truncated: take.u8("truncated")?,
            teleoperated: take.u8("teleoperated")?,
            intervention: take.u8("intervention")?,
            gt_pose: take.f32("gt_pose")?,
            gt_velocity: take.f32("gt_velocity")?,
            gt_pedestrians: take.f32("gt_pedestrians")?,
            gt_pedestrian_count: take.i32("gt_pedestrian_count")?,
            gt_nearest_static: take.f32("gt_nearest_static")?,
        })
    }

    /// Check value ranges: flags are 0/1, counts within their capacity,
    /// codes known, indices non-negative, floats finite, padding
    /// consistent with the counts.
    pub(crate) fn check_values(&self) -> Result<(), ValueIssue> {
        let issue = |tensor: &'static str, row: usize, reason: String| ValueIssue {
            tensor,
            row,
            reason,
        };
        for (name, column) in self.columns() {
            match column {
                ColumnRef::F32(v) => {
                    let per_row = v.len() / self.len().max(1);
                    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                        return Err(issue(name, k / per_row.max(1), "not finite".into()));
                    }
                }
                ColumnRef::U8(v) if name != "frame" && name != "intervention" => {
                    let per_row = v.len() / self.len().max(1);
                    if let Some(k) = v.iter().position(|&x| x > 1) {
                        return Err(issue(
                            name,
                            k / per_row.max(1),
                            format!("flag is {}, must be 0 or 1", v[k]),
                        ));
                    }
                }
                _ => {}
            }
        }
        for (i, &code) in self.intervention.iter().enumerate() {
            if intervention_from_code(code).is_err() {
                return Err(issue("intervention", i, format!("unknown code {code}")));
            }
        }
        for (name, v) in [
            ("episode", &self.episode),
            ("step", &self.step),
            ("odom_session", &self.odom_session),
            ("goal_index", &self.goal_index),
        ] {
            if let Some(i) = v.iter().position(|&x| x < 0) {
                return Err(issue(name, i, format!("{} is negative", v[i])));
            }
        }
        for (name, v, cap) in [
            ("cloud_count", &self.cloud_count, CLOUD_CAPACITY),
            ("recon_cloud_count", &self.recon_cloud_count, CLOUD_CAPACITY),
            ("ped_track_count", &self.ped_track_count, TRACK_CAPACITY),
            (
                "gt_pedestrian_count",
                &self.gt_pedestrian_count,
                PEDESTRIAN_CAPACITY,
            ),
        ] {
            if let Some(i) = v.iter().position(|&x| x < 0 || x as usize > cap) {
                return Err(issue(name, i, format!("{} is not in 0..={cap}", v[i])));
            }
        }
        for i in 0..self.len() {
            let n = self.ped_track_count[i] as usize;
            for k in 0..TRACK_CAPACITY {
                let id = self.ped_track_id[i * TRACK_CAPACITY + k];
                if (k < n) != (id >= 0) {
                    return Err(issue(
                        "ped_track_id",
                        i,
                        format!("slot {k} has id {id} with ped_track_count {n}"),
                    ));
                }
            }
            if self.d_h_valid[i] == 0 && self.d_h[i] != 0.0 {
                return Err(issue("d_h", i, "non-zero while d_h_valid = 0".into()));
            }
        }
        Ok(())
    }
}

/// Takes typed columns by name.
struct Taker<T, M> {
    take: T,
    mismatch: M,
}

impl<E, T, M> Taker<T, M>
where
    T: FnMut(&'static str) -> Result<Column, E>,
    M: Fn(&'static str) -> E,
{
    fn u8(&mut self, name: &'static str) -> Result<Vec<u8>, E> {
        match (self.take)(name)? {
            Column::U8(v) => Ok(v),
            _ => Err((self.mismatch)(name)),
        }
    }

    fn i32(&mut self, name: &'static str) -> Result<Vec<i32>, E> {
        match (self.take)(name)? {
            Column::I32(v) => Ok(v),
            _ => Err((self.mismatch)(name)),
        }
    }

    fn f32(&mut self, name: &'static str) -> Result<Vec<f32>, E> {
        match (self.take)(name)? {
            Column::F32(v) => Ok(v),
            _ => Err((self.mismatch)(name)),
        }
    }
}

fn push_points(out: &mut Vec<f32>, points: &[[f32; 2]]) {
    out.extend(points.as_flattened());
    out.extend(std::iter::repeat_n(
        0.0,
        (CLOUD_CAPACITY - points.len()) * 2,
    ));
}

/// Validate a step before it is appended.
fn check_step(s: &DatasetStep, frame_len: usize) -> Result<(), DatasetError> {
    let bad = |field: &'static str, reason: String| DatasetError::InvalidStep {
        episode: s.episode,
        step: s.step,
        field,
        reason,
    };
    if s.frame.len() != frame_len {
        return Err(bad(
            "frame",
            format!("{} bytes, expected 6 x H x H = {frame_len}", s.frame.len()),
        ));
    }
    for (field, n, cap) in [
        ("cloud", s.cloud.len(), CLOUD_CAPACITY),
        ("recon_cloud", s.recon_cloud.len(), CLOUD_CAPACITY),
        ("tracks", s.tracks.len(), TRACK_CAPACITY),
        (
            "ground_truth.pedestrians",
            s.ground_truth.pedestrians.len(),
            PEDESTRIAN_CAPACITY,
        ),
    ] {
        if n > cap {
            return Err(bad(field, format!("{n} entries, at most {cap} fit")));
        }
    }
    let max = i32::MAX as u32;
    for (field, v) in [
        ("episode", s.episode),
        ("step", s.step),
        ("odom_session", s.odom_session),
        ("goal_index", s.goal_index),
    ] {
        if v > max {
            return Err(bad(field, format!("{v} does not fit in an i32")));
        }
    }
    if let Some(t) = s.tracks.iter().find(|t| t.id > max) {
        return Err(bad("tracks.id", format!("{} does not fit in an i32", t.id)));
    }
    let finite = |field: &'static str, values: &[f32]| -> Result<(), DatasetError> {
        match values.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(bad(field, format!("{x} is not finite"))),
            None => Ok(()),
        }
    };
    finite("action", &[s.action.v, s.action.omega])?;
    finite("prev_action", &[s.prev_action.v, s.prev_action.omega])?;
    finite("odom_pose", &s.odom_pose)?;
    finite("pose_estimate", &s.pose_estimate)?;
    finite("local_goal", &s.local_goal)?;
    finite("local_goal_gt", &s.local_goal_gt)?;
    finite("cloud", s.cloud.as_flattened())?;
    finite("recon_cloud", s.recon_cloud.as_flattened())?;
    for t in &s.tracks {
        finite("tracks.positions", t.positions.as_flattened())?;
    }
    finite("robot_past", s.robot_past.as_flattened())?;
    let r = &s.reward;
    finite("reward", &[r.progress, r.c_s, r.c_d, r.total])?;
    if let Some(d) = r.d_h {
        finite("reward.d_h", &[d])?;
    }
    let gt = &s.ground_truth;
    finite("ground_truth.pose", &gt.pose)?;
    finite("ground_truth.velocity", &gt.velocity)?;
    finite("ground_truth.pedestrians", gt.pedestrians.as_flattened())?;
    finite("ground_truth.nearest_static", &[gt.nearest_static])?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use selfi_eval::intervention::InterventionTrigger;

    fn step(h: usize) -> DatasetStep {
        DatasetStep {
            episode: 2,
            step: 5,
            frame: vec![7; FRAME_CHANNELS * h * h],
            action: Action::new(0.3, -0.2),
            prev_action: Action::new(0.2, 0.1),
            odom_pose: [1.0, 2.0, 0.5],
            odom_session: 1,
            pose_estimate: [3.0, 4.0, -0.5],
            local_goal: [1.0, 0.2, 0.1],
            goal_index: 9,
            local_goal_gt: [1.1, 0.1, 0.0],
            cloud: vec![[1.0, 2.0], [3.0, -4.0]],
            recon_cloud: vec![[1.5, 2.5]; CLOUD_CAPACITY],
            tracks: vec![TrackRow {
                id: 12,
                positions: [[0.5, 0.5]; TRACK_LENGTH],
                valid: [false, false, true, true, true, true, true, true],
            }],
            robot_past: [[-0.1, 0.0, 0.0]; TRACK_LENGTH],
            reward: RewardTerms {
                progress: 0.3,
                c_s: -0.3,
                c_d: -0.1,
                total: -0.1,
                d_h: Some(0.8),
            },
            events: Events {
                collision: true,
                bumpy: false,
            },
            terminated: false,
            truncated: true,
            teleoperated: false,
            intervention: Some(InterventionTrigger::Collision),
            ground_truth: GroundTruthRow {
                pose: [10.0, 11.0, 1.0],
                velocity: [0.25, 0.0],
                pedestrians: vec![[1.0, 2.0, 0.5, -0.5]],
                nearest_static: 0.7,
            },
        }
    }

    #[test]
    fn push_pads_and_row_unpads() {
        let mut c = Chunk::new(2);
        c.push(&step(2)).unwrap();
        assert_eq!(c.len(), 1);
        assert_eq!(c.cloud.len(), CLOUD_CAPACITY * 2);
        assert_eq!(&c.cloud[..4], &[1.0, 2.0, 3.0, -4.0]);
        assert!(c.cloud[4..].iter().all(|&x| x == 0.0));
        assert_eq!(c.ped_track_id, vec![12, -1, -1, -1, -1, -1, -1, -1]);
        assert_eq!(c.intervention, vec![1]);
        assert_eq!(c.row(0).unwrap(), step(2));
        assert!(c.row(1).is_none());
        c.check_values().unwrap();
    }

    #[test]
    fn a_bad_step_is_refused_and_changes_nothing() {
        let mut c = Chunk::new(2);
        c.push(&step(2)).unwrap();
        let before = c.clone();
        let mut wrong_frame = step(2);
        wrong_frame.frame.pop();
        let mut nan = step(2);
        nan.local_goal[1] = f32::NAN;
        let mut crowded = step(2);
        crowded.tracks = vec![crowded.tracks[0]; TRACK_CAPACITY + 1];
        for (bad, field) in [
            (wrong_frame, "frame"),
            (nan, "local_goal"),
            (crowded, "tracks"),
        ] {
            let e = c.push(&bad).unwrap_err();
            assert!(
                matches!(&e, DatasetError::InvalidStep { field: f, .. } if *f == field),
                "{e}"
            );
        }
        assert_eq!(c, before);
        c.clear();
        assert!(c.is_empty());
        assert_eq!(c.camera_size, 2);
    }
}
