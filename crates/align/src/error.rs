use hdrkit_core::CoreError;
use thiserror::Error;

/// Errors of alignment and deghosting. Configuration is validated into these, never asserted.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum AlignError {
    /// A shared type could not be built or resampled (stack, image, response).
    #[error(transparent)]
    Core(#[from] CoreError),
    /// A parameter outside its valid range; the message names it and its value.
    #[error("invalid parameter: {0}")]
    Parameter(String),
    /// The frames are too small for the requested search range.
    #[error(
        "frames of {width}x{height} are too small for max_bits {max_bits}: shifts up to {max_shift} px \
         need at least {min_side} px on each side; use max_bits {largest} or less"
    )]
    TooSmall {
        /// Frame width in pixels.
        width: usize,
        /// Frame height in pixels.
        height: usize,
        /// The requested `max_bits`.
        max_bits: u32,
        /// The largest shift that `max_bits` allows, `2^max_bits − 1`.
        max_shift: u32,
        /// The smallest side these `max_bits` need, `2^(max_bits+1)`.
        min_side: usize,
        /// The largest `max_bits` these frames allow (0 when none does).
        largest: u32,
    },
    /// Shifts that do not fit the stack: wrong count, or larger than the frames.
    #[error("{0}")]
    Shifts(String),
    /// A response that does not match the stack (channel count, bit depth, all-zero table).
    #[error("{0}")]
    Response(String),
    /// A frame whose homography alignment did not converge (e.g. a featureless frame, or frames
    /// of different scenes).
    #[error("{frame}: the homography alignment did not converge: {reason}")]
    NotConverged {
        /// The frame's name.
        frame: String,
        /// Why (the frame's [`crate::HomographyReport::failure`]).
        reason: String,
    },
}

/// Result alias for [`AlignError`].
pub type Result<T, E = AlignError> = std::result::Result<T, E>;
