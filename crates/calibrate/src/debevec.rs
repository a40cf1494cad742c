//! Debevec & Malik (SIGGRAPH 1997) response recovery — seed 002 §3.1, REFERENCE §1.1.
//!
//! Unknowns: `g(z) = ln f⁻¹(z)` for every code level and `ln E_i` for every sample pixel. The
//! objective
//!
//! `Σ_i Σ_j [w(Z_ij)(g(Z_ij) − ln E_i − ln t_j)]² + λ Σ_z [w(z) g''(z)]²`, gauge `g(mid) = 0`,
//!
//! is solved in f64 through its normal equations with the per-sample unknowns `ln E_i` eliminated
//! (their block is diagonal, so the Schur complement is exact and cheap): what remains is one dense
//! SPD system over the code levels, solved by Cholesky. That keeps memory at `levels²` no matter how
//! many samples, instead of OpenCV's dense `(N·P + levels) × (levels + N)` float32 SVD.

use crate::error::{CalibrateError, Result};
use crate::sampling::{observe, select_samples_with, Exclusion, Sampling};
use hdrkit_core::{ExposureStack, Response, Weight};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// Parameters of [`calibrate_debevec`]. OpenCV-compatible settings are
/// `{ samples: 70, lambda: 10.0, sampling: Grid, weight: Triangle }`.
#[derive(Clone, Debug, PartialEq)]
pub struct DebevecParams {
    /// Number of sample pixels (the paper needs `N(P−1) > levels`; ~50 for 11 exposures).
    /// Default 200. OpenCV's default is 70.
    pub samples: usize,
    /// Smoothness weight λ. Default 100. The smoothness rows compete with `N·P` data rows, so λ
    /// goes with the sample count: with the default 200 patch samples, 100 measured best on both
    /// the virtual camera's ground truth and Debevec's memorial reference (docs/RESULTS.md);
    /// OpenCV's default of 10 goes with its 70 single-pixel samples. The paper leaves λ to the user.
    pub lambda: f64,
    /// Where the samples come from. Default: 3×3 patches at seeded random positions, whose mean
    /// codes average out sensor noise and quantisation (the paper picks single pixels by hand;
    /// OpenCV's default is the single-pixel grid). See docs/RESULTS.md for how the choices compare.
    pub sampling: Sampling,
    /// Weight of the data and smoothness terms. Default the paper's hat; OpenCV uses its
    /// never-zero triangle.
    pub weight: Weight,
    /// Pixels no sample may use (border fill, black/clipped pixels). Default: none.
    pub exclusion: Exclusion,
    /// Code resolution of the solve, in bits (1..=12). Codes of deeper stacks map linearly onto
    /// this many levels (fractional levels interpolate g) and the curve is interpolated back to
    /// their depth: the dense solve grows with levels², and `N(P−1) > levels` samples are needed.
    /// Default 8.
    pub solve_bits: u8,
}

impl Default for DebevecParams {
    fn default() -> Self {
        DebevecParams {
            samples: 200,
            lambda: 100.0,
            sampling: Sampling::default(),
            weight: Weight::Hat,
            exclusion: Exclusion::NONE,
            solve_bits: 8,
        }
    }
}

/// What the solve saw and how well it fits.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DebevecReport {
    /// Sample pixels used.
    pub samples: usize,
    /// Code levels of the solve.
    pub solve_levels: usize,
    /// Per channel: observations that are neither black (0) nor clipped (max code) nor patches
    /// touching such a pixel.
    pub usable_observations: Vec<usize>,
    /// Per channel: root-mean-square of the weighted data residual `w·(g − ln E − ln t)`, divided
    /// by the mean weight (so it reads in natural-log units).
    pub rms_log_residual: Vec<f64>,
}

