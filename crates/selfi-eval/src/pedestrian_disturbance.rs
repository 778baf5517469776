//! Pedestrian disturbance versus the counterfactual run without the robot (S10.2).
//!
//! The counterfactual run (same scenario and pedestrian seed, no robot) gives
//! each pedestrian's undisturbed walk along its own scripted route: samples
//! `c(t_j)` with arc length `a_j` (m). In the robot run the same pedestrian
//! walks `x(t)`. For each pedestrian and each robot record `k` (time `t_k`):
//!
//! - **Progress** `s(k)`: arc length of the projection of `x_k` onto the
//!   polyline `c` (repeated points, from standing still, left out),
//!   searched forward from the previous projection within
//!   `projection_window_s` of walking at 1.5 m/s (7.5 m) and never decreasing
//!   (a path that crosses itself is not short-cut; a sidestep around the
//!   robot projects back onto the route and costs no progress).
//! - **When the undisturbed self had that progress**: the interval
//!   `[T_first(s), T_last(s)]` of counterfactual time during which its arc
//!   length was `s` (a single instant while walking, an interval while it
//!   stood still, e.g. at a scripted stop), by linear interpolation between
//!   samples. After the pedestrian left the counterfactual scene (time
//!   `t_end`, arc `L`) it continues virtually at its preferred speed `v_pref
//!   = L / (t_end - t_start)`: `T(s) = t_end + (s - L) / v_pref` for `s > L`.
//! - **Delay** `D(k)`: `t_k - T_last(s)` when later than the undisturbed
//!   self, `t_k - T_first(s)` (negative) when earlier, `0` in between: the
//!   extra time the pedestrian needs to reach the same progress along its
//!   route. `None` for a pedestrian whose `v_pref` is below
//!   `min_preferred_speed` (a standing person cannot be delayed this way).
//!
//! `D` is frozen while the pedestrian is absent from the robot run. The
//! **extra time** of a pedestrian over a range of records (a lap) is the
//! increase of `D` over it, so laps add up to the run; a robot that never
//! gets in anyone's way scores 0, and one that blocks a corridor for 10 s
//! delays each pedestrian waiting behind it by about 10 s. A pedestrian is
//! **delayed** in a lap when its extra time over the lap exceeds
//! `delayed_threshold_s` (default 1 s); the lap's **delayed share** is the
//! share of the pedestrians present in the lap (with a preferred speed)
//! that were delayed.

use std::collections::BTreeMap;
use std::ops::Range;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::trajectory_log::{PedestrianFrame, StepRecord};

/// Speed (m/s) that turns `projection_window_s` into route length: above
/// any walking speed of the crowd (0.8–1.4 m/s).
const PROJECTION_SPEED: f32 = 1.5;

/// Configuration of the disturbance measure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceConfig {
    /// How far ahead along the counterfactual path the projection searches,
    /// in seconds of walking at 1.5 m/s (default: `5.0` s, i.e. 7.5 m).
    pub projection_window_s: f32,
    /// Pedestrians slower than this in the counterfactual run get no extra
    /// time (default: `0.1` m/s).
    pub min_preferred_speed: f32,
    /// Extra time above which a pedestrian counts as delayed in a lap
    /// (default: `1.0` s).
    pub delayed_threshold_s: f32,
}

impl Default for DisturbanceConfig {
    fn default() -> Self {
        Self {
            projection_window_s: 5.0,
            min_preferred_speed: 0.1,
            delayed_threshold_s: 1.0,
        }
    }
}

/// Why the disturbance could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DisturbanceError {
    /// A pedestrian of the robot run never appears in the counterfactual run.
    #[error("pedestrian {id} (robot log step {step}) never appears in the counterfactual log")]
    UnknownPedestrian {
        /// Pedestrian id.
        id: u32,
        /// First robot step where it appears.
        step: u64,
    },
    /// A configuration value is out of range.
    #[error("disturbance config: field `{field}`: {reason}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
}

