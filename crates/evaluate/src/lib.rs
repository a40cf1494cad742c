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
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod check;
mod error;
mod reexpose;

pub use check::{check_stack, compare_codes, HeldOut, Prediction, WellExposed};
pub use error::{EvaluateError, Result};
pub use reexpose::{reexpose, Reexposer};
