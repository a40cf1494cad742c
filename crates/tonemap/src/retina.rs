//! Retina-inspired local tone mapping: Meylan, Alleysson & Süsstrunk 2007 ("Model of retinal
//! local adaptation for the tone mapping of color filter array images", JOSA A 24(9)) as used by
//! Tamburrino et al. 2008 and the stereo-HDR seed (§3.7–3.8, Eq. 3.10–3.12).
//!
//! Two Naka–Rushton stages with a pixel-dependent semi-saturation term (REFERENCE §5.4):
//!
//! ```text
//! OPL (photoreceptors, horizontal cells):  H = k·(G_σH ⊗ X) + g·mean(X)
//!                                          Y_bip = (max X + H) · X / (X + H)
//! IPL (bipolar, amacrine cells):           A = k·(G_σA ⊗ Y_bip) + g·mean(Y_bip)
//!                                          Y_gan = (max Y_bip + A) · Y_bip / (Y_bip + A)
//! Post-processing (seed Eq. 3.12):         I = stretch_hist(Y_gan^(1/γ), T_low, T_high)
//! ```
//!
//! The seed's OCR of Eq. 3.10–3.11 is illegible; this is the form of Meylan 2007 (Eq. for
//! `I_bip`, `I_ga` with `X_max + X0` in front so that `X_max` is a fixed point and the output range
//! is the input range) with the adaptation factor "weighted average of surrounding pixels plus an
//! image-dependent global factor" the seed describes. Choices, where the papers were not at hand
//! verbatim (REFERENCE §8 lists them as open):
//! - global term `g·mean` with `g = 1/2` (Meylan's `Ī/2`); OpenCV-contrib's
//!   `RetinaFastToneMapping` uses `K·mean` with `K = 1` — set `global: 1.0` to follow it;
//! - `σ_H = 3`, `σ_A = 1.5` pixels: a wide horizontal-cell surround, a narrower amacrine one
//!   (OpenCV-contrib's IIR radii are 3 and 1); `k = 1` (Tamburrino's local weight);
//! - the model runs on luminance and colour is re-applied with ratios ([`RetinaChannels`]) in the
//!   encoded domain, hence the default saturation `1/2.2` ([`RetinaParams::saturation`]); the
//!   papers run it on the CFA mosaic, which [`RetinaChannels::PerChannel`] approximates on
//!   demosaiced data (each channel adapts to its own surround; mean and max over all channels,
//!   as over a mosaic);
//! - `stretch_hist`: the luminance after the power `1/γ` is clipped at its `T_low` / `T_high`
//!   quantiles and stretched linearly onto [0, 1] (γ = 0.7, T_low = 0.001, T_high = 0.999).
//!
//! The model is homogeneous of degree 1 (`X → cX` scales every term by `c`), so the absolute
//! scale of the radiance map does not matter; the input is divided by its maximum for precision.
//!
//! **Output encoding:** the result is already *display-encoded* — the `1/γ` power of
//! the post-processing is the display curve. Write it without another encoding
//! ([`crate::Encoding::Linear`] with [`crate::encode_u8`]); applying sRGB on top would brighten it
//! twice.

use crate::apply_luminance_saturated;
use hdrkit_core::filter::{gaussian_blur, Border};
use hdrkit_core::Radiance;
use rayon::prelude::*;

/// What the two Naka–Rushton stages act on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RetinaChannels {
    /// Rec. 709 luminance; colour re-applied as `C = (C_in/L_in)^s · L_out` (default: the scene's
    /// chromaticity kept whatever the local adaptation does).
    Luminance,
    /// Each colour plane adapts separately (the cone-mosaic model on demosaiced data), with the
    /// global term and the maxima taken over all planes; the post-processing then acts on the
    /// luminance of the result. Local adaptation per channel also balances colour casts.
    PerChannel,
}

/// Where the semi-saturation term's surround comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RetinaAdaptation {
    /// The papers' model: a Gaussian-weighted surround per pixel.
    Local,
    /// The surround replaced by the image mean (σ → ∞): a global Naka–Rushton curve with the same
    /// global term, for comparison.
    Global,
}

