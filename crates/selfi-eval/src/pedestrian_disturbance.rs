//! Pedestrian disturbance versus the counterfactual run without the robot (S10.2).
//!
//! The counterfactual run (same scenario and pedestrian seed, no robot) gives
//! each pedestrian's undisturbed path `c(t)`. In the robot run the same
//! pedestrian walks `x(t)`. For each pedestrian and each robot record `k`:
//!
//! - **Reference progress** `s_c(k)`: arc length of `c` walked up to step
//!   `k`. After the pedestrian left the counterfactual scene it continues
//!   virtually at its preferred speed: `s_c = L + v_pref (t_k - t_end)`.
//! - **Actual progress** `s_r(k)`: arc length of the projection of `x_k` onto
//!   the polyline `c`, searched forward from the previous projection within
//!   `projection_window_s` of counterfactual walking (monotone, so a path
//!   that crosses itself is not short-cut).
//! - **Walked distance** `w(k)`: path length of `x` up to `k`.
//! - **Preferred speed** `v_pref`: the pedestrian's mean counterfactual
//!   speed, `L / (t_end - t_start)`.
//!
//! Both quantities are counted from the pedestrian's first appearance in the
//! robot run (index 0 below):
//!
//! - **extra path length** (m) = `w(k) - (s_r(k) - s_r(0))`: distance walked
//!   beyond the progress made along the undisturbed path (detours, dodging,
//!   shuffling in place).
//! - **extra time** (s) = `((s_c(k) - s_c(0)) - (s_r(k) - s_r(0))) / v_pref`:
//!   the progress deficit against the undisturbed self, in seconds of
//!   walking (waiting, slowing down). `None` for a pedestrian whose
//!   `v_pref` is below `min_preferred_speed` (a standing person cannot be
//!   delayed in this sense); its extra path still counts.
//!
//! Values are frozen while the pedestrian is absent from the robot run. The
//! disturbance of a lap is the increase of these cumulative values over the
//! lap's records, summed over pedestrians; laps therefore add up to the run.

use std::collections::BTreeMap;
use std::ops::Range;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::trajectory_log::{PedestrianFrame, StepRecord};

/// Configuration of the disturbance measure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceConfig {
    /// How far ahead along the counterfactual path the projection searches,
    /// in seconds of counterfactual walking (default: `5.0` s).
    pub projection_window_s: f32,
    /// Pedestrians slower than this in the counterfactual run get no extra
    /// time (default: `0.1` m/s).
    pub min_preferred_speed: f32,
}

impl Default for DisturbanceConfig {
    fn default() -> Self {
        Self {
            projection_window_s: 5.0,
            min_preferred_speed: 0.1,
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
        Ok(())
    }
}

/// Disturbance of one pedestrian over a range of records.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PedestrianDisturbance {
    /// Pedestrian id.
    pub id: u32,
    /// Extra path length (m).
    pub extra_path: f32,
    /// Extra time (s); `None` for a pedestrian without a usable preferred speed.
    pub extra_time: Option<f32>,
}

/// Cumulative disturbance of every pedestrian at every robot record.
#[derive(Debug, Clone, PartialEq)]
pub struct DisturbanceSeries {
    /// Pedestrian ids, ascending.
    ids: Vec<u32>,
    /// `extra_path[p][k]`: cumulative extra path of pedestrian `p` at record `k` (m).
    extra_path: Vec<Vec<f32>>,
    /// `extra_time[p][k]`: cumulative extra time (s), `None` without preferred speed.
    extra_time: Vec<Option<Vec<f32>>>,
}

/// The undisturbed path of one pedestrian.
struct Reference {
    steps: Vec<u64>,
    points: Vec<Point2<f32>>,
    /// Arc length at each point (m).
    arc: Vec<f32>,
    end_time: f32,
    preferred_speed: Option<f32>,
}

impl Reference {
    fn length(&self) -> f32 {
        *self.arc.last().unwrap_or(&0.0)
    }

    /// Index of the last sample at or before `step`.
    fn index_at(&self, step: u64) -> Option<usize> {
        self.steps.partition_point(|&s| s <= step).checked_sub(1)
    }

