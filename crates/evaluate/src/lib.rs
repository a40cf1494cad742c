//! Evaluation: how good a radiance map and its response are, from real photographs alone.
//!
//! Pipeline position: I/O → calibrate → merge → tone map → **evaluate**.
//!
//! - [`reexpose`]: a radiance map through a camera response at another exposure time, back to
//!   codes (with the clipping that implies).
//! - [`compare_codes`]: PSNR and mean absolute code error of a predicted image against a real one
//!   over its well-exposed values.
//! - [`check_stack`]: leave-one-out exposure prediction: merge all but one exposure, predict the
//!   held-out one, score it — ground truth from real photos, without a reference map.
//! - [`compare`]: the comparison protocol of a test image against a reference (picture or
//!   radiance): which metrics of `hdrkit-metrics` by default, pictures through a display model,
//!   an exposure fit, absolute scaling for PU21 and ColorVideoVDP, one [`CompareReport`].
//!
//! - [`ViewMetric`]: the stereo seed's score of an HDR view on its HDR display (PU21).
//!
//! Features: `serde` (`Serialize` on the compare report), `cvvdp` (ColorVideoVDP in
//! [`compare`]).
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod check;
mod compare;
mod error;
mod reexpose;
mod view_score;

pub use check::{check_stack, compare_codes, mean_scores, HeldOut, Prediction, WellExposed};
pub use compare::{
    compare, CompareImage, CompareMetrics, CompareOptions, CompareReport, DynamicRangeReport,
    ImageKind, LogErrorReport, Metric, Outcome, Percentile, PsnrReport, Pu21PsnrReport,
    RangeReport, RelErrorReport, SsimReport, ValueReport, VdpReport,
};
pub use error::{EvaluateError, Result};
pub use reexpose::{reexpose, Reexposer};
pub use view_score::ViewMetric;
