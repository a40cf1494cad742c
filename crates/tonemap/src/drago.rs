//! Drago, Myszkowski, Annen & Chiba 2003, "Adaptive logarithmic mapping for displaying high
//! contrast scenes" (REFERENCE §5.2), with the paper's Rec. 709-like display gamma.
//!
//! `L_d = (L_dmax/100) / log₁₀(L_wmax + 1) · ln(L_w + 1) / ln(2 + 8 (L_w/L_wmax)^(ln b/ln ½))`
//! where `L_w` and `L_wmax` are world luminances divided by the world adaptation luminance (the
//! log-average): the logarithm's base moves from 2 for dark pixels to 10 for the brightest, with
//! the bias `b` steering the transition.

use hdrkit_core::fastmath;
use hdrkit_core::Radiance;
use rayon::prelude::*;

/// Which normalisation [`drago`] applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DragoMode {
    /// The paper: world luminance divided by `log-average / exposure`, the `L_dmax/100 /
    /// log₁₀(L_wmax+1)` prefactor, Rec. 709 luminance; the maximum luminance maps to
    /// `L_dmax/100` (1 by default). pfstools `pfstmo_drago03` computes this (with δ = 1e-4).
    Paper,
    /// OpenCV `createTonemapDrago(gamma = 1, saturation, bias)`: min–max normalise all values,
    /// luminance by `COLOR_RGB2GRAY` applied to OpenCV's BGR data (so 0.114 R + 0.587 G +
    /// 0.299 B), log-average of `max(gray, 1e-4)`, no prefactor or exposure, and a final min–max
    /// normalisation of all values, so the output spans exactly [0, 1].
    OpenCv,
}

/// Parameters of [`drago`], defaults from the paper.
#[derive(Clone, Debug, PartialEq)]
pub struct DragoParams {
    /// Bias `b` in (0, 1): higher is darker mid-tones (0.7–0.9 useful). Paper default 0.85.
    pub bias: f32,
    /// Display maximum luminance `L_dmax` in cd/m²; the output is `L_d/100` of a 100 cd/m²
    /// display white. Paper default 100 (then the brightest pixel maps to 1).
    pub ld_max: f32,
    /// Exposure factor: the world adaptation luminance is divided by it (the paper's user
    /// exposure adjustment; HDR Toolbox uses `(1 + b − 0.85)^5`). Default 1.
    pub exposure: f32,
    /// δ in the log-average `exp(mean ln(δ + L))`. Default 1e-6; pfstools uses 1e-4.
    pub delta: f32,
    /// Colour saturation `s` of `C_out = (C/L)^s · L_d`. Default 1 (ratios kept).
    pub saturation: f32,
    /// Normalisation. Default [`DragoMode::Paper`].
    pub mode: DragoMode,
}

impl Default for DragoParams {
    fn default() -> Self {
        DragoParams {
            bias: 0.85,
            ld_max: 100.0,
            exposure: 1.0,
            delta: 1e-6,
            saturation: 1.0,
            mode: DragoMode::Paper,
        }
    }
}

/// Figures of one application of [`drago`].
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DragoReport {
    /// World adaptation luminance used (log-average divided by the exposure), in the units of
    /// the luminance the mode works on (min–max normalised for OpenCV).
    pub world_adaptation: f64,
    /// Maximum luminance divided by the world adaptation.
    pub max_adapted: f64,
}

/// Drago 2003 adaptive logarithmic mapping of the luminance; colours follow with saturation `s`.
///
/// The curve is monotone at the useful biases (0.85, 0.95 tested over 5.8 decades), but not for
/// low biases on wide ranges (0.7 over 5.8 decades, 0.6 over 4): near the maximum the
/// denominator grows faster than `ln(L_w + 1)`.
///
/// Output: display-linear values. [`DragoMode::Paper`]: luminance in `[0, L_dmax/100]` (colour
/// channels of saturated pixels can exceed it; the encoding clips), to be shown with
/// [`drago_gamma`] as the paper does, or with sRGB. [`DragoMode::OpenCv`]: all values min–max
/// normalised to [0, 1], OpenCV's output at gamma 1.
pub fn drago(img: &Radiance, p: &DragoParams) -> (Radiance, DragoReport) {
    match p.mode {
        DragoMode::Paper => drago_paper(img, p),
        DragoMode::OpenCv => drago_opencv(img, p),
    }
}

