//! Errors of the simulator: invalid configuration, invalid scenario.

use crate::scenario::ScenarioError;

/// A configuration field has an invalid value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("config field `{field}`: {message}")]
pub struct ConfigError {
    /// Path of the field, e.g. `crowd.time_horizon`.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl ConfigError {
    /// An error about `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// The simulator could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The simulator configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The simulated robot failed (no free start pose, invalid command).
    #[error(transparent)]
    Robot(#[from] selfi_core::RobotError),
}

impl From<crate::sensors::SensorConfigError> for ConfigError {
    fn from(e: crate::sensors::SensorConfigError) -> Self {
        use crate::sensors::SensorConfigError as E;
        let field = match &e {
            E::OutOfRange { field, .. } | E::BadCount { field, .. } => *field,
        };
        Self::new(field, e.to_string())
    }
}
