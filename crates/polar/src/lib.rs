//! Single-shot HDR from a polarization camera (the polarization seed, `000_*.txt`): a sensor with
//! 0°/45°/90°/135° micro-polarizers sees every scene point through four filters, which act as
//! four pixel-specific exposures (seed Eq. 7) whenever the light is polarized.
//!
//! Pipeline: raw mosaic → [`AngleCodes`] (four angle planes) → Stokes S0/S1/S2, DoP, AoP →
//! equivalent exposures t₁..t₄ → HDR irradiance (seed Algorithm 1, Eq. 13 or Eq. 16).
//!
//! Conventions (fixed crate-wide): plane index `i = 0, 1, 2, 3` is the polarizer at
//! `0°, 45°, 90°, 135°`, i.e. the seed's `L₁, L₂, L₃, L₄`; image coordinates are x to the right and
//! y down (array order, as polanalyser); angles are in radians in the library.
//!
//! The evaluations against a multi-exposure sweep (ground truth, the model check, Table II) are
//! in `hdrkit-repro`, so this crate needs no merge, tone mapping or metrics.
#![deny(missing_docs)]
// `deny`, not `forbid`: the HDR row kernel's AVX2 build is called behind a run-time CPU check
// (hdr/fused.rs), the crate's only `unsafe`.
#![deny(unsafe_code)]

mod angles;
mod error;
mod exposure;
mod hdr;
mod itm;
mod layout;
mod mosaic;
mod pictures;
mod range;
mod shot;
mod simulate;
mod stokes;

pub use angles::{AngleCodes, AnglePlane, AnglePlanes, AngleRadiance, ANGLES_DEG};
pub use error::{PolarError, Result};
pub use exposure::{equivalent_exposure_maps, equivalent_exposures, exposure_ratio};
pub use hdr::{
    reconstruct, reconstruct_mosaic, reconstruct_mosaic_into, reconstruct_with_polarization,
    FillParams, HdrMethod, HdrOptions, HdrParams, HdrReport, HdrResult, NoiseModel, Weighting,
    CLIPPED_HIGH, CLIPPED_LOW, MAX_FILL_SIGMA, VALID,
};
pub use itm::{codes_to_unit, expand, ItmMethod, ItmParams};
pub use layout::MosaicLayout;
pub use mosaic::{
    codes_to_radiance, crop_to_even, demosaic_angle_bayer, demosaic_bayer, demosaic_bayer_radiance,
    demosaic_bilinear, demosaic_bilinear_radiance, linearise_planes, split_colour_superpixel,
    split_superpixel, split_superpixel_radiance, BayerPattern,
};
pub use pictures::{hdr_polarization_maps, validity_picture};
pub use range::{
    base_dynamic_range_db, expected_gain, expected_gain_table, unit_dynamic_range_db,
    unit_gain_bits, unit_range_map, unit_range_report, ExpectedGain, RangeReport,
    MAX_DOP_FOR_RANGE, TABLE_I_BITS, TABLE_I_DOPS,
};
pub use shot::{single_shot_hdr, Demosaic, Shot, ShotHdr, ShotStokesOptions};
pub use simulate::{mosaic_from_angles, ramp_fields, render_angles, render_mosaic, PolarizedLight};
pub use stokes::{
    stokes, stokes_codes, stokes_mosaic, stokes_mosaic_into, StokesMaps, StokesParams,
    StokesReport, FLAG_CLIPPED, FLAG_DARK, FLAG_DOP_CLAMPED,
};