/// The bias exponent `ln b / ln 0.5`.
fn bias_power(bias: f32) -> f64 {
    (bias as f64).ln() / 0.5f64.ln()
}

/// `ln(x + 1) / ln(2 + 8 (x/x_max)^pow)` for adapted luminance `x`, with `std`'s functions: the
/// reference of the vectorised [`drago_curve_fast`].
#[cfg(test)]
fn drago_curve(x: f32, inv_max: f32, pow: f32) -> f32 {
    let d = (2.0 + 8.0 * (x * inv_max).powf(pow)).ln();
    x.ln_1p() / d
}

/// [`drago_curve`] with [`fastmath`]: relative error below 1e-6 (tested against it).
#[inline(always)]
fn drago_curve_fast(x: f32, inv_max: f32, pow: f32) -> f32 {
    let d = fastmath::ln(2.0 + 8.0 * fastmath::pow(x * inv_max, pow));
    fastmath::ln_1p(x) / d
}

// Shared machinery of the fused global operators (Drago, Reinhard–Devlin): per-pixel work runs
// over rows in parallel, in blocks of `BLOCK` pixels whose transcendental parts are plain loops
// over contiguous f32 (so [`fastmath`] vectorises); no per-pixel allocation and no full-image
// intermediate planes.

/// Pixels per block of the inner loops.
pub(crate) const BLOCK: usize = 64;
/// Rows per rayon task at least (a row is too little work for a task on small images).
pub(crate) const MIN_ROWS: usize = 4;

/// An affine pre-normalisation applied to the input on the fly: OpenCV's min–max of all values
/// (non-finite values become 0), or the identity.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Prenorm {
    lo: f32,
    inv: f32,
    on: bool,
}

impl Prenorm {
    /// The identity.
    pub(crate) const IDENTITY: Prenorm = Prenorm {
        lo: 0.0,
        inv: 1.0,
        on: false,
    };

    /// OpenCV's `normalize(NORM_MINMAX)` of all finite values of `v`, as [`minmax_in_place`]:
    /// the identity when their range is below f64 epsilon.
    pub(crate) fn minmax(v: &[f32]) -> Prenorm {
        let (lo, hi) = finite_range(v);
        if (hi as f64 - lo as f64) > f64::EPSILON {
            Prenorm {
                lo,
                inv: 1.0 / (hi - lo),
                on: true,
            }
        } else {
            Prenorm::IDENTITY
        }
    }

    /// The normalised value; branch-free (a select), so loops over it vectorise. The identity
    /// is exact: `(v − 0)·1 = v`.
    #[inline(always)]
    pub(crate) fn apply(&self, v: f32) -> f32 {
        let y = (v - self.lo) * self.inv;
        // `&`, not `&&`: no short-circuit branch.
        if self.on & !v.is_finite() {
            0.0
        } else {
            y
        }
    }
}

/// `x` where finite and positive, else 0 (a select).
#[inline(always)]
pub(crate) fn clean(x: f32) -> f32 {
    if x.is_finite() & (x > 0.0) {
        x
    } else {
        0.0
    }
}

/// Smallest and largest of `v` (±∞ for an empty slice), NaN-free input assumed; eight lanes so
/// the compiler emits packed min/max.
#[inline(always)]
pub(crate) fn range_of(v: &[f32]) -> (f32, f32) {
    let (mut lo, mut hi) = ([f32::INFINITY; 8], [f32::NEG_INFINITY; 8]);
    let mut it = v.chunks_exact(8);
    for c in &mut it {
        for k in 0..8 {
            lo[k] = if c[k] < lo[k] { c[k] } else { lo[k] };
            hi[k] = if c[k] > hi[k] { c[k] } else { hi[k] };
        }
    }
    for &x in it.remainder() {
        lo[0] = if x < lo[0] { x } else { lo[0] };
        hi[0] = if x > hi[0] { x } else { hi[0] };
    }
    let lo = lo.iter().fold(f32::INFINITY, |a, &b| a.min(b));
    let hi = hi.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b));
    (lo, hi)
}

