//! Shared fixtures of the runtime tests: a tiny policy, a mock [`Method`]
//! whose weights depend on every batch it sees, a short env1 episode on the
//! `tiny` presets, and a driver that runs the robot and learner roles over
//! the in-process link.
#![allow(dead_code)]

use std::cell::RefCell;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use burn::module::Module;
use selfi_core::{ActionBounds, Robot};
use selfi_eval::map_recording::record_map;
use selfi_eval::{EpisodeConfig, EpisodeOutcome, run_episode_with_log};
use selfi_learn::checkpoint::{Checkpoint, CheckpointWriter};
use selfi_learn::online::method_checkpoint::{add_counter, load_counter};
use selfi_learn::online::{ActorWeights, Method, ReplayBuffer, Transition, UpdateStats};
use selfi_learn::runtime::{
    InProcessLearnerLink, InProcessRobotLink, LearnerConfig, LearnerLink, LearnerProgress,
    LearnerRole, LinkStats, MessageLimits, RobotConfig, RobotController, RobotLink, RobotObserver,
    RobotRole, RobotStats, UpdateSchedule, VersionSwap, WeightSync, in_process_link,
};
use selfi_learn::{Actor, ActorOutput, LearnError, NetworkPreset, Policy, PolicyConfig};
use selfi_nav::{MapRecorderConfig, NavigationStack, NavigationStackConfig, TopologicalMap};
use selfi_sim::scenario::Scenario;
use selfi_sim::sim_config::SimConfig;
use selfi_sim::simulator::Simulator;

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A fresh scratch directory under the system temp dir.
pub fn scratch(name: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("selfi-runtime-{}-{name}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The tiny sequence policy, seeded.
pub fn tiny_policy(seed: u64) -> (Policy, PolicyConfig) {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence);
    let policy = config.init_seeded(&selfi_learn::cpu_device(), seed).valid();
    (policy, config)
}

/// The tiny policy with its speed capped at `v_max` (m/s).
pub fn slow_policy(seed: u64, v_max: f32) -> (Policy, PolicyConfig) {
    let config = PolicyConfig::from_preset(NetworkPreset::Tiny, ActorOutput::Sequence).with_bounds(
        ActionBounds {
            v_max,
            ..ActionBounds::default()
        },
    );
    let policy = config.init_seeded(&selfi_learn::cpu_device(), seed).valid();
    (policy, config)
}

/// Writes the tiny policy as a checkpoint (the `--init` of a run).
pub fn write_tiny_checkpoint(path: &std::path::Path, seed: u64) {
    let (policy, config) = tiny_policy(seed);
    policy.save(path, config.checkpoint_meta("sacson")).unwrap();
}

/// Every actor a [`MockMethod`] exported, shared with the test.
pub type Exports = Arc<Mutex<Vec<ActorWeights>>>;

/// A method whose actor's output bias moves by a function of each batch
/// (mean reward, first feature, first planned speed), so its weights depend
/// on every transition it was given and on their order.
pub struct MockMethod {
    actor: Actor,
    policy_config: PolicyConfig,
    updates: u64,
    batch_sizes: Vec<usize>,
    exports: Exports,
}

impl MockMethod {
    /// Starting from `policy`'s actor.
    pub fn new(policy: &Policy, policy_config: &PolicyConfig, exports: Exports) -> Self {
        Self {
            actor: policy.actor.clone(),
            policy_config: policy_config.clone(),
            updates: 0,
            batch_sizes: Vec::new(),
            exports,
        }
    }
}

impl Method for MockMethod {
    fn name(&self) -> &'static str {
        "mock"
    }

    fn updates(&self) -> u64 {
        self.updates
    }

    fn update(&mut self, batch: &[&Transition]) -> Result<UpdateStats, LearnError> {
        if batch.is_empty() {
            return Err(LearnError::InvalidConfig("empty batch".into()));
        }
        let n = batch.len() as f32;
        let reward = batch.iter().map(|t| t.reward).sum::<f32>() / n;
        let feature = batch.iter().map(|t| t.features[0]).sum::<f32>() / n;
        let speed = batch.iter().map(|t| t.plan[0][0]).sum::<f32>() / n;
        let delta = 0.05 * reward + 0.3 * feature + 0.2 * speed + 0.01;
        self.actor.fc2.bias = self
            .actor
            .fc2
            .bias
            .take()
            .map(|b| b.map(|t| t.add_scalar(delta)));
        self.updates += 1;
        self.batch_sizes.push(batch.len());
        Ok(UpdateStats {
            values: vec![("delta", delta), ("batch", n)],
            skipped: None,
        })
    }

    fn export_actor(&self) -> Result<ActorWeights, LearnError> {
        let w = ActorWeights::from_actor(&self.actor, &self.policy_config, "mock", self.updates)?;
        self.exports.lock().unwrap().push(w.clone());
        Ok(w)
    }

    fn save(&self, writer: &mut CheckpointWriter) -> Result<(), LearnError> {
        writer.add_module("mock.actor", &self.actor);
        add_counter(writer, "mock.updates", self.updates);
        Ok(())
    }

    fn load(&mut self, checkpoint: &Checkpoint) -> Result<(), LearnError> {
        self.actor = checkpoint.load_module(
            "mock.actor",
            self.policy_config.actor.init(&selfi_learn::cpu_device()),
        )?;
        self.updates = load_counter(checkpoint, "mock.updates")?;
        Ok(())
    }
}

