//! The hat-weighted merge of aligned exposures (seed 002 §3.6, Eq. 3.8–3.9):
//! `E = Σⱼ w(zⱼ) f⁻¹(zⱼ)/tⱼ / Σⱼ w(zⱼ)`, in the linear domain, per channel.
//!
//! One fused pass: each frame's code is looked up in a per-frame table of (w, w·f⁻¹(z)/t), rows in
//! parallel. A channel with no usable sample (weight 0 in every frame) takes the shortest
//! exposure's estimate when that code is in the upper half (a lower bound of a highlight) and the
//! longest exposure's otherwise (an upper bound of a shadow), so clipped regions stay bright or
//! dark instead of becoming holes.

use crate::error::{Result, StereoError};
use hdrkit_core::{CodeData, CodeImage, Radiance, Response, Weight};
use rayon::prelude::*;

/// Prepared tables for merging frames of one bit depth and channel count at fixed times.
#[derive(Clone, Debug)]
pub struct HatMerge {
    bits: u8,
    channels: usize,
    times: Vec<f64>,
    /// Per frame, `[z * channels + c] = (w, w · f⁻¹(z) / t)`.
    tables: Vec<Vec<[f32; 2]>>,
    /// Per frame, `[z * channels + c] = f⁻¹(z) / t` (the fallback estimate).
    estimate: Vec<Vec<f32>>,
    shortest: usize,
    longest: usize,
}

impl HatMerge {
    /// Tables for frames taken at `times` (seconds) through the inverse `response` (resampled
    /// to `bits`, repeated over `channels` when it has one), weighted by `weight` (the seed's
    /// hat, [`Weight::Hat`]).
    pub fn new(
        response: &Response,
        bits: u8,
        channels: usize,
        times: &[f64],
        weight: Weight,
    ) -> Result<HatMerge> {
        if times.is_empty() {
            return Err(StereoError::Parameter("no exposure times to merge".into()));
        }
        if let Some(t) = times.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
            return Err(StereoError::Parameter(format!(
                "exposure time {t} s is not a positive finite number"
            )));
        }
        let r = response.resample(bits)?.with_channels(channels)?;
        let levels = r.levels();
        let w = weight.table(levels);
        let mut tables = Vec::with_capacity(times.len());
        let mut estimate = Vec::with_capacity(times.len());
        for &t in times {
            let mut tab = Vec::with_capacity(levels * channels);
            let mut est = Vec::with_capacity(levels * channels);
            for (z, &wz) in w.iter().enumerate() {
                for c in 0..channels {
                    let e = r.channel(c)[z] / t;
                    tab.push([wz as f32, (wz * e) as f32]);
                    est.push(e as f32);
                }
            }
            tables.push(tab);
            estimate.push(est);
        }
        let by_time = |a: &usize, b: &usize| times[*a].total_cmp(&times[*b]);
        let shortest = (0..times.len()).min_by(by_time).unwrap_or(0);
        let longest = (0..times.len()).max_by(by_time).unwrap_or(0);
        Ok(HatMerge {
            bits,
            channels,
            times: times.to_vec(),
            tables,
            estimate,
            shortest,
            longest,
        })
    }

    /// The exposure times, in frame order.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Merges `frames` (aligned, one per time given to [`HatMerge::new`], in that order).
    pub fn merge(&self, frames: &[&CodeImage]) -> Result<Radiance> {
        let first = frames
            .first()
            .ok_or_else(|| StereoError::Parameter("no frames to merge".into()))?;
        if frames.len() != self.tables.len() {
            return Err(StereoError::Mismatch(format!(
                "{} frames for {} exposure times",
                frames.len(),
                self.tables.len()
            )));
        }
        let (w, h) = (first.width(), first.height());
        for (j, f) in frames.iter().enumerate() {
            if f.width() != w || f.height() != h {
                return Err(StereoError::Mismatch(format!(
                    "frame {j} is {}x{}, frame 0 {w}x{h}",
                    f.width(),
                    f.height()
                )));
            }
            if f.bits() != self.bits || f.channels() != self.channels {
                return Err(StereoError::Mismatch(format!(
                    "frame {j} has {}-bit codes with {} channels; the merge was prepared for {}-bit codes with {}",
                    f.bits(),
                    f.channels(),
                    self.bits,
                    self.channels
                )));
            }
        }
        let ch = self.channels;
        let row_len = w * ch;
        let mut out = Radiance::new(w, h, ch);
        let mid = (1u32 << self.bits) / 2;
        out.data_mut()
            .par_chunks_mut(row_len)
            .enumerate()
            .for_each_init(
                || vec![[0f32; 2]; row_len],
                |acc, (y, out_row)| {
                    acc.fill([0.0, 0.0]);
                    for (f, tab) in frames.iter().zip(&self.tables) {
                        accumulate(acc, f.data(), y * row_len, ch, tab);
                    }
                    for (i, (o, a)) in out_row.iter_mut().zip(acc.iter()).enumerate() {
                        *o = if a[0] > 0.0 {
                            a[1] / a[0]
                        } else {
                            let k = y * row_len + i;
                            let c = i % ch;
                            let z = frames[self.shortest].data().get(k) as u32;
                            let j = if z >= mid {
                                self.shortest
                            } else {
                                self.longest
                            };
                            let zj = frames[j].data().get(k) as usize;
                            self.estimate[j][zj * ch + c]
                        };
                    }
                },
            );
        Ok(out)
    }
}

