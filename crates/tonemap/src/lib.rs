//! Tone mapping: radiance maps to pictures for a display.
//!
//! Pipeline position: I/O → calibrate → merge → **tone map** → evaluate.
//!
//! The stage's entry is [`tonemap`]: an [`Operator`] (chosen by [`OperatorKind`], its options
//! laid over the paper's defaults by [`ToneOptions::resolve`]) applied to a radiance map, then
//! [`Tonemapped::encode`] for the picture. Each operator's own function stays public.
//!
//! Operators return *display-linear* values (0..1 where 1 is the display's white) as a
//! [`Radiance`](hdrkit_core::Radiance); [`encode_u8`] applies the display encoding (sRGB or a
//! power gamma) and quantises to 8 bits.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod clahe;
mod devlin;
mod drago;
mod encode;
mod exposure;
mod gamma;
mod mantiuk;
mod operator;
mod params;
mod reinhard;
mod reinhard_local;
mod retina;
mod sequence;

// Each operator module exports its own entry points and parameter types.
pub use clahe::*;
pub use devlin::*;
pub use drago::*;
pub use exposure::*;
pub use mantiuk::*;
pub use reinhard_local::*;
pub use retina::*;

pub use encode::{encode_u16, encode_u8, Encoding};
pub use gamma::gamma_minmax;
pub use operator::{
    tonemap, GammaParams, Operator, OperatorKind, Report, ToneOptions, TonemapError, Tonemapped,
    DEFAULT_DEPTH,
};
pub use params::{validate_gamma, ParamError, Validate, MAX_SATURATION};
pub use reinhard::{reinhard_global, ReinhardParams, ReinhardReport};
pub use sequence::{SequenceOperator, SequenceTonemapper, SmoothedExposure, DEFAULT_ADAPT};

/// Replaces each pixel's luminance `l_in` by `l_out`, keeping colour ratios (saturation 1):
/// `C_out = C_in · l_out / l_in`. Grey images are written directly.
pub(crate) fn apply_luminance(
    img: &hdrkit_core::Radiance,
    l_in: &[f32],
    l_out: &[f32],
) -> hdrkit_core::Radiance {
    apply_luminance_saturated(img, l_in, l_out, 1.0)
}

/// Replaces each pixel's luminance `l_in` by `l_out` with colour saturation `s` (the usual
/// re-application of tone-mapping papers, REFERENCE §5): `C_out = (C_in / l_in)^s · l_out`.
/// `s = 1` keeps colour ratios; `s < 1` desaturates. Negative and non-finite results become 0.
pub(crate) fn apply_luminance_saturated(
    img: &hdrkit_core::Radiance,
    l_in: &[f32],
    l_out: &[f32],
    s: f32,
) -> hdrkit_core::Radiance {
    use rayon::prelude::*;
    let ch = img.channels();
    let mut out = img.clone();
    out.data_mut()
        .par_chunks_mut(ch)
        .zip(l_in.par_iter().zip(l_out.par_iter()))
        .for_each(|(px, (&li, &lo))| {
            for v in px.iter_mut() {
                let r = if li > 0.0 { (*v / li).max(0.0) } else { 0.0 };
                let r = if s == 1.0 { r } else { r.powf(s) };
                let c = r * lo;
                *v = if c.is_finite() { c.max(0.0) } else { 0.0 };
            }
        });
    out
}