impl DisturbanceConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), DisturbanceError> {
        if !(self.projection_window_s.is_finite() && self.projection_window_s > 0.0) {
            return Err(DisturbanceError::InvalidConfig {
                field: "projection_window_s",
                reason: format!(
                    "must be finite and > 0 s, found {}",
                    self.projection_window_s
                ),
            });
        }
        if !(self.min_preferred_speed.is_finite() && self.min_preferred_speed >= 0.0) {
            return Err(DisturbanceError::InvalidConfig {
                field: "min_preferred_speed",
                reason: format!(
                    "must be finite and >= 0 m/s, found {}",
                    self.min_preferred_speed
                ),
            });
        }
        if !(self.delayed_threshold_s.is_finite() && self.delayed_threshold_s >= 0.0) {
            return Err(DisturbanceError::InvalidConfig {
                field: "delayed_threshold_s",
                reason: format!(
                    "must be finite and >= 0 s, found {}",
                    self.delayed_threshold_s
                ),
            });
        }
        Ok(())
    }
}

/// Disturbance of one pedestrian over a range of records.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PedestrianDisturbance {
    /// Pedestrian id.
    pub id: u32,
    /// Whether it appears in any record of the range.
    pub present: bool,
    /// Extra time (s): the increase of its delay over the range; `None` for
    /// a pedestrian without a usable preferred speed.
    pub extra_time: Option<f32>,
}

/// The disturbance of all pedestrians over a range of records.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DisturbanceTotals {
    /// Extra time summed over pedestrians (s).
    pub extra_time: f32,
    /// Share of the pedestrians present (with a preferred speed) whose extra
    /// time exceeds the threshold; `None` when none was present.
    pub delayed_share: Option<f32>,
}

/// Cumulative delay of every pedestrian at every robot record.
#[derive(Debug, Clone, PartialEq)]
pub struct DisturbanceSeries {
    /// Pedestrian ids, ascending.
    ids: Vec<u32>,
    /// `delay[p][k]`: delay of pedestrian `p` at record `k` (s), frozen while
    /// absent; `None` without preferred speed.
    delay: Vec<Option<Vec<f32>>>,
    /// `present[p][k]`: pedestrian `p` appears in record `k`.
    present: Vec<Vec<bool>>,
    /// Threshold of [`DisturbanceTotals::delayed_share`] (s).
    delayed_threshold_s: f32,
}

/// The undisturbed walk of one pedestrian.
struct Reference {
    steps: Vec<u64>,
    times: Vec<f32>,
    /// Arc length at each sample (m), non-decreasing (flat while standing).
    arc: Vec<f32>,
    /// The walk's geometry without repeated points (standing still adds
    /// none), for the projection.
    points: Vec<Point2<f32>>,
    /// Arc length at each of `points` (m), increasing.
    points_arc: Vec<f32>,
    preferred_speed: Option<f32>,
}

impl Reference {
    fn length(&self) -> f32 {
        *self.arc.last().unwrap_or(&0.0)
    }

    fn end_time(&self) -> f32 {
        *self.times.last().unwrap_or(&0.0)
    }

    /// Index of the last sample at or before `step`.
    fn index_at(&self, step: u64) -> Option<usize> {
        self.steps.partition_point(|&s| s <= step).checked_sub(1)
    }

    /// Time (s) between samples `i` and `i + 1` at which the arc length is `s`.
    fn interpolate(&self, i: usize, s: f32) -> f32 {
        let (a0, a1) = (self.arc[i], self.arc[i + 1]);
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        if a1 > a0 {
            t0 + (s - a0) / (a1 - a0) * (t1 - t0)
        } else {
            t0
        }
    }

    /// Virtual time (s) of progress `s > L` after the walk ended.
    fn beyond_end(&self, s: f32, v: f32) -> f32 {
        self.end_time() + (s - self.length()).max(0.0) / v
    }

    /// First time the undisturbed walk had progress `s`.
    fn first_time(&self, s: f32, v: f32) -> f32 {
        let i = self.arc.partition_point(|&a| a < s);
        if i == 0 {
            self.times[0]
        } else if i == self.arc.len() {
            self.beyond_end(s, v)
        } else {
            self.interpolate(i - 1, s)
        }
    }

    /// Last time the undisturbed walk had progress `s`.
    fn last_time(&self, s: f32, v: f32) -> f32 {
        let j = self.arc.partition_point(|&a| a <= s);
        if j == 0 {
            self.times[0]
        } else if j == self.arc.len() {
            self.beyond_end(s, v)
        } else {
            self.interpolate(j - 1, s)
        }
    }

    /// Delay (s) of being at progress `s` at time `t`.
    fn delay(&self, s: f32, t: f32, v: f32) -> f32 {
        let last = self.last_time(s, v);
        if t > last {
            return t - last;
        }
        let first = self.first_time(s, v);
        if t < first { t - first } else { 0.0 }
    }