/// The luminance of one pixel from its (pre-normalised) values, non-finite and negative
/// results as 0: `weights` for three channels, the value itself for one, the mean otherwise
/// (as [`Radiance::luminance`]).
#[inline(always)]
pub(crate) fn pixel_luminance(px: &[f32], weights: [f32; 3], pre: Prenorm) -> f32 {
    let l = match px.len() {
        3 => {
            weights[0] * pre.apply(px[0])
                + weights[1] * pre.apply(px[1])
                + weights[2] * pre.apply(px[2])
        }
        1 => pre.apply(px[0]),
        c => px.iter().map(|&v| pre.apply(v)).sum::<f32>() / c as f32,
    };
    clean(l)
}

/// Runs `f(ch)` with `ch` a literal for one and three channels, so that after inlining the
/// per-pixel loops of `f` see a constant channel count (unrolled, branch-free, vectorisable).
#[inline(always)]
pub(crate) fn by_channels<R>(ch: usize, mut f: impl FnMut(usize) -> R) -> R {
    match ch {
        1 => f(1),
        3 => f(3),
        c => f(c),
    }
}

/// [`pixel_luminance`] of every pixel of `src` (`ch` values each) into `out`.
#[inline(always)]
pub(crate) fn block_luminance(
    src: &[f32],
    ch: usize,
    weights: [f32; 3],
    pre: Prenorm,
    out: &mut [f32],
) {
    by_channels(ch, |ch| {
        for (l, px) in out.iter_mut().zip(src.chunks_exact(ch)) {
            *l = pixel_luminance(px, weights, pre);
        }
    })
}

/// Rec. 709 luminance weights (R, G, B).
pub(crate) use hdrkit_core::REC709;
/// OpenCV's `COLOR_RGB2GRAY` applied to its BGR data: 0.114 R + 0.587 G + 0.299 B.
pub(crate) const OPENCV_GREY: [f32; 3] = [0.114, 0.587, 0.299];

/// `Σ v` in f64 with four independent accumulators (the adds pipeline and vectorise).
#[inline(always)]
pub(crate) fn sum_f64(v: &[f32]) -> f64 {
    let mut acc = [0f64; 4];
    let mut it = v.chunks_exact(4);
    for c in &mut it {
        for k in 0..4 {
            acc[k] += c[k] as f64;
        }
    }
    let tail: f64 = it.remainder().iter().map(|&x| x as f64).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Smallest and largest finite value (±∞ when there is none).
pub(crate) fn finite_range(v: &[f32]) -> (f32, f32) {
    v.par_chunks(1 << 14)
        .map(|c| {
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for &x in c {
                let ok = x.is_finite();
                lo = if ok && x < lo { x } else { lo };
                hi = if ok && x > hi { x } else { hi };
            }
            (lo, hi)
        })
        .reduce(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        )
}

/// `(x − lo)/(hi − lo)` in place (non-finite values become 0), unchanged when the range is below
/// f64 epsilon, as OpenCV's `normalize(NORM_MINMAX)`.
pub(crate) fn normalise_in_place(v: &mut [f32], lo: f32, hi: f32) {
    if (hi as f64 - lo as f64) <= f64::EPSILON {
        return;
    }
    let inv = 1.0 / (hi - lo);
    v.par_chunks_mut(1 << 14).for_each(|c| {
        for x in c {
            *x = if x.is_finite() { (*x - lo) * inv } else { 0.0 };
        }
    });
}

/// Colour re-application of one block, `C_out = (C/l_in)^s · l_out` (REFERENCE §5) with the
/// rules of [`crate::apply_luminance_saturated`]: ratio 0 where `l_in ≤ 0`, negative and
/// non-finite results 0. Computed as `C^s · (l_out / l_in^s)`: one factor per pixel, one
/// multiply (and for `s ≠ 1` one [`fastmath::pow`]) per value, in loops that vectorise.
/// Returns the smallest and largest value written.
#[inline(always)]
pub(crate) fn colour_block(
    src: &[f32],
    out: &mut [f32],
    l_in: &[f32],
    l_out: &[f32],
    pre: Prenorm,
    s: f32,
) -> (f32, f32) {
    let ch = src.len() / l_in.len();
    if s == 0.0 {
        // (C/L)^0 = 1 everywhere (also where the ratio is 0, as powf(0, 0)).
        for (o, &lo) in out.chunks_exact_mut(ch).zip(l_out) {
            o.fill(clean(lo));
        }
        return range_of(out);
    }
    let mut k = [0f32; BLOCK];
    let k = &mut k[..l_in.len()];
    if s == 1.0 {
        for ((kv, &li), &lo) in k.iter_mut().zip(l_in).zip(l_out) {
            let q = lo / li;
            *kv = if li > 0.0 { q } else { 0.0 };
        }
        by_channels(ch, |ch| {
            for ((o, px), &kv) in out.chunks_exact_mut(ch).zip(src.chunks_exact(ch)).zip(&*k) {
                for (ov, &v) in o.iter_mut().zip(px) {
                    *ov = clean(pre.apply(v) * kv);
                }
            }
        });
    } else {
        for ((kv, &li), &lo) in k.iter_mut().zip(l_in).zip(l_out) {
            let q = lo / fastmath::pow(li, s);
            *kv = if li > 0.0 { q } else { 0.0 };
        }
        for (ov, &v) in out.iter_mut().zip(src) {
            *ov = fastmath::pow(pre.apply(v).max(0.0), s);
        }
        by_channels(ch, |ch| {
            for (o, &kv) in out.chunks_exact_mut(ch).zip(&*k) {
                for ov in o {
                    *ov = clean(*ov * kv);
                }
            }
        });
    }
    range_of(out)
}

/// Runs `row(src_row, out_row)` over the rows of `img` in parallel into a new image of its
/// shape and returns the image and the min/max reduction of what the rows returned.
pub(crate) fn map_rows<F>(img: &Radiance, row: F) -> (Radiance, (f32, f32))
where
    F: Fn(&[f32], &mut [f32]) -> (f32, f32) + Sync,
{
    let len = (img.width() * img.channels()).max(1);
    let mut out = vec![0f32; img.data().len()];
    let range = out
        .par_chunks_mut(len)
        .zip(img.data().par_chunks(len))
        .with_min_len(MIN_ROWS)
        .map(|(o, s)| row(s, o))
        .reduce(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        );
    let out = Radiance::from_vec(img.width(), img.height(), img.channels(), out)
        .expect("same shape as the input");
    (out, range)
}

/// Per-pixel luminance statistics of one pass over the image.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LumStats {
    /// `Σ ln(max(L, floor) + offset)` in f64; −∞ when an argument was not positive.
    pub log_sum: f64,
    /// `Σ L` in f64.
    pub sum: f64,
    /// Smallest and largest `L` (0 and 0 for an empty image).
    pub min: f32,
    pub max: f32,
}

