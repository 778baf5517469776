//! Splitting a robot log into laps.
//!
//! A lap is a maximal run of consecutive records with the same `lap` index.
//! A lap is *completed* when its last record has `lap_completed = true`;
//! the last lap of a log may be incomplete (the run ended first). Rules,
//! checked here: the lap index only changes right after a record with
//! `lap_completed`, and then grows by exactly one; a record with
//! `lap_completed` is the last of its lap. The first lap may have any index
//! (a training log continued from an earlier session).

use std::ops::Range;

use crate::trajectory_log::StepRecord;

/// The records of one lap.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LapSpan {
    /// Lap index from the log.
    pub lap: u32,
    /// Indices of the lap's records in the log's record list.
    pub records: Range<usize>,
    /// Whether the robot completed the lap (last record has `lap_completed`).
    pub completed: bool,
}

/// A log whose lap indices are inconsistent.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("lap structure broken at step {step} (record {index}): {reason}")]
pub struct LapSplitError {
    /// Step index of the offending record.
    pub step: u64,
    /// Position of the record in the log's record list (0-based, header excluded).
    pub index: usize,
    /// What is inconsistent.
    pub reason: String,
}

/// Split `records` into laps, in order.
pub fn split_laps(records: &[StepRecord]) -> Result<Vec<LapSpan>, LapSplitError> {
    let mut laps: Vec<LapSpan> = Vec::new();
    for (i, r) in records.iter().enumerate() {
        let err = |reason: String| LapSplitError {
            step: r.step,
            index: i,
            reason,
        };
        match laps.last_mut() {
            Some(cur) if cur.lap == r.lap => {
                if cur.completed {
                    return Err(err(format!(
                        "lap {} was completed at the previous record but this record still has lap {}",
                        cur.lap, r.lap
                    )));
                }
                cur.records.end = i + 1;
                cur.completed = r.lap_completed;
            }
            Some(cur) => {
                if !cur.completed {
                    return Err(err(format!(
                        "lap changes from {} to {} without `lap_completed` on the previous record",
                        cur.lap, r.lap
                    )));
                }
                if r.lap != cur.lap + 1 {
                    return Err(err(format!("lap jumps from {} to {}", cur.lap, r.lap)));
                }
                laps.push(LapSpan {
                    lap: r.lap,
                    records: i..i + 1,
                    completed: r.lap_completed,
                });
            }
            None => laps.push(LapSpan {
                lap: r.lap,
                records: i..i + 1,
                completed: r.lap_completed,
            }),
        }
    }
    Ok(laps)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::trajectory_log::{ContactFlags, PoseRecord};
    use selfi_core::{Action, Events};

    /// A minimal record for lap tests.
    pub(crate) fn rec(step: u64, lap: u32, completed: bool) -> StepRecord {
        StepRecord {
            step,
            time: (step + 1) as f32,
            lap,
            lap_completed: completed,
            pose: PoseRecord::default(),
            action: Action::STOP,
            applied: Action::STOP,
            velocity: Action::STOP,
            pedestrians: vec![],
            contacts: ContactFlags::default(),
            on_uneven_floor: false,
            teleoperated: false,
            intervention: None,
            terminated: false,
            truncated: false,
            events: Events::default(),
        }
    }

    #[test]
    fn splits_into_completed_laps_and_a_trailing_partial_lap() {
        let log = [
            rec(0, 0, false),
            rec(1, 0, false),
            rec(2, 0, true),
            rec(3, 1, false),
            rec(4, 1, true),
            rec(5, 2, false),
        ];
        let laps = split_laps(&log).unwrap();
        assert_eq!(
            laps,
            vec![
                LapSpan {
                    lap: 0,
                    records: 0..3,
                    completed: true
                },
                LapSpan {
                    lap: 1,
                    records: 3..5,
                    completed: true
                },
                LapSpan {
                    lap: 2,
                    records: 5..6,
                    completed: false
                },
            ]
        );
        assert_eq!(split_laps(&[]).unwrap(), vec![]);
    }

    #[test]
    fn first_lap_may_start_above_zero() {
        let laps = split_laps(&[rec(100, 7, true), rec(101, 8, false)]).unwrap();
        assert_eq!(laps[0].lap, 7);
        assert_eq!(laps[1].records, 1..2);
    }

    #[test]
    fn inconsistent_laps_are_rejected_with_the_step() {
        let err = split_laps(&[rec(0, 0, false), rec(1, 1, false)]).unwrap_err();
        assert_eq!((err.step, err.index), (1, 1));
        assert!(err.reason.contains("without `lap_completed`"));
        let err = split_laps(&[rec(0, 0, true), rec(1, 2, false)]).unwrap_err();
        assert!(err.reason.contains("jumps from 0 to 2"));
        let err = split_laps(&[rec(0, 0, true), rec(1, 0, false)]).unwrap_err();
        assert!(err.reason.contains("still has lap 0"), "{err}");
    }
}
