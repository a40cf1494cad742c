//! Mitsunaga & Nayar (CVPR 1999) radiometric self-calibration — REFERENCE §1.3, seed 000 §II.C.
//!
//! The inverse response is a polynomial on normalised codes `M = z / (levels − 1)`:
//!
//! `f(M) = Σ_{n=0}^{N} c_n Mⁿ`, normalised so that `f(1) = 1` (the top code is the largest
//! exposure),
//!
//! and a pixel seen in two consecutive exposures `q`, `q+1` (frames sorted by time, shortest first)
//! with exposure ratio `R_q = t_q / t_{q+1}` must satisfy `f(M_q) = R_q f(M_{q+1})`. The
//! coefficients minimise
//!
//! `ε = Σ_q Σ_p [f(M_{p,q}) − R_q f(M_{p,q+1})]²`
//!
//! over the sample pairs where neither code is black, clipped, or outside
//! [`MitsunagaParams::code_range`]. Internally the polynomial is written in the shifted Legendre
//! basis `P*_n(M) = P_n(2M − 1)` (far better conditioned than monomials at order 10, and
//! `P*_n(1) = 1` keeps `f(1) = Σ a_n`), and the least-squares problems are solved through QR
//! factors of the pair rows, in f64, so their conditioning is not squared; the report gives the
//! monomial coefficients.
//!
//! **Normalisation** ([`Normalisation`]): the paper substitutes `c_N = 1 − Σ_{n<N} c_n` and solves
//! the resulting N×N linear system ([`Normalisation::TopCode`]). But `f(1)` lies at the edge of
//! the data, and a high order can shrink `f` over the data while rising to 1 in the unobserved
//! gap, lowering ε without fitting better — which defeats order selection. The default
//! [`Normalisation::ScaleFree`] minimises `ε / ν` instead (ν the signal energy of the same pairs,
//! see [`OrderFit::relative_error`]), a generalised eigenproblem of size N+1, and scales the
//! result to `f(1) = 1` afterwards.
//!
//! **Order selection** (the seed: "determining the order N as well as the coefficients"): every
//! order `1..=max_order` is fitted and reported with its error ε, RMS residual `√(ε / pairs)`,
//! relative error `ε / ν` and R² (see [`OrderFit::r2`]). The orders are nested, so the relative
//! error can only fall with N; the chosen order is the lowest after which neither of the next two
//! orders lowers it by [`MitsunagaParams::order_tolerance`] (2 %) or more, among the orders whose
//! curve is the most camera-like there is: positive, non-decreasing and bending once at most
//! over the sampled codes, else positive and non-decreasing, else any (an order passed over is
//! reported in `skipped_orders`, with why). Past the true order of a polynomial response the
//! error falls only by fitting noise and small systematic effects; on 8-bit data those effects
//! keep paying a little up to the highest order, and the highest orders are the ones that turn
//! over near the ends.
//!
//! **Ratio refinement** (optional, for approximate exposure times): alternate between solving the
//! coefficients with the current ratios and updating each ratio from the current `f` by least
//! squares over all channels, `R_q = Σ f(M_q) f(M_{q+1}) / Σ f(M_{q+1})²`, until the largest change
//! of `f` over the codes (f(1) = 1 scale) falls below [`MitsunagaParams::threshold`].
//!
//! The data determine the ratios only up to a common power: `f^γ` with `R^γ` fits exactly as
//! well (Grossberg & Nayar's exponential ambiguity; as γ → 0 the error even vanishes, `f → 1`,
//! `R → 1`). Each update therefore re-fixes that gauge from the nominal times: the refined
//! log-times (cumulative `ln R`) are mapped onto the nominal log-times by the least-squares
//! power and scale, `ln t_j ≈ γ τ_j + b`. Errors of the nominal times that are not a common power
//! (frame-to-frame jitter) are removed; a common power of the nominal times (a wrong overall span)
//! cannot be.

use crate::error::{CalibrateError, Result};
use crate::sampling::{observe, select_samples_with, Exclusion, Sampling};
use hdrkit_core::{ExposureStack, Response};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// How the scale of the polynomial is fixed during the solve (the result is always reported with
/// `f(1) = 1`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Normalisation {
    /// The paper's: substitute `c_N = 1 − Σ_{n<N} c_n` (f(1) = 1) and minimise ε, an N×N linear
    /// system. `f(1)` lies at or beyond the edge of the data (pairs exclude clipped codes, and
    /// `code_range` more), so a high order can shrink `f` over the data and rise to 1 in the
    /// unobserved gap: that lowers ε without fitting better and pushes order selection up.
    /// Measured on a noisy 12-bit cubic (Window scene, 12 exposures): with codes in 0.1..0.9, ε
    /// fell 60× from order 3 to order 10.
    TopCode,
    /// Scale-free (default): minimise the relative error `ε / ν`, with
    /// `ν = Σ [f(M_q)² + (R_q f(M_{q+1}))²] / 2` over the same pairs — the smallest generalised
    /// eigenvalue of the `(N+1)×(N+1)` pair of those two quadratic forms, computed as the
    /// smallest singular value of `R_ε R_ν⁻¹` from their QR triangles — then scale to f(1) = 1. No coefficient is tied to an unobserved code, so only a better fit lowers the
    /// criterion.
    #[default]
    ScaleFree,
}

/// How the pairs are weighted in the least squares.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Weighting {
    /// Every pair counts alike: the paper's ε, absolute errors in units of the largest exposure.
    /// The bright pairs dominate, so relative accuracy is lowest in the shadows.
    #[default]
    Uniform,
    /// Each pair's residual is divided by its signal `f(M_q) + R_q f(M_{q+1})` (from the previous
    /// solve; an unweighted solve and three re-weighted ones), so ε measures relative
    /// inconsistency and dark codes count as much as bright ones. Measured: worse on the
    /// virtual camera, where shot noise makes dark pairs the least certain (Window scene, 8-bit,
    /// percentile samples: gamma 2.2 off by 29 % over codes 10–90 % against 0.3 % uniform), better
    /// on Debevec's Memorial film scans (median |log2| error of the merged map against Debevec's
    /// own, as `tests/memorial_reference.rs` computes it: 0.190 against 0.218 uniform).
    Relative,
}

