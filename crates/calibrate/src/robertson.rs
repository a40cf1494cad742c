//! Robertson, Borman & Stevenson (ICIP 1999 / JEI 2003) response recovery — REFERENCE §1.2,
//! seed 001 §3.1 — for codes of any depth from 1 to 16 bits.
//!
//! With `I(m) = f⁻¹(m)` for every code level `m`, the iteration alternates
//!
//! 1. **irradiance step**: the Robertson merge `x_j = Σ_i w(Z_ij) t_i I(Z_ij) / Σ_i w(Z_ij) t_i²`
//!    (the kernel of `hdrkit_merge::robertson`, same tables and rules: black and clipped codes
//!    never count);
//! 2. **response step** over every observation `Z_ij = m` of a pixel that has an estimate (a pixel
//!    that no exposure saw usably carries no information and is left out; OpenCV counts it with
//!    x = 0): Robertson's plain mean of `t_i x_j` ([`Update::Plain`], OpenCV's), or by default its
//!    leave-one-out form ([`Update::LeaveOneOut`]), which does not anchor a level to its own old
//!    value and so converges at 16 bits too;
//! 3. **normalisation** `I(levels/2) = 1` per channel,
//!
//! until the change between iterations is below the threshold ([`Convergence`]) or `max_iter`
//! passes ran. By default the iterates are mixed by Anderson acceleration
//! ([`RobertsonParams::anderson_memory`]), which reaches the plain iteration's fixed point in a
//! third of the passes on OpenCV's memorial stack.
//!
//! Code levels that no observation determines (OpenCV leaves them NaN, opencv/opencv#18180) are
//! filled from their observed neighbours: geometric interpolation between the two nearest observed
//! levels, and below the lowest / above the highest observed level a curve proportional to the code
//! (`I(z) = I(z₀)·z/z₀`). The result is finite and non-negative, and the filled levels are monotone
//! between their neighbours. [`RobertsonReport::observed_levels`] says how many levels the data
//! determined.
//!
//! **What the data determine.** Robertson's method has no smoothness term: the curve is fixed only
//! by pixels seen in several exposures. When every exposure ratio is a power of one number (a
//! bracket in equal steps) and the steps are wide, the curve within one step is nearly
//! undetermined (Grossberg & Nayar's ambiguity): on the virtual camera with 2.3-stop steps the
//! iteration does not settle and the curve stays tens of percent off, even when started from an
//! accurate one. Brackets of about one stop whose ratios are not all powers of one number (as
//! seed 001 §3.2 advises) are recovered within a few percent. At 16 bits every level is a mean
//! over few observations, so the table carries per-level noise.
//!
//! **Memory**: no matrices. Per pass the work is fused per row (merge the row, then add `t_i x_j`
//! to per-level sums), so besides the stack only one per-pixel buffer is held — the merge's
//! denominators `Σ w t²`, which do not change, the size of a radiance map — and per-level arrays
//! (`levels × channels`: the sums of each rayon work block, the curves, Anderson's few previous
//! iterates): about 180 bytes per level and channel, 35 MB for a 3-channel 16-bit calibration
//! (measured with massif), linear in the number of levels. **Time**: one pass over the (optionally subsampled, [`Subsample`]) pixels per
//! iteration.

use crate::error::{CalibrateError, Result};
use hdrkit_core::{CodeData, ExposureStack, Response, Weight};
use hdrkit_merge::robertson::RobertsonKernel;
use hdrkit_merge::MergeError;
use rayon::prelude::*;

/// When the iteration stops (besides `max_iter`). Both measure the change a pass makes to the
/// curve it started from (both normalised to `f⁻¹(levels/2) = 1`; with Anderson acceleration the
/// start is the mixed curve, so this is the fixed-point residual) over the **observed** code
/// levels only; filled levels follow from those.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Convergence {
    /// The mean over observed levels and channels of the relative change
    /// `|I_new(z) − I_old(z)| / I_new(z)` (absolute change where `I_new(z) = 0`). It does not
    /// depend on the bit depth or on the curve's range. Default, with a threshold of `1e-4`
    /// (see [`RobertsonParams::threshold`]).
    #[default]
    MeanRelative,
    /// OpenCV's criterion: `Σ_z Σ_c |I_new(z) − I_old(z)| / channels` — an L1 **sum** over the
    /// levels, so its meaning changes with the bit depth (at 16 bits it sums 65536 levels).
    /// OpenCV's default threshold is 0.01. Differences: OpenCV sums every level and its empty
    /// levels are NaN, which makes its sum NaN and the iteration run `max_iter` times on such
    /// stacks (OpenCV's memorial stack has no codes 0..=9); here the sum runs over observed levels.
    OpenCv,
}

