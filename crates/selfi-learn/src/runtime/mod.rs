//! The online runtime (SPEC S1.2, S8, S12): the robot and learner roles
//! behind a [`link`], the deterministic update schedule, and the one online
//! training loop every method runs ([`online_run`]); each role alone for
//! separate processes ([`robot_run`], [`learner_run`], a fleet's learner in
//! [`fleet_learner`]).

pub mod fleet_learner;
pub mod in_process;
pub mod learner_role;
pub mod learner_run;
pub mod link;
pub mod message_validation;
pub mod messages;
pub mod method_factory;
pub mod online_checkpoint;
pub mod online_config;
pub mod online_run;
pub mod qbar_map;
pub mod robot_role;
pub mod robot_run;
pub mod runtime_error;
pub mod training_figures;
pub mod update_schedule;

pub use fleet_learner::{
    FleetConfig, FleetMode, FleetProgress, resume_fleet_learner, run_fleet_learner,
};
pub use in_process::{InProcessLearnerLink, InProcessRobotLink, in_process_fleet, in_process_link};
pub use learner_role::{LearnerConfig, LearnerProgress, LearnerRole, UpdateRow};
pub use learner_run::{
    LEARNER_REPORT, LearnerInputs, LearnerReport, LearnerRunProgress, load_learner_inputs,
    run_learner,
};
pub use link::{LearnerLink, LinkError, LinkStats, RobotLink};
pub use message_validation::{MessageLimits, Rejection};
pub use messages::{
    LearnerMessage, LearnerStatus, RobotMessage, RobotStatus, SCHEMA_VERSION, TransitionMessage,
    WeightsMessage,
};
pub use method_factory::build_method;
pub use online_checkpoint::{
    CHECKPOINT_FILE, LearnerCheckpoint, RunCheckpoint, read_learner_checkpoint,
    read_run_checkpoint, write_learner_checkpoint, write_run_checkpoint,
};
pub use online_config::{BatchComposition, FinalEvaluation, OnlineConfig, OnlineMethod};
pub use online_run::{
    OnlinePaths, OnlineProgress, OnlineReport, RunControl, evaluation_config, run_online_training,
    run_online_training_with,
};
pub use qbar_map::{QbarPoint, qbar_map_svg, qbar_points, write_qbar_map};
pub use robot_role::{
    EpisodeAborted, Interrupt, RobotConfig, RobotController, RobotObserver, RobotRole,
    RobotSnapshot, RobotStats, VersionSwap, WeightSync,
};
pub use robot_run::{
    ROBOT_REPORT, RobotPaths, RobotProgress, RobotReport, load_robot_policy, run_robot,
};
pub use runtime_error::RuntimeError;
pub use update_schedule::UpdateSchedule;
