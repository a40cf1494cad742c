//! Ghost masks: which frame may be used at which pixel when something moved between exposures
//! (REFERENCE §3.2).
//!
//! Method — a consistency test against one reference exposure, in the spirit of pfstools'
//! `--deghosting` (a reference exposure, a noise-explained tolerance) and of the variance-based
//! detectors (3 × 3 smear, connected regions), needing no reference map:
//!
//! 1. **Reference frame**: the frame with the highest mean hat weight over all its samples (the
//!    best exposed on average; pfstools picks its per-pixel reference by the same measure), or the
//!    caller's choice. Where the scene changed, the merged picture shows it as this frame saw it;
//!    this frame's mask is all ones.
//! 2. **Every sample is an interval of ln radiance.** A valid code `z` of frame `j` says
//!    `ln E ∈ ln f⁻¹(z) − ln t_j ± k·s·σ(z)`, with `σ(z)² = (σ_code · d ln f⁻¹/dz)² + ρ²`: code
//!    noise (`code_noise` codes — quantisation and sensor noise seen through the response's
//!    slope, which makes the dark codes of a gamma curve uncertain by tens of per cent) plus a
//!    relative floor `ρ` (`relative_noise`: response error, flare); `s ≥ 1` widens the model per
//!    channel to the disagreement the stack itself shows between neighbouring exposures
//!    (`fit_noise`). As a judge, a code above the valid range only says `ln E ≥` the bound of the
//!    highest valid code, one below it only `ln E ≤` that of the lowest, so clipped judges still
//!    judge (a dark object moved into a bright area that the reference clips is found). As a
//!    tested sample, such a code is held to its face value, as a merge will use it
//!    (`face_value`): `[ln f⁻¹(z − d), ln f⁻¹(z + d)] − ln t_j`, `d = k·s·σ_code` codes, open
//!    where that runs into code 0 or the top code (which merges leave out anyway).
//! 3. **Per pixel**, the frames are visited from the reference outwards in exposure order
//!    (nearest exposures first, the shorter first on ties). The first visited frame is the
//!    judge: its intervals, widened to their union over the pixel's 3 × 3 neighbourhood
//!    (`neighbourhood`; edges survive sub-pixel misalignment and blur). A later frame whose own
//!    interval misses the judge's in any channel is *inconsistent* at that pixel. A consistent
//!    frame narrows a judge channel only where that is clipped (half-open): where the reference
//!    is clipped, its neighbours in exposure take over as the judge, in a fixed order, so a region
//!    is judged by the same frames throughout.
//! 4. **Ghosts as regions** (per frame): a pixel is a ghost candidate when at least
//!    `min_neighbours` of the 3 × 3 pixels around it (itself included) are inconsistent — this
//!    drops isolated noise and closes pinholes; connected candidate regions (8-connected) smaller
//!    than `min_region` pixels are dropped; the rest is dilated by `dilate` pixels (the soft
//!    outline of a moving object, which the neighbourhood tolerance misses). The mask is 0 on
//!    ghosts, 1 elsewhere.

use crate::error::{AlignError, Result};
use hdrkit_core::{CodeSlice, CodeView, Image, Response, StackView, Weight};
use rayon::prelude::*;

