//! Mantiuk, Myszkowski & Seidel 2006, "A perceptual framework for contrast processing of high
//! dynamic range images" (ACM TAP 3(3)): tone mapping in the contrast domain (REFERENCE §5.3).
//!
//! Pipeline of [`mantiuk06`]:
//!
//! 1. `Y = log10 L` (Rec. 709 luminance, clipped below at `1e-7·L_max` as pfstools does).
//! 2. A multi-resolution *contrast pyramid* ([`ContrastPyramid`]): forward x/y differences of
//!    `Y` on every level of an area-averaging pyramid (each level half the size of the one above,
//!    down to `min_level_size` pixels).
//! 3. Transducer `G → R` ([`Transducer`]), a perceptually linear response.
//! 4. Contrast mapping `R' = k·R` or contrast equalisation (`R'` proportional to the rank of
//!    `|R|` among all gradients), see [`ContrastProcessing`].
//! 5. Inverse transducer `R' → G'`.
//! 6. Reconstruction: the `Y'` whose pyramid gradients best match `G'` in weighted least squares,
//!    weights `1/ΔG(G') = 1/(0.038737·max(|G'|, 0.001)^0.537756)` (the discrimination
//!    threshold), solved with conjugate gradients from `Y` as the first guess.
//! 7. Output as pfstools: the 0.1th–99.9th percentiles of `Y'` are mapped to `[-2.3, 0]`
//!    log10 units (`display_range`), `L' = 10^Y'`, colour re-applied with saturation `s`:
//!    `C' = (C/L)^s·L'`.
//!
//! **Output**: display-linear relative luminance, 1 = display white (the 99.9th percentile);
//! values above 1 and below `10^-2.3` are not clipped. Like pfstools' output ("requires gamma
//! correction") it still needs the display encoding: [`encode_u8`](crate::encode_u8) with
//! [`Encoding::Srgb`](crate::Encoding::Srgb) or `Gamma(2.2)` (`pfsgamma -g 2.2`).
//!
//! Differences from the reference implementation (`pfstmo_mantiuk06`, pfstools 2.x):
//! - Default contrast factor 0.3 as in the paper and the man page; pfstools' code uses 0.1 when
//!   neither `-f` nor `-e` is given ([`Mantiuk06Params::pfstools`]).
//! - Transducer: pfstools interpolates a 107-entry table `W = 10^|G| − 1 → R`. We integrate the
//!   paper's discrimination threshold instead: `T(G) = ∫ dG/ΔG` with
//!   `ΔG(G) = max(log10 1.01, 0.038737·G^0.537756)` (a 1 % detection floor under the paper's
//!   simplified threshold), in closed form with an exact inverse, normalised to `R = 1` at
//!   `G = 4` (10⁴:1, the range of the pfstools table). It has ≈101 JNDs up to `G = 4` where the
//!   table has 106 steps; the responses agree within ≈10 %.
//! - pfstools restarts CG after four rising residuals, and its divergence upsampling weighs the
//!   last y term with `dx` (only wrong for odd level sizes). We run plain CG keeping the best
//!   iterate, with the exact transpose of the area downsampling (×4 per level, as pfstools).
//! - Equalisation: pfstools divides by a zero gradient magnitude (NaN at each level's corner);
//!   zero gradients stay zero here.
//! - Output percentiles interpolate between order statistics the usual way (pfstools swaps the
//!   two interpolation weights, a sub-pixel-rank difference).
//!
//! Measured against `pfstmo_mantiuk06 -f 0.3 -s 0.8` (crates/hdrkit/tests/tonemap_mantiuk.rs):
//! pfstools stops unconverged (relative residual 0.042 on OpenCV's image.hdr, 0.066 on
//! memorial.hdr after 200 iterations) where ours reaches 1e-3 in 41 / 52; correlation of log
//! luminance 0.995 / 0.985, of its detail layer 0.997 / 0.995, median display difference after
//! gamma 2.2 0.009 / 0.013. The remaining difference is large-scale (slow CG modes).

use crate::apply_luminance_saturated;
use hdrkit_core::Radiance;
use rayon::prelude::*;

/// Paper's simplified contrast discrimination threshold `ΔG = A·G^B` (log10 units).
const DISC_A: f32 = 0.038737;
const DISC_B: f32 = 0.537756;
/// Smallest |G| used in the reconstruction weights (pfstools' `detectT`).
const WEIGHT_MIN_G: f32 = 0.001;
/// Detection floor of the full transducer: a 1 % Weber contrast, `log10(1.01)`.
const DETECT_G: f64 = 0.004_321_373_782_642_574;
/// Contrast at which responses are normalised to 1 (a 10⁴:1 ratio).
const R_REF_G: f64 = 4.0;
/// The paper's power approximation of the transducer, `T(G) ≈ 54.09288·G^0.41850` (JND units).
const POWER_EXP: f64 = 0.41850;
/// Rows per rayon task on small pyramid levels (avoids scheduling many tiny jobs).
const MIN_ROWS_PER_TASK: usize = 8;

/// Contrast → response transducer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Transducer {
    /// `T(G) = ∫₀^G dg/ΔG(g)` with `ΔG(g) = max(log10 1.01, 0.038737·g^0.537756)`: linear below
    /// `G ≈ 0.0169` (detection), `∝ G^0.462` above (discrimination). Normalised so that
    /// `T(4) = 1`. The default; compresses large contrasts more than small ones, which is what
    /// makes contrast mapping more than a power law.
    #[default]
    Discrimination,
    /// The paper's power approximation `T(G) = 54.09288·G^0.41850`, normalised as the default
    /// (`(G/4)^0.4185`). With it contrast mapping scales every gradient by `k^(1/0.4185)` and
    /// degenerates to the global power law `L^(k^2.39)` (what OpenCV's `TonemapMantiuk` computes).
    PowerLaw,
}

