//! Code-to-code lookup tables: re-exposure (seed 002 §3.3, Eq. 3.2–3.3) and reduction to the
//! 8-bit images the matchers compare.

use crate::error::{Result, StereoError};
use hdrkit_core::{CodeData, CodeImage, Image, Response};
use hdrkit_evaluate::Reexposer;
use rayon::prelude::*;

/// A per-channel table from the codes of one bit depth to output codes `0..=out_max`.
///
/// Re-exposure is `z' = min(f(f⁻¹(z) · t_new / t_old), z_max)`: through the inverse response to
/// relative exposure, scaled by the exposure ratio, back through the forward response to the
/// nearest code (which clips at both ends, as the seed's min(·, 255) does). With a linear
/// response this is Eq. 3.2, otherwise Eq. 3.3. Building costs one binary search per code, so it
/// is cheap even at 16 bits; applying it is one table lookup per value.
#[derive(Clone, Debug, PartialEq)]
pub struct CodeLut {
    bits_in: u8,
    out_max: u16,
    channels: usize,
    /// `tables[z * channels + c]`: interleaved so a pixel's channels are adjacent.
    table: Vec<u16>,
}

impl CodeLut {
    /// The identity on `bits`-bit codes with `channels` channels.
    pub fn identity(bits: u8, channels: usize) -> Result<CodeLut> {
        check_bits(bits)?;
        let levels = 1usize << bits;
        let table = (0..levels)
            .flat_map(|z| std::iter::repeat_n(z as u16, channels))
            .collect();
        Ok(CodeLut {
            bits_in: bits,
            out_max: (levels - 1) as u16,
            channels,
            table,
        })
    }

    /// Re-exposure of `bits`-bit codes taken at `t_from` seconds to what the same camera records
    /// at `t_to`, through the inverse `response` (resampled to `bits`; a one-channel response
    /// serves every channel).
    pub fn reexpose(
        response: &Response,
        bits: u8,
        channels: usize,
        t_from: f64,
        t_to: f64,
    ) -> Result<CodeLut> {
        check_bits(bits)?;
        for (name, t) in [("source", t_from), ("target", t_to)] {
            if !(t.is_finite() && t > 0.0) {
                return Err(StereoError::Parameter(format!(
                    "{name} exposure time {t} s is not a positive finite number"
                )));
            }
        }
        let r = response.resample(bits)?.with_channels(channels)?;
        let fwd = Reexposer::new(&r);
        let ratio = t_to / t_from;
        let levels = 1usize << bits;
        let mut table = Vec::with_capacity(levels * channels);
        for z in 0..levels {
            for c in 0..channels {
                table.push(fwd.code(c, (r.channel(c)[z] * ratio) as f32));
            }
        }
        Ok(CodeLut {
            bits_in: bits,
            out_max: (levels - 1) as u16,
            channels,
            table,
        })
    }

    /// This table followed by a reduction of its output to 8 bits (rounded), for matching.
    pub fn to_u8(&self) -> CodeLut {
        let m = self.out_max as u32;
        let table = self
            .table
            .iter()
            .map(|&z| ((z as u32 * 255 + m / 2) / m.max(1)) as u16)
            .collect();
        CodeLut {
            out_max: 255,
            table,
            ..self.clone()
        }
    }

    /// Input bit depth.
    pub fn bits_in(&self) -> u8 {
        self.bits_in
    }

    /// Channels the table serves.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Largest output code.
    pub fn out_max(&self) -> u16 {
        self.out_max
    }

    /// Output of code `z` in channel `c`.
    #[inline]
    pub fn get(&self, z: u16, c: usize) -> u16 {
        self.table[z as usize * self.channels + c]
    }

    fn check(&self, codes: &CodeImage) -> Result<()> {
        if codes.bits() != self.bits_in || codes.channels() != self.channels {
            return Err(StereoError::Mismatch(format!(
                "table for {}-bit codes with {} channels applied to {}-bit codes with {} channels",
                self.bits_in,
                self.channels,
                codes.bits(),
                codes.channels()
            )));
        }
        Ok(())
    }

    /// Applies the table to every value; output at the input's depth and storage.
    pub fn apply(&self, codes: &CodeImage) -> Result<CodeImage> {
        self.check(codes)?;
        let data = match codes.data() {
            CodeData::U8(v) => CodeData::U8(self.map(v, |z| z as u8)),
            CodeData::U16(v) => CodeData::U16(self.map(v, |z| z)),
        };
        let (w, h, ch) = (codes.width(), codes.height(), codes.channels());
        Ok(CodeImage::new(w, h, ch, codes.bits(), data)?)
    }

    /// True when every code maps to itself (8-bit codes at their own time, reduced to 8 bits).
    pub fn is_identity(&self) -> bool {
        self.bits_in == 8
            && self.out_max == 255
            && self
                .table
                .iter()
                .enumerate()
                .all(|(i, &v)| v as usize == i / self.channels.max(1))
    }

    /// Applies the table and stores the result as 8-bit values (use after [`CodeLut::to_u8`]).
    /// The identity on 8-bit codes is a copy.
    pub fn apply_u8(&self, codes: &CodeImage) -> Result<Image<u8>> {
        self.check(codes)?;
        if self.out_max > 255 {
            return Err(StereoError::Parameter(format!(
                "table outputs codes up to {}; reduce it with to_u8 first",
                self.out_max
            )));
        }
        let data = match codes.data() {
            CodeData::U8(v) if self.is_identity() => v.clone(),
            CodeData::U8(v) => self.map(v, |z| z as u8),
            CodeData::U16(v) => self.map(v, |z| z as u8),
        };
        Ok(Image::from_vec(
            codes.width(),
            codes.height(),
            codes.channels(),
            data,
        )?)
    }

