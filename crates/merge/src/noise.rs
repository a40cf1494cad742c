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
use crate::lut::{row, RowRef};
use crate::noise_kernel::{accumulate, channel_taper, Entry, FrameRow, Gathered, Sums};
use hdrkit_core::{Image, Radiance, Response, StackView, Weight};
use rayon::prelude::*;

/// Noise of one exposure, in the response's units v of relative exposure (f⁻¹(mid code) = 1):
/// `Var(v) = shot·v + read² + model_error²·v²`, quantisation added from the response.
///
/// The last term is what a physical sensor model leaves out on real cameras: the response's own
/// error (worst in the toe and shoulder, where few samples fix it), in-camera tone and colour
/// processing, JPEG compression. It grows with the signal like a gain error, so without it the
/// merge trusts the brightest unclipped codes far more than their real accuracy warrants.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct NoiseModel {
    /// Shot-noise factor: variance per unit of v (1 / electrons per unit of v).
    pub shot: f64,
    /// Read-noise standard deviation, in units of v.
    pub read: f64,
    /// Relative standard deviation ε of the model error (0 for an ideal sensor).
    pub model_error: f64,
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
    /// f⁻¹ per channel and code (what [`Fallback`] reads).
    lin: Vec<Vec<f32>>,
    /// `[f⁻¹, quantisation variance, taper]` per channel and code, side by side (one lookup
    /// per value). The quantisation variance is negative and the taper 0 for an unusable code;
    /// the taper is 1 inside the code range, falling smoothly to 0 towards the clipped top code
    /// and towards the lowest code with a positive f⁻¹.
    entry: Vec<Vec<Entry>>,
}

/// Width of the weight taper at each end of the code range, as a fraction of the range: about
/// 13 codes at 8 bits. Without it a frame's weight drops from its largest value to 0 from one
/// code to the next where it clips, and neighbouring pixels whose estimates come from different
/// frames (each with its own response and processing error) show as speckle and bands along the
/// clip contour; the taper blends the frames over a few codes instead (the estimate stays
/// unbiased: every frame's estimate is, only their mix changes).
pub const TAPER: f64 = 0.05;

/// Smooth step 0 → 1 over `u ∈ [0, 1]` (C¹, zero slope at both ends).
fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

