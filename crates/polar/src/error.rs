//! Errors of the polarization crate.

/// What can go wrong with polarization data.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolarError {
    /// The four angle planes differ in size, channels or depth.
    #[error("angle planes differ: {0}")]
    Mismatch(String),
    /// A mosaic whose size does not fit its cell layout.
    #[error("{0}")]
    Mosaic(String),
    /// A parameter outside its domain.
    #[error("{0}")]
    Parameter(String),
    /// An error of the shared types.
    #[error(transparent)]
    Core(#[from] hdrkit_core::CoreError),
}

/// Result with [`PolarError`].
pub type Result<T> = std::result::Result<T, PolarError>;
