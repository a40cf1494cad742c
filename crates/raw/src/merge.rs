//! The noise-optimal merge of a RAW bracket on the colour filter array, before demosaicing.
//!
//! A RAW frame is linear: after subtracting the black level, the code is proportional to the
//! light, so no response needs recovering. In the normalised signal
//! `v = (code − black) / (white − black)` a frame with relative exposure `e` (exposure time ×
//! ISO gain × aperture area, relative to the first frame) estimates the radiance as `X = v / e`
//! with variance `Var(X) = (shot·x·e + read² + step²/12) / e²` (photon shot noise, read noise,
//! the code step), so the minimum-variance unbiased merge (Granados et al. 2010; REFERENCE §2.3)
//! weights each unsaturated frame by `e² / (shot·x·e + read² + step²/12)`, evaluated at the
//! current estimate: `x̂ = Σ w X / Σ w`, `Var(x̂) = 1 / Σ w`. Pure photon noise reduces this to
//! HDRutils' `Σ v / Σ e`, which is the first pass here.
//!
//! **Scale**: the radiance is in units of the white level per unit of relative exposure (per
//! second at the first frame's ISO and f-number): a site that reaches the white level in 1/100 s
//! at the first frame's settings reads 100. It does not depend on the frames chosen or on
//! whether the merge comes before or after demosaicing.
//!
//! **Saturation** is decided per frame from its own clip point: the white level the file
//! states, or lower where the frame's codes pile up below it (many cameras clip short of the
//! stated level, and differently per channel). A frame counts at a pixel only if its code is
//! below that clip and the estimate predicts it below `saturation` × the clip: deciding from the
//! observed code alone would drop exactly the frames whose noise pushed them up, a bias towards
//! dark values near every frame's clip. A site saturated in every frame takes the shortest
//! frame's clip level (a lower bound) and infinite variance; they are counted in the report.

use rayon::prelude::*;
use serde::Serialize;

use crate::error::{RawError, Result};
use crate::frame::{same_levels, Bayer, RawFrame, RawInfo};

/// What one unit of the merged radiance is (the report's `scale`).
pub const SCALE: &str = "the white level (black subtracted) per unit of relative exposure: per \
                         second at the first frame's ISO and f-number";

/// Sensor noise in units of the normalised signal `v = (code − black)/(white − black)`:
/// `Var(v) = shot·v + read²` (the code step's `step²/12` is added from the frames).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RawNoise {
    /// Variance per unit of v: 1 / (electrons at the white level) for a unit-gain sensor.
    pub shot: f64,
    /// Standard deviation of the read noise, in units of v.
    pub read: f64,
}

/// Where the noise model comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum RawNoiseSource {
    /// Fitted to the bracket: the scatter between frames' estimates of the same sites, binned by
    /// signal, with shot and read variance found by non-negative least squares.
    #[default]
    Fit,
    /// A known model (a photon-transfer measurement, or the virtual camera's truth).
    Given(RawNoise),
}

/// Options of [`merge_raw`].
#[derive(Clone, Debug, PartialEq)]
pub struct RawMergeOptions {
    /// The noise model. Default: fitted to the bracket.
    pub noise: RawNoiseSource,
    /// A frame counts at a site only where the estimate predicts it below this fraction of its
    /// clip level. Default 0.98 (HDRutils' saturation threshold).
    pub saturation: f64,
    /// Look for each frame's real clip point below the stated white level. Default: on.
    pub detect_clip: bool,
    /// Refinement passes after the photon-noise estimate (the weights depend on the estimate).
    /// Default 2.
    pub passes: usize,
}

impl Default for RawMergeOptions {
    fn default() -> Self {
        RawMergeOptions {
            noise: RawNoiseSource::Fit,
            saturation: 0.98,
            detect_clip: true,
            passes: 2,
        }
    }
}