/// Recovers the inverse response of every channel of `stack` (Debevec & Malik).
///
/// The result maps the stack's codes (its own bit depth) to relative exposure with f⁻¹(mid) = 1,
/// where mid is the middle solve level (code 128 at 8 bits).
pub fn calibrate_debevec(
    stack: &ExposureStack,
    p: &DebevecParams,
) -> Result<(Response, DebevecReport)> {
    if !(p.lambda.is_finite() && p.lambda >= 0.0) {
        return Err(CalibrateError::Parameter(format!(
            "lambda must be ≥ 0, got {}",
            p.lambda
        )));
    }
    if !(1..=12).contains(&p.solve_bits) {
        return Err(CalibrateError::Parameter(format!(
            "solve bits must be 1..=12, got {}",
            p.solve_bits
        )));
    }
    let bits = stack.bits();
    let solve_bits = bits.min(p.solve_bits);
    let levels = 1usize << solve_bits;
    let samples = select_samples_with(p.sampling, p.samples, stack, &p.exclusion)?;
    let log_t: Vec<f64> = stack.times().iter().map(|t| t.ln()).collect();
    // Codes of deeper stacks map onto the solve levels linearly (fractional levels interpolate g).
    let to_level = (levels - 1) as f64 / ((1u32 << bits) - 1) as f64;
    let weights = p.weight.table(levels);
    let top = (levels - 1) as f64;

    let per_channel: Vec<Result<(Vec<f64>, usize, f64)>> = (0..stack.channels())
        .into_par_iter()
        .map(|c| {
            let obs: Vec<Vec<Option<f64>>> = observe(stack, &samples, c)
                .into_iter()
                .map(|o| o.into_iter().map(|v| v.map(|v| v * to_level)).collect())
                .collect();
            let usable_of = |o: &[Option<f64>]| -> Vec<f64> { o.iter().flatten().copied().filter(|&v| v > 0.0 && v < top).collect() };
            let usable: usize = obs.iter().map(|o| usable_of(o).len()).sum();
            let informative = obs.iter().any(|o| {
                let u = usable_of(o);
                u.iter().any(|&a| u.iter().any(|&b| (a - b).abs() >= 1.0))
            });
            if !informative {
                return Err(CalibrateError::Degenerate(format!(
                    "channel {c}: no sample is well exposed (neither black nor clipped) in two exposures \
                     with different codes ({usable} usable observations of {}): the exposures may be \
                     too far apart to overlap, or the stack is all black, all white, or one exposure \
                     repeated",
                    obs.len() * log_t.len()
                )));
            }
            let rows = data_rows(&obs, &log_t, &weights);
            let g = solve_channel(&rows, &weights, p.lambda)?;
            let rms = rms_residual(&rows, &g);
            Ok((g, usable, rms))
        })
        .collect();

    let mut tables = Vec::new();
    let mut report = DebevecReport {
        samples: samples.len(),
        solve_levels: levels,
        usable_observations: vec![],
        rms_log_residual: vec![],
    };
    for r in per_channel {
        let (g, usable, rms) = r?;
        tables.push(g.iter().map(|v| v.exp()).collect());
        report.usable_observations.push(usable);
        report.rms_log_residual.push(rms);
    }
    let response = Response::new(solve_bits, tables)?.resample(bits)?;
    Ok((response, report))
}

/// One observation of a sample: `w·[(1−a)·g(lo) + a·g(lo+1)] − w·ln E = w·ln t`.
struct Obs {
    lo: usize,
    a: f64,
    w: f64,
    log_t: f64,
}

/// Data rows per sample: fractional level `v` interpolates g between its two neighbours and takes
/// the interpolated weight. Observations of zero weight are dropped.
fn data_rows(obs: &[Vec<Option<f64>>], log_t: &[f64], w: &[f64]) -> Vec<Vec<Obs>> {
    let levels = w.len();
    obs.iter()
        .map(|o| {
            o.iter()
                .zip(log_t)
                .filter_map(|(v, &lt)| {
                    let v = (*v)?;
                    let lo = (v.floor() as usize).min(levels - 2);
                    let a = v - lo as f64;
                    let wv = w[lo] * (1.0 - a) + w[lo + 1] * a;
                    (wv > 0.0).then_some(Obs {
                        lo,
                        a,
                        w: wv,
                        log_t: lt,
                    })
                })
                .collect()
        })
        .collect()
}

