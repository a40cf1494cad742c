use thiserror::Error;

/// Errors of evaluation.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum EvaluateError {
    /// Inconsistent images, responses or parameters.
    #[error(transparent)]
    Core(#[from] hdrkit_core::CoreError),
    /// The calibrate-and-merge pipeline under test failed on a sub-stack.
    #[error("leaving out {frame}: {msg}")]
    Pipeline {
        /// The held-out frame's name.
        frame: String,
        /// The pipeline's error.
        msg: String,
    },
}

/// Result alias for [`EvaluateError`].
pub type Result<T, E = EvaluateError> = std::result::Result<T, E>;
