//! What a grid report reads from one run directory.
//!
//! - `summary.json` of the evaluation (`eval/summary.json` of a `selfi
//!   train` run, `summary.json` of a `selfi eval` run): the mean of each
//!   metric over the evaluation laps;
//! - `trajectory.jsonl` beside it: the static contacts the controller made
//!   itself, by what it hit, and the interventions by trigger, both per
//!   evaluation lap;
//! - `laps.csv` of a training run: the interventions of each completed
//!   training lap (the paper's Fig. 5).
//!
//! **Contacts by kind.** A contact is a rising edge of the static-contact
//! flag on a step that is not teleoperated (the CO of the metrics, with the
//! previous record as reference). It is put down to the obstacle whose
//! surface is nearest to the robot's centre at that step, in the world the
//! log's header describes (its scenario with the small objects as placed,
//! [`crate::world_of_log`]): `wall`, `glass`, `furniture`, `thin_legged`
//! (chairs) or `small_object`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use selfi_sim::world::ObstacleKind;

use super::grid_error::GridError;
use crate::intervention::InterventionTrigger;
use crate::report::RunSummary;
use crate::trajectory_log::{RobotLog, read_trajectory};
use crate::world_of_log;

/// Contact kinds, in table order.
pub const CONTACT_KINDS: [&str; 5] = ["glass", "small_object", "thin_legged", "furniture", "wall"];

/// The contact kind of an obstacle kind.
pub fn contact_kind(kind: ObstacleKind) -> &'static str {
    match kind {
        ObstacleKind::Wall => "wall",
        ObstacleKind::Glass => "glass",
        ObstacleKind::Furniture => "furniture",
        ObstacleKind::Chair => "thin_legged",
        ObstacleKind::SmallObject => "small_object",
    }
}

/// Search radius for the obstacle behind a contact (m): the robot's body
/// touches it, so it is well within this.
const CONTACT_SEARCH_RADIUS: f32 = 2.0;

/// One finished run of a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// The run directory.
    pub dir: PathBuf,
    /// Number of evaluation laps.
    pub eval_laps: usize,
    /// Mean over the evaluation laps of each metric of `summary.json`.
    pub metrics: BTreeMap<String, f64>,
    /// Static contacts per evaluation lap by [`CONTACT_KINDS`].
    pub contacts_by_kind: BTreeMap<&'static str, f64>,
    /// Interventions per evaluation lap by trigger name.
    pub interventions_by_cause: BTreeMap<&'static str, f64>,
    /// Interventions of each completed training lap (training runs only).
    pub training_curve: Option<Vec<f64>>,
}

/// The folder holding the evaluation of the run in `dir`.
pub fn evaluation_dir(dir: &Path) -> PathBuf {
    let eval = dir.join("eval");
    if eval.is_dir() {
        eval
    } else {
        dir.to_path_buf()
    }
}

