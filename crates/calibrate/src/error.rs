use thiserror::Error;

/// Errors of response recovery.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CalibrateError {
    /// The stack or response violates a shared-type invariant.
    #[error(transparent)]
    Core(#[from] hdrkit_core::CoreError),
    /// A parameter outside its valid range.
    #[error("invalid calibration parameter: {0}")]
    Parameter(String),
    /// An option given for a method (or a sampling) that does not use it: refused rather than
    /// ignored. `option` is the [`crate::CalibrateOptions`] field.
    #[error("{option} does not apply to {chosen} (only to {})", applies_to.join(", "))]
    NotApplicable {
        /// The option ([`crate::CalibrateOptions`] field name).
        option: &'static str,
        /// The method or sampling in force.
        chosen: &'static str,
        /// What it applies to.
        applies_to: Vec<&'static str>,
    },
    /// The data cannot determine a response (too few usable samples, all clipped, degenerate).
    #[error("cannot calibrate: {0}")]
    Degenerate(String),
}

/// Result alias for [`CalibrateError`].
pub type Result<T, E = CalibrateError> = std::result::Result<T, E>;
