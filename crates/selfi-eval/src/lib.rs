//! Evaluation of SELFI-rs runs (S10, S11): ground-truth trajectory logs,
//! the paper's per-lap metrics and the extra pedestrian-centred ones, the
//! shortest-path reference for SPL/STL, tables, and figures.
//!
//! Metrics read ground truth only, through the [`StaticMap`] trait (static
//! geometry) and the [`trajectory_log`] (per-step states), so they do not
//! depend on the simulator: any world that implements [`StaticMap`] and any
//! run that writes a `selfi-trajectory` log can be scored.

pub mod atomic;
pub mod episode;
pub mod evaluation;
pub mod figures;
pub mod geometry;
pub mod grid;
pub mod harness_error;
pub mod intervention;
pub mod jerk;
pub mod laps;
pub mod logged_world;
pub mod map_recording;
pub mod metrics;
pub mod occupancy_grid;
pub mod paper_table;
pub mod pedestrian_disturbance;
pub mod primitive_map;
pub mod report;
pub mod route_progress;
pub mod shortest_path;
pub mod static_map;
pub mod summary;
pub mod teleop_safety;
pub mod teleoperator;
pub mod trajectory_log;
pub mod world_map;

pub use atomic::{AtomicFile, AtomicWriteError, atomic_write};
pub use episode::{
    EpisodeConfig, EpisodeObserver, EpisodeOutcome, EpisodeStart, StepContext, run_episode,
    run_episode_with_log, start_episode,
};
pub use evaluation::{EvalConfig, EvalProgress, EvalReport, ScoredRun, run_evaluation, score_run};
pub use harness_error::HarnessError;
pub use laps::{LapSpan, LapSplitError, split_laps};
pub use logged_world::world_of_log;
pub use metrics::{LapMetrics, MetricsConfig, MetricsError, lap_metrics};
pub use occupancy_grid::OccupancyGrid;
pub use paper_table::{Better, TableColumn, TableRow, render_markdown_table};
pub use pedestrian_disturbance::{
    DisturbanceConfig, DisturbanceError, DisturbanceSeries, PedestrianDisturbance,
};
pub use primitive_map::{ObjectKind, PrimitiveMap};
pub use report::{
    ReportError, RunSummary, laps_csv, write_json, write_laps_csv, write_summary_json,
};
pub use shortest_path::{
    RoutePlan, ShortestPathConfig, ShortestPathError, plan_path, plan_route, shortest_lap_length,
};
pub use static_map::StaticMap;
pub use summary::{MetricRow, MetricStat, Summary};
pub use trajectory_log::{
    CounterfactualLog, PedestrianFrame, RobotLog, StepRecord, TrajectoryHeader, TrajectoryLogError,
    TrajectoryWriter, read_trajectory,
};