/// Constants of the integrated discrimination transducer.
struct DiscConsts {
    /// Contrast where the power-law threshold reaches the detection floor.
    g0: f64,
    /// `T(g0)` in JNDs.
    t0: f64,
    /// `T(R_REF_G)` in JNDs (the normalisation).
    t_ref: f64,
}

const fn one_minus_b() -> f64 {
    1.0 - DISC_B as f64
}

fn disc_consts() -> &'static DiscConsts {
    static C: std::sync::OnceLock<DiscConsts> = std::sync::OnceLock::new();
    C.get_or_init(compute_disc_consts)
}

fn compute_disc_consts() -> DiscConsts {
    let (a, b) = (DISC_A as f64, DISC_B as f64);
    let g0 = (DETECT_G / a).powf(1.0 / b);
    let t0 = g0 / DETECT_G;
    let t_ref = t0 + (R_REF_G.powf(1.0 - b) - g0.powf(1.0 - b)) / (a * (1.0 - b));
    DiscConsts { g0, t0, t_ref }
}

impl Transducer {
    /// Response `R = T(|G|)·sign(G)` to a log10 contrast `G` (1 = the response to a 10⁴:1 edge).
    pub fn response(self, g: f32) -> f32 {
        let m = (g.abs() as f64).min(1e6);
        let r = match self {
            Transducer::Discrimination => {
                let c = disc_consts();
                let t = if m <= c.g0 {
                    m / DETECT_G
                } else {
                    c.t0 + (m.powf(one_minus_b()) - c.g0.powf(one_minus_b()))
                        / (DISC_A as f64 * one_minus_b())
                };
                t / c.t_ref
            }
            Transducer::PowerLaw => (m / R_REF_G).powf(POWER_EXP),
        };
        (r as f32).copysign(g)
    }

    /// Log10 contrast `G = T⁻¹(|R|)·sign(R)`, the exact inverse of [`response`](Self::response).
    pub fn contrast(self, r: f32) -> f32 {
        let m = r.abs() as f64;
        let g = match self {
            Transducer::Discrimination => {
                let c = disc_consts();
                let t = m * c.t_ref;
                if t <= c.t0 {
                    t * DETECT_G
                } else {
                    ((t - c.t0) * DISC_A as f64 * one_minus_b() + c.g0.powf(one_minus_b()))
                        .powf(1.0 / one_minus_b())
                }
            }
            Transducer::PowerLaw => R_REF_G * m.powf(1.0 / POWER_EXP),
        };
        (g as f32).copysign(r)
    }
}

/// What is done to the responses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContrastProcessing {
    /// Contrast mapping `R' = factor·R` (0 < factor ≤ 1; lower = stronger compression, sharper
    /// look). pfstools `-f`.
    Mapping {
        /// Scale of the responses. Paper and man page 0.3; pfstools' code default 0.1.
        factor: f32,
    },
    /// Contrast equalisation: each gradient's response magnitude becomes
    /// `factor·rank(|R|)/count` over all levels, flattening the histogram of contrast
    /// (0.1 very sharp … 1 less sharp). pfstools `-e`.
    Equalization {
        /// Response given to the largest contrast.
        factor: f32,
    },
}

/// Parameters of [`mantiuk06`]; defaults follow the paper and the pfstools man page.
#[derive(Clone, Debug, PartialEq)]
pub struct Mantiuk06Params {
    /// Contrast mapping (default, factor 0.3) or equalisation.
    pub processing: ContrastProcessing,
    /// Colour saturation exponent `s` in `C' = (C/L)^s·L'`. Default 0.8 (pfstools).
    pub saturation: f32,
    /// Transducer. Default [`Transducer::Discrimination`].
    pub transducer: Transducer,
    /// Conjugate-gradient iteration limit. Default 200 (pfstools).
    pub max_iterations: usize,
    /// Stop when `‖b − Ax‖/‖b‖` falls below this. Default 1e-3 (pfstools).
    pub tolerance: f32,
    /// The pyramid stops before a level narrower or lower than this. Default 3 (pfstools).
    pub min_level_size: usize,
    /// Log10 display range the 0.1–99.9 percentile range is mapped to, ending at 0. Default 2.3
    /// (pfstools, ≈200:1).
    pub display_range: f32,
    /// Percentile cut at each end of the output normalisation. Default 0.1 (pfstools).
    pub cut_percent: f32,
}

impl Default for Mantiuk06Params {
    fn default() -> Self {
        Mantiuk06Params {
            processing: ContrastProcessing::Mapping { factor: 0.3 },
            saturation: 0.8,
            transducer: Transducer::Discrimination,
            max_iterations: 200,
            tolerance: 1e-3,
            min_level_size: 3,
            display_range: 2.3,
            cut_percent: 0.1,
        }
    }
}

impl Mantiuk06Params {
    /// What `pfstmo_mantiuk06` does without options: the defaults with contrast factor 0.1.
    pub fn pfstools() -> Self {
        Mantiuk06Params {
            processing: ContrastProcessing::Mapping { factor: 0.1 },
            ..Default::default()
        }
    }
}

/// Figures of one application.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Mantiuk06Report {
    /// Pyramid levels used (0 for an image smaller than `min_level_size`).
    pub levels: usize,
    /// Conjugate-gradient iterations run.
    pub iterations: usize,
    /// `‖b − Ax‖/‖b‖` of the returned solution (0 when there is no contrast to reproduce).
    pub relative_residual: f32,
    /// Whether `relative_residual` reached the tolerance.
    pub converged: bool,
    /// The low and high percentiles (`cut_percent`) of the reconstructed log10 luminance: they
    /// become `-display_range` and 0.
    pub log_range: (f32, f32),
}

