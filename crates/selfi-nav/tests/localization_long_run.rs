//! Acceptance test of the AR-marker localization (SPEC S3.2): on a long run
//! with odometry drift and two odometry reboots, the localized pose error
//! stays bounded while dead reckoning drifts far away.
//!
//! Everything is simulated by hand (no simulator): a stadium-shaped loop of
//! 60 m driven at 0.4 m/s for 10 laps (4500 steps of 1/3 s); visual odometry
//! integrating the true motion increments with a systematic bias and zero-mean
//! noise, both proportional to the distance travelled; two reboots to
//! arbitrary new odometry frames; 4 markers, one every 15 m, 1 m to the left
//! of the route, detected within 3 m and +-60 deg with noise. The map is
//! recorded by a first, teleoperated lap whose odometry is 10x more accurate,
//! in its own arbitrary frame.
//!
//! "Dead reckoning" is the raw odometry mapped into the world frame with the
//! initial alignment, re-anchored on its own last estimate at each reboot
//! (a localizer without markers); without the re-anchoring the raw odometry
//! would jump to an arbitrary frame at the first reboot.
//!
//! The localized error peaks just before a marker comes into view, 12.6 m
//! after the last sighting of the previous one: the heading error of that
//! last correction (marker orientation noise) and the odometry's heading
//! random walk both grow into lateral error over those 12.6 m. That sets the
//! bound, not the number of laps.

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use selfi_core::constants::CONTROL_DT;
use selfi_core::pose::wrap_angle;
use selfi_core::{
    Action, CameraFrame, DepthScan, Events, ImuReading, MarkerDetection, Observation,
    OdometryReading, Pose2, pose_from_xyt, pose_theta,
};
use selfi_nav::{
    MapRecorder, MapRecorderConfig, MarkerLocalizer, MarkerLocalizerConfig, NavigationStack,
    NavigationStackConfig, TopologicalMap,
};

const SPEED: f32 = 0.4;
const RADIUS: f32 = 4.0;
/// Straight length so that the lap is 60 m: 2 L + 2 pi R = 60.
const STRAIGHT: f32 = 30.0 - std::f32::consts::PI * RADIUS;
const LAP: f32 = 60.0;
const LAPS: usize = 10;
const MARKER_SPACING: f32 = 15.0;
const DETECTION_RANGE: f32 = 3.0;
const DETECTION_FOV: f32 = std::f32::consts::FRAC_PI_3;
const REBOOT_STEPS: [usize; 2] = [1500, 3420];

/// Pose on the stadium loop at arc length `s` (world frame): bottom straight
/// along +x from the origin, then counter-clockwise.
fn route(s: f32) -> Pose2 {
    let s = s.rem_euclid(LAP);
    let half = std::f32::consts::PI * RADIUS;
    if s < STRAIGHT {
        pose_from_xyt(s, 0.0, 0.0)
    } else if s < STRAIGHT + half {
        let phi = -std::f32::consts::FRAC_PI_2 + (s - STRAIGHT) / RADIUS;
        pose_from_xyt(
            STRAIGHT + RADIUS * phi.cos(),
            RADIUS + RADIUS * phi.sin(),
            phi + std::f32::consts::FRAC_PI_2,
        )
    } else if s < 2.0 * STRAIGHT + half {
        pose_from_xyt(
            STRAIGHT - (s - STRAIGHT - half),
            2.0 * RADIUS,
            std::f32::consts::PI,
        )
    } else {
        let phi = std::f32::consts::FRAC_PI_2 + (s - 2.0 * STRAIGHT - half) / RADIUS;
        pose_from_xyt(
            RADIUS * phi.cos(),
            RADIUS + RADIUS * phi.sin(),
            phi + std::f32::consts::FRAC_PI_2,
        )
    }
}

/// True robot pose at step `k`: on the route with a gentle lateral weave.
fn truth(k: usize) -> Pose2 {
    let s = SPEED * CONTROL_DT * k as f32;
    let weave = 0.15 * (std::f32::consts::TAU * s / 7.3).sin();
    route(s) * pose_from_xyt(0.0, weave, 0.0)
}

/// Marker `i` (world frame): 1 m to the left of the route at `15 i` m,
/// facing the route.
fn markers() -> Vec<Pose2> {
    (0..4)
        .map(|i| {
            route(MARKER_SPACING * i as f32) * pose_from_xyt(0.0, 1.0, -std::f32::consts::FRAC_PI_2)
        })
        .collect()
}

