//! Reinhard & Devlin 2005, "Dynamic range reduction inspired by photoreceptor physiology"
//! (REFERENCE §5.1, last paragraph): the operator OpenCV calls `TonemapReinhard`.
//!
//! Each channel goes through the photoreceptor response `C/(C + (f·I_a)^m)` with
//! `f = e^(−intensity)`, the contrast `m = 0.3 + 0.7 k^1.4` from the key
//! `k = (ln L_max − ln L_av)/(ln L_max − ln L_min)` (log-average and log extremes), and the
//! adaptation level `I_a = l·(c·C + (1−c)·L) + (1−l)·(c·C̄ + (1−c)·L̄)` mixing local and global,
//! chromatic and achromatic adaptation (`l` light adaptation, `c` colour adaptation, bars are
//! plain means). The result is min–max normalised over all values.

use crate::drago::{
    block_luminance, by_channels, clean, lum_stats, map_rows, normalise_in_place, pixel_luminance,
    range_of, Prenorm, BLOCK, MIN_ROWS, OPENCV_GREY, REC709,
};
use hdrkit_core::{fastmath, Radiance};
use rayon::prelude::*;

/// Which conventions [`reinhard_devlin`] follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DevlinMode {
    /// The paper (and pfstools `pfstmo_reinhard05`): the input as given (absolute scale
    /// matters: m ≠ 1), Rec. 709 luminance, log key from `ln max(L, δ)`, min–max normalisation
    /// of all output values.
    Paper,
    /// OpenCV `createTonemapReinhard(gamma = 1, intensity, light_adapt, color_adapt)`: min–max
    /// normalise all input values first, luminance by `COLOR_RGB2GRAY` on OpenCV's BGR data
    /// (0.114 R + 0.587 G + 0.299 B), logs of `max(gray, 1e-4)`, then the same response and a
    /// final min–max normalisation.
    OpenCv,
}

/// Parameters of [`reinhard_devlin`], defaults from the paper (and OpenCV's).
#[derive(Clone, Debug, PartialEq)]
pub struct DevlinParams {
    /// Intensity `f'` in [−8, 8]; `f = e^(−f')`, higher is brighter. Default 0.
    pub intensity: f32,
    /// Light adaptation `l` in [0, 1]: 1 adapts each pixel to itself (local), 0 to the image
    /// mean (global). Default 1.
    pub light_adapt: f32,
    /// Colour (chromatic) adaptation `c` in [0, 1]: 0 adapts to luminance, 1 to each channel
    /// separately (von Kries-like). Default 0.
    pub color_adapt: f32,
    /// Contrast `m` in [0.3, 1]; `None` (default) derives it from the image key.
    pub contrast: Option<f32>,
    /// δ floor of the luminance in the paper mode's logarithms. Default 1e-6.
    pub delta: f32,
    /// Conventions. Default [`DevlinMode::Paper`].
    pub mode: DevlinMode,
}

impl Default for DevlinParams {
    fn default() -> Self {
        DevlinParams {
            intensity: 0.0,
            light_adapt: 1.0,
            color_adapt: 0.0,
            contrast: None,
            delta: 1e-6,
            mode: DevlinMode::Paper,
        }
    }
}

/// Figures of one application of [`reinhard_devlin`].
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DevlinReport {
    /// Image key `k` (0 dark … 1 bright log distribution).
    pub key: f64,
    /// Contrast exponent `m` used.
    pub contrast: f64,
}