/// Parameters of [`calibrate_mitsunaga`].
#[derive(Clone, Debug, PartialEq)]
pub struct MitsunagaParams {
    /// Highest polynomial order tried. Default 10 (the paper's range; the seed starts at 6 and
    /// steps down). 1..=20.
    pub max_order: usize,
    /// Use this order instead of selecting one (it must be ≤ `max_order`). Default `None`.
    pub order: Option<usize>,
    /// Order selection: the chosen order is the lowest after which neither of the next
    /// [`LOOKAHEAD`] orders lowers the relative error by `order_tolerance` or more (relative).
    /// Default 0.02: measured on noisy virtual cameras with cubic and quintic responses (8, 12,
    /// 16 bits), the order below the true one has a relative error 7× or more too high, while
    /// orders above it gain 0.1–2 % each by fitting small systematic effects (noise at the
    /// clipping cuts, quantile shifts); 1 % picked order 8 for a quintic with percentile samples.
    pub order_tolerance: f64,
    /// Where the samples come from. Default: percentiles in 1 % steps
    /// (`Sampling::percentiles(101)`), 101 registration-free correspondences with fractional
    /// codes. Measured on the virtual camera (Window scene, 12 noisy exposures; sRGB, gamma 2.2,
    /// filmic and two polynomials at 8, 12 and 16 bits), worst error over codes 10–90 % after one
    /// scale: 1.3 % (5 % steps: 1.2 %), 256 histogram quantiles 3.2 %, 20 000 random pixels
    /// 2.4 %, 20 000 3×3 patches 5.5 %; 0.04 s per calibration against 0.7 s for the pixel
    /// methods. Random single pixels (`Sampling::Random`) are the paper's choice and also select
    /// polynomial orders correctly; patches are biased here (through a curved response the mean
    /// code of a textured patch is not the code of its mean exposure).
    pub sampling: Sampling,
    /// Number of pixel samples (ignored by quantile methods). Default 20 000: the solve is
    /// linear in the pair count and has at most 21 unknowns, so many samples cost little and
    /// average noise down (pfstools uses 50 000).
    pub samples: usize,
    /// Pixels no sample may use. Default [`Exclusion::CLIPPED`] (pairs with a black or clipped
    /// code are always left out).
    pub exclusion: Exclusion,
    /// Normalised code range `[lo, hi]` a pair's two codes must lie in (strictly inside 0 and 1
    /// in any case). Default `[0.01, 0.99]`, the HDR Toolbox's valid range: near black and
    /// near saturation, noise that pushed a code to 0 or the top is dropped with it, which biases
    /// the codes kept.
    pub code_range: [f64; 2],
    /// How the polynomial's scale is fixed in the solve. Default [`Normalisation::ScaleFree`].
    pub normalisation: Normalisation,
    /// How pairs are weighted. Default [`Weighting::Uniform`] (the paper's).
    pub weighting: Weighting,
    /// Refine the exposure ratios (for approximate times). Default false.
    pub refine_ratios: bool,
    /// Most coefficient solves per order when refining. Default 200.
    pub max_iterations: usize,
    /// Refinement stops when `max_M |f_k(M) − f_{k−1}(M)| < threshold` over the codes (f(1) = 1
    /// scale). Default 1e-5.
    pub threshold: f64,
}

impl Default for MitsunagaParams {
    fn default() -> Self {
        MitsunagaParams {
            max_order: 10,
            order: None,
            order_tolerance: 0.02,
            sampling: Sampling::Percentile { step: 1.0 },
            samples: 20_000,
            exclusion: Exclusion::CLIPPED,
            code_range: [0.01, 0.99],
            normalisation: Normalisation::ScaleFree,
            weighting: Weighting::Uniform,
            refine_ratios: false,
            max_iterations: 200,
            threshold: 1e-5,
        }
    }
}

/// The fit of one polynomial order (errors summed over channels).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct OrderFit {
    /// Polynomial order N.
    pub order: usize,
    /// ε = Σ over channels and pairs of `[f(M_q) − R_q f(M_{q+1})]²`, f(1) = 1 scale.
    pub error: f64,
    /// `√(ε / pairs)`: the typical residual, in units of the largest exposure.
    pub rms: f64,
    /// `ε / ν`, `ν = Σ [f(M_q)² + (R_q f(M_{q+1}))²] / 2` over the same pairs: the error relative
    /// to the signal, independent of the curve's scale. Order selection compares this.
    pub relative_error: f64,
    /// Coefficient of determination of the prediction `R_q f(M_{q+1})` of the observed
    /// `f(M_q)` over all pairs: `1 − ε / Σ_c Σ_p (f_c(M_{p,q}) − m_c)²`, `m_c` the mean of
    /// `f_c(M_{p,q})` over the pairs of channel c (the seed reports R² = 0.962 for its camera).
    pub r2: f64,
    /// Coefficient solves (1 without ratio refinement).
    pub iterations: usize,
    /// Whether refinement met the threshold (true without refinement).
    pub converged: bool,
    /// Ratios `R_q = t_q / t_{q+1}` this fit used (refined, or nominal), frames in time order.
    pub ratios: Vec<f64>,
}