/// The response step: the new `I(m)` of every code level `m` from the merge's `x`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Update {
    /// Robertson's and OpenCV's: `I(m)` = the plain mean of `t·x` over the observations `Z = m`.
    ///
    /// An observation's `t·x` is `α·I(m) + (1 − α)·y`, where `α = w(m)t²/Σ w t²` is the weight
    /// of the sample itself in its pixel's x and `y` is what the pixel's other exposures say. The
    /// plain mean thus keeps a share `mean α` of the old value: a level seen only by pixels that no
    /// other exposure saw usably (α = 1) never moves from the initial curve, and levels with α
    /// near 1 — common at 16 bits, where a level is seen by a handful of pixels — take hundreds of
    /// iterations, and at the fixed point are pulled by the normalisation's scale (the power
    /// iteration's eigenvalue μ ≠ 1): `I = (1 − ᾱ)·y / (μ − ᾱ)`.
    Plain,
    /// Each observation counts with what the pixel's *other* exposures say, weighted by their
    /// share: `I(m) = Σ (1 − α)·y / Σ (1 − α)`, computed from the same pass as
    /// `(Σ t·x − I_old(m)·Σ α) / (n − Σ α)` (`Σ α` is fixed, found in the first pass). No level
    /// is anchored to its old value, so this converges in a few passes at any bit depth, and a
    /// level whose information `Σ (1 − α)` is below half an observation is not determined by the
    /// data and is filled from its neighbours. The fixed point is that of the plain update where
    /// α is small; on OpenCV's memorial stack the two differ by at most 2.4 % (codes 13..250,
    /// after one scale).
    /// Default.
    #[default]
    LeaveOneOut,
}

/// Which pixels take part. Every iteration passes over the chosen pixels once, so the cost is
/// proportional to their number; the curve is an average over them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Subsample {
    /// Every pixel (OpenCV's behaviour).
    All,
    /// Every k-th row (k ≥ 1), starting with row 0: 1/k of the pixels.
    Rows(usize),
    /// At most about this many pixels: every ⌈pixels / n⌉-th row (all rows when the image is
    /// smaller).
    Pixels(usize),
}

impl Default for Subsample {
    /// `Pixels(4_194_304)`: every pixel of images up to 4 Mpx (OpenCV's memorial stack has
    /// 0.35 Mpx), every k-th row of larger ones, whose subsample then still gives every level more
    /// observations than the whole memorial stack does. Smaller images keep every pixel because
    /// the curve depends on the data more than the per-level means suggest (its poorly determined
    /// directions amplify sampling noise): every 2nd row of the memorial stack moves its curve by
    /// up to 2.6 % over codes 26..230, 8 % over 13..250.
    fn default() -> Self {
        Subsample::Pixels(1 << 22)
    }
}

/// Parameters of [`calibrate_robertson`]. OpenCV's `createCalibrateRobertson()` corresponds to
/// [`RobertsonParams::opencv`]: `{ max_iter: 30, threshold: 0.01, convergence: OpenCv, weight:
/// Robertson, subsample: All }`.
#[derive(Clone, Debug, PartialEq)]
pub struct RobertsonParams {
    /// Largest number of iterations. Default 30 (OpenCV's).
    pub max_iter: usize,
    /// Stop once the change measured by `convergence` falls below this. Default `1e-4` for
    /// [`Convergence::MeanRelative`] (0.01 % mean relative change per pass; on the memorial stack
    /// 8 passes, within 0.03 % of the curve a threshold of 1e-7 gives); OpenCV's 0.01 goes with
    /// [`Convergence::OpenCv`].
    pub threshold: f64,
    /// How the change between iterations is measured. Default [`Convergence::MeanRelative`].
    pub convergence: Convergence,
    /// Certainty weight of a code in the irradiance step. Default [`Weight::Robertson`] (OpenCV's
    /// `RobertsonWeights`, 0 at both ends); [`Weight::Gaussian`] with σ 0.2 is pfstools' choice,
    /// the hat and triangle also work. Black and clipped codes never count, whatever the weight.
    pub weight: Weight,
    /// Which pixels take part. Default [`Subsample::default`].
    pub subsample: Subsample,
    /// How a level is updated from its observations. Default [`Update::LeaveOneOut`]; OpenCV's
    /// is [`Update::Plain`].
    pub update: Update,
    /// Anderson acceleration: how many previous iterates are mixed into the next one (0 = the
    /// plain iteration, as OpenCV runs it). Default 4. It converges to the same fixed point in a
    /// fraction of the passes (each pass is one merge and one response step over the pixels).
    pub anderson_memory: usize,
    /// The curve the iteration starts from (resampled to the stack's depth, a one-channel curve
    /// repeated, scaled to `f⁻¹(levels/2) = 1`), e.g. a previous calibration to resume from.
    /// Default `None`: OpenCV's linear `z/(levels/2)`.
    pub initial: Option<Response>,
}

impl Default for RobertsonParams {
    fn default() -> Self {
        RobertsonParams {
            max_iter: 30,
            threshold: 1e-4,
            convergence: Convergence::MeanRelative,
            weight: Weight::Robertson,
            subsample: Subsample::default(),
            update: Update::LeaveOneOut,
            anderson_memory: 4,
            initial: None,
        }
    }
}

