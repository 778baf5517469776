//! The embedded simulator: a scenario's building, the robot, the crowd and
//! the robot's sensors, stepped at the control rate behind [`selfi_core::Robot`].
//!
//! One control step ([`CONTROL_DT`] = 1/3 s) runs [`PHYSICS_SUBSTEPS`] physics
//! sub-steps of 1/30 s; in each, the robot moves first (checked against
//! static geometry and the pedestrians' current positions), then the crowd
//! (checked against the robot's new position). The sensors then observe the
//! end state.
//!
//! # Contacts
//!
//! Nothing ever interpenetrates (up to float rounding): a robot sub-step move
//! that would overlap static geometry or a pedestrian stops at the time of
//! impact, zeroes the velocity and fires the bumper (`ContactKind::Static` or
//! `ContactKind::Pedestrian`); a pedestrian move that would overlap slides
//! along the obstacle (or the robot's body) or is dropped. A pedestrian's own
//! move is never a contact: they stop at the robot's body rather than walk
//! into it, so a robot that stands still is never touched, and a contact with
//! a pedestrian is always the robot driving into them (SPEC S2.4: pedestrians
//! react late, with bounded deceleration, and some notice the robot only
//! within about 1 m; see [`crate::crowd::CrowdConfig`]).
//! `GroundTruth::contacts` lists each kind touched during the step once;
//! `Observation::events.collision` is set when it is not empty;
//! `Observation::bumper` is whether a contact happened in the step's last
//! sub-step (still pressing).
//!
//! # Determinism
//!
//! Same scenario + same [`SimConfig`] + same seed + same commands give
//! bitwise-identical ground truth and observations. Every random source has its
//! own ChaCha8 stream of the episode seed: the crowd ([`crate::crowd::CROWD_RNG_STREAM`]
//! and [`crate::crowd::ATTENTION_RNG_STREAM`]),
//! each sensor, and the world's small-object jitter; so, e.g., the crowd never
//! depends on sensor noise, and with `robot_present = false` not on the robot.

use std::time::Instant;

use nalgebra::Point2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use selfi_core::constants::{
    CONTROL_DT, PEDESTRIAN_HEIGHT, PEDESTRIAN_RADIUS, PHYSICS_SUBSTEPS, ROBOT_BODY_RADIUS,
};
use selfi_core::{
    Action, CameraFrame, ContactKind, DepthScan, Events, GroundTruth, Observation, Pose2, Robot,
    RobotError, relative_pose,
};

use crate::crowd::{Crowd, RobotAgent, push_out_of_static};
use crate::render::{PanoramaRenderer, PedestrianAppearance};
use crate::robot_dynamics::RobotDynamics;
use crate::scenario::Scenario;
use crate::sensors::{
    DepthEstimator, DepthSource, Imu, MarkerDetector, PedestrianDetector, VisualOdometry,
};
use crate::sim_config::SimConfig;
use crate::sim_error::SimError;
use crate::step_timings::StepTimings;
use crate::world::StaticWorld;

/// Duration of one physics sub-step (s): `CONTROL_DT / PHYSICS_SUBSTEPS` = 1/30 s.
pub const SUBSTEP_DT: f32 = CONTROL_DT / PHYSICS_SUBSTEPS as f32;

/// How far beyond its body the robot's static clearance is probed at the
/// start of a step (m); covers a full step at 0.5 m/s.
const STATIC_CLEARANCE_PROBE: f32 = 0.25;

/// Safety skin on the static clearance shortcut (m): the BVH projection and
/// the per-collider distance may differ in the last bits.
const FREE_RADIUS_SKIN: f32 = 1e-3;

/// ChaCha streams of the sensors' noise (the crowd uses [`crate::crowd::CROWD_RNG_STREAM`]
/// and [`crate::crowd::ATTENTION_RNG_STREAM`], the world's jitter stream 7).
const DEPTH_RNG_STREAM: u64 = 201;
const IMU_RNG_STREAM: u64 = 202;
const ODOMETRY_RNG_STREAM: u64 = 203;
const MARKER_RNG_STREAM: u64 = 204;
const PEDESTRIAN_DETECTOR_RNG_STREAM: u64 = 205;
const RECONSTRUCTION_RNG_STREAM: u64 = 206;