impl LumStats {
    fn merge(a: LumStats, b: LumStats) -> LumStats {
        LumStats {
            log_sum: a.log_sum + b.log_sum,
            sum: a.sum + b.sum,
            min: a.min.min(b.min),
            max: a.max.max(b.max),
        }
    }
}

/// Luminance statistics of `img` (pixel luminance by [`pixel_luminance`] with `weights` after
/// `pre`): the log sum uses `ln(max(L, floor) + offset)` by [`fastmath::ln`] (absolute error
/// 1.5e-7 per term near 1, relative 2e-7 elsewhere).
pub(crate) fn lum_stats(
    img: &Radiance,
    weights: [f32; 3],
    pre: Prenorm,
    floor: f32,
    offset: f32,
) -> LumStats {
    let ch = img.channels();
    let len = (img.width() * ch).max(1);
    let empty = LumStats {
        log_sum: 0.0,
        sum: 0.0,
        min: f32::INFINITY,
        max: f32::NEG_INFINITY,
    };
    let s = img
        .data()
        .par_chunks(len)
        .with_min_len(MIN_ROWS)
        .map(|row| {
            let mut st = empty;
            let mut buf = [0f32; BLOCK];
            for blk in row.chunks(BLOCK * ch) {
                let b = &mut buf[..blk.len() / ch];
                block_luminance(blk, ch, weights, pre, b);
                st.sum += sum_f64(b);
                let (lo, hi) = range_of(b);
                st.min = st.min.min(lo);
                st.max = st.max.max(hi);
                for l in b.iter_mut() {
                    *l = l.max(floor) + offset;
                }
                // ln of a non-positive argument is −∞ (the f64 reference's log-average 0).
                let bad = range_of(b).0 <= 0.0;
                for l in b.iter_mut() {
                    *l = fastmath::ln(*l);
                }
                st.log_sum += if bad { f64::NEG_INFINITY } else { sum_f64(b) };
            }
            st
        })
        .reduce(|| empty, LumStats::merge);
    if img.pixel_count() == 0 {
        LumStats {
            min: 0.0,
            max: 0.0,
            ..s
        }
    } else {
        s
    }
}