impl RobertsonParams {
    /// OpenCV's `createCalibrateRobertson()` defaults: 30 iterations, its L1-sum criterion with
    /// threshold 0.01, Robertson weights, every pixel.
    pub fn opencv() -> Self {
        RobertsonParams {
            max_iter: 30,
            threshold: 0.01,
            convergence: Convergence::OpenCv,
            weight: Weight::Robertson,
            subsample: Subsample::All,
            update: Update::Plain,
            anderson_memory: 0,
            initial: None,
        }
    }
}

/// How the iteration went and what the data covered.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RobertsonReport {
    /// Iterations run.
    pub iterations: usize,
    /// Whether the change fell below the threshold (false: stopped at `max_iter`).
    pub converged: bool,
    /// The change (as [`RobertsonParams::convergence`] measures it) after every iteration; the
    /// last entry is the final change.
    pub changes: Vec<f64>,
    /// Code levels of the response, `2^bits`.
    pub levels: usize,
    /// Per channel: code levels observed at least once (by a pixel with an estimate); the others
    /// were filled from their neighbours.
    pub observed_levels: Vec<usize>,
    /// Pixels that took part (after subsampling).
    pub pixels_used: usize,
    /// Every `k`-th row was used.
    pub row_step: usize,
    /// Per channel: pixels (of those used) that no exposure saw usably, left out of the response
    /// step.
    pub unestimated_pixels: Vec<usize>,
}

