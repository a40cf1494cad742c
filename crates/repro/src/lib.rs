//! Reproductions of the seeds' evaluations, kept out of the kernel crates they evaluate: the
//! polarization seed's ground truth from a multi-exposure sweep (§III.B), its check of the
//! radiometric model on real data (§III.A) and the scores of its Table II ([`table_ii`]).
//!
//! They compose the stages — `hdrkit-polar`'s reconstruction and ITM baselines,
//! `hdrkit-merge`'s exposure merges, `hdrkit-tonemap`'s display mapping, `hdrkit-metrics`'
//! scores — so that the polarization crate itself needs none of merge, tone mapping or metrics.
//! Errors are the polarization crate's [`PolarError`](hdrkit_polar::PolarError).
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod truth;

pub use truth::{
    bin_2x2, check_sweep, ground_truth, model_check, table_ii, BaselineScores, ExposureRow,
    FrameCheck, GroundTruth, MethodSummary, ModelCheck, ModelCheckParams, RelDiff, ScoreParams,
    Scorer, Scores, SweepCheck, SweepFrame, SweepParams, TableII, TableParams, TruthMerge,
    TruthParams,
};