/// What [`calibrate_mitsunaga`] found.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct MitsunagaReport {
    /// The chosen polynomial order.
    pub order: usize,
    /// Per channel, monomial coefficients `c_0..=c_N` of `f(M)` with `f(1) = 1`.
    pub coefficients: Vec<Vec<f64>>,
    /// Per channel, `f` at the middle code `levels/2`: the returned table is `f / mid_scale`
    /// (hdrkit's gauge f⁻¹(mid) = 1).
    pub mid_scale: Vec<f64>,
    /// Every order fitted, lowest first.
    pub orders: Vec<OrderFit>,
    /// Orders whose solve failed (e.g. a curve not positive at the top code), with the reason;
    /// selection ignores them.
    pub skipped_orders: Vec<(usize, String)>,
    /// Frame indices from the shortest to the longest exposure; `ratios[q]` relates
    /// `frame_order[q]` and `frame_order[q+1]`.
    pub frame_order: Vec<usize>,
    /// Ratios of the nominal times, `t_q / t_{q+1}`.
    pub nominal_ratios: Vec<f64>,
    /// Ratios of the chosen fit (refined when refinement was on).
    pub ratios: Vec<f64>,
    /// Exposure times implied by `ratios`, in the stack's frame order, in the nominal times'
    /// gauge (least-squares power and scale onto them); the nominal times without refinement.
    pub times: Vec<f64>,
    /// Coefficient solves of the chosen order.
    pub iterations: usize,
    /// Whether the chosen order's refinement converged.
    pub converged: bool,
    /// Samples selected.
    pub samples: usize,
    /// Per channel: usable pairs.
    pub pairs: Vec<usize>,
}

/// One usable pair: consecutive-exposure index `q`, codes `d = M_q`, `e = M_{q+1}`, and its
/// weight in the least squares (1, or the relative weighting's).
#[derive(Clone, Copy, Debug)]
struct Pair {
    q: usize,
    d: f64,
    e: f64,
    w: f64,
}

/// Recovers the inverse response of every channel of `stack` as a polynomial (Mitsunaga & Nayar).
///
/// Returns the table over the stack's `2^bits` codes with f⁻¹(levels/2) = 1 per channel (values
/// below 0, where a polynomial dips under zero near black, are set to 0), and the report with the
/// coefficients in the f(1) = 1 normalisation.
pub fn calibrate_mitsunaga(
    stack: &ExposureStack,
    p: &MitsunagaParams,
) -> Result<(Response, MitsunagaReport)> {
    check(p)?;
    let levels = stack.levels();
    let top = (levels - 1) as f64;
    let times = stack.times();
    let mut frame_order: Vec<usize> = (0..stack.len()).collect();
    frame_order.sort_by(|&a, &b| times[a].total_cmp(&times[b]));
    let nominal: Vec<f64> = frame_order
        .windows(2)
        .map(|w| times[w[0]] / times[w[1]])
        .collect();
    let log_t: Vec<f64> = frame_order.iter().map(|&j| times[j].ln()).collect();

    let samples = select_samples_with(p.sampling, p.samples, stack, &p.exclusion)?;
    let [lo, hi] = p.code_range;
    let pairs: Vec<Vec<Pair>> = (0..stack.channels())
        .map(|c| {
            let obs = observe(stack, &samples, c);
            let mut out = Vec::new();
            for o in &obs {
                for (q, w) in frame_order.windows(2).enumerate() {
                    let (Some(a), Some(b)) = (o[w[0]], o[w[1]]) else {
                        continue;
                    };
                    let (d, e) = (a / top, b / top);
                    let ok = |m: f64| m > 0.0 && m < 1.0 && m >= lo && m <= hi;
                    if ok(d) && ok(e) {
                        out.push(Pair { q, d, e, w: 1.0 });
                    }
                }
            }
            out
        })
        .collect();
    let orders: Vec<usize> = match p.order {
        Some(n) => vec![n],
        None => (1..=p.max_order).collect(),
    };
    let need = orders.iter().max().copied().unwrap_or(1) + 1;
    for (c, pc) in pairs.iter().enumerate() {
        let informative = pc.iter().any(|x| (x.d - x.e).abs() > 0.5 / top);
        if pc.len() < need || !informative {
            return Err(CalibrateError::Degenerate(format!(
                "channel {c}: {} usable pairs of consecutive exposures (both codes inside \
                 {lo}..{hi} of the range, neither black nor clipped), at least {need} with \
                 different codes are needed for order {}: the exposures may not overlap, or the \
                 stack is all black, all white, or one exposure repeated",
                pc.len(),
                need - 1
            )));
        }
    }

    let tried: Vec<Result<(OrderFit, Vec<Vec<f64>>)>> = orders
        .par_iter()
        .map(|&n| fit_order(&pairs, n, &nominal, &log_t, p))
        .collect();
    let mut fits = Vec::with_capacity(tried.len());
    let mut skipped = Vec::new();
    let mut last_error = None;
    for (&n, t) in orders.iter().zip(tried) {
        match t {
            Ok(f) => fits.push(f),
            Err(e) => {
                skipped.push((n, e.to_string()));
                last_error = Some(e);
            }
        }
    }
    if fits.is_empty() {
        return Err(last_error.expect("an order was tried"));
    }
    // Selection runs over the fits of the most camera-like shape there is (see [`Shape`]): a
    // higher order that lowers the error by bending the curve back is fitting noise, clipping
    // effects and the frames' processing, not the camera.
    let shapes: Vec<Shape> = fits.iter().map(|f| shape(&f.1, p.code_range)).collect();
    let best_shape = shapes.iter().copied().max().expect("an order was fitted");
    let pool: Vec<usize> = (0..fits.len())
        .filter(|&i| shapes[i] == best_shape)
        .collect();
    for (i, (f, _)) in fits.iter().enumerate() {
        if shapes[i] != best_shape {
            skipped.push((f.order, shapes[i].why().into()));
        }
    }
    let chosen = pool[select_order(
        &pool
            .iter()
            .map(|&i| fits[i].0.relative_error)
            .collect::<Vec<_>>(),
        p.order_tolerance,
    )];
    let (fit, legendre) = fits[chosen].clone();

    let mid = (levels / 2) as f64 / top;
    let mut tables = Vec::with_capacity(stack.channels());
    let mut mid_scale = Vec::with_capacity(stack.channels());
    for (c, a) in legendre.iter().enumerate() {
        let s = eval_legendre(a, mid);
        if !(s.is_finite() && s > 0.0) {
            return Err(CalibrateError::Degenerate(format!(
                "channel {c}: the fitted polynomial is not positive at the middle code ({s})"
            )));
        }
        tables.push(
            (0..levels)
                .map(|z| (eval_legendre(a, z as f64 / top) / s).max(0.0))
                .collect(),
        );
        mid_scale.push(s);
    }
    let response = Response::new(stack.bits(), tables)?;
    let fitted_log_t = gauge_log_times(&fit.ratios, &log_t);
    let mut out_times = vec![0.0; stack.len()];
    for (k, &j) in frame_order.iter().enumerate() {
        out_times[j] = if p.refine_ratios {
            fitted_log_t[k].exp()
        } else {
            times[j]
        };
    }
    let report = MitsunagaReport {
        order: fit.order,
        coefficients: legendre.iter().map(|a| legendre_to_monomial(a)).collect(),
        mid_scale,
        orders: fits.iter().map(|(f, _)| f.clone()).collect(),
        skipped_orders: skipped,
        frame_order,
        nominal_ratios: nominal,
        ratios: fit.ratios.clone(),
        times: out_times,
        iterations: fit.iterations,
        converged: fit.converged,
        samples: samples.len(),
        pairs: pairs.iter().map(Vec::len).collect(),
    };
    Ok((response, report))
}