    /// Reference progress `s_c` at robot step `step`, time `time`.
    fn progress_at(&self, step: u64, time: f32) -> f32 {
        match self.index_at(step) {
            None => 0.0,
            Some(i) if i + 1 == self.steps.len() && step > self.steps[i] => {
                self.length()
                    + self.preferred_speed.unwrap_or(0.0) * (time - self.end_time).max(0.0)
            }
            Some(i) => self.arc[i],
        }
    }

    /// Projection of `p` on segments `lo..hi` (clamped): `(segment, arc length)`.
    fn project(&self, p: Point2<f32>, lo: usize, hi: usize) -> (usize, f32) {
        let n_seg = self.points.len().saturating_sub(1);
        if n_seg == 0 {
            return (0, 0.0);
        }
        let hi = hi.min(n_seg - 1);
        let lo = lo.min(hi);
        let mut best = (lo, self.arc[lo], f32::INFINITY);
        for i in lo..=hi {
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
                best = (i, self.arc[i] + t * len2.sqrt(), d);
            }
        }
        (best.0, best.1)
    }
}

/// Robot-run state of one pedestrian.
struct Tracker {
    first_sr: f32,
    first_sc: f32,
    walked: f32,
    cursor: usize,
    s_r: f32,
    last: Point2<f32>,
}

