//! A reconstruction's maps in the forms pictures take: its polarization as flagged Stokes maps
//! (for `hdrkit_viz`'s DoP and AoP pictures), its validity as a grey picture.

use crate::error::Result;
use crate::hdr::{HdrResult, CLIPPED_HIGH, VALID};
use crate::stokes::{StokesMaps, FLAG_CLIPPED};
use hdrkit_core::{CodeImage, Image, Radiance};

/// A single-shot reconstruction's polarization as one-channel maps for `hdrkit_viz`'s
/// `dop_picture` and `aop_picture`: its DoP and AoP (the green channel of colour maps), every unit that is not
/// [`VALID`] flagged clipped. S0..S2 are not part of a reconstruction and stay zero.
pub fn hdr_polarization_maps(res: &HdrResult) -> Result<StokesMaps> {
    let pick = |m: &Image<f32>| -> Result<Radiance> {
        let c = m.channels();
        let k = if c == 3 { 1 } else { 0 };
        let v: Vec<f32> = m.data().iter().skip(k).step_by(c).copied().collect();
        Ok(Radiance::from_vec(m.width(), m.height(), 1, v)?)
    };
    let (dop, aop) = (pick(&res.dop)?, pick(&res.aop)?);
    let zero = dop.map(|_| 0.0);
    let flags = res
        .validity
        .data()
        .iter()
        .map(|&f| if f == VALID { 0 } else { FLAG_CLIPPED })
        .collect();
    Ok(StokesMaps {
        s0: zero.clone(),
        s1: zero.clone(),
        s2: zero.clone(),
        dop,
        aop,
        residual: zero,
        flags,
    })
}

/// A reconstruction's validity as a grey picture: 255 valid, 128 clipped high, 0 black.
pub fn validity_picture(res: &HdrResult) -> Result<CodeImage> {
    let v = &res.validity;
    let grey = v
        .data()
        .iter()
        .map(|&f| match f {
            VALID => 255,
            CLIPPED_HIGH => 128,
            _ => 0,
        })
        .collect();
    Ok(CodeImage::from_u8(v.width(), v.height(), 1, grey)?)
}