/// Tone maps `img` with the contrast-domain operator; returns display-linear values (see the
/// module documentation) and the solver's figures.
pub fn mantiuk06(img: &Radiance, p: &Mantiuk06Params) -> (Radiance, Mantiuk06Report) {
    let (w, h) = (img.width(), img.height());
    let lum = clipped_luminance(img);
    let log_lum: Vec<f32> = lum.par_iter().map(|&l| l.log10()).collect();
    let (y, report) = mantiuk06_log_luminance(&log_lum, w, h, p);
    let (lo, hi) = report.log_range;
    let d = p.display_range;
    let span = hi - lo;
    let out_l: Vec<f32> = y
        .par_iter()
        .map(|&v| {
            // A flat result has no range to stretch: put it mid-way in the display range.
            let t = if span > 1e-6 { (v - lo) / span } else { 0.5 };
            10f32.powf(t * d - d)
        })
        .collect();
    (
        apply_luminance_saturated(img, &lum, &out_l, p.saturation),
        report,
    )
}

/// Luminance clipped below at `1e-7·max` (pfstools), non-finite values replaced by the clip.
fn clipped_luminance(img: &Radiance) -> Vec<f32> {
    let mut lum = img.luminance();
    let max = lum
        .par_iter()
        .copied()
        .filter(|v| v.is_finite())
        .reduce(|| 0.0, f32::max);
    let clip = (1e-7 * max).max(f32::MIN_POSITIVE);
    lum.par_iter_mut().for_each(|l| {
        *l = if l.is_finite() { l.max(clip) } else { clip };
    });
    lum
}

/// The contrast-domain core on a log10 luminance map (row-major `width × height`): steps 2–6 of
/// the module documentation. Returns the reconstructed log10 luminance (same size; its absolute
/// level is arbitrary) and the report, whose `log_range` holds its `cut_percent` percentiles.
///
/// # Panics
/// When `log_lum.len() != width·height`.
pub fn mantiuk06_log_luminance(
    log_lum: &[f32],
    width: usize,
    height: usize,
    p: &Mantiuk06Params,
) -> (Vec<f32>, Mantiuk06Report) {
    assert_eq!(log_lum.len(), width * height, "log luminance size");
    let mut pyramid = ContrastPyramid::new(log_lum, width, height, p.min_level_size);
    let levels = pyramid.levels.len();
    let mut x = log_lum.to_vec();
    let (mut iterations, mut residual, mut converged) = (0, 0.0, true);
    if levels > 0 {
        process_contrast(&mut pyramid, p);
        let mut op = Operator::new(&pyramid);
        let b = op.rhs(&pyramid);
        drop(pyramid);
        let cg = conjugate_gradients(&mut op, &b, &mut x, p.max_iterations, p.tolerance);
        iterations = cg.0;
        residual = cg.1;
        converged = residual <= p.tolerance;
    }
    let cut = p.cut_percent.clamp(0.0, 50.0) as f64;
    let r = hdrkit_core::stats::percentiles(&x, &[cut, 100.0 - cut]).unwrap_or(vec![0.0, 0.0]);
    let report = Mantiuk06Report {
        levels,
        iterations,
        relative_residual: residual,
        converged,
        log_range: (r[0] as f32, r[1] as f32),
    };
    (x, report)
}

/// Transducer, mapping/equalisation and inverse transducer on every gradient (steps 3–5).
fn process_contrast(pyr: &mut ContrastPyramid, p: &Mantiuk06Params) {
    let t = p.transducer;
    let all = |pyr: &mut ContrastPyramid, f: &(dyn Fn(f32) -> f32 + Sync)| {
        for l in pyr.levels.iter_mut() {
            l.gx.par_iter_mut()
                .chain(l.gy.par_iter_mut())
                .with_min_len(4096)
                .for_each(|g| *g = f(*g));
        }
    };
    match p.processing {
        ContrastProcessing::Mapping { factor } => {
            all(pyr, &|g| t.contrast(factor * t.response(g)));
        }
        ContrastProcessing::Equalization { factor } => {
            all(pyr, &|g| t.response(g));
            equalize(pyr, factor);
            all(pyr, &|r| t.contrast(r));
        }
    }
}

/// Contrast equalisation on responses: `|R'| = factor·rank(|R|)/count` over all levels, keeping
/// each gradient's direction. Ranks come from one parallel sort of the magnitudes.
fn equalize(pyr: &mut ContrastPyramid, factor: f32) {
    let mut mags: Vec<(f32, u32)> = Vec::with_capacity(pyr.gradient_count());
    for l in &pyr.levels {
        let base = mags.len() as u32;
        mags.extend(
            l.gx.iter()
                .zip(&l.gy)
                .enumerate()
                .map(|(i, (x, y))| (x.hypot(*y), base + i as u32)),
        );
    }
    mags.par_sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let n = mags.len() as f32;
    let mut scale = vec![0f32; mags.len()];
    for (rank, &(m, i)) in mags.iter().enumerate() {
        scale[i as usize] = if m > 0.0 {
            factor * rank as f32 / n / m
        } else {
            0.0
        };
    }
    let mut off = 0;
    for l in pyr.levels.iter_mut() {
        let s = &scale[off..off + l.gx.len()];
        l.gx.par_iter_mut()
            .zip(l.gy.par_iter_mut())
            .zip(s.par_iter())
            .for_each(|((x, y), s)| {
                *x *= s;
                *y *= s;
            });
        off += l.gx.len();
    }
}

