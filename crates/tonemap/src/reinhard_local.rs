//! Reinhard, Stark, Shirley & Ferwerda 2002, "Photographic tone reproduction", **local** operator
//! (automatic dodging and burning, REFERENCE §5.1), and the automatic key and white point of
//! Reinhard, "Parameter estimation for photographic tone reproduction" (JGT 2002), shared with
//! [`reinhard_global`](crate::reinhard_global).
//!
//! Per pixel the operator looks for the largest neighbourhood around it without strong contrast:
//! centre–surround differences `V(s) = (V₁ − V₂)/(2^φ a/s² + V₁)` of Gaussian-blurred scaled
//! luminance at scales `s = 1.6^k`, and divides by the local adaptation `1 + V₁(s_m)` instead of
//! the global `1 + L`, which keeps local contrast.

use crate::apply_luminance;
use hdrkit_core::filter::{gaussian_blur, Border};
use hdrkit_core::Radiance;
use rayon::prelude::*;

/// α₁ of the centre Gaussian, `1/(2√2)`; the surround uses α₂ = 1.6 α₁.
const ALPHA1: f64 = 0.353_553_390_593_273_8;

/// How the per-pixel scale `s_m` is chosen from the activities `|V(s_k)|`, scanned from the
/// smallest scale up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScaleSelection {
    /// The paper: the largest scale before the first one whose `|V|` exceeds ε (all 8 scales are
    /// tested; the last one's surround is a 9th blur). Scale 0 when even it exceeds ε.
    Paper,
    /// pfstools `pfstmo_reinhard02 --scales` (Reinhard's own code): the first scale whose `|V|`
    /// exceeds ε itself — one scale larger than the paper's rule — testing scales `0..n−1` only
    /// and taking the last scale when none exceeds.
    FirstExceeding,
}

/// Parameters of [`reinhard_local`], defaults from the paper.
#[derive(Clone, Debug, PartialEq)]
pub struct ReinhardLocalParams {
    /// Key `a` the log-average luminance is mapped to. Paper default 0.18.
    pub key: f32,
    /// Estimate the key from the image (JGT 2002, [`reinhard_auto_key`]) instead of `key`.
    /// Default false.
    pub auto_key: bool,
    /// Sharpening φ. Paper default 8 (pfstools' CLI default is 1).
    pub phi: f32,
    /// Activity threshold ε. Paper default 0.05.
    pub epsilon: f32,
    /// Number of scales `s_k = ratio^k`, k = 0..scales. Paper default 8 (1 … 26.8 px; the last
    /// surround reaches 1.6⁸ ≈ 43 px).
    pub scales: usize,
    /// Ratio between successive scales (also α₂/α₁). Paper default 1.6.
    pub ratio: f32,
    /// White point `L_white` in scaled units: `Some(w)` gives `L_d = L(1 + L/w²)/(1 + V₁(s_m))`
    /// (the global operator's burn-out term, as HDR Toolbox applies it); `None` (the paper's
    /// local operator and pfstools) gives `L_d = L/(1 + V₁(s_m))`.
    pub white: Option<f32>,
    /// Use the JGT 2002 white point ([`reinhard_auto_white`]) for the white term (overrides
    /// `white`). Default false.
    pub auto_white: bool,
    /// δ of the log-average `exp(mean ln(δ + L))`. Default 1e-6 (pfstools 1e-5).
    pub delta: f32,
    /// Scale selection rule. Default [`ScaleSelection::Paper`].
    pub selection: ScaleSelection,
    /// Border rule of the Gaussian blurs. Default [`Border::Reflect101`] (the paper does not say;
    /// pfstools' FFT wraps around, its pyramid pads with zeros).
    pub border: Border,
}

impl Default for ReinhardLocalParams {
    fn default() -> Self {
        ReinhardLocalParams {
            key: 0.18,
            auto_key: false,
            phi: 8.0,
            epsilon: 0.05,
            scales: 8,
            ratio: 1.6,
            white: None,
            auto_white: false,
            delta: 1e-6,
            selection: ScaleSelection::Paper,
            border: Border::Reflect101,
        }
    }
}

