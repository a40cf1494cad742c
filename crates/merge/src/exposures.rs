//! Exposure estimation from the images, for brackets whose recorded times are missing or
//! inaccurate (mechanical shutters, rounded EXIF values, auto-bracketing that does not do what
//! it says) — after Hanji, Mantiuk et al. 2023 (HDRutils): the ratio between two frames'
//! exposures is what the pixels both expose well say it is.
//!
//! For each pair of frames close in the bracket (a the shorter, b the longer), every sample both
//! record unclipped and that lies in the well-exposed range gives a log ratio `ln(b/a)` of the
//! linear values. "Well exposed" is judged from the *other* frame: a sample counts when b says a
//! is above the range's floor (`b ≥ ρ·low`) and a says b is below its ceiling (`a ≤ high/ρ`), ρ
//! the pair's ratio (first estimated from the samples each frame itself records well, so the
//! nominal times, however far off, do not choose the samples). Judged from a frame's own value,
//! the cut would keep exactly the samples whose noise pushed them inside — at 8 bits a bias of
//! several per cent in the ratio. The pair's ratio is the mean of the log ratios within 3 robust
//! standard deviations (1.4826 × the median absolute deviation) of their densest value — moving
//! objects, specular flicker and residual response error fall outside, even where they cover
//! more of the overlap than the static scene. The log
//! exposures then solve the weighted least-squares system of every pair's ratio (each weighted
//! by its sample count over the spread of its ratios), with one gauge: the estimated times keep
//! the geometric mean of the nominal ones (only ratios are observable).

use crate::error::{MergeError, Result};
use hdrkit_core::{Response, StackView};
use rayon::prelude::*;

/// Options of the exposure estimation.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateOptions {
    /// Each frame is paired with the frames up to this many places from it in exposure order.
    /// Default 2 (neighbours and next neighbours: redundancy against a bad pair without the cost
    /// of every pair).
    pub reach: usize,
    /// A pair needs at least this many samples both frames expose well. Default 100.
    pub min_samples: usize,
    /// At most this many samples are read per pair (a regular subsample). Default 200 000.
    pub max_samples: usize,
    /// Samples further than this many robust standard deviations from the pair's median log
    /// ratio are outliers. Default 3.
    pub outlier_sigmas: f64,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        EstimateOptions {
            reach: 2,
            min_samples: 100,
            max_samples: 200_000,
            outlier_sigmas: 3.0,
        }
    }
}

/// The ratio found between two frames.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PairRatio {
    /// The shorter frame (index in the input order).
    pub a: usize,
    /// The longer frame.
    pub b: usize,
    /// Exposure of b over exposure of a, as the pixels say.
    pub ratio: f64,
    /// Samples used (after outliers).
    pub samples: usize,
    /// Samples rejected as outliers.
    pub outliers: usize,
    /// Standard deviation of the samples' log ratios.
    pub spread: f64,
}

/// Estimated exposures.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ExposureEstimate {
    /// The times given (from the files or the command line), seconds.
    pub nominal_s: Vec<f64>,
    /// The times the pixels say, seconds (same geometric mean as the nominal ones).
    pub estimated_s: Vec<f64>,
    /// The pairs measured.
    pub pairs: Vec<PairRatio>,
    /// RMS of the pairs' log-ratio residuals after the solve (natural log units): how well the
    /// pairs agree with one set of exposures.
    pub rms_residual: f64,
}