/// The topological map of env1 on the tiny camera (recorded once per test binary).
pub fn env1_map() -> TopologicalMap {
    static MAP: OnceLock<TopologicalMap> = OnceLock::new();
    MAP.get_or_init(|| {
        record_map(
            &Scenario::resolve("env1").unwrap(),
            &SimConfig::tiny(),
            5,
            &EpisodeConfig::default().teleop,
            MapRecorderConfig::default(),
        )
        .unwrap()
    })
    .clone()
}

/// What [`run_roles`] recorded.
pub struct RolesRun {
    /// The episode.
    pub outcome: EpisodeOutcome,
    /// The online part of the learner's buffer, in arrival order.
    pub transitions: Vec<Transition>,
    /// The learner's progress (update log, publications).
    pub learner: LearnerProgress,
    /// Updates the method did.
    pub updates: u64,
    /// The final actor of the method.
    pub final_weights: ActorWeights,
    /// The weights the robot drove with at the end.
    pub robot_weights: ActorWeights,
    /// Actor changes on the robot.
    pub swaps: Vec<VersionSwap>,
    /// Robot counters.
    pub robot: RobotStats,
    /// Link counters of the robot's and the learner's end.
    pub links: (LinkStats, LinkStats),
    /// Every actor the method exported.
    pub exports: Vec<ActorWeights>,
}

/// Settings of [`run_roles`].
pub struct RolesSetup {
    /// Policy and its architecture.
    pub policy: (Policy, PolicyConfig),
    /// The schedule.
    pub schedule: UpdateSchedule,
    /// The robot.
    pub robot: RobotConfig,
    /// Online / offline rows per batch.
    pub batch: (usize, usize),
    /// Run seed (episode and exploration).
    pub seed: u64,
    /// Robot-time limit of the episode (s).
    pub max_time: f32,
}

impl RolesSetup {
    /// The tiny policy, default robot, `schedule`, seed, time limit.
    pub fn new(schedule: UpdateSchedule, seed: u64, max_time: f32) -> Self {
        Self {
            policy: tiny_policy(11),
            schedule,
            robot: RobotConfig::default(),
            batch: (4, 0),
            seed,
            max_time,
        }
    }
}