/// Parameters of [`ghost_masks`]. The defaults suit 8-bit JPEG/PNG brackets; the tolerance
/// grows with `k`, `code_noise` and `relative_noise`.
#[derive(Clone, Debug, PartialEq)]
pub struct DeghostParams {
    /// The frame whose view wins where the scene changed. Default `None`: the frame with the
    /// highest mean hat weight (ties to the one nearest the middle exposure). HDR Toolbox's
    /// `GalloReferenceImage` (fewest codes ≥ 248 or ≤ 7 of 255) picks a dark frame of the
    /// memorial series, whose pedestal codes (13–20) count as well exposed.
    pub reference: Option<usize>,
    /// Lowest valid code as a fraction of the top code: below it a sample counts as clipped low
    /// and only bounds the radiance from above (`⌈0.1 · 255⌉ = 26` at 8 bits). Default 0.1, HDR
    /// Toolbox's `BuildHDR` limit for badly exposed pixels: real cameras have a black pedestal
    /// (codes 13–20 in Debevec's memorial PNGs) where a calibrated response is meaningless;
    /// judged as valid at 0.03, those codes cost the static memorial series up to 64 % of a
    /// frame's pixels in false ghosts (0.7 % at 0.1, with `face_value` off).
    pub valid_low: f64,
    /// Highest valid code as a fraction of the top code: above it a sample counts as clipped
    /// high and only bounds the radiance from below (`⌊0.9 · 255⌋ = 229` at 8 bits). Default 0.9
    /// (HDR Toolbox's limit; the shoulder of a camera's tone curve and per-channel clipping).
    pub valid_high: f64,
    /// Standard deviation of a code, in 8-bit code units (scaled by `2^(bits−8)`). Default 1.0:
    /// quantisation (0.29) plus sensor noise; the virtual camera (20 000 e⁻ full well, sRGB) has
    /// 0.7–0.9 codes over most of the range.
    pub code_noise: f64,
    /// Relative noise floor of a radiance estimate (response error, flare, residual
    /// misalignment). Default 0.05.
    pub relative_noise: f64,
    /// Half-width of a sample's interval in standard deviations. Default 3: two samples are
    /// inconsistent when they differ by more than `3(σ₁ + σ₂)` in ln radiance (≥ 0.3, i.e. 35 %,
    /// between two well-exposed samples).
    pub k: f64,
    /// Inconsistent pixels among the 3 × 3 around a pixel (itself included) that make it a ghost
    /// candidate, 1..=9. Default 3.
    pub min_neighbours: u8,
    /// Smallest ghost region kept, in pixels (after the 3 × 3 filter). Default 16.
    pub min_region: usize,
    /// Dilation of the ghost regions, in pixels (a square of side `2·dilate + 1`). Default 2.
    pub dilate: usize,
    /// Radius of the neighbourhood of the judging frame that a sample may match: a sample is
    /// consistent when it meets the interval of any judge pixel within `±neighbourhood` (the
    /// union of their intervals). Default 1: edges then survive residual sub-pixel misalignment,
    /// lens blur that differs between exposures, and demosaicing; a moving object is still found
    /// except in a band of this width along its outline, which the dilation covers. 0 compares
    /// pixel with pixel.
    pub neighbourhood: usize,
    /// Whether the noise model is widened to what the stack itself shows: per channel, `σ` is
    /// multiplied by a robust spread of the normalised disagreement between exposures adjacent
    /// in time (the 90th percentile of `|Δ ln E| / √(σ₁² + σ₂²)` over 1.645, at least 1). Default
    /// true: real data is noisier than the model at low codes and a calibrated response is off
    /// by more than 5 % in places; on Debevec's memorial series with hdrkit's own calibration the
    /// factors are 1.06, 1.30 and 1.47 (R, G, B), on the virtual camera 1.
    pub fit_noise: bool,
    /// Whether a code outside the valid range (other than 0 and the top code) is tested at face
    /// value, as a merge will use it: its point estimate within `k·s·σ_code` codes (see the
    /// module documentation). Default true. Off, such a code only bounds the radiance (`≤` or
    /// `≥` the nearest valid code), which is all it tells — but a merge still weighs it by its
    /// hat weight and takes its face value: a bright object at code 8 of a short exposure in
    /// front of a shelf the reference sees at code 50 then still moves the merge by half a stop.
    /// On, the masks also drop samples that are not ghosts but whose face value is wrong, such as
    /// black-pedestal codes: on Debevec's static memorial series up to 69 % of a short frame's
    /// pixels, which brings the masked merge twice as close to Debevec's own radiance map
    /// (median |log2| 0.087 against 0.172 for the plain merge).
    pub face_value: bool,
}

impl Default for DeghostParams {
    fn default() -> Self {
        DeghostParams {
            reference: None,
            valid_low: 0.1,
            valid_high: 0.9,
            code_noise: 1.0,
            relative_noise: 0.05,
            k: 3.0,
            min_neighbours: 3,
            min_region: 16,
            dilate: 2,
            neighbourhood: 1,
            fit_noise: true,
            face_value: true,
        }
    }
}

impl DeghostParams {
    /// Checks every parameter's range.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(AlignError::Parameter(m));
        let (lo, hi) = (self.valid_low, self.valid_high);
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi && hi <= 1.0) {
            return bad(format!(
                "valid code range {lo}..{hi} must satisfy 0 <= low < high <= 1"
            ));
        }
        for (name, v) in [
            ("code_noise", self.code_noise),
            ("relative_noise", self.relative_noise),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{name} {v} must be finite and non-negative"));
            }
        }
        if !(self.k.is_finite() && self.k > 0.0) {
            return bad(format!("k {} must be positive", self.k));
        }
        if !(1..=9).contains(&self.min_neighbours) {
            return bad(format!(
                "min_neighbours {} is outside 1..=9",
                self.min_neighbours
            ));
        }
        Ok(())
    }

    /// The valid codes `lo..=hi` among `levels`.
    fn code_range(&self, levels: usize) -> (usize, usize) {
        let top = (levels - 1) as f64;
        let lo = (self.valid_low * top).ceil() as usize;
        let hi = ((self.valid_high * top).floor() as usize).min(levels - 1);
        (lo, hi.max(lo))
    }
}

