//! Run reports on disk: `laps.csv` (one row per lap) and `summary.json`.
//!
//! Every file is written atomically ([`crate::atomic_write`]).
//!
//! `laps.csv`: comma-separated, header line, `\n` line ends. Columns: `lap`
//! then [`LapMetrics::COLUMNS`] in order: `IDV,NCO,UFS,CP,CO,Int,SPL,STL`
//! (paper order), `min_ped_dist,jerk_linear,jerk_angular,ped_extra_time,
//! ped_delayed_share` (S10.2), `lap_time,path_length,shortest_length,completed`,
//! `driven_share`.
//! Units as in [`crate::metrics`]. Numbers are printed in the shortest form
//! that reads back to the same `f32`; a missing value is an empty field;
//! `completed` is `true` or `false`.
//!
//! `summary.json`: a [`RunSummary`]: the run's identity from the log header
//! and a [`Summary`] over its laps (pretty-printed JSON, trailing newline).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::trajectory_log::{ObstacleSet, TrajectoryHeader};
use crate::{AtomicWriteError, LapMetrics, Summary, atomic_write};

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Writing the file failed.
    #[error(transparent)]
    Write(#[from] AtomicWriteError),
    /// Serialising to JSON failed.
    #[error("cannot serialise `{}` to JSON: {source}", path.display())]
    Json {
        /// The file being written.
        path: PathBuf,
        /// The serde error.
        #[source]
        source: serde_json::Error,
    },
}

/// Content of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Controller / method.
    pub controller: String,
    /// Episode seed.
    pub seed: u64,
    /// Obstacle set.
    pub obstacle_set: ObstacleSet,
    /// Labels of the log header.
    pub labels: BTreeMap<String, String>,
    /// Number of laps (including an incomplete last lap).
    pub laps: usize,
    /// Number of completed laps.
    pub completed_laps: usize,
    /// Statistics over the laps.
    pub summary: Summary,
}

impl RunSummary {
    /// Summary of the laps of the run described by `header`.
    pub fn new(header: &TrajectoryHeader, laps: &[LapMetrics]) -> Self {
        Self {
            scenario: header.scenario.clone(),
            controller: header.controller.clone(),
            seed: header.seed,
            obstacle_set: header.obstacle_set,
            labels: header.labels.clone(),
            laps: laps.len(),
            completed_laps: laps.iter().filter(|l| l.completed).count(),
            summary: Summary::of(laps),
        }
    }
}

/// The text of `laps.csv`.
pub fn laps_csv(laps: &[LapMetrics]) -> String {
    let mut out = String::from("lap");
    for c in LapMetrics::COLUMNS {
        out.push(',');
        out.push_str(c);
    }
    out.push('\n');
    for lap in laps {
        let _ = write!(out, "{}", lap.lap);
        let f = |x: f32| x.to_string();
        let o = |x: Option<f32>| x.map(|v| v.to_string()).unwrap_or_default();
        let cells = [
            f(lap.idv),
            f(lap.nco),
            f(lap.ufs),
            lap.cp.to_string(),
            lap.co.to_string(),
            lap.int.to_string(),
            f(lap.spl),
            f(lap.stl),
            o(lap.min_ped_dist),
            o(lap.jerk_linear),
            o(lap.jerk_angular),
            o(lap.ped_extra_time),
            o(lap.ped_delayed_share),
            f(lap.lap_time),
            f(lap.path_length),
            f(lap.shortest_length),
            lap.completed.to_string(),
            o(lap.driven_share),
        ];
        debug_assert_eq!(cells.len(), LapMetrics::COLUMNS.len());
        for c in cells {
            out.push(',');
            out.push_str(&c);
        }
        out.push('\n');
    }
    out
}

/// Write `laps.csv` atomically.
pub fn write_laps_csv(path: impl AsRef<Path>, laps: &[LapMetrics]) -> Result<(), ReportError> {
    atomic_write(path, laps_csv(laps).as_bytes())?;
    Ok(())
}

/// Write any value as pretty JSON with a trailing newline, atomically.
pub fn write_json(path: impl AsRef<Path>, value: &impl Serialize) -> Result<(), ReportError> {
    let path = path.as_ref();
    let mut text = serde_json::to_string_pretty(value).map_err(|source| ReportError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    text.push('\n');
    atomic_write(path, text.as_bytes())?;
    Ok(())
}

/// Write `summary.json` atomically.
pub fn write_summary_json(path: impl AsRef<Path>, summary: &RunSummary) -> Result<(), ReportError> {
    write_json(path, summary)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::atomic::test_dir::scratch_dir;
    use crate::trajectory_log::LogKind;

    pub(crate) fn lap(i: u32, idv: f32, completed: bool) -> LapMetrics {
        LapMetrics {
            lap: i,
            idv,
            nco: 1.5,
            ufs: 0.0,
            cp: 1,
            co: 0,
            int: 2,
            spl: 0.75,
            stl: 0.5,
            min_ped_dist: Some(0.8),
            jerk_linear: Some(0.25),
            jerk_angular: None,
            ped_extra_time: None,
            ped_delayed_share: None,
            lap_time: 120.0,
            path_length: 60.5,
            shortest_length: 55.0,
            completed,
            driven_share: Some(0.5),
        }
    }

    #[test]
    fn csv_columns_in_paper_order() {
        let text = laps_csv(&[lap(0, 7.25, true), lap(1, 3.0, false)]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "lap,IDV,NCO,UFS,CP,CO,Int,SPL,STL,min_ped_dist,jerk_linear,jerk_angular,ped_extra_time,\
             ped_delayed_share,lap_time,path_length,shortest_length,completed,driven_share"
        );
        assert_eq!(
            lines[1],
            "0,7.25,1.5,0,1,0,2,0.75,0.5,0.8,0.25,,,,120,60.5,55,true,0.5"
        );
        assert_eq!(lines[2].split(',').count(), 19);
        assert!(lines[2].ends_with(",false,0.5"));
    }

    #[test]
    fn files_are_written_and_parse_back() {
        let dir = scratch_dir("report");
        let laps = [lap(0, 2.0, true), lap(1, 4.0, true)];
        write_laps_csv(dir.join("laps.csv"), &laps).unwrap();
        let header = TrajectoryHeader::new(
            LogKind::Robot,
            "env1",
            "src",
            ObstacleSet::Unseen,
            3,
            "selfi",
        );
        let summary = RunSummary::new(&header, &laps);
        write_summary_json(dir.join("summary.json"), &summary).unwrap();
        let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
        let back: RunSummary = serde_json::from_str(&text).unwrap();
        assert_eq!(back, summary);
        assert_eq!(back.completed_laps, 2);
        assert_eq!(back.summary.mean("IDV"), Some(3.0));
        assert_eq!(back.summary.get("jerk_angular").unwrap().n, 0);
        assert_eq!(
            std::fs::read_to_string(dir.join("laps.csv"))
                .unwrap()
                .lines()
                .count(),
            3
        );
    }
}