impl NoiseTables {
    fn new(stack: &StackView<'_>, response: &Response) -> Result<Self> {
        response.check_increasing()?;
        let r = response
            .resample(stack.bits())?
            .with_channels(stack.channels())?;
        let levels = stack.levels();
        let mut lin: Vec<Vec<f32>> = Vec::new();
        let mut quant: Vec<Vec<f32>> = Vec::new();
        let mut taper: Vec<Vec<f32>> = Vec::new();
        let width = TAPER * (levels - 1) as f64;
        for t in r.tables() {
            let first = t.iter().position(|&v| v > 0.0).unwrap_or(levels - 1) as f64;
            let top = (levels - 1) as f64;
            taper.push(
                (0..levels)
                    .map(|z| {
                        let z = z as f64;
                        (smoothstep((z - first) / width) * smoothstep((top - z) / width)) as f32
                    })
                    .collect(),
            );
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
        let entry = (0..lin.len())
            .map(|c| {
                (0..levels)
                    .map(|z| {
                        let usable = quant[c][z] >= 0.0;
                        [
                            lin[c][z],
                            quant[c][z],
                            if usable { taper[c][z] } else { 0.0 },
                        ]
                    })
                    .collect()
            })
            .collect();
        Ok(NoiseTables { levels, entry, lin })
    }
}

/// Merges `stack` with inverse-variance weights; `masks` as for [`crate::merge_debevec_masked`].
pub fn merge_noise_optimal<'s>(
    stack: impl Into<StackView<'s>>,
    response: &Response,
    params: &NoiseMergeParams,
    masks: Option<&[Image<u8>]>,
    progress: hdrkit_core::Progress<'_>,
) -> Result<NoiseMerge> {
    let stack = &stack.into();
    let Start {
        tables,
        mut estimate,
        report,
        model,
    } = start(stack, response, params, masks)?;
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

/// What every noise-optimal merge starts from.
struct Start {
    tables: NoiseTables,
    /// Debevec's hat-weighted estimate.
    estimate: Radiance,
    report: MergeReport,
    model: NoiseModel,
}

fn start(
    stack: &StackView<'_>,
    response: &Response,
    params: &NoiseMergeParams,
    masks: Option<&[Image<u8>]>,
) -> Result<Start> {
    check_masks(stack, masks)?;
    let tables = NoiseTables::new(stack, response)?;
    let first = MergeParams {
        weight: Weight::Hat,
        shared_weight: false,
    };
    let (estimate, report) =
        merge_debevec_masked(stack, response, &first, masks, &hdrkit_core::no_progress)?;
    let model = match params.noise {
        NoiseSource::Given(m) => m,
        NoiseSource::Fit => {
            // A first sensor model from the scatter around the first estimate, then refitted
            // twice to leave-one-out residuals (each refit re-weights at the sampled values).
            let mut m = fit_noise_model(stack, &tables, &estimate, masks);
            for _ in 0..2 {
                m = fit_loo(stack, &tables, &estimate, m, masks);
            }
            m
        }
    };
    Ok(Start {
        tables,
        estimate,
        report,
        model,
    })
}

/// Leave-one-out estimates for exposure prediction: for each frame k of `held`, the
/// noise-optimal estimate of the radiance from every frame but k, as [`merge_noise_optimal`]
/// would merge `stack` without k — except that the noise model is fitted (or given) once for the
/// whole stack and the weights of the last pass are evaluated at the all-frames estimate, so all
/// of them cost about one merge. Values that no other frame sees usably take the merge's bound
/// from the other frames (see [`MergeReport`]). Also returns the noise model.
pub fn leave_one_out<'s>(
    stack: impl Into<StackView<'s>>,
    response: &Response,
    params: &NoiseMergeParams,
    held: &[usize],
) -> Result<(NoiseModel, Vec<Radiance>)> {
    let stack = &stack.into();
    if let Some(&k) = held.iter().find(|&&k| k >= stack.len()) {
        return Err(hdrkit_core::CoreError::Stack(format!(
            "held-out frame {k} is not in a stack of {} frames",
            stack.len()
        ))
        .into());
    }
    let Start {
        tables,
        mut estimate,
        model,
        ..
    } = start(stack, response, params, None)?;
    for _ in 1..params.passes.max(1) {
        estimate = weighted_pass(stack, &tables, &estimate, model, None).0;
    }
    let (w, h, ch) = (stack.width(), stack.height(), stack.channels());
    let row_len = w * ch;
    let times: Vec<f32> = stack.times().iter().map(|&t| t as f32).collect();
    let noise = model_terms(model);
    let fallbacks: Vec<Fallback> = held
        .iter()
        .map(|&k| Fallback::excluding(stack, &tables.lin, k))
        .collect();
    let mut outs: Vec<Radiance> = held.iter().map(|_| Image::new(w, h, ch)).collect();
    // Row by row: the sums over every frame, each held-out frame's share kept aside, then
    // (Σ − share) per held-out frame.
    let mut rows: Vec<Vec<&mut [f32]>> = (0..h).map(|_| Vec::new()).collect();
    for out in &mut outs {
        for (y, r) in out.data_mut().chunks_mut(row_len).enumerate() {
            rows[y].push(r);
        }
    }
    rows.into_par_iter().enumerate().for_each_init(
        || {
            (
                Sums::new(row_len),
                Sums::new(row_len),
                vec![Sums::new(row_len); held.len()],
                Gathered::new(row_len),
            )
        },
        |(total, frame_sums, shares, scratch), (y, mut out_rows)| {
            total.clear();
            let est = estimate.row(y);
            for (j, frame) in stack.frames().iter().enumerate() {
                frame_sums.clear();
                add_frame(
                    &frame.image,
                    y,
                    (est, times[j], noise, None),
                    ch,
                    &tables,
                    scratch,
                    frame_sums,
                );
                total.add(frame_sums);
                if let Some(i) = held.iter().position(|&k| k == j) {
                    shares[i].copy_from(frame_sums);
                }
            }
            for ((out_row, share), fallback) in
                out_rows.iter_mut().zip(shares.iter()).zip(&fallbacks)
            {
                let rest = |k: usize| total.den[k] - share.den[k];
                for (k, o) in out_row.iter_mut().enumerate() {
                    *o = (total.num[k] - share.num[k]) / rest(k).max(f32::MIN_POSITIVE);
                }
                fallback.apply(out_row, |k| rest(k) > 0.0, ch, y);
            }
        },
    );
    Ok((model, outs))
}

/// `[shot, read², ε²]` of `model` for the kernels.
fn model_terms(model: NoiseModel) -> [f32; 3] {
    [
        model.shot as f32,
        (model.read * model.read) as f32,
        (model.model_error * model.model_error) as f32,
    ]
}