/// Index of the chosen order among consecutive orders with relative errors `rel`: the first
/// whose next [`LOOKAHEAD`] orders each lower the relative error by less than `tol` (relative).
fn select_order(rel: &[f64], tol: f64) -> usize {
    (0..rel.len())
        .find(|&i| {
            rel[i + 1..]
                .iter()
                .take(LOOKAHEAD)
                .all(|&r| r >= (1.0 - tol) * rel[i])
        })
        .unwrap_or(rel.len() - 1)
}

/// How camera-like a fit's curves are over the sampled codes, from worst to best.
///
/// A camera's inverse response is positive and non-decreasing, and bends once at most: convex
/// for a gamma or sRGB encoding, an S for a film-like curve with a toe and a shoulder (one
/// inflection), straight for a linear sensor. A fit that bends back and forth follows the
/// particular frames' processing and noise instead — on frobisher's JPEGs the order-10 fit lowered
/// the pairs' error 16-fold against order 5 and doubled the chroma noise along the clip contours
/// against orders 3–7. Curvature below [`FLAT`] of a parabola's over the same rise counts as
/// straight, so a nearly linear sensor's small ripples are not taken for bends.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Shape {
    /// Not positive, or decreasing somewhere.
    Unphysical,
    /// Positive and non-decreasing, but with more than one inflection.
    Wavy,
    /// Positive, non-decreasing, at most one inflection.
    CameraLike,
}

impl Shape {
    fn why(self) -> &'static str {
        match self {
            Shape::Unphysical => "not positive and non-decreasing over the sampled codes",
            Shape::Wavy => "bends more than once over the sampled codes",
            Shape::CameraLike => "",
        }
    }
}

/// The [`Shape`] of every channel's polynomial (Legendre coefficients on normalised codes) over
/// `range` (checked on 512 points): the worst channel's.
fn shape(legendre: &[Vec<f64>], range: [f64; 2]) -> Shape {
    const POINTS: usize = 512;
    legendre
        .iter()
        .map(|a| {
            let v: Vec<f64> = (0..=POINTS)
                .map(|k| {
                    let m = range[0] + (range[1] - range[0]) * k as f64 / POINTS as f64;
                    eval_legendre(a, m)
                })
                .collect();
            if !(v.iter().all(|x| x.is_finite() && *x > 0.0) && v.windows(2).all(|w| w[1] >= w[0]))
            {
                Shape::Unphysical
            } else if inflections(&v) > 1 {
                Shape::Wavy
            } else {
                Shape::CameraLike
            }
        })
        .min()
        .unwrap_or(Shape::Unphysical)
}

/// Curvature below this fraction of a parabola's rising over the same range counts as none
/// when the order selection judges how camera-like a fit's curves are (straight, one bend, or
/// bending back and forth).
pub const FLAT: f64 = 0.01;

/// Sign changes of the second difference of `v` (equally spaced samples), ignoring curvature
/// below [`FLAT`] of the parabola's that rises from `v`'s first value to its last.
fn inflections(v: &[f64]) -> usize {
    let d2: Vec<f64> = v.windows(3).map(|w| w[2] - 2.0 * w[1] + w[0]).collect();
    let n = (v.len().max(2) - 1) as f64;
    let floor = FLAT * 2.0 * (v[v.len() - 1] - v[0]).abs() / (n * n);
    let mut signs = d2.iter().filter(|x| x.abs() > floor).map(|x| x.signum());
    let Some(mut last) = signs.next() else {
        return 0;
    };
    let mut changes = 0;
    for s in signs {
        if s != last {
            changes += 1;
            last = s;
        }
    }
    changes
}

/// Orders beyond a candidate that order selection checks.
pub const LOOKAHEAD: usize = 2;

