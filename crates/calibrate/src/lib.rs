//! Camera response recovery: which pixels to use ([`sampling`]) and how to solve for the inverse
//! response f⁻¹: Debevec & Malik ([`debevec`]), Robertson et al. ([`robertson`]), Mitsunaga &
//! Nayar ([`mitsunaga`]).
//!
//! Pipeline position: I/O → **calibrate** → merge → tone map → evaluate. The output is a
//! [`hdrkit_core::Response`] that the merge stage turns into lookup tables.
#![deny(missing_docs)]

pub mod debevec;
mod error;
pub mod mitsunaga;
pub mod robertson;
pub mod sampling;

pub use debevec::{calibrate_debevec, DebevecParams, DebevecReport};
pub use error::{CalibrateError, Result};
pub use mitsunaga::{calibrate_mitsunaga, MitsunagaParams, MitsunagaReport};
pub use robertson::{calibrate_robertson, RobertsonParams, RobertsonReport};
pub use sampling::{observe, select_samples, select_samples_with, Exclusion, Samples, Sampling};
