use thiserror::Error;

/// Why a metric could not be computed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MetricsError {
    /// Reference and test differ in width, height or channel count.
    #[error(
        "image sizes differ: reference {ref_w}x{ref_h}x{ref_c}, test {test_w}x{test_h}x{test_c}"
    )]
    SizeMismatch {
        /// Reference width.
        ref_w: usize,
        /// Reference height.
        ref_h: usize,
        /// Reference channels.
        ref_c: usize,
        /// Test width.
        test_w: usize,
        /// Test height.
        test_h: usize,
        /// Test channels.
        test_c: usize,
    },
    /// A NaN or infinite value where the metric needs finite ones.
    #[error("{which} image has a non-finite value {value} at pixel ({x}, {y})")]
    NonFinite {
        /// "reference" or "test".
        which: &'static str,
        /// Column.
        x: usize,
        /// Row.
        y: usize,
        /// The value.
        value: f32,
    },
    /// The image is too small for the metric's window or number of scales.
    #[error("image {width}x{height} is too small: {why}")]
    TooSmall {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
        /// What needs more pixels.
        why: String,
    },
    /// No pixel passed the metric's validity rule (e.g. positive and finite).
    #[error("no valid pixels: {0}")]
    NoValidPixels(String),
    /// A parameter outside its valid range.
    #[error("invalid parameter: {0}")]
    Parameter(String),
    /// ColorVideoVDP refused the input or the display.
    #[cfg(feature = "cvvdp")]
    #[error("ColorVideoVDP: {0}")]
    Vdp(String),
}

/// Result alias for [`MetricsError`].
pub type Result<T, E = MetricsError> = std::result::Result<T, E>;