/// One refinement: weights from the noise model at the current estimate.
fn weighted_pass(
    stack: &StackView<'_>,
    t: &NoiseTables,
    estimate: &Radiance,
    model: NoiseModel,
    masks: Option<&[Image<u8>]>,
) -> (Radiance, Radiance, MergeReport) {
    let (w, ch) = (stack.width(), stack.channels());
    let row_len = w * ch;
    let times: Vec<f32> = stack.times().iter().map(|&t| t as f32).collect();
    let noise = model_terms(model);
    let fallback = Fallback::new(stack, &t.lin);
    let mut out = Image::<f32>::new(w, stack.height(), ch);
    let mut var = Image::<f32>::new(w, stack.height(), ch);
    let counts = out
        .data_mut()
        .par_chunks_mut(row_len)
        .zip(var.data_mut().par_chunks_mut(row_len))
        .enumerate()
        .map_init(
            || (Sums::new(row_len), Gathered::new(row_len)),
            |(sums, scratch), (y, (out_row, var_row))| {
                sums.clear();
                let est = estimate.row(y);
                for (j, frame) in stack.frames().iter().enumerate() {
                    let mask = masks.map(|m| m[j].row(y));
                    add_frame(
                        &frame.image,
                        y,
                        (est, times[j], noise, mask),
                        ch,
                        t,
                        scratch,
                        sums,
                    );
                }
                for (k, (o, v)) in out_row.iter_mut().zip(var_row.iter_mut()).enumerate() {
                    let (n, d, c) = (sums.num[k], sums.den[k], sums.tden[k]);
                    *o = n / d.max(f32::MIN_POSITIVE);
                    *v = if d > 0.0 { c / (d * d) } else { f32::INFINITY };
                }
                fallback.apply(out_row, |k| sums.den[k] > 0.0, ch, y)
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

/// One frame's row `y` (estimate, time, noise terms, mask) added to `sums`: `+= [w·X, w, τ·w]`
/// with `w = τ(z)·t²/σ²(x̂·t, z)`, `X = f⁻¹(z)/t` and the taper τ; the estimate is `Σ w X / Σ w`
/// and its variance `Σ τ w / (Σ w)²` (`Σ w² Var(X)` with `Var(X) = σ²/t²`).
fn add_frame(
    image: &hdrkit_core::CodeView<'_>,
    y: usize,
    (estimate, time, noise, mask): (&[f32], f32, [f32; 3], Option<&[u8]>),
    ch: usize,
    t: &NoiseTables,
    scratch: &mut Gathered,
    sums: &mut Sums,
) {
    fn frame<'a, T>(
        codes: &'a [T],
        (estimate, time, noise, mask): (&'a [f32], f32, [f32; 3], Option<&'a [u8]>),
    ) -> FrameRow<'a, T> {
        FrameRow {
            codes,
            estimate,
            time,
            noise,
            mask,
        }
    }
    let inputs = (estimate, time, noise, mask);
    match row(image, y) {
        RowRef::U8(codes) => accumulate(&frame(codes, inputs), ch, &t.entry, scratch, sums),
        RowRef::U16(codes) => accumulate(&frame(codes, inputs), ch, &t.entry, scratch, sums),
    }
}

/// Fits `shot` and `read²` to the scatter of the usable samples around `estimate`: squared
/// residuals binned by predicted signal (log-spaced bins), a robust variance per bin (the median of
/// the squared residuals over that of a χ²₁ variable), the quantisation part removed, then
/// non-negative least squares of `var = shot·v + read²` weighted by the bin counts.
fn fit_noise_model(
    stack: &StackView<'_>,
    t: &NoiseTables,
    estimate: &Radiance,
    masks: Option<&[Image<u8>]>,
) -> NoiseModel {
    let (w, h, ch) = (stack.width(), stack.height(), stack.channels());
    // About 100 000 values in all (over every frame and channel) pin the two parameters of this
    // first guess ([`fit_loo`] refines it).
    let step = ((w * h * ch * stack.len()) as f64 / 100_000.0)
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
                    let q = t.entry[c][z][1];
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
            model_error: 0.0,
        };
    }
    // Weighted least squares of var = a·v + b (non-negative). The model-error term is not
    // fitted here: residuals against a first estimate carry that estimate's own error, which also
    // grows like v², so it is fitted afterwards with leave-one-out residuals ([`fit_loo`]).
    let rows: Vec<([f64; 3], f64, f64)> = binned_variances(samples)
        .into_iter()
        .map(|b| ([b.signal, 1.0, 0.0], b.excess, b.weight))
        .collect();
    let [a, b, _] = nnls3(&rows, 2);
    NoiseModel {
        shot: a,
        read: b.sqrt(),
        model_error: 0.0,
    }
}

