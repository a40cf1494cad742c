//! Photometric calibration of HDR cameras (seed 001, Krawczyk, Goesele & Seidel 2005): turn a
//! camera into a luminance meter, HDR sensors included.
//!
//! - [`encoding`]: decode sensor words — plain 10/12/14/16-bit raw, mantissa/exponent words of
//!   locally auto-adaptive sensors (`m·2^e`), logarithmic sensors with an unusable offset range.
//! - [`exposure`]: relative exposure from time, aperture, ISO/gain and ND filters; several capture
//!   set-ups stitched into one calibration stack (seed §3.2, §4.1).
//! - Response recovery for any bit depth is hdrkit-calibrate's Robertson
//!   (`hdrkit_calibrate::calibrate_robertson`, run by the caller on [`exposure`]'s stack), whose
//!   memory is linear in the code levels.
//! - [`absolute`]: patches of measured luminance, the scale minimising the relative error, errors
//!   inside and outside the calibrated range (seed §3.3, §4.3).
//! - [`mod@fit`]: parametric responses fitted to codes vs luminance, inverted to extrapolate (§4.4).
//! - [`calibration`]: the calibration file (response or fit, scale, metadata) and applying it.
//! - [`report`]: Figures 4–5 as PNG plots and Table 1 as Markdown.
//! - [`sensor`]: virtual log and mantissa/exponent sensors on top of hdrkit-simulate, and a
//!   chart of known luminance, for synthetic ground truth.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod absolute;
pub mod calibration;
mod csv;
pub mod encoding;
mod error;
pub mod exposure;
pub mod fit;
pub mod report;
pub mod sensor;

pub use absolute::{
    absolute_calibration, calibrate_patches, read_patches, AbsoluteReport, PatchBox,
    PatchCalibration, PatchOptions,
};
pub use calibration::Calibration;
pub use encoding::{Encoding, MantissaExponent};
pub use error::{PhotometricError, Result};
pub use exposure::{stitch, Exposure, Setup};
pub use fit::{fit, read_points, Fit, Model, Point, PointCheck};
pub use sensor::VirtualSensor;

/// Mean value of every patch box in its condition's image: `image(condition)` gives the image
/// (and optional per-value validity) a patch was measured in. Fails, naming the patch, when a
/// box lies outside its image or a condition has no image.
pub fn patch_values<'a>(
    patches: &[PatchBox],
    image: impl Fn(&str) -> Option<(&'a hdrkit_core::Radiance, Option<&'a [bool]>)>,
) -> Result<Vec<Option<f64>>> {
    patches
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (img, valid) = image(&p.condition).ok_or_else(|| PhotometricError::Patch {
                index: i,
                condition: p.condition.clone(),
                msg: "no image was given for this condition".into(),
            })?;
            absolute::check_box(i, p, img.width(), img.height())?;
            Ok(absolute::box_mean(img, p, valid))
        })
        .collect()
}
