//! Checks every message on receipt (SPEC S12): schema version, sizes,
//! shapes, finite values, actions within bounds. A message that fails is
//! dropped by the link that received it, counted and logged — it never
//! reaches the replay buffer or the robot's actor.

use std::fmt;

use selfi_core::ActionBounds;

use crate::online::Transition;
use crate::policy::PolicyConfig;
use crate::runtime::messages::{
    LearnerMessage, RobotMessage, RobotStatus, SCHEMA_VERSION, TransitionMessage, WeightsMessage,
};

/// What a receiver accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MessageLimits {
    /// Feature size `F` of the frozen encoder: the length of `features` and
    /// `next_features`.
    pub feature_dim: usize,
    /// Bounds of every action of a plan and of `prev_action` (m/s, rad/s).
    pub bounds: ActionBounds,
    /// Slack allowed outside `bounds` (default: `1e-3` m/s or rad/s).
    pub bounds_tolerance: f32,
    /// Most points in a transition's point cloud (default: `4096`).
    pub max_points: usize,
    /// Most pedestrian tracks in a transition (default: `256`).
    pub max_pedestrians: usize,
    /// Largest reward magnitude (default: `100.0`; the online reward of SPEC
    /// S8 is within about `±2`).
    pub max_abs_reward: f32,
    /// Largest actor-weights blob (default: `256 MiB`; the `paper` actor is
    /// about 0.3 MB).
    pub max_weights_bytes: usize,
}

impl MessageLimits {
    /// Limits for transitions of a policy with this architecture: its
    /// feature size, and commands within its actor's bounds widened to the
    /// robot's default command bounds (a previous action may be the
    /// teleoperator's); the other limits take their defaults.
    pub fn for_policy(config: &PolicyConfig) -> Self {
        let (a, r) = (config.action_bounds(), ActionBounds::default());
        let bounds = ActionBounds {
            v_min: a.v_min.min(r.v_min),
            v_max: a.v_max.max(r.v_max),
            omega_max: a.omega_max.max(r.omega_max),
        };
        Self::new(config.encoder.feature_dim(), bounds)
    }

    /// Limits for features of size `feature_dim` and actions within `bounds`.
    pub fn new(feature_dim: usize, bounds: ActionBounds) -> Self {
        Self {
            feature_dim,
            bounds,
            bounds_tolerance: 1e-3,
            max_points: 4096,
            max_pedestrians: 256,
            max_abs_reward: 100.0,
            max_weights_bytes: 256 << 20,
        }
    }
}

/// Why a message was dropped.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// Another schema version than [`SCHEMA_VERSION`].
    SchemaVersion {
        /// Version in the message.
        found: u32,
    },
    /// A vector of the wrong length.
    Length {
        /// The field.
        field: &'static str,
        /// Its length.
        found: usize,
        /// The length required.
        expected: usize,
    },
    /// More elements than allowed.
    TooLarge {
        /// The field.
        field: &'static str,
        /// Its size.
        found: usize,
        /// The limit.
        max: usize,
    },
    /// A NaN or infinity.
    NonFinite {
        /// The field.
        field: &'static str,
    },
    /// An action outside the bounds.
    OutOfBounds {
        /// The field.
        field: &'static str,
        /// The offending `(v, omega)`.
        action: [f32; 2],
    },
    /// A reward of implausible magnitude.
    Reward {
        /// The reward.
        value: f32,
    },
    /// Weights older than (or as old as) those already held.
    StaleWeights {
        /// Version in the message.
        version: u64,
        /// Newest version already received.
        newest: u64,
    },
    /// Weights that cannot be loaded into the robot's actor.
    CorruptWeights {
        /// What failed.
        reason: String,
    },
}

impl Rejection {
    /// A short stable name, for counters.
    pub fn kind(&self) -> &'static str {
        match self {
            Rejection::SchemaVersion { .. } => "schema_version",
            Rejection::Length { .. } => "length",
            Rejection::TooLarge { .. } => "too_large",
            Rejection::NonFinite { .. } => "non_finite",
            Rejection::OutOfBounds { .. } => "out_of_bounds",
            Rejection::Reward { .. } => "reward",
            Rejection::StaleWeights { .. } => "stale_weights",
            Rejection::CorruptWeights { .. } => "corrupt_weights",
        }
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejection::SchemaVersion { found } => write!(
                f,
                "schema version {found}, this build speaks {SCHEMA_VERSION}"
            ),
            Rejection::Length {
                field,
                found,
                expected,
            } => write!(f, "`{field}` has length {found}, expected {expected}"),
            Rejection::TooLarge { field, found, max } => {
                write!(f, "`{field}` has {found} elements, at most {max} allowed")
            }
            Rejection::NonFinite { field } => write!(f, "`{field}` holds a NaN or infinity"),
            Rejection::OutOfBounds { field, action } => write!(
                f,
                "`{field}` = ({}, {}) is outside the action bounds",
                action[0], action[1]
            ),
            Rejection::Reward { value } => write!(f, "reward {value} is implausibly large"),
            Rejection::StaleWeights { version, newest } => write!(
                f,
                "weights version {version} is not newer than version {newest} already received"
            ),
            Rejection::CorruptWeights { reason } => write!(f, "unusable weights: {reason}"),
        }
    }
}