/// Recovers the inverse response of every channel of `stack` with Robertson's iteration, starting
/// from OpenCV's linear `f⁻¹(z) = z/(levels/2)`. The result maps the stack's codes (its own bit
/// depth) with `f⁻¹(levels/2) = 1`. `progress` receives (iteration, max_iter).
pub fn calibrate_robertson(
    stack: &ExposureStack,
    p: &RobertsonParams,
    progress: hdrkit_core::Progress<'_>,
) -> Result<(Response, RobertsonReport)> {
    if p.max_iter == 0 {
        return Err(CalibrateError::Parameter(
            "max_iter must be at least 1".into(),
        ));
    }
    if !(p.threshold.is_finite() && p.threshold >= 0.0) {
        return Err(CalibrateError::Parameter(format!(
            "threshold must be finite and ≥ 0, got {}",
            p.threshold
        )));
    }
    let (w, h, ch) = (stack.width(), stack.height(), stack.channels());
    let levels = stack.levels();
    let mid = levels / 2;
    if levels < 3 {
        return Err(CalibrateError::Degenerate(
            "a 1-bit stack has no code between black and clipped".into(),
        ));
    }
    let wt = p.weight.table(levels);
    if !(1..levels - 1).any(|z| wt[z] > 0.0) {
        return Err(CalibrateError::Parameter(format!(
            "the {} weight is zero at every code between black and clipped",
            p.weight.name()
        )));
    }
    let row_step = match p.subsample {
        Subsample::All => 1,
        Subsample::Rows(0) | Subsample::Pixels(0) => {
            return Err(CalibrateError::Parameter(
                "the subsampling step and pixel count must be positive".into(),
            ))
        }
        Subsample::Rows(k) => k,
        Subsample::Pixels(n) => (w * h).div_ceil(n).max(1),
    };
    let rows: Vec<usize> = (0..h).step_by(row_step).collect();
    // Separate accumulator copies for neighbouring pixels (see `scatter`) while they stay small.
    let copies = if levels * ch <= 1024 { 4 } else { 1 };
    // Work blocks, each with its own accumulators: many small ones balance the threads (also when
    // other processes share the cores), few where the accumulators are large (4 at 16 bits, about
    // 6 MiB of sums). The blocks do not depend on the thread count and their sums are added in
    // order, so the result is the same for any number of threads.
    let blocks: Vec<&[usize]> = {
        let per_block = copies * levels * ch * std::mem::size_of::<f64>();
        let n = ((6 << 20) / per_block).clamp(4, 64).min(rows.len().max(1));
        rows.chunks(rows.len().div_ceil(n).max(1)).collect()
    };
    let times = stack.times();

    let mut response = match &p.initial {
        None => Response::linear(stack.bits(), ch)?,
        Some(r) => {
            let r = r.resample(stack.bits())?.with_channels(ch)?;
            let tables = r
                .tables()
                .iter()
                .enumerate()
                .map(|(c, t)| {
                    let m = t[mid];
                    if m > 0.0 {
                        Ok(t.iter().map(|v| v / m).collect())
                    } else {
                        Err(CalibrateError::Parameter(format!(
                            "the initial curve of channel {c} is 0 at the middle code {mid}"
                        )))
                    }
                })
                .collect::<Result<Vec<Vec<f64>>>>()?;
            Response::new(stack.bits(), tables)?
        }
    };
    let mut mapped = response.clone();
    let mut anderson: Vec<Anderson> = (0..ch).map(|_| Anderson::new(p.anderson_memory)).collect();
    let mut counts: Vec<f64> = vec![];
    let mut self_weight: Vec<f64> = vec![];
    let mut unestimated = vec![0usize; ch];
    let mut changes = vec![];
    let mut converged = false;
    let mut observed_levels = vec![0; ch];
    // The merge's denominators Σ w·t² do not depend on the curve: the first pass keeps their
    // inverses (one buffer the size of a radiance map, the used rows only), later passes add up
    // numerators alone.
    let row_len = w * ch;
    let mut inv_den = vec![0f32; rows.len() * row_len];
    let block_rows = blocks.first().map_or(1, |b| b.len());
    for iter in 0..p.max_iter {
        let first = iter == 0;
        let kernel = RobertsonKernel::new(stack, &response, p.weight, None).map_err(merge_error)?;
        let parts: Vec<Partial> = blocks
            .par_iter()
            .zip(inv_den.par_chunks_mut(block_rows * row_len))
            .map(|(block, inv_den)| {
                let mut part = Partial::new(copies * levels * ch, if first { ch } else { 0 });
                let mut acc = vec![[0f32; 2]; if first { row_len } else { 0 }];
                let mut x = vec![0f32; row_len];
                let mut estimated = vec![0f32; if first { row_len } else { 0 }];
                let mut alpha = vec![0f32; if first { row_len } else { 0 }];
                for (&y, inv_den) in block.iter().zip(inv_den.chunks_exact_mut(row_len)) {
                    // x = 0 where no exposure saw the value usably: adding t·0 leaves the sums as
                    // they are, and the counts (first iteration) leave those observations out.
                    if first {
                        kernel.accumulate_row(y, &mut acc);
                        for (i, &[_, d]) in inv_den.iter_mut().zip(acc.iter()) {
                            *i = if d > 0.0 { 1.0 / d } else { 0.0 };
                        }
                    } else {
                        kernel.accumulate_numerator_row(y, &mut x);
                    }
                    if first {
                        for (x, (a, i)) in x.iter_mut().zip(acc.iter().zip(inv_den.iter())) {
                            *x = a[0] * i;
                        }
                    } else {
                        for (x, i) in x.iter_mut().zip(inv_den.iter()) {
                            *x *= i;
                        }
                    }
                    if first {
                        for (e, a) in estimated.iter_mut().zip(acc.iter()) {
                            *e = f32::from(u8::from(a[1] > 0.0));
                        }
                    }
                    for (j, (frame, &t)) in stack.frames().iter().zip(&times).enumerate() {
                        scatter(
                            frame.image.data(),
                            y * row_len,
                            &x,
                            t,
                            ch,
                            copies,
                            &mut part.sums,
                        );
                        if first {
                            // The counts are sums of 1 per observation with an estimate.
                            let (d, start) = (frame.image.data(), y * row_len);
                            scatter(d, start, &estimated, 1.0, ch, copies, &mut part.counts);
                            // The weight α = w·t²/Σ w·t² of the sample's own term in x.
                            kernel.frame_denominator_row(j, y, &mut alpha);
                            for (a, acc) in alpha.iter_mut().zip(acc.iter()) {
                                *a = if acc[1] > 0.0 { *a / acc[1] } else { 0.0 };
                            }
                            scatter(d, start, &alpha, 1.0, ch, copies, &mut part.alpha);
                        }
                    }
                    if first {
                        for px in acc.chunks_exact(ch) {
                            for (c, a) in px.iter().enumerate() {
                                part.unestimated[c] += usize::from(a[1] <= 0.0);
                            }
                        }
                    }
                }
                part
            })
            .collect();
        let mut sums = vec![0f64; levels * ch];
        for part in &parts {
            for copy in part.sums.chunks_exact(levels * ch) {
                for (s, v) in sums.iter_mut().zip(copy) {
                    *s += v;
                }
            }
        }
        if first {
            counts = vec![0.0; levels * ch];
            self_weight = vec![0.0; levels * ch];
            for part in &parts {
                for copy in part.counts.chunks_exact(levels * ch) {
                    for (s, v) in counts.iter_mut().zip(copy) {
                        *s += v;
                    }
                }
                for copy in part.alpha.chunks_exact(levels * ch) {
                    for (s, v) in self_weight.iter_mut().zip(copy) {
                        *s += v;
                    }
                }
                for (u, v) in unestimated.iter_mut().zip(&part.unestimated) {
                    *u += v;
                }
            }
        }
        drop(parts);

        let mut tables = Vec::with_capacity(ch);
        let mut change = 0.0;
        let mut change_n = 0usize;
        for c in 0..ch {
            let old = response.channel(c);
            // Information of a level: its observations, less (leave-one-out) their own share
            // in the x they were compared with.
            let info = |z: usize| match p.update {
                Update::Plain => counts[z * ch + c],
                Update::LeaveOneOut => counts[z * ch + c] - self_weight[z * ch + c],
            };
            let mut observed: Vec<bool> = (0..levels)
                .map(|z| {
                    let (n, i) = (counts[z * ch + c], info(z));
                    n > 0.0 && i >= MIN_INFORMATION && i >= 1e-4 * n
                })
                .collect();
            let mut v: Vec<f64> = (0..levels)
                .map(|z| {
                    let (s, n, a) = (
                        sums[z * ch + c],
                        counts[z * ch + c],
                        self_weight[z * ch + c],
                    );
                    match (observed[z], p.update) {
                        (false, _) => 0.0,
                        (true, Update::Plain) => s / n,
                        // Σ t·x − I_old·Σ α = Σ (1 − α)·y: the other exposures' estimates.
                        (true, Update::LeaveOneOut) => ((s - old[z] * a) / (n - a)).max(0.0),
                    }
                })
                .collect();
            // A mean of 0 (every observation said 0, or rounding left nothing) would make the
            // code unusable for the merge: such a level is filled like an empty one.
            for (o, v) in observed.iter_mut().zip(&v) {
                *o &= v.is_finite() && *v > 0.0;
            }
            observed_levels[c] = observed.iter().filter(|&&o| o).count();
            if !fill_empty_levels(&mut v, &observed) {
                return Err(CalibrateError::Degenerate(format!(
                    "channel {c}: no pixel is well exposed (neither black nor clipped) in any \
                     exposure: the stack may be all black or all white"
                )));
            }
            let m = v[mid];
            if !(m.is_finite() && m > 0.0) {
                return Err(CalibrateError::Degenerate(format!(
                    "channel {c}: the response at the middle code {mid} is {m}, so it cannot be \
                     normalised; the stack does not determine the curve there"
                )));
            }
            v.iter_mut().for_each(|e| *e /= m);
            if first {
                // The levels that feed the merge: observed, with a positive weight.
                anderson[c].state = (0..levels)
                    .filter(|&z| observed[z] && z > 0 && z < levels - 1 && wt[z] > 0.0)
                    .collect();
            }
            for z in (0..levels).filter(|&z| observed[z]) {
                let d = (v[z] - old[z]).abs();
                change += match p.convergence {
                    Convergence::OpenCv => d,
                    Convergence::MeanRelative if v[z] > 0.0 => d / v[z],
                    Convergence::MeanRelative => d,
                };
                change_n += 1;
            }
            tables.push(v);
        }
        let change = match p.convergence {
            Convergence::OpenCv => change / ch as f64,
            Convergence::MeanRelative => change / change_n.max(1) as f64,
        };
        changes.push(change);
        progress(iter as u64 + 1, p.max_iter as u64);
        if change < p.threshold || iter + 1 == p.max_iter {
            converged = change < p.threshold;
            mapped = Response::new(stack.bits(), tables)?;
            break;
        }
        let next: Vec<Vec<f64>> = if p.anderson_memory == 0 {
            tables
        } else {
            (0..ch)
                .map(|c| anderson[c].step(response.channel(c), &tables[c]))
                .collect()
        };
        response = Response::new(stack.bits(), next)?;
    }
    let report = RobertsonReport {
        iterations: changes.len(),
        converged,
        changes,
        levels,
        observed_levels,
        pixels_used: rows.len() * w,
        row_step,
        unestimated_pixels: unestimated,
    };
    Ok((mapped, report))
}

