//! Errors of the model-based objective and of its pedestrian model.

use thiserror::Error;

/// What can go wrong when configuring or evaluating `J_sacson`, or when
/// building, running or training PedNet (the objective's pedestrian model).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ObjectiveError {
    /// A configuration value outside its valid range.
    #[error("invalid config: {field} = {value}: {reason}")]
    InvalidConfig {
        /// Dotted path of the offending field, e.g. `SacsonObjectiveConfig.gamma`.
        field: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What a valid value looks like.
        reason: &'static str,
    },
    /// An input tensor whose shape does not fit the others.
    #[error("tensor `{tensor}` has shape {found:?}, expected {expected}")]
    Shape {
        /// Name of the input, e.g. `point_cloud`.
        tensor: &'static str,
        /// The expected shape, e.g. `[B, P, 2]` with `B = 4`.
        expected: String,
        /// The shape that was given.
        found: Vec<usize>,
    },
    /// The pedestrian term is enabled and pedestrians are tracked, but no
    /// pedestrian model was passed.
    #[error(
        "the pedestrian term has weight {weight} and {pedestrians} pedestrian slots, but no pedestrian model was given"
    )]
    MissingPedestrianModel {
        /// The configured pedestrian weight.
        weight: f32,
        /// Number of pedestrian slots `K` in the input.
        pedestrians: usize,
    },
    /// Too few samples to train or evaluate.
    #[error("{what}: need at least {needed} samples, got {found}")]
    NotEnoughSamples {
        /// What needed them, e.g. `PedNet training split`.
        what: &'static str,
        /// The minimum.
        needed: usize,
        /// What was available.
        found: usize,
    },
    /// A sample with a non-finite value.
    #[error("sample {index}: {what} is not finite")]
    NonFiniteSample {
        /// Index of the sample in the given slice.
        index: usize,
        /// Which field.
        what: &'static str,
    },
}

/// `Ok(())` if `ok`, otherwise [`ObjectiveError::InvalidConfig`] naming `field`.
pub(crate) fn check_config(
    ok: bool,
    field: &'static str,
    value: impl std::fmt::Display,
    reason: &'static str,
) -> Result<(), ObjectiveError> {
    if ok {
        Ok(())
    } else {
        Err(ObjectiveError::InvalidConfig {
            field,
            value: value.to_string(),
            reason,
        })
    }
}

/// `Ok(())` if `found` matches `expected`, where `None` entries match any size.
pub(crate) fn check_shape(
    tensor: &'static str,
    found: &[usize],
    expected: &[Option<usize>],
) -> Result<(), ObjectiveError> {
    let matches = found.len() == expected.len()
        && found
            .iter()
            .zip(expected)
            .all(|(f, e)| e.is_none_or(|e| e == *f));
    if matches {
        Ok(())
    } else {
        let dims: Vec<String> = expected
            .iter()
            .map(|e| e.map_or_else(|| "_".to_string(), |e| e.to_string()))
            .collect();
        Err(ObjectiveError::Shape {
            tensor,
            expected: format!("[{}]", dims.join(", ")),
            found: found.to_vec(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_check_names_tensor_and_expected_dims() {
        assert!(check_shape("tau", &[4, 8, 2], &[Some(4), Some(8), Some(2)]).is_ok());
        assert!(check_shape("tau", &[4, 8, 2], &[None, Some(8), None]).is_ok());
        let err = check_shape("tau", &[4, 7, 2], &[Some(4), Some(8), Some(2)]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "tensor `tau` has shape [4, 7, 2], expected [4, 8, 2]"
        );
        let err = check_shape("tau", &[4, 8], &[None, Some(8), Some(2)]).unwrap_err();
        assert!(err.to_string().contains("[_, 8, 2]"), "{err}");
    }

    #[test]
    fn config_check_names_the_field() {
        let err = check_config(false, "X.gamma", 1.5, "must be in (0, 1]").unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid config: X.gamma = 1.5: must be in (0, 1]"
        );
        assert!(check_config(true, "X.gamma", 0.5, "").is_ok());
    }
}