/// One level of a [`ContrastPyramid`].
#[derive(Clone, Debug, PartialEq)]
pub struct ContrastLevel {
    /// Level width in pixels.
    pub width: usize,
    /// Level height in pixels.
    pub height: usize,
    /// `Y(x+1, y) − Y(x, y)`; 0 in the last column.
    pub gx: Vec<f32>,
    /// `Y(x, y+1) − Y(x, y)`; 0 in the last row.
    pub gy: Vec<f32>,
}

/// Forward differences of a log10 luminance on every level of an area-averaging pyramid: level
/// 0 is the input, level k+1 averages level k over pixels `⌊n/2⌋` times wider (`2` for even
/// sizes, `n/⌊n/2⌋` for odd ones), down to levels of at least `min_size` pixels each way.
#[derive(Clone, Debug, PartialEq)]
pub struct ContrastPyramid {
    /// Finest first.
    pub levels: Vec<ContrastLevel>,
}

impl ContrastPyramid {
    /// Builds the pyramid of `log_lum` (row-major `width × height`).
    ///
    /// # Panics
    /// When `log_lum.len() != width·height`.
    pub fn new(log_lum: &[f32], width: usize, height: usize, min_size: usize) -> Self {
        assert_eq!(log_lum.len(), width * height, "log luminance size");
        let sizes = level_sizes(width, height, min_size);
        let mut levels = Vec::with_capacity(sizes.len());
        let mut cur = log_lum.to_vec();
        let mut next = Vec::new();
        let mut tmp = Vec::new();
        for (k, &(w, h)) in sizes.iter().enumerate() {
            let mut gx = vec![0f32; w * h];
            let mut gy = vec![0f32; w * h];
            gradients(&cur, w, h, &mut gx, &mut gy);
            levels.push(ContrastLevel {
                width: w,
                height: h,
                gx,
                gy,
            });
            if let Some(&(w2, h2)) = sizes.get(k + 1) {
                let (rx, ry) = (Resample::new(w, w2), Resample::new(h, h2));
                next.resize(w2 * h2, 0.0);
                tmp.resize(h * w2, 0.0);
                downsample(&cur, w, h, &rx, &ry, &mut tmp, &mut next);
                std::mem::swap(&mut cur, &mut next);
            }
        }
        ContrastPyramid { levels }
    }

    /// Gradients (per direction) over all levels.
    pub fn gradient_count(&self) -> usize {
        self.levels.iter().map(|l| l.gx.len()).sum()
    }
}

fn level_sizes(mut w: usize, mut h: usize, min_size: usize) -> Vec<(usize, usize)> {
    let min = min_size.max(2);
    let mut v = Vec::new();
    while w >= min && h >= min {
        v.push((w, h));
        w /= 2;
        h /= 2;
    }
    v
}

/// Forward differences, zero in the last column / row.
fn gradients(y: &[f32], w: usize, h: usize, gx: &mut [f32], gy: &mut [f32]) {
    gx.par_chunks_mut(w)
        .zip(gy.par_chunks_mut(w))
        .enumerate()
        .with_min_len(MIN_ROWS_PER_TASK)
        .for_each(|(i, (rx, ry))| {
            let row = &y[i * w..(i + 1) * w];
            for j in 0..w - 1 {
                rx[j] = row[j + 1] - row[j];
            }
            rx[w - 1] = 0.0;
            if i + 1 < h {
                let below = &y[(i + 1) * w..(i + 2) * w];
                for j in 0..w {
                    ry[j] = below[j] - row[j];
                }
            } else {
                ry.fill(0.0);
            }
        });
}

/// One-dimensional area resampling between `fine` and `coarse = ⌊fine/2⌋` samples: coarse
/// sample j covers `[j·r, (j+1)·r)` fine pixels, `r = fine/coarse`.
#[derive(Clone, Debug)]
struct Resample {
    /// Per coarse sample: first fine pixel, count (≤ 4), weights `overlap / r` (sum 1).
    down: Vec<(u32, u32, [f32; 4])>,
    /// Per fine pixel: first coarse sample and the overlaps with it and the next (sum 1). This
    /// is `r ·` the transpose of `down`, so the level operators stay symmetric.
    up: Vec<(u32, [f32; 2])>,
}

impl Resample {
    fn new(fine: usize, coarse: usize) -> Self {
        let r = fine as f64 / coarse as f64;
        let mut down = Vec::with_capacity(coarse);
        let mut up = vec![(u32::MAX, [0f32; 2]); fine];
        for j in 0..coarse {
            // Boundaries as exact quotients, so even sizes give exact 2-pixel boxes.
            let edge = |j: usize| (j * fine) as f64 / coarse as f64;
            let (a, b) = (edge(j), edge(j + 1));
            let first = a.floor() as usize;
            let last = ((b.ceil() as usize).min(fine)).max(first + 1);
            let mut wts = [0f32; 4];
            let mut n = 0;
            for (k, i) in (first..last).enumerate() {
                let ov = (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0);
                if ov <= 1e-9 {
                    continue;
                }
                wts[k] = (ov / r) as f32;
                n = k + 1;
                let u = &mut up[i];
                if u.0 == u32::MAX {
                    *u = (j as u32, [ov as f32, 0.0]);
                } else {
                    u.1[1] = ov as f32;
                }
            }
            down.push((first as u32, n as u32, wts));
        }
        Resample { down, up }
    }
}

