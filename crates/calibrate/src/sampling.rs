//! Sample selection for response recovery: which correspondences to follow through the exposures,
//! and the code each one shows in every frame.
//!
//! Two families:
//!
//! - **pixel samples** ([`Sampling::Grid`], [`Sampling::Random`], [`Sampling::Patches`]): a sample
//!   is a pixel position (or a small patch) and its code in every frame. They need a registered,
//!   static stack.
//! - **quantile samples** ([`Sampling::Percentile`], [`Sampling::Histogram`]): a sample is a level
//!   `u` of the cumulative code histogram, and its "code" in a frame is the code at that level of
//!   the frame's histogram. Because the response is monotone, the `u`-quantile of every exposure
//!   belongs to the same scene radiance (the `u`-quantile of the radiance), so the samples need no
//!   registration: a few pixels of camera shake change the histograms, and therefore the samples,
//!   only through the pixels that enter or leave the frame. They have no pixel position.
//!
//! [`Exclusion`] removes unusable pixels from every method: black and clipped codes, and
//! *border fill* — pixels of one colour that a registration step painted where a shifted frame
//! had no data (Debevec's Memorial stack uses pure blue, `(0, 0, 255)`). A pixel that shows the
//! fill colour in **any** frame is dropped from **every** frame, so quantile methods build their
//! histograms of every exposure over the same pixels.

use crate::error::{CalibrateError, Result};
use hdrkit_core::ExposureStack;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Default step of [`Sampling::Percentile`], in percent: 0, 5, …, 100 % (21 samples), as seed 002
/// §3.1.1 selects them.
pub const DEFAULT_PERCENTILE_STEP: f64 = 5.0;

/// Default number of quantiles of [`Sampling::Histogram`] (Grossberg & Nayar's sampler as the HDR
/// Toolbox implements it, REFERENCE §1.4).
pub const DEFAULT_HISTOGRAM_QUANTILES: usize = 256;

/// How calibration picks the correspondences whose codes it follows through the exposures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// Single pixels on a regular grid laid out as OpenCV's `CalibrateDebevec(random=false)`:
    /// `nx = floor(sqrt(n·W/H))`, `ny = n / nx`, integer steps `W/nx`, `H/ny`, first point at half
    /// a step. The count can fall below `n` (640×480 with 70 gives 9×7 = 63), and below that
    /// when [`Exclusion`] drops grid points.
    Grid,
    /// `n` single pixels at uniformly random positions from a seeded PCG generator (duplicates
    /// removed). With an [`Exclusion`], excluded positions are rejected and redrawn.
    Random {
        /// Generator seed.
        seed: u64,
    },
    /// `n` small square patches: of [`PATCH_CANDIDATES`]·`n` seeded random positions, taken in
    /// scan order in groups of [`PATCH_CANDIDATES`], the flattest of each group (least code
    /// texture in its well-exposed frames — Debevec & Malik's "pixels of low local variance";
    /// grouping neighbours keeps the samples spread over the image); each observation is the patch's **mean code**, a fractional code
    /// level. Averaging `(2r+1)²` pixels divides sensor noise by `2r+1` and dithers quantisation,
    /// which single-pixel samples carry straight into the curve; flatness keeps the mean unbiased
    /// through a curved response (on the virtual camera's filmic S-curve, 6.5 % error with random
    /// patches, 1.2 % with the flattest). A frame in which any pixel of the patch is black (0) or
    /// clipped (max) gives no observation for that patch (a mean over a clipped pixel is biased).
    Patches {
        /// Generator seed.
        seed: u64,
        /// Patch half-width r (patches are `(2r+1)²` pixels).
        radius: usize,
    },
    /// Percentile correspondences (seed 002 §3.1.1, after Reinhard et al.): per exposure and
    /// channel, the code at the percentiles `0, step, 2·step, … ≤ 100 %` of the cumulative
    /// histogram; the k-th percentile of every exposure is one sample. The sample count is set by
    /// the step; the `n` of [`select_samples`] is ignored.
    ///
    /// Codes are **fractional**: within the histogram bin where the cumulative count reaches the
    /// percentile, the code is interpolated as if the bin's pixels were spread uniformly over its
    /// width (`z − ½ … z + ½`). That undoes most of the quantisation of the integer percentile
    /// (the seed's), as patch means do. A percentile that falls in the black (0) or clipped (max)
    /// bin is no observation: those bins pool a range of radiances.
    Percentile {
        /// Step between percentiles, in percent, `0 < step ≤ 100`. Default
        /// [`DEFAULT_PERCENTILE_STEP`]; [`Sampling::percentiles`] sets it from a count.
        step: f64,
    },
    /// Grossberg & Nayar's histogram sampling (REFERENCE §1.4): per exposure and channel, for
    /// `quantiles` levels `u = k/(quantiles − 1)`, the **integer** code whose normalised
    /// cumulative histogram is closest to `u` (ties to the lower code); the k-th code of every
    /// exposure is one sample. Black (0) and clipped (max) codes are no observation, and neither
    /// is a level whose quantile lies in the black or clipped bin: with 30 % of the pixels
    /// clipped, the closest code to u = 0.8 would otherwise be the highest unclipped code, the
    /// wrong radiance. The `n` of [`select_samples`] is ignored.
    Histogram {
        /// Number of quantile levels, at least 2. Default [`DEFAULT_HISTOGRAM_QUANTILES`].
        quantiles: usize,
    },
}