/// One independent random stream per sensor.
#[derive(Debug, Clone)]
struct SensorRngs {
    depth: ChaCha8Rng,
    imu: ChaCha8Rng,
    odometry: ChaCha8Rng,
    markers: ChaCha8Rng,
    pedestrians: ChaCha8Rng,
    reconstruction: ChaCha8Rng,
}

impl SensorRngs {
    fn new(seed: u64) -> Self {
        let stream = |s: u64| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(s);
            r
        };
        Self {
            depth: stream(DEPTH_RNG_STREAM),
            imu: stream(IMU_RNG_STREAM),
            odometry: stream(ODOMETRY_RNG_STREAM),
            markers: stream(MARKER_RNG_STREAM),
            pedestrians: stream(PEDESTRIAN_DETECTOR_RNG_STREAM),
            reconstruction: stream(RECONSTRUCTION_RNG_STREAM),
        }
    }
}

/// What happened to the robot during one control step.
#[derive(Debug, Clone, Default)]
struct StepOutcome {
    /// Contact kinds in order of first occurrence, each once.
    contacts: Vec<ContactKind>,
    /// A contact happened in the last sub-step (the bumper is pressed now).
    bumper: bool,
    /// Fraction of sub-steps with the robot centre on uneven floor.
    uneven_fraction: f32,
    /// Mean absolute linear speed over the sub-steps (m/s).
    mean_speed: f32,
}

/// The embedded simulator (see the module documentation).
#[derive(Debug)]
pub struct Simulator {
    scenario: Scenario,
    config: SimConfig,
    seed: u64,
    world: StaticWorld,
    crowd: Crowd,
    robot: RobotDynamics,
    renderer: PanoramaRenderer,
    depth: DepthEstimator,
    imu: Imu,
    odometry: VisualOdometry,
    markers: MarkerDetector,
    pedestrian_detector: PedestrianDetector,
    rngs: SensorRngs,
    /// Control steps since reset.
    steps: u64,
    /// Odometry reboots done since reset.
    reboots: u64,
    ground_truth: GroundTruth,
    timings: StepTimings,
    scratch_positions: Vec<Point2<f32>>,
    scratch_overlaps: Vec<usize>,
}

