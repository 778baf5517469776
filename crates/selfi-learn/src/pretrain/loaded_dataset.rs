//! A HuRoN-sim dataset held in memory, indexed into trajectories.
//!
//! Pre-training samples random steps of the whole dataset, so every chunk is
//! read (and verified) once and kept. **Memory**: about `6 H^2 + 6.6 kB` per
//! row (frame plus padded clouds, tracks and ground truth): the `default`
//! collection (30 000 rows at `H = 64`) takes about 0.9 GB, the `tiny` one a
//! few MB. A `large` collection (540 000 rows, ~16 GB) needs a streaming
//! sampler, which this is not.
//!
//! A **trajectory** ([`Segment`]) is a maximal run of consecutive rows of one
//! episode in one visual-odometry session with step indices `s, s+1, ...`.
//! Everything that looks at more than one row (frame history, hindsight
//! goals, pedestrian futures, TD transitions) stays inside one segment, so
//! relative poses between its rows can be taken from odometry.

use std::path::{Path, PathBuf};

use selfi_core::Pose2;
use selfi_core::pose::{pose_from_xyt, relative_pose};
use selfi_data::{Chunk, Dataset};

use crate::pretrain::pretrain_error::PretrainError;

/// A maximal run of consecutive rows of one episode and odometry session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// Global index of its first row.
    pub first: usize,
    /// Number of rows.
    pub len: usize,
    /// Episode id.
    pub episode: u32,
    /// Visual-odometry session.
    pub session: u32,
}

/// All rows of a dataset in memory (see the module docs).
#[derive(Debug, Clone)]
pub struct LoadedDataset {
    dir: PathBuf,
    camera_size: usize,
    chunks: Vec<Chunk>,
    /// Global row → (chunk, row in chunk).
    rows: Vec<(u32, u32)>,
    /// Global row → its segment.
    segment_of: Vec<u32>,
    segments: Vec<Segment>,
}

impl LoadedDataset {
    /// Opens `dir` and reads every chunk (each one verified by the dataset reader).
    ///
    /// # Errors
    ///
    /// [`PretrainError::Dataset`] naming the broken file;
    /// [`PretrainError::NotEnoughData`] for an empty dataset.
    pub fn load(dir: &Path) -> Result<Self, PretrainError> {
        let dataset = Dataset::open(dir)?;
        let chunks = dataset.chunks().collect::<Result<Vec<_>, _>>()?;
        Self::from_chunks(dir, dataset.camera_size(), chunks)
    }

    /// Indexes chunks already in memory (rows in dataset order).
    ///
    /// # Errors
    ///
    /// [`PretrainError::NotEnoughData`] when there are no rows or a chunk has
    /// another camera size.
    pub fn from_chunks(
        dir: &Path,
        camera_size: usize,
        chunks: Vec<Chunk>,
    ) -> Result<Self, PretrainError> {
        let not_enough = |reason: String| PretrainError::NotEnoughData {
            dir: dir.to_path_buf(),
            reason,
        };
        if let Some((i, c)) = chunks
            .iter()
            .enumerate()
            .find(|(_, c)| c.camera_size != camera_size)
        {
            return Err(not_enough(format!(
                "chunk #{i} has camera size {}, the dataset {camera_size}",
                c.camera_size
            )));
        }
        let mut rows = Vec::new();
        for (ci, c) in chunks.iter().enumerate() {
            rows.extend((0..c.len()).map(|r| (ci as u32, r as u32)));
        }
        if rows.is_empty() {
            return Err(not_enough("the dataset has no rows".into()));
        }
        let mut out = Self {
            dir: dir.to_path_buf(),
            camera_size,
            chunks,
            rows,
            segment_of: Vec::new(),
            segments: Vec::new(),
        };
        out.index_segments();
        Ok(out)
    }

    fn index_segments(&mut self) {
        let n = self.rows.len();
        let mut segment_of = Vec::with_capacity(n);
        let mut segments: Vec<Segment> = Vec::new();
        for g in 0..n {
            let (episode, session, step) = (self.episode(g), self.session(g), self.step(g));
            let continues = g > 0
                && segments
                    .last()
                    .is_some_and(|s| s.episode == episode && s.session == session)
                && self.step(g - 1).checked_add(1) == Some(step);
            if continues {
                if let Some(s) = segments.last_mut() {
                    s.len += 1;
                }
            } else {
                segments.push(Segment {
                    first: g,
                    len: 1,
                    episode,
                    session,
                });
            }
            segment_of.push((segments.len() - 1) as u32);
        }
        self.segment_of = segment_of;
        self.segments = segments;
    }

    /// The dataset directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Camera size `H` of the frames (px).
    pub fn camera_size(&self) -> usize {
        self.camera_size
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no rows (never true for a loaded dataset).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The trajectories, in dataset order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The trajectory of row `g`.
    pub fn segment_of(&self, g: usize) -> Segment {
        self.segments[self.segment_of[g] as usize]
    }

    /// Chunk and row within it of global row `g`.
    pub fn locate(&self, g: usize) -> (&Chunk, usize) {
        let (c, r) = self.rows[g];
        (&self.chunks[c as usize], r as usize)
    }

    /// Episode id of row `g`.
    pub fn episode(&self, g: usize) -> u32 {
        let (c, r) = self.locate(g);
        c.episode[r].max(0) as u32
    }

    /// Step index of row `g` within its episode.
    pub fn step(&self, g: usize) -> i32 {
        let (c, r) = self.locate(g);
        c.step[r]
    }

    /// Odometry session of row `g`.
    pub fn session(&self, g: usize) -> u32 {
        let (c, r) = self.locate(g);
        c.odom_session[r].max(0) as u32
    }

    /// Camera frame of row `g` (`6 x H x H` bytes).
    pub fn frame(&self, g: usize) -> &[u8] {
        let (c, r) = self.locate(g);
        let n = c.frame_len();
        &c.frame[r * n..(r + 1) * n]
    }

    /// Odometry pose of row `g` (odometry frame).
    pub fn odom_pose(&self, g: usize) -> Pose2 {
        let (c, r) = self.locate(g);
        let p = &c.odom_pose[3 * r..3 * r + 3];
        pose_from_xyt(p[0], p[1], p[2])
    }

    /// Pose of row `to` in the robot frame of row `from` (same segment:
    /// odometry is continuous there).
    pub fn relative(&self, from: usize, to: usize) -> Pose2 {
        debug_assert_eq!(
            self.segment_of[from], self.segment_of[to],
            "rows of two segments"
        );
        relative_pose(&self.odom_pose(from), &self.odom_pose(to))
    }
}