impl Default for Sampling {
    /// 3×3 patches, seed 0.
    fn default() -> Self {
        Sampling::Patches { seed: 0, radius: 1 }
    }
}

impl Sampling {
    /// Short name (`grid`, `random`, `patches`, `percentile`, `histogram`).
    pub fn name(&self) -> &'static str {
        match self {
            Sampling::Grid => "grid",
            Sampling::Random { .. } => "random",
            Sampling::Patches { .. } => "patches",
            Sampling::Percentile { .. } => "percentile",
            Sampling::Histogram { .. } => "histogram",
        }
    }

    /// Percentile sampling with the default 5 % step (21 samples).
    pub fn percentile() -> Sampling {
        Sampling::Percentile {
            step: DEFAULT_PERCENTILE_STEP,
        }
    }

    /// Percentile sampling with `count ≥ 2` percentiles evenly spread over 0..100 %
    /// (step `100/(count − 1)`); `count` 1 or 0 gives a step above 100, which selection refuses.
    pub fn percentiles(count: usize) -> Sampling {
        Sampling::Percentile {
            step: 100.0 / (count.max(1) as f64 - 1.0).max(0.5),
        }
    }

    /// Histogram sampling with the default 256 quantiles.
    pub fn histogram() -> Sampling {
        Sampling::Histogram {
            quantiles: DEFAULT_HISTOGRAM_QUANTILES,
        }
    }

    /// Whether the samples are histogram quantiles (no pixel positions).
    pub fn is_quantile(&self) -> bool {
        matches!(
            self,
            Sampling::Percentile { .. } | Sampling::Histogram { .. }
        )
    }
}

/// Pixels that no sample may use.
///
/// The default excludes nothing (the behaviour of [`select_samples`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Exclusion {
    /// Border-fill colour, in codes of the stack's depth: a pixel whose channels `0..min(C, 3)`
    /// equal `fill[0..]` in **any** frame is excluded from every frame (from sample positions, from
    /// patches, and from the histograms of quantile methods). A single-channel stack compares
    /// `fill[0]`. `None` (default): no fill.
    pub fill: Option<[u16; 3]>,
    /// Exclude black (0) and clipped (max code) pixels: single-pixel observations at those codes
    /// become `None` (patches always do this), and grid/random/patch positions that are usable in
    /// fewer than two frames of every channel are not chosen (they tell nothing). Quantiles that
    /// fall on those codes are always `None`; this flag does not remove such pixels from
    /// histograms (that would make the quantiles of different exposures refer to different
    /// pixels). Default false.
    pub clipped: bool,
}

impl Exclusion {
    /// Nothing excluded.
    pub const NONE: Exclusion = Exclusion {
        fill: None,
        clipped: false,
    };

    /// Black and clipped codes excluded, no fill colour.
    pub const CLIPPED: Exclusion = Exclusion {
        fill: None,
        clipped: true,
    };

    /// Black and clipped codes and pure-blue border fill `(0, 0, 2^bits − 1)` excluded: the
    /// convention of Debevec's Memorial stack (`../shared/data/debevec_memorial/SOURCE.md`).
    pub fn blue_fill(bits: u8) -> Exclusion {
        let top = ((1u32 << bits.clamp(1, 16)) - 1) as u16;
        Exclusion {
            fill: Some([0, 0, top]),
            clipped: true,
        }
    }

    /// The same exclusion with border-fill colour `fill`.
    pub fn with_fill(self, fill: [u16; 3]) -> Exclusion {
        Exclusion {
            fill: Some(fill),
            ..self
        }
    }

    /// Per pixel (row-major): true where some frame shows the fill colour. All false without one.
    pub fn fill_mask(&self, stack: &ExposureStack) -> Vec<bool> {
        let n = stack.width() * stack.height();
        let Some(fill) = self.fill else {
            return vec![false; n];
        };
        let ch = stack.channels().min(3);
        (0..n)
            .into_par_iter()
            .map(|p| {
                stack
                    .frames()
                    .iter()
                    .any(|f| (0..ch).all(|c| f.image.code(p, c) == fill[c]))
            })
            .collect()
    }
}