/// One signal bin of [`binned_variances`].
struct Bin {
    /// Mean predicted signal.
    signal: f64,
    /// Robust variance of the residuals less the mean known part (≥ 0).
    excess: f64,
    /// Least-squares weight: the count over the squared variance (a bin's variance is known to a
    /// relative precision).
    weight: f64,
}

/// Bins `(signal, squared residual, known variance)` samples by signal (40 log-spaced bins) and
/// gives, per bin with at least 20 samples, the robust variance (the median squared residual over
/// that of a χ²₁ variable, so outliers do not count) less the bin's mean known variance.
fn binned_variances(samples: Vec<(f64, f64, f64)>) -> Vec<Bin> {
    const BINS: usize = 40;
    const CHI2_MEDIAN: f64 = 0.4549;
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
    bins.iter_mut()
        .filter(|b| b.len() >= 20)
        .map(|b| {
            let mid = b.len() / 2;
            let med = b
                .select_nth_unstable_by(mid, |a, c| a.1.total_cmp(&c.1))
                .1
                 .1
                / CHI2_MEDIAN;
            let k = b.len() as f64;
            let signal = b.iter().map(|s| s.0).sum::<f64>() / k;
            let known = b.iter().map(|s| s.2).sum::<f64>() / k;
            Bin {
                signal,
                excess: (med - known).max(0.0),
                weight: k / (med * med).max(1e-60),
            }
        })
        .collect()
}

/// Non-negative weighted least squares of `y ≈ Σ_k c_k·x_k` over the first `terms` (≤ 3)
/// regressors of `rows` (`(x, y, weight)`): every subset of the terms is solved and the best fit
/// with non-negative coefficients wins (exact for so few terms).
fn nnls3(rows: &[([f64; 3], f64, f64)], terms: usize) -> [f64; 3] {
    let mut best: Option<([f64; 3], f64)> = None;
    for mask in 1u32..(1 << terms) {
        let idx: Vec<usize> = (0..terms).filter(|k| mask & (1 << k) != 0).collect();
        let m = idx.len();
        let mut ata = [[0.0f64; 3]; 3];
        let mut atb = [0.0f64; 3];
        for (x, y, w) in rows {
            for i in 0..m {
                atb[i] += w * x[idx[i]] * y;
                for j in 0..m {
                    ata[i][j] += w * x[idx[i]] * x[idx[j]];
                }
            }
        }
        let Some(sol) = solve_small(&ata, &atb, m) else {
            continue;
        };
        if sol[..m].iter().any(|&c| c < 0.0) {
            continue;
        }
        let mut coef = [0.0f64; 3];
        for i in 0..m {
            coef[idx[i]] = sol[i];
        }
        let cost: f64 = rows
            .iter()
            .map(|(x, y, w)| {
                let r = coef[0] * x[0] + coef[1] * x[1] + coef[2] * x[2] - y;
                w * r * r
            })
            .sum();
        if best.is_none_or(|b| cost < b.1) {
            best = Some((coef, cost));
        }
    }
    best.map_or([0.0; 3], |b| b.0)
}

