use hdrkit_core::CoreError;
use thiserror::Error;

/// Errors of the virtual camera and the scene generator.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SimError {
    /// A camera, curve or bracketing parameter outside its valid range.
    #[error("invalid parameter: {0}")]
    Parameter(String),
    /// A curve name that [`crate::Curve::parse`] does not know.
    #[error(
        "unknown response curve {0:?} (expected linear, gamma:<g>, srgb or filmic[:<contrast>])"
    )]
    UnknownCurve(String),
    /// A scene name that [`crate::Scene::parse`] does not know.
    #[error("unknown scene {0:?} (expected one of: {1})")]
    UnknownScene(String, String),
    /// A channel count the operation cannot handle; the message says what was expected.
    #[error("{0}")]
    Channels(String),
    /// The radiance map holds a NaN or an infinity.
    #[error("radiance at pixel ({x}, {y}) is {value}, not a finite number")]
    NonFinite {
        /// Column.
        x: usize,
        /// Row.
        y: usize,
        /// The offending value.
        value: f32,
    },
    /// The radiance map has no positive finite value to base exposure times on.
    #[error("the radiance map has no positive value; cannot choose exposure times")]
    NoSignal,
    /// A shared type rejected the parts it was built from.
    #[error(transparent)]
    Core(#[from] CoreError),
}

/// Result alias for [`SimError`].
pub type Result<T, E = SimError> = std::result::Result<T, E>;