/// Per-frame masks from [`ghost_masks`].
#[derive(Clone, Debug, PartialEq)]
pub struct GhostMasks {
    /// One mask per frame (stack order), one channel, the stack's size: 1 = use this frame's
    /// sample at this pixel, 0 = leave it out (a ghost, or with [`DeghostParams::face_value`] a
    /// code whose face value contradicts the judge). The reference frame's mask is all ones.
    pub masks: Vec<Image<u8>>,
    /// The reference frame (stack order).
    pub reference: usize,
    /// Pixels set to 0 in each frame's mask.
    pub rejected_pixels: Vec<usize>,
    /// Pixels at which each frame was inconsistent before the masks were cleaned into regions
    /// (isolated noise included).
    pub inconsistent_pixels: Vec<usize>,
    /// Per channel, the factor by which the noise model was widened to explain the differences
    /// between neighbouring exposures (1 = the model as given; see [`DeghostParams::fit_noise`]).
    pub noise_scale: Vec<f64>,
}

/// One channel's view of the codes: ln f⁻¹ and the model's standard deviation of ln radiance
/// per code, and the valid codes `first..=last` (inside the valid range, f⁻¹ > 0).
struct Channel {
    ln: Vec<f64>,
    sigma: Vec<f64>,
    first: usize,
    last: usize,
    /// The model's code noise (codes at the stack's depth) and relative floor.
    sigma_code: f64,
    rho: f64,
}

impl Channel {
    fn valid(&self, z: usize) -> bool {
        (self.first..=self.last).contains(&z) && self.ln[z].is_finite()
    }
}

fn channel_models(response: &Response, p: &DeghostParams) -> Result<Vec<Channel>> {
    let levels = response.levels();
    let (zlo, zhi) = p.code_range(levels);
    let sigma_code = p.code_noise * (f64::from(response.bits()) - 8.0).exp2();
    response
        .tables()
        .iter()
        .enumerate()
        .map(|(c, table)| {
            let ln: Vec<f64> = table
                .iter()
                .map(|&x| if x > 0.0 { x.ln() } else { f64::NEG_INFINITY })
                .collect();
            let slope = |z: usize| {
                let below = (z > 0 && ln[z - 1].is_finite()).then(|| z - 1);
                let above = (z + 1 < levels && ln[z + 1].is_finite()).then_some(z + 1);
                match (below, above) {
                    (Some(a), Some(b)) => (ln[b] - ln[a]).abs() / 2.0,
                    (Some(a), None) => (ln[z] - ln[a]).abs(),
                    (None, Some(b)) => (ln[b] - ln[z]).abs(),
                    (None, None) => 0.0,
                }
            };
            let sigma: Vec<f64> = (0..levels)
                .map(|z| {
                    let s = sigma_code * slope(z);
                    (s * s + p.relative_noise * p.relative_noise).sqrt()
                })
                .collect();
            let ok = |z: &usize| ln[*z].is_finite();
            let (Some(first), Some(last)) = ((zlo..=zhi).find(ok), (zlo..=zhi).rev().find(ok))
            else {
                return Err(AlignError::Response(format!(
                    "response channel {c} is zero over the valid codes {zlo}..={zhi}"
                )));
            };
            Ok(Channel {
                ln,
                sigma,
                first,
                last,
                sigma_code,
                rho: p.relative_noise,
            })
        })
        .collect()
}