/// Figures of one application of [`reinhard_local`].
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ReinhardLocalReport {
    /// Log-average world luminance L̄_w.
    pub log_average: f64,
    /// Key used (the fixed one or the estimate).
    pub key: f64,
    /// White point used in scaled units, `None` without a white term.
    pub white: Option<f64>,
    /// How many pixels chose each scale `k` (length `scales`).
    #[cfg_attr(feature = "serde", serde(rename = "pixels_per_scale"))]
    pub scale_counts: Vec<usize>,
}

/// Luminance with non-finite and negative values replaced by 0.
pub(crate) fn clean_luminance(img: &Radiance) -> Vec<f32> {
    let mut lum = img.luminance();
    lum.par_iter_mut().for_each(|l| {
        if !l.is_finite() || *l < 0.0 {
            *l = 0.0
        }
    });
    lum
}

/// Log-average luminance `exp(mean ln(δ + L))` (REFERENCE §5.1), accumulated in f64.
/// 0 for an empty slice.
pub fn log_average(lum: &[f32], delta: f32) -> f64 {
    if lum.is_empty() {
        return 0.0;
    }
    let s: f64 = lum
        .par_iter()
        .map(|&l| (delta as f64 + l.max(0.0) as f64).ln())
        .sum();
    (s / lum.len() as f64).exp()
}

/// Automatic key of Reinhard (JGT 2002): `a = 0.18 · 4^((2 log₂L̄ − log₂L_min − log₂L_max) /
/// (log₂L_max − log₂L_min))` with L_min, L_max the 1st and 99th percentiles of the luminance and
/// L̄ its log-average (δ as given). Bright images (L̄ near L_max) get a higher key. 0.18 when the
/// percentiles coincide or are not positive.
pub fn reinhard_auto_key(lum: &[f32], delta: f32) -> f32 {
    let Some(p) = hdrkit_core::stats::percentiles(lum, &[1.0, 99.0]) else {
        return 0.18;
    };
    let (lo, hi) = (p[0] + 1e-9, p[1] + 1e-9);
    let (l2min, l2max) = (lo.log2(), hi.log2());
    if l2max - l2min <= 0.0 || !l2min.is_finite() {
        return 0.18;
    }
    let l2avg = (log_average(lum, delta) + 1e-9).log2();
    (0.18 * 4f64.powf((2.0 * l2avg - l2min - l2max) / (l2max - l2min))) as f32
}

/// Automatic white point of Reinhard (JGT 2002): `L_white = 1.5 · 2^(log₂L_max − log₂L_min − 5)`
/// with L_min, L_max the smallest and largest positive luminances: the dynamic range in stops
/// minus 5, so images of up to ~5.6 stops barely burn out. 1.5/32 when nothing is positive.
pub fn reinhard_auto_white(lum: &[f32]) -> f32 {
    let (lo, hi) = lum
        .par_iter()
        .filter(|l| l.is_finite() && **l > 0.0)
        .map(|&l| (l, l))
        .reduce(|| (f32::INFINITY, 0.0), |a, b| (a.0.min(b.0), a.1.max(b.1)));
    let stops = if hi > 0.0 {
        (hi as f64).log2() - (lo as f64).log2()
    } else {
        0.0
    };
    (1.5 * 2f64.powf(stops - 5.0)) as f32
}

