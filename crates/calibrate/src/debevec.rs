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
use crate::sampling::{select_samples, Sampling};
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
    /// Smoothness weight λ. Default 10 (as OpenCV; the paper leaves it to the user).
    pub lambda: f64,
    /// Where the samples come from. Default seeded random (the paper picks pixels by hand;
    /// OpenCV's default is the grid).
    pub sampling: Sampling,
    /// Weight of the data and smoothness terms. Default the paper's hat; OpenCV uses its
    /// never-zero triangle.
    pub weight: Weight,
    /// Code resolution of the solve, in bits (1..=12). Deeper stacks are binned to this many levels
    /// and the curve is interpolated back to their depth: the dense solve grows with levels², and
    /// `N(P−1) > levels` samples are needed. Default 8.
    pub solve_bits: u8,
}

impl Default for DebevecParams {
    fn default() -> Self {
        DebevecParams {
            samples: 200,
            lambda: 10.0,
            sampling: Sampling::Random { seed: 0 },
            weight: Weight::Hat,
            solve_bits: 8,
        }
    }
}

/// What the solve saw and how well it fits.
#[derive(Clone, Debug, PartialEq)]
pub struct DebevecReport {
    /// Sample pixels used.
    pub samples: usize,
    /// Code levels of the solve.
    pub solve_levels: usize,
    /// Per channel: observations that are neither black (0) nor clipped (max code).
    pub usable_observations: Vec<usize>,
    /// Per channel: root-mean-square of the weighted data residual `w·(g − ln E − ln t)`, divided
    /// by the mean weight (so it reads in natural-log units).
    pub rms_log_residual: Vec<f64>,
}

