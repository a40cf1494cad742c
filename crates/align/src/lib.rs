//! Alignment and deghosting of exposure stacks.
//!
//! - [`estimate_shifts`] / [`apply_shifts`] / [`align`]: Ward's median threshold bitmap (MTB)
//!   registration (translation only, REFERENCE §3.1), with bit-packed bitmaps (64 pixels per
//!   word) searched coarse to fine.
//! - [`ghost_masks`]: per-frame masks that leave moving objects out of a merge (REFERENCE §3.2),
//!   for `hdrkit_merge::merge_debevec_masked` and the other masked merges.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod bitmap;
mod deghost;
mod error;
mod mtb;
mod shift;

pub use bitmap::Pyramid;
pub use deghost::{ghost_masks, DeghostParams, GhostMasks};
pub use error::{AlignError, Result};
pub use mtb::{
    align, calculate_shift, estimate_shifts, mtb_reference, Aligned, MtbParams, Threshold,
    MAX_BITS_LIMIT,
};
pub use shift::{apply_shifts, common_region};
