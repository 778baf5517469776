//! One episode of laps with interventions (SPEC S2.7, S10.3): the loop that
//! every evaluation (and, later, online training) runs.
//!
//! Each control step: the navigation stack turns the observation into a
//! [`ControlInput`]; the controller (or, during an intervention, the scripted
//! teleoperator) picks the command; the robot executes it; ground truth
//! updates route progress, laps and the intervention monitor; the step is
//! logged. At a trigger the robot is stopped where it is (the operator's
//! emergency stop: queued commands are dropped, [`emergency_stop`]) and the teleoperator takes
//! over on the next step; it plans on the world as placed in this episode
//! and sends only commands it can stop from without contact
//! ([`crate::teleop_safety`]). The last autonomous step before an intervention is *truncated*
//! (no bootstrap across the teleoperation gap), never terminated; the task is
//! continuing, so no step is ever terminated here.
//!
//! [`start_episode`] sets up what the loop runs in, the same for an
//! evaluation and for online training: the map-recording pass, the reset
//! simulator and navigation stack, and the header of the robot's log.

use nalgebra::Point2;
use selfi_core::{Action, DepthScan, GroundTruth, Observation, Robot, pose_theta};
use selfi_nav::{
    ControlInput, Controller, MapRecorderConfig, NavigationStack, NavigationStackConfig,
};
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;
use serde::{Deserialize, Serialize};

use crate::harness_error::HarnessError;
use crate::intervention::{
    InterventionConfig, InterventionMonitor, InterventionTrigger, MonitorSample,
};
use crate::map_recording::record_map;
use crate::occupancy_grid::OccupancyGrid;
use crate::route_progress::{ProgressTracker, RoutePolyline};
use crate::teleop_safety::StoppingCheck;
use crate::teleoperator::{ScriptedTeleoperator, TeleopConfig};
use crate::trajectory_log::{ContactFlags, LogKind, PlacedObject, PoseRecord, StepFlags};
use crate::{StepRecord, TrajectoryHeader, TrajectoryWriter};

/// Most laps of one episode: `1_000` (the paper drives 5 evaluation and 15
/// training laps).
pub const MAX_LAPS: usize = 1_000;

/// Longest robot-time limit of one episode: `86_400.0` s, one day (12 times
/// the paper's 2 hours; 259,200 control steps).
pub const MAX_EPISODE_TIME: f32 = 86_400.0;

/// How an episode runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Laps to drive, `1..=`[`MAX_LAPS`] (default: `5`, the paper's
    /// evaluation laps).
    pub laps: usize,
    /// Robot-time limit, in `(0, `[`MAX_EPISODE_TIME`]`]` s (default:
    /// `7200.0` s, the paper's 2 hours).
    pub max_time: f32,
    /// Intervention triggers.
    pub intervention: InterventionConfig,
    /// The scripted teleoperator.
    pub teleop: TeleopConfig,
    /// Clearance of the teleoperator's planning grid, robot body radius plus
    /// margin (default: `0.4` m). The grid is rasterised from the episode's
    /// world after its reset, i.e. with the small objects as placed.
    pub teleop_clearance: f32,
    /// Window of the ground-truth route-progress search (default: `3.0` m).
    pub progress_window: f32,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            laps: 5,
            max_time: 7200.0,
            intervention: InterventionConfig::default(),
            teleop: TeleopConfig::default(),
            teleop_clearance: 0.4,
            progress_window: 3.0,
        }
    }
}

impl EpisodeConfig {
    /// Check every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), HarnessError> {
        if !(1..=MAX_LAPS).contains(&self.laps) {
            return Err(HarnessError::Config(format!(
                "episode.laps: must be in 1..={MAX_LAPS} (got {})",
                self.laps
            )));
        }
        if !(self.max_time > 0.0 && self.max_time <= MAX_EPISODE_TIME) {
            return Err(HarnessError::Config(format!(
                "episode.max_time: must be in (0, {MAX_EPISODE_TIME}] s (got {})",
                self.max_time
            )));
        }
        if !(self.teleop_clearance >= 0.3 && self.teleop_clearance <= 1.0) {
            return Err(HarnessError::Config(format!(
                "episode.teleop_clearance: must be in [0.3, 1.0] m (got {})",
                self.teleop_clearance
            )));
        }
        if !(self.progress_window.is_finite() && self.progress_window > 0.0) {
            return Err(HarnessError::Config(format!(
                "episode.progress_window: must be > 0 m (got {})",
                self.progress_window
            )));
        }
        self.intervention.validate().map_err(HarnessError::Config)?;
        self.teleop.validate().map_err(HarnessError::Config)
    }
}