/// Anderson acceleration (type II, Walker & Ni 2011) of the fixed-point iteration `x ← F(x)` of
/// one channel. Robertson's map is, up to the normalisation, linear in the curve (a power
/// iteration whose slow mode shrinks by ~0.85 per step on the memorial stack); mixing the last
/// few iterates in the least-squares sense reaches the same fixed point in a fraction of the
/// passes. Only the levels that feed the merge (`state`) are mixed; the others follow `F`.
struct Anderson {
    memory: usize,
    /// Code levels that are observed and have a positive weight.
    state: Vec<usize>,
    /// Per state level: 1 / the first mapped value, so that the mixing weighs levels relatively.
    scale: Vec<f64>,
    prev: Option<(Vec<f64>, Vec<f64>)>,
    /// Differences of consecutive (F(x), F(x) − x), scaled, oldest first.
    history: std::collections::VecDeque<(Vec<f64>, Vec<f64>)>,
    last_norm: f64,
}

impl Anderson {
    fn new(memory: usize) -> Self {
        Anderson {
            memory,
            state: vec![],
            scale: vec![],
            prev: None,
            history: Default::default(),
            last_norm: f64::INFINITY,
        }
    }

    /// The next iterate from the current one `x` and its image `fx` (whole tables).
    fn step(&mut self, x: &[f64], fx: &[f64]) -> Vec<f64> {
        if self.scale.is_empty() {
            self.scale = self.state.iter().map(|&z| 1.0 / fx[z].max(1e-12)).collect();
        }
        let f: Vec<f64> = self
            .state
            .iter()
            .zip(&self.scale)
            .map(|(&z, s)| fx[z] * s)
            .collect();
        let g: Vec<f64> = self
            .state
            .iter()
            .zip(&self.scale)
            .zip(&f)
            .map(|((&z, s), f)| f - x[z] * s)
            .collect();
        let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        // Restart when the residual grows: the mixture overshot.
        if norm > 2.0 * self.last_norm {
            self.history.clear();
        }
        self.last_norm = norm;
        if let Some((pf, pg)) = self.prev.take() {
            let df = f.iter().zip(&pf).map(|(a, b)| a - b).collect();
            let dg = g.iter().zip(&pg).map(|(a, b)| a - b).collect();
            self.history.push_back((df, dg));
            if self.history.len() > self.memory {
                self.history.pop_front();
            }
        }
        let mut out = fx.to_vec();
        let gamma = self.mixing(&g);
        self.prev = Some((f, g));
        let Some(gamma) = gamma else {
            return out;
        };
        let (f, _) = self.prev.as_ref().expect("just set");
        for (i, (&z, s)) in self.state.iter().zip(&self.scale).enumerate() {
            let mut v = f[i];
            for ((df, _), gm) in self.history.iter().zip(&gamma) {
                v -= gm * df[i];
            }
            let v = v / s;
            // A mixture may leave the valid range at a noisy level: keep F's value there.
            if v.is_finite() && v > 0.0 {
                out[z] = v;
            }
        }
        out
    }

