//! Noise-optimal merging (Granados et al., CVPR 2010; REFERENCE §2.3), with the noise model fitted
//! to the stack itself.
//!
//! Each exposure j gives an estimate `X_j = f⁻¹(z_j)/t_j` of the radiance x. Its variance is
//! `Var(X_j) = σ²(x·t_j, z_j) / t_j²` with, in the response's units of relative exposure v,
//!
//! `σ²(v, z) = shot·v + read² + q(z)`, `q(z) = (f⁻¹'(z))² / 12` (quantisation of one code step),
//!
//! i.e. photon shot noise, signal-independent read noise and the code step as seen through the
//! response. The minimum-variance unbiased combination weights each estimate by `1/Var(X_j)`:
//! `x̂ = Σ w_j X_j / Σ w_j`, `Var(x̂) = 1/Σ w_j`. The weights depend on the unknown x, so the merge
//! starts from Debevec's estimate and refines it (`passes`). Without a given model, `shot` and
//! `read` are fitted to the scatter of the exposures around that first estimate.
//! Limits: photon noise only gives `w_j ∝ t_j / x`, Robertson's `t²` weighting is the read-noise
//! limit; black and clipped codes never count (see [`crate::MergeReport`] for those pixels).

use crate::debevec::{check_masks, merge_debevec_masked, MergeParams, MergeReport};
use crate::error::Result;
use crate::fallback::Fallback;
use crate::lut::{row, Code, RowRef};
use hdrkit_core::{ExposureStack, Image, Radiance, Response, Weight};
use rayon::prelude::*;

/// Noise of one exposure, in the response's units v of relative exposure (f⁻¹(mid code) = 1):
/// `Var(v) = shot·v + read²`, quantisation added from the response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseModel {
    /// Shot-noise factor: variance per unit of v (1 / electrons per unit of v).
    pub shot: f64,
    /// Read-noise standard deviation, in units of v.
    pub read: f64,
}

/// Where the noise model comes from.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum NoiseSource {
    /// Fitted to the stack: the scatter of every exposure around a first merged estimate, binned by
    /// signal level, with `shot` and `read²` found by non-negative least squares.
    #[default]
    Fit,
    /// A known model (from a sensor's datasheet or a photon-transfer measurement).
    Given(NoiseModel),
}

/// Parameters of [`merge_noise_optimal`].
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseMergeParams {
    /// The noise model. Default: fitted to the stack.
    pub noise: NoiseSource,
    /// Refinement passes after the initial Debevec estimate (the weights depend on the estimate).
    /// Default 2; Granados et al. report convergence within a few.
    pub passes: usize,
}

impl Default for NoiseMergeParams {
    fn default() -> Self {
        NoiseMergeParams {
            noise: NoiseSource::Fit,
            passes: 2,
        }
    }
}

/// Result of [`merge_noise_optimal`].
#[derive(Clone, Debug)]
pub struct NoiseMerge {
    /// The radiance map.
    pub radiance: Radiance,
    /// Per value, the variance of the estimate, `1/Σ w_j`, in radiance units squared; +∞ where
    /// no exposure was usable (the values there are the bounds of [`MergeReport`]'s policy).
    pub variance: Radiance,
    /// Clipping counts.
    pub report: MergeReport,
    /// The noise model used (fitted or given).
    pub model: NoiseModel,
}

/// Per-channel tables over the codes.
struct NoiseTables {
    levels: usize,
    lin: Vec<Vec<f32>>,
    /// Quantisation variance of each code through the response; negative = unusable code.
    quant: Vec<Vec<f32>>,
}

impl NoiseTables {
    fn new(stack: &ExposureStack, response: &Response) -> Result<Self> {
        let r = response
            .resample(stack.bits())?
            .with_channels(stack.channels())?;
        let levels = stack.levels();
        let mut lin = Vec::new();
        let mut quant = Vec::new();
        for t in r.tables() {
            lin.push(t.iter().map(|&v| v as f32).collect());
            quant.push(
                (0..levels)
                    .map(|z| {
                        if z == 0 || z == levels - 1 || t[z] <= 0.0 {
                            -1.0
                        } else {
                            let slope = 0.5 * (t[z + 1] - t[z - 1]);
                            (slope * slope / 12.0) as f32
                        }
                    })
                    .collect(),
            );
        }
        Ok(NoiseTables { levels, lin, quant })
    }
}

