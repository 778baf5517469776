//! The episode observer that turns each control step of the harness into a
//! dataset row and appends it to the writer.
//!
//! A row describes the transition `(s_t, a_t, s_{t+1})` of one step of
//! [`selfi_eval::run_episode_with_log`]: the state `s_t` is what the
//! controller saw (`StepContext::input`: frame, odometry, localization,
//! local goal, point cloud, tracks, robot past), plus the reconstruction
//! cloud and the ground truth at the same instant; `a_t` is the executed
//! command; the reward, events and `d_h` come from the observation after the
//! step; the flags are the harness's (terminated never, truncated on the last
//! autonomous step before an intervention and at the episode's end).
//!
//! **Carried robots.** When the scripted teleoperator gives up, the harness
//! places the robot on the route by hand ("carried"). The step at which
//! that happens is not a valid autonomous transition: either its
//! observation predates the carry (the robot was placed after the previous
//! step), or the robot is placed during the step, before the command is
//! executed. Such a step is recorded as `teleoperated` (part of the
//! intervention), so that every autonomous row is a consistent transition
//! and every teleoperated segment is preceded by a truncated row. A carry is
//! detected from the ground truth: the pose before the step differs from the
//! pose after the previous step, or the step moved the robot farther than
//! [`MAX_STEP_DISPLACEMENT`].

use selfi_core::{Pose2, pose_xyt};
use selfi_eval::episode::{EpisodeObserver, StepContext};
use selfi_nav::{OnlineReward, PedestrianTrack, PointCloudEstimator};

use crate::dataset_error::DatasetError;
use crate::dataset_format::{PEDESTRIAN_CAPACITY, TRACK_CAPACITY};
use crate::dataset_step::{DatasetStep, GroundTruthRow, TrackRow};
use crate::dataset_writer::DatasetWriter;

/// Farthest a robot drives in one control step, with margin (m): `v_max *
/// dt` is `0.5 * 1/3 = 0.17` m. A larger displacement is a carry.
pub const MAX_STEP_DISPLACEMENT: f32 = 0.3;

/// Records the steps of one episode into a [`DatasetWriter`].
pub struct StepRecorder<'a> {
    writer: &'a mut DatasetWriter,
    episode: u32,
    /// Steps before this index are already stored (a resumed episode).
    skip: u64,
    reward: OnlineReward,
    cloud: PointCloudEstimator,
    on_row: &'a mut dyn FnMut(u64),
    error: Option<DatasetError>,
    recorded: u64,
    /// Ground-truth pose after the previous step.
    previous_pose: Option<Pose2>,
}

impl std::fmt::Debug for StepRecorder<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StepRecorder")
            .field("episode", &self.episode)
            .field("skip", &self.skip)
            .field("recorded", &self.recorded)
            .finish_non_exhaustive()
    }
}

impl<'a> StepRecorder<'a> {
    /// A recorder of episode `episode` whose first `skip` steps are already
    /// stored; `cloud` turns the reconstruction scan into points (the same
    /// estimator as the live cloud's); `on_row` is called with the writer's
    /// row count after every appended row.
    pub fn new(
        writer: &'a mut DatasetWriter,
        episode: u32,
        skip: u64,
        reward: OnlineReward,
        cloud: PointCloudEstimator,
        on_row: &'a mut dyn FnMut(u64),
    ) -> Self {
        Self {
            writer,
            episode,
            skip,
            reward,
            cloud,
            on_row,
            error: None,
            recorded: 0,
            previous_pose: None,
        }
    }

