//! The radiometric fidelity benchmark: is hdrkit's radiance a measurement on cameras it has never
//! seen?
//!
//! Every calibration + merge pipeline ([`pipelines`]) is scored on two corpora:
//!
//! - **synthetic** ([`synthetic`]): a grid of virtual cameras — ten response families (sRGB,
//!   gamma 1.8/2.2/2.6, filmic, sigmoids in log exposure, a linear sensor on a black pedestal, a
//!   log sensor) at 8 to 16 bits, three noise levels, brackets of 3 to 15 exposures 0.5 to 3 stops
//!   apart, even and uneven, JPEG-compressed 8-bit frames, scenes of 8 to 25 stops. Each stack is
//!   scored by the median relative radiance error against its truth (one scale per channel) and
//!   divided by the oracle's (true response, true noise model, noise-optimal merge);
//! - **real** ([`real`]): every multi-exposure stack in `../shared/data`, scored by leave-one-out
//!   exposure prediction (PSNR over the held-out frame's well-exposed values), OpenCV's pipeline
//!   beside hdrkit's.
//!
//! [`run`] scores both and summarises per pipeline ([`Report`]); `hdrkit bench fidelity` prints
//! it. It is a measurement, not a test: it takes minutes.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod artefacts;
pub mod pipeline;
pub mod real;
mod report;
pub mod synthetic;

pub use pipeline::{pipelines, Pipeline};
pub use report::{run, Options, PipelineSummary, Report};