    /// γ minimising ‖g − ΔG γ‖ (regularised normal equations), or None without history.
    fn mixing(&self, g: &[f64]) -> Option<Vec<f64>> {
        let m = self.history.len();
        if m == 0 {
            return None;
        }
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let mut a = nalgebra::DMatrix::<f64>::zeros(m, m);
        let mut b = nalgebra::DVector::<f64>::zeros(m);
        for (i, (_, gi)) in self.history.iter().enumerate() {
            b[i] = dot(gi, g);
            for (j, (_, gj)) in self.history.iter().enumerate() {
                a[(i, j)] = dot(gi, gj);
            }
        }
        let reg = 1e-10 * a.trace().max(f64::MIN_POSITIVE);
        for i in 0..m {
            a[(i, i)] += reg;
        }
        let gamma = a.cholesky()?.solve(&b);
        gamma
            .iter()
            .all(|v| v.is_finite())
            .then(|| gamma.iter().copied().collect())
    }
}

/// Least information (observations' worth, `Σ (1 − α)`) for the leave-one-out update to determine a
/// level; less is filled from the neighbours. A level seen once, by a pixel whose other exposures
/// carry a tenth of its x, has 0.1: its value would then rest on a near-black or near-clipped
/// sample alone. (The second condition, 1e-4 of the count, bounds the cancellation in
/// `Σ t·x − I·Σ α`.)
const MIN_INFORMATION: f64 = 0.5;

/// The merge kernel fails only on shared-type invariants (the stack and response fit here).
fn merge_error(e: MergeError) -> CalibrateError {
    match e {
        MergeError::Core(c) => CalibrateError::Core(c),
        #[allow(unreachable_patterns)]
        other => CalibrateError::Degenerate(other.to_string()),
    }
}

/// One work block's accumulators: per copy, level and channel (`(copy·levels + z)·channels + c`)
/// the sum of `t·x` and, in the first iteration, the number of observations with an estimate.
struct Partial {
    sums: Vec<f64>,
    /// Observation counts (exact in f64 up to 2⁵³), laid out like `sums`.
    counts: Vec<f64>,
    /// Sums of the observations' own weight in their x, `α = w·t²/Σ w·t²`, laid out like `sums`.
    alpha: Vec<f64>,
    unestimated: Vec<usize>,
}

impl Partial {
    fn new(len: usize, count_channels: usize) -> Self {
        let counting = count_channels > 0;
        Partial {
            sums: vec![0.0; len],
            counts: vec![0.0; if counting { len } else { 0 }],
            alpha: vec![0.0; if counting { len } else { 0 }],
            unestimated: vec![0; count_channels],
        }
    }
}

/// `sums[(copy·levels + z)·ch + c] += t·x[k]` for the codes `z` of one frame row starting at
/// value `start`; pixel `p` of the row adds to copy `p mod copies` (1 or 4 copies). Neighbouring
/// pixels often share a code, and adding them to one memory cell serialises the additions (and
/// upsets the processor's load/store speculation); separate copies keep them independent.
fn scatter(
    data: &CodeData,
    start: usize,
    x: &[f32],
    t: f64,
    ch: usize,
    copies: usize,
    sums: &mut [f64],
) {
    match data {
        CodeData::U8(v) if ch == 3 && copies == 4 && sums.len() == 4 * 256 * 3 => {
            scatter_u8_rgb(&v[start..start + x.len()], x, t, sums)
        }
        CodeData::U8(v) => scatter_row(&v[start..start + x.len()], x, t, ch, copies, sums),
        CodeData::U16(v) => scatter_row(&v[start..start + x.len()], x, t, ch, copies, sums),
    }
}