    /// Rows appended by this recorder, or the first error (after which no
    /// row was appended).
    pub fn finish(self) -> Result<u64, DatasetError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.recorded),
        }
    }

    /// The row of one step.
    fn row(&self, ctx: &StepContext<'_>) -> Result<DatasetStep, DatasetError> {
        let input = ctx.input;
        let obs = &input.observation;
        let step = u32::try_from(ctx.step).unwrap_or(u32::MAX);
        let missing = |field: &'static str, reason: &str| DatasetError::InvalidStep {
            episode: self.episode,
            step,
            field,
            reason: reason.to_string(),
        };
        let privileged = input
            .privileged
            .ok_or_else(|| missing("local_goal_gt", "the map has no ground-truth node poses"))?;
        let scan = ctx.reconstruction.ok_or_else(|| {
            missing(
                "recon_cloud",
                "the harness did not provide the reconstruction scan",
            )
        })?;
        let live: Vec<[f32; 2]> = input.point_cloud.iter().map(|p| [p.x, p.y]).collect();
        let recon: Vec<[f32; 2]> = self
            .cloud
            .estimate(scan)
            .iter()
            .map(|p| [p.x, p.y])
            .collect();
        let gt = ctx.ground_truth_before;
        let here = gt.robot_pose.translation.vector;
        let mut peds: Vec<(f32, [f32; 4])> = gt
            .pedestrians
            .iter()
            .map(|p| {
                (
                    (p.position - here).norm(),
                    [p.position.x, p.position.y, p.velocity.x, p.velocity.y],
                )
            })
            .collect();
        peds.sort_by(|a, b| a.0.total_cmp(&b.0));
        peds.truncate(PEDESTRIAN_CAPACITY);
        Ok(DatasetStep {
            episode: self.episode,
            step,
            frame: obs.frame.data.clone(),
            action: ctx.action,
            prev_action: input.previous_action,
            odom_pose: pose_xyt(&obs.odometry.pose),
            odom_session: obs.odometry.session,
            pose_estimate: pose_xyt(&input.pose),
            local_goal: pose_xyt(&input.local_goal),
            goal_index: input.goal_index as u32,
            local_goal_gt: pose_xyt(&privileged.local_goal_gt),
            cloud: live,
            recon_cloud: recon,
            tracks: nearest_tracks(&input.pedestrian_tracks),
            robot_past: input.robot_past.map(|p: Pose2| pose_xyt(&p)),
            reward: self.reward.compute(
                &input.local_goal,
                ctx.action,
                ctx.observation.events,
                &ctx.observation.pedestrians,
            ),
            events: ctx.observation.events,
            terminated: ctx.flags.terminated,
            truncated: ctx.flags.truncated,
            teleoperated: ctx.flags.teleoperated || self.carried(ctx),
            intervention: ctx.flags.intervention,
            ground_truth: GroundTruthRow {
                pose: pose_xyt(&gt.robot_pose),
                velocity: [gt.robot_velocity.v, gt.robot_velocity.omega],
                pedestrians: peds.into_iter().map(|(_, p)| p).collect(),
                nearest_static: gt.nearest_static,
            },
        })
    }
}

impl StepRecorder<'_> {
    /// Whether the robot was carried just before or during this step (see
    /// the module docs).
    fn carried(&self, ctx: &StepContext<'_>) -> bool {
        let before = ctx.ground_truth_before.robot_pose;
        let after = ctx.ground_truth.robot_pose;
        let placed_before = self.previous_pose.is_some_and(|p| p != before);
        let moved = (after.translation.vector - before.translation.vector).norm();
        placed_before || moved > MAX_STEP_DISPLACEMENT
    }
}

/// The [`TRACK_CAPACITY`] tracks whose newest position is nearest to the
/// robot, nearest first (ties by id).
fn nearest_tracks(tracks: &[PedestrianTrack]) -> Vec<TrackRow> {
    let mut sorted: Vec<&PedestrianTrack> = tracks.iter().collect();
    sorted.sort_by(|a, b| {
        a.latest()
            .norm()
            .total_cmp(&b.latest().norm())
            .then(a.id.cmp(&b.id))
    });
    sorted
        .into_iter()
        .take(TRACK_CAPACITY)
        .map(|t| TrackRow {
            id: t.id,
            positions: t.positions.map(|p| [p.x, p.y]),
            valid: t.valid,
        })
        .collect()
}

impl EpisodeObserver for StepRecorder<'_> {
    fn on_step(&mut self, ctx: &StepContext<'_>) {
        if self.error.is_some() || ctx.step < self.skip {
            self.previous_pose = Some(ctx.ground_truth.robot_pose);
            return;
        }
        let result = self.row(ctx).and_then(|row| self.writer.push(&row));
        self.previous_pose = Some(ctx.ground_truth.robot_pose);
        match result {
            Ok(()) => {
                self.recorded += 1;
                (self.on_row)(self.writer.rows());
            }
            Err(e) => self.error = Some(e),
        }
    }

    fn wants_reconstruction(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;
    use selfi_core::constants::TRACK_LENGTH;

    fn track(id: u32, x: f32, y: f32) -> PedestrianTrack {
        PedestrianTrack {
            id,
            positions: [Vector2::new(x, y); TRACK_LENGTH],
            valid: [true; TRACK_LENGTH],
            steps_since_seen: 0,
        }
    }

    #[test]
    fn the_nearest_tracks_come_first_and_are_capped() {
        let mut tracks: Vec<PedestrianTrack> = (0..12)
            .map(|i| track(i, 10.0 - i as f32 * 0.5, 0.0))
            .collect();
        tracks.push(track(40, 0.0, -1.0));
        tracks.push(track(30, 1.0, 0.0));
        let rows = nearest_tracks(&tracks);
        assert_eq!(rows.len(), TRACK_CAPACITY);
        // Distances 1.0 (ids 30 and 40: by id), then 4.5 (id 11), 5.0 (id 10), ...
        let ids: Vec<u32> = rows.iter().map(|r| r.id).collect();
        assert_eq!(ids, vec![30, 40, 11, 10, 9, 8, 7, 6]);
        assert_eq!(rows[0].positions[TRACK_LENGTH - 1], [1.0, 0.0]);
    }
}