/// Refits the whole noise model — shot, read and the model error ε — to leave-one-out residuals:
/// for a subsample of values and every frame j that sees one usably, the frame's code is compared
/// with what the *other* frames predict for it (their weighted average under `model`, with the
/// weights refined twice from `estimate` at that value, as the merge's passes would):
/// `r = v_j − p`, `p = t_j·x̂₋ⱼ`. Its variance is the frame's own
/// `shot·p + read² + ε²·p² + q(z)` plus the prediction's `t_j²·Var(x̂₋ⱼ)`, which `model` gives.
/// Residuals are binned by p (log-spaced), each bin's variance taken robustly (the median of r²
/// over that of a χ²₁ variable), the prediction and quantisation parts removed, and
/// `shot·p + read² + ε²·p²` fitted by non-negative least squares.
///
/// Unlike residuals against a merged estimate that includes the frame itself, these are not
/// shrunk by the frame's own weight, and the estimate's error is accounted for instead of being
/// mistaken for sensor noise; so the variance map is calibrated (docs/RESULTS.md: coverage).
fn fit_loo(
    stack: &StackView<'_>,
    t: &NoiseTables,
    estimate: &Radiance,
    model: NoiseModel,
    masks: Option<&[Image<u8>]>,
) -> NoiseModel {
    let (w, h, ch) = (stack.width(), stack.height(), stack.channels());
    let n = stack.len();
    // About 100 000 residuals (values × frames): each of the ~40 bins gets thousands.
    let step = ((w * h * ch * n) as f64 / 100_000.0).sqrt().ceil().max(1.0) as usize;
    let (shot, read2, eps2) = (
        model.shot,
        model.read * model.read,
        model.model_error * model.model_error,
    );
    // (p, r², known variance: prediction + quantisation) per sample.
    let mut samples: Vec<(f64, f64, f64)> = Vec::new();
    let mut per_frame: Vec<(f64, f64, f64, f64, f64)> = Vec::with_capacity(n); // (w, X, τ, t, q)
    for y in (0..h).step_by(step) {
        for x in (0..w).step_by(step) {
            let p = y * w + x;
            for c in 0..ch {
                let mut xh = estimate.data()[p * ch + c] as f64;
                if !(xh.is_finite() && xh > 0.0) {
                    continue;
                }
                let (mut sa, mut sb, mut sc) = (0.0, 0.0, 0.0);
                for pass in 0..3 {
                    per_frame.clear();
                    (sa, sb, sc) = (0.0, 0.0, 0.0);
                    for (j, f) in stack.frames().iter().enumerate() {
                        if masks.is_some_and(|m| m[j].data()[p] == 0) {
                            continue;
                        }
                        let z = f.image.code(p, c) as usize;
                        let shared = (0..ch)
                            .map(|k| t.entry[k][f.image.code(p, k) as usize][2])
                            .fold(1.0f32, f32::min);
                        let [_, q, own] = t.entry[c][z];
                        let (q, tau) = (q as f64, channel_taper(shared, own) as f64);
                        if q < 0.0 || tau <= 0.0 {
                            continue;
                        }
                        let time = f.time;
                        let v = t.lin[c][z] as f64;
                        let pr = xh * time;
                        let var = (shot * pr + read2 + eps2 * pr * pr + q)
                            .max(1e-12 * v * v + f64::MIN_POSITIVE);
                        let wt = tau * time * time / var;
                        sa += wt * v / time;
                        sb += wt;
                        sc += tau * wt;
                        per_frame.push((wt, v / time, tau, time, q));
                    }
                    if sb <= 0.0 {
                        break;
                    }
                    if pass < 2 {
                        xh = sa / sb;
                    }
                }
                if per_frame.len() < 2 || !(xh.is_finite() && xh > 0.0) {
                    continue;
                }
                for &(wt, xj, tau, time, q) in &per_frame {
                    let (a1, b1, c1) = (sa - wt * xj, sb - wt, sc - tau * wt);
                    // Only fully weighted codes (inside the taper) and a real prediction.
                    if b1 <= 1e-9 * sb || tau < 1.0 {
                        continue;
                    }
                    let pred = a1 / b1 * time;
                    let r = xj * time - pred;
                    let known = time * time * c1 / (b1 * b1) + q;
                    if pred > 0.0 {
                        samples.push((pred, r * r, known));
                    }
                }
            }
        }
    }
    if samples.len() < 100 {
        return model;
    }
    let rows: Vec<([f64; 3], f64, f64)> = binned_variances(samples)
        .into_iter()
        .map(|b| ([b.signal, 1.0, b.signal * b.signal], b.excess, b.weight))
        .collect();
    if rows.len() < 2 {
        return model;
    }
    let [a, b, c] = nnls3(&rows, 3);
    NoiseModel {
        shot: a,
        read: b.sqrt(),
        model_error: c.sqrt(),
    }
}

/// Solves the leading `m × m` block of `a·x = b` (m ≤ 3) by Gaussian elimination with partial
/// pivoting; `None` when it is singular.
fn solve_small(a: &[[f64; 3]; 3], b: &[f64; 3], m: usize) -> Option<[f64; 3]> {
    let mut a = *a;
    let mut b = *b;
    let scale = (0..m).map(|i| a[i][i].abs()).fold(0.0f64, f64::max);
    for col in 0..m {
        let piv = (col..m).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() <= 1e-12 * scale || a[piv][col] == 0.0 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let pivot_row = a[col];
        for r in col + 1..m {
            let f = a[r][col] / pivot_row[col];
            for (x, p) in a[r][col..m].iter_mut().zip(&pivot_row[col..m]) {
                *x -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0f64; 3];
    for i in (0..m).rev() {
        let s: f64 = (i + 1..m).map(|k| a[i][k] * x[k]).sum();
        x[i] = (b[i] - s) / a[i][i];
    }
    Some(x)
}