impl Simulator {
    /// A simulator for `scenario`, validated together with `config`, reset
    /// with seed `0`.
    pub fn new(scenario: Scenario, config: SimConfig) -> Result<Self, SimError> {
        config.validate()?;
        scenario.validate(&scenario.name)?;
        let world = StaticWorld::build(&scenario, config.obstacle_set, 0);
        let crowd = Crowd::new(&scenario, &world, config.crowd.clone(), 0);
        let robot = RobotDynamics::new(config.robot.clone(), Pose2::identity());
        let mut sim = Self {
            renderer: PanoramaRenderer::new(config.camera),
            depth: DepthEstimator::new(config.depth_estimator),
            imu: Imu::new(config.imu),
            odometry: VisualOdometry::new(config.visual_odometry),
            markers: MarkerDetector::new(config.marker_detector),
            pedestrian_detector: PedestrianDetector::new(config.pedestrian_detector),
            rngs: SensorRngs::new(0),
            scenario,
            config,
            seed: 0,
            world,
            crowd,
            robot,
            steps: 0,
            reboots: 0,
            ground_truth: empty_ground_truth(),
            timings: StepTimings::default(),
            scratch_positions: Vec::new(),
            scratch_overlaps: Vec::new(),
        };
        sim.rebuild(0)?;
        Ok(sim)
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Seed of the current episode.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The static world of the current episode.
    pub fn world(&self) -> &StaticWorld {
        &self.world
    }

    /// The crowd.
    pub fn crowd(&self) -> &Crowd {
        &self.crowd
    }

    /// The robot's dynamic state.
    pub fn robot(&self) -> &RobotDynamics {
        &self.robot
    }

    /// Ground truth of the last step (or of the reset / placement since);
    /// the same as [`Robot::ground_truth`], without the `Option`.
    pub fn truth(&self) -> &GroundTruth {
        &self.ground_truth
    }

    /// Time since reset (s).
    pub fn time(&self) -> f32 {
        self.steps as f32 * CONTROL_DT
    }

    /// Control steps since reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Wall-clock time per section of [`Robot::step`] since the last
    /// [`Simulator::clear_timings`] (or reset).
    pub fn timings(&self) -> &StepTimings {
        &self.timings
    }

    /// Forget the measured timings.
    pub fn clear_timings(&mut self) {
        self.timings.clear();
    }

    /// Teleport the robot to `pose`, at rest with an empty command queue.
    ///
    /// Used by the scripted teleoperator's recovery and by tools that record
    /// views along a route. Refuses a pose whose body overlaps static geometry
    /// or (when the robot is present to them) a pedestrian, leaving the state
    /// unchanged. The visual odometry integrates the displacement as if the
    /// robot had been carried there, and the ground truth is refreshed (with
    /// no contacts).
    pub fn set_robot_pose(&mut self, pose: Pose2) -> Result<(), RobotError> {
        let p = Point2::from(pose.translation.vector);
        let bad = |reason: String| RobotError::InvalidPlacement {
            x: p.x,
            y: p.y,
            reason,
        };
        if !(p.x.is_finite() && p.y.is_finite() && pose.rotation.angle().is_finite()) {
            return Err(bad("the pose is not finite".into()));
        }
        self.world
            .overlapping_disc(p, ROBOT_BODY_RADIUS, &mut self.scratch_overlaps);
        if let Some(&i) = self.scratch_overlaps.first() {
            let label = self.world.obstacles()[i].label.clone();
            return Err(bad(format!("the body would overlap {label}")));
        }
        if self.config.robot_present {
            let c = ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS;
            if let Some(ped) = self
                .crowd
                .pedestrians()
                .iter()
                .find(|q| (q.position() - p).norm() < c)
            {
                return Err(bad(format!(
                    "the body would overlap pedestrian {}",
                    ped.id()
                )));
            }
        }
        let delta = relative_pose(self.robot.pose(), &pose);
        self.odometry.update(&delta, &mut self.rngs.odometry);
        self.robot.place(pose);
        self.ground_truth = self.current_ground_truth(Vec::new());
        Ok(())
    }

    /// The offline 3D reconstruction's depth scan at the current pose
    /// ([`DepthSource::Reconstruction`], for building the offline dataset).
    /// Draws from its own random stream: calling it does not change any other
    /// observation.
    pub fn reconstruction_depth(&mut self) -> DepthScan {
        self.depth.estimate(
            &self.world,
            self.robot.pose(),
            DepthSource::Reconstruction,
            &mut self.rngs.reconstruction,
        )
    }

    /// The pedestrians as the camera draws them: the nearest
    /// `max_pedestrians_in_view` within the camera range of `from`.
    pub fn pedestrian_appearances(&self, from: &Point2<f32>) -> Vec<PedestrianAppearance> {
        let range = self.config.camera.max_range;
        let mut near: Vec<(f32, PedestrianAppearance)> = self
            .crowd
            .pedestrians()
            .iter()
            .map(|p| ((p.position() - from).norm(), p))
            .filter(|(d, _)| *d < range)
            .map(|(d, p)| {
                (
                    d,
                    PedestrianAppearance {
                        position: p.position(),
                        radius: PEDESTRIAN_RADIUS,
                        height: PEDESTRIAN_HEIGHT,
                        color: p.color(),
                    },
                )
            })
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        near.truncate(self.config.max_pedestrians_in_view);
        near.into_iter().map(|(_, a)| a).collect()
    }

    /// Rebuild world, crowd, robot and sensors for episode `seed`.
    fn rebuild(&mut self, seed: u64) -> Result<(), RobotError> {
        self.seed = seed;
        self.world = StaticWorld::build(&self.scenario, self.config.obstacle_set, seed);
        self.crowd = Crowd::new(&self.scenario, &self.world, self.config.crowd.clone(), seed);
        self.rngs = SensorRngs::new(seed);
        self.steps = 0;
        self.reboots = 0;
        self.timings.clear();
        let route = &self.world.route;
        let (a, b) = (route[0], route[1]);
        let heading = (b.y - a.y).atan2(b.x - a.x);
        // Jittered small objects may cover the route start: step aside.
        let start = push_out_of_static(&self.world, a, ROBOT_BODY_RADIUS).ok_or_else(|| {
            RobotError::InvalidPlacement {
                x: a.x,
                y: a.y,
                reason: "no free space for the robot near the route start".into(),
            }
        })?;
        self.robot.place(Pose2::new(start.coords, heading));
        self.odometry.reset(&mut self.rngs.odometry);
        self.ground_truth = self.current_ground_truth(Vec::new());
        Ok(())
    }

    /// Run the physics sub-steps of one control step.
    fn simulate(&mut self) -> StepOutcome {
        let mut out = StepOutcome::default();
        let mut uneven = 0usize;
        let mut speed = 0.0f32;
        let present = self.config.robot_present;
        // The robot moves at most `v_max * CONTROL_DT` in a step: within its
        // static clearance at the start no static test is needed.
        let start = self.robot.position();
        let free_radius = self
            .world
            .distance_to_static(start, ROBOT_BODY_RADIUS + STATIC_CLEARANCE_PROBE)
            - ROBOT_BODY_RADIUS
            - FREE_RADIUS_SKIN;
        for _ in 0..PHYSICS_SUBSTEPS {
            let t0 = Instant::now();
            if present {
                self.crowd.positions_into(&mut self.scratch_positions);
            } else {
                self.scratch_positions.clear();
            }
            let world = &self.world;
            let peds = &self.scratch_positions;
            // Distances at the start of the sub-step: a body already touching
            // something may slide along it or leave it, never move deeper
            // (a plain overlap test would make every surface sticky).
            let here = self.robot.position();
            let probe = ROBOT_BODY_RADIUS + STATIC_CLEARANCE_PROBE;
            let static_here = if (here - start).norm() < free_radius {
                f32::INFINITY
            } else {
                world.distance_to_static(here, probe)
            };
            let contact_radius = ROBOT_BODY_RADIUS + PEDESTRIAN_RADIUS;
            let contact = self.robot.substep(SUBSTEP_DT, |p| {
                let static_hit = |q: &Point2<f32>| {
                    if (q - start).norm() < free_radius {
                        return false;
                    }
                    let d = world.distance_to_static(*q, probe);
                    deepens(d, static_here, ROBOT_BODY_RADIUS)
                };
                if static_hit(p) {
                    return Some(ContactKind::Static);
                }
                peds.iter()
                    .any(|o| deepens((o - p).norm(), (o - here).norm(), contact_radius))
                    .then_some(ContactKind::Pedestrian)
            });
            let t1 = Instant::now();
            let agent = RobotAgent {
                position: self.robot.position(),
                velocity: self.robot.world_velocity(),
            };
            self.crowd
                .substep(&self.world, SUBSTEP_DT, present.then_some(&agent));
            let t2 = Instant::now();
            if let Some(c) = contact {
                push_once(&mut out.contacts, c);
            }
            out.bumper = contact.is_some();
            uneven += usize::from(self.world.is_uneven(&self.robot.position()));
            speed += self.robot.velocity().v.abs();
            self.timings.robot += t1 - t0;
            self.timings.crowd += t2 - t1;
        }
        out.uneven_fraction = uneven as f32 / PHYSICS_SUBSTEPS as f32;
        out.mean_speed = speed / PHYSICS_SUBSTEPS as f32;
        out
    }

    /// Observe the current state with every sensor.
    fn observe(&mut self, outcome: &StepOutcome) -> Observation {
        let pose = *self.robot.pose();
        let t0 = Instant::now();
        let mut frame = CameraFrame::black(self.config.camera.size);
        if self.config.render {
            let peds = self.pedestrian_appearances(&self.robot.position());
            self.renderer.render(&self.world, &peds, &pose, &mut frame);
        }
        let t1 = Instant::now();
        let depth =
            self.depth
                .estimate(&self.world, &pose, DepthSource::Live, &mut self.rngs.depth);
        let (imu, bumpy) = self.imu.measure(
            outcome.uneven_fraction,
            outcome.mean_speed,
            &mut self.rngs.imu,
        );
        let markers = self
            .markers
            .detect(&self.world, &pose, &mut self.rngs.markers);
        let states = self.crowd.states();
        let pedestrians = self.pedestrian_detector.detect(
            &self.world,
            &pose,
            &states,
            &mut self.rngs.pedestrians,
        );
        let t2 = Instant::now();
        self.timings.render += t1 - t0;
        self.timings.sensors += t2 - t1;
        Observation {
            time: self.time(),
            frame,
            depth,
            odometry: self.odometry.reading(),
            markers,
            pedestrians,
            imu,
            bumper: outcome.bumper,
            events: Events {
                collision: !outcome.contacts.is_empty(),
                bumpy,
            },
        }
    }

    /// Ground truth of the current state with the step's `contacts`.
    fn current_ground_truth(&self, contacts: Vec<ContactKind>) -> GroundTruth {
        let p = self.robot.position();
        let pedestrians = self.crowd.states();
        let nearest_pedestrian = pedestrians
            .iter()
            .map(|s| (s.position - p.coords).norm())
            .min_by(f32::total_cmp);
        GroundTruth {
            time: self.time(),
            robot_pose: *self.robot.pose(),
            robot_velocity: self.robot.velocity(),
            applied_command: self.robot.applied_command(),
            pedestrians,
            contacts,
            on_uneven_floor: self.world.is_uneven(&p),
            nearest_pedestrian,
            nearest_static: self
                .world
                .distance_to_static(p, self.config.static_distance_range),
        }
    }

    /// Reboot the odometry if a reboot period has elapsed.
    fn maybe_reboot_odometry(&mut self) {
        if let Some(period) = self.config.vo_reboot_period {
            let due = (f64::from(self.time()) / f64::from(period)).floor() as u64;
            while self.reboots < due {
                self.odometry.reboot(&mut self.rngs.odometry);
                self.reboots += 1;
            }
        }
    }
}

impl Robot for Simulator {
    fn reset(&mut self, seed: u64) -> Result<Observation, RobotError> {
        self.rebuild(seed)?;
        let p = self.robot.position();
        let outcome = StepOutcome {
            uneven_fraction: if self.world.is_uneven(&p) { 1.0 } else { 0.0 },
            ..StepOutcome::default()
        };
        let obs = self.observe(&outcome);
        self.timings.clear();
        Ok(obs)
    }