fn check(p: &MitsunagaParams) -> Result<()> {
    let bad = |m: String| Err(CalibrateError::Parameter(m));
    if !(1..=20).contains(&p.max_order) {
        return bad(format!(
            "the maximum order must be 1..=20, got {}",
            p.max_order
        ));
    }
    if let Some(n) = p.order {
        if n == 0 || n > p.max_order {
            return bad(format!(
                "the order must be 1..={} (the maximum order), got {n}",
                p.max_order
            ));
        }
    }
    if !(p.order_tolerance.is_finite() && p.order_tolerance >= 0.0) {
        return bad(format!(
            "the order tolerance must be ≥ 0, got {}",
            p.order_tolerance
        ));
    }
    let [lo, hi] = p.code_range;
    if !(lo.is_finite() && hi.is_finite() && (0.0..1.0).contains(&lo) && lo < hi && hi <= 1.0) {
        return bad(format!(
            "the code range must satisfy 0 ≤ lo < hi ≤ 1, got [{lo}, {hi}]"
        ));
    }
    if p.refine_ratios && p.max_iterations == 0 {
        return bad("ratio refinement needs at least one iteration".into());
    }
    if !(p.threshold.is_finite() && p.threshold > 0.0) {
        return bad(format!("the threshold must be > 0, got {}", p.threshold));
    }
    Ok(())
}

/// Fits order `n` to every channel, refining the shared ratios when asked. Returns the fit and the
/// Legendre coefficients per channel.
fn fit_order(
    pairs: &[Vec<Pair>],
    n: usize,
    nominal: &[f64],
    log_t: &[f64],
    p: &MitsunagaParams,
) -> Result<(OrderFit, Vec<Vec<f64>>)> {
    let mut pairs = pairs.to_vec();
    let mut ratios = nominal.to_vec();
    let mut coef = solve_all(&pairs, n, &ratios, p.normalisation)?;
    let mut iterations = 1;
    if p.weighting == Weighting::Relative {
        for _ in 0..RELATIVE_PASSES {
            reweight(&mut pairs, &coef, &ratios);
            coef = solve_all(&pairs, n, &ratios, p.normalisation)?;
            iterations += 1;
        }
    }
    let mut converged = !p.refine_ratios;
    while p.refine_ratios && iterations < p.max_iterations {
        ratios = refine(&pairs, &coef, &ratios, log_t)?;
        if p.weighting == Weighting::Relative {
            reweight(&mut pairs, &coef, &ratios);
        }
        let next = solve_all(&pairs, n, &ratios, p.normalisation)?;
        iterations += 1;
        let change = coef
            .iter()
            .zip(&next)
            .map(|(a, b)| max_difference(a, b))
            .fold(0.0, f64::max);
        coef = next;
        if change < p.threshold {
            converged = true;
            break;
        }
    }
    let (mut err, mut tot, mut werr, mut nu, mut count) = (0.0, 0.0, 0.0, 0.0, 0usize);
    for (pc, a) in pairs.iter().zip(&coef) {
        let e = errors(pc, a, &ratios);
        err += e.error;
        tot += e.total;
        werr += e.weighted_error;
        nu += e.weighted_signal;
        count += pc.len();
    }
    let fit = OrderFit {
        order: n,
        error: err,
        rms: (err / count as f64).sqrt(),
        relative_error: werr / nu,
        r2: if tot > 0.0 { 1.0 - err / tot } else { 0.0 },
        iterations,
        converged,
        ratios,
    };
    Ok((fit, coef))
}

/// Solves every channel at order `n` with `ratios`.
fn solve_all(
    pairs: &[Vec<Pair>],
    n: usize,
    ratios: &[f64],
    norm: Normalisation,
) -> Result<Vec<Vec<f64>>> {
    pairs
        .par_iter()
        .enumerate()
        .map(|(c, pc)| solve_channel(pc, n, ratios, norm, c))
        .collect()
}

/// Triangular factors of one channel's least-squares problems over the Legendre basis
/// (`k × k` upper triangles `R` with `RᵀR` = the Gram matrix, computed by QR so the conditioning
/// is not squared): `ru` of the residual rows `u = φ(d) − R_q φ(e)`, `rd` of the signal rows
/// `φ(d)/√2`, `R_q φ(e)/√2` (ν = ‖rd·a‖²), and `m = Σ φ(d)` (for the sign).
struct Factors {
    ru: DMatrix<f64>,
    rd: DMatrix<f64>,
    m: Vec<f64>,
}

/// The `R` of a QR factorisation, stacked on `prev`.
fn qr_r(prev: Option<DMatrix<f64>>, rows: DMatrix<f64>) -> DMatrix<f64> {
    let a = match prev {
        Some(p) => {
            let (pr, k) = (p.nrows(), p.ncols());
            let mut a = DMatrix::zeros(pr + rows.nrows(), k);
            a.rows_mut(0, pr).copy_from(&p);
            a.rows_mut(pr, rows.nrows()).copy_from(&rows);
            a
        }
        None => rows,
    };
    a.qr().r()
}

fn factors(pairs: &[Pair], k: usize, ratios: &[f64]) -> Factors {
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let parts: Vec<(DMatrix<f64>, DMatrix<f64>, Vec<f64>)> = pairs
        .par_chunks(2048)
        .map(|chunk| {
            let mut u = DMatrix::zeros(chunk.len(), k);
            let mut d = DMatrix::zeros(2 * chunk.len(), k);
            let mut m = vec![0.0; k];
            let (mut pd, mut pe) = (vec![0.0; k], vec![0.0; k]);
            for (row, x) in chunk.iter().enumerate() {
                legendre(x.d, &mut pd);
                legendre(x.e, &mut pe);
                let r = ratios[x.q];
                let hw = half * x.w;
                for i in 0..k {
                    u[(row, i)] = x.w * (pd[i] - r * pe[i]);
                    d[(2 * row, i)] = hw * pd[i];
                    d[(2 * row + 1, i)] = hw * r * pe[i];
                    m[i] += pd[i];
                }
            }
            (qr_r(None, u), qr_r(None, d), m)
        })
        .collect();
    let mut out: Option<Factors> = None;
    for (ru, rd, m) in parts {
        out = Some(match out {
            None => Factors { ru, rd, m },
            Some(f) => Factors {
                ru: qr_r(Some(f.ru), ru),
                rd: qr_r(Some(f.rd), rd),
                m: f.m.iter().zip(&m).map(|(a, b)| a + b).collect(),
            },
        });
    }
    out.expect("at least one pair")
}

