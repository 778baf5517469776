//! The error every sensor and camera configuration reports from `validate()`.

/// A sensor or camera configuration value is out of its valid range.
///
/// `field` names the offending field as `config.field` (e.g. `camera.size`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorConfigError {
    /// A real-valued field is outside its valid range (or not finite).
    #[error("{field} must be {expected} (got {value})")]
    OutOfRange {
        /// Offending field, `config.field`.
        field: &'static str,
        /// The value found.
        value: f32,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// A count field is outside its valid range.
    #[error("{field} must be {expected} (got {value})")]
    BadCount {
        /// Offending field, `config.field`.
        field: &'static str,
        /// The value found.
        value: usize,
        /// The valid range, in words.
        expected: &'static str,
    },
}

impl SensorConfigError {
    /// The offending field, `config.field`.
    pub fn field(&self) -> &'static str {
        match self {
            Self::OutOfRange { field, .. } | Self::BadCount { field, .. } => field,
        }
    }

    /// Check that `value` is finite and in `[lo, hi]`.
    pub(crate) fn check_range(
        field: &'static str,
        value: f32,
        lo: f32,
        hi: f32,
        expected: &'static str,
    ) -> Result<(), Self> {
        if value.is_finite() && value >= lo && value <= hi {
            Ok(())
        } else {
            Err(Self::OutOfRange {
                field,
                value,
                expected,
            })
        }
    }

    /// Check that `value` is finite and strictly positive, at most `hi`.
    pub(crate) fn check_positive(
        field: &'static str,
        value: f32,
        hi: f32,
        expected: &'static str,
    ) -> Result<(), Self> {
        if value.is_finite() && value > 0.0 && value <= hi {
            Ok(())
        } else {
            Err(Self::OutOfRange {
                field,
                value,
                expected,
            })
        }
    }
}
