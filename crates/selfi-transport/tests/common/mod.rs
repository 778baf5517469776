//! Messages for the wire tests: valid ones drawn from a seeded generator,
//! the receiver's limits, and a bit-level comparison of transitions.

#![allow(dead_code)]

use std::collections::HashMap;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use safetensors::tensor::{Dtype, SafeTensors};
use selfi_core::ActionBounds;
use selfi_learn::objective::ObjectiveSample;
use selfi_learn::online::{ActorWeights, Transition, TransitionSource};
use selfi_learn::runtime::{
    LearnerMessage, LearnerStatus, MessageLimits, RobotMessage, RobotStatus, SCHEMA_VERSION,
    TransitionMessage, WeightsMessage,
};
use selfi_transport::{
    ChecksumTensor, FleetName, WireReceiver, checksum_hex, message_checksum, write_buffer,
};

/// Feature size of the test messages.
pub const FEATURE_DIM: usize = 16;

pub fn fleet() -> FleetName {
    FleetName::new("lab-1").unwrap()
}

pub fn limits() -> MessageLimits {
    MessageLimits::new(FEATURE_DIM, ActionBounds::default())
}

pub fn learner_receiver() -> WireReceiver {
    WireReceiver::at_learner(fleet(), limits())
}

pub fn robot_receiver() -> WireReceiver {
    WireReceiver::at_robot(fleet(), limits())
}

fn action(rng: &mut ChaCha8Rng) -> [f32; 2] {
    let b = ActionBounds::default();
    [
        rng.random_range(b.v_min..=b.v_max),
        rng.random_range(-b.omega_max..=b.omega_max),
    ]
}

fn coords(rng: &mut ChaCha8Rng) -> [f32; 2] {
    [rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0)]
}

/// A valid transition of robot `robot_id` with `points` cloud points and
/// `tracks` pedestrian tracks.
pub fn transition(rng: &mut ChaCha8Rng, robot_id: u32, points: usize, tracks: usize) -> Transition {
    let features = |rng: &mut ChaCha8Rng| {
        (0..FEATURE_DIM)
            .map(|_| rng.random_range(-3.0..3.0))
            .collect()
    };
    Transition {
        robot_id,
        episode: rng.random_range(0..1000),
        step: rng.random(),
        features: features(rng),
        next_features: features(rng),
        prev_action: action(rng),
        plan: std::array::from_fn(|_| action(rng)),
        reward: rng.random_range(-2.0..2.0),
        terminated: rng.random(),
        truncated: rng.random(),
        intervention: rng.random(),
        objective: ObjectiveSample {
            goal_pose: [
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(-3.1..3.1),
            ],
            point_cloud: (0..points).map(|_| coords(rng)).collect(),
            pedestrians: (0..tracks)
                .map(|_| std::array::from_fn(|_| coords(rng)))
                .collect(),
            robot_past: std::array::from_fn(|_| {
                let [x, y] = coords(rng);
                [x, y, rng.random_range(-3.1..3.1)]
            }),
            prev_action: action(rng),
        },
        source: if rng.random_bool(0.1) {
            TransitionSource::Offline
        } else {
            TransitionSource::Online
        },
    }
}

pub fn transition_message(t: Transition) -> RobotMessage {
    RobotMessage::Transition(Box::new(TransitionMessage::new(t)))
}

pub fn robot_status(rng: &mut ChaCha8Rng, robot_id: u32) -> RobotStatus {
    RobotStatus {
        schema_version: SCHEMA_VERSION,
        robot_id,
        steps: rng.random(),
        actor_version: rng.random(),
        laps: rng.random(),
        interventions: rng.random(),
        robot_time: rng.random_range(0.0..7200.0),
        finished: rng.random(),
    }
}

pub fn weights(rng: &mut ChaCha8Rng, len: usize) -> WeightsMessage {
    WeightsMessage::new(
        ActorWeights {
            version: rng.random_range(1..u64::MAX),
            bytes: (0..len).map(|_| rng.random()).collect(),
        },
        rng.random(),
    )
}

