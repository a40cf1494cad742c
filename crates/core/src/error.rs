use thiserror::Error;

/// Errors raised when hdrkit's shared types are built from inconsistent parts.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CoreError {
    /// Pixel buffer length does not match width × height × channels.
    #[error("pixel buffer holds {got} values, but {width}x{height}x{channels} needs {expected}")]
    BufferSize {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// Channels per pixel.
        channels: usize,
        /// Values required.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// Only 1 (grey) or 3 (RGB) channels are supported for this operation.
    #[error("{0} channels are not supported (expected 1 or 3)")]
    Channels(usize),
    /// A bit depth outside 1..=16, or codes that do not fit it.
    #[error("{0}")]
    BitDepth(String),
    /// An exposure stack that cannot be merged or calibrated; the message names the frame.
    #[error("{0}")]
    Stack(String),
    /// A response curve that is malformed or does not match the data.
    #[error("{0}")]
    Response(String),
    /// A parameter outside its valid range.
    #[error("invalid parameter: {0}")]
    Parameter(String),
    /// An image larger than the resource limits allow ([`crate::limits`]).
    #[error("{0}")]
    Limit(String),
}

/// Result alias for [`CoreError`].
pub type Result<T, E = CoreError> = std::result::Result<T, E>;
