use thiserror::Error;

/// Errors of exposure merging.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MergeError {
    /// The stack or response violates a shared-type invariant, or they do not fit each other.
    #[error(transparent)]
    Core(#[from] hdrkit_core::CoreError),
}

/// Result alias for [`MergeError`].
pub type Result<T, E = MergeError> = std::result::Result<T, E>;