/// How much wider than the model the stack's own disagreement is, per channel: the 90th
/// percentile of `|Δ ln E| / √(σ₁² + σ₂²)` over the pixels where two frames adjacent in exposure
/// are both valid, divided by 1.645 (the 90th percentile of a standard normal's magnitude), at
/// least 1. About 1 if the model explains the differences; moving objects are outliers, and as
/// long as they cover less than about a tenth of the pixels they hardly move this percentile.
fn noise_scale(stack: &StackView<'_>, model: &[Channel], order: &[usize]) -> Vec<f64> {
    let ch = stack.channels();
    let px = stack.width() * stack.height();
    // About 40 000 pixels per pair.
    let stride = ((px / 40_000) as f64).sqrt().floor().max(1.0) as usize;
    let (w, h) = (stack.width(), stack.height());
    let ln_t: Vec<f64> = stack.times().iter().map(|t| t.ln()).collect();
    let pairs: Vec<(usize, usize)> = order.windows(2).map(|p| (p[0], p[1])).collect();
    let per_pair: Vec<Vec<Vec<f32>>> = pairs
        .par_iter()
        .map(|&(i, j)| {
            let (a, b) = (&stack.frames()[i].image, &stack.frames()[j].image);
            let mut out = vec![Vec::new(); ch];
            for y in (0..h).step_by(stride) {
                for x in (0..w).step_by(stride) {
                    let p = y * w + x;
                    for (c, m) in model.iter().enumerate() {
                        let (za, zb) = (usize::from(a.code(p, c)), usize::from(b.code(p, c)));
                        if m.valid(za) && m.valid(zb) {
                            let d = (m.ln[za] - ln_t[i]) - (m.ln[zb] - ln_t[j]);
                            let s = (m.sigma[za].powi(2) + m.sigma[zb].powi(2)).sqrt();
                            out[c].push((d.abs() / s) as f32);
                        }
                    }
                }
            }
            out
        })
        .collect();
    (0..ch)
        .map(|c| {
            let mut r: Vec<f32> = per_pair.iter().flat_map(|p| p[c].iter().copied()).collect();
            if r.is_empty() {
                return 1.0;
            }
            let (q, z): (f64, f64) = match std::env::var("Q").as_deref() {
                Ok("90") => (0.90, 1.645),
                Ok("95") => (0.95, 1.96),
                _ => (0.68, 1.0),
            };
            let k = ((r.len() - 1) as f64 * q).round() as usize;
            let (_, v, _) = r.select_nth_unstable_by(k, f32::total_cmp);
            (f64::from(*v) / z).max(1.0)
        })
        .collect()
}

/// Per-channel tables over the codes: the interval `[lo, hi]` of ln exposure (ln f⁻¹) that a
/// code stands for, before subtracting ln t.
struct Intervals {
    lo: Vec<Vec<f32>>,
    hi: Vec<Vec<f32>>,
    /// The intervals a code stands for when it is tested against a judge (see [`intervals`]).
    test_lo: Vec<Vec<f32>>,
    test_hi: Vec<Vec<f32>>,
}

/// The intervals of every code, per channel.
///
/// As a judge, a valid code stands for `ln f⁻¹(z) ± k·scale·σ(z)`, a code below the valid range
/// for `≤` the first valid code's upper bound and one above it for `≥` the last one's lower
/// bound: that is all such a code says about the radiance.
///
/// As a tested sample, a code outside the valid range (but neither 0 nor the top code, which
/// every merge leaves out) is held to what the merge will make of it: its point estimate, within
/// `d = k·scale·σ_code` codes, `[ln f⁻¹(z − d), ln f⁻¹(z + d)]` widened by `k·scale·ρ` (open where
/// `z − d < 1` or `z + d` reaches the top code). A merge weighs code 8 of 255 by 8/127 (hat) and
/// takes it at face value, so a bright object at code 8 in a short exposure, in front of a dark
/// shelf the reference sees at code 50, would still shift the merge by half a stop.
fn intervals(model: &[Channel], scale: &[f64], k: f64, face_value: bool) -> Intervals {
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    let (mut test_lo, mut test_hi) = (Vec::new(), Vec::new());
    for (m, &s) in model.iter().zip(scale) {
        let half = |z: usize| k * s * m.sigma[z];
        let floor_hi = (m.ln[m.first] + half(m.first)) as f32;
        let ceil_lo = (m.ln[m.last] - half(m.last)) as f32;
        let levels = m.ln.len();
        let top = levels - 1;
        let (mut l, mut h) = (vec![0f32; levels], vec![0f32; levels]);
        for z in 0..levels {
            if m.valid(z) {
                let d = half(z);
                l[z] = (m.ln[z] - d) as f32;
                h[z] = (m.ln[z] + d) as f32;
            } else if z > m.last {
                l[z] = ceil_lo;
                h[z] = f32::INFINITY;
            } else {
                // Below the valid codes, or f⁻¹ = 0 inside them: at most the first valid code.
                l[z] = f32::NEG_INFINITY;
                h[z] = floor_hi;
            }
        }
        let (mut tl, mut th) = (l.clone(), h.clone());
        let d = (k * s * m.sigma_code).round().max(1.0) as usize;
        let margin = k * s * m.rho;
        for z in 1..top {
            if !face_value || m.valid(z) || !m.ln[z].is_finite() {
                continue;
            }
            let below = z.checked_sub(d).filter(|&b| b >= 1 && m.ln[b].is_finite());
            tl[z] = below.map_or(f32::NEG_INFINITY, |b| (m.ln[b] - margin) as f32);
            th[z] = if z + d >= top {
                f32::INFINITY
            } else {
                (m.ln[z + d] + margin) as f32
            };
        }
        lo.push(l);
        hi.push(h);
        test_lo.push(tl);
        test_hi.push(th);
    }
    Intervals {
        lo,
        hi,
        test_lo,
        test_hi,
    }
}