/// Parameters of [`retina`], defaulting to the papers' and the seed's values.
#[derive(Clone, Debug, PartialEq)]
pub struct RetinaParams {
    /// σ of the horizontal-cell Gaussian (stage 1, OPL), in pixels. Default 3.
    pub sigma_h: f64,
    /// σ of the amacrine-cell Gaussian (stage 2, IPL), in pixels. Default 1.5.
    pub sigma_a: f64,
    /// Weight `k` of the local surround in the semi-saturation term. Default 1.
    pub k: f32,
    /// Weight `g` of the image mean in the semi-saturation term. Default 0.5 (Meylan's `Ī/2`;
    /// OpenCV-contrib uses 1).
    pub global: f32,
    /// γ of the post-processing power `I^(1/γ)`. Default 0.7 (seed §3.8).
    pub gamma: f32,
    /// Quantile (0..1) of the output luminance that becomes 0. Default 0.001.
    pub t_low: f64,
    /// Quantile (0..1) of the output luminance that becomes 1. Default 0.999.
    pub t_high: f64,
    /// Luminance (default) or per-channel processing.
    pub channels: RetinaChannels,
    /// Local (default) or global adaptation.
    pub adaptation: RetinaAdaptation,
    /// Colour saturation `s` of the re-application `C = (C_in/L_in)^s · L_out`. Default
    /// `1/2.2`: the output is display-encoded and a display decodes it with a ≈2.2 power, so
    /// encoded ratios `(C/L)^(1/2.2)` give back the scene's linear chromaticity (with `s = 1`
    /// the ratios would be raised to 2.2 on screen — strongly oversaturated).
    pub saturation: f32,
}

impl Default for RetinaParams {
    fn default() -> Self {
        RetinaParams {
            sigma_h: 3.0,
            sigma_a: 1.5,
            k: 1.0,
            global: 0.5,
            gamma: 0.7,
            t_low: 0.001,
            t_high: 0.999,
            channels: RetinaChannels::Luminance,
            adaptation: RetinaAdaptation::Local,
            saturation: 1.0 / 2.2,
        }
    }
}

/// Figures of one [`retina`] call.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RetinaReport {
    /// Largest input value the model saw (luminance, or any channel in per-channel mode).
    pub input_max: f64,
    /// Mean of the normalised input (max = 1): the global term of stage 1 is `global` times it.
    pub input_mean: f64,
    /// Mean of the stage-1 (bipolar) output, normalised the same way.
    pub stage1_mean: f64,
    /// Value of `Y_gan^(1/γ)` at the `t_low` quantile (mapped to 0).
    pub low: f64,
    /// Value of `Y_gan^(1/γ)` at the `t_high` quantile (mapped to 1).
    pub high: f64,
    /// Fraction of pixels at or below `low` (output luminance 0).
    pub clipped_low: f64,
    /// Fraction of pixels at or above `high` (output luminance 1).
    pub clipped_high: f64,
}

/// The modified Naka–Rushton function `Y = (x_max + x0) · x / (x + x0)`.
///
/// Fixed points 0 and `x_max`; at `x = x0` it gives `(x_max + x0)/2`. A small `x0` (dark
/// surround) raises dark values strongly; a large one leaves them nearly linear. `x + x0 = 0`
/// gives 0.
#[inline]
pub fn naka_rushton(x: f32, x0: f32, x_max: f32) -> f32 {
    let d = x + x0;
    if d > 0.0 {
        (x_max + x0) * x / d
    } else {
        0.0
    }
}

/// One adaptation stage on `planes` (each `w × h`), in place. Returns the mean before it.
fn stage(planes: &mut [Vec<f32>], w: usize, h: usize, sigma: f64, p: &RetinaParams) -> (f64, f32) {
    let n = planes.iter().map(Vec::len).sum::<usize>().max(1) as f64;
    let mean = planes
        .iter()
        .map(|v| v.par_iter().map(|&x| x as f64).sum::<f64>())
        .sum::<f64>()
        / n;
    let x_max = planes
        .iter()
        .map(|v| v.par_iter().copied().reduce(|| 0.0, f32::max))
        .fold(0.0, f32::max);
    let g = p.global * mean as f32;
    for plane in planes.iter_mut() {
        match p.adaptation {
            RetinaAdaptation::Local => {
                let surround = gaussian_blur(plane, w, h, sigma, Border::Reflect101);
                plane
                    .par_iter_mut()
                    .zip(surround.par_iter())
                    .for_each(|(x, &s)| *x = naka_rushton(*x, p.k * s + g, x_max));
            }
            RetinaAdaptation::Global => {
                let x0 = p.k * mean as f32 + g;
                plane
                    .par_iter_mut()
                    .for_each(|x| *x = naka_rushton(*x, x0, x_max));
            }
        }
    }
    (mean, x_max)
}

