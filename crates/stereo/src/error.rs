use thiserror::Error;

/// Errors of the stereo HDR pipeline.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StereoError {
    /// Inconsistent images, responses or parameters in the shared types.
    #[error(transparent)]
    Core(#[from] hdrkit_core::CoreError),
    /// Re-exposure failed.
    #[error(transparent)]
    Evaluate(#[from] hdrkit_evaluate::EvaluateError),
    /// Two images that must match (views, frames, labels) do not.
    #[error("{0}")]
    Mismatch(String),
    /// A parameter outside its valid range.
    #[error("invalid parameter: {0}")]
    Parameter(String),
}

/// Result alias for [`StereoError`].
pub type Result<T, E = StereoError> = std::result::Result<T, E>;
