//! The virtual camera as a RAW camera: a Bayer sensor behind a colour filter array, recording
//! linear codes with a black level, as a DNG holds them.

use crate::camera::Camera;
use crate::curve::Curve;
use crate::error::{Result, SimError};
use hdrkit_core::{CodeData, Radiance};
use hdrkit_raw::colour::{inverse3, mul3, XYZ_FROM_SRGB};
use hdrkit_raw::{Bayer, RawFrame, RawInfo};

/// A Bayer RAW camera: a scene in linear sRGB is seen through the colour filters
/// ([`RawCamera::mosaic`]: each site records its colour's row of `camera_from_srgb` applied to
/// the scene), then exposed by a linear [`Camera`] (shot and read noise, black level,
/// quantisation) into a [`RawFrame`].
///
/// **The scale contract.** A site of the mosaic has radiance `m` (the scene's RGB times its
/// colour's matrix row); exposed for `t` seconds its code is `black + m·t·(white − black)` before
/// noise, rounded, with `white = 2^bits − 1` (clipping at `m·t ≥ 1`). So a noiseless merge,
/// `(code − black)/(white − black)/t`, gives back the mosaic — what a RAW merge before
/// demosaicing must give (`truth_cfa.exr` of `hdrkit simulate --format dng`). A pixel's camera RGB
/// (the three colours at one place, after demosaicing) maps back to the scene's linear sRGB
/// through `srgb_from_xyz · xyz_to_camera⁻¹` ([`RawInfo::xyz_to_camera`] is
/// `camera_from_srgb · srgb_from_xyz`): that is what hdrkit's RAW develop must give (`truth.exr`).
/// For a neutral scene of radiance `L`, every site divided by its colour's entry of
/// [`RawInfo::as_shot_neutral`] (`camera_from_srgb · [1, 1, 1]`; dividing is the white balance)
/// is `L`.
#[derive(Clone, Debug, PartialEq)]
pub struct RawCamera {
    /// The sensor. Its curve must be [`Curve::Linear`] and its bit depth 8..=16. Default: 14 bits,
    /// black level 512, full well 20 000 e⁻, read noise 5 e⁻, shot noise on, seed 0.
    pub sensor: Camera,
    /// The colour filter pattern from the top-left pixel. Default: RGGB.
    pub bayer: Bayer,
    /// Camera RGB from linear sRGB, rows red, green, blue: what each filter colour records of a
    /// scene colour. Must be invertible with positive row sums (the camera's values of white,
    /// its `AsShotNeutral`). Default: `R [0.55, 0.20, −0.02]`, `G [0.10, 0.85, 0.05]`,
    /// `B [0.00, 0.20, 0.45]` — green sums to exactly 1, red (0.73) and blue (0.65) to less, as in
    /// a real camera, so white balance matters.
    pub camera_from_srgb: [[f64; 3]; 3],
    /// Aperture f-number, recorded in the frame's metadata (it does not change the exposure,
    /// which the time alone sets). Default: 8.
    pub f_number: f64,
    /// ISO speed, recorded in the frame's metadata. Default: 100.
    pub iso: f64,
}

/// The true noise of a [`RawCamera`]'s codes, in units of the normalised signal
/// `v = (code − black)/(white − black)` (1 = full well): the variance of `v` at mean `v` is
/// `shot·v + read² + step²/12`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawNoise {
    /// Shot-noise variance per unit of `v`: `1/full_well` (0 without shot noise).
    pub shot: f64,
    /// Read-noise standard deviation in `v`: `read_noise/full_well`.
    pub read: f64,
    /// One code in `v`: `1/(white − black)` (quantisation adds `step²/12`).
    pub step: f64,
}

impl RawNoise {
    /// The variance of `v` at mean `v` (clipping aside).
    pub fn variance(&self, v: f64) -> f64 {
        self.shot * v.max(0.0) + self.read * self.read + self.step * self.step / 12.0
    }
}

impl Default for RawCamera {
    fn default() -> Self {
        RawCamera {
            sensor: Camera {
                curve: Curve::Linear,
                bits: 14,
                black_level: RawCamera::default_black_level(14),
                ..Camera::default()
            },
            bayer: Bayer::RGGB,
            camera_from_srgb: [[0.55, 0.20, -0.02], [0.10, 0.85, 0.05], [0.00, 0.20, 0.45]],
            f_number: 8.0,
            iso: 100.0,
        }
    }
}

impl RawCamera {
    /// The default black level at `bits`: 512 at 14 bits, scaled with the code range
    /// (`round(512·2^(bits − 14))`: 32 at 10 bits, 2048 at 16).
    pub fn default_black_level(bits: u8) -> u16 {
        (512.0 * 2f64.powi(i32::from(bits) - 14)).round() as u16
    }

    /// The white level, `2^bits − 1`.
    pub fn white_level(&self) -> u16 {
        ((1u32 << self.sensor.bits.min(16)) - 1) as u16
    }

