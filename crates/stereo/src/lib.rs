//! Stereoscopic HDR video from two LDR cameras (seed 002, chapter 3).
//!
//! Building blocks shared by the spatial mode (one camera short, the other long: disparity) and
//! the temporal mode (each camera alternating exposures: motion):
//! - [`CodeLut`]: re-exposure of codes to another exposure time through a linear or non-linear
//!   response (§3.3, Eq. 3.2–3.3), and the 8-bit images the matchers compare.
//! - [`Regions`]: a partition into blocks or segments, as runs of pixels, with adjacency.
//! - [`classify()`]: the three region classes of §3.4.3.
//! - [`match_regions`]: winner-takes-all offset search with SAD (Eq. 3.4/3.6) or NCC.
//! - [`HatMerge`]: the hat-weighted merge of aligned frames (§3.6, Eq. 3.8–3.9).
//!
//! The spatial mode (§3.4) on top of them:
//! - [`oversegment`]: edge-preserving over-segmentation (§3.4.4).
//! - [`propagate`]: iterative disparity propagation into clipped regions (Eq. 3.7).
//! - [`fetch()`]: the other view aligned to the current one, with disparity and class maps.
//! - [`spatial_hdr`]: the whole spatial mode, both views of a short/long stereo pair to HDR.
//!
//! The temporal mode (§2.1, §3.5):
//! - [`motion`]: exposure-aware motion estimation and compensation of one frame to a reference.
//! - [`temporal`]: HDR frames from a sequence cycling through N exposures, in memory
//!   ([`temporal_hdr`]) or streamed ([`TemporalStream`]).
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod classify;
mod error;
pub mod fetch;
pub mod idp;
pub mod lut;
pub mod matching;
pub mod merge;
pub mod motion;
pub mod options;
pub mod regions;
pub mod segment;
pub mod spatial;
pub mod study;
pub mod temporal;

pub use classify::{classify, ClipRule, Exposure, RegionClass};
pub use error::{Result, StereoError};
pub use fetch::{class_code, fetch, Fetched};
pub use idp::{propagate, Propagation};
pub use lut::CodeLut;
pub use matching::{cost_at, match_regions, match_regions_coarse_to_fine, Cost, Match, Search};
pub use merge::HatMerge;
pub use motion::{align, Aligned, Aligner, MotionField, MotionParams, MotionReport};
pub use options::{MotionOptions, SpatialOptions};
pub use regions::{Regions, Run};
pub use segment::{oversegment, SegmentParams};
pub use spatial::{
    spatial_hdr, Consensus, Segmentation, SpatialHdr, SpatialParams, SpatialReport, View,
    ViewReport,
};
pub use study::{pair_study, PairStudy, Series};
pub use temporal::{temporal_hdr, TemporalFrame, TemporalParams, TemporalReport, TemporalStream};