/// What one control step was, handed to an [`EpisodeObserver`].
#[derive(Debug)]
pub struct StepContext<'a> {
    /// Step index.
    pub step: u64,
    /// What the controller saw before acting.
    pub input: &'a ControlInput,
    /// The command executed.
    pub action: Action,
    /// Observation after the step.
    pub observation: &'a Observation,
    /// Ground truth after the step.
    pub ground_truth: &'a GroundTruth,
    /// Ground truth when `input` was computed, before the step.
    pub ground_truth_before: &'a GroundTruth,
    /// The offline reconstruction's depth scan
    /// ([`Simulator::reconstruction_depth`]) at the robot pose of
    /// `ground_truth_before`, i.e. the state `input` describes; present only
    /// when the observer asks for it ([`EpisodeObserver::wants_reconstruction`]).
    pub reconstruction: Option<&'a DepthScan>,
    /// Flags of the step (teleoperated, intervention, truncated, ...).
    pub flags: StepFlags,
}

/// Watches the steps of an episode (e.g. to store transitions for learning).
pub trait EpisodeObserver {
    /// Called after every control step.
    fn on_step(&mut self, step: &StepContext<'_>);

    /// Whether [`StepContext::reconstruction`] should be filled (default:
    /// `false`). It costs one more depth estimate per step and draws from the
    /// reconstruction's own random stream, so no other observation changes.
    fn wants_reconstruction(&self) -> bool {
        false
    }
}

/// An observer that does nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoObserver;

impl EpisodeObserver for NoObserver {
    fn on_step(&mut self, _step: &StepContext<'_>) {}
}

/// Progress report during an episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeProgress {
    /// Completed laps.
    pub laps: usize,
    /// Fraction of the current lap driven (0..1).
    pub lap_fraction: f32,
    /// Robot time (s).
    pub time: f32,
    /// Interventions so far.
    pub interventions: usize,
}

/// What an episode did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeOutcome {
    /// Control steps executed.
    pub steps: u64,
    /// Completed laps.
    pub laps: usize,
    /// Robot time (s).
    pub time: f32,
    /// Intervention triggers, in order, with the step they fired at.
    pub interventions: Vec<(u64, InterventionTrigger)>,
    /// Interventions completed by placing the robot by hand because the
    /// teleoperator found no path or timed out.
    pub carried: usize,
    /// Whether the episode stopped at `max_time` before its laps were done.
    pub timed_out: bool,
}

/// What [`start_episode`] set up: everything [`run_episode`] needs besides
/// the controller, the episode config and the log writer.
#[derive(Debug)]
pub struct EpisodeStart {
    /// The simulator, reset with the episode seed.
    pub sim: Simulator,
    /// Its first observation.
    pub first_observation: Observation,
    /// The navigation stack on the recorded topological map, reset.
    pub nav: NavigationStack,
    /// The header of the robot's trajectory log: the scenario (name and
    /// TOML source), obstacle set, seed and controller name, with the start
    /// pose and the route of the reset world.
    pub header: TrajectoryHeader,
}

/// Sets up one episode of `scenario` under `sim_config` from `seed`: records
/// the topological map ([`record_map`], with the teleoperator `teleop` and
/// `map_recorder`), builds and resets the simulator, builds the navigation
/// stack on the map with `navigation` and resets it, and writes the header
/// of the robot's log for `controller` (the name logged).
///
/// The steps run in this order and draw only from `seed`, so the same
/// arguments give the same episode.
///
/// # Errors
///
/// A [`HarnessError`] from the map recording, the simulator or the
/// navigation stack.
pub fn start_episode(
    scenario: &Scenario,
    sim_config: &SimConfig,
    seed: u64,
    teleop: &TeleopConfig,
    map_recorder: MapRecorderConfig,
    navigation: NavigationStackConfig,
    controller: String,
) -> Result<EpisodeStart, HarnessError> {
    let map = record_map(scenario, sim_config, seed, teleop, map_recorder)?;
    let mut sim = Simulator::new(scenario.clone(), sim_config.clone())?;
    let first_observation = sim.reset(seed)?;
    let mut nav = NavigationStack::new(map, navigation)?;
    nav.reset();
    let header = TrajectoryHeader::new(
        LogKind::Robot,
        scenario.name.clone(),
        scenario.to_toml_string(),
        sim_config.obstacle_set,
        seed,
        controller,
    )
    .with_start_pose(PoseRecord::from(&sim.truth().robot_pose))
    .with_route(sim.world().route.clone())
    .with_placed_objects(PlacedObject::small_objects_of(scenario, sim.world()));
    Ok(EpisodeStart {
        sim,
        first_observation,
        nav,
        header,
    })
}