/// What the merge found out about one frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameReport {
    /// Exposure time, seconds.
    pub exposure_time_s: f64,
    /// Exposure relative to the first frame (time × ISO × aperture area).
    pub relative_exposure: f64,
    /// The lowest code per site counted as clipped (the white level, or the detected clip).
    pub clip_code: [f32; 4],
    /// Whether a clip point below the white level was detected (per site).
    pub clip_detected: [bool; 4],
    /// Fraction of the frame's sites at or above their clip code.
    pub saturated_fraction: f64,
}

/// Report of [`merge_raw`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RawMergeReport {
    /// Per frame, in input order.
    pub frames: Vec<FrameReport>,
    /// The noise model used.
    pub noise: RawNoise,
    /// Whether it was fitted to the bracket.
    pub noise_fitted: bool,
    /// Values saturated in every frame (their value is a lower bound): CFA sites when merging
    /// first, pixel values when demosaicing first.
    pub saturated_everywhere: usize,
    /// What one unit of radiance means.
    pub scale: String,
}

/// A merged CFA: one radiance value per site, with its variance.
#[derive(Clone, Debug)]
pub struct RawMerged {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// The colour filter pattern.
    pub cfa: Bayer,
    /// Radiance per site, row-major (see the module's scale).
    pub radiance: Vec<f32>,
    /// Variance of each value, radiance units squared; +∞ where saturated everywhere.
    pub variance: Vec<f32>,
    /// The first frame's metadata (camera, colour matrix, white balance).
    pub info: RawInfo,
    /// What the merge found.
    pub report: RawMergeReport,
}

impl RawMerged {
    /// The uncertainty of every site as `kind` (one channel): the variance, or the relative
    /// standard error σ/x (+∞ where the estimate is not positive or every frame clipped).
    pub fn uncertainty(
        &self,
        kind: hdrkit_merge::UncertaintyKind,
    ) -> Result<hdrkit_core::Radiance> {
        let mut map = self.variance.clone();
        if kind == hdrkit_merge::UncertaintyKind::Relative {
            hdrkit_merge::to_relative(&mut map, &self.radiance);
        }
        Ok(hdrkit_core::Radiance::from_vec(
            self.width,
            self.height,
            1,
            map,
        )?)
    }
}

/// Per frame, what the kernel needs.
pub(crate) struct FrameLevels {
    /// Relative exposure.
    pub e: f64,
    /// Per site: black level.
    pub black: [f32; 4],
    /// Per site: clip code (codes at or above it are saturated).
    pub clip: [f32; 4],
    /// Per site: the estimate's limit, in v (saturation × the clip's v).
    pub limit: [f64; 4],
}

/// The bracket's common geometry and levels, checked.
pub(crate) struct Bracket<'a> {
    pub frames: &'a [RawFrame],
    pub levels: Vec<FrameLevels>,
    /// 1 / (white − mean black): the normalisation of v.
    pub inv_range: f64,
    /// Quantisation variance of one code, in v².
    pub quant: f64,
    /// Index of the shortest exposure.
    pub shortest: usize,
    pub reports: Vec<FrameReport>,
}