/// Merges `stack` with inverse-variance weights; `masks` as for [`crate::merge_debevec_masked`].
pub fn merge_noise_optimal(
    stack: &ExposureStack,
    response: &Response,
    params: &NoiseMergeParams,
    masks: Option<&[Image<u8>]>,
    progress: hdrkit_core::Progress<'_>,
) -> Result<NoiseMerge> {
    check_masks(stack, masks)?;
    let tables = NoiseTables::new(stack, response)?;
    let first = MergeParams {
        weight: Weight::Hat,
        shared_weight: false,
    };
    let (mut estimate, report) =
        merge_debevec_masked(stack, response, &first, masks, &hdrkit_core::no_progress)?;
    let model = match params.noise {
        NoiseSource::Given(m) => m,
        NoiseSource::Fit => fit_noise_model(stack, &tables, &estimate, masks),
    };
    let mut variance = Image::<f32>::new(stack.width(), stack.height(), stack.channels());
    let passes = params.passes.max(1);
    for pass in 0..passes {
        let (next, var, rep) = weighted_pass(stack, &tables, &estimate, model, masks);
        estimate = next;
        variance = var;
        debug_assert_eq!(rep.pixels, report.pixels);
        progress((pass + 1) as u64, passes as u64);
    }
    Ok(NoiseMerge {
        radiance: estimate,
        variance,
        report,
        model,
    })
}

/// One refinement: weights from the noise model at the current estimate.
fn weighted_pass(
    stack: &ExposureStack,
    t: &NoiseTables,
    estimate: &Radiance,
    model: NoiseModel,
    masks: Option<&[Image<u8>]>,
) -> (Radiance, Radiance, MergeReport) {
    let (w, ch) = (stack.width(), stack.channels());
    let row_len = w * ch;
    let times: Vec<f32> = stack.times().iter().map(|&t| t as f32).collect();
    let (shot, read2) = (model.shot as f32, (model.read * model.read) as f32);
    let fallback = Fallback::new(stack, &t.lin);
    let mut out = Image::<f32>::new(w, stack.height(), ch);
    let mut var = Image::<f32>::new(w, stack.height(), ch);
    let counts = out
        .data_mut()
        .par_chunks_mut(row_len)
        .zip(var.data_mut().par_chunks_mut(row_len))
        .enumerate()
        .map_init(
            || vec![[0f32; 2]; row_len],
            |acc, (y, (out_row, var_row))| {
                acc.fill([0.0, 0.0]);
                let est = estimate.row(y);
                for (j, frame) in stack.frames().iter().enumerate() {
                    let mask = masks.map(|m| m[j].row(y));
                    let args = (est, times[j], shot, read2, mask);
                    match row(&frame.image, y) {
                        RowRef::U8(r) => accumulate(r, ch, t, args, acc),
                        RowRef::U16(r) => accumulate(r, ch, t, args, acc),
                    }
                }
                for ((o, v), &[n, d]) in out_row.iter_mut().zip(var_row.iter_mut()).zip(acc.iter())
                {
                    *o = n / d.max(f32::MIN_POSITIVE);
                    *v = if d > 0.0 { 1.0 / d } else { f32::INFINITY };
                }
                fallback.apply(out_row, |k| acc[k][1] > 0.0, ch, y)
            },
        )
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let report = MergeReport {
        pixels: w * stack.height(),
        clipped_high: counts.0,
        clipped_low: counts.1,
    };
    (out, var, report)
}

type PassArgs<'a> = (&'a [f32], f32, f32, f32, Option<&'a [u8]>);

/// Adds one frame's row: `acc += [w·X, w]` with `w = t²/σ²(x̂·t, z)` and `X = f⁻¹(z)/t`.
fn accumulate<T: Code>(
    codes: &[T],
    ch: usize,
    t: &NoiseTables,
    args: PassArgs<'_>,
    acc: &mut [[f32; 2]],
) {
    let (est, time, shot, read2, mask) = args;
    for (k, ((&z, a), &x)) in codes.iter().zip(acc.iter_mut()).zip(est).enumerate() {
        let c = k % ch;
        let z = z.index();
        let q = t.quant[c][z];
        if q < 0.0 || mask.is_some_and(|m| m[k / ch] == 0) {
            continue;
        }
        let v = t.lin[c][z];
        // A tiny relative floor keeps noise-free (synthetic) data finite.
        let var = (shot * (x * time).max(0.0) + read2 + q).max(1e-12 * v * v + f32::MIN_POSITIVE);
        let wgt = time * time / var;
        a[0] += wgt * (v / time);
        a[1] += wgt;
    }
}

