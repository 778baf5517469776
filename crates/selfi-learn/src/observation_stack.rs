//! The image history a learned policy sees: the current frame, the 6 past
//! frames (2 s at 3 Hz) and the goal image, stacked to `48 x H x H`.
//!
//! **Stacking order** (shared by the controller and the training data
//! loaders — use [`stack_frames`] on both sides): channels `0..6` the current
//! frame `I_t`, then `I_{t-1}`, `I_{t-2}`, ..., `I_{t-6}` (newest first), then
//! the goal image in channels `42..48`. Each frame is a
//! [`selfi_core::CameraFrame`] (`6 x H x H` bytes, `[c][row][col]`).
//!
//! At the start of an episode the history is padded by repeating the first
//! frame. Frames of another size than the policy's `H` are resampled by area
//! averaging (see [`resample`]).

use std::collections::VecDeque;

use selfi_core::CameraFrame;

use crate::encoder::STACKED_IMAGES;

/// Past frames kept besides the current one (2 s at 3 Hz).
pub const PAST_FRAMES: usize = 6;

/// Frames in the history: current + past.
pub const HISTORY_FRAMES: usize = PAST_FRAMES + 1;

/// Bytes of one frame of size `h`.
pub fn frame_bytes(h: usize) -> usize {
    CameraFrame::CHANNELS * h * h
}

/// Appends the stacked input `[I_t, I_{t-1}, ..., I_{t-6}, I_goal]` to `out`.
///
/// `history_newest_first` holds exactly [`HISTORY_FRAMES`] frames of
/// `6 x H x H` bytes, the current one first; `goal` one more.
///
/// # Panics
///
/// If the frame count or a frame length is wrong.
pub fn stack_frames(history_newest_first: &[&[u8]], goal: &[u8], out: &mut Vec<u8>) {
    assert_eq!(history_newest_first.len(), HISTORY_FRAMES, "history length");
    let n = goal.len();
    out.reserve(n * STACKED_IMAGES);
    for frame in history_newest_first {
        assert_eq!(frame.len(), n, "all frames must have the goal's size");
        out.extend_from_slice(frame);
    }
    out.extend_from_slice(goal);
}

/// Resamples a `6 x from x from` frame to `6 x to x to` by area averaging
/// (each output pixel is the mean of the source pixels its footprint touches;
/// a plain copy when `from == to`).
pub fn resample(data: &[u8], from: usize, to: usize) -> Vec<u8> {
    if from == to {
        return data.to_vec();
    }
    let ranges: Vec<(usize, usize)> = (0..to)
        .map(|i| {
            let lo = i * from / to;
            let hi = ((i + 1) * from).div_ceil(to).max(lo + 1).min(from);
            (lo, hi)
        })
        .collect();
    let mut out = Vec::with_capacity(frame_bytes(to));
    for c in 0..CameraFrame::CHANNELS {
        let plane = &data[c * from * from..(c + 1) * from * from];
        for &(r0, r1) in &ranges {
            for &(c0, c1) in &ranges {
                let mut sum = 0u32;
                for row in r0..r1 {
                    for col in c0..c1 {
                        sum += u32::from(plane[row * from + col]);
                    }
                }
                let count = ((r1 - r0) * (c1 - c0)) as u32;
                out.push(((sum + count / 2) / count) as u8);
            }
        }
    }
    out
}

/// The rolling history of frames of one episode.
#[derive(Debug, Clone)]
pub struct ObservationStack {
    size: usize,
    /// Newest first; always empty or exactly [`HISTORY_FRAMES`] long.
    history: VecDeque<Vec<u8>>,
}

impl ObservationStack {
    /// An empty history for a policy with image size `size`.
    pub fn new(size: usize) -> Self {
        Self {
            size,
            history: VecDeque::with_capacity(HISTORY_FRAMES),
        }
    }

    /// The policy's image size `H`.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Forgets the episode.
    pub fn reset(&mut self) {
        self.history.clear();
    }

    /// Whether no frame was pushed since the last reset.
    pub fn is_empty(&self) -> bool {
        self.history.is_empty()
    }

    fn to_size(&self, frame: &CameraFrame) -> Vec<u8> {
        resample(&frame.data, frame.size, self.size)
    }

    /// Adds the current frame; the first frame of an episode fills the whole
    /// history (padding by repetition).
    pub fn push(&mut self, frame: &CameraFrame) {
        let data = self.to_size(frame);
        if self.history.is_empty() {
            for _ in 0..HISTORY_FRAMES {
                self.history.push_back(data.clone());
            }
        } else {
            self.history.pop_back();
            self.history.push_front(data);
        }
    }

    /// The stacked `48 x H x H` input with this goal image, or `None` before
    /// the first [`ObservationStack::push`].
    pub fn stacked(&self, goal: &CameraFrame) -> Option<Vec<u8>> {
        if self.history.is_empty() {
            return None;
        }
        let goal = self.to_size(goal);
        let frames: Vec<&[u8]> = self.history.iter().map(Vec::as_slice).collect();
        let mut out = Vec::new();
        stack_frames(&frames, &goal, &mut out);
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(size: usize, value: u8) -> CameraFrame {
        CameraFrame {
            size,
            data: vec![value; frame_bytes(size)],
        }
    }

    #[test]
    fn pads_with_first_frame_then_rolls_newest_first() {
        let mut stack = ObservationStack::new(2);
        stack.push(&frame(2, 1));
        let goal = frame(2, 99);
        let s = stack.stacked(&goal).unwrap();
        assert_eq!(s.len(), 48 * 4);
        assert!(s[..7 * 24].iter().all(|&v| v == 1));
        assert!(s[7 * 24..].iter().all(|&v| v == 99));
        stack.push(&frame(2, 2));
        stack.push(&frame(2, 3));
        let s = stack.stacked(&goal).unwrap();
        let firsts: Vec<u8> = (0..8).map(|i| s[i * 24]).collect();
        assert_eq!(firsts, [3, 2, 1, 1, 1, 1, 1, 99]);
        stack.reset();
        assert!(stack.stacked(&goal).is_none());
    }

    #[test]
    fn resample_averages_blocks_and_copies_same_size() {
        // 4x4 plane with a 2x2 block pattern, downscaled to 2x2.
        let mut data = Vec::new();
        for _c in 0..6 {
            for row in 0..4 {
                for col in 0..4 {
                    data.push(if (row < 2) == (col < 2) { 200 } else { 0 });
                }
            }
        }
        let small = resample(&data, 4, 2);
        assert_eq!(&small[..4], &[200, 0, 0, 200]);
        assert_eq!(resample(&data, 4, 4), data);
        assert_eq!(resample(&small, 2, 4).len(), frame_bytes(4));
    }
}