/// Estimates exposures from `samples` samples of each frame: `sample(frame, k)` is the frame's
/// linear value at sample `k` if it is recorded (positive and not clipped), else `None`;
/// `band(k)` is the well-exposed range `(low, high)` of sample k's channel in the same linear
/// units. `nominal` gives one time per frame (the gauge and the pairing order).
pub fn estimate_from_samples(
    nominal: &[f64],
    samples: usize,
    sample: impl Fn(usize, usize) -> Option<f64> + Sync,
    band: impl Fn(usize) -> (f64, f64) + Sync,
    opts: &EstimateOptions,
) -> Result<ExposureEstimate> {
    let n = nominal.len();
    if n < 2 {
        return Err(MergeError::Parameter(
            "estimating exposures needs at least 2 frames".into(),
        ));
    }
    if let Some(t) = nominal.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
        return Err(MergeError::Parameter(format!(
            "nominal exposure time {t} s is not a positive number"
        )));
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| nominal[i].total_cmp(&nominal[j]));
    let stride = samples.div_ceil(opts.max_samples.max(1)).max(1);
    let mut pairs = Vec::new();
    for (pos, &a) in order.iter().enumerate() {
        for &b in order.iter().skip(pos + 1).take(opts.reach.max(1)) {
            let mut rho = 0.0;
            let mut found = None;
            // A first ratio from the samples each frame itself records well (independent of the
            // nominal times, which may be far off), then twice with the other frame judging.
            for pass in 0..3 {
                let mut logs: Vec<f64> = (0..samples)
                    .into_par_iter()
                    .step_by(stride)
                    .filter_map(|k| {
                        let (va, vb) = (sample(a, k)?, sample(b, k)?);
                        let (low, high) = band(k);
                        let inside = if pass == 0 {
                            va >= low && vb <= high
                        } else {
                            vb >= rho * low && va * rho <= high
                        };
                        inside.then(|| (vb / va).ln())
                    })
                    .filter(|r| r.is_finite())
                    .collect();
                if logs.len() < opts.min_samples {
                    found = None;
                    break;
                }
                found = robust_ratio(&mut logs, a, b, opts.outlier_sigmas);
                match &found {
                    Some(p) => rho = p.ratio,
                    None => break,
                }
            }
            pairs.extend(found);
        }
    }
    let estimated = solve(nominal, &pairs)?;
    let l: Vec<f64> = estimated.iter().map(|t| t.ln()).collect();
    let rms = if pairs.is_empty() {
        0.0
    } else {
        (pairs
            .iter()
            .map(|p| (l[p.b] - l[p.a] - p.ratio.ln()).powi(2))
            .sum::<f64>()
            / pairs.len() as f64)
            .sqrt()
    };
    Ok(ExposureEstimate {
        nominal_s: nominal.to_vec(),
        estimated_s: estimated,
        pairs,
        rms_residual: rms,
    })
}

/// The mean log ratio of the samples within `k` robust standard deviations of their centre:
/// the median, or — where a moving object covers more of the overlap than the static scene, so
/// the median follows it — the densest value of their histogram when that lies further than
/// `k` standard deviations from the median. The standard deviation is 1.4826 × the median
/// absolute deviation about the centre, at least 2 % (codes are discrete: many samples can share
/// one log ratio exactly). Re-centred twice.
fn robust_ratio(logs: &mut [f64], a: usize, b: usize, k: f64) -> Option<PairRatio> {
    const MIN_SIGMA: f64 = 0.02;
    let mad = |logs: &[f64], centre: f64| -> f64 {
        let mut dev: Vec<f64> = logs.iter().map(|r| (r - centre).abs()).collect();
        (1.4826 * select_median(&mut dev)).max(MIN_SIGMA)
    };
    let median = select_median(logs);
    let mode = densest(logs)?;
    let mut centre = if (mode - median).abs() > k * mad(logs, median) {
        mode
    } else {
        median
    };
    let mut sigma = MIN_SIGMA;
    for _ in 0..3 {
        let near: Vec<f64> = logs
            .iter()
            .copied()
            .filter(|r| (r - centre).abs() < 0.5)
            .collect();
        if near.is_empty() {
            return None;
        }
        sigma = mad(&near, centre);
        let (n, sum) = logs
            .iter()
            .filter(|r| (*r - centre).abs() <= k * sigma)
            .fold((0usize, 0f64), |(n, s), r| (n + 1, s + r));
        if n == 0 {
            return None;
        }
        centre = sum / n as f64;
    }
    let (mut n, mut sum2) = (0usize, 0f64);
    for &r in logs.iter() {
        if (r - centre).abs() <= k * sigma {
            n += 1;
            sum2 += (r - centre) * (r - centre);
        }
    }
    Some(PairRatio {
        a,
        b,
        ratio: centre.exp(),
        samples: n,
        outliers: logs.len() - n,
        spread: (sum2 / n.max(1) as f64).sqrt(),
    })
}

/// The centre of the fullest bin of a smoothed histogram of `logs` over their median ± 2.
fn densest(logs: &mut [f64]) -> Option<f64> {
    const BINS: usize = 400;
    if logs.is_empty() {
        return None;
    }
    let median = select_median(logs);
    let (lo, width) = (median - 2.0, 4.0 / BINS as f64);
    let mut hist = [0u32; BINS];
    for &r in logs.iter() {
        let i = ((r - lo) / width).floor();
        if (0.0..BINS as f64).contains(&i) {
            hist[i as usize] += 1;
        }
    }
    // Triangular smoothing over ±2 bins.
    let smooth = |i: usize| -> u32 {
        (i.saturating_sub(2)..(i + 3).min(BINS))
            .map(|j| hist[j] * (3 - i.abs_diff(j) as u32))
            .sum()
    };
    let peak = (0..BINS).max_by_key(|&i| smooth(i))?;
    Some(lo + (peak as f64 + 0.5) * width)
}

