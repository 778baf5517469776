//! Errors raised while loading or validating a scenario.

/// A scenario could not be loaded; names the file and the offending field.
#[derive(Debug, thiserror::Error)]
#[error("scenario {source_name}: {kind}")]
pub struct ScenarioError {
    /// File path or built-in name the scenario came from.
    pub source_name: String,
    /// What is wrong.
    pub kind: ScenarioErrorKind,
}

/// What is wrong with a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioErrorKind {
    /// The file could not be read.
    #[error("cannot read file: {0}")]
    Io(#[from] std::io::Error),
    /// The text is not valid TOML/JSON for the schema (unknown field, wrong
    /// type, ...): position, the parser's message and a short excerpt of the
    /// line ([`crate::parse_excerpt`]).
    #[error("{0}")]
    Parse(String),
    /// A field has an invalid value.
    #[error("field `{field}`: {message}")]
    Invalid {
        /// Path of the field, e.g. `furniture[2].radius`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// The name is neither a built-in scenario nor an existing file.
    #[error("unknown scenario (built-ins: {builtins}; or give a path to a .toml/.json file)")]
    Unknown {
        /// Comma-separated list of built-in names.
        builtins: String,
    },
}

impl ScenarioError {
    pub(crate) fn invalid(
        source: &str,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            source_name: source.to_string(),
            kind: ScenarioErrorKind::Invalid {
                field: field.into(),
                message: message.into(),
            },
        }
    }
}