/// Reinhard–Devlin 2005 photoreceptor operator. Output: display-linear values min–max
/// normalised to [0, 1] over all channels (the paper's last step, also OpenCV's at gamma 1);
/// the paper suggests a display gamma (HDR Toolbox 1.6; the CLI's sRGB is close).
///
/// Non-finite and negative input values count as 0 (also in the channel means). Logarithms and
/// powers use [`hdrkit_core::fastmath`] (tested against the `std` functions: output within
/// 2e-6 of them).
pub fn reinhard_devlin(img: &Radiance, p: &DevlinParams) -> (Radiance, DevlinReport) {
    let (pre, weights, floor) = match p.mode {
        DevlinMode::Paper => (Prenorm::IDENTITY, REC709, p.delta),
        DevlinMode::OpenCv => (Prenorm::minmax(img.data()), OPENCV_GREY, 1e-4),
    };
    let ch = img.channels();
    let npx = img.pixel_count().max(1) as f64;
    // One pass: Σ ln max(L, floor), Σ L and the extremes (ln is monotone: ln of the extremes).
    let st = lum_stats(img, weights, pre, floor, 0.0);
    let log_mean = st.log_sum / npx;
    let log_min = (st.min.max(floor) as f64).ln();
    let log_max = (st.max.max(floor) as f64).ln();
    let key = if log_max > log_min {
        (log_max - log_mean) / (log_max - log_min)
    } else {
        0.0
    };
    let m = p
        .contrast
        .map(f64::from)
        .unwrap_or(0.3 + 0.7 * key.powf(1.4));
    let f = (-p.intensity as f64).exp() as f32;
    let (l, c) = (p.light_adapt, p.color_adapt);
    let lum_mean = st.sum / npx;
    // Global adaptation per channel, c·C̄ + (1−c)·L̄; the channel means only matter with c ≠ 0.
    let chan_mean = if c != 0.0 && l != 1.0 {
        channel_means(img, pre)
    } else {
        vec![0.0; ch]
    };
    let global: Vec<f32> = chan_mean
        .iter()
        .map(|&cm| (c as f64 * cm + (1.0 - c as f64) * lum_mean) as f32)
        .collect();
    let mf = m as f32;
    let clean = |v: f32| clean(pre.apply(v));
    // σ = (f·I_a)^m; a negative base is NaN (as powf), which makes that value 0.
    let sigma = |x: f32| {
        // Computed first, then selected: a branch around the power would stop vectorisation.
        let p = fastmath::pow(x, mf);
        if x < 0.0 {
            f32::NAN
        } else {
            p
        }
    };
    let response = |cv: f32, s: f32| {
        let r = cv / (cv + s);
        if r.is_finite() {
            r
        } else {
            0.0
        }
    };
    let (mut out, (lo, hi)) = map_rows(img, |src, out| {
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        if c == 0.0 {
            // Achromatic adaptation: I_a = l·L + (1−l)·L̄ is one value per pixel, so one power
            // per pixel serves all its channels.
            let g = global[0];
            let mut sig = [0f32; BLOCK];
            for (sb, ob) in src.chunks(BLOCK * ch).zip(out.chunks_mut(BLOCK * ch)) {
                let s = &mut sig[..sb.len() / ch];
                block_luminance(sb, ch, weights, pre, s);
                s.iter_mut().for_each(|v| *v = f * (l * *v + (1.0 - l) * g));
                s.iter_mut().for_each(|v| *v = sigma(*v));
                by_channels(ch, |ch| {
                    for ((o, px), &sv) in ob.chunks_exact_mut(ch).zip(sb.chunks_exact(ch)).zip(&*s)
                    {
                        for (ov, &v) in o.iter_mut().zip(px) {
                            *ov = response(clean(v), sv);
                        }
                    }
                });
                let (a, b) = range_of(ob);
                lo = lo.min(a);
                hi = hi.max(b);
            }
        } else {
            // Per channel: the adaptation level goes through the output row first, then the
            // power runs over the whole row (contiguous, vectorised), then the response.
            for (o, px) in out.chunks_exact_mut(ch).zip(src.chunks_exact(ch)) {
                let lv = pixel_luminance(px, weights, pre);
                for ((ov, &v), &gk) in o.iter_mut().zip(px).zip(&global) {
                    let ia = l * (c * clean(v) + (1.0 - c) * lv) + (1.0 - l) * gk;
                    *ov = f * ia;
                }
            }
            out.iter_mut().for_each(|v| *v = sigma(*v));
            for (ov, &v) in out.iter_mut().zip(src) {
                *ov = response(clean(v), *ov);
            }
            (lo, hi) = range_of(out);
        }
        (lo, hi)
    });
    normalise_in_place(out.data_mut(), lo, hi);
    (out, DevlinReport { key, contrast: m })
}