/// Solves for g over the levels of `w` with g(levels/2) = 0.
fn solve_channel(rows: &[Vec<Obs>], w: &[f64], lambda: f64) -> Result<Vec<f64>> {
    let levels = w.len();
    let mid = levels / 2;
    let mut m = DMatrix::<f64>::zeros(levels, levels);
    let mut b = DVector::<f64>::zeros(levels);
    let mut u: Vec<(usize, f64)> = Vec::new();
    for sample in rows {
        // Rows r_k (over g) with −w_k on ln E. Eliminating ln E (diagonal block D = Σ w²) leaves
        // M += Σ r_k r_kᵀ − u uᵀ / D and b += Σ r_k w_k ln t_k − u s / D, with u = Σ w_k r_k and
        // s = Σ w_k² ln t_k.
        let d: f64 = sample.iter().map(|o| o.w * o.w).sum();
        if d == 0.0 {
            continue;
        }
        let s: f64 = sample.iter().map(|o| o.w * o.w * o.log_t).sum();
        u.clear();
        for o in sample {
            let taps = [(o.lo, o.w * (1.0 - o.a)), (o.lo + 1, o.w * o.a)];
            for &(i, ci) in &taps {
                if ci == 0.0 {
                    continue;
                }
                b[i] += ci * o.w * o.log_t;
                for &(j, cj) in &taps {
                    m[(i, j)] += ci * cj;
                }
                u.push((i, ci * o.w));
            }
        }
        for &(i, ui) in &u {
            b[i] -= ui * s / d;
            for &(j, uj) in &u {
                m[(i, j)] -= ui * uj / d;
            }
        }
    }
    // Smoothness rows λ·w(z)·(g(z−1) − 2g(z) + g(z+1)) for the interior levels.
    for (z, &wz) in w.iter().enumerate().take(levels - 1).skip(1) {
        let k = lambda * wz;
        let taps = [(z - 1, k), (z, -2.0 * k), (z + 1, k)];
        for &(i, a) in &taps {
            for &(j, bb) in &taps {
                m[(i, j)] += a * bb;
            }
        }
    }
    // Gauge g(mid) = 0: drop that unknown.
    let keep: Vec<usize> = (0..levels).filter(|&z| z != mid).collect();
    let mr = DMatrix::from_fn(levels - 1, levels - 1, |i, j| m[(keep[i], keep[j])]);
    let br = DVector::from_fn(levels - 1, |i, _| b[keep[i]]);
    let chol = mr.cholesky().ok_or_else(|| {
        CalibrateError::Degenerate(
            "the response is not determined by the samples (singular system); use more samples, a \
             larger lambda, or exposures that overlap"
                .into(),
        )
    })?;
    let x = chol.solve(&br);
    let mut g = vec![0.0; levels];
    for (i, &z) in keep.iter().enumerate() {
        g[z] = x[i];
    }
    if g.iter().any(|v| !v.is_finite()) {
        return Err(CalibrateError::Degenerate(
            "the solve produced non-finite values".into(),
        ));
    }
    Ok(g)
}

fn rms_residual(rows: &[Vec<Obs>], g: &[f64]) -> f64 {
    let (mut sum, mut wsum, mut n) = (0.0, 0.0, 0usize);
    let gi = |o: &Obs| g[o.lo] * (1.0 - o.a) + g[o.lo + 1] * o.a;
    for sample in rows {
        let d: f64 = sample.iter().map(|o| o.w * o.w).sum();
        if d == 0.0 {
            continue;
        }
        let ln_e = sample
            .iter()
            .map(|o| o.w * o.w * (gi(o) - o.log_t))
            .sum::<f64>()
            / d;
        for o in sample {
            let r = o.w * (gi(o) - ln_e - o.log_t);
            sum += r * r;
            wsum += o.w;
            n += 1;
        }
    }
    if n == 0 || wsum == 0.0 {
        return 0.0;
    }
    (sum / n as f64).sqrt() / (wsum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::{CodeImage, Frame};

    /// A stack through a known gamma curve: exposures 1/4..4 of a log ramp, 8-bit, noiseless.
    fn gamma_stack(gamma: f64) -> ExposureStack {
        let (w, h) = (64, 32);
        let times = [0.0625, 0.25, 1.0, 4.0, 16.0];
        hdrkit_testkit::stack_from_fn(w, h, 8, &times, |i, t| {
            let e = hdrkit_testkit::log_ramp(i, w, h);
            ((e * t).min(1.0).powf(1.0 / gamma) * 255.0).round() as u32
        })
    }

    #[test]
    fn recovers_a_gamma_curve() {
        let stack = gamma_stack(2.2);
        let p = DebevecParams {
            samples: 400,
            lambda: 5.0,
            ..Default::default()
        };
        let (r, rep) = calibrate_debevec(&stack, &p).unwrap();
        assert_eq!(r.channel(0)[128], 1.0);
        let truth = |z: usize| (z as f64 / 255.0).powf(2.2) / (128.0f64 / 255.0).powf(2.2);
        for z in 20..=240 {
            let rel = r.channel(0)[z] / truth(z) - 1.0;
            assert!(
                rel.abs() < 0.05,
                "code {z}: {} vs {} ({rel})",
                r.channel(0)[z],
                truth(z)
            );
        }
        assert!(rep.rms_log_residual[0] < 0.05, "{rep:?}");
    }

    #[test]
    fn all_black_stack_is_degenerate() {
        let frames = [1.0, 2.0, 4.0]
            .iter()
            .map(|&t| Frame {
                image: CodeImage::from_u8(8, 8, 1, vec![0; 64]).unwrap(),
                time: t,
                name: "b".into(),
            })
            .collect();
        let e = calibrate_debevec(
            &ExposureStack::new(frames).unwrap(),
            &DebevecParams::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("all black"), "{e}");
    }
}