fn drago_paper(img: &Radiance, p: &DragoParams) -> (Radiance, DragoReport) {
    let npx = img.pixel_count().max(1) as f64;
    // log_average(L, δ) = exp(mean ln(δ + L)) and the maximum, in one pass.
    let st = lum_stats(img, REC709, Prenorm::IDENTITY, 0.0, p.delta);
    let lwa = (st.log_sum / npx).exp() / p.exposure as f64;
    let lmax = st.max.max(0.0) as f64;
    let max_a = if lwa > 0.0 { lmax / lwa } else { 0.0 };
    let report = DragoReport {
        world_adaptation: lwa,
        max_adapted: max_a,
    };
    let s = p.saturation;
    if max_a <= 0.0 {
        // Nothing to map: every value keeps its luminance (C/L · L), as the generic path.
        let (out, _) = map_rows(img, |src, out| {
            drago_rows(
                src,
                out,
                img.channels(),
                |l| l,
                Prenorm::IDENTITY,
                REC709,
                1.0,
            )
        });
        return (out, report);
    }
    let prefactor = (p.ld_max as f64 * 0.01 / (max_a + 1.0).log10()) as f32;
    let (inv_lwa, inv_max) = ((1.0 / lwa) as f32, (1.0 / max_a) as f32);
    let pow = bias_power(p.bias) as f32;
    let ch = img.channels();
    let (out, _) = map_rows(img, |src, out| {
        drago_rows(
            src,
            out,
            ch,
            |l| prefactor * drago_curve_fast(l * inv_lwa, inv_max, pow),
            Prenorm::IDENTITY,
            REC709,
            s,
        )
    });
    (out, report)
}

/// One row of a global luminance operator: `L_in` by [`pixel_luminance`], `L_out = curve(L_in)`
/// (a vectorisable closure), colour re-applied by [`colour_block`]. Returns the output range.
#[inline(always)]
fn drago_rows(
    src: &[f32],
    out: &mut [f32],
    ch: usize,
    curve: impl Fn(f32) -> f32,
    pre: Prenorm,
    weights: [f32; 3],
    s: f32,
) -> (f32, f32) {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    let (mut lin, mut lout) = ([0f32; BLOCK], [0f32; BLOCK]);
    for (sb, ob) in src.chunks(BLOCK * ch).zip(out.chunks_mut(BLOCK * ch)) {
        let n = sb.len() / ch;
        let (li, lo_) = (&mut lin[..n], &mut lout[..n]);
        block_luminance(sb, ch, weights, pre, li);
        for (o, &l) in lo_.iter_mut().zip(li.iter()) {
            *o = curve(l);
        }
        let (a, b) = colour_block(sb, ob, li, lo_, pre, s);
        lo = lo.min(a);
        hi = hi.max(b);
    }
    (lo, hi)
}