struct Noise {
    rng: ChaCha8Rng,
    std_normal: Normal<f32>,
}

impl Noise {
    fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self {
            rng,
            std_normal: Normal::new(0.0, 1.0).unwrap(),
        }
    }

    fn gauss(&mut self, sigma: f32) -> f32 {
        sigma * self.std_normal.sample(&mut self.rng)
    }
}

/// Error model of one visual odometry, per metre travelled.
#[derive(Clone, Copy)]
struct OdometryErrors {
    /// Systematic scale error of the translation (fraction).
    scale_bias: f32,
    /// Zero-mean translation noise per axis, standard deviation as a fraction
    /// of the step's distance.
    translation_noise: f32,
    /// Systematic heading drift (rad/m).
    heading_bias: f32,
    /// Zero-mean heading noise, standard deviation per metre of the step (rad/m).
    heading_noise: f32,
}

/// Noise of the marker detector.
#[derive(Clone, Copy)]
struct MarkerErrors {
    /// Standard deviation per axis of the marker position (m).
    position: f32,
    /// Standard deviation of the marker orientation (rad).
    orientation: f32,
}

/// One test scenario: online odometry and marker errors.
#[derive(Clone, Copy)]
struct Scenario {
    odometry: OdometryErrors,
    markers: MarkerErrors,
}

/// Nominal drift: 2 % translation noise (+0.5 % scale bias), 0.5 deg/m
/// heading noise (+0.05 deg/m bias), markers to 1 cm / 0.5 deg.
const NOMINAL: Scenario = Scenario {
    odometry: OdometryErrors {
        scale_bias: 0.005,
        translation_noise: 0.02,
        heading_bias: 0.05 * std::f32::consts::PI / 180.0,
        heading_noise: 0.5 * std::f32::consts::PI / 180.0,
    },
    markers: MarkerErrors {
        position: 0.01,
        orientation: 0.5 * std::f32::consts::PI / 180.0,
    },
};

/// Stress: twice the heading noise (1 deg/m) and twice the marker noise (2 cm / 1 deg).
const STRESS: Scenario = Scenario {
    odometry: OdometryErrors {
        heading_noise: 1.0 * std::f32::consts::PI / 180.0,
        ..NOMINAL.odometry
    },
    markers: MarkerErrors {
        position: 0.02,
        orientation: 1.0 * std::f32::consts::PI / 180.0,
    },
};

/// The teleoperated mapping run: a tenth of the nominal errors.
const MAPPING: OdometryErrors = OdometryErrors {
    scale_bias: 0.001,
    translation_noise: 0.002,
    heading_bias: 0.005 * std::f32::consts::PI / 180.0,
    heading_noise: 0.05 * std::f32::consts::PI / 180.0,
};

/// Visual odometry integrating erroneous increments of the true motion.
struct Odometry {
    noise: Noise,
    errors: OdometryErrors,
    pose: Pose2,
    session: u32,
}

impl Odometry {
    fn step(&mut self, from: &Pose2, to: &Pose2) -> OdometryReading {
        let inc = from.inv_mul(to);
        let d = inc.translation.vector.norm();
        let e = self.errors;
        let noisy = pose_from_xyt(
            inc.translation.x * (1.0 + e.scale_bias) + self.noise.gauss(e.translation_noise * d),
            inc.translation.y * (1.0 + e.scale_bias) + self.noise.gauss(e.translation_noise * d),
            pose_theta(&inc) + e.heading_bias * d + self.noise.gauss(e.heading_noise * d),
        );
        self.pose *= noisy;
        self.reading()
    }

    /// Battery swap: restart in an arbitrary new frame.
    fn reboot(&mut self) -> OdometryReading {
        self.session += 1;
        let r = &mut self.noise.rng;
        self.pose = pose_from_xyt(
            r.random_range(-50.0..50.0),
            r.random_range(-50.0..50.0),
            r.random_range(-3.0..3.0),
        );
        self.reading()
    }

    fn reading(&self) -> OdometryReading {
        OdometryReading {
            pose: self.pose,
            session: self.session,
        }
    }
}