impl<'a> Bracket<'a> {
    pub(crate) fn new(frames: &'a [RawFrame], opts: &RawMergeOptions) -> Result<Bracket<'a>> {
        if frames.is_empty() {
            return Err(RawError::Parameter(
                "a RAW merge needs at least one frame".into(),
            ));
        }
        if !(opts.saturation > 0.0 && opts.saturation <= 1.0) {
            return Err(RawError::Parameter(format!(
                "saturation {} is not in (0, 1]",
                opts.saturation
            )));
        }
        let first = &frames[0];
        first.validate()?;
        for (i, f) in frames.iter().enumerate().skip(1) {
            f.validate()?;
            let what = if (f.width, f.height) != (first.width, first.height) {
                Some(format!(
                    "is {}×{}, frame 1 is {}×{}",
                    f.width, f.height, first.width, first.height
                ))
            } else if f.info.make.trim() != first.info.make.trim()
                || f.info.model.trim() != first.info.model.trim()
            {
                Some(format!(
                    "comes from a {}, frame 1 from a {} (mixed cameras in one bracket)",
                    f.info.camera(),
                    first.info.camera()
                ))
            } else if f.cfa != first.cfa {
                Some(format!(
                    "has the Bayer pattern {}, frame 1 {}",
                    f.cfa.name(),
                    first.cfa.name()
                ))
            } else if (f.white - first.white).abs() > 0.5 {
                Some(format!(
                    "has the white level {}, frame 1 {}",
                    f.white, first.white
                ))
            } else if !same_levels(&f.black, &first.black) {
                // Different black levels would be fine physically, but the common
                // normalisation and the DNG output assume one set.
                Some(format!(
                    "has the black levels {:?}, frame 1 {:?}",
                    f.black, first.black
                ))
            } else {
                None
            };
            if let Some(what) = what {
                return Err(RawError::Mismatch(format!(
                    "frame {} of the bracket {what}",
                    i + 1
                )));
            }
        }
        let mean_black = first.black.iter().map(|&b| f64::from(b)).sum::<f64>() / 4.0;
        let range = f64::from(first.white) - mean_black;
        let inv_range = 1.0 / range;
        let reference = &first.info;
        let clips = if opts.detect_clip {
            detect_clips(frames)
        } else {
            frames.iter().map(|f| ([f.white; 4], [false; 4])).collect()
        };
        let mut levels = Vec::with_capacity(frames.len());
        let mut reports = Vec::with_capacity(frames.len());
        for (i, f) in frames.iter().enumerate() {
            let t = f
                .info
                .exposure_time_s
                .filter(|t| t.is_finite() && *t > 0.0)
                .ok_or_else(|| {
                    RawError::Parameter(format!(
                        "frame {} has no exposure time (give the times explicitly)",
                        i + 1
                    ))
                })?;
            let e =
                t * gain(reference.iso, f.info.iso) * aperture(reference.f_number, f.info.f_number);
            let (clip, detected) = clips[i];
            let mut limit = [0.0; 4];
            for s in 0..4 {
                limit[s] =
                    opts.saturation * (f64::from(clip[s]) - f64::from(f.black[s])) * inv_range;
            }
            let saturated = f
                .data
                .par_chunks(f.width)
                .enumerate()
                .map(|(y, row)| {
                    row.iter()
                        .enumerate()
                        .filter(|&(x, &z)| f32::from(z) >= clip[Bayer::site(x, y)])
                        .count()
                })
                .sum::<usize>();
            reports.push(FrameReport {
                exposure_time_s: t,
                relative_exposure: e,
                clip_code: clip,
                clip_detected: detected,
                saturated_fraction: saturated as f64 / f.data.len() as f64,
            });
            levels.push(FrameLevels {
                e,
                black: f.black,
                clip,
                limit,
            });
        }
        let shortest = (0..levels.len())
            .min_by(|&a, &b| levels[a].e.total_cmp(&levels[b].e))
            .unwrap_or(0);
        Ok(Bracket {
            frames,
            levels,
            inv_range,
            quant: inv_range * inv_range / 12.0,
            shortest,
            reports,
        })
    }
}

/// ISO gain of `iso` relative to `reference` (1 when either is unknown).
fn gain(reference: Option<f64>, iso: Option<f64>) -> f64 {
    match (reference, iso) {
        (Some(r), Some(i)) if r > 0.0 && i > 0.0 => i / r,
        _ => 1.0,
    }
}

/// Aperture area of `n` relative to `reference` (1 when either is unknown).
fn aperture(reference: Option<f64>, n: Option<f64>) -> f64 {
    match (reference, n) {
        (Some(r), Some(n)) if r > 0.0 && n > 0.0 => (r / n).powi(2),
        _ => 1.0,
    }
}

/// Per site, the bottom of a pile of codes at the top of the frame's histogram below the white
/// level, if there is one: at least 8 sites and 1/10 000 of the site's pixels within a few codes
/// (`pile_width`) of the largest code, at least 10 times as many as in the next window down (a
/// natural bright tail thins out; a clip stacks up).
fn clip_candidates(f: &RawFrame) -> [Option<f32>; 4] {
    let mut top = [0u16; 4];
    let mut hist = vec![[0u32; 4]; 1 << 16];
    for (y, row) in f.data.chunks(f.width).enumerate() {
        for (x, &z) in row.iter().enumerate() {
            let s = Bayer::site(x, y);
            hist[z as usize][s] += 1;
            top[s] = top[s].max(z);
        }
    }
    let mut out = [None; 4];
    for s in 0..4 {
        let m = usize::from(top[s]);
        if m as f32 >= f.white {
            continue;
        }
        let width = pile_width(f, s);
        let count =
            |lo: usize, hi: usize| -> u64 { (lo..=hi).map(|z| u64::from(hist[z][s])).sum() };
        let pile = count(m.saturating_sub(width), m);
        let below = count(m.saturating_sub(3 * width + 1), m.saturating_sub(width + 1));
        let n = (f.data.len() / 4) as u64;
        if pile >= 8.max(n / 10_000) && pile >= 10 * below.max(1) {
            out[s] = Some(m.saturating_sub(width) as f32);
        }
    }
    out
}

/// Codes within which a clipped pile is gathered: 2 + 0.1 % of the range.
fn pile_width(f: &RawFrame, s: usize) -> usize {
    2 + (f.white - f.black[s]).max(1.0) as usize / 1000
}

/// Per frame and site, the code from which it is clipped, and whether that was detected below
/// the white level. A pile (see [`clip_candidates`]) counts as a clip when another frame piles
/// up at the same code (a clip does not move with the exposure; a bright flat patch does), or
/// when it lies in the top quarter of the range (a lone frame that clips).
pub(crate) fn detect_clips(frames: &[RawFrame]) -> Vec<([f32; 4], [bool; 4])> {
    let candidates: Vec<[Option<f32>; 4]> = frames.par_iter().map(clip_candidates).collect();
    frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut clip = [f.white; 4];
            let mut detected = [false; 4];
            for s in 0..4 {
                let Some(c) = candidates[i][s] else { continue };
                let width = pile_width(f, s) as f32;
                let shared = candidates
                    .iter()
                    .enumerate()
                    .any(|(j, other)| j != i && other[s].is_some_and(|o| (o - c).abs() <= width));
                let high = c - f.black[s] >= 0.75 * (f.white - f.black[s]);
                if shared || high {
                    clip[s] = c;
                    detected[s] = true;
                }
            }
            (clip, detected)
        })
        .collect()
}