fn drago_opencv(img: &Radiance, p: &DragoParams) -> (Radiance, DragoReport) {
    // normalize(NORM_MINMAX) applied on the fly; grey by OpenCV's weights on BGR data.
    let pre = Prenorm::minmax(img.data());
    let n = img.pixel_count().max(1) as f64;
    let st = lum_stats(img, OPENCV_GREY, pre, 1e-4, 0.0);
    let mean = (st.log_sum / n).exp() as f32;
    // max(g/mean) = max(g)/mean: division by a positive constant is monotone in f32 too.
    let max = if img.pixel_count() > 0 {
        (st.max / mean).max(0.0)
    } else {
        0.0
    };
    let pow = bias_power(p.bias) as f32;
    let inv_max = if max > 0.0 { 1.0 / max } else { 0.0 };
    let ch = img.channels();
    // The luminance the colours are re-applied against is the adapted grey g/mean.
    let (mut out, (lo, hi)) = map_rows(img, |src, out| {
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let (mut xs, mut ms) = ([0f32; BLOCK], [0f32; BLOCK]);
        for (sb, ob) in src.chunks(BLOCK * ch).zip(out.chunks_mut(BLOCK * ch)) {
            let k = sb.len() / ch;
            let (x, m) = (&mut xs[..k], &mut ms[..k]);
            block_luminance(sb, ch, OPENCV_GREY, pre, x);
            x.iter_mut().for_each(|v| *v /= mean);
            for (mv, &xv) in m.iter_mut().zip(x.iter()) {
                *mv = drago_curve_fast(xv, inv_max, pow);
            }
            let (a, b) = colour_block(sb, ob, x, m, pre, p.saturation);
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (lo, hi)
    });
    normalise_in_place(out.data_mut(), lo, hi);
    (
        out,
        DragoReport {
            world_adaptation: mean as f64,
            max_adapted: max as f64,
        },
    )
}

/// The display gamma of Drago et al. (Rec. 709-like, as HDR Toolbox `GammaDrago.m`):
/// `slope·x` for `x ≤ start`, else `1.099·x^(0.9/γ) − 0.099`, clamped to [0, 1]. The paper's
/// values are γ = 2.2, slope 4.5, start 0.018 ([`drago_gamma`]); with γ 2.2 the two pieces do not
/// meet (0.081 below the break, 0.114 above), only with γ 2 (Rec. 709's exponent 0.45).
pub fn drago_gamma_with(x: f32, gamma: f32, slope: f32, start: f32) -> f32 {
    let x = if x.is_finite() { x.max(0.0) } else { 0.0 };
    let y = if x <= start {
        slope * x
    } else {
        1.099 * x.powf(0.9 / gamma) - 0.099
    };
    y.clamp(0.0, 1.0)
}

/// [`drago_gamma_with`] at the paper's γ = 2.2, slope 4.5, start 0.018.
pub fn drago_gamma(x: f32) -> f32 {
    drago_gamma_with(x, 2.2, 4.5, 0.018)
}

/// Intervals of the [`drago_gamma_image`] table over the power piece `[0.018, 1]`.
const GAMMA_STEPS: usize = 8192;

/// `(value, slope)` at the table's nodes: the piece `1.099·x^(0.9/2.2) − 0.099` interpolated
/// linearly. Its curvature is largest at the break (|f''| ≈ 160), so the interpolation error is at
/// most h²/8 · 160 ≈ 3e-7 with h = 0.982/8192.
fn gamma_table() -> &'static [[f32; 2]] {
    static TABLE: std::sync::OnceLock<Vec<[f32; 2]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let h = (1.0 - 0.018) / GAMMA_STEPS as f64;
        let f = |x: f64| 1.099 * x.powf(0.9 / 2.2) - 0.099;
        (0..=GAMMA_STEPS)
            .map(|i| {
                let x = 0.018 + h * i as f64;
                [f(x) as f32, ((f(x + h) - f(x)) / h * h) as f32]
            })
            .collect()
    })
}

/// Applies [`drago_gamma`] to every value: a picture ready for 8-bit quantisation with
/// `Encoding::Linear`. The power piece comes from an interpolated table (one look-up per value
/// instead of a `powf`): within 1e-6 of [`drago_gamma`] (tested).
pub fn drago_gamma_image(img: &Radiance) -> Radiance {
    let mut out = img.clone();
    drago_gamma_in_place(&mut out);
    out
}