/// Markers within range and field of view, with noise.
fn detect(
    robot: &Pose2,
    markers: &[Pose2],
    errors: MarkerErrors,
    noise: &mut Noise,
) -> Vec<MarkerDetection> {
    markers
        .iter()
        .enumerate()
        .filter_map(|(id, m)| {
            let rel = robot.inv_mul(m);
            let t = rel.translation.vector;
            let visible = t.norm() <= DETECTION_RANGE && t.y.atan2(t.x).abs() <= DETECTION_FOV;
            visible.then(|| MarkerDetection {
                id: id as u32,
                pose_in_robot: pose_from_xyt(
                    t.x + noise.gauss(errors.position),
                    t.y + noise.gauss(errors.position),
                    pose_theta(&rel) + noise.gauss(errors.orientation),
                ),
            })
        })
        .collect()
}

fn observation(time: f32, odometry: OdometryReading, markers: Vec<MarkerDetection>) -> Observation {
    Observation {
        time,
        frame: CameraFrame::black(2),
        depth: DepthScan {
            azimuths: vec![],
            ranges: vec![],
        },
        odometry,
        markers,
        pedestrians: vec![],
        imu: ImuReading::default(),
        bumper: false,
        events: Events::default(),
    }
}

/// The teleoperated mapping lap; returns the map and the world-from-map transform.
fn record_map(seed: u64, marker_errors: MarkerErrors) -> (TopologicalMap, Pose2) {
    let markers = markers();
    let mut det_noise = Noise::new(seed, 10);
    let mut vo = Odometry {
        noise: Noise::new(seed, 11),
        errors: MAPPING,
        pose: pose_from_xyt(12.0, -7.0, 2.2),
        session: 0,
    };
    let world_from_map = truth(0) * vo.pose.inverse();
    let mut rec = MapRecorder::new(MapRecorderConfig::default()).unwrap();
    let steps = (LAP / (SPEED * CONTROL_DT)).round() as usize;
    let mut reading = vo.reading();
    for k in 0..=steps {
        if k > 0 {
            reading = vo.step(&truth(k - 1), &truth(k));
        }
        let gt = truth(k);
        let obs = observation(
            k as f32 * CONTROL_DT,
            reading,
            detect(&gt, &markers, marker_errors, &mut det_noise),
        );
        rec.record_observation(&obs, None).unwrap();
    }
    (rec.finish().unwrap(), world_from_map)
}

struct RunResult {
    /// Localized position error per step (m).
    localized: Vec<f32>,
    /// Localized heading error per step (rad).
    localized_heading: Vec<f32>,
    /// Dead reckoning (same localizer, no markers) position error per step (m).
    dead_reckoning: Vec<f32>,
    laps: usize,
    marker_updates: usize,
}

fn run(seed: u64, scenario: Scenario) -> RunResult {
    let (map, world_from_map) = record_map(seed, scenario.markers);
    assert_eq!(map.markers.len(), 4, "the mapping lap sees every marker");
    let markers = markers();
    let mut det_noise = Noise::new(seed, 20);
    let mut vo = Odometry {
        noise: Noise::new(seed, 21),
        errors: scenario.odometry,
        pose: pose_from_xyt(-3.0, 25.0, -1.0),
        session: 0,
    };
    let mut stack = NavigationStack::new(map.clone(), NavigationStackConfig::default()).unwrap();
    let mut dead = MarkerLocalizer::new(&[], MarkerLocalizerConfig::default()).unwrap();
    let start_in_map = map.nodes[0].pose;
    dead.reset(&start_in_map, &vo.reading());

    // 10 laps plus 1 m, so that the robot reaches node 0 after the 10th lap.
    let steps = ((LAPS as f32 * LAP + 1.0) / (SPEED * CONTROL_DT)).round() as usize;
    let mut out = RunResult {
        localized: vec![],
        localized_heading: vec![],
        dead_reckoning: vec![],
        laps: 0,
        marker_updates: 0,
    };
    let mut reading = vo.reading();
    for k in 0..=steps {
        if k > 0 {
            reading = if REBOOT_STEPS.contains(&k) {
                vo.reboot()
            } else {
                vo.step(&truth(k - 1), &truth(k))
            };
        }
        let gt = truth(k);
        let dets = detect(&gt, &markers, scenario.markers, &mut det_noise);
        let obs = observation(k as f32 * CONTROL_DT, reading, dets);
        stack.update(&obs, Action::STOP, None);
        if stack.localizer().marker_this_step().is_some() {
            out.marker_updates += 1;
        }
        let est = world_from_map * stack.pose();
        out.localized
            .push((est.translation.vector - gt.translation.vector).norm());
        out.localized_heading
            .push(wrap_angle(pose_theta(&est) - pose_theta(&gt)).abs());
        let dr = world_from_map * dead.update(&reading, &[]);
        out.dead_reckoning
            .push((dr.translation.vector - gt.translation.vector).norm());
    }
    out.laps = stack.goal_tracker().laps_completed();
    assert_eq!(stack.localizer().reboots(), REBOOT_STEPS.len());
    assert_eq!(dead.reboots(), REBOOT_STEPS.len());
    out
}

