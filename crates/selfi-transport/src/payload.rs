//! Each runtime message as the tensors of its layout ([`crate::layout`])
//! and back. Fields that the envelope carries (robot id, actor or policy
//! version, schema version) are metadata, not tensors, so that no value is
//! stored twice.

use selfi_core::constants::{HORIZON, TRACK_LENGTH};
use selfi_learn::objective::ObjectiveSample;
use selfi_learn::online::{ActorWeights, Transition, TransitionSource};
use selfi_learn::runtime::{LearnerStatus, RobotStatus, TransitionMessage, WeightsMessage};

use crate::layout::{TensorReader, TensorSet};
use crate::wire_error::WireError;

/// The tensors of a transition.
pub(crate) fn transition_tensors(t: &Transition) -> TensorSet {
    let o = &t.objective;
    let mut s = TensorSet::default();
    s.f32s(
        "features",
        vec![t.features.len()],
        t.features.iter().copied(),
    );
    s.f32s(
        "next_features",
        vec![t.next_features.len()],
        t.next_features.iter().copied(),
    );
    s.f32s("prev_action", vec![2], t.prev_action);
    s.f32s("plan", vec![HORIZON, 2], t.plan.iter().flatten().copied());
    s.f32("reward", t.reward);
    let offline = t.source == TransitionSource::Offline;
    let flags = [t.terminated, t.truncated, t.intervention, offline];
    s.u8s("flags", vec![4], flags.map(u8::from).to_vec());
    s.u64("episode", t.episode);
    s.u64("step", t.step);
    s.f32s("goal_pose", vec![3], o.goal_pose);
    s.f32s(
        "robot_past",
        vec![TRACK_LENGTH, 3],
        o.robot_past.iter().flatten().copied(),
    );
    s.f32s("objective_prev_action", vec![2], o.prev_action);
    s.f32s(
        "cloud",
        vec![o.point_cloud.len(), 2],
        o.point_cloud.iter().flatten().copied(),
    );
    s.f32s(
        "ped_tracks",
        vec![o.pedestrians.len(), TRACK_LENGTH, 2],
        o.pedestrians.iter().flatten().flatten().copied(),
    );
    s
}

/// A transition of robot `robot_id` from checked tensors.
pub(crate) fn transition_from(
    r: &TensorReader<'_>,
    schema_version: u32,
    robot_id: u32,
) -> Result<TransitionMessage, WireError> {
    let [terminated, truncated, intervention, offline] = r.flags::<4>("flags")?;
    let objective = ObjectiveSample {
        goal_pose: r.f32_array("goal_pose")?,
        point_cloud: r
            .f32_matrices::<1, 2>("cloud")?
            .into_iter()
            .map(|[p]| p)
            .collect(),
        pedestrians: r.f32_matrices::<TRACK_LENGTH, 2>("ped_tracks")?,
        robot_past: r.f32_matrix("robot_past")?,
        prev_action: r.f32_array("objective_prev_action")?,
    };
    let transition = Transition {
        robot_id,
        episode: r.u64("episode")?,
        step: r.u64("step")?,
        features: r.f32s("features")?,
        next_features: r.f32s("next_features")?,
        prev_action: r.f32_array("prev_action")?,
        plan: r.f32_matrix("plan")?,
        reward: r.f32("reward")?,
        terminated,
        truncated,
        intervention,
        objective,
        source: if offline {
            TransitionSource::Offline
        } else {
            TransitionSource::Online
        },
    };
    Ok(TransitionMessage {
        schema_version,
        transition,
    })
}

/// The tensors of a robot status.
pub(crate) fn robot_status_tensors(st: &RobotStatus) -> TensorSet {
    let mut s = TensorSet::default();
    s.u64("steps", st.steps);
    s.u32("laps", st.laps);
    s.u32("interventions", st.interventions);
    s.f32("robot_time", st.robot_time);
    s.u8s("finished", vec![], vec![u8::from(st.finished)]);
    s
}

/// A robot status from checked tensors.
pub(crate) fn robot_status_from(
    r: &TensorReader<'_>,
    schema_version: u32,
    robot_id: u32,
    actor_version: u64,
) -> Result<RobotStatus, WireError> {
    let [finished] = r.flags::<1>("finished")?;
    Ok(RobotStatus {
        schema_version,
        robot_id,
        steps: r.u64("steps")?,
        actor_version,
        laps: r.u32("laps")?,
        interventions: r.u32("interventions")?,
        robot_time: r.f32("robot_time")?,
        finished,
    })
}

/// The tensors of actor weights.
pub(crate) fn weights_tensors(w: &WeightsMessage) -> TensorSet {
    let mut s = TensorSet::default();
    s.u64("learner_step", w.learner_step);
    s.u8s(
        "actor",
        vec![w.weights.bytes.len()],
        w.weights.bytes.clone(),
    );
    s
}

/// Actor weights of version `version` from checked tensors.
pub(crate) fn weights_from(
    r: &TensorReader<'_>,
    schema_version: u32,
    version: u64,
) -> Result<WeightsMessage, WireError> {
    Ok(WeightsMessage {
        schema_version,
        learner_step: r.u64("learner_step")?,
        weights: ActorWeights {
            version,
            bytes: r.u8s("actor")?.to_vec(),
        },
    })
}

/// The tensors of a learner status.
pub(crate) fn learner_status_tensors(st: &LearnerStatus) -> TensorSet {
    let mut s = TensorSet::default();
    s.u64("processed_steps", st.processed_steps);
    s.u64("updates", st.updates);
    s
}

/// A learner status with `latest_version` from checked tensors.
pub(crate) fn learner_status_from(
    r: &TensorReader<'_>,
    schema_version: u32,
    latest_version: u64,
) -> Result<LearnerStatus, WireError> {
    Ok(LearnerStatus {
        schema_version,
        processed_steps: r.u64("processed_steps")?,
        updates: r.u64("updates")?,
        latest_version,
    })
}
