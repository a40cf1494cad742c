use thiserror::Error;

/// Errors of the plotting functions.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum VizError {
    /// A size, range or input that cannot be plotted.
    #[error("invalid plot parameter: {0}")]
    Parameter(String),
    /// The PNG encoder failed.
    #[error("cannot encode the plot as PNG: {0}")]
    Encode(String),
}

/// Result alias for [`VizError`].
pub type Result<T, E = VizError> = std::result::Result<T, E>;
