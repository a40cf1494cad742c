use thiserror::Error;

/// Errors of exposure merging.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MergeError {
    /// The stack or response violates a shared-type invariant, or they do not fit each other.
    #[error(transparent)]
    Core(#[from] hdrkit_core::CoreError),
    /// An option given for a merge that does not use it: refused rather than ignored.
    /// `option` is the [`crate::MergeOptions`] field.
    #[error("{option} does not apply to the {chosen} merge ({why})")]
    NotApplicable {
        /// The option ([`crate::MergeOptions`] field name).
        option: &'static str,
        /// The merge in force.
        chosen: &'static str,
        /// What it applies to instead, and why.
        why: &'static str,
    },
    /// Input that a stage cannot work from (the message says what and why).
    #[error("{0}")]
    Parameter(String),
}

/// Result alias for [`MergeError`].
pub type Result<T, E = MergeError> = std::result::Result<T, E>;