/// Recovers the inverse response of every channel of `stack` (Debevec & Malik).
///
/// The result maps the stack's codes (its own bit depth) to relative exposure with f⁻¹(mid) = 1,
/// where mid is the middle solve level (code 128 at 8 bits).
pub fn calibrate_debevec(stack: &ExposureStack, p: &DebevecParams) -> Result<(Response, DebevecReport)> {
    if !(p.lambda.is_finite() && p.lambda >= 0.0) {
        return Err(CalibrateError::Parameter(format!("lambda must be ≥ 0, got {}", p.lambda)));
    }
    if !(1..=12).contains(&p.solve_bits) {
        return Err(CalibrateError::Parameter(format!("solve bits must be 1..=12, got {}", p.solve_bits)));
    }
    let bits = stack.bits();
    let solve_bits = bits.min(p.solve_bits);
    let levels = 1usize << solve_bits;
    let points = select_samples(p.sampling, p.samples, stack.width(), stack.height())?;
    let log_t: Vec<f64> = stack.times().iter().map(|t| t.ln()).collect();
    let code_max = ((1u32 << bits) - 1) as f64;
    let to_level = |c: u16| -> usize {
        if solve_bits == bits {
            c as usize
        } else {
            (c as f64 * (levels - 1) as f64 / code_max).round() as usize
        }
    };
    let weights = p.weight.table(levels);

    let per_channel: Vec<Result<(Vec<f64>, usize, f64)>> = (0..stack.channels())
        .into_par_iter()
        .map(|c| {
            // levels_of[i][j]: solve level of sample i in frame j.
            let obs: Vec<Vec<usize>> = points
                .iter()
                .map(|&px| stack.frames().iter().map(|f| to_level(f.image.code(px, c))).collect())
                .collect();
            let usable = obs.iter().flatten().filter(|&&z| z > 0 && z < levels - 1).count();
            let informative = obs.iter().any(|o| {
                let mut u = o.iter().filter(|&&z| z > 0 && z < levels - 1);
                u.next().is_some_and(|&a| u.any(|&b| b != a))
            });
            if !informative {
                return Err(CalibrateError::Degenerate(format!(
                    "channel {c}: no sample pixel changes code between exposures without being black or \
                     clipped ({usable} usable observations of {}); is the stack all black, all white, \
                     or one exposure repeated?",
                    obs.len() * log_t.len()
                )));
            }
            let g = solve_channel(&obs, &log_t, &weights, p.lambda)?;
            let rms = rms_residual(&obs, &log_t, &weights, &g);
            Ok((g, usable, rms))
        })
        .collect();

    let mut tables = Vec::new();
    let mut report = DebevecReport {
        samples: points.len(),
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

/// Solves for g over `levels` codes with g(levels/2) = 0.
fn solve_channel(obs: &[Vec<usize>], log_t: &[f64], w: &[f64], lambda: f64) -> Result<Vec<f64>> {
    let levels = w.len();
    let mid = levels / 2;
    let mut m = DMatrix::<f64>::zeros(levels, levels);
    let mut b = DVector::<f64>::zeros(levels);
    let mut u = Vec::with_capacity(log_t.len());
    for o in obs {
        // Row per exposure: w·g(z) − w·lnE = w·ln t. Eliminate lnE (diagonal block D = Σ w²).
        let d: f64 = o.iter().map(|&z| w[z] * w[z]).sum();
        if d == 0.0 {
            continue;
        }
        let s: f64 = o.iter().zip(log_t).map(|(&z, lt)| w[z] * w[z] * lt).sum();
        u.clear();
        u.extend(o.iter().map(|&z| (z, w[z] * w[z])));
        for (&(za, wa), lt) in u.iter().zip(log_t) {
            m[(za, za)] += wa;
            b[za] += wa * lt - wa * s / d;
            for &(zb, wb) in &u {
                m[(za, zb)] -= wa * wb / d;
            }
        }
    }
    for z in 1..levels - 1 {
        let k = lambda * w[z];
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
        return Err(CalibrateError::Degenerate("the solve produced non-finite values".into()));
    }
    Ok(g)
}

fn rms_residual(obs: &[Vec<usize>], log_t: &[f64], w: &[f64], g: &[f64]) -> f64 {
    let (mut sum, mut wsum, mut n) = (0.0, 0.0, 0usize);
    for o in obs {
        let d: f64 = o.iter().map(|&z| w[z] * w[z]).sum();
        if d == 0.0 {
            continue;
        }
        let ln_e = o.iter().zip(log_t).map(|(&z, lt)| w[z] * w[z] * (g[z] - lt)).sum::<f64>() / d;
        for (&z, lt) in o.iter().zip(log_t) {
            let r = w[z] * (g[z] - ln_e - lt);
            sum += r * r;
            wsum += w[z];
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
        let frames = times
            .iter()
            .map(|&t| {
                let data = (0..w * h)
                    .map(|i| {
                        let e = 10f64.powf(-2.5 + 3.0 * (i % w) as f64 / w as f64 + 0.3 * (i / w) as f64 / h as f64);
                        ((e * t).min(1.0).powf(1.0 / gamma) * 255.0).round() as u8
                    })
                    .collect();
                Frame { image: CodeImage::from_u8(w, h, 1, data).unwrap(), time: t, name: format!("t{t}") }
            })
            .collect();
        ExposureStack::new(frames).unwrap()
    }

    #[test]
    fn recovers_a_gamma_curve() {
        let stack = gamma_stack(2.2);
        let p = DebevecParams { samples: 400, lambda: 5.0, ..Default::default() };
        let (r, rep) = calibrate_debevec(&stack, &p).unwrap();
        assert_eq!(r.channel(0)[128], 1.0);
        let truth = |z: usize| (z as f64 / 255.0).powf(2.2) / (128.0f64 / 255.0).powf(2.2);
        for z in 20..=240 {
            let rel = r.channel(0)[z] / truth(z) - 1.0;
            assert!(rel.abs() < 0.05, "code {z}: {} vs {} ({rel})", r.channel(0)[z], truth(z));
        }
        assert!(rep.rms_log_residual[0] < 0.05, "{rep:?}");
    }

    #[test]
    fn all_black_stack_is_degenerate() {
        let frames = [1.0, 2.0, 4.0]
            .iter()
            .map(|&t| Frame { image: CodeImage::from_u8(8, 8, 1, vec![0; 64]).unwrap(), time: t, name: "b".into() })
            .collect();
        let e = calibrate_debevec(&ExposureStack::new(frames).unwrap(), &DebevecParams::default()).unwrap_err();
        assert!(e.to_string().contains("all black"), "{e}");
    }
}