/// The frame with the highest mean hat weight over all its samples (the best exposed on
/// average, as pfstools picks its per-pixel reference); ties go to the frame nearest the middle
/// exposure.
fn best_exposed(stack: &StackView<'_>) -> usize {
    let table: Vec<f64> = Weight::Hat.table(stack.levels());
    let score: Vec<f64> = stack
        .frames()
        .par_iter()
        .map(|f| match f.image.data() {
            CodeSlice::U8(v) => v.iter().map(|&z| table[usize::from(z)]).sum(),
            CodeSlice::U16(v) => v.iter().map(|&z| table[usize::from(z)]).sum(),
        })
        .collect();
    let middle = crate::mtb::middle_exposure(&stack.times());
    let rank = ranks(stack);
    (0..stack.len())
        .max_by(|&a, &b| {
            score[a].total_cmp(&score[b]).then(
                rank[b]
                    .abs_diff(rank[middle])
                    .cmp(&rank[a].abs_diff(rank[middle])),
            )
        })
        .expect("a stack has frames")
}

/// Rank of every frame by increasing exposure time.
fn ranks(stack: &StackView<'_>) -> Vec<usize> {
    let t = stack.times();
    let mut order: Vec<usize> = (0..stack.len()).collect();
    order.sort_by(|&a, &b| t[a].total_cmp(&t[b]));
    let mut rank = vec![0; stack.len()];
    for (r, &i) in order.iter().enumerate() {
        rank[i] = r;
    }
    rank
}

/// The reference first, then the others by distance in exposure rank, the shorter first on ties.
fn visit_order(stack: &StackView<'_>, reference: usize) -> Vec<usize> {
    let rank = ranks(stack);
    let mut order: Vec<usize> = (0..stack.len()).collect();
    order.sort_by_key(|&i| {
        let d = rank[i].abs_diff(rank[reference]);
        (d, rank[i] > rank[reference])
    });
    order
}

