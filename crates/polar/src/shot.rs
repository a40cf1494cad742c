//! Single-shot HDR's one entry: a shot as the camera gave it, the reconstruction path chosen
//! for it here rather than by each caller.

use crate::{
    codes_to_radiance, demosaic_angle_bayer, demosaic_bayer_radiance, demosaic_bilinear,
    linearise_planes, reconstruct, reconstruct_mosaic, split_superpixel, stokes, AngleCodes,
    AngleRadiance, BayerPattern, HdrParams, HdrResult, MosaicLayout, PolarError, Result,
    StokesMaps, StokesParams,
};
use hdrkit_core::{CodeImage, Radiance, Response};

/// What the camera gave.
#[derive(Clone, Debug)]
pub enum Shot {
    /// A raw micro-polarizer mosaic and its layout.
    Mosaic(CodeImage, MosaicLayout),
    /// Angle planes already apart (per-angle files).
    Planes(AngleCodes),
}

/// How the angle planes of a mono mosaic are formed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Demosaic {
    /// One sample per angle per 2x2 cell (half resolution, no interpolation; the default).
    #[default]
    Superpixel,
    /// Full resolution, each angle interpolated from its neighbours.
    Bilinear,
}

hdrkit_core::named_enum!(Demosaic, "demosaic", {
    Superpixel => "superpixel",
    Bilinear => "bilinear",
});

/// A shot's single-shot HDR.
#[derive(Clone, Debug)]
pub struct ShotHdr {
    /// The reconstruction per calculation unit (for a colour sensor, on each angle plane's
    /// Bayer sites).
    pub hdr: HdrResult,
    /// The radiance to write: [`HdrResult::radiance`], demosaiced for a colour sensor.
    pub radiance: Radiance,
}

impl Shot {
    /// The codes' bit depth.
    pub fn bits(&self) -> u8 {
        match self {
            Shot::Mosaic(m, _) => m.bits(),
            Shot::Planes(p) => p.bits(),
        }
    }

    /// The channels a response for this shot needs: 3 for a colour sensor (`colour`), else the
    /// codes' own.
    pub fn response_channels(&self, colour: Option<BayerPattern>) -> usize {
        match (colour, self) {
            (Some(_), _) => 3,
            (None, Shot::Mosaic(m, _)) => m.channels(),
            (None, Shot::Planes(p)) => p.channels(),
        }
    }

    /// One code sample per angle per calculation unit (a colour sensor's planes still Bayer).
    pub fn codes(&self) -> Result<AngleCodes> {
        match self {
            Shot::Mosaic(m, layout) => split_superpixel(m, layout),
            Shot::Planes(p) => Ok(p.clone()),
        }
    }

    /// Linear angle planes (code values): `demosaic` for a mono mosaic; a colour sensor's
    /// planes (`colour`, the Bayer pattern inside each) demosaiced to RGB. Bilinear needs a mono
    /// mosaic.
    pub fn planes(
        &self,
        demosaic: Demosaic,
        colour: Option<BayerPattern>,
    ) -> Result<AngleRadiance> {
        match (demosaic, self, colour) {
            (Demosaic::Bilinear, _, Some(_)) => Err(PolarError::Parameter(
                "bilinear demosaicing is for mono mosaics; colour planes are demosaiced by \
                 their Bayer pattern"
                    .into(),
            )),
            (Demosaic::Bilinear, Shot::Planes(_), None) => Err(PolarError::Parameter(
                "bilinear demosaicing needs one mosaic, not per-angle images".into(),
            )),
            (Demosaic::Bilinear, Shot::Mosaic(m, layout), None) => demosaic_bilinear(m, layout),
            (Demosaic::Superpixel, _, Some(p)) => demosaic_angle_bayer(&self.codes()?, p),
            (Demosaic::Superpixel, _, None) => codes_to_radiance(&self.codes()?, None),
        }
    }
}