    /// Projection of `p` on the segments whose start lies within
    /// `[from - back, from + ahead]` of arc length, from segment `cursor`
    /// on: `(segment, arc length)`.
    fn project(
        &self,
        p: Point2<f32>,
        cursor: usize,
        from: f32,
        back: f32,
        ahead: f32,
    ) -> (usize, f32) {
        let n_seg = self.points.len().saturating_sub(1);
        if n_seg == 0 {
            return (0, 0.0);
        }
        let lo = self
            .points_arc
            .partition_point(|&a| a < from - back)
            .max(cursor)
            .min(n_seg - 1);
        let mut best = (lo, self.points_arc[lo], f32::INFINITY);
        for i in lo..n_seg {
            if i > lo && self.points_arc[i] > from + ahead {
                break;
            }
            let (a, b) = (self.points[i], self.points[i + 1]);
            let ab = b - a;
            let len2 = ab.norm_squared();
            let t = if len2 > 0.0 {
                ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (p - (a + ab * t)).norm_squared();
            if d < best.2 {
                // The arc at the ends is the sample's own, without rounding.
                let s = if t >= 1.0 {
                    self.points_arc[i + 1]
                } else {
                    self.points_arc[i] + t * (self.points_arc[i + 1] - self.points_arc[i])
                };
                best = (i, s, d);
            }
        }
        (best.0, best.1)
    }
}

impl DisturbanceSeries {
    /// Compute the cumulative delay for every record of `robot`;
    /// `dt` is the control period (s).
    pub fn compute(
        robot: &[StepRecord],
        counterfactual: &[PedestrianFrame],
        dt: f32,
        config: &DisturbanceConfig,
    ) -> Result<Self, DisturbanceError> {
        config.validate()?;
        let references = build_references(counterfactual, config);
        for r in robot {
            for p in &r.pedestrians {
                if !references.contains_key(&p.id) {
                    return Err(DisturbanceError::UnknownPedestrian {
                        id: p.id,
                        step: r.step,
                    });
                }
            }
        }
        // The search window is route length, not samples (a pedestrian
        // standing still adds samples but no route); `dt` is kept for callers.
        let _ = dt;
        let window = config.projection_window_s * PROJECTION_SPEED;
        let ids: Vec<u32> = references.keys().copied().collect();
        let mut delay = Vec::with_capacity(ids.len());
        let mut present = Vec::with_capacity(ids.len());
        for id in &ids {
            let reference = &references[id];
            // `(segment cursor, progress)` once the pedestrian has appeared.
            let mut cursor: Option<(usize, f32)> = None;
            let mut series = Vec::with_capacity(robot.len());
            let mut here = Vec::with_capacity(robot.len());
            let mut now = 0.0f32;
            for r in robot {
                let ped = r.pedestrians.iter().find(|p| p.id == *id);
                here.push(ped.is_some());
                if let Some(ped) = ped {
                    let x = ped.position();
                    let (c, s) = match cursor {
                        None => {
                            let centre =
                                reference.index_at(r.step).map_or(0.0, |i| reference.arc[i]);
                            reference.project(x, 0, centre, window, window)
                        }
                        Some((c, s0)) => {
                            let (c, s) = reference.project(x, c, s0, 0.0, window);
                            (c, s.max(s0))
                        }
                    };
                    cursor = Some((c, s));
                    if let Some(v) = reference.preferred_speed {
                        now = reference.delay(s, r.time, v);
                    }
                }
                series.push(now);
            }
            delay.push(reference.preferred_speed.map(|_| series));
            present.push(here);
        }
        Ok(Self {
            ids,
            delay,
            present,
            delayed_threshold_s: config.delayed_threshold_s,
        })
    }

    /// Pedestrian ids covered, ascending.
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }

    /// Disturbance of each pedestrian accumulated over the robot records `records`.
    pub fn over(&self, records: Range<usize>) -> Vec<PedestrianDisturbance> {
        let delta = |series: &[f32]| {
            if records.is_empty() {
                return 0.0;
            }
            let before = records.start.checked_sub(1).map_or(0.0, |i| series[i]);
            series[records.end - 1] - before
        };
        self.ids
            .iter()
            .enumerate()
            .map(|(p, &id)| PedestrianDisturbance {
                id,
                present: self.present[p][records.clone()].iter().any(|&b| b),
                extra_time: self.delay[p].as_deref().map(delta),
            })
            .collect()
    }