    fn map<I, O>(&self, input: &[I], out: impl Fn(u16) -> O + Sync) -> Vec<O>
    where
        I: Copy + Into<u16> + Sync,
        O: Send + Default + Clone,
    {
        let mut result = vec![O::default(); input.len()];
        // The common channel counts get a loop the compiler unrolls.
        match self.channels {
            1 => self.map_pixels::<I, O, 1>(input, &mut result, &out),
            3 => self.map_pixels::<I, O, 3>(input, &mut result, &out),
            4 => self.map_pixels::<I, O, 4>(input, &mut result, &out),
            _ => self.map_pixels::<I, O, 0>(input, &mut result, &out),
        }
        result
    }

    /// Pixel by pixel in parallel chunks, channel loop inside; `C = 0` means `self.channels`.
    fn map_pixels<I, O, const C: usize>(
        &self,
        input: &[I],
        result: &mut [O],
        out: &(impl Fn(u16) -> O + Sync),
    ) where
        I: Copy + Into<u16> + Sync,
        O: Send,
    {
        let ch = if C == 0 { self.channels } else { C };
        let chunk = ch * 8192;
        result
            .par_chunks_mut(chunk)
            .zip(input.par_chunks(chunk))
            .for_each(|(o, i)| {
                for (o, z) in o.chunks_exact_mut(ch).zip(i.chunks_exact(ch)) {
                    for c in 0..ch {
                        o[c] = out(self.table[z[c].into() as usize * ch + c]);
                    }
                }
            });
    }
}

fn check_bits(bits: u8) -> Result<()> {
    if !(1..=16).contains(&bits) {
        return Err(StereoError::Parameter(format!(
            "bit depth {bits} is outside 1..=16"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_reexposure_is_eq_3_2() {
        // Eq. 3.2: I_new = min(I_old · t_new/t_old, 255), here rounded to the nearest code.
        let r = Response::linear(8, 1).unwrap();
        let lut = CodeLut::reexpose(&r, 8, 3, 1.0, 4.0).unwrap();
        for z in 0..=255u16 {
            let expected = ((z as f64) * 4.0).round().min(255.0) as u16;
            assert_eq!(lut.get(z, 1), expected, "code {z}");
        }
        let back = CodeLut::reexpose(&r, 8, 3, 4.0, 1.0).unwrap();
        assert_eq!(back.get(255, 0), 64);
        assert_eq!(back.get(1, 0), 0, "dark codes clip to black");
    }

    #[test]
    fn nonlinear_reexposure_follows_eq_3_3() {
        // Gamma 2.2 camera: f⁻¹(z) = (z/255)^2.2, so z' = 255 · (ratio · (z/255)^2.2)^(1/2.2).
        let table: Vec<f64> = (0..256).map(|z| (z as f64 / 255.0).powf(2.2)).collect();
        let r = Response::new(8, vec![table]).unwrap();
        let lut = CodeLut::reexpose(&r, 8, 1, 0.01, 0.02).unwrap();
        for z in [10u16, 60, 120, 200] {
            let x = 2.0 * (z as f64 / 255.0).powf(2.2);
            let expected = (255.0 * x.powf(1.0 / 2.2)).min(255.0);
            assert!((lut.get(z, 0) as f64 - expected).abs() <= 1.0, "code {z}");
        }
        assert_eq!(lut.get(250, 0), 255);
        assert!(CodeLut::reexpose(&r, 8, 1, 0.0, 1.0).is_err());
    }

    #[test]
    fn applies_to_images_and_reduces_to_8_bits() {
        let r = Response::linear(12, 1).unwrap();
        let lut = CodeLut::reexpose(&r, 12, 1, 1.0, 2.0).unwrap();
        let img = CodeImage::new(3, 1, 1, 12, CodeData::U16(vec![100, 2000, 4000])).unwrap();
        let out = lut.apply(&img).unwrap();
        assert_eq!(out.data(), &CodeData::U16(vec![200, 4000, 4095]));
        let small = lut.to_u8().apply_u8(&img).unwrap();
        assert_eq!(small.data(), &[12, 249, 255]);
        assert!(lut.apply_u8(&img).is_err(), "12-bit output does not fit u8");
        let rgb = CodeImage::from_u8(1, 1, 3, vec![1, 2, 3]).unwrap();
        assert!(lut.apply(&rgb).is_err(), "depth and channels are checked");
        let id = CodeLut::identity(8, 3).unwrap();
        assert_eq!(id.apply(&rgb).unwrap(), rgb);
    }

    #[test]
    fn every_channel_count_maps_per_pixel_and_the_8_bit_identity_is_a_copy() {
        let r = Response::linear(12, 1).unwrap();
        for ch in [1usize, 2, 3, 4, 5] {
            let data: Vec<u16> = (0..64 * ch as u32)
                .map(|i| (i * 977 % 4096) as u16)
                .collect();
            let img = CodeImage::new(8, 8, ch, 12, CodeData::U16(data.clone())).unwrap();
            let lut = CodeLut::reexpose(&r, 12, ch, 1.0, 3.0).unwrap().to_u8();
            let out = lut.apply_u8(&img).unwrap();
            for (k, (&o, &z)) in out.data().iter().zip(&data).enumerate() {
                assert_eq!(o as u16, lut.get(z, k % ch), "{ch} channels, value {k}");
            }
        }
        let id = CodeLut::identity(8, 3).unwrap();
        assert!(id.is_identity() && id.to_u8().is_identity());
        assert!(!CodeLut::identity(12, 3).unwrap().to_u8().is_identity());
        let rgb = CodeImage::from_u8(1, 1, 3, vec![1, 2, 3]).unwrap();
        assert_eq!(id.apply_u8(&rgb).unwrap().data(), &[1, 2, 3]);
    }
}