/// Reinhard 2002 local operator (dodging and burning) on the luminance; colours keep their
/// ratios. Returns display-linear luminance, mostly in [0, 1): it exceeds 1 where a pixel is
/// much brighter than its chosen surround (`L > 1 + V₁`, small highlights; ~0.2% of pixels on
/// the test images) or, with a white term, above the white point; channels of saturated colours
/// can exceed 1 too. The encoding clips.
///
/// The Gaussians `R_i = exp(−r²/(α_i s)²)/(π(α_i s)²)` are blurs of standard deviation
/// `α_i s/√2`, sampled and truncated at 3σ ([`gaussian_blur`]); the surround at scale k equals
/// the centre at scale k+1, so `scales + 1` blurs are computed, two alive at a time.
pub fn reinhard_local(img: &Radiance, p: &ReinhardLocalParams) -> (Radiance, ReinhardLocalReport) {
    let (w, h) = (img.width(), img.height());
    let lum = clean_luminance(img);
    let log_avg = log_average(&lum, p.delta);
    let key = if p.auto_key {
        reinhard_auto_key(&lum, p.delta) as f64
    } else {
        p.key as f64
    };
    let scale = if log_avg > 0.0 { key / log_avg } else { 0.0 };
    let scaled: Vec<f32> = lum.par_iter().map(|&l| (l as f64 * scale) as f32).collect();
    let white = if p.auto_white {
        Some(reinhard_auto_white(&lum) as f64)
    } else {
        p.white.map(f64::from)
    };
    let n = p.scales.max(1);
    // Scales whose activity is tested: the paper tests all n (surround of the last = blur n);
    // pfstools tests 0..n-1 and falls back to n-1.
    let tested = match p.selection {
        ScaleSelection::Paper => n,
        ScaleSelection::FirstExceeding => n - 1,
    };
    let sigma = |k: usize| ALPHA1 * (p.ratio as f64).powi(k as i32) / std::f64::consts::SQRT_2;
    let blur = |k: usize| gaussian_blur(&scaled, w, h, sigma(k), p.border);

    // Per pixel: the centre blur at the chosen scale, its index, and whether the search stopped.
    let mut chosen = blur(0);
    let mut index = vec![0u8; w * h];
    let mut done = vec![false; w * h];
    let mut centre = chosen.clone();
    let num = 2f64.powf(p.phi as f64) * key;
    for k in 0..tested {
        let surround = blur(k + 1);
        let s = (p.ratio as f64).powi(k as i32);
        let bias = (num / (s * s)) as f32;
        let eps = p.epsilon;
        let first_exceeding = p.selection == ScaleSelection::FirstExceeding;
        let width = w.max(1);
        chosen
            .par_chunks_mut(width)
            .zip(index.par_chunks_mut(width))
            .zip(done.par_chunks_mut(width))
            .zip(centre.par_chunks(width).zip(surround.par_chunks(width)))
            .for_each(|(((ch, ix), dn), (c, su))| {
                for x in 0..ch.len() {
                    if dn[x] {
                        continue;
                    }
                    let v = (c[x] - su[x]) / (bias + c[x]);
                    if v.abs() > eps {
                        dn[x] = true;
                        if first_exceeding {
                            ch[x] = c[x];
                            ix[x] = k as u8;
                        }
                    } else {
                        ch[x] = c[x];
                        ix[x] = k as u8;
                    }
                }
            });
        centre = surround;
    }
    if p.selection == ScaleSelection::FirstExceeding {
        // Pixels that never exceeded take the last scale (n - 1), i.e. the last centre.
        chosen
            .par_iter_mut()
            .zip(index.par_iter_mut())
            .zip(done.par_iter().zip(centre.par_iter()))
            .for_each(|((ch, ix), (&dn, &c))| {
                if !dn {
                    *ch = c;
                    *ix = (n - 1) as u8;
                }
            });
    }

    let inv_w2 = white.map(|wp| 1.0 / (wp * wp).max(f64::MIN_POSITIVE) as f32);
    let out_l: Vec<f32> = scaled
        .par_iter()
        .zip(chosen.par_iter())
        .map(|(&l, &v1)| {
            let num = match inv_w2 {
                Some(iw) => l * (1.0 + l * iw),
                None => l,
            };
            num / (1.0 + v1)
        })
        .collect();
    let mut scale_counts = vec![0usize; n];
    for &i in &index {
        scale_counts[i as usize] += 1;
    }
    (
        apply_luminance(img, &lum, &out_l),
        ReinhardLocalReport {
            log_average: log_avg,
            key,
            white,
            scale_counts,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_image_reduces_to_a_over_one_plus_a() {
        // Flat luminance: every V₁ equals L = a, no activity, the largest scale is chosen and
        // L_d = a/(1 + a).
        let img = Radiance::from_vec(20, 10, 1, vec![3.0; 200]).unwrap();
        let (out, rep) = reinhard_local(&img, &ReinhardLocalParams::default());
        assert!((rep.log_average - 3.0).abs() < 1e-5);
        let expect = 0.18 / 1.18;
        assert!(out.data().iter().all(|v| (v - expect).abs() < 1e-6));
        assert_eq!(rep.scale_counts[7], 200);
        assert_eq!(rep.white, None);
    }

    #[test]
    fn activity_threshold_picks_the_scale_before_a_step() {
        // A bright square on a dark ground: pixels near the edge stop at small scales, far ones
        // at large scales; the rule FirstExceeding picks exactly one scale more where it stops.
        let (w, h) = (64, 64);
        let mut v = vec![0.05f32; w * h];
        for y in 24..40 {
            for x in 24..40 {
                v[y * w + x] = 5.0;
            }
        }
        let img = Radiance::from_vec(w, h, 1, v).unwrap();
        let (_, paper) = reinhard_local(&img, &ReinhardLocalParams::default());
        let (_, pfs) = reinhard_local(
            &img,
            &ReinhardLocalParams {
                selection: ScaleSelection::FirstExceeding,
                ..Default::default()
            },
        );
        assert!(paper.scale_counts[0] > 0 && paper.scale_counts[7] > 0);
        let mean = |c: &[usize]| {
            c.iter().enumerate().map(|(k, n)| k * n).sum::<usize>() as f64 / (w * h) as f64
        };
        assert!(mean(&pfs.scale_counts) > mean(&paper.scale_counts));
    }

    #[test]
    fn single_scale_is_the_global_operator_with_a_blurred_denominator() {
        // With one scale the paper rule always picks scale 0, whose blur (σ = 0.25 px) is
        // almost the identity: L_d ≈ L/(1 + L), the global operator without white term.
        let img = Radiance::from_vec(4, 1, 1, vec![1.0, 4.0, 16.0, 4.0]).unwrap();
        let p = ReinhardLocalParams {
            scales: 1,
            delta: 0.0,
            ..Default::default()
        };
        let (out, rep) = reinhard_local(&img, &p);
        let scale = 0.18 / rep.log_average;
        for (o, l) in out.data().iter().zip([1.0, 4.0, 16.0, 4.0]) {
            let s = l * scale;
            assert!(
                (*o as f64 - s / (1.0 + s)).abs() < 2e-3,
                "{o} vs {}",
                s / (1.0 + s)
            );
        }
    }

    #[test]
    fn auto_key_and_white_follow_the_jgt_formulas() {
        // 101 values 2^(i/10), i = 0..100: log2 spans 0..10, percentiles 1 and 99 are 2^0.1 and
        // 2^9.9 (linear interpolation between order statistics), the log-average is 2^5, so the
        // exponent is (10 - 0.1 - 9.9)/9.8 = 0 and the key is 0.18; min..max is 10 stops.
        let lum: Vec<f32> = (0..=100).map(|i| 2f32.powf(i as f32 / 10.0)).collect();
        let a = reinhard_auto_key(&lum, 0.0);
        assert!((a - 0.18).abs() < 1e-3, "{a}");
        let wp = reinhard_auto_white(&lum);
        assert!((wp - 1.5 * 32.0).abs() < 1e-2, "{wp}");
        // A high-key image (most pixels near the top) gets a larger key.
        let mut bright = vec![512f32; 90];
        bright.extend((0..10).map(|i| 2f32.powi(i)));
        assert!(reinhard_auto_key(&bright, 0.0) > 0.18 * 2.0);
    }

    #[test]
    fn white_term_and_colour() {
        let img = Radiance::from_vec(1, 1, 3, vec![2.0, 1.0, 0.5]).unwrap();
        let p = ReinhardLocalParams {
            white: Some(0.5),
            delta: 0.0,
            ..Default::default()
        };
        let (out, rep) = reinhard_local(&img, &p);
        // One pixel: scaled luminance = key, V₁ = key, L_d = a(1 + a/w²)/(1 + a).
        let a = 0.18f32;
        let ld = a * (1.0 + a / 0.25) / (1.0 + a);
        let l_in = 0.2126 * 2.0 + 0.7152 + 0.0722 * 0.5;
        let d = out.data();
        assert!((d[1] - ld / l_in).abs() < 1e-5, "{d:?}");
        assert!((d[0] / d[1] - 2.0).abs() < 1e-5);
        assert_eq!(rep.white, Some(0.5));
    }
}