fn max(v: &[f32]) -> f32 {
    v.iter().copied().fold(0.0, f32::max)
}

/// Worst-case numbers of one run.
#[derive(Debug)]
struct Summary {
    seed: u64,
    /// Max localized position error (m).
    localized_max: f32,
    /// Max localized heading error (deg).
    heading_max_deg: f32,
    /// Max dead-reckoning position error over the last lap (m).
    dead_reckoning_last_lap: f32,
}

/// Run seeds 1..=8, check what every scenario must satisfy (every lap
/// counted, markers seen on every lap) and return the worst-case numbers.
fn run_seeds(scenario: Scenario, name: &str) -> Vec<Summary> {
    let steps_per_lap = (LAP / (SPEED * CONTROL_DT)).round() as usize;
    (1..=8)
        .map(|seed| {
            let r = run(seed, scenario);
            let s = Summary {
                seed,
                localized_max: max(&r.localized),
                heading_max_deg: max(&r.localized_heading).to_degrees(),
                dead_reckoning_last_lap: max(
                    &r.dead_reckoning[r.dead_reckoning.len() - steps_per_lap..]
                ),
            };
            eprintln!(
                "{name} seed {seed}: localized max {:.3} m / {:.2} deg, mean {:.3} m; \
                 dead reckoning max over the last lap {:.2} m; {} marker updates; {} laps",
                s.localized_max,
                s.heading_max_deg,
                r.localized.iter().sum::<f32>() / r.localized.len() as f32,
                s.dead_reckoning_last_lap,
                r.marker_updates,
                r.laps,
            );
            // 4 markers per lap, each seen for several steps, on every lap.
            assert!(
                r.marker_updates >= 4 * LAPS * 5,
                "{} marker updates",
                r.marker_updates
            );
            assert_eq!(
                r.laps, LAPS,
                "{name} seed {seed}: the goal tracker counts every lap"
            );
            s
        })
        .collect()
}

#[test]
fn localization_error_stays_below_half_a_metre_over_ten_laps_with_drift_and_reboots() {
    // Observed over seeds 1..=8: localized max 0.29 .. 0.45 m (heading
    // 2.4 .. 3.5 deg), mean 0.07 .. 0.09 m; dead reckoning 4.7 .. 7.0 m.
    for s in run_seeds(NOMINAL, "nominal") {
        assert!(s.localized_max < 0.5, "seed {}: {s:?}", s.seed);
        assert!(s.heading_max_deg < 5.0, "seed {}: {s:?}", s.seed);
        assert!(s.dead_reckoning_last_lap > 3.0, "seed {}: {s:?}", s.seed);
        assert!(
            s.dead_reckoning_last_lap > 6.0 * s.localized_max,
            "seed {}: {s:?}",
            s.seed
        );
    }
}

#[test]
fn localization_error_stays_bounded_under_stress_noise() {
    // The brief's example noise (1 deg/m heading) with 2 cm / 1 deg markers.
    // Observed over seeds 1..=8: localized max 0.55 .. 0.79 m, heading up to
    // 6.2 deg. 0.5 m is out of reach here with markers 15 m apart.
    for s in run_seeds(STRESS, "stress") {
        assert!(s.localized_max < 1.0, "seed {}: {s:?}", s.seed);
        assert!(s.heading_max_deg < 8.0, "seed {}: {s:?}", s.seed);
    }
}

#[test]
fn long_run_is_deterministic() {
    let a = run(7, NOMINAL);
    let b = run(7, NOMINAL);
    assert_eq!(a.localized, b.localized);
    assert_eq!(a.dead_reckoning, b.dead_reckoning);
    let c = run(8, NOMINAL);
    assert_ne!(a.localized, c.localized);
}

#[test]
fn markers_are_where_the_route_says() {
    // Sanity of the hand-built world: marker 1 sits 1 m left of the route at 15 m.
    let m = markers()[1];
    let on_route = route(15.0);
    assert!(
        (m.translation.vector - on_route.translation.vector - Vector2::new(0.0, 1.0)).norm() < 1e-5
    );
    assert!((STRAIGHT * 2.0 + 2.0 * std::f32::consts::PI * RADIUS - LAP).abs() < 1e-4);
}