/// Area downsampling `src (w×h) → dst (w2×h2)` through `tmp (h×w2)`: rows first, then columns.
fn downsample(
    src: &[f32],
    w: usize,
    h: usize,
    rx: &Resample,
    ry: &Resample,
    tmp: &mut [f32],
    dst: &mut [f32],
) {
    let w2 = rx.down.len();
    tmp[..h * w2]
        .par_chunks_mut(w2)
        .enumerate()
        .with_min_len(MIN_ROWS_PER_TASK)
        .for_each(|(y, out)| {
            let row = &src[y * w..(y + 1) * w];
            for (o, &(s, n, wt)) in out.iter_mut().zip(&rx.down) {
                let s = s as usize;
                *o = (0..n as usize).map(|t| wt[t] * row[s + t]).sum();
            }
        });
    let tmp = &tmp[..h * w2];
    dst.par_chunks_mut(w2)
        .zip(ry.down.par_iter())
        .with_min_len(MIN_ROWS_PER_TASK)
        .for_each(|(out, &(s, n, wt))| {
            out.fill(0.0);
            for t in 0..n as usize {
                let row = &tmp[(s as usize + t) * w2..(s as usize + t + 1) * w2];
                for (o, v) in out.iter_mut().zip(row) {
                    *o += wt[t] * v;
                }
            }
        });
}

/// `fine (w×h) += U·coarse (w2×h2)` with `U` the transposed area downsampling scaled to a
/// partition of unity, through `tmp (h×w2)`: columns first, then rows.
fn upsample_add(
    coarse: &[f32],
    w2: usize,
    rx: &Resample,
    ry: &Resample,
    tmp: &mut [f32],
    fine: &mut [f32],
) {
    let h = ry.up.len();
    let w = rx.up.len();
    tmp[..h * w2]
        .par_chunks_mut(w2)
        .zip(ry.up.par_iter())
        .with_min_len(MIN_ROWS_PER_TASK)
        .for_each(|(out, &(j, ov))| {
            let j = j as usize;
            let r0 = &coarse[j * w2..(j + 1) * w2];
            if ov[1] > 0.0 {
                let r1 = &coarse[(j + 1) * w2..(j + 2) * w2];
                for ((o, a), b) in out.iter_mut().zip(r0).zip(r1) {
                    *o = ov[0] * a + ov[1] * b;
                }
            } else {
                for (o, a) in out.iter_mut().zip(r0) {
                    *o = ov[0] * a;
                }
            }
        });
    let tmp = &tmp[..h * w2];
    fine.par_chunks_mut(w)
        .enumerate()
        .with_min_len(MIN_ROWS_PER_TASK)
        .for_each(|(i, out)| {
            let row = &tmp[i * w2..(i + 1) * w2];
            for (o, &(j, ov)) in out.iter_mut().zip(&rx.up) {
                let j = j as usize;
                let mut v = ov[0] * row[j];
                if ov[1] > 0.0 {
                    v += ov[1] * row[j + 1];
                }
                *o += v;
            }
        });
}

/// `out = Dᵀ f` for a field `f = (fx, fy)` of forward differences (zero in the last column /
/// row): `out(i,j) = fx(i,j−1) − fx(i,j) + fy(i−1,j) − fy(i,j)`. When `x` is given the field is
/// `f = c ⊙ D x` computed on the fly (the operator); otherwise `(cx, cy)` is the field itself.
fn apply_dt(x: Option<&[f32]>, cx: &[f32], cy: &[f32], w: usize, h: usize, out: &mut [f32]) {
    out.par_chunks_mut(w)
        .enumerate()
        .with_min_len(MIN_ROWS_PER_TASK)
        .for_each(|(i, o)| {
            let c_row = &cx[i * w..(i + 1) * w];
            let cy_row = &cy[i * w..(i + 1) * w];
            let cy_up = (i > 0).then(|| &cy[(i - 1) * w..i * w]);
            match x {
                Some(x) => {
                    let xr = &x[i * w..(i + 1) * w];
                    let xd = (i + 1 < h).then(|| &x[(i + 1) * w..(i + 2) * w]);
                    let xu = (i > 0).then(|| &x[(i - 1) * w..i * w]);
                    let mut fx_left = 0.0;
                    for j in 0..w {
                        let fx = if j + 1 < w {
                            c_row[j] * (xr[j + 1] - xr[j])
                        } else {
                            0.0
                        };
                        let fy = xd.map_or(0.0, |d| cy_row[j] * (d[j] - xr[j]));
                        let fy_up = match (xu, cy_up) {
                            (Some(u), Some(c)) => c[j] * (xr[j] - u[j]),
                            _ => 0.0,
                        };
                        o[j] = fx_left - fx + fy_up - fy;
                        fx_left = fx;
                    }
                }
                None => {
                    let mut fx_left = 0.0;
                    for j in 0..w {
                        let fx = if j + 1 < w { c_row[j] } else { 0.0 };
                        let fy = if i + 1 < h { cy_row[j] } else { 0.0 };
                        let fy_up = cy_up.map_or(0.0, |c| c[j]);
                        o[j] = fx_left - fx + fy_up - fy;
                        fx_left = fx;
                    }
                }
            }
        });
}

/// The normal-equations operator `A = Σ_k U_k Dᵀ C_k D S_k` (S_k: area downsampling to level k,
/// U_k: its partition-of-unity transpose, C_k: the weights), symmetric positive semi-definite
/// (constants are its null space). Buffers are allocated once.
struct Operator {
    sizes: Vec<(usize, usize)>,
    /// `rs[k]` resamples between levels k and k+1 (x, y).
    rs: Vec<(Resample, Resample)>,
    cx: Vec<Vec<f32>>,
    cy: Vec<Vec<f32>>,
    /// Downsampled copies of the argument (index 0 unused: the argument itself).
    xs: Vec<Vec<f32>>,
    /// Per-level results (index 0 unused: the output).
    acc: Vec<Vec<f32>>,
    tmp: Vec<f32>,
}