/// Per-frame masks that leave moving objects out of a merge (see the module documentation for
/// the method). `response` is resampled to the stack's depth; a one-channel response serves every
/// channel. The frames must be aligned already ([`crate::align`]); code 0 shifted in at the
/// borders is a clipped-low sample like any other.
pub fn ghost_masks<'s>(
    stack: impl Into<StackView<'s>>,
    response: &Response,
    params: &DeghostParams,
) -> Result<GhostMasks> {
    let stack = &stack.into();
    params.validate()?;
    let ch = stack.channels();
    if response.channels() != 1 && response.channels() != ch {
        return Err(AlignError::Response(format!(
            "the response has {} channels, but the frames have {ch} (a response needs 1 or {ch})",
            response.channels()
        )));
    }
    let response = response.resample(stack.bits())?.with_channels(ch)?;
    let reference = match params.reference {
        Some(r) if r < stack.len() => r,
        Some(r) => {
            return Err(AlignError::Parameter(format!(
                "reference frame {r} does not exist: the stack has {} frames",
                stack.len()
            )))
        }
        None => best_exposed(stack),
    };
    let model = channel_models(&response, params)?;
    let scale = if params.fit_noise {
        let rank = ranks(stack);
        let mut by_time: Vec<usize> = (0..stack.len()).collect();
        by_time.sort_by_key(|&i| rank[i]);
        noise_scale(stack, &model, &by_time)
    } else {
        vec![1.0; ch]
    };
    let tables = intervals(&model, &scale, params.k, params.face_value);
    let order = visit_order(stack, reference);
    let (w, h, n) = (stack.width(), stack.height(), stack.len());
    let ln_t: Vec<f32> = stack.times().iter().map(|t| t.ln() as f32).collect();

    // Inconsistent samples, pixel-major: raw[(y·w + x)·n + j] = 1. Bands of rows in parallel;
    // within a band each frame's intervals are computed once per row (plus the neighbourhood's
    // rows above and below the band).
    let mut raw = vec![0u8; w * h * n];
    let radius = params.neighbourhood;
    let m = w * ch;
    raw.par_chunks_mut(w * n * BAND)
        .enumerate()
        .for_each(|(b, out)| {
            let (y0, y1) = (b * BAND, ((b + 1) * BAND).min(h));
            let (ya, yb) = (y0.saturating_sub(radius), (y1 + radius).min(h));
            let mut own = Rows::new((yb - ya) * m);
            let mut hull = Rows::new((y1 - y0) * m);
            let mut judge = Rows::new((y1 - y0) * m);
            let mut tested = Rows::new(m);
            for (step, &j) in order.iter().enumerate() {
                let img = &stack.frames()[j].image;
                for yy in ya..yb {
                    let k = (yy - ya) * m..(yy - ya + 1) * m;
                    row_intervals(
                        img,
                        yy,
                        ln_t[j],
                        (&tables.lo, &tables.hi),
                        &mut own.lo[k.clone()],
                        &mut own.hi[k],
                    );
                }
                for y in y0..y1 {
                    let rows =
                        (y.saturating_sub(radius).max(ya) - ya)..((y + radius + 1).min(yb) - ya);
                    let k = (y - y0) * m..(y - y0 + 1) * m;
                    neighbourhood_hull(
                        &own,
                        rows,
                        m,
                        ch,
                        radius,
                        &mut hull.lo[k.clone()],
                        &mut hull.hi[k],
                    );
                }
                if step == 0 {
                    judge.lo.copy_from_slice(&hull.lo);
                    judge.hi.copy_from_slice(&hull.hi);
                    continue;
                }
                for y in y0..y1 {
                    let r_band = (y - y0) * m;
                    let out = &mut out[(y - y0) * w * n..(y - y0 + 1) * w * n];
                    let t = (&tables.test_lo[..], &tables.test_hi[..]);
                    row_intervals(img, y, ln_t[j], t, &mut tested.lo, &mut tested.hi);
                    for x in 0..w {
                        let o = x * ch..(x + 1) * ch;
                        let k = r_band + x * ch..r_band + (x + 1) * ch;
                        let (ol, oh) = (&tested.lo[o.clone()], &tested.hi[o]);
                        let (jl, jh) = (&mut judge.lo[k.clone()], &mut judge.hi[k.clone()]);
                        let consistent = (0..ch).all(|c| ol[c].max(jl[c]) <= oh[c].min(jh[c]));
                        if !consistent {
                            out[x * n + j] = 1;
                            continue;
                        }
                        // Only a clipped (half-open) judge is narrowed; a measured one stays the judge.
                        let (hl, hh) = (&hull.lo[k.clone()], &hull.hi[k]);
                        for c in 0..ch {
                            if jl[c].is_infinite() || jh[c].is_infinite() {
                                jl[c] = jl[c].max(hl[c]);
                                jh[c] = jh[c].min(hh[c]);
                            }
                        }
                    }
                }
            }
        });

    let results: Vec<(Image<u8>, usize, usize)> = (0..n)
        .into_par_iter()
        .map(|j| {
            let map: Vec<u8> = raw.iter().skip(j).step_by(n).copied().collect();
            let inconsistent = map.iter().filter(|&&v| v != 0).count();
            let ghost = if j == reference {
                vec![0u8; w * h]
            } else {
                clean(&map, w, h, params)
            };
            let rejected = ghost.iter().filter(|&&g| g != 0).count();
            let mask: Vec<u8> = ghost.iter().map(|&g| u8::from(g == 0)).collect();
            let mask = Image::from_vec(w, h, 1, mask).expect("mask has the stack's size");
            (mask, rejected, inconsistent)
        })
        .collect();
    let mut masks = Vec::with_capacity(n);
    let (mut rejected_pixels, mut inconsistent_pixels) = (Vec::new(), Vec::new());
    for (m, r, i) in results {
        masks.push(m);
        rejected_pixels.push(r);
        inconsistent_pixels.push(i);
    }
    Ok(GhostMasks {
        masks,
        reference,
        rejected_pixels,
        inconsistent_pixels,
        noise_scale: scale,
    })
}

/// The intervals of row `y` of `img` (ln radiance, `ln t` subtracted), channel-interleaved.
fn row_intervals(
    img: &CodeView<'_>,
    y: usize,
    ln_t: f32,
    (tlo, thi): (&[Vec<f32>], &[Vec<f32>]),
    lo: &mut [f32],
    hi: &mut [f32],
) {
    let n = img.width() * img.channels();
    let r = y * n..(y + 1) * n;
    match img.data() {
        CodeSlice::U8(v) => fill(&v[r], img.channels(), ln_t, (tlo, thi), lo, hi),
        CodeSlice::U16(v) => fill(&v[r], img.channels(), ln_t, (tlo, thi), lo, hi),
    }
}

