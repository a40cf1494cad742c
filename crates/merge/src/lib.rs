//! Exposure merging: an [`ExposureStack`](hdrkit_core::ExposureStack) and its inverse response
//! become one radiance map.
//!
//! Pipeline position: I/O → calibrate → **merge** → tone map → evaluate.
//!
//! Every merge is one fused pass over the stack: per output row, each frame's codes are looked up
//! in per-channel tables (`ln f⁻¹`, weight) and accumulated, then the row is finished; rows run in
//! parallel with rayon. No per-pixel allocation, no intermediate per-frame images.
//!
//! [`fuse_mertens`] (Mertens et al. 2007 exposure fusion) skips the radiance map: it blends the
//! display-referred frames by pyramid weights and needs neither response nor times.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod debevec;
mod error;
pub mod exposures;
mod fallback;
mod fastexp;
mod lut;
mod mertens;
mod method;
mod noise;
mod noise_kernel;
pub mod robertson;
mod rows;

pub use debevec::{merge_debevec, merge_debevec_masked, MergeParams, MergeReport};
pub use error::{MergeError, Result};
pub use exposures::{estimate_exposures, EstimateOptions, ExposureEstimate};
pub use fallback::clipping_mask;
pub use mertens::{fuse_mertens, fuse_mertens_images, mertens_weights, MertensParams};
pub use method::{
    merge, to_relative, MergeKind, MergeMethod, MergeOptions, Merged, UncertaintyKind,
};
pub use noise::{
    leave_one_out, merge_noise_optimal, NoiseMerge, NoiseMergeParams, NoiseModel, NoiseSource,
};
pub use robertson::{merge_robertson, merge_robertson_masked, RobertsonMergeParams};