impl Operator {
    fn new(pyr: &ContrastPyramid) -> Self {
        let sizes: Vec<(usize, usize)> = pyr.levels.iter().map(|l| (l.width, l.height)).collect();
        let rs = sizes
            .windows(2)
            .map(|s| (Resample::new(s[0].0, s[1].0), Resample::new(s[0].1, s[1].1)))
            .collect();
        let weight = |g: &Vec<f32>| -> Vec<f32> {
            g.par_iter()
                .map(|g| 1.0 / (DISC_A * g.abs().max(WEIGHT_MIN_G).powf(DISC_B)))
                .collect()
        };
        let cx = pyr.levels.iter().map(|l| weight(&l.gx)).collect();
        let cy = pyr.levels.iter().map(|l| weight(&l.gy)).collect();
        let bufs = |skip_first: bool| -> Vec<Vec<f32>> {
            sizes
                .iter()
                .enumerate()
                .map(|(k, &(w, h))| {
                    if k == 0 && skip_first {
                        Vec::new()
                    } else {
                        vec![0f32; w * h]
                    }
                })
                .collect()
        };
        let tmp_len = sizes.windows(2).map(|s| s[0].1 * s[1].0).max().unwrap_or(0);
        Operator {
            xs: bufs(true),
            acc: bufs(true),
            tmp: vec![0f32; tmp_len],
            sizes,
            rs,
            cx,
            cy,
        }
    }

    /// `b = Σ_k U_k Dᵀ (C_k ⊙ G'_k)`.
    fn rhs(&mut self, pyr: &ContrastPyramid) -> Vec<f32> {
        let (w0, h0) = self.sizes[0];
        let mut b = vec![0f32; w0 * h0];
        let fields: Vec<(Vec<f32>, Vec<f32>)> = pyr
            .levels
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let m = |g: &[f32], c: &[f32]| g.par_iter().zip(c).map(|(g, c)| g * c).collect();
                (m(&l.gx, &self.cx[k]), m(&l.gy, &self.cy[k]))
            })
            .collect();
        self.accumulate(&mut b, |k, out| {
            let (w, h) = (pyr.levels[k].width, pyr.levels[k].height);
            apply_dt(None, &fields[k].0, &fields[k].1, w, h, out);
        });
        b
    }

    /// `out = A x`.
    fn apply(&mut self, x: &[f32], out: &mut [f32]) {
        for k in 1..self.sizes.len() {
            let (w, h) = self.sizes[k - 1];
            let (rx, ry) = &self.rs[k - 1];
            let (done, rest) = self.xs.split_at_mut(k);
            let src: &[f32] = if k == 1 { x } else { &done[k - 1] };
            downsample(src, w, h, rx, ry, &mut self.tmp, &mut rest[0]);
        }
        let xs = std::mem::take(&mut self.xs);
        let (cx, cy) = (std::mem::take(&mut self.cx), std::mem::take(&mut self.cy));
        let sizes = self.sizes.clone();
        self.accumulate(out, |k, o| {
            let (w, h) = sizes[k];
            let xk: &[f32] = if k == 0 { x } else { &xs[k] };
            apply_dt(Some(xk), &cx[k], &cy[k], w, h, o);
        });
        self.xs = xs;
        self.cx = cx;
        self.cy = cy;
    }

    /// `out = Σ_k U_k local_k`, coarsest first: level k's result is its own term plus the
    /// upsampled sum of the coarser ones.
    fn accumulate(&mut self, out: &mut [f32], mut local: impl FnMut(usize, &mut [f32])) {
        let n = self.sizes.len();
        for k in (0..n).rev() {
            let (lower, upper) = self.acc.split_at_mut(k + 1);
            let dst: &mut [f32] = if k == 0 { &mut *out } else { &mut lower[k] };
            local(k, dst);
            if k + 1 < n {
                let (rx, ry) = &self.rs[k];
                upsample_add(&upper[0], self.sizes[k + 1].0, rx, ry, &mut self.tmp, dst);
            }
        }
    }
}

fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.par_iter()
        .zip(b)
        .with_min_len(4096)
        .map(|(a, b)| *a as f64 * *b as f64)
        .sum()
}