    fn step(&mut self, action: Action) -> Result<Observation, RobotError> {
        if !action.is_finite() {
            return Err(RobotError::InvalidCommand(format!(
                "non-finite command (v = {}, omega = {})",
                action.v, action.omega
            )));
        }
        let start = Instant::now();
        self.robot.begin_step(action);
        let before = *self.robot.pose();
        let outcome = self.simulate();
        let delta = relative_pose(&before, self.robot.pose());
        self.odometry.update(&delta, &mut self.rngs.odometry);
        self.steps += 1;
        self.maybe_reboot_odometry();
        let obs = self.observe(&outcome);
        self.ground_truth = self.current_ground_truth(outcome.contacts);
        self.timings.steps += 1;
        self.timings.total += start.elapsed();
        Ok(obs)
    }

    fn ground_truth(&self) -> Option<&GroundTruth> {
        Some(&self.ground_truth)
    }

    /// Render at `pose` with the current pedestrians, without changing the
    /// state (a temporary renderer: this takes `&self`).
    fn render_at(&self, pose: &Pose2) -> Option<CameraFrame> {
        let mut renderer = PanoramaRenderer::new(self.config.camera);
        let mut frame = CameraFrame::black(self.config.camera.size);
        let peds = self.pedestrian_appearances(&Point2::from(pose.translation.vector));
        renderer.render(&self.world, &peds, pose, &mut frame);
        Some(frame)
    }
}

/// Whether a move that brings a surface to distance `after` (from `before`)
/// is blocked for a body of contact distance `radius`: it is when it would
/// overlap by more than [`SLIDE_TOLERANCE`], or overlap and get closer.
fn deepens(after: f32, before: f32, radius: f32) -> bool {
    after < radius - SLIDE_TOLERANCE || (after < radius && after < before - 1e-6)
}

/// Largest overlap (m) a sliding contact may reach through rounding.
const SLIDE_TOLERANCE: f32 = 1e-5;

fn push_once(list: &mut Vec<ContactKind>, c: ContactKind) {
    if !list.contains(&c) {
        list.push(c);
    }
}

fn empty_ground_truth() -> GroundTruth {
    GroundTruth {
        time: 0.0,
        robot_pose: Pose2::identity(),
        robot_velocity: Action::STOP,
        applied_command: Action::STOP,
        pedestrians: Vec::new(),
        contacts: Vec::new(),
        on_uneven_floor: false,
        nearest_pedestrian: None,
        nearest_static: 0.0,
    }
}