/// Run one episode: the robot must have been reset already (`obs` is its
/// first observation) and `nav` reset for the episode.
#[allow(clippy::too_many_arguments)]
pub fn run_episode(
    sim: &mut Simulator,
    first_observation: Observation,
    nav: &mut NavigationStack,
    controller: &mut dyn Controller,
    config: &EpisodeConfig,
    log: &mut TrajectoryWriter<StepRecord>,
    observer: &mut dyn EpisodeObserver,
    progress: &mut dyn FnMut(EpisodeProgress),
) -> Result<EpisodeOutcome, HarnessError> {
    run_episode_with_log(
        sim,
        first_observation,
        nav,
        controller,
        config,
        Some(log),
        observer,
        progress,
    )
}

/// [`run_episode`] with the trajectory log optional: with `None` no
/// ground-truth log is written (e.g. data collection, where the observer
/// records everything it needs).
#[allow(clippy::too_many_arguments)]
pub fn run_episode_with_log(
    sim: &mut Simulator,
    first_observation: Observation,
    nav: &mut NavigationStack,
    controller: &mut dyn Controller,
    config: &EpisodeConfig,
    mut log: Option<&mut TrajectoryWriter<StepRecord>>,
    observer: &mut dyn EpisodeObserver,
    progress: &mut dyn FnMut(EpisodeProgress),
) -> Result<EpisodeOutcome, HarnessError> {
    config.validate()?;
    let route = RoutePolyline::new(sim.world().route.clone());
    let lap_length = route.length();
    let grid = OccupancyGrid::from_map(sim.world(), 0.1, config.teleop_clearance);
    let mut teleop = ScriptedTeleoperator::new(config.teleop, grid, route.clone());
    let mut tracker = ProgressTracker::new(route, config.progress_window);
    let mut monitor = InterventionMonitor::new(config.intervention);
    controller.reset();

    let mut obs = first_observation;
    let mut previous_action = Action::STOP;
    let mut outcome = EpisodeOutcome {
        steps: 0,
        laps: 0,
        time: 0.0,
        interventions: Vec::new(),
        carried: 0,
        timed_out: false,
    };
    let mut pending: Option<StepRecord> = None;
    // Lap index of the records being written; advances after a record that
    // completes a lap (driving, or being carried, past the start).
    let mut current_lap = 0usize;
    loop {
        let gt_before = sim.truth().clone();
        let input = nav.update(&obs, previous_action, Some(&gt_before));
        let reconstruction = observer
            .wants_reconstruction()
            .then(|| sim.reconstruction_depth());
        let teleoperated = teleop.is_active();
        let action = if teleoperated {
            let guard = StoppingCheck {
                robot: sim.robot(),
                map: sim.world(),
                pedestrians: &gt_before.pedestrians,
                margin: config.teleop.safety_margin,
            };
            match teleop.act(&gt_before, &guard) {
                Some(a) => a,
                None => {
                    hand_back(sim, &mut teleop, &mut tracker, &mut outcome)?;
                    monitor.restart();
                    controller.act(&input)
                }
            }
        } else {
            controller.act(&input)
        };
        let teleoperated = teleoperated && teleop.is_active();
        obs = sim.step(action)?;
        let gt = sim.truth().clone();
        let position: Point2<f32> = gt.robot_pose.translation.vector.into();
        let (cumulative, off_route) = tracker.update(position);
        let trigger = if teleoperated {
            None
        } else {
            let contacts = ContactFlags::from_contacts(&gt.contacts);
            monitor.check(&MonitorSample {
                time: gt.time,
                static_contact: contacts.static_obstacle,
                pedestrian_contact: contacts.pedestrian,
                progress: cumulative,
                distance_to_route: off_route,
            })
        };
        if let Some(t) = trigger {
            outcome.interventions.push((outcome.steps, t));
            emergency_stop(sim);
            if !teleop.engage(&gt, cumulative) {
                carry(sim, &mut teleop, &mut tracker, &mut outcome)?;
            }
        }
        let lap_completed = tracker.laps() > current_lap;
        let done_laps = tracker.laps() >= config.laps;
        let timed_out = gt.time >= config.max_time;
        let flags = StepFlags {
            lap_completed,
            teleoperated,
            intervention: trigger,
            terminated: false,
            truncated: trigger.is_some() || done_laps || timed_out,
        };
        if let Some(log) = log.as_deref_mut() {
            if let Some(prev) = pending.take() {
                log.write(&prev)?;
            }
            pending = Some(StepRecord::from_ground_truth(
                outcome.steps,
                current_lap as u32,
                &gt,
                action,
                obs.events,
                flags,
            ));
        }
        observer.on_step(&StepContext {
            step: outcome.steps,
            input: &input,
            action,
            observation: &obs,
            ground_truth: &gt,
            ground_truth_before: &gt_before,
            reconstruction: reconstruction.as_ref(),
            flags,
        });
        outcome.steps += 1;
        previous_action = action;
        current_lap = tracker.laps();
        progress(EpisodeProgress {
            laps: tracker.laps(),
            lap_fraction: (cumulative / lap_length).fract().max(0.0),
            time: gt.time,
            interventions: outcome.interventions.len(),
        });
        if done_laps || timed_out {
            outcome.timed_out = timed_out && !done_laps;
            break;
        }
    }
    if let (Some(log), Some(prev)) = (log, pending.take()) {
        log.write(&prev)?;
    }
    outcome.laps = tracker.laps();
    outcome.time = sim.time();
    Ok(outcome)
}