/// Adds one frame's (w, w·E) of the row starting at value `start` to `acc`.
#[inline]
fn accumulate(acc: &mut [[f32; 2]], data: &CodeData, start: usize, ch: usize, tab: &[[f32; 2]]) {
    fn run<T: Copy + Into<usize>>(acc: &mut [[f32; 2]], codes: &[T], ch: usize, tab: &[[f32; 2]]) {
        // Pixel by pixel, so the channel is the inner index (no `i % ch` per value).
        for (a, z) in acc.chunks_exact_mut(ch).zip(codes.chunks_exact(ch)) {
            for c in 0..ch {
                let p = tab[z[c].into() * ch + c];
                a[c][0] += p[0];
                a[c][1] += p[1];
            }
        }
    }
    let n = acc.len();
    match data {
        CodeData::U8(v) => run(acc, &v[start..start + n], ch, tab),
        CodeData::U16(v) => run(acc, &v[start..start + n], ch, tab),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_two_linear_exposures_by_eq_3_8() {
        let r = Response::linear(8, 1).unwrap();
        let times = [0.01, 0.04];
        let m = HatMerge::new(&r, 8, 1, &times, Weight::Hat).unwrap();
        // Response::linear is f⁻¹(z) = z/128; the hat weights 10 and 40.
        let short = CodeImage::from_u8(3, 1, 1, vec![10, 100, 2]).unwrap();
        let long = CodeImage::from_u8(3, 1, 1, vec![40, 255, 0]).unwrap();
        let e = m.merge(&[&short, &long]).unwrap();
        let unit = 1.0 / 128.0;
        let expected0 = (10.0 * 10.0 / 0.01 + 40.0 * 40.0 / 0.04) / 50.0 * unit;
        assert!((e.data()[0] as f64 - expected0).abs() < 1e-4 * expected0);
        // Clipped in the long frame: only the short one counts.
        assert!((e.data()[1] as f64 - 100.0 / 0.01 * unit).abs() < 1e-2);
        // Black in the long frame, weight 2 in the short one.
        assert!((e.data()[2] as f64 - 2.0 / 0.01 * unit).abs() < 1e-3);
    }

    #[test]
    fn unusable_channels_fall_back_to_the_bounds() {
        let r = Response::linear(8, 1).unwrap();
        let m = HatMerge::new(&r, 8, 1, &[0.01, 0.04], Weight::Hat).unwrap();
        let short = CodeImage::from_u8(2, 1, 1, vec![255, 0]).unwrap();
        let long = CodeImage::from_u8(2, 1, 1, vec![255, 0]).unwrap();
        let e = m.merge(&[&short, &long]).unwrap();
        assert!(
            (e.data()[0] - 255.0 / 128.0 / 0.01).abs() < 1e-3,
            "highlight: shortest exposure"
        );
        assert_eq!(e.data()[1], 0.0, "shadow: longest exposure");
        let wrong = CodeImage::from_u8(1, 1, 1, vec![0]).unwrap();
        assert!(m.merge(&[&short, &wrong]).is_err());
        assert!(m.merge(&[&short]).is_err());
        assert!(HatMerge::new(&r, 8, 1, &[0.01, -1.0], Weight::Hat).is_err());
    }
}