fn select_median(v: &mut [f64]) -> f64 {
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Weighted least squares for the log exposures, gauge: the nominal geometric mean.
fn solve(nominal: &[f64], pairs: &[PairRatio]) -> Result<Vec<f64>> {
    let n = nominal.len();
    let mut m = vec![vec![0f64; n]; n];
    let mut rhs = vec![0f64; n];
    let mut connected = vec![false; n];
    for p in pairs {
        // Weight: samples over the variance of one sample's log ratio (floored so a noise-free
        // pair does not swamp the others numerically).
        let w = p.samples as f64 / p.spread.max(1e-4).powi(2);
        let r = p.ratio.ln();
        m[p.a][p.a] += w;
        m[p.b][p.b] += w;
        m[p.a][p.b] -= w;
        m[p.b][p.a] -= w;
        rhs[p.a] -= w * r;
        rhs[p.b] += w * r;
        connected[p.a] = true;
        connected[p.b] = true;
    }
    if let Some(i) = connected.iter().position(|c| !c) {
        return Err(MergeError::Parameter(format!(
            "frame {} ({} s) shares too few well-exposed pixels with its neighbours in the \
             bracket to estimate its exposure",
            i + 1,
            nominal[i]
        )));
    }
    // Every frame must be linked to the first through measured pairs.
    let mut reached = vec![false; n];
    let mut todo = vec![0usize];
    reached[0] = true;
    while let Some(i) = todo.pop() {
        for p in pairs.iter().filter(|p| p.a == i || p.b == i) {
            let j = if p.a == i { p.b } else { p.a };
            if !reached[j] {
                reached[j] = true;
                todo.push(j);
            }
        }
    }
    if let Some(j) = reached.iter().position(|r| !r) {
        return Err(MergeError::Parameter(format!(
            "the bracket splits in two: no frame exposed like frame {} ({} s) shares enough \
             well-exposed pixels with one exposed like frame 1 ({} s) to relate their exposures",
            j + 1,
            nominal[j],
            nominal[0]
        )));
    }
    // Gauge Σ l = Σ ln t_nominal: solve (L + s·11ᵀ) l = rhs + s·S·1, s the mean diagonal (so
    // the gauge row is on the scale of the others).
    let s = (0..n).map(|i| m[i][i]).sum::<f64>() / n as f64;
    let total: f64 = nominal.iter().map(|t| t.ln()).sum();
    let a = nalgebra::DMatrix::from_fn(n, n, |i, j| m[i][j] + s);
    let b = nalgebra::DVector::from_fn(n, |i, _| rhs[i] + s * total);
    let l = a
        .lu()
        .solve(&b)
        .ok_or_else(|| MergeError::Parameter("the exposures' equations are singular".into()))?;
    Ok(l.iter().map(|v| v.exp()).collect())
}

/// Estimates the exposures of a stack of camera codes through its inverse `response`. The
/// well-exposed range of a channel ends at 95 % of the codes (the shoulder, where the response
/// is least certain and the codes clip) and starts at 5 % or where one code step changes `f⁻¹`
/// by at most 5 %, whichever is higher (below, one code is too coarse a measurement: at 8 bits
/// and gamma 2.2 that is code 44). Codes 0 and the top code are not recorded values. The
/// stack's times are the nominal ones.
pub fn estimate_exposures<'s>(
    stack: impl Into<StackView<'s>>,
    response: &Response,
    opts: &EstimateOptions,
) -> Result<ExposureEstimate> {
    let stack = stack.into();
    let r = response
        .resample(stack.bits())?
        .with_channels(stack.channels())?;
    let levels = stack.levels();
    let (lo, hi) = (
        (0.05 * (levels - 1) as f64).ceil() as usize,
        (0.95 * (levels - 1) as f64).floor() as usize,
    );
    let tables = r.tables();
    // Per channel, f⁻¹ at the band's ends.
    let bands: Vec<(f64, f64)> = tables
        .iter()
        .map(|t| {
            let fine = (lo.max(1)..hi)
                .find(|&z| t[z] > 0.0 && (t[z + 1] - t[z - 1]) / (2.0 * t[z]) <= 0.05)
                .unwrap_or(hi);
            (t[fine], t[hi])
        })
        .collect();
    let ch = stack.channels();
    let frames = stack.frames();
    let samples = stack.width() * stack.height() * ch;
    estimate_from_samples(
        &stack.times(),
        samples,
        |f, k| {
            let z = usize::from(frames[f].image.code(k / ch, k % ch));
            let v = tables[k % ch][z];
            (z > 0 && z < levels - 1 && v > 0.0).then_some(v)
        },
        |k| bands[k % ch],
        opts,
    )
}