    /// Extra time summed over pedestrians and the delayed share over `records`.
    pub fn total_over(&self, records: Range<usize>) -> DisturbanceTotals {
        let per = self.over(records);
        let counted: Vec<f32> = per
            .iter()
            .filter(|d| d.present)
            .filter_map(|d| d.extra_time)
            .collect();
        let delayed = counted
            .iter()
            .filter(|&&t| t > self.delayed_threshold_s)
            .count();
        DisturbanceTotals {
            extra_time: per.iter().filter_map(|d| d.extra_time).sum(),
            delayed_share: (!counted.is_empty()).then(|| delayed as f32 / counted.len() as f32),
        }
    }
}

fn build_references(
    frames: &[PedestrianFrame],
    config: &DisturbanceConfig,
) -> BTreeMap<u32, Reference> {
    let mut samples: BTreeMap<u32, Vec<(u64, f32, Point2<f32>)>> = BTreeMap::new();
    for f in frames {
        for p in &f.pedestrians {
            samples
                .entry(p.id)
                .or_default()
                .push((f.step, f.time, p.position()));
        }
    }
    samples
        .into_iter()
        .map(|(id, s)| {
            let mut arc = Vec::with_capacity(s.len());
            let mut points = Vec::new();
            let mut points_arc = Vec::new();
            let mut acc = 0.0;
            for (i, x) in s.iter().enumerate() {
                let step = if i > 0 {
                    (x.2 - s[i - 1].2).norm()
                } else {
                    0.0
                };
                acc += step;
                arc.push(acc);
                if i == 0 || step > 0.0 {
                    points.push(x.2);
                    points_arc.push(acc);
                }
            }
            let times: Vec<f32> = s.iter().map(|x| x.1).collect();
            let duration = times[times.len() - 1] - times[0];
            let preferred_speed = (duration > 0.0)
                .then(|| acc / duration)
                .filter(|v| *v >= config.min_preferred_speed && *v > 0.0);
            let reference = Reference {
                steps: s.iter().map(|x| x.0).collect(),
                times,
                arc,
                points,
                points_arc,
                preferred_speed,
            };
            (id, reference)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laps::tests::rec;
    use crate::trajectory_log::PedestrianRecord;
    use approx::assert_relative_eq;

    fn ped(id: u32, x: f32, y: f32) -> PedestrianRecord {
        PedestrianRecord {
            id,
            x,
            y,
            vx: 0.0,
            vy: 0.0,
        }
    }

    /// Counterfactual: pedestrian 1 walks along x at 1 m/s, x = step, steps 0..=10 (dt = 1 s).
    fn straight_walk() -> Vec<PedestrianFrame> {
        (0..=10)
            .map(|k| PedestrianFrame {
                step: k,
                time: (k + 1) as f32,
                pedestrians: vec![ped(1, k as f32, 0.0)],
            })
            .collect()
    }

    fn robot_run(positions: &[(f32, f32)]) -> Vec<StepRecord> {
        positions
            .iter()
            .enumerate()
            .map(|(k, &(x, y))| {
                let mut r = rec(k as u64, 0, false);
                r.time = (k + 1) as f32;
                r.pedestrians = vec![ped(1, x, y)];
                r
            })
            .collect()
    }

    fn series(robot: &[StepRecord], cf: &[PedestrianFrame], dt: f32) -> DisturbanceSeries {
        DisturbanceSeries::compute(robot, cf, dt, &DisturbanceConfig::default()).unwrap()
    }

    #[test]
    fn waiting_two_steps_costs_two_seconds() {
        // The pedestrian waits at x = 3 for steps 3, 4, 5, then walks on: x = k - 2.
        let pos: Vec<(f32, f32)> = (0..=10)
            .map(|k| ((k.min(3).max(k - 2)) as f32, 0.0))
            .collect();
        assert_eq!(pos[5].0, 3.0);
        assert_eq!(pos[10].0, 8.0);
        let s = series(&robot_run(&pos), &straight_walk(), 1.0);
        let all = s.over(0..11);
        assert_eq!(all.len(), 1);
        assert!(all[0].present);
        assert_relative_eq!(all[0].extra_time.unwrap(), 2.0, epsilon = 1e-5);
        // Split into laps of records 0..5 and 5..11: 1 s of delay in each,
        // neither above the 1 s threshold.
        assert_relative_eq!(s.total_over(0..5).extra_time, 1.0, epsilon = 1e-5);
        assert_relative_eq!(s.total_over(5..11).extra_time, 1.0, epsilon = 1e-5);
        assert_eq!(s.total_over(5..11).delayed_share, Some(0.0));
        assert_eq!(s.total_over(0..11).delayed_share, Some(1.0));
    }

    #[test]
    fn sidestep_costs_no_time() {
        // A 1 m sidestep at x = 4 projects back onto the route.
        let pos: Vec<(f32, f32)> = (0..=10)
            .map(|k| (k as f32, if k == 4 { 1.0 } else { 0.0 }))
            .collect();
        let s = series(&robot_run(&pos), &straight_walk(), 1.0);
        assert_relative_eq!(s.over(0..11)[0].extra_time.unwrap(), 0.0, epsilon = 1e-5);
    }

    #[test]
    fn arriving_late_after_the_counterfactual_left_still_counts() {
        // Robot run: the pedestrian waits 2 steps at the start, then walks to x = 10
        // and is still in the scene at steps 11 and 12, when the counterfactual one left.
        let pos: Vec<(f32, f32)> = (0..=12).map(|k| ((k - 2).max(0) as f32, 0.0)).collect();
        let s = series(&robot_run(&pos), &straight_walk(), 1.0);
        assert_relative_eq!(s.over(0..13)[0].extra_time.unwrap(), 2.0, epsilon = 1e-5);
    }

    #[test]
    fn a_scripted_stop_is_not_a_delay() {
        // Counterfactual: walks to x = 3 (t = 4), stands there until t = 7, walks on.
        let x = |k: i32| (k.min(3).max(k - 3)) as f32;
        let cf: Vec<PedestrianFrame> = (0..=12)
            .map(|k| PedestrianFrame {
                step: k as u64,
                time: (k + 1) as f32,
                pedestrians: vec![ped(1, x(k), 0.0)],
            })
            .collect();
        // Robot run: identical, so standing at x = 3 costs nothing.
        let pos: Vec<(f32, f32)> = (0..=12).map(|k| (x(k), 0.0)).collect();
        let s = series(&robot_run(&pos), &cf, 1.0);
        for k in 1..=13 {
            assert_relative_eq!(s.over(0..k)[0].extra_time.unwrap(), 0.0, epsilon = 1e-5);
        }
    }

    /// Regression: with the window counted in samples, a stop longer than
    /// the window froze the projection at the stop, and the delay then grew
    /// with the time (hundreds of seconds per lap in env3).
    #[test]
    fn a_stop_longer_than_the_search_window_does_not_freeze_progress() {
        // Walks 1 m/s to x = 3, stands 40 s (dt = 1 s), walks on to x = 13.
        let x = |k: i32| (k.min(3).max(k - 40)) as f32;
        let cf: Vec<PedestrianFrame> = (0..=53)
            .map(|k| PedestrianFrame {
                step: k as u64,
                time: (k + 1) as f32,
                pedestrians: vec![ped(1, x(k), 0.0)],
            })
            .collect();
        let pos: Vec<(f32, f32)> = (0..=53).map(|k| (x(k), 0.0)).collect();
        let s = series(&robot_run(&pos), &cf, 1.0);
        assert_relative_eq!(s.over(0..54)[0].extra_time.unwrap(), 0.0, epsilon = 1e-4);
        // Leaving the stop 3 s late is 3 s of delay, not more.
        let late: Vec<(f32, f32)> = (0..=53)
            .map(|k| (if k >= 43 { x(k - 3) } else { x(k) }, 0.0))
            .collect();
        let s = series(&robot_run(&late), &cf, 1.0);
        assert_relative_eq!(s.over(0..54)[0].extra_time.unwrap(), 3.0, epsilon = 1e-4);
    }

    #[test]
    fn undisturbed_pedestrian_scores_zero_and_unknown_ids_are_errors() {
        let pos: Vec<(f32, f32)> = (0..=10).map(|k| (k as f32, 0.0)).collect();
        let s = series(&robot_run(&pos), &straight_walk(), 1.0);
        let t = s.total_over(0..11);
        assert_relative_eq!(t.extra_time, 0.0, epsilon = 1e-6);
        assert_eq!(t.delayed_share, Some(0.0));
        let mut robot = robot_run(&pos);
        robot[3].pedestrians.push(ped(9, 0.0, 0.0));
        let err = DisturbanceSeries::compute(
            &robot,
            &straight_walk(),
            1.0,
            &DisturbanceConfig::default(),
        )
        .unwrap_err();
        assert_eq!(err, DisturbanceError::UnknownPedestrian { id: 9, step: 3 });
    }

    #[test]
    fn standing_pedestrian_has_no_extra_time() {
        let cf: Vec<PedestrianFrame> = (0..5)
            .map(|k| PedestrianFrame {
                step: k,
                time: k as f32,
                pedestrians: vec![ped(2, 1.0, 1.0)],
            })
            .collect();
        let mut robot = robot_run(&[(0.0, 0.0); 5]);
        for (k, r) in robot.iter_mut().enumerate() {
            r.pedestrians = vec![ped(2, 1.0 + 0.1 * k as f32, 1.0)];
        }
        let s = series(&robot, &cf, 1.0);
        let d = s.over(0..5)[0];
        assert_eq!(d.extra_time, None);
        assert_eq!(s.total_over(0..5).delayed_share, None);
    }

    /// Three pedestrians at 1.2 m/s (dt = 1/3 s, 30 s): 1 and 2 walk along a
    /// corridor at y = 0, 2 one metre behind 1; 3 walks along y = 10.
    /// `blocked(id)` gives the time (s) the robot run holds that pedestrian
    /// still, and from when.
    fn corridor(
        blocked: impl Fn(u32) -> Option<(f32, f32)>,
    ) -> (Vec<StepRecord>, Vec<PedestrianFrame>) {
        const DT: f32 = 1.0 / 3.0;
        const V: f32 = 1.2;
        let start = |id: u32| match id {
            1 => (1.0, 0.0),
            2 => (0.0, 0.0),
            _ => (0.0, 10.0),
        };
        let at = |id: u32, walked: f32| {
            let (x, y) = start(id);
            ped(id, x + V * walked, y)
        };
        let mut robot = Vec::new();
        let mut cf = Vec::new();
        for k in 0..90u64 {
            let t = (k + 1) as f32 * DT;
            cf.push(PedestrianFrame {
                step: k,
                time: t,
                pedestrians: (1..=3).map(|id| at(id, t)).collect(),
            });
            let mut r = rec(k, 0, false);
            r.time = t;
            r.pedestrians = (1..=3)
                .map(|id| {
                    let walked = match blocked(id) {
                        Some((from, hold)) if t > from => (t - hold).max(from),
                        _ => t,
                    };
                    at(id, walked)
                })
                .collect();
            robot.push(r);
        }
        (robot, cf)
    }

    #[test]
    fn robot_parked_away_from_every_route_scores_zero() {
        let (robot, cf) = corridor(|_| None);
        let s = series(&robot, &cf, 1.0 / 3.0);
        for d in s.over(0..90) {
            assert!(d.present);
            assert!(d.extra_time.unwrap().abs() < 1e-4, "{d:?}");
        }
        let t = s.total_over(0..90);
        assert!(t.extra_time.abs() < 1e-3);
        assert_eq!(t.delayed_share, Some(0.0));
    }

    #[test]
    fn robot_blocking_the_corridor_for_ten_seconds_delays_those_behind_by_ten() {
        // Pedestrian 1 meets the robot at t = 5 s and waits 10 s; pedestrian 2,
        // a metre behind, queues behind it from t = 5 s as well.
        let (robot, cf) = corridor(|id| (id != 3).then_some((5.0, 10.0)));
        let s = series(&robot, &cf, 1.0 / 3.0);
        let all = s.over(0..90);
        assert_relative_eq!(all[0].extra_time.unwrap(), 10.0, epsilon = 1e-3);
        assert_relative_eq!(all[1].extra_time.unwrap(), 10.0, epsilon = 1e-3);
        assert!(all[2].extra_time.unwrap().abs() < 1e-4);
        let t = s.total_over(0..90);
        assert_relative_eq!(t.extra_time, 20.0, epsilon = 2e-3);
        assert_relative_eq!(t.delayed_share.unwrap(), 2.0 / 3.0);
        // Split at t = 10 s (record 29): 5 s of the wait in each part.
        let first = s.over(0..30);
        assert_relative_eq!(first[0].extra_time.unwrap(), 5.0, epsilon = 1e-3);
        let second = s.over(30..90);
        assert_relative_eq!(second[0].extra_time.unwrap(), 5.0, epsilon = 1e-3);
    }

    #[test]
    fn bad_threshold_is_named() {
        let c = DisturbanceConfig {
            delayed_threshold_s: -1.0,
            ..DisturbanceConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(DisturbanceError::InvalidConfig {
                field: "delayed_threshold_s",
                ..
            })
        ));
    }
}