/// Runs robot (this thread) and learner (a scoped thread) with a
/// [`MockMethod`] through one env1 episode on the tiny presets.
pub fn run_roles(setup: RolesSetup) -> RolesRun {
    let (policy, policy_config) = setup.policy;
    let exports: Exports = Arc::default();
    let method = MockMethod::new(&policy, &policy_config, exports.clone());
    let (robot_link, learner_link): (InProcessRobotLink, InProcessLearnerLink) =
        in_process_link(MessageLimits::for_policy(&policy_config));
    let mut learner = LearnerRole::new(
        learner_link,
        Box::new(method),
        ReplayBuffer::new(std::num::NonZeroUsize::new(100_000).unwrap(), Vec::new()),
        setup.schedule,
        LearnerConfig {
            online_batch: setup.batch.0,
            offline_batch: setup.batch.1,
            seed: setup.seed,
            robot_timeout_s: 60.0,
            max_nonfinite_updates: 10,
        },
    )
    .unwrap();
    let robot = RobotRole::new(
        policy,
        policy_config,
        setup.robot,
        WeightSync::Scheduled(setup.schedule),
        setup.seed,
        robot_link.with_initial_version(0),
        &selfi_learn::cpu_device(),
    )
    .unwrap();
    let scenario = Scenario::resolve("env1").unwrap();
    let mut sim = Simulator::new(scenario, SimConfig::tiny()).unwrap();
    let first = sim.reset(setup.seed).unwrap();
    let mut nav = NavigationStack::new(env1_map(), NavigationStackConfig::default()).unwrap();
    nav.reset();
    let episode = EpisodeConfig {
        laps: 3,
        max_time: setup.max_time,
        ..EpisodeConfig::default()
    };
    std::thread::scope(|scope| {
        let handle = scope.spawn(move || {
            learner.run(&mut |_, _| Ok(())).unwrap();
            learner
        });
        let role = RefCell::new(robot);
        let outcome = {
            let mut controller = RobotController::new(&role, "mock");
            let mut observer = RobotObserver::new(&role);
            run_episode_with_log(
                &mut sim,
                first,
                &mut nav,
                &mut controller,
                &episode,
                None,
                &mut observer,
                &mut |_| {},
            )
            .unwrap()
        };
        let mut role = role.into_inner();
        role.finish().unwrap();
        let learner = handle.join().unwrap();
        let robot_link = role.link().stats().clone();
        let learner_link = learner.link().stats().clone();
        let transitions = learner.buffer().online().cloned().collect();
        let final_weights = learner.method().export_actor().unwrap();
        let updates = learner.method().updates();
        let robot_weights = role.current_weights();
        let (_, _, progress) = learner.into_parts();
        RolesRun {
            outcome,
            transitions,
            learner: progress,
            updates,
            final_weights,
            robot_weights,
            swaps: role.swaps().to_vec(),
            robot: role.stats().clone(),
            links: (robot_link, learner_link),
            exports: exports.lock().unwrap().clone(),
        }
    })
}

/// The plan `actor` gives for a transition's state (features, previous action).
pub fn replan(weights: &ActorWeights, t: &Transition) -> Vec<[f32; 2]> {
    use selfi_learn::{Tensor, TensorData};
    let device = selfi_learn::cpu_device();
    let (actor, _) = weights.load_actor(&device).unwrap();
    let f = Tensor::<2>::from_data(
        TensorData::new(t.features.clone(), [1, t.features.len()]),
        &device,
    );
    let prev = Tensor::<2>::from_data(TensorData::new(t.prev_action.to_vec(), [1, 2]), &device);
    let r = Tensor::<2>::from_data(TensorData::new(vec![0.5f32], [1, 1]), &device);
    let v = actor
        .forward(f, prev, r)
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap();
    v.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

/// A robot that is already reset, for tests that drive it by hand.
pub fn reset_sim(seed: u64) -> Simulator {
    let mut sim = Simulator::new(Scenario::resolve("env1").unwrap(), SimConfig::tiny()).unwrap();
    sim.reset(seed).unwrap();
    sim
}

/// Tensors by value: `(name, shape, value bits)`.
pub type TensorValues = Vec<(String, Vec<usize>, Vec<u32>)>;

/// The tensors of a weights blob, as `(name, shape, value bits)`: blobs of
/// equal weights can differ in their header (burn parameter ids, metadata
/// order), so weights are compared by value.
pub fn weight_values(w: &ActorWeights) -> (u64, TensorValues) {
    let c = Checkpoint::from_bytes(std::path::Path::new("weights"), &w.bytes).unwrap();
    let tensors = c
        .tensor_names()
        .into_iter()
        .map(|n| {
            let t = c.tensor(n).unwrap();
            (
                n.to_string(),
                t.shape.clone(),
                t.values.iter().map(|v| v.to_bits()).collect(),
            )
        })
        .collect();
    (w.version, tensors)
}