/// Merges a RAW bracket on the CFA (see the module docs). `progress(done, total)` is called
/// after each pass.
pub fn merge_raw(
    frames: &[RawFrame],
    opts: &RawMergeOptions,
    progress: hdrkit_core::Progress<'_>,
) -> Result<RawMerged> {
    let bracket = Bracket::new(frames, opts)?;
    let (w, h) = (frames[0].width, frames[0].height);
    let mut radiance = vec![0f32; w * h];
    let mut variance = vec![0f32; w * h];
    let total = opts.passes as u64 + 2;
    // The photon-noise estimate Σv/Σe over the frames below their clip.
    radiance
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(y, out)| first_pass_row(&bracket, y, out));
    progress(1, total);
    let (noise, fitted) = match opts.noise {
        RawNoiseSource::Given(n) => (n, false),
        RawNoiseSource::Fit => (fit_noise(&bracket, &radiance), true),
    };
    progress(2, total);
    let mut next = vec![0f32; w * h];
    for pass in 0..opts.passes.max(1) {
        next.par_chunks_mut(w)
            .zip(variance.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, (out, var))| {
                weighted_row(&bracket, noise, y, &radiance[y * w..(y + 1) * w], out, var)
            });
        std::mem::swap(&mut radiance, &mut next);
        progress(pass as u64 + 3, total);
    }
    let saturated_everywhere = variance.par_iter().filter(|v| v.is_infinite()).count();
    Ok(RawMerged {
        width: w,
        height: h,
        cfa: frames[0].cfa,
        radiance,
        variance,
        info: frames[0].info.clone(),
        report: RawMergeReport {
            frames: bracket.reports,
            noise,
            noise_fitted: fitted,
            saturated_everywhere,
            scale: SCALE.into(),
        },
    })
}