/// Legendre coefficients `a_0..=a_n` of one channel, `Σ a = 1` (f(1) = 1).
fn solve_channel(
    pairs: &[Pair],
    n: usize,
    ratios: &[f64],
    norm: Normalisation,
    c: usize,
) -> Result<Vec<f64>> {
    let k = n + 1;
    let f = factors(pairs, k, ratios);
    let degenerate =
        |what: &str| CalibrateError::Degenerate(format!("channel {c}: the order-{n} solve {what}"));
    // The triangles may have fewer rows than k when there are few pairs; pad to k × k.
    let square = |r: DMatrix<f64>| {
        let mut s = DMatrix::zeros(k, k);
        let rows = r.nrows().min(k);
        s.rows_mut(0, rows).copy_from(&r.rows(0, rows));
        s
    };
    let (ru, rd) = (square(f.ru), square(f.rd));
    let mut a: Vec<f64> = match norm {
        Normalisation::TopCode => {
            // a = T x + e_n with a_n = 1 − Σ_{i<n} x_i: min ‖ru·T x + ru·e_n‖.
            let m = DMatrix::from_fn(k, n, |i, j| ru[(i, j)] - ru[(i, n)]);
            let rhs = DVector::from_fn(k, |i, _| -ru[(i, n)]);
            let x = m
                .svd(true, true)
                .solve(&rhs, 1e-15)
                .map_err(|e| degenerate(&format!("failed: {e}")))?;
            let mut a: Vec<f64> = x.iter().copied().collect();
            a.push(1.0 - a.iter().sum::<f64>());
            a
        }
        Normalisation::ScaleFree => {
            // min ‖ru a‖² / ‖rd a‖²: with b = rd a, the smallest right singular vector of
            // ru rd⁻¹.
            let dmax = (0..k).map(|i| rd[(i, i)].abs()).fold(0.0, f64::max);
            if (0..k).any(|i| rd[(i, i)].abs() <= 1e-13 * dmax) {
                return Err(degenerate("has too few distinct codes (singular data)"));
            }
            let mt = rd
                .transpose()
                .solve_lower_triangular(&ru.transpose())
                .ok_or_else(|| degenerate("failed"))?;
            let svd = mt.transpose().svd(false, true);
            let vt = svd.v_t.ok_or_else(|| degenerate("failed"))?;
            let imin = svd.singular_values.imin();
            let b = vt.row(imin).transpose();
            let v = rd
                .solve_upper_triangular(&b)
                .ok_or_else(|| degenerate("failed"))?;
            let mut a: Vec<f64> = v.iter().copied().collect();
            // Positive over the data, then f(1) = Σ a = 1.
            if a.iter().zip(&f.m).map(|(x, y)| x * y).sum::<f64>() < 0.0 {
                a.iter_mut().for_each(|x| *x = -*x);
            }
            let top: f64 = a.iter().sum();
            if !(top.is_finite() && top > 0.0) {
                return Err(degenerate(
                    "gives a curve that is not positive at the top code",
                ));
            }
            a.iter_mut().for_each(|x| *x /= top);
            a
        }
    };
    if a.iter().any(|v| !v.is_finite()) {
        return Err(degenerate("produced non-finite coefficients"));
    }
    a.shrink_to_fit();
    Ok(a)
}

/// Least-squares ratio update from the current curves, over all channels, then the gauge: the
/// refined log-times mapped onto the nominal ones by power and scale.
fn refine(
    pairs: &[Vec<Pair>],
    coef: &[Vec<f64>],
    ratios: &[f64],
    log_t: &[f64],
) -> Result<Vec<f64>> {
    let q = ratios.len();
    let (mut num, mut den) = (vec![0.0; q], vec![0.0; q]);
    for (pc, a) in pairs.iter().zip(coef) {
        for x in pc {
            let (fd, fe) = (eval_legendre(a, x.d), eval_legendre(a, x.e));
            let w2 = x.w * x.w;
            num[x.q] += w2 * fd * fe;
            den[x.q] += w2 * fe * fe;
        }
    }
    let raw: Vec<f64> = (0..q)
        .map(|i| {
            let r = num[i] / den[i];
            if den[i] > 0.0 && r.is_finite() && r > 0.0 {
                r
            } else {
                ratios[i]
            }
        })
        .collect();
    // τ: refined log-times up to power and offset; fit ln t ≈ γ τ + b.
    let mut tau = vec![0.0; q + 1];
    for i in 0..q {
        tau[i + 1] = tau[i] - raw[i].ln();
    }
    let gamma = fit_power(&tau, log_t);
    if !(gamma.is_finite() && gamma > 0.0) {
        return Err(CalibrateError::Degenerate(
            "ratio refinement lost the exposure order (a ratio update reversed the times)".into(),
        ));
    }
    Ok(raw.iter().map(|r| r.powf(gamma)).collect())
}