/// Chosen samples: pixel positions (with a patch half-width), or histogram quantiles with their
/// codes already read.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    /// Pixel index `y·W + x` of every pixel sample (the centre of its patch); empty for quantile
    /// samples.
    pub points: Vec<usize>,
    /// Patch half-width; 0 for single pixels and quantile samples.
    pub radius: usize,
    /// Whether single-pixel observations at black (0) or clipped (max) codes are `None`
    /// ([`Exclusion::clipped`]); patches always drop them.
    pub drop_clipped: bool,
    quantiles: Option<Quantiles>,
}

/// Quantile samples: their levels and codes, read at selection.
#[derive(Clone, Debug, PartialEq)]
struct Quantiles {
    /// Cumulative level `u ∈ [0, 1]` of every sample.
    levels: Vec<f64>,
    /// `codes[c][k][j]`: code of sample k in frame j, channel c.
    codes: Vec<Vec<Vec<Option<f64>>>>,
    /// Pixels that entered each histogram (after exclusion).
    pixels: usize,
}

impl Samples {
    /// Pixel samples at `points` with patch half-width `radius` (0: single pixels), nothing
    /// excluded.
    pub fn pixels(points: Vec<usize>, radius: usize) -> Samples {
        Samples {
            points,
            radius,
            drop_clipped: false,
            quantiles: None,
        }
    }

    /// Number of samples (positions, or quantile levels).
    pub fn len(&self) -> usize {
        match &self.quantiles {
            Some(q) => q.levels.len(),
            None => self.points.len(),
        }
    }

    /// True when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cumulative-histogram level `u ∈ [0, 1]` of every quantile sample; `None` for pixel
    /// samples.
    pub fn quantile_levels(&self) -> Option<&[f64]> {
        self.quantiles.as_ref().map(|q| q.levels.as_slice())
    }

    /// Pixels counted in each histogram of quantile samples (all pixels less the excluded ones);
    /// `None` for pixel samples.
    pub fn histogram_pixels(&self) -> Option<usize> {
        self.quantiles.as_ref().map(|q| q.pixels)
    }
}

/// Picks about `n` samples in `stack` with `method`, excluding nothing: [`select_samples_with`]
/// and [`Exclusion::NONE`].
pub fn select_samples(method: Sampling, n: usize, stack: &ExposureStack) -> Result<Samples> {
    select_samples_with(method, n, stack, &Exclusion::NONE)
}

/// Picks about `n` samples in `stack` with `method`, none of them using a pixel that `exclusion`
/// rules out. Quantile methods ignore `n` and read their codes here (so [`observe`] is a copy).
pub fn select_samples_with(
    method: Sampling,
    n: usize,
    stack: &ExposureStack,
    exclusion: &Exclusion,
) -> Result<Samples> {
    let (width, height) = (stack.width(), stack.height());
    if n == 0 && !method.is_quantile() {
        return Err(CalibrateError::Parameter(
            "the sample count must be positive".into(),
        ));
    }
    let excluding = *exclusion != Exclusion::NONE;
    let mask = exclusion.fill_mask(stack);
    let accept = |p: usize, r: usize| acceptable(stack, &mask, exclusion.clipped, p, r);
    let pixel_samples = |points: Vec<usize>, radius: usize| Samples {
        points,
        radius,
        drop_clipped: exclusion.clipped,
        quantiles: None,
    };
    match method {
        Sampling::Grid => {
            let nx = ((n as f64 * width as f64 / height as f64).sqrt() as usize).clamp(1, width);
            let ny = (n / nx).clamp(1, height);
            let (sx, sy) = (width / nx, height / ny);
            let mut points = Vec::with_capacity(nx * ny);
            for i in 0..nx {
                for j in 0..ny {
                    let (x, y) = (sx / 2 + i * sx, sy / 2 + j * sy);
                    if x < width && y < height && (!excluding || accept(y * width + x, 0)) {
                        points.push(y * width + x);
                    }
                }
            }
            Ok(pixel_samples(points, 0))
        }
        Sampling::Random { seed } => {
            let points = if excluding {
                random_points_accepted(seed, n, 0, width, height, |p| accept(p, 0))
            } else {
                random_points(seed, n, 0, width, height)
            };
            Ok(pixel_samples(points, 0))
        }
        Sampling::Patches { seed, radius } => {
            if 2 * radius + 1 > width.min(height) {
                return Err(CalibrateError::Parameter(format!(
                    "patch radius {radius} does not fit a {width}x{height} image"
                )));
            }
            let k = PATCH_CANDIDATES;
            let cand = if excluding {
                random_points_accepted(seed, k * n, radius, width, height, |p| accept(p, radius))
            } else {
                random_points(seed, k * n, radius, width, height)
            };
            // A tournament: candidates come sorted by position, so each run of k neighbours in
            // scan order gives its flattest member — flat patches without losing coverage.
            let points: Vec<usize> = cand
                .chunks(k)
                .filter_map(|c| {
                    c.iter()
                        .map(|&p| (texture(stack, p, radius), p))
                        .min_by(|a, b| a.0.total_cmp(&b.0))
                })
                .filter(|(t, _)| t.is_finite())
                .map(|(_, p)| p)
                .collect();
            Ok(pixel_samples(points, radius))
        }
        Sampling::Percentile { step } => {
            // 0.001 % steps give 100 001 percentiles, far more than any stack's histograms
            // resolve; finer steps only cost memory (a sample per level, frame and channel).
            if !(step.is_finite() && (0.001..=100.0).contains(&step)) {
                return Err(CalibrateError::Parameter(format!(
                    "the percentile step must lie in [0.001, 100] percent, got {step}"
                )));
            }
            let count = (100.0 / step + 1e-9).floor() as usize + 1;
            let levels: Vec<f64> = (0..count)
                .map(|k| (k as f64 * step / 100.0).min(1.0))
                .collect();
            quantile_samples(stack, &mask, levels, true)
        }
        Sampling::Histogram { quantiles } => {
            // Each quantile is an integer code, so no more than 2¹⁶ can be distinct.
            if !(2..=1 << 16).contains(&quantiles) {
                return Err(CalibrateError::Parameter(format!(
                    "histogram sampling needs 2..=65536 quantiles, got {quantiles}"
                )));
            }
            let levels: Vec<f64> = (0..quantiles)
                .map(|k| k as f64 / (quantiles - 1) as f64)
                .collect();
            quantile_samples(stack, &mask, levels, false)
        }
    }
}