/// How [`Shot::stokes`] reads a shot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShotStokesOptions {
    /// Angle planes of a mono mosaic: super-pixel (the default) or bilinear.
    pub demosaic: Demosaic,
    /// The Bayer pattern inside each angle plane of a colour sensor.
    pub colour: Option<BayerPattern>,
    /// The inverse response that makes the codes linear. Default none: they are linear.
    pub response: Option<Response>,
    /// Colour planes only: DoP and AoP of the luminance rather than of each channel.
    pub luminance: bool,
}

impl Shot {
    /// Stokes maps of the shot: its linear angle planes (see [`Shot::planes`]), through the
    /// response when there is one, with every sample at the top code (or the response's top)
    /// flagged clipped.
    pub fn stokes(&self, o: &ShotStokesOptions) -> Result<StokesMaps> {
        let mut planes = self.planes(o.demosaic, o.colour)?;
        let bits = self.bits();
        let mut clip = ((1u32 << bits) - 1) as f32;
        if let Some(r) = &o.response {
            (planes, clip) = linearise_planes(&planes, bits, r)?;
        }
        if o.luminance && planes.channels() != 3 {
            return Err(PolarError::Parameter(format!(
                "luminance applies only to colour input; this one has {} channel(s)",
                planes.channels()
            )));
        }
        stokes(
            &planes,
            &StokesParams {
                clip_level: Some(clip),
                luminance: o.luminance,
                ..Default::default()
            },
        )
    }
}

/// Single-shot HDR (Algorithm 1) of `shot`, exposed for `t0` seconds. A mono mosaic goes
/// through the fused kernel that reads it in place ([`reconstruct_mosaic`]: no split planes);
/// a colour sensor's mosaic is split into its angle planes first and, like per-angle files,
/// reconstructed on the planes ([`reconstruct`]). `colour` is the Bayer pattern inside each
/// angle plane: the radiance, reconstructed on the planes' Bayer sites, is then demosaiced
/// (in linear radiance, where demosaicing belongs).
pub fn single_shot_hdr(
    shot: &Shot,
    colour: Option<BayerPattern>,
    t0: f64,
    response: &Response,
    params: &HdrParams,
) -> Result<ShotHdr> {
    let hdr = match (shot, colour) {
        (Shot::Mosaic(m, layout), None) => reconstruct_mosaic(m, layout, t0, response, params)?,
        (Shot::Mosaic(m, layout), Some(_)) => {
            reconstruct(&split_superpixel(m, layout)?, t0, response, params)?
        }
        (Shot::Planes(codes), _) => reconstruct(codes, t0, response, params)?,
    };
    let radiance = match colour {
        Some(p) => demosaic_bayer_radiance(&hdr.radiance, p)?,
        None => hdr.radiance.clone(),
    };
    Ok(ShotHdr { hdr, radiance })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mono_mosaic_takes_the_fused_path_and_planes_give_the_same_result() {
        let layout = MosaicLayout::default();
        let data: Vec<u8> = (0..32 * 24).map(|i| ((i * 37) % 251 + 2) as u8).collect();
        let mosaic = CodeImage::from_u8(32, 24, 1, data).unwrap();
        let response = Response::linear(8, 1).unwrap();
        let params = HdrParams::default();
        let fused = single_shot_hdr(
            &Shot::Mosaic(mosaic.clone(), layout),
            None,
            0.01,
            &response,
            &params,
        )
        .unwrap();
        let direct = reconstruct_mosaic(&mosaic, &layout, 0.01, &response, &params).unwrap();
        assert_eq!(fused.radiance, direct.radiance);
        let planes = Shot::Planes(split_superpixel(&mosaic, &layout).unwrap());
        let via_planes = single_shot_hdr(&planes, None, 0.01, &response, &params).unwrap();
        assert_eq!(via_planes.hdr.validity, fused.hdr.validity);
        assert_eq!(planes.bits(), 8);
        assert_eq!(planes.response_channels(Some(BayerPattern::Rggb)), 3);
    }
}