fn schema(found: u32) -> Result<(), Rejection> {
    if found == SCHEMA_VERSION {
        Ok(())
    } else {
        Err(Rejection::SchemaVersion { found })
    }
}

fn finite(field: &'static str, values: impl IntoIterator<Item = f32>) -> Result<(), Rejection> {
    if values.into_iter().all(f32::is_finite) {
        Ok(())
    } else {
        Err(Rejection::NonFinite { field })
    }
}

fn within(field: &'static str, a: [f32; 2], limits: &MessageLimits) -> Result<(), Rejection> {
    let b = &limits.bounds;
    let tol = limits.bounds_tolerance;
    let ok = a[0] >= b.v_min - tol && a[0] <= b.v_max + tol && a[1].abs() <= b.omega_max + tol;
    if ok {
        Ok(())
    } else {
        Err(Rejection::OutOfBounds { field, action: a })
    }
}

/// Checks one transition against `limits`.
///
/// # Errors
///
/// The first [`Rejection`] found.
pub fn validate_transition(t: &Transition, limits: &MessageLimits) -> Result<(), Rejection> {
    for (field, v) in [
        ("features", &t.features),
        ("next_features", &t.next_features),
    ] {
        if v.len() != limits.feature_dim {
            return Err(Rejection::Length {
                field,
                found: v.len(),
                expected: limits.feature_dim,
            });
        }
        finite(field, v.iter().copied())?;
    }
    finite("prev_action", t.prev_action)?;
    finite("plan", t.plan.iter().flatten().copied())?;
    finite("reward", [t.reward])?;
    within("prev_action", t.prev_action, limits)?;
    for a in &t.plan {
        within("plan", *a, limits)?;
    }
    if t.reward.abs() > limits.max_abs_reward {
        return Err(Rejection::Reward { value: t.reward });
    }
    let o = &t.objective;
    if o.point_cloud.len() > limits.max_points {
        return Err(Rejection::TooLarge {
            field: "objective.point_cloud",
            found: o.point_cloud.len(),
            max: limits.max_points,
        });
    }
    if o.pedestrians.len() > limits.max_pedestrians {
        return Err(Rejection::TooLarge {
            field: "objective.pedestrians",
            found: o.pedestrians.len(),
            max: limits.max_pedestrians,
        });
    }
    finite("objective.goal_pose", o.goal_pose)?;
    finite(
        "objective.point_cloud",
        o.point_cloud.iter().flatten().copied(),
    )?;
    finite(
        "objective.pedestrians",
        o.pedestrians.iter().flatten().flatten().copied(),
    )?;
    finite(
        "objective.robot_past",
        o.robot_past.iter().flatten().copied(),
    )?;
    finite("objective.prev_action", o.prev_action)?;
    Ok(())
}

/// Checks a transition message (schema version, then the transition).
///
/// # Errors
///
/// The first [`Rejection`] found.
pub fn validate_transition_message(
    m: &TransitionMessage,
    limits: &MessageLimits,
) -> Result<(), Rejection> {
    schema(m.schema_version)?;
    validate_transition(&m.transition, limits)
}

/// Checks a robot status.
///
/// # Errors
///
/// The first [`Rejection`] found.
pub fn validate_status(s: &RobotStatus) -> Result<(), Rejection> {
    schema(s.schema_version)?;
    finite("robot_time", [s.robot_time])
}

/// Checks any robot → learner message.
///
/// # Errors
///
/// The first [`Rejection`] found.
pub fn validate_robot_message(m: &RobotMessage, limits: &MessageLimits) -> Result<(), Rejection> {
    match m {
        RobotMessage::Transition(t) => validate_transition_message(t, limits),
        RobotMessage::Status(s) => validate_status(s),
    }
}

/// Checks weights on receipt: schema version, size, and that the version is
/// newer than `newest` (the newest version already received, if any).
/// Whether the blob loads into the actor is checked when the robot swaps.
///
/// # Errors
///
/// The first [`Rejection`] found.
pub fn validate_weights(
    m: &WeightsMessage,
    newest: Option<u64>,
    limits: &MessageLimits,
) -> Result<(), Rejection> {
    schema(m.schema_version)?;
    if m.weights.bytes.len() > limits.max_weights_bytes {
        return Err(Rejection::TooLarge {
            field: "weights.bytes",
            found: m.weights.bytes.len(),
            max: limits.max_weights_bytes,
        });
    }
    if let Some(newest) = newest
        && m.weights.version <= newest
    {
        return Err(Rejection::StaleWeights {
            version: m.weights.version,
            newest,
        });
    }
    Ok(())
}

/// Checks any learner → robot message (`newest`: see [`validate_weights`]).
///
/// # Errors
///
/// The first [`Rejection`] found.
pub fn validate_learner_message(
    m: &LearnerMessage,
    newest: Option<u64>,
    limits: &MessageLimits,
) -> Result<(), Rejection> {
    match m {
        LearnerMessage::Weights(w) => validate_weights(w, newest, limits),
        LearnerMessage::Status(s) => schema(s.schema_version),
    }
}