/// The operator's emergency stop at a takeover: the robot is put at rest
/// where it is, its queued command (the controller's last) dropped, so the
/// teleoperator starts from rest. A body touching an obstacle (its surface a
/// few micrometres inside the contact distance) is first eased out of the
/// contact, by at most 1 cm, in the direction of most clearance.
fn emergency_stop(sim: &mut Simulator) {
    let pose = sim.truth().robot_pose;
    if sim.set_robot_pose(pose).is_ok() {
        return;
    }
    let p: Point2<f32> = pose.translation.vector.into();
    let theta = pose_theta(&pose);
    for r in [0.001f32, 0.003, 0.01] {
        let mut candidates: Vec<(f32, Point2<f32>)> = (0..16)
            .map(|k| {
                let a = k as f32 / 16.0 * std::f32::consts::TAU;
                let q = p + nalgebra::Vector2::new(a.cos(), a.sin()) * r;
                (sim.world().distance_to_static(q, 1.0), q)
            })
            .collect();
        candidates.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, q) in candidates {
            if sim
                .set_robot_pose(selfi_core::pose_from_xyt(q.x, q.y, theta))
                .is_ok()
            {
                return;
            }
        }
    }
}

/// The teleoperator stopped driving: if it timed out before the rejoin
/// point, place the robot there by hand (counted as carried).
fn hand_back(
    sim: &mut Simulator,
    teleop: &mut ScriptedTeleoperator,
    tracker: &mut ProgressTracker,
    outcome: &mut EpisodeOutcome,
) -> Result<(), HarnessError> {
    if !teleop.reached(sim.truth()) {
        carry(sim, teleop, tracker, outcome)?;
    }
    Ok(())
}

/// Place the robot on the route at the teleoperator's rejoin point, facing
/// along the route, trying points further ahead until one is free.
fn carry(
    sim: &mut Simulator,
    teleop: &mut ScriptedTeleoperator,
    tracker: &mut ProgressTracker,
    outcome: &mut EpisodeOutcome,
) -> Result<(), HarnessError> {
    let route = tracker.route().clone();
    let mut s = teleop.rejoin_progress().max(tracker.cumulative());
    for _ in 0..400 {
        let p = route.point_at(s);
        let q = route.point_at(s + 0.3);
        let heading = (q.y - p.y).atan2(q.x - p.x);
        let pose = selfi_core::pose_from_xyt(p.x, p.y, heading);
        if sim.set_robot_pose(pose).is_ok() {
            outcome.carried += 1;
            tracker.jump_to(s);
            debug_assert!(pose_theta(&pose).is_finite());
            return Ok(());
        }
        s += 0.25;
    }
    Err(HarnessError::Config(
        "no free pose on the route to carry the robot to".into(),
    ))
}