/// The least-squares slope γ of `y ≈ γ x + b`.
fn fit_power(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Log-times implied by `ratios` in the nominal log-times' gauge (least-squares offset; the
/// ratios already carry the power).
fn gauge_log_times(ratios: &[f64], log_t: &[f64]) -> Vec<f64> {
    let mut tau = vec![0.0; ratios.len() + 1];
    for (i, r) in ratios.iter().enumerate() {
        tau[i + 1] = tau[i] - r.ln();
    }
    let n = tau.len() as f64;
    let b = log_t.iter().zip(&tau).map(|(l, t)| l - t).sum::<f64>() / n;
    tau.iter().map(|t| t + b).collect()
}

/// Error sums of one channel.
struct Errors {
    /// ε (unweighted).
    error: f64,
    /// Σ (f(d) − mean)².
    total: f64,
    /// ε with the pair weights.
    weighted_error: f64,
    /// ν with the pair weights.
    weighted_signal: f64,
}

fn errors(pairs: &[Pair], a: &[f64], ratios: &[f64]) -> Errors {
    let (mut err, mut sum, mut sum2, mut werr, mut nu) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for x in pairs {
        let fd = eval_legendre(a, x.d);
        let pe = ratios[x.q] * eval_legendre(a, x.e);
        let r = fd - pe;
        let w2 = x.w * x.w;
        err += r * r;
        werr += w2 * r * r;
        sum += fd;
        sum2 += fd * fd;
        nu += 0.5 * w2 * (fd * fd + pe * pe);
    }
    let n = pairs.len() as f64;
    Errors {
        error: err,
        total: (sum2 - sum * sum / n).max(0.0),
        weighted_error: werr,
        weighted_signal: nu,
    }
}

/// Passes of re-weighting after the unweighted solve, with [`Weighting::Relative`].
const RELATIVE_PASSES: usize = 3;

/// Relative weights from the current curves: `w = 1 / (f(M_q) + R_q f(M_{q+1}))`, the pair's
/// signal floored at 1e-4 (f(1) = 1 scale) where a polynomial dips near black.
fn reweight(pairs: &mut [Vec<Pair>], coef: &[Vec<f64>], ratios: &[f64]) {
    for (pc, a) in pairs.iter_mut().zip(coef) {
        for x in pc.iter_mut() {
            let s = eval_legendre(a, x.d) + ratios[x.q] * eval_legendre(a, x.e);
            x.w = 1.0 / s.max(1e-4);
        }
    }
}

/// Largest difference of two Legendre series over 1025 evenly spaced codes.
fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    (0..=1024)
        .map(|i| {
            let m = i as f64 / 1024.0;
            (eval_legendre(a, m) - eval_legendre(b, m)).abs()
        })
        .fold(0.0, f64::max)
}

/// Shifted Legendre values `P*_0(m) … P*_{k−1}(m)` into `out` (`P*_n(m) = P_n(2m − 1)`).
fn legendre(m: f64, out: &mut [f64]) {
    let t = 2.0 * m - 1.0;
    out[0] = 1.0;
    if out.len() > 1 {
        out[1] = t;
    }
    for i in 1..out.len().saturating_sub(1) {
        let n = i as f64;
        out[i + 1] = ((2.0 * n + 1.0) * t * out[i] - n * out[i - 1]) / (n + 1.0);
    }
}

/// `Σ a_n P*_n(m)` by the recurrence.
fn eval_legendre(a: &[f64], m: f64) -> f64 {
    let t = 2.0 * m - 1.0;
    let (mut prev, mut cur) = (1.0, t);
    let mut sum = a[0];
    if a.len() > 1 {
        sum += a[1] * t;
    }
    for (i, &ai) in a.iter().enumerate().skip(2) {
        let n = (i - 1) as f64;
        let next = ((2.0 * n + 1.0) * t * cur - n * prev) / (n + 1.0);
        sum += ai * next;
        prev = cur;
        cur = next;
    }
    sum
}