/// Plain mean of each channel (values after `pre`, non-finite and negative as 0), in f64.
fn channel_means(img: &Radiance, pre: Prenorm) -> Vec<f64> {
    let ch = img.channels();
    let len = (img.width() * ch).max(1);
    let sums = img
        .data()
        .par_chunks(len)
        .with_min_len(MIN_ROWS)
        .map(|row| {
            let mut s = vec![0f64; ch];
            for px in row.chunks_exact(ch) {
                for (sk, &v) in s.iter_mut().zip(px) {
                    let v = pre.apply(v);
                    *sk += if v.is_finite() {
                        v.max(0.0) as f64
                    } else {
                        0.0
                    };
                }
            }
            s
        })
        .reduce(
            || vec![0f64; ch],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                a
            },
        );
    let n = img.pixel_count().max(1) as f64;
    sums.into_iter().map(|s| s / n).collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A 3-channel test image over ~6 decades with colour, an exact zero and a NaN.
    pub(crate) fn wide_image() -> Radiance {
        let (w, h) = (37, 23);
        let mut s = 12345u64;
        let mut v = Vec::with_capacity(w * h * 3);
        for i in 0..w * h * 3 {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let t = (s >> 40) as f64 / (1u64 << 24) as f64;
            v.push((10f64.powf(6.0 * t - 3.0) * (1.0 + (i % 3) as f64)) as f32);
        }
        v[7] = 0.0;
        v[100] = f32::NAN;
        Radiance::from_vec(w, h, 3, v).unwrap()
    }

    /// Min–max normalisation as the references do it, in a separate pass (non-finite → 0).
    pub(crate) fn minmax(v: &mut [f32]) {
        let f = v.iter().filter(|x| x.is_finite());
        let lo = f.clone().fold(f32::INFINITY, |a, &b| a.min(b));
        let hi = f.fold(f32::NEG_INFINITY, |a, &b| a.max(b));
        if (hi as f64 - lo as f64) > f64::EPSILON {
            v.iter_mut().for_each(|x| {
                *x = if x.is_finite() {
                    (*x - lo) / (hi - lo)
                } else {
                    0.0
                }
            });
        }
    }

    /// The operator with `std` functions in separate full-image passes (the implementation
    /// before the fused one): the reference of the fast path.
    fn reference(img: &Radiance, p: &DevlinParams) -> Vec<f32> {
        let cleanv = |v: f32| if v.is_finite() { v.max(0.0) } else { 0.0 };
        let (src, wts, floor) = match p.mode {
            DevlinMode::Paper => (img.data().to_vec(), REC709, p.delta),
            DevlinMode::OpenCv => {
                let mut v = img.data().to_vec();
                minmax(&mut v);
                (v, [0.114, 0.587, 0.299], 1e-4)
            }
        };
        // Luminance of the values as given (a NaN channel makes it 0), then the values cleaned.
        let lum: Vec<f32> = src
            .chunks(3)
            .map(|c| cleanv(wts[0] * c[0] + wts[1] * c[1] + wts[2] * c[2]))
            .collect();
        let src: Vec<f32> = src.into_iter().map(cleanv).collect();
        let n = lum.len() as f64;
        let logs: Vec<f64> = lum.iter().map(|&l| (l.max(floor) as f64).ln()).collect();
        let mean = logs.iter().sum::<f64>() / n;
        let lmin = logs.iter().cloned().fold(f64::INFINITY, f64::min);
        let lmax = logs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let key = (lmax - mean) / (lmax - lmin);
        let m = (0.3 + 0.7 * key.powf(1.4)) as f32;
        let f = (-p.intensity as f64).exp() as f32;
        let (l, c) = (p.light_adapt, p.color_adapt);
        let lm = lum.iter().map(|&v| v as f64).sum::<f64>() / n;
        let mut out = src.clone();
        for (px, &lv) in out.chunks_mut(3).zip(&lum) {
            for (k, v) in px.iter_mut().enumerate() {
                let cm = src
                    .iter()
                    .skip(k)
                    .step_by(3)
                    .map(|&x| x as f64)
                    .sum::<f64>()
                    / n;
                let g = (c as f64 * cm + (1.0 - c as f64) * lm) as f32;
                let ia = l * (c * *v + (1.0 - c) * lv) + (1.0 - l) * g;
                let r = *v / (*v + (f * ia).powf(m));
                *v = if r.is_finite() { r } else { 0.0 };
            }
        }
        minmax(&mut out);
        out
    }

    #[test]
    fn fast_path_matches_the_std_reference() {
        let img = wide_image();
        for mode in [DevlinMode::Paper, DevlinMode::OpenCv] {
            for (intensity, l, c) in [(0.0, 1.0, 0.0), (-1.0, 0.5, 0.3), (1.0, 0.0, 1.0)] {
                let p = DevlinParams {
                    intensity,
                    light_adapt: l,
                    color_adapt: c,
                    mode,
                    ..Default::default()
                };
                let (out, _) = reinhard_devlin(&img, &p);
                let want = reference(&img, &p);
                let worst = out
                    .data()
                    .iter()
                    .zip(&want)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0f32, f32::max);
                eprintln!("{mode:?} intensity {intensity} l {l} c {c}: max |fast − std| {worst:e}");
                assert!(worst < 2e-6, "{mode:?} {intensity} {l} {c}: {worst:e}");
            }
        }
    }

    #[test]
    fn key_and_contrast_by_hand() {
        // Grey 1, e, e²: ln L = 0, 1, 2, mean 1, k = (2 − 1)/2 = 0.5, m = 0.3 + 0.7·0.5^1.4.
        let e = std::f32::consts::E;
        let img = Radiance::from_vec(3, 1, 1, vec![1.0, e, e * e]).unwrap();
        let (out, rep) = reinhard_devlin(&img, &DevlinParams::default());
        assert!((rep.key - 0.5).abs() < 1e-6);
        let m = 0.3 + 0.7 * 0.5f64.powf(1.4);
        assert!((rep.contrast - m).abs() < 1e-6);
        // Local adaptation to itself: C/(C + C^m), then min–max.
        let raw: Vec<f64> = [1.0f64, e as f64, (e * e) as f64]
            .iter()
            .map(|&x| x / (x + x.powf(m)))
            .collect();
        for (o, r) in out.data().iter().zip(&raw) {
            let expect = (r - raw[0]) / (raw[2] - raw[0]);
            assert!((*o as f64 - expect).abs() < 1e-5, "{o} vs {expect}");
        }
    }

    #[test]
    fn global_adaptation_response_is_monotone_and_bounded() {
        // light_adapt 0: one adaptation level for all pixels, so the output is a monotone
        // function of the input, C/(C + σ) ∈ (0, 1) before the normalisation.
        let v: Vec<f32> = (0..50).map(|i| 1.2f32.powi(i) * 0.01).collect();
        let img = Radiance::from_vec(50, 1, 1, v).unwrap();
        let p = DevlinParams {
            light_adapt: 0.0,
            intensity: 1.0,
            ..Default::default()
        };
        let (out, _) = reinhard_devlin(&img, &p);
        assert!(out.data().windows(2).all(|w| w[1] > w[0]));
        // The normalisation multiplies by 1/(max − min), so the top may land one ulp short of 1
        // (it does in the release profile).
        assert_eq!(out.data()[0], 0.0);
        assert!(
            (out.data()[49] - 1.0).abs() <= f32::EPSILON,
            "{}",
            out.data()[49]
        );
    }
}
