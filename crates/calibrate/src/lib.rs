//! Camera response recovery: which pixels to use ([`sampling`]) and how to solve for the inverse
//! response f⁻¹: Debevec & Malik ([`debevec`]), Robertson et al. ([`robertson`]), Mitsunaga &
//! Nayar ([`mitsunaga`]); one entry for all three ([`calibrate`], which also makes the curve
//! physically valid, [`validity`]) and the choice a stack makes for itself by predicting its own
//! frames ([`auto`]); and the options a user gives laid over the defaults, refusing what the
//! chosen method does not use ([`CalibrateOptions`], [`calibrate_with`]).
//!
//! Pipeline position: I/O → **calibrate** → merge → tone map → evaluate. The output is a
//! [`hdrkit_core::Response`] that the merge stage turns into lookup tables.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod auto;
pub mod debevec;
mod error;
mod method;
pub mod mitsunaga;
mod options;
pub mod robertson;
pub mod sampling;
pub mod validity;

pub use auto::{calibrate_auto, equal_ratio_step, AutoCalibration, AutoParams, CandidateScore};
pub use debevec::{calibrate_debevec, DebevecParams, DebevecReport};
pub use error::{CalibrateError, Result};
pub use method::{calibrate, Calibration, Method, MethodReport};
pub use mitsunaga::{calibrate_mitsunaga, MitsunagaParams, MitsunagaReport};
pub use options::{
    calibrate_with, CalibrateOptions, Calibrated, MethodKind, Plan, SamplingKind,
    DEFAULT_OPTION_PERCENTILE_STEP, DEFAULT_PATCH_RADIUS, DEFAULT_SAMPLING_SEED,
};
pub use robertson::{calibrate_robertson, RobertsonParams, RobertsonReport};
pub use sampling::{observe, select_samples, select_samples_with, Exclusion, Samples, Sampling};
