//! Alignment and deghosting of exposure stacks: the step between loading a hand-held bracket
//! and merging it.
//!
//! - [`estimate_shifts`] / [`apply_shifts`] / [`align`]: Ward's median threshold bitmap (MTB)
//!   registration (translation only, REFERENCE §3.1) on bit-packed bitmaps (64 pixels per
//!   word), about 3 ms per 484 × 714 frame on 2 threads. Where it departs from Ward's paper and
//!   OpenCV's `AlignMTB` (each measured in the tests, each documented where it is set):
//!   - the threshold is a percentile chosen per pair so that it is well exposed in both frames
//!     ([`Threshold::Adaptive`]), taken over the region the two share at the shift found and
//!     re-taken until it settles;
//!   - frames are chained to their neighbours in exposure ([`MtbParams::chain`]);
//!   - Ward's coarsest levels are replaced by an exhaustive search of the whole range at
//!     1/2^(max_bits−4) resolution, followed by ±2 (not ±1) refinements; the error is the fraction
//!     of the compared pixels that differ, not their count; ties stay at the centre.
//! - [`align_homography`] / [`estimate_homographies`] / [`apply_homographies`]: a homography
//!   per frame (rotation, scale and perspective besides translation) by ECC (Evangelidis &
//!   Psarakis 2008) on exposure-invariant rank images, coarse to fine from the MTB translation;
//!   the codes resampled bilinearly into the reference's geometry and cropped to the rectangle
//!   every frame covers. Within 0.4 px RMS of the truth on the virtual camera's brackets (3°,
//!   3 %, 60 px, 2 stops between neighbours); a frame that cannot be registered is reported,
//!   not warped blindly.
//! - [`ghost_masks`]: per-frame masks that leave moving objects out of a merge (REFERENCE §3.2):
//!   every sample an interval of ln radiance from the response and a noise model fitted to the
//!   stack, tested against a reference exposure's 3 × 3 neighbourhood, cleaned into regions. For
//!   `hdrkit_merge::merge_debevec_masked` and the other masked merges (1 = use, 0 = leave out).
//!
//! ```
//! use hdrkit_align::{align, ghost_masks, DeghostParams, MtbParams};
//! use hdrkit_core::{ExposureStack, Frame};
//! use hdrkit_simulate::{auto_times, Bracketing, Camera, Scene};
//!
//! // Five exposures from the virtual camera; it moved by (5, −3) px for the first one.
//! let camera = Camera::default();
//! let big = Scene::Window.render(300, 240, 3).unwrap();
//! let times = auto_times(&big, 5, &camera, &Bracketing::default()).unwrap();
//! let cut = |img: &hdrkit_core::CodeImage, x0: usize, y0: usize| {
//!     let (w, h) = (256, 192);
//!     let rows = (y0..y0 + h).flat_map(|y| {
//!         let start = (y * img.width() + x0) * 3;
//!         (start..start + w * 3).map(|k| img.data().get(k) as u8)
//!     });
//!     hdrkit_core::CodeImage::from_u8(w, h, 3, rows.collect()).unwrap()
//! };
//! let frames = camera.render_stack(&big, &times).unwrap();
//! let corners = [(25, 17), (20, 20), (20, 20), (20, 20), (20, 20)];
//! let stack = ExposureStack::new(
//!     frames.iter().zip(&times).zip(corners).map(|((img, &time), (x, y))| Frame {
//!         image: cut(img, x, y),
//!         time,
//!         name: format!("{time} s"),
//!     })
//!     .collect(),
//! )
//! .unwrap();
//!
//! let aligned = align(&stack, &MtbParams { max_bits: 5, ..MtbParams::default() }).unwrap();
//! assert_eq!(aligned.reference, 2); // the middle exposure
//! assert_eq!(aligned.shifts, [(5, -3), (0, 0), (0, 0), (0, 0), (0, 0)]);
//! let response = camera.inverse_response(3).unwrap();
//! let ghosts = ghost_masks(&aligned.stack, &response, &DeghostParams::default()).unwrap();
//! assert_eq!(ghosts.masks.len(), 5);
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod bitmap;
mod deghost;
mod error;
mod homography;
mod mtb;
mod shift;

pub use bitmap::Pyramid;
pub use deghost::{ghost_masks, DeghostParams, GhostMasks};
pub use error::{AlignError, Result};
pub use homography::{
    align_homography, apply_homographies, covered_region, estimate_homographies, AlignedHomography,
    Homography, HomographyParams, HomographyReport,
};
pub use mtb::{
    align, calculate_shift, estimate_shifts, mtb_reference, Aligned, MtbParams, Threshold,
    MAX_BITS_LIMIT,
};
pub use shift::{apply_shifts, common_region};