/// Conjugate gradients on `A x = b` from the given `x`; keeps the iterate with the smallest
/// residual. Returns (iterations, `‖b − Ax‖/‖b‖` of the result).
fn conjugate_gradients(
    op: &mut Operator,
    b: &[f32],
    x: &mut [f32],
    max_iter: usize,
    tol: f32,
) -> (usize, f32) {
    let n = b.len();
    let bb = dot(b, b);
    if bb <= 0.0 {
        return (0, 0.0);
    }
    let mut r = vec![0f32; n];
    op.apply(x, &mut r);
    r.par_iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
    let mut rr = dot(&r, &r);
    let mut p = r.clone();
    let mut ap = vec![0f32; n];
    let mut best = x.to_vec();
    let mut best_rr = rr;
    let tol2 = (tol as f64).powi(2);
    let mut it = 0;
    while it < max_iter && best_rr / bb > tol2 {
        op.apply(&p, &mut ap);
        let pap = dot(&p, &ap);
        if pap.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            break;
        }
        let alpha = (rr / pap) as f32;
        let rr_new: f64 = x
            .par_iter_mut()
            .zip(r.par_iter_mut())
            .zip(p.par_iter().zip(ap.par_iter()))
            .with_min_len(4096)
            .map(|((x, r), (p, ap))| {
                *x += alpha * p;
                *r -= alpha * ap;
                *r as f64 * *r as f64
            })
            .sum();
        it += 1;
        if rr_new < best_rr {
            best_rr = rr_new;
            best.copy_from_slice(x);
        }
        let beta = (rr_new / rr) as f32;
        rr = rr_new;
        p.par_iter_mut()
            .zip(r.par_iter())
            .with_min_len(4096)
            .for_each(|(p, r)| *p = r + beta * *p);
    }
    x.copy_from_slice(&best);
    (it, (best_rr / bb).sqrt() as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(factor: f32) -> Mantiuk06Params {
        Mantiuk06Params {
            processing: ContrastProcessing::Mapping { factor },
            ..Default::default()
        }
    }

    #[test]
    fn transducers_invert_and_are_odd() {
        for t in [Transducer::Discrimination, Transducer::PowerLaw] {
            for &g in &[0.0005f32, 0.004, 0.0169, 0.02, 0.1, 0.5, 1.0, 2.5, 4.0, 6.0] {
                let r = t.response(g);
                assert!((t.contrast(r) - g).abs() <= 1e-5 * g.max(1.0), "{t:?} {g}");
                assert_eq!(t.response(-g), -r);
            }
            assert!((t.response(4.0) - 1.0).abs() < 1e-6);
            assert_eq!(t.response(0.0), 0.0);
        }
    }

    #[test]
    fn discrimination_transducer_counts_jnds() {
        // Its slope is 1/ΔG: one detection threshold (1 %) per JND at low contrast and the
        // paper's 0.038737·G^0.537756 at high contrast.
        let t = Transducer::Discrimination;
        let jnd = 1.0 / t.response(4.0) / disc_consts().t_ref as f32;
        let slope = |g: f32| (t.response(g * 1.001) - t.response(g * 0.999)) / (0.002 * g);
        let low = 0.005f32;
        assert!((slope(low) / jnd - 1.0 / DETECT_G as f32).abs() < 1e-2 / DETECT_G as f32);
        for g in [0.1f32, 1.0, 3.0] {
            let expect = 1.0 / (DISC_A * g.powf(DISC_B));
            assert!(((slope(g) / jnd) / expect - 1.0).abs() < 1e-3, "{g}");
        }
    }

    #[test]
    fn resampling_is_area_average_and_its_transpose() {
        for (fine, coarse) in [(8, 4), (7, 3), (5, 2), (3, 1), (121, 60)] {
            let r = Resample::new(fine, coarse);
            let ratio = fine as f32 / coarse as f32;
            // Down weights sum to 1 per coarse sample; up overlaps sum to 1 per fine pixel.
            for &(_, n, w) in &r.down {
                assert!((w[..n as usize].iter().sum::<f32>() - 1.0).abs() < 1e-6);
            }
            for &(_, ov) in &r.up {
                assert!((ov[0] + ov[1] - 1.0).abs() < 1e-6);
            }
            // Up = ratio · Downᵀ, entry by entry.
            let mut dense_down = vec![0f32; fine * coarse];
            for (j, &(s, n, w)) in r.down.iter().enumerate() {
                for t in 0..n as usize {
                    dense_down[j * fine + s as usize + t] = w[t];
                }
            }
            for (i, &(j, ov)) in r.up.iter().enumerate() {
                for jj in 0..coarse {
                    let u = if jj == j as usize {
                        ov[0]
                    } else if jj == j as usize + 1 {
                        ov[1]
                    } else {
                        0.0
                    };
                    assert!((u - ratio * dense_down[jj * fine + i]).abs() < 1e-5);
                }
            }
        }
    }

    /// A random-ish smooth log luminance for operator tests.
    fn field(w: usize, h: usize) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                (x * 0.37).sin() + (y * 0.21).cos() * 0.5 + ((x * y) * 0.013).sin() * 0.3
            })
            .collect()
    }

    #[test]
    fn operator_is_symmetric_and_annihilates_constants() {
        let (w, h) = (37, 23);
        let pyr = ContrastPyramid::new(&field(w, h), w, h, 3);
        let mut op = Operator::new(&pyr);
        let u: Vec<f32> = (0..w * h)
            .map(|i| ((i * 7919) % 113) as f32 / 113.0)
            .collect();
        let v: Vec<f32> = (0..w * h)
            .map(|i| ((i * 104729) % 97) as f32 / 97.0)
            .collect();
        let (mut au, mut av) = (vec![0.0; w * h], vec![0.0; w * h]);
        op.apply(&u, &mut au);
        op.apply(&v, &mut av);
        let (a, b) = (dot(&v, &au), dot(&u, &av));
        assert!((a - b).abs() < 1e-4 * a.abs().max(1.0), "{a} vs {b}");
        assert!(dot(&u, &au) > 0.0);
        let ones = vec![1f32; w * h];
        let mut a1 = vec![0.0; w * h];
        op.apply(&ones, &mut a1);
        assert!(
            a1.iter().all(|v| v.abs() < 1e-3),
            "constants are in the null space"
        );
    }

    #[test]
    fn cg_solves_a_known_system() {
        // b = A x* for a known x*: CG from zero recovers x* up to the constant null space.
        let (w, h) = (40, 30);
        let pyr = ContrastPyramid::new(&field(w, h), w, h, 3);
        let mut op = Operator::new(&pyr);
        let truth = field(w, h);
        let mut b = vec![0.0; w * h];
        op.apply(&truth, &mut b);
        let mut x = vec![0f32; w * h];
        let (iters, res) = conjugate_gradients(&mut op, &b, &mut x, 500, 1e-5);
        assert!(res <= 1e-5, "residual {res} after {iters}");
        let off = x.iter().zip(&truth).map(|(a, b)| a - b).sum::<f32>() / (w * h) as f32;
        let err = x
            .iter()
            .zip(&truth)
            .map(|(a, b)| (a - b - off).abs())
            .fold(0f32, f32::max);
        assert!(err < 1e-2, "max error {err}");
    }

    #[test]
    fn a_constant_image_stays_constant() {
        let img = Radiance::from_vec(20, 15, 3, vec![0.7f32; 20 * 15 * 3]).unwrap();
        let (out, _) = mantiuk06(&img, &Default::default());
        let v0 = out.data()[0];
        assert!(v0 > 0.0 && v0 < 1.0);
        assert!(out.data().iter().all(|&v| (v - v0).abs() < 1e-6));
    }

    #[test]
    fn power_law_transducer_maps_to_a_power_law() {
        // With T = c·G^p every target gradient is k^(1/p)·G: the consistent field of
        // k^(1/p)·log L, reproduced exactly by the least squares whatever the weights.
        let (w, h) = (48, 32);
        let y = field(w, h);
        let k = 0.5f32;
        let p = Mantiuk06Params {
            transducer: Transducer::PowerLaw,
            tolerance: 1e-5,
            max_iterations: 1000,
            ..params(k)
        };
        let (out, rep) = mantiuk06_log_luminance(&y, w, h, &p);
        assert!(rep.converged, "{rep:?}");
        let s = k.powf(1.0 / POWER_EXP as f32);
        let off = out.iter().zip(&y).map(|(o, y)| o - s * y).sum::<f32>() / (w * h) as f32;
        let err = out
            .iter()
            .zip(&y)
            .map(|(o, y)| (o - s * y - off).abs())
            .fold(0f32, f32::max);
        assert!(err < 2e-3, "max deviation from the power law {err}");
    }

    #[test]
    fn step_edge_is_compressed_more_than_texture() {
        // A 3-decade step with a faint 2 % ripple on both sides: mapping shrinks the step far
        // more than the ripple (the transducer is compressive), and the ripple survives.
        let (w, h) = (64, 16);
        let y: Vec<f32> = (0..w * h)
            .map(|i| {
                let x = i % w;
                let base = if x < w / 2 { 0.0 } else { 3.0 };
                base + 0.0086 * if x % 2 == 0 { 1.0 } else { -1.0 }
            })
            .collect();
        let (out, rep) = mantiuk06_log_luminance(&y, w, h, &params(0.3));
        assert!(rep.levels >= 3);
        let row = &out[8 * w..9 * w];
        let step =
            (row[w / 2 + 4] + row[w / 2 + 5]) / 2.0 - (row[w / 2 - 6] + row[w / 2 - 5]) / 2.0;
        let ripple = (row[10] - row[11]).abs() / 2.0;
        let step_ratio = step / 3.0;
        let ripple_ratio = ripple / 0.0086;
        assert!(step > 0.0 && step_ratio < 0.2, "step {step}");
        assert!(
            ripple_ratio > 2.0 * step_ratio,
            "ripple {ripple_ratio} step {step_ratio}"
        );
        // No reversal: the bright side stays brighter everywhere on the row.
        let dark_max = row[..w / 2 - 2].iter().fold(f32::MIN, |a, &b| a.max(b));
        let bright_min = row[w / 2 + 2..].iter().fold(f32::MAX, |a, &b| a.min(b));
        assert!(bright_min > dark_max);
    }

    #[test]
    fn equalization_keeps_order_and_zero_gradients() {
        let (w, h) = (32, 24);
        let y = field(w, h);
        let mut pyr = ContrastPyramid::new(&y, w, h, 3);
        for l in pyr.levels.iter_mut() {
            l.gx.iter_mut()
                .for_each(|g| *g = Transducer::Discrimination.response(*g));
            l.gy.iter_mut()
                .for_each(|g| *g = Transducer::Discrimination.response(*g));
        }
        let before: Vec<f32> = pyr
            .levels
            .iter()
            .flat_map(|l| l.gx.iter().zip(&l.gy).map(|(a, b)| a.hypot(*b)))
            .collect();
        equalize(&mut pyr, 0.5);
        let after: Vec<f32> = pyr
            .levels
            .iter()
            .flat_map(|l| l.gx.iter().zip(&l.gy).map(|(a, b)| a.hypot(*b)))
            .collect();
        // Magnitudes become factor·rank/n: uniformly spread over [0, 0.5), same order.
        let mut idx: Vec<usize> = (0..before.len()).collect();
        idx.sort_by(|&a, &b| before[a].total_cmp(&before[b]));
        let n = before.len() as f32;
        for (rank, &i) in idx.iter().enumerate() {
            if before[i] > 0.0 {
                assert!((after[i] - 0.5 * rank as f32 / n).abs() < 1e-5);
            } else {
                assert_eq!(after[i], 0.0);
            }
        }
    }

    #[test]
    fn output_spans_the_display_range() {
        let (w, h) = (40, 30);
        let data: Vec<f32> = field(w, h)
            .iter()
            .flat_map(|y| {
                let l = 10f32.powf(1.5 * y);
                [l * 1.2, l, l * 0.6]
            })
            .collect();
        let img = Radiance::from_vec(w, h, 3, data).unwrap();
        let (out, rep) = mantiuk06(&img, &Default::default());
        let lum = out.luminance();
        let hi = hdrkit_core::stats::percentile(&lum, 99.9).unwrap();
        let lo = hdrkit_core::stats::percentile(&lum, 0.1).unwrap();
        // Luminance is 10^y' exactly; colour ratios^0.8 move Rec.709 luminance only slightly.
        assert!((hi.log10()).abs() < 0.05, "{hi}");
        assert!((lo.log10() + 2.3).abs() < 0.05, "{lo}");
        assert!(rep.log_range.1 > rep.log_range.0);
    }
}
