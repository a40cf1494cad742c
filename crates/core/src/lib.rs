//! Shared types of hdrkit: every stage of the pipeline (I/O → calibrate → merge → tone map →
//! evaluate) speaks in these.
//!
//! - [`Image<T>`]: interleaved H × W × C pixels; [`Radiance`] = `Image<f32>` is the one radiance type.
//! - [`CodeImage`]: what a camera recorded, integer codes of a declared bit depth (8..=16).
//! - [`ExposureStack`]: code images of one scene with their exposure times, validated.
//! - [`Response`]: an inverse camera response f⁻¹ (code → linear relative exposure) per channel.
//! - [`Weight`]: the certainty weight of a code value used by calibration and merging.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod codes;
mod error;
pub mod fastmath;
pub mod filter;
mod image;
pub mod limits;
mod named;
pub mod pixel_flags;
mod response;
mod stack;
pub mod stats;
#[doc(hidden)]
pub mod testdata;
mod weight;

pub use codes::{CodeData, CodeImage, CodeSlice, CodeView};
pub use error::{CoreError, Result};
pub use image::{Image, Radiance};
pub use response::Response;
pub use stack::{ExposureStack, Frame, FrameView, StackView};
pub use weight::Weight;

/// Rec. 709 (sRGB) luminance coefficients of linear R, G, B: the luminance every hdrkit stage
/// uses unless a peer's own constants are being matched.
pub const REC709: [f32; 3] = [0.2126, 0.7152, 0.0722];
/// [`REC709`] in f64, for computations in double precision (the same decimal coefficients).
pub const REC709_F64: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Progress callback used by long-running library work: called with (done, total).
///
/// Libraries never draw progress bars; the CLI turns these calls into one.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// A progress callback that ignores every report.
pub fn no_progress(_done: u64, _total: u64) {}