fn scatter_row<T: Copy + Into<usize>>(
    codes: &[T],
    x: &[f32],
    t: f64,
    ch: usize,
    copies: usize,
    sums: &mut [f64],
) {
    match (ch, copies) {
        (1, 4) => scatter_fixed::<T, 1, 4>(codes, x, t, sums),
        (3, 4) => scatter_fixed::<T, 3, 4>(codes, x, t, sums),
        (1, _) => scatter_fixed::<T, 1, 1>(codes, x, t, sums),
        (3, _) => scatter_fixed::<T, 3, 1>(codes, x, t, sums),
        _ => {
            for (z, x) in codes.chunks_exact(ch).zip(x.chunks_exact(ch)) {
                for c in 0..ch {
                    sums[z[c].into() * ch + c] += t * f64::from(x[c]);
                }
            }
        }
    }
}

/// The 8-bit, 3-channel case with 4 copies of 256 × 3 sums: fixed-size tables indexed by a
/// `u8` code need no bounds checks.
fn scatter_u8_rgb(codes: &[u8], x: &[f32], t: f64, sums: &mut [f64]) {
    const N: usize = 256 * 3;
    let (s0, rest) = sums.split_at_mut(N);
    let (s1, rest) = rest.split_at_mut(N);
    let (s2, s3) = rest.split_at_mut(N);
    let mut cells: [&mut [f64; N]; 4] = [
        s0.try_into().expect("256 × 3 sums"),
        s1.try_into().expect("256 × 3 sums"),
        s2.try_into().expect("256 × 3 sums"),
        (&mut s3[..N]).try_into().expect("256 × 3 sums"),
    ];
    let zs = codes.chunks_exact(12);
    let (zr, xr) = (zs.remainder(), x.chunks_exact(12).remainder());
    for (z, x) in zs.zip(x.chunks_exact(12)) {
        for (k, cell) in cells.iter_mut().enumerate() {
            for c in 0..3 {
                cell[usize::from(z[k * 3 + c]) * 3 + c] += t * f64::from(x[k * 3 + c]);
            }
        }
    }
    for (z, x) in zr.chunks_exact(3).zip(xr.chunks_exact(3)) {
        for c in 0..3 {
            cells[0][usize::from(z[c]) * 3 + c] += t * f64::from(x[c]);
        }
    }
}

#[inline(always)]
fn scatter_fixed<T: Copy + Into<usize>, const C: usize, const K: usize>(
    codes: &[T],
    x: &[f32],
    t: f64,
    sums: &mut [f64],
) {
    let stride = sums.len() / K;
    let mut copies = sums.chunks_exact_mut(stride);
    let cells: [&mut [f64]; K] = std::array::from_fn(|_| copies.next().expect("K copies"));
    let (zs, zr) = (
        codes.chunks_exact(C * K),
        codes.chunks_exact(C * K).remainder(),
    );
    let (xs, xr) = (x.chunks_exact(C * K), x.chunks_exact(C * K).remainder());
    for (z, x) in zs.zip(xs) {
        for k in 0..K {
            for c in 0..C {
                cells[k][z[k * C + c].into() * C + c] += t * f64::from(x[k * C + c]);
            }
        }
    }
    for (z, x) in zr.chunks_exact(C).zip(xr.chunks_exact(C)) {
        for c in 0..C {
            cells[0][z[c].into() * C + c] += t * f64::from(x[c]);
        }
    }
}