/// The post-processing of seed Eq. 3.12 on a luminance plane: `v = l^(1/γ)`, clipped to its
/// `t_low` / `t_high` quantiles (linear interpolation between order statistics) and stretched
/// linearly so they become 0 and 1. Returns the values and the two quantiles. When the quantiles
/// coincide (a flat image) the powered values are returned clamped to [0, 1].
pub fn stretch_hist(lum: &[f32], gamma: f32, t_low: f64, t_high: f64) -> (Vec<f32>, f64, f64) {
    let inv_g = 1.0 / gamma;
    let powered: Vec<f32> = lum
        .par_iter()
        .map(|&l| if l > 0.0 { l.powf(inv_g) } else { 0.0 })
        .collect();
    let q = hdrkit_core::stats::percentiles(&powered, &[t_low * 100.0, t_high * 100.0])
        .unwrap_or_else(|| vec![0.0, 0.0]);
    let (lo, hi) = (q[0], q[1]);
    let out = if hi > lo {
        let (lo32, scale) = (lo as f32, (1.0 / (hi - lo)) as f32);
        powered
            .par_iter()
            .map(|&v| ((v - lo32) * scale).clamp(0.0, 1.0))
            .collect()
    } else {
        powered.par_iter().map(|&v| v.clamp(0.0, 1.0)).collect()
    };
    (out, lo, hi)
}