/// Monomial coefficients of a shifted Legendre series:
/// `P*_n(m) = Σ_k (−1)^{n+k} C(n,k) C(n+k,k) m^k`.
fn legendre_to_monomial(a: &[f64]) -> Vec<f64> {
    let binom = |n: usize, k: usize| -> f64 {
        (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
    };
    let mut c = vec![0.0; a.len()];
    for (n, &an) in a.iter().enumerate() {
        for (k, ck) in c.iter_mut().enumerate().take(n + 1) {
            let sign = if (n + k) % 2 == 0 { 1.0 } else { -1.0 };
            *ck += an * sign * binom(n, k) * binom(n + k, k);
        }
    }
    c
}

#[cfg(test)]
mod shape_tests {
    use super::*;

    #[test]
    fn camera_curves_bend_once_at_most_and_ripples_are_counted() {
        let on =
            |f: &dyn Fn(f64) -> f64| (0..=512).map(|k| f(k as f64 / 512.0)).collect::<Vec<_>>();
        assert_eq!(inflections(&on(&|m| m)), 0);
        assert_eq!(inflections(&on(&|m| m.powf(2.2))), 0);
        // A film-like S: one inflection.
        assert_eq!(
            inflections(&on(&|m| 1.0 / (1.0 + (-8.0 * (m - 0.5)).exp()))),
            1
        );
        // A ripple under 1 % of a parabola's curvature on a straight line is not a bend ...
        assert_eq!(inflections(&on(&|m| m + 1e-7 * (40.0 * m).sin())), 0);
        // ... a visible one is, every time it turns.
        assert!(inflections(&on(&|m| m.powf(2.2) + 1e-2 * (30.0 * m).sin())) >= 4);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::{CodeImage, Frame};

    fn horner(c: &[f64], m: f64) -> f64 {
        c.iter().rev().fold(0.0, |acc, &v| acc * m + v)
    }

    #[test]
    fn legendre_basis_and_monomial_conversion() {
        let mut v = vec![0.0; 6];
        legendre(1.0, &mut v);
        assert!(v.iter().all(|&x| (x - 1.0).abs() < 1e-15));
        legendre(0.3, &mut v);
        // P*_2(m) = 6m² − 6m + 1, P*_3(m) = 20m³ − 30m² + 12m − 1.
        assert!((v[2] - (6.0 * 0.09 - 1.8 + 1.0)).abs() < 1e-14);
        assert!((v[3] - (20.0 * 0.027 - 30.0 * 0.09 + 3.6 - 1.0)).abs() < 1e-14);
        let a = [0.3, -0.2, 0.5, 0.1, 0.05, 0.25];
        let c = legendre_to_monomial(&a);
        for i in 0..=20 {
            let m = i as f64 / 20.0;
            assert!((horner(&c, m) - eval_legendre(&a, m)).abs() < 1e-12);
            legendre(m, &mut v);
            let direct: f64 = a.iter().zip(&v).map(|(x, y)| x * y).sum();
            assert!((direct - eval_legendre(&a, m)).abs() < 1e-13);
        }
    }

    /// A noiseless 12-bit stack through the inverse response `poly` (f(1) = 1), on a smooth
    /// log ramp with a few decades of range.
    fn poly_stack(poly: &[f64], times: &[f64]) -> ExposureStack {
        let (w, h) = (256, 64);
        let top = 4095.0;
        let forward = |x: f64| -> f64 {
            // Bisection on the increasing polynomial.
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if horner(poly, mid) < x {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        };
        let frames = times
            .iter()
            .map(|&t| {
                let data: Vec<u16> = (0..w * h)
                    .map(|i| {
                        let e = 10f64.powf(-3.0 + 3.0 * (i % w) as f64 / w as f64)
                            * (1.0 + 0.5 * (i / w) as f64 / h as f64);
                        let x = e * t;
                        if x >= 1.0 {
                            4095
                        } else {
                            (forward(x) * top).round() as u16
                        }
                    })
                    .collect();
                Frame {
                    image: CodeImage::new(w, h, 1, 12, hdrkit_core::CodeData::U16(data)).unwrap(),
                    time: t,
                    name: format!("t{t}"),
                }
            })
            .collect();
        ExposureStack::new(frames).unwrap()
    }

    #[test]
    fn recovers_a_cubic_and_selects_its_order() {
        let poly = [0.0, 0.2, 0.3, 0.5];
        let stack = poly_stack(&poly, &[0.5, 2.0, 8.0, 32.0, 128.0]);
        let (r, rep) = calibrate_mitsunaga(&stack, &MitsunagaParams::default()).unwrap();
        assert_eq!(rep.order, 3, "{:?}", rep.orders);
        assert_eq!(rep.orders.len(), 10);
        for (got, want) in rep.coefficients[0].iter().zip(poly) {
            assert!((got - want).abs() < 2e-3, "{:?}", rep.coefficients);
        }
        let mid = horner(&poly, 2048.0 / 4095.0);
        for z in (100..4000).step_by(50) {
            let want = horner(&poly, z as f64 / 4095.0) / mid;
            let rel = r.channel(0)[z] / want - 1.0;
            assert!(rel.abs() < 0.01, "code {z}: {rel}");
        }
        assert!((r.channel(0)[2048] - 1.0).abs() < 1e-12);
        assert!(rep.orders[2].r2 > 0.9999, "{:?}", rep.orders[2]);
        assert!(rep.orders[0].error > 10.0 * rep.orders[2].error);
    }

    #[test]
    fn refinement_removes_jitter_of_the_times() {
        let poly = [0.0, 0.2, 0.3, 0.5];
        let truth = [0.5, 2.0, 8.0, 32.0, 128.0];
        let stack = poly_stack(&poly, &truth);
        // Inner times off by up to 20 %; the end points (which fix the gauge) exact.
        let jitter = [1.0, 1.2, 0.8, 1.15, 1.0];
        let frames = stack
            .frames()
            .iter()
            .zip(jitter)
            .map(|(f, k)| Frame {
                time: f.time * k,
                ..f.clone()
            })
            .collect();
        let off = ExposureStack::new(frames).unwrap();
        let p = MitsunagaParams {
            refine_ratios: true,
            ..Default::default()
        };
        let (_, rep) = calibrate_mitsunaga(&off, &p).unwrap();
        assert!(rep.converged, "{rep:?}");
        for (r, want) in rep.ratios.iter().zip([0.25; 4]) {
            assert!((r / want - 1.0).abs() < 0.005, "{:?}", rep.ratios);
        }
        // The jitter is gone: every ratio is the same. What remains is the common power the
        // data cannot see, fixed by fitting the nominal log-times (here γ within 0.5 %).
        for r in &rep.ratios {
            assert!((r / rep.ratios[0] - 1.0).abs() < 1e-4, "{:?}", rep.ratios);
        }
        let span = (rep.times[4] / rep.times[0]).ln() / 256f64.ln();
        assert!((span - 1.0).abs() < 0.005, "{:?}", rep.times);
    }

    #[test]
    fn bad_parameters_and_degenerate_stacks_are_refused() {
        let stack = poly_stack(&[0.0, 1.0], &[1.0, 2.0]);
        for p in [
            MitsunagaParams {
                max_order: 0,
                ..Default::default()
            },
            MitsunagaParams {
                order: Some(11),
                ..Default::default()
            },
            MitsunagaParams {
                code_range: [0.5, 0.4],
                ..Default::default()
            },
            MitsunagaParams {
                threshold: 0.0,
                ..Default::default()
            },
        ] {
            assert!(matches!(
                calibrate_mitsunaga(&stack, &p),
                Err(CalibrateError::Parameter(_))
            ));
        }
        let frames = [1.0, 2.0, 4.0]
            .iter()
            .map(|&t| Frame {
                image: CodeImage::from_u8(8, 8, 1, vec![0; 64]).unwrap(),
                time: t,
                name: "b".into(),
            })
            .collect();
        let e = calibrate_mitsunaga(
            &ExposureStack::new(frames).unwrap(),
            &MitsunagaParams::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("all black"), "{e}");
    }
}