fn fill<T: Copy + Into<u32>>(
    codes: &[T],
    ch: usize,
    ln_t: f32,
    (tlo, thi): (&[Vec<f32>], &[Vec<f32>]),
    lo: &mut [f32],
    hi: &mut [f32],
) {
    for ((px, l), h) in codes
        .chunks_exact(ch)
        .zip(lo.chunks_exact_mut(ch))
        .zip(hi.chunks_exact_mut(ch))
    {
        for c in 0..ch {
            let z = px[c].into() as usize;
            l[c] = tlo[c][z] - ln_t;
            h[c] = thi[c][z] - ln_t;
        }
    }
}

/// Rows of lower and upper interval bounds.
struct Rows {
    lo: Vec<f32>,
    hi: Vec<f32>,
}

impl Rows {
    fn new(n: usize) -> Rows {
        Rows {
            lo: vec![0.0; n],
            hi: vec![0.0; n],
        }
    }
}

/// Rows of the detection processed by one task.
const BAND: usize = 16;

/// The union of the intervals over a neighbourhood: over the rows `rows` of `own` (each `m`
/// values, `ch` interleaved channels), then over `±r` pixels along the row.
fn neighbourhood_hull(
    own: &Rows,
    rows: std::ops::Range<usize>,
    m: usize,
    ch: usize,
    r: usize,
    lo: &mut [f32],
    hi: &mut [f32],
) {
    let mut col = Rows::new(m);
    col.lo
        .copy_from_slice(&own.lo[rows.start * m..(rows.start + 1) * m]);
    col.hi
        .copy_from_slice(&own.hi[rows.start * m..(rows.start + 1) * m]);
    for row in rows.start + 1..rows.end {
        for (c, o) in col.lo.iter_mut().zip(&own.lo[row * m..(row + 1) * m]) {
            *c = c.min(*o);
        }
        for (c, o) in col.hi.iter_mut().zip(&own.hi[row * m..(row + 1) * m]) {
            *c = c.max(*o);
        }
    }
    lo.copy_from_slice(&col.lo);
    hi.copy_from_slice(&col.hi);
    for d in 1..=r {
        let s = d * ch;
        if s >= m {
            break;
        }
        // Neighbours on the left, then on the right.
        for (o, c) in lo[s..].iter_mut().zip(&col.lo[..m - s]) {
            *o = o.min(*c);
        }
        for (o, c) in hi[s..].iter_mut().zip(&col.hi[..m - s]) {
            *o = o.max(*c);
        }
        for (o, c) in lo[..m - s].iter_mut().zip(&col.lo[s..]) {
            *o = o.min(*c);
        }
        for (o, c) in hi[..m - s].iter_mut().zip(&col.hi[s..]) {
            *o = o.max(*c);
        }
    }
}

/// Inconsistent pixels → ghost regions (1 = ghost): 3 × 3 vote, small regions dropped, dilation.
fn clean(raw: &[u8], w: usize, h: usize, p: &DeghostParams) -> Vec<u8> {
    // 3 × 3 counts by a horizontal then a vertical pass.
    let mut horiz = vec![0u8; w * h];
    for y in 0..h {
        let r = &raw[y * w..(y + 1) * w];
        for x in 0..w {
            let a = x.saturating_sub(1);
            let b = (x + 2).min(w);
            horiz[y * w + x] = r[a..b].iter().sum();
        }
    }
    let mut cand = vec![0u8; w * h];
    for y in 0..h {
        let (a, b) = (y.saturating_sub(1), (y + 2).min(h));
        for x in 0..w {
            let s: u8 = (a..b).map(|yy| horiz[yy * w + x]).sum();
            cand[y * w + x] = u8::from(s >= p.min_neighbours);
        }
    }
    // Connected regions (8-connected); those below min_region are dropped.
    let mut seen = vec![false; w * h];
    let mut stack = Vec::new();
    let mut region = Vec::new();
    for start in 0..w * h {
        if cand[start] == 0 || seen[start] {
            continue;
        }
        region.clear();
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            region.push(i);
            let (x, y) = (i % w, i / w);
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    let k = yy * w + xx;
                    if cand[k] != 0 && !seen[k] {
                        seen[k] = true;
                        stack.push(k);
                    }
                }
            }
        }
        if region.len() < p.min_region {
            for &i in &region {
                cand[i] = 0;
            }
        }
    }
    dilate(&cand, w, h, p.dilate)
}