    /// Checks every parameter: the sensor's (linear curve, 8..=16 bits), the matrix (finite,
    /// invertible, positive row sums), the f-number and the ISO speed (positive).
    pub fn validate(&self) -> Result<()> {
        self.sensor.validate()?;
        if self.sensor.curve != Curve::Linear {
            return Err(SimError::Parameter(format!(
                "a RAW camera records linear codes: its curve is {}, not linear",
                self.sensor.curve.name()
            )));
        }
        if !(8..=16).contains(&self.sensor.bits) {
            return Err(SimError::Parameter(format!(
                "a RAW camera has 8 to 16 bits, not {}",
                self.sensor.bits
            )));
        }
        let m = &self.camera_from_srgb;
        if m.iter().flatten().any(|v| !v.is_finite()) || inverse3(m).is_none() {
            return Err(SimError::Parameter(format!(
                "the camera matrix {m:?} is not an invertible matrix of finite numbers"
            )));
        }
        if let Some(row) = m.iter().position(|r| r.iter().sum::<f64>() <= 0.0) {
            return Err(SimError::Parameter(format!(
                "row {row} of the camera matrix {m:?} does not sum to a positive number (the \
                 camera's value of white)"
            )));
        }
        for (name, v) in [("f-number", self.f_number), ("ISO speed", self.iso)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::Parameter(format!(
                    "the {name} {v} is not a positive number"
                )));
            }
        }
        Ok(())
    }

    /// The CFA radiance of a scene: one channel, each site its colour's row of
    /// `camera_from_srgb` applied to the scene's linear sRGB (3 channels) or to grey `r = g = b`
    /// (1 channel). Width and height must be even (whole Bayer cells).
    pub fn mosaic(&self, scene_srgb: &Radiance) -> Result<Radiance> {
        self.validate()?;
        let (w, h, ch) = (
            scene_srgb.width(),
            scene_srgb.height(),
            scene_srgb.channels(),
        );
        if ch != 1 && ch != 3 {
            return Err(SimError::Channels(format!(
                "a RAW camera sees 1-channel (grey) or 3-channel (linear sRGB) scenes, not {ch} \
                 channels"
            )));
        }
        if w < 2 || h < 2 || w % 2 != 0 || h % 2 != 0 {
            return Err(SimError::Parameter(format!(
                "a Bayer sensor of {w}×{h} pixels: width and height must be even and at least 2"
            )));
        }
        if let Some((x, y, value)) = scene_srgb.first_non_finite() {
            return Err(SimError::NonFinite { x, y, value });
        }
        let m = &self.camera_from_srgb;
        let mut out = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let row = &m[self.bayer.colour(x, y).index()];
                let p = scene_srgb.pixel(x, y);
                let v = if ch == 1 {
                    f64::from(p[0]) * row.iter().sum::<f64>()
                } else {
                    row.iter().zip(p).map(|(a, &b)| a * f64::from(b)).sum()
                };
                out.push(v as f32);
            }
        }
        Ok(Radiance::from_vec(w, h, 1, out)?)
    }

    /// One RAW frame of the scene exposed for `time` seconds; `frame_index` selects the noise
    /// stream (see [`Camera::expose`]).
    pub fn expose(&self, scene_srgb: &Radiance, time: f64, frame_index: u64) -> Result<RawFrame> {
        let cfa = self.mosaic(scene_srgb)?;
        self.expose_mosaic(&cfa, time, frame_index)
    }

    /// One frame per time; frame `i` uses noise stream `i`.
    pub fn render_stack(&self, scene_srgb: &Radiance, times: &[f64]) -> Result<Vec<RawFrame>> {
        let cfa = self.mosaic(scene_srgb)?;
        times
            .iter()
            .enumerate()
            .map(|(i, &t)| self.expose_mosaic(&cfa, t, i as u64))
            .collect()
    }

    /// The true noise of the codes (see [`RawNoise`]); zero shot and read noise for a noiseless
    /// sensor (full well 0).
    pub fn noise_model(&self) -> RawNoise {
        let fw = self.sensor.full_well_electrons;
        let step = 1.0 / (f64::from(self.white_level()) - f64::from(self.sensor.black_level));
        if fw <= 0.0 {
            return RawNoise {
                shot: 0.0,
                read: 0.0,
                step,
            };
        }
        RawNoise {
            shot: if self.sensor.shot_noise {
                1.0 / fw
            } else {
                0.0
            },
            read: self.sensor.read_noise_electrons / fw,
            step,
        }
    }

    /// What the frames say about the camera and the shot, for an exposure of `time` seconds.
    pub fn info(&self, time: f64) -> RawInfo {
        let m = &self.camera_from_srgb;
        let srgb_from_xyz = inverse3(&XYZ_FROM_SRGB).expect("the sRGB primaries are independent");
        RawInfo {
            make: "hdrkit".into(),
            model: "virtual camera".into(),
            exposure_time_s: Some(time),
            f_number: Some(self.f_number),
            iso: Some(self.iso),
            capture_time_s: None,
            xyz_to_camera: Some(mul3(m, &srgb_from_xyz)),
            as_shot_neutral: Some(m.map(|r| r.iter().sum())),
        }
    }

    fn expose_mosaic(&self, cfa: &Radiance, time: f64, frame_index: u64) -> Result<RawFrame> {
        let codes = self.sensor.expose(cfa, time, frame_index)?;
        let (width, height) = (codes.width(), codes.height());
        let data = match codes.into_data() {
            CodeData::U16(v) => v,
            CodeData::U8(v) => v.into_iter().map(u16::from).collect(),
        };
        Ok(RawFrame {
            width,
            height,
            data,
            cfa: self.bayer,
            black: [f32::from(self.sensor.black_level); 4],
            white: f32::from(self.white_level()),
            info: self.info(time),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_and_product_agree() {
        let m = RawCamera::default().camera_from_srgb;
        let p = mul3(&m, &inverse3(&m).unwrap());
        for (i, row) in p.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert!((v - f64::from(u8::from(i == j))).abs() < 1e-12, "{p:?}");
            }
        }
        assert!(inverse3(&[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]).is_none());
    }

    #[test]
    fn default_black_level_scales_with_bits() {
        let b: Vec<u16> = [8, 10, 12, 14, 16]
            .into_iter()
            .map(RawCamera::default_black_level)
            .collect();
        assert_eq!(b, [8, 32, 128, 512, 2048]);
    }
}