impl DisturbanceSeries {
    /// Compute the cumulative disturbance for every record of `robot`;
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
        let window = ((config.projection_window_s / dt).ceil() as usize).max(1);
        let ids: Vec<u32> = references.keys().copied().collect();
        let mut extra_path = Vec::with_capacity(ids.len());
        let mut extra_time = Vec::with_capacity(ids.len());
        for id in &ids {
            let reference = &references[id];
            let mut tracker: Option<Tracker> = None;
            let (mut path_series, mut time_series) = (
                Vec::with_capacity(robot.len()),
                Vec::with_capacity(robot.len()),
            );
            let (mut path_now, mut time_now) = (0.0f32, 0.0f32);
            for r in robot {
                if let Some(ped) = r.pedestrians.iter().find(|p| p.id == *id) {
                    let x = ped.position();
                    let s_c = reference.progress_at(r.step, r.time);
                    let t = match tracker.as_mut() {
                        None => {
                            let centre = reference.index_at(r.step).unwrap_or(0);
                            let (cursor, s_r) = reference.project(
                                x,
                                centre.saturating_sub(window),
                                centre + window,
                            );
                            tracker.insert(Tracker {
                                first_sr: s_r,
                                first_sc: s_c,
                                walked: 0.0,
                                cursor,
                                s_r,
                                last: x,
                            })
                        }
                        Some(t) => {
                            t.walked += (x - t.last).norm();
                            t.last = x;
                            let (cursor, s) = reference.project(x, t.cursor, t.cursor + window);
                            t.cursor = cursor;
                            t.s_r = t.s_r.max(s);
                            t
                        }
                    };
                    let progress = t.s_r - t.first_sr;
                    path_now = t.walked - progress;
                    if let Some(v) = reference.preferred_speed {
                        time_now = ((s_c - t.first_sc) - progress) / v;
                    }
                }
                path_series.push(path_now);
                time_series.push(time_now);
            }
            extra_path.push(path_series);
            extra_time.push(reference.preferred_speed.map(|_| time_series));
        }
        Ok(Self {
            ids,
            extra_path,
            extra_time,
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
                extra_path: delta(&self.extra_path[p]),
                extra_time: self.extra_time[p].as_deref().map(delta),
            })
            .collect()
    }

    /// Sum over pedestrians of `(extra path m, extra time s)` over `records`.
    pub fn total_over(&self, records: Range<usize>) -> (f32, f32) {
        self.over(records).iter().fold((0.0, 0.0), |(p, t), d| {
            (p + d.extra_path, t + d.extra_time.unwrap_or(0.0))
        })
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
            let points: Vec<Point2<f32>> = s.iter().map(|x| x.2).collect();
            let mut arc = Vec::with_capacity(points.len());
            let mut acc = 0.0;
            for (i, p) in points.iter().enumerate() {
                if i > 0 {
                    acc += (p - points[i - 1]).norm();
                }
                arc.push(acc);
            }
            let (start_time, end_time) = (s[0].1, s[s.len() - 1].1);
            let duration = end_time - start_time;
            let preferred_speed = (duration > 0.0)
                .then(|| acc / duration)
                .filter(|v| *v >= config.min_preferred_speed && *v > 0.0);
            let reference = Reference {
                steps: s.iter().map(|x| x.0).collect(),
                points,
                arc,
                end_time,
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
                r.pedestrians = vec![ped(1, x, y)];
                r
            })
            .collect()
    }

    #[test]
    fn waiting_two_steps_costs_two_seconds_and_no_path() {
        // The pedestrian waits at x = 3 for steps 3, 4, 5, then walks on: x = k - 2.
        let pos: Vec<(f32, f32)> = (0..=10)
            .map(|k| ((k.min(3).max(k - 2)) as f32, 0.0))
            .collect();
        assert_eq!(pos[5].0, 3.0);
        assert_eq!(pos[10].0, 8.0);
        let s = DisturbanceSeries::compute(
            &robot_run(&pos),
            &straight_walk(),
            1.0,
            &DisturbanceConfig::default(),
        )
        .unwrap();
        let all = s.over(0..11);
        assert_eq!(all.len(), 1);
        assert_relative_eq!(all[0].extra_time.unwrap(), 2.0, epsilon = 1e-5);
        assert_relative_eq!(all[0].extra_path, 0.0, epsilon = 1e-5);
        // Split into laps of records 0..5 and 5..11: 1 s of delay in each.
        assert_relative_eq!(s.total_over(0..5).1, 1.0, epsilon = 1e-5);
        assert_relative_eq!(s.total_over(5..11).1, 1.0, epsilon = 1e-5);
    }

    #[test]
    fn sidestep_costs_the_extra_path_and_no_time() {
        // A 1 m sidestep at x = 4: two legs of sqrt(2) instead of 2 m.
        let pos: Vec<(f32, f32)> = (0..=10)
            .map(|k| (k as f32, if k == 4 { 1.0 } else { 0.0 }))
            .collect();
        let s = DisturbanceSeries::compute(
            &robot_run(&pos),
            &straight_walk(),
            1.0,
            &DisturbanceConfig::default(),
        )
        .unwrap();
        let d = s.over(0..11)[0];
        assert_relative_eq!(d.extra_path, 2.0 * 2f32.sqrt() - 2.0, epsilon = 1e-5);
        assert_relative_eq!(d.extra_time.unwrap(), 0.0, epsilon = 1e-5);
    }

    #[test]
    fn arriving_late_after_the_counterfactual_left_still_counts() {
        // Robot run: the pedestrian waits 2 steps at the start, then walks to x = 10
        // and is still in the scene at steps 11 and 12, when the counterfactual one left.
        let pos: Vec<(f32, f32)> = (0..=12).map(|k| ((k - 2).max(0) as f32, 0.0)).collect();
        let s = DisturbanceSeries::compute(
            &robot_run(&pos),
            &straight_walk(),
            1.0,
            &DisturbanceConfig::default(),
        )
        .unwrap();
        assert_relative_eq!(s.over(0..13)[0].extra_time.unwrap(), 2.0, epsilon = 1e-5);
    }

    #[test]
    fn undisturbed_pedestrian_scores_zero_and_unknown_ids_are_errors() {
        let pos: Vec<(f32, f32)> = (0..=10).map(|k| (k as f32, 0.0)).collect();
        let s = DisturbanceSeries::compute(
            &robot_run(&pos),
            &straight_walk(),
            1.0,
            &DisturbanceConfig::default(),
        )
        .unwrap();
        assert_eq!(s.total_over(0..11), (0.0, 0.0));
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
        let s =
            DisturbanceSeries::compute(&robot, &cf, 1.0, &DisturbanceConfig::default()).unwrap();
        let d = s.over(0..5)[0];
        assert_eq!(d.extra_time, None);
        // Shuffled 0.4 m with no progress along a zero-length reference.
        assert_relative_eq!(d.extra_path, 0.4, epsilon = 1e-5);
    }
}