/// [`drago_gamma_image`] without a new image (the operator's output is encoded where it lies).
pub fn drago_gamma_in_place(img: &mut Radiance) {
    let t = gamma_table();
    let inv_h = GAMMA_STEPS as f32 / (1.0 - 0.018);
    img.data_mut().par_chunks_mut(1 << 14).for_each(|c| {
        for v in c {
            // Values above 1 encode to 1, as drago_gamma clamps.
            let x = clean(*v).min(1.0);
            let u = ((x - 0.018) * inv_h).max(0.0);
            let i = (u as usize).min(GAMMA_STEPS - 1);
            let [a, d] = t[i];
            let p = a + (u - i as f32) * d;
            let y = if x <= 0.018 { 4.5 * x } else { p };
            *v = y.clamp(0.0, 1.0);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devlin::tests::{minmax, wide_image};

    /// Drago with `std` functions in separate full-image passes (the implementation before the
    /// fused one): the reference of the fast path.
    fn reference(img: &Radiance, p: &DragoParams) -> Vec<f32> {
        let cleanv = |v: f32| if v.is_finite() && v > 0.0 { v } else { 0.0 };
        let lum_of = |v: &[f32], w: [f32; 3]| -> Vec<f32> {
            v.chunks(3)
                .map(|c| cleanv(w[0] * c[0] + w[1] * c[1] + w[2] * c[2]))
                .collect()
        };
        let colour = |v: &[f32], li: &[f32], lo: &[f32], s: f32| -> Vec<f32> {
            let mut out = v.to_vec();
            for ((px, &a), &b) in out.chunks_mut(3).zip(li).zip(lo) {
                for x in px {
                    let r = if a > 0.0 { (*x / a).max(0.0) } else { 0.0 };
                    let c = r.powf(s) * b;
                    *x = if c.is_finite() { c.max(0.0) } else { 0.0 };
                }
            }
            out
        };
        let pw = bias_power(p.bias) as f32;
        match p.mode {
            DragoMode::Paper => {
                let lum = lum_of(img.data(), REC709);
                let n = lum.len() as f64;
                let lwa = (lum
                    .iter()
                    .map(|&l| (p.delta as f64 + l as f64).ln())
                    .sum::<f64>()
                    / n)
                    .exp()
                    / p.exposure as f64;
                let max_a = lum.iter().cloned().fold(0f32, f32::max) as f64 / lwa;
                let pre = (p.ld_max as f64 * 0.01 / (max_a + 1.0).log10()) as f32;
                let out: Vec<f32> = lum
                    .iter()
                    .map(|&l| pre * drago_curve(l * (1.0 / lwa) as f32, (1.0 / max_a) as f32, pw))
                    .collect();
                colour(img.data(), &lum, &out, p.saturation)
            }
            DragoMode::OpenCv => {
                let mut v = img.data().to_vec();
                minmax(&mut v);
                let g = lum_of(&v, OPENCV_GREY);
                let n = g.len() as f64;
                let mean =
                    (g.iter().map(|&x| (x.max(1e-4) as f64).ln()).sum::<f64>() / n).exp() as f32;
                let a: Vec<f32> = g.iter().map(|&x| x / mean).collect();
                let max = a.iter().cloned().fold(0f32, f32::max);
                let m: Vec<f32> = a.iter().map(|&x| drago_curve(x, 1.0 / max, pw)).collect();
                let mut out = colour(&v, &a, &m, p.saturation);
                minmax(&mut out);
                out
            }
        }
    }

    #[test]
    fn fast_path_matches_the_std_reference() {
        let img = wide_image();
        for mode in [DragoMode::Paper, DragoMode::OpenCv] {
            for (bias, saturation) in [(0.85, 1.0), (0.7, 0.8), (0.95, 0.0)] {
                let p = DragoParams {
                    bias,
                    saturation,
                    mode,
                    ..Default::default()
                };
                let (out, _) = drago(&img, &p);
                let want = reference(&img, &p);
                // Relative to the value (the paper mode's colour channels exceed 1).
                let worst = out
                    .data()
                    .iter()
                    .zip(&want)
                    .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
                    .fold(0f32, f32::max);
                eprintln!("{mode:?} bias {bias} s {saturation}: max |fast − std| {worst:e}");
                assert!(worst < 2e-6, "{mode:?} {bias} {saturation}: {worst:e}");
            }
        }
        // The curve alone, over 8 decades of adapted luminance.
        let mut worst = 0f64;
        for i in 0..=4000 {
            let x = 10f32.powf(-4.0 + 8.0 * i as f32 / 4000.0);
            let (a, b) = (
                drago_curve_fast(x, 1e-4, 0.234),
                drago_curve(x, 1e-4, 0.234),
            );
            worst = worst.max(((a as f64) / (b as f64) - 1.0).abs());
        }
        assert!(worst < 1e-6, "curve: {worst:e}");
    }

    #[test]
    fn gamma_image_matches_the_scalar_gamma() {
        let v: Vec<f32> = (0..3000).map(|i| i as f32 / 2500.0 - 0.1).collect();
        let img = Radiance::from_vec(1000, 1, 3, v).unwrap();
        let out = drago_gamma_image(&img);
        for (o, x) in out.data().iter().zip(img.data()) {
            assert!(
                (o - drago_gamma(*x)).abs() < 1e-6,
                "{x}: {o} vs {}",
                drago_gamma(*x)
            );
        }
    }

    #[test]
    fn paper_formula_by_hand() {
        // Grey luminances 1, 4, 16: log-average 4, adapted 0.25, 1, 4 with max 4.
        let img = Radiance::from_vec(3, 1, 1, vec![1.0, 4.0, 16.0]).unwrap();
        let p = DragoParams {
            delta: 0.0,
            ..Default::default()
        };
        let (out, rep) = drago(&img, &p);
        // The log-average sums f32 logarithms (fastmath::ln, ~1e-7 per term) in f64.
        assert!((rep.world_adaptation - 4.0).abs() < 2e-6 && (rep.max_adapted - 4.0).abs() < 2e-6);
        let pw = 0.85f64.ln() / 0.5f64.ln();
        let f = |x: f64| (x + 1.0).ln() / (2.0 + 8.0 * (x / 4.0).powf(pw)).ln() / 5f64.log10();
        for (o, x) in out.data().iter().zip([0.25, 1.0, 4.0]) {
            assert!((*o as f64 - f(x)).abs() < 1e-6, "{o} vs {}", f(x));
        }
        // The maximum maps to L_dmax/100.
        assert!((out.data()[2] - 1.0).abs() < 1e-6);
        let (half, _) = drago(
            &img,
            &DragoParams {
                ld_max: 50.0,
                delta: 0.0,
                ..Default::default()
            },
        );
        assert!((half.data()[1] - 0.5 * out.data()[1]).abs() < 1e-6);
    }

    #[test]
    fn higher_bias_darkens_and_curve_is_monotone() {
        let lum: Vec<f32> = (0..200).map(|i| 1.07f32.powi(i) * 1e-3).collect();
        let img = Radiance::from_vec(200, 1, 1, lum).unwrap();
        let run = |b| {
            drago(
                &img,
                &DragoParams {
                    bias: b,
                    ..Default::default()
                },
            )
            .0
        };
        let (lo, mid, hi) = (run(0.7), run(0.85), run(0.95));
        // Monotone at the useful biases over these 5.8 decades; not for low biases: the
        // denominator's growth wins near the top (a property of the formula).
        assert!(mid.data().windows(2).all(|w| w[1] > w[0]));
        assert!(hi.data().windows(2).all(|w| w[1] > w[0]));
        assert!(!lo.data().windows(2).all(|w| w[1] > w[0]));
        // All but the maximum (which maps to 1 for any bias) are darker with the higher bias.
        for (a, b) in lo.data().iter().zip(hi.data()).take(199) {
            assert!(b < a, "{b} !< {a}");
        }
    }

    #[test]
    fn opencv_mode_spans_zero_to_one() {
        let img = Radiance::from_vec(
            2,
            2,
            3,
            vec![0.1, 0.2, 0.3, 1.0, 2.0, 3.0, 5.0, 5.0, 5.0, 0.0, 0.01, 0.02],
        )
        .unwrap();
        let (out, _) = drago(
            &img,
            &DragoParams {
                mode: DragoMode::OpenCv,
                ..Default::default()
            },
        );
        let (mn, mx) = out
            .data()
            .iter()
            .fold((f32::MAX, f32::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
        assert!(mn.abs() < 1e-6 && (mx - 1.0).abs() < 1e-6);
    }

    #[test]
    fn gamma_values_by_hand() {
        assert!((drago_gamma(0.01) - 0.045).abs() < 1e-7);
        assert!((drago_gamma(1.0) - 1.0).abs() < 1e-6);
        assert_eq!(drago_gamma(2.0), 1.0);
        let expect = 1.099 * 0.5f64.powf(0.9 / 2.2) - 0.099;
        assert!((drago_gamma(0.5) as f64 - expect).abs() < 1e-6);
        // With γ 2.2 the pieces do not meet at 0.018 (0.081 vs 0.114): the constants are
        // Rec. 709's, whose exponent is 0.45 = 0.9/2.
        let jump = drago_gamma(0.018_01) - drago_gamma(0.018);
        assert!((jump - 0.0326).abs() < 1e-3, "{jump}");
        assert!((drago_gamma_with(0.018_01, 2.0, 4.5, 0.018) - 0.081).abs() < 1e-3);
    }
}