pub fn learner_status(rng: &mut ChaCha8Rng) -> LearnerStatus {
    LearnerStatus::new(rng.random(), rng.random(), rng.random())
}

/// Every float of a transition, as bits, in field order.
pub fn float_bits(t: &Transition) -> Vec<u32> {
    let o = &t.objective;
    let mut v: Vec<f32> = Vec::new();
    v.extend(&t.features);
    v.extend(&t.next_features);
    v.extend(t.prev_action);
    v.extend(t.plan.iter().flatten());
    v.push(t.reward);
    v.extend(o.goal_pose);
    v.extend(o.point_cloud.iter().flatten());
    v.extend(o.pedestrians.iter().flatten().flatten());
    v.extend(o.robot_past.iter().flatten());
    v.extend(o.prev_action);
    v.into_iter().map(f32::to_bits).collect()
}

/// Every float of a transition, mutable, in field order.
pub fn floats_mut(t: &mut Transition) -> Vec<&mut f32> {
    let o = &mut t.objective;
    let mut v: Vec<&mut f32> = Vec::new();
    v.extend(t.features.iter_mut());
    v.extend(t.next_features.iter_mut());
    v.extend(t.prev_action.iter_mut());
    v.extend(t.plan.iter_mut().flatten());
    v.push(&mut t.reward);
    v.extend(o.goal_pose.iter_mut());
    v.extend(o.point_cloud.iter_mut().flatten());
    v.extend(o.pedestrians.iter_mut().flatten().flatten());
    v.extend(o.robot_past.iter_mut().flatten());
    v.extend(o.prev_action.iter_mut());
    v
}

/// The message a learner message is, for assertions.
pub fn learner_weights(m: &LearnerMessage) -> Option<&WeightsMessage> {
    match m {
        LearnerMessage::Weights(w) => Some(w),
        LearnerMessage::Status(_) => None,
    }
}

/// A message buffer taken apart, to be edited and put back together.
#[derive(Debug, Clone, PartialEq)]
pub struct Raw {
    pub metadata: HashMap<String, String>,
    pub tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
}

impl Raw {
    /// Takes a valid buffer apart.
    pub fn split(bytes: &[u8]) -> Self {
        let (_, header) = SafeTensors::read_metadata(bytes).unwrap();
        let st = SafeTensors::deserialize(bytes).unwrap();
        let mut tensors: Vec<_> = st
            .iter()
            .map(|(n, v)| {
                (
                    n.to_string(),
                    v.dtype(),
                    v.shape().to_vec(),
                    v.data().to_vec(),
                )
            })
            .collect();
        tensors.sort_by(|a, b| a.0.cmp(&b.0));
        Self {
            metadata: header.metadata().clone().unwrap_or_default(),
            tensors,
        }
    }

    /// The tensor called `name`.
    pub fn tensor_mut(&mut self, name: &str) -> &mut (String, Dtype, Vec<usize>, Vec<u8>) {
        self.tensors.iter_mut().find(|t| t.0 == name).unwrap()
    }

    /// Puts it back together with a checksum that matches the edits.
    pub fn join(&self) -> Vec<u8> {
        let mut metadata = self.metadata.clone();
        let view = self.checksum_view();
        metadata.insert(
            "checksum".into(),
            checksum_hex(message_checksum(&view, &metadata)),
        );
        self.join_as_is(metadata)
    }

    /// Puts it back together with `metadata` as given (checksum included).
    pub fn join_as_is(&self, metadata: HashMap<String, String>) -> Vec<u8> {
        write_buffer(&self.checksum_view(), &metadata).unwrap()
    }

    fn checksum_view(&self) -> Vec<ChecksumTensor<'_>> {
        self.tensors
            .iter()
            .map(|(name, dtype, shape, data)| ChecksumTensor {
                name,
                dtype: *dtype,
                shape,
                data,
            })
            .collect()
    }
}