/// Fills the levels where `observed` is false from the observed ones: geometric interpolation
/// between the nearest observed neighbours (linear where one of them is 0), and proportional to
/// the code below the lowest and above the highest observed level. Returns false when no level
/// is observed.
fn fill_empty_levels(v: &mut [f64], observed: &[bool]) -> bool {
    let obs: Vec<usize> = (0..v.len()).filter(|&z| observed[z]).collect();
    let (Some(&lo), Some(&hi)) = (obs.first(), obs.last()) else {
        return false;
    };
    for z in 0..lo {
        v[z] = v[lo] * z as f64 / lo as f64;
    }
    for z in hi + 1..v.len() {
        v[z] = if hi == 0 {
            v[0]
        } else {
            v[hi] * z as f64 / hi as f64
        };
    }
    for pair in obs.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if b == a + 1 {
            continue;
        }
        let (va, vb) = (v[a], v[b]);
        for (k, e) in v[a + 1..b].iter_mut().enumerate() {
            let f = (k + 1) as f64 / (b - a) as f64;
            *e = if va > 0.0 && vb > 0.0 {
                (va.ln() * (1.0 - f) + vb.ln() * f).exp()
            } else {
                va * (1.0 - f) + vb * f
            };
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::{no_progress, CodeImage, Frame};

    /// A gamma-2.2 camera looking at a log ramp, noiseless, with the codes of `bits` bits
    /// (128 × 32 pixels).
    fn gamma_stack(bits: u8, even_only: bool) -> ExposureStack {
        let (w, h) = (128, 32);
        let top = hdrkit_testkit::top_code(bits);
        // About a stop apart, in uneven steps (equal ratios leave the curve undetermined).
        let times = [0.05, 0.11, 0.3, 0.55, 1.3, 2.9, 6.1, 16.0];
        hdrkit_testkit::stack_from_fn(w, h, bits, &times, |i, t| {
            let e = hdrkit_testkit::log_ramp(i, w, h);
            let z = ((e * t).min(1.0).powf(1.0 / 2.2) * top).round() as u32;
            if even_only {
                z & !1
            } else {
                z
            }
        })
    }

    #[test]
    fn recovers_a_gamma_curve() {
        // 8 bits (the acceptance tests in crates/hdrkit/tests/robertson.rs cover 12 and 16 bits on
        // larger, noisy stacks: 4096 pixels do not determine 4096 levels).
        for bits in [8u8] {
            let stack = gamma_stack(bits, false);
            let p = RobertsonParams {
                subsample: Subsample::All,
                ..Default::default()
            };
            let (r, rep) = calibrate_robertson(&stack, &p, &no_progress).unwrap();
            let levels = 1usize << bits;
            let top = (levels - 1) as f64;
            assert_eq!(r.channel(0)[levels / 2], 1.0);
            let truth =
                |z: usize| (z as f64 / top).powf(2.2) / ((levels / 2) as f64 / top).powf(2.2);
            let (lo, hi) = (levels / 10, levels * 9 / 10);
            for z in lo..=hi {
                let rel = r.channel(0)[z] / truth(z) - 1.0;
                assert!(rel.abs() < 0.05, "{bits} bits, code {z}: {rel} ({rep:?})");
            }
            assert!(r.channel(0).iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn every_bit_depth_gives_a_finite_curve() {
        for bits in [2u8, 3, 4, 6, 7, 9, 10, 14, 16] {
            let stack = gamma_stack(bits, false);
            for p in [RobertsonParams::default(), RobertsonParams::opencv()] {
                let (r, rep) = calibrate_robertson(&stack, &p, &no_progress).unwrap();
                assert_eq!((r.bits(), rep.levels), (bits, 1 << bits));
                assert!(r.channel(0).iter().all(|v| v.is_finite() && *v >= 0.0));
                assert_eq!(r.channel(0)[1 << (bits - 1)], 1.0, "{bits} bits");
            }
        }
        let one_bit = gamma_stack(1, false);
        assert!(matches!(
            calibrate_robertson(&one_bit, &Default::default(), &no_progress),
            Err(CalibrateError::Degenerate(_))
        ));
    }

    #[test]
    fn the_curve_does_not_depend_on_the_thread_count() {
        let stack = gamma_stack(10, false);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| calibrate_robertson(&stack, &Default::default(), &no_progress))
                .unwrap()
        };
        let (a, ra) = run(1);
        let (b, rb) = run(3);
        assert_eq!(a, b);
        assert_eq!(ra, rb);
    }

    #[test]
    fn even_codes_only_give_no_nan() {
        let stack = gamma_stack(8, true);
        let (r, rep) =
            calibrate_robertson(&stack, &RobertsonParams::opencv(), &no_progress).unwrap();
        assert!(r.channel(0).iter().all(|v| v.is_finite() && *v >= 0.0));
        assert!(rep.observed_levels[0] <= 128, "{rep:?}");
        // Odd levels sit between their even neighbours.
        for z in (41..200).step_by(2) {
            let t = r.channel(0);
            assert!(
                t[z] >= t[z - 1].min(t[z + 1]) && t[z] <= t[z - 1].max(t[z + 1]),
                "code {z}"
            );
        }
    }

    #[test]
    fn filling_interpolates_in_log_and_extrapolates_proportionally() {
        let mut v = vec![0.0, 0.0, 2.0, 0.0, 8.0, 0.0];
        let obs = [false, false, true, false, true, false];
        assert!(fill_empty_levels(&mut v, &obs));
        assert_eq!(v[0], 0.0);
        assert!((v[1] - 1.0).abs() < 1e-12);
        assert!((v[3] - 4.0).abs() < 1e-12);
        assert!((v[5] - 10.0).abs() < 1e-12);
        assert!(!fill_empty_levels(&mut v, &[false; 6]));
    }

    #[test]
    fn all_black_stack_is_degenerate_and_bad_parameters_are_refused() {
        let frames = [1.0, 2.0, 4.0]
            .iter()
            .map(|&t| Frame {
                image: CodeImage::from_u8(8, 8, 1, vec![0; 64]).unwrap(),
                time: t,
                name: "b".into(),
            })
            .collect();
        let stack = ExposureStack::new(frames).unwrap();
        let e = calibrate_robertson(&stack, &Default::default(), &no_progress).unwrap_err();
        assert!(e.to_string().contains("all black"), "{e}");
        for p in [
            RobertsonParams {
                max_iter: 0,
                ..Default::default()
            },
            RobertsonParams {
                threshold: f64::NAN,
                ..Default::default()
            },
            RobertsonParams {
                subsample: Subsample::Rows(0),
                ..Default::default()
            },
        ] {
            assert!(matches!(
                calibrate_robertson(&stack, &p, &no_progress),
                Err(CalibrateError::Parameter(_))
            ));
        }
    }
}
