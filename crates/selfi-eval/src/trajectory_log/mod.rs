//! The per-step ground-truth trajectory log (`selfi-trajectory`, version 2;
//! version 1 is still read).
//!
//! One run of the robot is one [JSON Lines](https://jsonlines.org) file,
//! UTF-8, one JSON object per line, `\n` line ends. Line 1 is the
//! [`TrajectoryHeader`]; every further line is one record. Two kinds of log
//! share the format and the header, told apart by the header's `kind`:
//!
//! - `"robot"`: one [`StepRecord`] per control step of the robot run.
//! - `"counterfactual"`: one [`PedestrianFrame`] per control step of the same
//!   scenario and pedestrian seed simulated **without the robot** (S2.4),
//!   used by the pedestrian-disturbance metric. It is a lighter record
//!   (step, time, pedestrians) because there is no robot; its header copies
//!   the robot run's header (scenario, seed, dt, ...) with `kind =
//!   "counterfactual"` and `controller = "none"`. By convention it is stored
//!   next to the robot log as `<name>.counterfactual.jsonl`.
//!
//! The log holds no wall-clock time: two runs with the same seed and config
//! produce byte-identical files. Numbers are SI units (m, s, rad, m/s,
//! rad/s), world frame, `theta` counter-clockwise from the world x axis.
//! Non-finite numbers are rejected by the writer and the reader.
//!
//! # Header (line 1)
//!
//! | field | type | meaning |
//! |---|---|---|
//! | `format` | string | always `"selfi-trajectory"` |
//! | `version` | integer | format version, `2` (`1` is still read: it has no `placed_objects`) |
//! | `kind` | `"robot"` \| `"counterfactual"` | what the records are |
//! | `scenario` | string | scenario name (e.g. `"env1"`) |
//! | `scenario_source` | string | full text of the scenario file, so `selfi score` can rebuild the world |
//! | `obstacle_set` | `"train"` \| `"unseen"` | which small-obstacle set was placed |
//! | `seed` | integer | episode seed (pedestrians and obstacles derive from it) |
//! | `controller` | string | controller / method name (`"none"` for counterfactual logs) |
//! | `dt` | number | control period (s), `1/3` by default |
//! | `body_radius` | number | robot body radius used for contacts (m), `0.3` |
//! | `footprint_radius` | number | footprint radius with margin `r_r` (m), `0.5` |
//! | `pedestrian_radius` | number | pedestrian body radius (m), `0.25` |
//! | `start_pose` | `{x, y, theta}` | robot pose at reset, before step 0 (m, rad) |
//! | `route` | `[[x, y], ...]` | route nodes of the closed loop in the world frame (m) |
//! | `placed_objects` | `[{label, kind, set, shape, height}]` | the scenario's small objects as placed in this run (after the episode's jitter; only the run's obstacle set and `always`), see [`PlacedObject`]; with `scenario_source` (walls, glass, furniture, mats) they are the whole static world |
//! | `labels` | object of strings | free-form tags (method, environment, phase, ...); optional, default `{}` |
//!
//! Unknown header fields are an error (they would be silently lost). A
//! reader first checks `format` and `version`, so a file of another format
//! or a newer version is refused with a message saying so.
//!
//! # Robot record (`kind = "robot"`, one per control step)
//!
//! A record describes the state **after** control step `step`, i.e. the time
//! interval `(time - dt, time]`; duration metrics count `dt` per record.
//!
//! | field | type | meaning |
//! |---|---|---|
//! | `step` | integer | control step index, strictly increasing (0-based) |
//! | `time` | number | time since reset at the end of the step (s) |
//! | `lap` | integer | lap index (0-based, non-decreasing) the step belongs to |
//! | `lap_completed` | bool | the robot completed lap `lap` at this step (the next record has `lap + 1`) |
//! | `pose` | `{x, y, theta}` | ground-truth robot pose (m, rad) |
//! | `action` | `{v, omega}` | command requested by the controller or teleoperator (m/s, rad/s) |
//! | `applied` | `{v, omega}` | command actually applied to the motors (after delay and dead zone) |
//! | `velocity` | `{v, omega}` | measured (lagged) body velocity |
//! | `pedestrians` | `[{id, x, y, vx, vy}]` | ground-truth pedestrian centres (m) and velocities (m/s) |
//! | `contacts` | `{static, pedestrian}` | bools: contact with a static obstacle / a pedestrian at any sub-step |
//! | `on_uneven_floor` | bool | robot centre on uneven floor (simulator's flag, for cross-checks) |
//! | `teleoperated` | bool | the step was driven by the (scripted) teleoperator |
//! | `intervention` | `null` \| `"pedestrian_contact"` \| `"stuck_in_contact"` \| `"stuck"` \| `"off_route"` \| `"collision"` | intervention triggered at this step (each trigger appears once; `collision` only under the `every_contact` rule) |
//! | `terminated` | bool | episode terminated at this step (MDP terminal) |
//! | `truncated` | bool | episode truncated at this step (time limit, intervention); never both |
//! | `events` | `{collision, bumpy}` | events from the robot's own sensors (bumper, IMU) |
//!
//! # Counterfactual record (`kind = "counterfactual"`)
//!
//! | field | type | meaning |
//! |---|---|---|
//! | `step` | integer | control step index, matching the robot log's `step` |
//! | `time` | number | time since reset (s) |
//! | `pedestrians` | `[{id, x, y, vx, vy}]` | as in the robot record |
//!
//! # Writing and reading
//!
//! [`TrajectoryWriter`] streams records through a buffered writer into
//! `<path>.tmp` and publishes the file on [`TrajectoryWriter::finish`]
//! (fsync + rename), so a reader never sees a half-written log.
//! [`read_trajectory`] validates the header and every line, reporting the
//! 1-based line number of a bad line.

pub mod error;
pub mod header;
pub mod log_kind;
pub mod placed_object;
pub mod reader;
pub mod record;
pub mod writer;

pub use error::TrajectoryLogError;
pub use header::{
    FORMAT_NAME, FORMAT_VERSION, OLDEST_READABLE_VERSION, ObstacleSet, TrajectoryHeader,
};
pub use log_kind::LogKind;
pub use placed_object::{PlacedObject, PlacedObjectKind};
pub use reader::{
    CounterfactualLog, RobotLog, TrajectoryLog, read_header, read_trajectory, read_trajectory_str,
};
pub use record::{
    ContactFlags, InterventionTrigger, LogRecord, PedestrianFrame, PedestrianRecord, PoseRecord,
    RecordIssue, StepFlags, StepRecord,
};
pub use writer::TrajectoryWriter;