/// The retina operator: two adaptive Naka–Rushton stages, then `stretch_hist` (module docs).
///
/// Returns display-**encoded** values (luminance in [0, 1]; colour channels can exceed 1 where a
/// saturated colour is re-applied to a bright luminance — they clip when written). Write the
/// result with [`crate::Encoding::Linear`]. Non-finite and negative inputs count as 0.
pub fn retina(img: &Radiance, p: &RetinaParams) -> (Radiance, RetinaReport) {
    let (w, h, ch) = (img.width(), img.height(), img.channels());
    let clean = |v: f32| if v.is_finite() { v.max(0.0) } else { 0.0 };
    let lum_in: Vec<f32> = img.luminance().into_iter().map(clean).collect();
    let mut planes: Vec<Vec<f32>> = match p.channels {
        RetinaChannels::Luminance => vec![lum_in.clone()],
        RetinaChannels::PerChannel => (0..ch)
            .map(|c| {
                img.data()
                    .iter()
                    .skip(c)
                    .step_by(ch)
                    .map(|&v| clean(v))
                    .collect()
            })
            .collect(),
    };
    let input_max = planes
        .iter()
        .flat_map(|v| v.iter().copied())
        .fold(0.0f32, f32::max);
    if input_max > 0.0 {
        let inv = 1.0 / input_max;
        for plane in planes.iter_mut() {
            plane.par_iter_mut().for_each(|x| *x *= inv);
        }
    }
    let (input_mean, _) = stage(&mut planes, w, h, p.sigma_h, p);
    let (stage1_mean, _) = stage(&mut planes, w, h, p.sigma_a, p);

    let (base, lum_model) = match p.channels {
        RetinaChannels::Luminance => (img.clone(), planes.pop().unwrap_or_default()),
        RetinaChannels::PerChannel => {
            let mut data = vec![0f32; w * h * ch];
            data.par_chunks_mut(ch).enumerate().for_each(|(i, px)| {
                for (c, v) in px.iter_mut().enumerate() {
                    *v = planes[c][i];
                }
            });
            let adapted = Radiance::from_vec(w, h, ch, data).expect("same geometry");
            let l = adapted.luminance();
            (adapted, l)
        }
    };
    let (out_l, low, high) = stretch_hist(&lum_model, p.gamma, p.t_low, p.t_high);
    let n = out_l.len().max(1) as f64;
    let clipped_low = out_l.par_iter().filter(|&&v| v <= 0.0).count() as f64 / n;
    let clipped_high = out_l.par_iter().filter(|&&v| v >= 1.0).count() as f64 / n;
    let base_l = match p.channels {
        RetinaChannels::Luminance => lum_in,
        RetinaChannels::PerChannel => lum_model,
    };
    let out = apply_luminance_saturated(&base, &base_l, &out_l, p.saturation);
    (
        out,
        RetinaReport {
            input_max: input_max as f64,
            input_mean,
            stage1_mean,
            low,
            high,
            clipped_low,
            clipped_high,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn naka_rushton_fixed_points() {
        for &(x0, xm) in &[(0.1f32, 1.0f32), (0.5, 1.0), (2.0, 3.0)] {
            assert_eq!(naka_rushton(0.0, x0, xm), 0.0);
            assert!((naka_rushton(xm, x0, xm) - xm).abs() < 1e-6);
            // Half-way between x0 and x_max + x0 … the semi-saturation point.
            assert!((naka_rushton(x0, x0, xm) - (xm + x0) / 2.0).abs() < 1e-6);
            // Increasing, and above the identity (a compressive curve through both fixed points).
            let (a, b) = (
                naka_rushton(0.3 * xm, x0, xm),
                naka_rushton(0.6 * xm, x0, xm),
            );
            assert!(a < b && a > 0.3 * xm && b > 0.6 * xm);
        }
        assert_eq!(naka_rushton(0.0, 0.0, 1.0), 0.0);
    }

    #[test]
    fn one_stage_on_a_flat_image_is_hand_computable() {
        // Flat X = 1 (already normalised): surround 1, mean 1, H = k + g = 1.5;
        // Y = (1 + 1.5)·1/(1 + 1.5) = 1: a flat image stays flat at its maximum.
        let mut planes = vec![vec![1.0f32; 16]];
        let p = RetinaParams::default();
        let (mean, max) = stage(&mut planes, 4, 4, 3.0, &p);
        assert_eq!((mean, max), (1.0, 1.0));
        assert!(planes[0].iter().all(|&v| (v - 1.0).abs() < 1e-6));
        // Two levels 0.01 / 1 with the global adaptation: mean 0.505, X0 = 1.5·0.505 = 0.7575,
        // Y(0.01) = (1 + 0.7575)·0.01/(0.01 + 0.7575) = 0.022899.
        let mut planes = vec![[0.01f32, 1.0].repeat(8)];
        let g = RetinaParams {
            adaptation: RetinaAdaptation::Global,
            ..p
        };
        stage(&mut planes, 4, 4, 3.0, &g);
        assert!((planes[0][0] - 0.022_899).abs() < 1e-5, "{}", planes[0][0]);
        assert!((planes[0][1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn stretch_maps_the_quantiles_to_0_and_1() {
        // 1001 values 0..1: after ^(1/0.5) the 10 % / 90 % quantiles are 0.01 and 0.81.
        let lum: Vec<f32> = (0..=1000).map(|i| i as f32 / 1000.0).collect();
        let (out, lo, hi) = stretch_hist(&lum, 0.5, 0.1, 0.9);
        assert!((lo - 0.01).abs() < 1e-6 && (hi - 0.81).abs() < 1e-6);
        assert_eq!(out[100], 0.0);
        assert!((out[900] - 1.0).abs() < 1e-6);
        // 0.5 → 0.25 → (0.25 − 0.01)/0.8 = 0.3.
        assert!((out[500] - 0.3).abs() < 1e-6);
        assert!(out.windows(2).all(|p| p[0] <= p[1]));
    }

    #[test]
    fn output_is_scale_invariant_and_keeps_colour_ratios() {
        let (w, h) = (16, 8);
        let data: Vec<f32> = (0..w * h)
            .flat_map(|i| {
                let l = 10f32.powf((i % w) as f32 / 4.0 - 1.0);
                [2.0 * l, l, 0.5 * l]
            })
            .collect();
        let a = Radiance::from_vec(w, h, 3, data.clone()).unwrap();
        let b = Radiance::from_vec(w, h, 3, data.iter().map(|v| v * 1000.0).collect()).unwrap();
        let (oa, _) = retina(&a, &RetinaParams::default());
        let (ob, _) = retina(&b, &RetinaParams::default());
        for (x, y) in oa.data().iter().zip(ob.data()) {
            assert!((x - y).abs() < 1e-5);
        }
        for px in oa.data().chunks(3) {
            // Encoded ratios: 2^(1/2.2) with the default saturation.
            let r = 2f32.powf(1.0 / 2.2);
            if px[1] > 1e-4 {
                assert!((px[0] / px[1] - r).abs() < 1e-3 && (px[1] / px[2] - r).abs() < 1e-3);
            }
        }
        let (oc, _) = retina(
            &a,
            &RetinaParams {
                channels: RetinaChannels::PerChannel,
                ..Default::default()
            },
        );
        let l = oc.luminance();
        assert!(l.iter().all(|v| (0.0..=1.0 + 1e-5).contains(v)));
    }
}