/// Whether the patch of half-width `r` at `p` avoids the fill mask and, when `clipped`, is
/// usable (no black or clipped pixel) in at least two frames of some channel.
fn acceptable(stack: &ExposureStack, mask: &[bool], clipped: bool, p: usize, r: usize) -> bool {
    let w = stack.width();
    let (cx, cy) = (p % w, p / w);
    let patch = || (cy - r..=cy + r).flat_map(move |y| (cx - r..=cx + r).map(move |x| y * w + x));
    if patch().any(|q| mask[q]) {
        return false;
    }
    if !clipped {
        return true;
    }
    let top = (stack.levels() - 1) as u16;
    (0..stack.channels()).any(|c| {
        stack
            .frames()
            .iter()
            .filter(|f| {
                patch().all(|q| {
                    let v = f.image.code(q, c);
                    v != 0 && v != top
                })
            })
            .take(2)
            .count()
            == 2
    })
}

/// Up to `n` distinct random pixel indices at least `margin` pixels from every border.
fn random_points(seed: u64, n: usize, margin: usize, width: usize, height: usize) -> Vec<usize> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let (w, h) = (width - 2 * margin, height - 2 * margin);
    let mut out: Vec<usize> = (0..n.min(w * h))
        .map(|_| {
            let (x, y) = (
                margin + rng.random_range(0..w),
                margin + rng.random_range(0..h),
            );
            y * width + x
        })
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Like [`random_points`], drawing from the same generator until `n` draws pass `accept` (or
/// `20·n + 1000` draws have been made), duplicates removed.
fn random_points_accepted(
    seed: u64,
    n: usize,
    margin: usize,
    width: usize,
    height: usize,
    accept: impl Fn(usize) -> bool,
) -> Vec<usize> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let (w, h) = (width - 2 * margin, height - 2 * margin);
    let want = n.min(w * h);
    let mut out = Vec::with_capacity(want);
    let mut draws = 0usize;
    while out.len() < want && draws < 20 * want + 1000 {
        draws += 1;
        let (x, y) = (
            margin + rng.random_range(0..w),
            margin + rng.random_range(0..h),
        );
        let p = y * width + x;
        if accept(p) {
            out.push(p);
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Code histograms of every frame and channel over the pixels outside `mask`:
/// `hist[j][c][z]`.
fn histograms(stack: &ExposureStack, mask: &[bool]) -> Vec<Vec<Vec<u64>>> {
    let (levels, ch) = (stack.levels(), stack.channels());
    stack
        .frames()
        .par_iter()
        .map(|f| {
            let mut h = vec![vec![0u64; levels]; ch];
            for (p, _) in mask.iter().enumerate().filter(|(_, &m)| !m) {
                for (c, hc) in h.iter_mut().enumerate() {
                    hc[usize::from(f.image.code(p, c))] += 1;
                }
            }
            h
        })
        .collect()
}

/// Quantile samples at `levels`: fractional percentiles (`interpolate`) or the Grossberg–Nayar
/// closest-CDF integer codes.
fn quantile_samples(
    stack: &ExposureStack,
    mask: &[bool],
    levels: Vec<f64>,
    interpolate: bool,
) -> Result<Samples> {
    let pixels = mask.iter().filter(|&&m| !m).count();
    if pixels == 0 {
        return Err(CalibrateError::Degenerate(
            "every pixel is excluded (border fill in some exposure); no histogram to sample".into(),
        ));
    }
    let hist = histograms(stack, mask);
    let top = stack.levels() - 1;
    let (nf, ch) = (stack.len(), stack.channels());
    let mut codes = vec![vec![vec![None; nf]; levels.len()]; ch];
    for (j, hj) in hist.iter().enumerate() {
        for (c, h) in hj.iter().enumerate() {
            let cum: Vec<u64> = h
                .iter()
                .scan(0u64, |s, &v| {
                    *s += v;
                    Some(*s)
                })
                .collect();
            for (k, &u) in levels.iter().enumerate() {
                // The bin holding the quantile: in the black or clipped bin, the level has no
                // code (those bins pool a range of radiances).
                let Some((bin, frac)) = percentile_code(h, &cum, u) else {
                    continue;
                };
                let code = if interpolate {
                    Some((bin, frac))
                } else {
                    closest_cdf_code(&cum, u)
                };
                codes[c][k][j] = code
                    .filter(|&(z, _)| bin != 0 && bin != top && z != 0 && z != top)
                    .map(|(_, v)| v);
            }
        }
    }
    Ok(Samples {
        points: vec![],
        radius: 0,
        drop_clipped: true,
        quantiles: Some(Quantiles {
            levels,
            codes,
            pixels,
        }),
    })
}

/// The fractional code at cumulative fraction `u` of histogram `h` (cumulative counts `cum`):
/// the bin `z` where the count reaches `u·N`, and the position inside it assuming its pixels
/// spread uniformly over `z − ½ … z + ½`. Returns `(z, code)`.
fn percentile_code(h: &[u64], cum: &[u64], u: f64) -> Option<(usize, f64)> {
    let total = *cum.last()? as f64;
    let target = u.clamp(0.0, 1.0) * total;
    let z = if target <= 0.0 {
        h.iter().position(|&v| v > 0)?
    } else {
        cum.partition_point(|&v| (v as f64) < target)
            .min(h.len() - 1)
    };
    let below = if z == 0 { 0.0 } else { cum[z - 1] as f64 };
    let frac = ((target - below) / h[z].max(1) as f64).clamp(0.0, 1.0);
    Some((z, z as f64 - 0.5 + frac))
}

/// Grossberg–Nayar: the code whose normalised cumulative histogram is closest to `u` (the lowest
/// such code on ties). Returns `(z, z as f64)`.
fn closest_cdf_code(cum: &[u64], u: f64) -> Option<(usize, f64)> {
    let total = *cum.last()? as f64;
    if total == 0.0 {
        return None;
    }
    let cdf = |z: usize| cum[z] as f64 / total;
    // First code with CDF ≥ u, and the first code of the run of equal CDF just below it.
    let above = cum
        .partition_point(|&v| (v as f64 / total) < u)
        .min(cum.len() - 1);
    let mut best = above;
    if above > 0 {
        let below_value = cum[above - 1];
        let below = cum.partition_point(|&v| v < below_value);
        if (u - cdf(below)).abs() <= (cdf(above) - u).abs() {
            best = below;
        }
    }
    Some((best, best as f64))
}

/// The code every sample shows in every frame, for channel `c`: `obs[i][j]` is sample i in frame
/// j — the mean code of its patch (exact integer codes for single pixels), or the quantile code
/// of a quantile sample — or `None` where a patch touches a black or clipped pixel, a quantile
/// falls on a black or clipped code, or (with [`Samples::drop_clipped`]) a single pixel is black
/// or clipped. `samples` must come from this stack.
pub fn observe(stack: &ExposureStack, samples: &Samples, c: usize) -> Vec<Vec<Option<f64>>> {
    if let Some(q) = &samples.quantiles {
        return q.codes[c].clone();
    }
    let w = stack.width();
    let r = samples.radius;
    let top = (stack.levels() - 1) as u16;
    samples
        .points
        .iter()
        .map(|&p| {
            let (cx, cy) = (p % w, p / w);
            stack
                .frames()
                .iter()
                .map(|f| {
                    if r == 0 {
                        let v = f.image.code(p, c);
                        if samples.drop_clipped && (v == 0 || v == top) {
                            return None;
                        }
                        return Some(v as f64);
                    }
                    let mut sum = 0u64;
                    for y in cy - r..=cy + r {
                        for x in cx - r..=cx + r {
                            let v = f.image.code(y * w + x, c);
                            if v == 0 || v == top {
                                return None;
                            }
                            sum += u64::from(v);
                        }
                    }
                    Some(sum as f64 / ((2 * r + 1) * (2 * r + 1)) as f64)
                })
                .collect()
        })
        .collect()
}

/// Patch sampling draws this many random candidates per sample and keeps the flattest of each
/// group of neighbours (see [`Sampling::Patches`]).
pub const PATCH_CANDIDATES: usize = 4;

/// Texture of a patch: the largest standard deviation of its codes, as a fraction of the code
/// range, over the frames and channels where its mean is well exposed (5..95 %). Through a curved
/// response the mean code of a textured patch is not the code of its mean exposure, so flat
/// patches are the unbiased ones; noise alone gives every patch about the same score.
fn texture(stack: &ExposureStack, centre: usize, r: usize) -> f64 {
    let w = stack.width();
    let (cx, cy) = (centre % w, centre / w);
    let top = (stack.levels() - 1) as f64;
    // Never well exposed: useless, scored +∞.
    let mut worst = f64::INFINITY;
    let mut seen = false;
    for f in stack.frames() {
        for c in 0..stack.channels() {
            let (mut s, mut s2, mut n) = (0.0, 0.0, 0.0);
            for y in cy - r..=cy + r {
                for x in cx - r..=cx + r {
                    let v = f.image.code(y * w + x, c) as f64;
                    s += v;
                    s2 += v * v;
                    n += 1.0;
                }
            }
            let mean = s / n;
            if mean > 0.05 * top && mean < 0.95 * top {
                let sd = (s2 / n - mean * mean).max(0.0).sqrt() / top;
                worst = if seen { worst.max(sd) } else { sd };
                seen = true;
            }
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::{CodeImage, Frame};

    fn flat_stack(w: usize, h: usize) -> ExposureStack {
        let frames = [1.0, 2.0]
            .iter()
            .map(|&t| Frame {
                image: CodeImage::from_u8(
                    w,
                    h,
                    1,
                    (0..w * h).map(|i| (i % 200) as u8 + 20).collect(),
                )
                .unwrap(),
                time: t,
                name: format!("{t}"),
            })
            .collect();
        ExposureStack::new(frames).unwrap()
    }

    fn stack_of(w: usize, h: usize, ch: usize, frames: Vec<Vec<u8>>) -> ExposureStack {
        ExposureStack::new(
            frames
                .into_iter()
                .enumerate()
                .map(|(j, d)| Frame {
                    image: CodeImage::from_u8(w, h, ch, d).unwrap(),
                    time: (1u32 << j) as f64,
                    name: format!("f{j}"),
                })
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn grid_reproduces_opencv_counts() {
        // REFERENCE §1.1: 640×480 with 70 samples gives 9×7 = 63 points; 1500×1000 gives 70.
        let s = select_samples(Sampling::Grid, 70, &flat_stack(640, 480)).unwrap();
        assert_eq!(s.points.len(), 63);
        assert_eq!(
            select_samples(Sampling::Grid, 70, &flat_stack(1500, 1000))
                .unwrap()
                .points
                .len(),
            70
        );
        // First point at half a step: steps are 640/9 = 71 and 480/7 = 68.
        assert_eq!(s.points[0], 34 * 640 + 35);
    }

    #[test]
    fn random_is_seeded_and_in_range() {
        let st = flat_stack(100, 50);
        let a = select_samples(Sampling::Random { seed: 7 }, 500, &st).unwrap();
        let b = select_samples(Sampling::Random { seed: 7 }, 500, &st).unwrap();
        let c = select_samples(Sampling::Random { seed: 8 }, 500, &st).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.points.iter().all(|&i| i < 5000) && a.points.len() > 400);
    }

    #[test]
    fn patches_average_codes_and_skip_clipped_frames() {
        // One 3×3 patch: codes 10..18 around the centre in frame 0; one clipped pixel in frame 1.
        let (w, h) = (5, 5);
        let mut a = vec![100u8; w * h];
        let mut b = vec![100u8; w * h];
        for (k, (y, x)) in (1..4).flat_map(|y| (1..4).map(move |x| (y, x))).enumerate() {
            a[y * w + x] = 10 + k as u8;
        }
        b[2 * w + 3] = 255;
        let stack = stack_of(w, h, 1, vec![a, b]);
        let s = Samples::pixels(vec![2 * w + 2], 1);
        assert_eq!(observe(&stack, &s, 0), vec![vec![Some(14.0), None]]);
        let picked = select_samples(Sampling::Patches { seed: 1, radius: 1 }, 3, &stack).unwrap();
        assert!(picked
            .points
            .iter()
            .all(|&p| (1..4).contains(&(p % w)) && (1..4).contains(&(p / w))));
    }

    #[test]
    fn percentiles_interpolate_inside_the_bin() {
        // 100 pixels: 20 at code 0, 30 at 10, 50 at 20. Cumulative: 0.2, 0.5, 1.0.
        let mut d = vec![0u8; 20];
        d.extend([10u8; 30]);
        d.extend([20u8; 50]);
        let h: Vec<u64> = (0..256)
            .map(|z| d.iter().filter(|&&v| v as usize == z).count() as u64)
            .collect();
        let cum: Vec<u64> = h
            .iter()
            .scan(0, |s, &v| {
                *s += v;
                Some(*s)
            })
            .collect();
        assert_eq!(percentile_code(&h, &cum, 0.0), Some((0, -0.5)));
        assert_eq!(percentile_code(&h, &cum, 0.35), Some((10, 10.0)));
        assert_eq!(percentile_code(&h, &cum, 0.5), Some((10, 10.5)));
        assert_eq!(percentile_code(&h, &cum, 0.75), Some((20, 20.0)));
        assert_eq!(percentile_code(&h, &cum, 1.0), Some((20, 20.5)));
        // Closest CDF: u = 0.3 is 0.1 from code 0 (0.2) and 0.2 from code 10 (0.5).
        assert_eq!(closest_cdf_code(&cum, 0.3), Some((0, 0.0)));
        assert_eq!(closest_cdf_code(&cum, 0.4), Some((10, 10.0)));
        // 0.75 ties between 0.5 (code 10) and 1.0 (code 20): the lower code.
        assert_eq!(closest_cdf_code(&cum, 0.75), Some((10, 10.0)));
        assert_eq!(closest_cdf_code(&cum, 1.0), Some((20, 20.0)));

        // Through a stack: the 0 % sample is black (None); 21 samples by default.
        let stack = stack_of(
            10,
            10,
            1,
            vec![d.clone(), d.iter().map(|v| v * 2).collect()],
        );
        let s = select_samples(Sampling::percentile(), 0, &stack).unwrap();
        assert_eq!(s.len(), 21);
        assert!(s.points.is_empty());
        let o = observe(&stack, &s, 0);
        assert_eq!(o[0], vec![None, None]);
        assert_eq!(o[7], vec![Some(10.0), Some(20.0)]); // 35 %
        assert_eq!(
            Sampling::percentiles(11),
            Sampling::Percentile { step: 10.0 }
        );
        let h = select_samples(Sampling::histogram(), 0, &stack).unwrap();
        assert_eq!(h.len(), 256);
        assert_eq!(h.histogram_pixels(), Some(100));
        assert!(select_samples(Sampling::Percentile { step: 0.0 }, 1, &stack).is_err());
        assert!(select_samples(Sampling::percentiles(1), 1, &stack).is_err());
        assert!(select_samples(Sampling::Histogram { quantiles: 1 }, 1, &stack).is_err());
    }

    #[test]
    fn quantile_counts_past_what_codes_resolve_are_refused() {
        let a: Vec<u8> = (0..100).map(|i| 30 + i as u8).collect();
        let stack = stack_of(10, 10, 1, vec![a.clone(), a]);
        for method in [
            Sampling::Histogram {
                quantiles: 100_000_000,
            },
            Sampling::Percentile { step: 1e-9 },
        ] {
            let e = select_samples(method, 0, &stack).unwrap_err().to_string();
            assert!(e.contains("quantiles") || e.contains("step"), "{e}");
        }
        assert!(select_samples(Sampling::Histogram { quantiles: 65536 }, 0, &stack).is_ok());
    }

    #[test]
    fn quantiles_inside_the_clipped_bin_have_no_code() {
        // Frame 1: 30 % of the pixels clipped, the rest spread over 100..=169.
        let a: Vec<u8> = (0..100).map(|i| 30 + i as u8).collect();
        let b: Vec<u8> = (0..100)
            .map(|i| if i < 70 { 100 + i as u8 } else { 255 })
            .collect();
        let stack = stack_of(10, 10, 1, vec![a, b]);
        for method in [
            Sampling::Histogram { quantiles: 11 },
            Sampling::percentiles(11),
        ] {
            let s = select_samples(method, 0, &stack).unwrap();
            let o = observe(&stack, &s, 0);
            // u = 0.6 lies at code ≈ 160; u = 0.8 and 0.9 lie in the clipped bin: no code (the
            // closest CDF alone would give 169, the highest unclipped code).
            assert!(
                o[6][1].is_some_and(|v| (159.0..=161.0).contains(&v)),
                "{o:?}"
            );
            assert_eq!((o[8][1], o[9][1], o[10][1]), (None, None, None), "{o:?}");
            assert!(o[8][0].is_some(), "{o:?}");
        }
    }

    /// A 3-channel ramp stack where frame 0 has pure-blue fill in its first `fill` columns.
    fn filled_stack(w: usize, h: usize, fill: usize, garbage: bool) -> ExposureStack {
        let frames = (0..3)
            .map(|j| {
                let mut d = vec![0u8; w * h * 3];
                for p in 0..w * h {
                    let x = p % w;
                    for c in 0..3 {
                        let v = 10 + (p * 7 + c * 13) % 200;
                        d[p * 3 + c] = ((v * (j + 1)) / 2).min(255) as u8;
                    }
                    if x < fill && j == 0 {
                        d[p * 3..p * 3 + 3].copy_from_slice(&[0, 0, 255]);
                    } else if x < fill && garbage {
                        d[p * 3..p * 3 + 3].copy_from_slice(&[250, 3, 128]);
                    }
                }
                d
            })
            .collect();
        stack_of(w, h, 3, frames)
    }

    #[test]
    fn fill_is_excluded_from_every_method_and_every_frame() {
        let (w, h) = (40, 30);
        let stack = filled_stack(w, h, 8, false);
        let ex = Exclusion::blue_fill(8);
        let mask = ex.fill_mask(&stack);
        assert_eq!(mask.iter().filter(|&&m| m).count(), 8 * h);
        for method in [
            Sampling::Grid,
            Sampling::Random { seed: 3 },
            Sampling::Patches { seed: 3, radius: 2 },
        ] {
            let s = select_samples_with(method, 200, &stack, &ex).unwrap();
            assert!(!s.is_empty());
            let r = s.radius;
            for &p in &s.points {
                assert!(p % w >= 8 + r, "{method:?}: sample at x = {}", p % w);
            }
            // Without exclusion the same method does use the fill (patches avoid it anyway: a
            // patch never well exposed is never the flattest).
            if !matches!(method, Sampling::Patches { .. }) {
                let s = select_samples(method, 200, &stack).unwrap();
                assert!(s.points.iter().any(|&p| p % w < 8 + s.radius), "{method:?}");
            }
        }
        // Histograms ignore the masked pixels in every frame: whatever the other frames show
        // there, the quantile codes are the same.
        let other = filled_stack(w, h, 8, true);
        for method in [Sampling::percentile(), Sampling::histogram()] {
            let a = select_samples_with(method, 1, &stack, &ex).unwrap();
            let b = select_samples_with(method, 1, &other, &ex).unwrap();
            assert_eq!(a.histogram_pixels(), Some((w - 8) * h));
            for c in 0..3 {
                assert_eq!(observe(&stack, &a, c), observe(&other, &b, c));
            }
            let a = select_samples(method, 1, &stack).unwrap();
            let b = select_samples(method, 1, &other).unwrap();
            assert_ne!(observe(&stack, &a, 0), observe(&other, &b, 0));
        }
    }

    #[test]
    fn clipped_exclusion_drops_black_and_white_single_pixels() {
        // Pixel 0 is black in both frames (useless), pixel 1 is 255 then 255, the rest mid grey.
        let mut a = vec![100u8; 16];
        let mut b = vec![150u8; 16];
        a[0] = 0;
        b[0] = 0;
        a[1] = 255;
        b[1] = 255;
        b[2] = 255;
        let stack = stack_of(4, 4, 1, vec![a, b]);
        let s = select_samples_with(
            Sampling::Random { seed: 0 },
            64,
            &stack,
            &Exclusion::CLIPPED,
        )
        .unwrap();
        assert!(!s.points.contains(&0) && !s.points.contains(&1) && !s.points.contains(&2));
        let all = Samples {
            drop_clipped: true,
            ..Samples::pixels(vec![0, 2, 3], 0)
        };
        assert_eq!(
            observe(&stack, &all, 0),
            vec![
                vec![None, None],
                vec![Some(100.0), None],
                vec![Some(100.0), Some(150.0)]
            ]
        );
        // The plain contract keeps exact codes, black and clipped included.
        let plain = Samples::pixels(vec![0], 0);
        assert_eq!(observe(&stack, &plain, 0), vec![vec![Some(0.0), Some(0.0)]]);
    }
}