/// Fits `shot` and `read²` to the scatter of the usable samples around `estimate`: squared
/// residuals binned by predicted signal (log-spaced bins), a robust variance per bin (the median of
/// the squared residuals over that of a χ²₁ variable), the quantisation part removed, then
/// non-negative least squares of `var = shot·v + read²` weighted by the bin counts.
fn fit_noise_model(
    stack: &ExposureStack,
    t: &NoiseTables,
    estimate: &Radiance,
    masks: Option<&[Image<u8>]>,
) -> NoiseModel {
    const BINS: usize = 40;
    let (w, h, ch) = (stack.width(), stack.height(), stack.channels());
    // About 300 000 values in all (over every frame and channel) pin the two parameters.
    let step = ((w * h * ch * stack.len()) as f64 / 300_000.0)
        .sqrt()
        .ceil()
        .max(1.0) as usize;
    let mut samples: Vec<(f64, f64, f64)> = Vec::new(); // (predicted v, squared residual, quant)
    for (j, f) in stack.frames().iter().enumerate() {
        let time = stack.frames()[j].time;
        for y in (0..h).step_by(step) {
            for x in (0..w).step_by(step) {
                let p = y * w + x;
                if masks.is_some_and(|m| m[j].data()[p] == 0) {
                    continue;
                }
                for c in 0..ch {
                    let z = f.image.code(p, c) as usize;
                    let q = t.quant[c][z];
                    let pred = estimate.data()[p * ch + c] as f64 * time;
                    if q < 0.0
                        || pred.is_nan()
                        || pred <= 0.0
                        || z < t.levels / 50
                        || z > t.levels - t.levels / 50
                    {
                        continue;
                    }
                    let r = t.lin[c][z] as f64 - pred;
                    samples.push((pred, r * r, q as f64));
                }
            }
        }
    }
    if samples.len() < 100 {
        return NoiseModel {
            shot: 0.0,
            read: 0.0,
        };
    }
    let (lo, hi) = samples.iter().fold((f64::INFINITY, 0.0f64), |(l, h), s| {
        (l.min(s.0), h.max(s.0))
    });
    let span = (hi / lo).ln().max(1e-9);
    let mut bins: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); BINS];
    for s in samples {
        let b = (((s.0 / lo).ln() / span) * BINS as f64)
            .floor()
            .clamp(0.0, (BINS - 1) as f64) as usize;
        bins[b].push(s);
    }
    // (v, variance, count) per populated bin.
    let mut pts = Vec::new();
    for b in bins.iter_mut().filter(|b| b.len() >= 20) {
        b.sort_by(|a, c| a.1.total_cmp(&c.1));
        let med = b[b.len() / 2].1 / 0.4549;
        let v = b.iter().map(|s| s.0).sum::<f64>() / b.len() as f64;
        let q = b.iter().map(|s| s.2).sum::<f64>() / b.len() as f64;
        pts.push((v, (med - q).max(0.0), b.len() as f64));
    }
    let fit = |use_shot: bool, use_read: bool| -> (f64, f64) {
        // Weighted least squares of var = a·v + b on the chosen terms.
        let (mut svv, mut sv, mut s1, mut syv, mut sy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(v, y, n) in &pts {
            // Relative weighting: each bin's variance is known to a relative precision.
            let wgt = n / (y.max(1e-30) * y.max(1e-30));
            svv += wgt * v * v;
            sv += wgt * v;
            s1 += wgt;
            syv += wgt * y * v;
            sy += wgt * y;
        }
        match (use_shot, use_read) {
            (true, true) => {
                let det = svv * s1 - sv * sv;
                if det.abs() < 1e-300 {
                    return (0.0, 0.0);
                }
                ((syv * s1 - sy * sv) / det, (svv * sy - sv * syv) / det)
            }
            (true, false) => (if svv > 0.0 { syv / svv } else { 0.0 }, 0.0),
            _ => (0.0, if s1 > 0.0 { sy / s1 } else { 0.0 }),
        }
    };
    let (mut a, mut b) = fit(true, true);
    if a < 0.0 {
        (a, b) = fit(false, true);
    } else if b < 0.0 {
        (a, b) = fit(true, false);
    }
    NoiseModel {
        shot: a.max(0.0),
        read: b.max(0.0).sqrt(),
    }
}
