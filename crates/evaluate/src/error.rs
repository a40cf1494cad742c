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
    /// A metric could not be computed.
    #[error(transparent)]
    Metrics(#[from] hdrkit_metrics::MetricsError),
    /// [`crate::compare()`]'s images differ in size or channel count (`[width, height,
    /// channels]` of each).
    #[error(
        "the reference is {}x{} with {} channel(s) but the test is {}x{} with {} channel(s): \
         compare needs the same size and channels",
        reference[0], reference[1], reference[2], test[0], test[1], test[2]
    )]
    CompareSizes {
        /// The reference's width, height, channels.
        reference: [usize; 3],
        /// The test's width, height, channels.
        test: [usize; 3],
    },
    /// Options ([`crate::CompareOptions`] field names) that must all be positive are not.
    #[error("{} must be positive", options.join(" and "))]
    NotPositive {
        /// The options, as field names.
        options: &'static [&'static str],
    },
    /// Two options that exclude each other (field names).
    #[error("{option} does not apply with {other} ({why})")]
    Conflict {
        /// The option given.
        option: &'static str,
        /// The option it cannot go with.
        other: &'static str,
        /// Why.
        why: &'static str,
    },
    /// An option (field name) given where nothing would use it.
    #[error("{option} applies only to {applies_to}")]
    NotApplicable {
        /// The option given.
        option: &'static str,
        /// What uses it.
        applies_to: &'static str,
    },
    /// An option (field name) could not do its work on these inputs.
    #[error("{option}: {why}")]
    OptionFailed {
        /// The option.
        option: &'static str,
        /// What went wrong.
        why: &'static str,
    },
    /// Asked for something this build lacks: the cargo feature that provides it.
    #[error("built without the {feature} feature")]
    MissingFeature {
        /// The feature.
        feature: &'static str,
    },
}

/// Result alias for [`EvaluateError`].
pub type Result<T, E = EvaluateError> = std::result::Result<T, E>;