/// The value of a site saturated in every frame: the shortest frame's clip level.
fn saturated_value(b: &Bracket<'_>, s: usize) -> f32 {
    let l = &b.levels[b.shortest];
    ((f64::from(l.clip[s]) - f64::from(l.black[s])) * b.inv_range / l.e) as f32
}

pub(crate) fn first_pass_row(b: &Bracket<'_>, y: usize, out: &mut [f32]) {
    let w = out.len();
    for (x, o) in out.iter_mut().enumerate() {
        let s = Bayer::site(x, y);
        let (mut sv, mut se) = (0f64, 0f64);
        for (f, l) in b.frames.iter().zip(&b.levels) {
            let z = f32::from(f.data[y * w + x]);
            if z < l.clip[s] {
                let v = f64::from(z - l.black[s]) * b.inv_range;
                if v < l.limit[s] {
                    sv += v;
                    se += l.e;
                }
            }
        }
        *o = if se > 0.0 {
            (sv / se) as f32
        } else {
            saturated_value(b, s)
        };
    }
}

fn weighted_row(
    b: &Bracket<'_>,
    noise: RawNoise,
    y: usize,
    estimate: &[f32],
    out: &mut [f32],
    var: &mut [f32],
) {
    let w = out.len();
    let floor = noise.read * noise.read + b.quant;
    // Per frame below its clip at this site: (weight, estimate, the frame's limit in x).
    let mut usable: Vec<(f64, f64, f64)> = Vec::with_capacity(b.frames.len());
    for x in 0..w {
        let s = Bayer::site(x, y);
        let xhat = f64::from(estimate[x]).max(0.0);
        usable.clear();
        let (mut all_w, mut all_wx) = (0f64, 0f64);
        for (f, l) in b.frames.iter().zip(&b.levels) {
            let z = f32::from(f.data[y * w + x]);
            if z >= l.clip[s] {
                continue;
            }
            let v = f64::from(z - l.black[s]) * b.inv_range;
            let wt = l.e * l.e / (noise.shot * xhat * l.e + floor);
            let xi = v / l.e;
            usable.push((wt, xi, l.limit[s] / l.e));
            all_w += wt;
            all_wx += wt * xi;
        }
        // A frame counts where the estimate from the *other* frames predicts it below its
        // limit: judged by an estimate that contains its own noise, a frame would be kept
        // exactly when its noise is low (a bias towards dark values near every clip). Without
        // other frames, its own value decides. If that rules out every frame below its clip,
        // those frames.
        let (mut sw, mut swx) = (0f64, 0f64);
        for &(wt, xi, limit) in &usable {
            let rest = all_w - wt;
            let predicted = if rest > 0.0 * all_w && usable.len() > 1 {
                (all_wx - wt * xi) / rest
            } else {
                xi
            };
            if predicted < limit {
                sw += wt;
                swx += wt * xi;
            }
        }
        if sw == 0.0 {
            (sw, swx) = (all_w, all_wx);
        }
        if sw > 0.0 {
            out[x] = (swx / sw) as f32;
            var[x] = (1.0 / sw) as f32;
        } else {
            out[x] = saturated_value(b, s);
            var[x] = f32::INFINITY;
        }
    }
}

