//! Errors of figure rendering.

use std::path::PathBuf;

use crate::AtomicWriteError;

/// Why a figure could not be produced.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The input cannot be drawn (e.g. a camera frame of the wrong size).
    #[error("{figure}: invalid input: {reason}")]
    InvalidInput {
        /// Which figure.
        figure: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The plotting backend failed.
    #[error("{figure}: rendering failed: {message}")]
    Render {
        /// Which figure.
        figure: &'static str,
        /// The backend's message.
        message: String,
    },
    /// Encoding the image failed.
    #[error("cannot encode `{}`: {source}", path.display())]
    Encode {
        /// The file being written.
        path: PathBuf,
        /// The encoder error.
        #[source]
        source: image::ImageError,
    },
    /// Writing the file failed.
    #[error(transparent)]
    Write(#[from] AtomicWriteError),
}

impl FigureError {
    /// Map a plotting-backend error of `figure` to [`FigureError::Render`].
    pub(crate) fn render<E: std::fmt::Display>(figure: &'static str) -> impl Fn(E) -> Self {
        move |e| FigureError::Render {
            figure,
            message: e.to_string(),
        }
    }
}