fn run_error(path: &Path, reason: impl Into<String>) -> GridError {
    GridError::Run {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

fn read_text(path: &Path) -> Result<String, GridError> {
    std::fs::read_to_string(path).map_err(|source| GridError::Io {
        path: path.to_path_buf(),
        source,
    })
}

impl RunResult {
    /// Reads the finished run in `dir`.
    ///
    /// # Errors
    ///
    /// [`GridError::Io`] if a file is missing, [`GridError::Run`] naming
    /// the file and what is wrong if one cannot be parsed.
    pub fn read(dir: &Path) -> Result<Self, GridError> {
        let eval = evaluation_dir(dir);
        let summary_path = eval.join("summary.json");
        let summary: RunSummary = serde_json::from_str(&read_text(&summary_path)?)
            .map_err(|e| run_error(&summary_path, format!("not a run summary: {e}")))?;
        let metrics = summary
            .summary
            .metrics
            .iter()
            .filter_map(|m| m.mean.map(|v| (m.name.clone(), v)))
            .collect();
        let laps = summary.laps.max(1) as f64;
        let log_path = eval.join("trajectory.jsonl");
        let log: RobotLog =
            read_trajectory(&log_path).map_err(|e| run_error(&log_path, e.to_string()))?;
        let (contacts, causes) = contacts_and_causes(&log, &log_path)?;
        let training_laps = dir.join("laps.csv");
        let training_curve = if dir.join("report.json").is_file() && training_laps.is_file() {
            Some(interventions_per_completed_lap(
                &read_text(&training_laps)?,
                &training_laps,
            )?)
        } else {
            None
        };
        Ok(Self {
            dir: dir.to_path_buf(),
            eval_laps: summary.laps,
            metrics,
            contacts_by_kind: contacts
                .into_iter()
                .map(|(k, n)| (k, n as f64 / laps))
                .collect(),
            interventions_by_cause: causes
                .into_iter()
                .map(|(k, n)| (k, n as f64 / laps))
                .collect(),
            training_curve,
        })
    }
}

/// Counts by name.
pub type Counts = BTreeMap<&'static str, u32>;

/// Static contacts by kind and interventions by trigger, counted over the log.
pub fn contacts_and_causes(log: &RobotLog, origin: &Path) -> Result<(Counts, Counts), GridError> {
    let (_, world) = world_of_log(&log.header, &origin.display().to_string())
        .map_err(|e| run_error(origin, e.to_string()))?;
    let mut contacts: Counts = CONTACT_KINDS.iter().map(|&k| (k, 0)).collect();
    let mut causes: Counts = InterventionTrigger::ALL
        .iter()
        .map(|t| (t.as_str(), 0))
        .collect();
    let mut previous_static = false;
    for r in &log.records {
        if let Some(trigger) = r.intervention {
            *causes.entry(trigger.as_str()).or_default() += 1;
        }
        let rising = r.contacts.static_obstacle && !previous_static;
        previous_static = r.contacts.static_obstacle;
        if !rising || r.teleoperated {
            continue;
        }
        let kind = world
            .nearest_static(r.position(), CONTACT_SEARCH_RADIUS)
            .map_or("wall", |(i, _)| contact_kind(world.obstacles()[i].kind));
        *contacts.entry(kind).or_default() += 1;
    }
    Ok((contacts, causes))
}

/// `Int` of every row of a training `laps.csv` whose `completed` is `true`.
pub fn interventions_per_completed_lap(text: &str, origin: &Path) -> Result<Vec<f64>, GridError> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| run_error(origin, format!("no `{name}` column in the header")))
    };
    let (int, completed) = (column("Int")?, column("completed")?);
    let mut curve = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        let row = i + 2;
        let (Some(value), Some(done)) = (fields.get(int), fields.get(completed)) else {
            return Err(run_error(origin, format!("line {row} has too few columns")));
        };
        if *done != "true" {
            continue;
        }
        let value: f64 = value
            .parse()
            .map_err(|_| run_error(origin, format!("line {row}: Int {value:?} is not a number")))?;
        curve.push(value);
    }
    Ok(curve)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_training_curve_keeps_completed_laps_only() {
        let text = "lap,Int,completed\n0,4,true\n1,2,true\n2,7,false\n";
        let curve = interventions_per_completed_lap(text, Path::new("laps.csv")).unwrap();
        assert_eq!(curve, vec![4.0, 2.0]);
        let e = interventions_per_completed_lap("lap,Int\n0,1\n", Path::new("laps.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("laps.csv") && e.contains("`completed`"), "{e}");
        let e = interventions_per_completed_lap("Int,completed\nx,true\n", Path::new("l.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("\"x\""), "{e}");
    }

    #[test]
    fn every_obstacle_kind_has_a_contact_kind_in_the_table() {
        for kind in [
            ObstacleKind::Wall,
            ObstacleKind::Glass,
            ObstacleKind::Furniture,
            ObstacleKind::Chair,
            ObstacleKind::SmallObject,
        ] {
            assert!(CONTACT_KINDS.contains(&contact_kind(kind)));
        }
    }
}