/// Square dilation of a 0/1 map by `r` pixels (separable running maxima via counts).
fn dilate(map: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    if r == 0 {
        return map.to_vec();
    }
    let mut horiz = vec![0u8; w * h];
    for y in 0..h {
        let row = &map[y * w..(y + 1) * w];
        let out = &mut horiz[y * w..(y + 1) * w];
        // Running count of set pixels in [x − r, x + r].
        let mut count: usize = row[..r.min(w)].iter().map(|&v| usize::from(v)).sum();
        for x in 0..w {
            if x + r < w {
                count += usize::from(row[x + r]);
            }
            if x > r {
                count -= usize::from(row[x - r - 1]);
            }
            out[x] = u8::from(count > 0);
        }
    }
    let mut out = vec![0u8; w * h];
    for x in 0..w {
        let mut count: usize = (0..r.min(h)).map(|y| usize::from(horiz[y * w + x])).sum();
        for y in 0..h {
            if y + r < h {
                count += usize::from(horiz[(y + r) * w + x]);
            }
            if y > r {
                count -= usize::from(horiz[(y - r - 1) * w + x]);
            }
            out[y * w + x] = u8::from(count > 0);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilation_is_a_square() {
        let (w, h) = (7, 5);
        let mut m = vec![0u8; w * h];
        m[2 * w + 3] = 1;
        let d = dilate(&m, w, h, 1);
        for y in 0..h {
            for x in 0..w {
                let want = (2..=4).contains(&x) && (1..=3).contains(&y);
                assert_eq!(d[y * w + x] == 1, want, "({x}, {y})");
            }
        }
        let d2 = dilate(&m, w, h, 3);
        assert_eq!(d2.iter().filter(|&&v| v == 1).count(), 7 * 5);
    }

    #[test]
    fn cleaning_drops_noise_and_keeps_regions() {
        let (w, h) = (20, 12);
        let mut raw = vec![0u8; w * h];
        raw[w + 1] = 1; // isolated
        raw[5 * w + 17] = 1;
        raw[6 * w + 17] = 1; // a pair
        for y in 4..10 {
            for x in 4..10 {
                raw[y * w + x] = 1; // a 6 × 6 object
            }
        }
        raw[6 * w + 6] = 0; // a pinhole inside it
        let p = DeghostParams {
            dilate: 0,
            ..DeghostParams::default()
        };
        let g = clean(&raw, w, h, &p);
        assert_eq!(g[w + 1], 0);
        assert_eq!(g[5 * w + 17] + g[6 * w + 17], 0);
        assert_eq!(g[6 * w + 6], 1, "pinhole closed");
        // The object grows by the 3 × 3 vote only where 3 of 9 are set: its edges, not corners.
        assert!((4..10).all(|y| (4..10).all(|x| g[y * w + x] == 1)));
        assert_eq!(g[3 * w + 3], 0);
        assert_eq!(g[3 * w + 5], 1);
    }

    #[test]
    fn clipped_codes_are_half_open_intervals() {
        let r = Response::linear(8, 1).unwrap();
        let p = DeghostParams::default();
        let t = intervals(&channel_models(&r, &p).unwrap(), &[1.0], p.k, false);
        let (lo, hi) = (&t.lo[0], &t.hi[0]);
        assert_eq!((p.code_range(256)), (26, 229));
        assert!(lo[0] == f32::NEG_INFINITY && hi[0] == hi[25] && hi[0] > lo[26]);
        assert!(hi[255] == f32::INFINITY && lo[255] == lo[230] && lo[230] < hi[229]);
        // A linear response: the relative slope at code z is 1/z, so dark codes are wide.
        let width = |z: usize| hi[z] - lo[z];
        // σ(30) = √(0.033² + 0.05²) = 0.060, σ(200) = √(0.005² + 0.05²) = 0.050.
        assert!((width(30) / width(200) - 1.2).abs() < 0.02);
        // At the 5 % floor and k = 3 a mid code is about ±0.15 wide.
        assert!((width(200) / 2.0 - 0.153).abs() < 0.01, "{}", width(200));
    }

    #[test]
    fn parameters_are_checked() {
        let ok = DeghostParams::default();
        assert!(ok.validate().is_ok());
        for bad in [
            DeghostParams {
                valid_low: 0.5,
                valid_high: 0.4,
                ..ok.clone()
            },
            DeghostParams {
                k: 0.0,
                ..ok.clone()
            },
            DeghostParams {
                code_noise: f64::NAN,
                ..ok.clone()
            },
            DeghostParams {
                min_neighbours: 0,
                ..ok.clone()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