/// Fits `Var(v) = shot·v + read²` to the scatter between consecutive frames (by exposure):
/// at a site both record below their limits, `d = v_j/e_j − v_i/e_i` has
/// `E[d²] = shot·x·(1/e_i + 1/e_j) + (read² + step²/12)·(1/e_i² + 1/e_j²)`. Sites are binned by
/// the radiance estimate per pair, and the two coefficients found by non-negative weighted
/// least squares on the bin means, reweighted twice by the predicted variance of each mean.
pub(crate) fn fit_noise(b: &Bracket<'_>, estimate: &[f32]) -> RawNoise {
    const BINS: usize = 48;
    let mut order: Vec<usize> = (0..b.levels.len()).collect();
    order.sort_by(|&i, &j| b.levels[i].e.total_cmp(&b.levels[j].e));
    let (w, h) = (b.frames[0].width, b.frames[0].height);
    // At most ~250 000 sites per pair: every `step`-th row.
    let step = (w * h / 250_000).max(1);
    // Per bin: [n, Σ d², Σ x·(1/ei + 1/ej)], with f2 = 1/ei² + 1/ej² constant per pair.
    let mut rows: Vec<([f64; 3], f64)> = Vec::new();
    for pair in order.windows(2) {
        let (i, j) = (pair[0], pair[1]);
        let (li, lj) = (&b.levels[i], &b.levels[j]);
        if (lj.e / li.e - 1.0).abs() < 1e-6 {
            continue;
        }
        let max_x = li.limit.iter().fold(0f64, |m, &l| m.max(l)) / li.e;
        let min_x = max_x * 1e-6;
        let bin_of = |x: f64| -> Option<usize> {
            (x > min_x && x < max_x).then(|| {
                (((x / min_x).ln() / (max_x / min_x).ln()) * BINS as f64).min(BINS as f64 - 1.0)
                    as usize
            })
        };
        let (fi, fj) = (&b.frames[i], &b.frames[j]);
        let bins = (0..h)
            .into_par_iter()
            .step_by(step)
            .fold(
                || vec![[0f64; 3]; BINS + 1],
                |mut acc, y| {
                    for x in 0..w {
                        let s = Bayer::site(x, y);
                        let (zi, zj) =
                            (f32::from(fi.data[y * w + x]), f32::from(fj.data[y * w + x]));
                        if zi >= li.clip[s] || zj >= lj.clip[s] {
                            continue;
                        }
                        let vi = f64::from(zi - li.black[s]) * b.inv_range;
                        let vj = f64::from(zj - lj.black[s]) * b.inv_range;
                        let xe = f64::from(estimate[y * w + x]);
                        if xe * lj.e >= lj.limit[s] || xe * li.e >= li.limit[s] {
                            continue;
                        }
                        let d = vj / lj.e - vi / li.e;
                        // Bin 0..BINS by signal; the dark sites (x ≤ min) go to the last slot.
                        let k = bin_of(xe).unwrap_or(BINS);
                        let a = &mut acc[k];
                        a[0] += 1.0;
                        a[1] += d * d;
                        a[2] += xe.max(0.0) * (1.0 / li.e + 1.0 / lj.e);
                    }
                    acc
                },
            )
            .reduce(
                || vec![[0f64; 3]; BINS + 1],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(&b) {
                        for k in 0..3 {
                            x[k] += y[k];
                        }
                    }
                    a
                },
            );
        let f2 = 1.0 / (li.e * li.e) + 1.0 / (lj.e * lj.e);
        for bin in bins.into_iter().filter(|a| a[0] >= 16.0) {
            rows.push((bin, f2));
        }
    }
    if rows.is_empty() {
        return RawNoise {
            shot: 0.0,
            read: 0.0,
        };
    }
    // y = a·f1 + c·f2 on bin means, c = read² + quant.
    let mut weights: Vec<f64> = rows.iter().map(|(a, _)| a[0]).collect();
    let mut coef = (0.0, 0.0);
    for iter in 0..3 {
        coef = nnls2(
            rows.iter()
                .zip(&weights)
                .map(|((a, f2), &wt)| (a[1] / a[0], a[2] / a[0], *f2, wt)),
        );
        if iter < 2 {
            for (wt, (a, f2)) in weights.iter_mut().zip(&rows) {
                let pred = (coef.0 * a[2] / a[0] + coef.1 * f2).max(1e-300);
                // Var of a mean of n squared Gaussians: 2·pred²/n.
                *wt = a[0] / (pred * pred);
            }
        }
    }
    RawNoise {
        shot: coef.0.max(0.0),
        read: (coef.1 - b.quant).max(0.0).sqrt(),
    }
}

/// Non-negative weighted least squares of `y ≈ a·f1 + c·f2` over `(y, f1, f2, weight)` rows.
fn nnls2(rows: impl Iterator<Item = (f64, f64, f64, f64)>) -> (f64, f64) {
    let (mut s11, mut s12, mut s22, mut s1y, mut s2y) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (y, f1, f2, w) in rows {
        s11 += w * f1 * f1;
        s12 += w * f1 * f2;
        s22 += w * f2 * f2;
        s1y += w * f1 * y;
        s2y += w * f2 * y;
    }
    let det = s11 * s22 - s12 * s12;
    if det.abs() > 1e-300 * (s11 * s22).abs().max(1e-300) {
        let a = (s1y * s22 - s2y * s12) / det;
        let c = (s2y * s11 - s1y * s12) / det;
        if a >= 0.0 && c >= 0.0 {
            return (a, c);
        }
    }
    // One coefficient at 0: the better of the two single-term fits.
    let a_only = if s11 > 0.0 { (s1y / s11).max(0.0) } else { 0.0 };
    let c_only = if s22 > 0.0 { (s2y / s22).max(0.0) } else { 0.0 };
    // Residual sums (up to the common Σ w y²): −2·a·s1y + a²·s11.
    let ra = -2.0 * a_only * s1y + a_only * a_only * s11;
    let rc = -2.0 * c_only * s2y + c_only * c_only * s22;
    if ra <= rc {
        (a_only, 0.0)
    } else {
        (0.0, c_only)
    }
}

/// Estimates the bracket's exposures from its pixels (see [`hdrkit_merge::exposures`]): a site
/// is recorded where it is below its clip, and well exposed between 2 % of the range (above the
/// read noise's reach) and 90 % of its clip level. The nominal exposures (the gauge) are the files' relative
/// exposures in seconds: time × ISO gain × aperture area relative to the first frame, i.e. the
/// equivalent time at the first frame's ISO and f-number. [`with_exposures`] puts the estimate
/// into the frames.
pub fn estimate_exposures(
    frames: &[RawFrame],
    opts: &hdrkit_merge::EstimateOptions,
) -> Result<hdrkit_merge::ExposureEstimate> {
    let b = Bracket::new(frames, &RawMergeOptions::default())?;
    let nominal: Vec<f64> = b.reports.iter().map(|r| r.relative_exposure).collect();
    let w = frames[0].width;
    let low_limit: [f64; 4] = std::array::from_fn(|s| {
        b.levels
            .iter()
            .fold(f64::INFINITY, |m, l| m.min(l.limit[s]))
    });
    hdrkit_merge::exposures::estimate_from_samples(
        &nominal,
        frames[0].data.len(),
        |f, k| {
            let (x, y) = (k % w, k / w);
            let s = Bayer::site(x, y);
            let l = &b.levels[f];
            let z = f32::from(frames[f].data[k]);
            let v = f64::from(z - l.black[s]) * b.inv_range;
            (z < l.clip[s] && v > 0.0).then_some(v)
        },
        // The lowest clip of the bracket bounds the range (the frames share their levels).
        |k| (0.02, 0.9 * low_limit[Bayer::site(k % w, k / w)]),
        opts,
    )
    .map_err(|e| RawError::Parameter(e.to_string()))
}

/// The frames with their exposure times replaced by `estimate`'s (the ISO and f-number stay:
/// the estimated time absorbs any error in them).
pub fn with_exposures(frames: &mut [RawFrame], estimate: &hdrkit_merge::ExposureEstimate) {
    for (f, (&t, &nominal)) in frames
        .iter_mut()
        .zip(estimate.estimated_s.iter().zip(&estimate.nominal_s))
    {
        // The relative exposure the merge derives is time × gain × aperture: scale the time
        // by what the pixels say about the whole product.
        if let Some(old) = f.info.exposure_time_s {
            f.info.exposure_time_s = Some(old * t / nominal);
        }
    }
}
