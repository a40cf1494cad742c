//! Ward's median threshold bitmap (MTB) alignment (JGT 2003; REFERENCE §3.1): translation-only
//! registration of exposures, invariant to exposure because it compares which pixels are
//! brighter than a percentile of each image (Ward: the median), which a monotone response maps
//! to the same scene radiance in every exposure.
//!
//! What differs from Ward's paper and OpenCV's `AlignMTB`, each measured on the virtual camera
//! (see the crate's tests) and each documented where it is implemented:
//! - the threshold percentile is chosen per pair so that it is well exposed in both images
//!   ([`Threshold::Adaptive`]) and is taken over the region the two share at the shift found;
//! - frames are chained to their neighbours in exposure order ([`MtbParams::chain`]);
//! - the coarse levels are replaced by an exhaustive search at 1/2^(max_bits−4) resolution and the
//!   error is a fraction of the pixels compared, not a raw count;
//! - ties stay at the centre of the search.

use crate::bitmap::{bitmaps, grey, shift_error, Bitmaps, Grey, Histogram, Pyramid};
use crate::error::{AlignError, Result};
use hdrkit_core::{CodeImage, ExposureStack};
use rayon::prelude::*;

/// Largest accepted `max_bits` (shifts up to 32 767 px).
pub const MAX_BITS_LIMIT: u32 = 15;

/// Parameters of [`estimate_shifts`], [`calculate_shift`] and [`align`].
#[derive(Clone, Debug, PartialEq)]
pub struct MtbParams {
    /// The search reaches shifts up to `2^max_bits − 1` pixels in x and in y (from each frame's
    /// neighbour's shift when chaining). Default 6 (63 px), as OpenCV's `createAlignMTB` (its
    /// documentation: 5 or 6 bits for 31 or 63 px) and Ward's paper. 1..=15; frames must be at
    /// least `2^(max_bits+1)` pixels on each side (128 for 6 bits) — OpenCV instead lowers the
    /// depth silently for small images.
    pub max_bits: u32,
    /// Half-width of the band around the threshold that the exclusion bitmap leaves out (noise
    /// near the threshold), in 8-bit code units; scaled by `2^(bits−8)` for other depths (16 codes at
    /// 10 bits, 1 024 at 16 bits). Default 4, as Ward and OpenCV.
    pub exclude_range: u32,
    /// Index (in stack order) of the frame the others are aligned to. Default `None`: the middle
    /// exposure by time — the frame at index `n/2` of the frames sorted by increasing exposure
    /// time — as OpenCV's `src[n/2]` when its inputs are sorted by increasing exposure.
    pub reference: Option<usize>,
    /// Whether [`align`] crops every frame to the region that all shifted frames cover (OpenCV's
    /// `cut = true`, the default here too); otherwise the size is kept and the pixels shifted in
    /// are code 0. [`estimate_shifts`] ignores it.
    pub crop: bool,
    /// How pyramid levels are made. Default [`Pyramid::Average`] (2 × 2 means, as Ward); OpenCV
    /// decimates ([`Pyramid::Decimate`]).
    pub pyramid: Pyramid,
    /// Whether each frame is aligned to its neighbour in exposure order (towards the reference)
    /// and the shifts are summed along the chain, rather than every frame directly to the
    /// reference as OpenCV does. Default true: frames several stops away from the reference share
    /// almost no well-exposed pixels with it (a short exposure that shows only the sun against a
    /// mid exposure in which the sun's surroundings are clipped), while neighbours do. With
    /// integer shifts each link is exact or wrong, so there is no drift to accumulate.
    pub chain: bool,
    /// Where the threshold bitmaps cut each pair of images. Default [`Threshold::Adaptive`];
    /// [`Threshold::Median`] is Ward's and OpenCV's.
    pub threshold: Threshold,
}

/// The grey level at which an image is split into its threshold bitmap (`grey > level`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Threshold {
    /// Each image at its own (lower) median, as Ward's paper and OpenCV (which takes one code
    /// above it). Exposure-invariant as long as the median pixel is well exposed in both images;
    /// in a frame that is mostly black or mostly clipped it is not (half of the pixels are 0 or
    /// the top code), and the shift of such a frame often comes out wrong (on the virtual
    /// camera's window scene, 10 of 20 random stacks for the longest of 7 exposures).
    Median,
    /// One percentile `p` per pair (the reference and the frame), the same in both images: a
    /// monotone response keeps the order of the pixels, so the `p`-th percentile of either image
    /// is the same scene radiance as long as it is exposed in both. `p` maximises
    /// `min(v_ref, 1 − v_ref, v_img, 1 − v_img)` (`v` the percentile's normalised grey value, i.e.
    /// its distance from black and from clipping in the worse of the two images), counting every
    /// value from 0.25 to 0.75 as equally good and preferring the percentile closest to 50 among
    /// equals (so a pair whose medians are both mid-grey uses the median); `p` runs over 1..99 in
    /// steps of 0.5. Chosen on the full-resolution images (over the region they share, see
    /// [`estimate_shifts`]); the grey values found are the thresholds at every pyramid level.
    #[default]
    Adaptive,
}

hdrkit_core::named_enum!(Threshold, "threshold", {
    Median => "median",
    Adaptive => "adaptive",
});

impl Default for MtbParams {
    fn default() -> Self {
        MtbParams {
            max_bits: 6,
            exclude_range: 4,
            reference: None,
            crop: true,
            pyramid: Pyramid::Average,
            chain: true,
            threshold: Threshold::Adaptive,
        }
    }
}

impl MtbParams {
    /// The largest shift the search can find, `2^max_bits − 1` pixels.
    pub fn max_shift(&self) -> u32 {
        (1u32 << self.max_bits.min(MAX_BITS_LIMIT)) - 1
    }

    /// Checks the parameters against frames of `width × height` pixels: `max_bits` in
    /// 1..=[`MAX_BITS_LIMIT`], and frames at least `2^(max_bits+1)` pixels on each side (twice
    /// the largest shift, plus one), so that a frame moved by the largest shift still overlaps
    /// its reference by half.
    pub fn validate(&self, width: usize, height: usize) -> Result<()> {
        if !(1..=MAX_BITS_LIMIT).contains(&self.max_bits) {
            return Err(AlignError::Parameter(format!(
                "max_bits {} is outside 1..={MAX_BITS_LIMIT}",
                self.max_bits
            )));
        }
        let need = 2usize << self.max_bits;
        let side = width.min(height);
        if side < need {
            let largest = (1..=MAX_BITS_LIMIT)
                .rev()
                .find(|b| side >= 2usize << b)
                .unwrap_or(0);
            return Err(AlignError::TooSmall {
                width,
                height,
                max_bits: self.max_bits,
                max_shift: self.max_shift(),
                min_side: need,
                largest,
            });
        }
        Ok(())
    }

    /// The exclusion half-width in units of `bits`-bit codes.
    fn exclude_at(&self, bits: u8) -> u32 {
        let scaled = f64::from(self.exclude_range) * (f64::from(bits) - 8.0).exp2();
        scaled.floor().min(f64::from(u32::MAX)) as u32
    }
}

/// The frame [`estimate_shifts`] aligns to: `params.reference` if given (checked), else the
/// middle exposure by time.
pub fn mtb_reference(stack: &ExposureStack, params: &MtbParams) -> Result<usize> {
    match params.reference {
        Some(r) if r < stack.len() => Ok(r),
        Some(r) => Err(AlignError::Parameter(format!(
            "reference frame {r} does not exist: the stack has {} frames",
            stack.len()
        ))),
        None => Ok(middle_exposure(&stack.times())),
    }
}

/// Index of the frame at position `n/2` when the frames are sorted by increasing time `t`.
pub(crate) fn middle_exposure(t: &[f64]) -> usize {
    let mut order: Vec<usize> = (0..t.len()).collect();
    order.sort_by(|&a, &b| t[a].total_cmp(&t[b]));
    order[t.len() / 2]
}

/// The grey pyramid of one image, finest level first, down to the level searched exhaustively.
fn grey_pyramid(img: &CodeImage, params: &MtbParams) -> Vec<Grey> {
    let levels = exhaustive_level(params.max_bits).0 + 1;
    let mut out: Vec<Grey> = Vec::with_capacity(levels);
    out.push(grey(img));
    while out.len() < levels {
        let next = out[out.len() - 1].half(params.pyramid);
        out.push(next);
    }
    out
}

/// Bitmaps of every level, cut at the grey value `threshold` (found at full resolution).
fn bitmap_pyramid(levels: &[Grey], threshold: u16, exclude: u32) -> Vec<Bitmaps> {
    levels
        .iter()
        .map(|g| bitmaps(g, threshold, exclude))
        .collect()
}

/// The percentile that cuts both images (see [`Threshold::Adaptive`]).
fn pair_percentile(a: &Histogram, b: &Histogram, levels: usize) -> f64 {
    let top = (levels - 1).max(1) as f64;
    let score = |p: f64| {
        let va = f64::from(a.percentile(p)) / top;
        let vb = f64::from(b.percentile(p)) / top;
        va.min(1.0 - va).min(vb).min(1.0 - vb).min(0.25)
    };
    let (mut best, mut best_score) = (50.0, score(50.0));
    for k in 1..=98 {
        for p in [50.0 - 0.5 * f64::from(k), 50.0 + 0.5 * f64::from(k)] {
            let s = score(p);
            if s > best_score {
                (best, best_score) = (p, s);
            }
        }
    }
    best
}

/// The threshold of each image, taken over the region the two share when `img` is moved by
/// `shift` onto `reference`.
fn thresholds(reference: &Grey, img: &Grey, shift: (i32, i32), mode: Threshold) -> (u16, u16) {
    // Overlap: reference x in [max(0, dx), min(w, w + dx)), image x − dx.
    let span = |d: i32, n: usize| {
        let d = d.clamp(-(n as i32 - 1), n as i32 - 1);
        let len = n - d.unsigned_abs() as usize;
        ((d.max(0)) as usize, (-d).max(0) as usize, len)
    };
    let (rx, ix, w) = span(shift.0, reference.w);
    let (ry, iy, h) = span(shift.1, reference.h);
    // Every other pixel of every other row: a quarter of the work, percentiles from ≥ 10⁴ pixels
    // for any frame of the allowed size.
    let hr = reference.histogram_of(rx, ry, w, h, 2);
    let hi = img.histogram_of(ix, iy, w, h, 2);
    let p = match mode {
        Threshold::Median => 50.0,
        Threshold::Adaptive => pair_percentile(&hr, &hi, reference.levels),
    };
    (hr.percentile(p), hi.percentile(p))
}

/// Most passes of [`pair_shift`].
const PASSES: usize = 4;

/// The shift of `img` (its grey pyramid) onto `reference`'s, searched within the whole range
/// around `prior`. The thresholds are first taken over the region the two share at `prior`,
/// then again over the region they share at the shift found, and the search is repeated until
/// the thresholds no longer change (at most [`PASSES`] passes): a percentile over the whole frame
/// depends on what the motion brought into view, and in a mostly clipped frame a few per cent of
/// the pixels can move it by many codes.
fn pair_shift(
    reference: &[Grey],
    img: &[Grey],
    bits: u8,
    params: &MtbParams,
    prior: (i32, i32),
) -> (i32, i32) {
    let exclude = params.exclude_at(bits);
    let mut shift = prior;
    let mut last = None;
    for _ in 0..PASSES {
        let th = thresholds(&reference[0], &img[0], shift, params.threshold);
        if last == Some(th) {
            break;
        }
        last = Some(th);
        let (r, i) = rayon::join(
            || bitmap_pyramid(reference, th.0, exclude),
            || bitmap_pyramid(img, th.1, exclude),
        );
        shift = search(&r, &i, params.max_bits, prior);
    }
    shift
}

/// The pyramid level searched exhaustively and the radius searched there: the finest level at
/// which the whole range, `±⌈(2^max_bits − 1) / 2^level⌉`, is at most ±16 (1 089 candidates).
fn exhaustive_level(max_bits: u32) -> (usize, i32) {
    let level = max_bits.saturating_sub(4) as usize;
    let range = (1i64 << max_bits) - 1;
    let radius = (range + (1 << level) - 1) >> level;
    (level, radius as i32)
}

/// Radius of the refinement at each level below the exhaustive one: the 25 shifts around twice
/// the previous best (Ward: the 9 within ±1). Averaging codes is not averaging radiance, so a
/// block straddling an edge can fall on either side of the threshold in different exposures, and
/// a coarse level may end one step off; from ±1 that step cannot be undone. Measured on 20
/// stacks of 5 and 7 window-scene exposures (640 × 480, offsets ±31 px): ±1 left 4 and 4 frames
/// one pixel off, ±2 none.
const REFINE: i32 = 2;

/// `a < b` for errors `(differing, counted)` compared as `(differing + 1) / (counted + 2)`.
#[inline]
fn less(a: (u64, u64), b: (u64, u64)) -> bool {
    u128::from(a.0 + 1) * u128::from(b.1 + 2) < u128::from(b.0 + 1) * u128::from(a.1 + 2)
}

/// The best shift within `±radius` of `centre` at one level. Ties go to the candidate nearest the
/// centre (city-block), then to the first in x-outer, y-inner order.
fn best_around(r: &Bitmaps, b: &Bitmaps, centre: (i32, i32), radius: i32) -> (i32, i32) {
    let mut best = centre;
    let mut best_key = ((u64::MAX / 4, 0u64), i32::MAX);
    for i in -radius..=radius {
        let dx = centre.0 + i;
        let (stb, seb) = (b.tb.shifted_x(dx), b.eb.shifted_x(dx));
        for j in -radius..=radius {
            let dy = centre.1 + j;
            let err = shift_error(r, &stb, &seb, dy);
            let dist = i.abs() + j.abs();
            let (best_err, best_dist) = best_key;
            let better = less(err, best_err) || (!less(best_err, err) && dist < best_dist);
            if better {
                best_key = (err, dist);
                best = (dx, dy);
            }
        }
    }
    best
}

/// The search: exhaustive over the whole range at a coarse level ([`exhaustive_level`]), then
/// Ward's refinement at each finer level around twice the previous best (±[`REFINE`]). Returns
/// the shift that moves `img` onto `reference`.
///
/// The error is Ward's count of differing threshold bits outside both exclusion bitmaps, but as
/// a fraction of the pixels that count (outside both exclusion bitmaps, inside the overlap),
/// smoothed as `(differing + 1) / (counted + 2)`: the raw count shrinks with the overlap, which
/// favours large shifts. The exhaustive start replaces Ward's coarsest levels (6 × 10 pixels for a
/// 320 × 240 frame at 6 bits), where a frame that is mostly black or clipped carries next to no
/// information and a wrong first step cannot be undone by the ±1 refinements that follow.
///
/// OpenCV breaks ties by the first candidate in x-outer, y-inner order even against the centre,
/// so where a level carries no information (every error equal, e.g. an exclusion bitmap that is
/// nearly empty in a dark frame) it drifts by (−1, −1) per level — aligning a dark memorial
/// frame to itself gives (−47, −58) there; here ties stay at the centre.
fn search(reference: &[Bitmaps], img: &[Bitmaps], max_bits: u32, prior: (i32, i32)) -> (i32, i32) {
    let (top, radius) = exhaustive_level(max_bits);
    // The prior at the exhaustive level, rounded; one more step covers the rounding.
    let scale = 1i32 << top;
    let at = |v: i32| (v + scale / 2).div_euclid(scale);
    let centre = (at(prior.0), at(prior.1));
    let extra = i32::from(prior.0 % scale != 0 || prior.1 % scale != 0);
    let mut shift = best_around(&reference[top], &img[top], centre, radius + extra);
    for l in (0..top).rev() {
        shift = best_around(&reference[l], &img[l], (shift.0 * 2, shift.1 * 2), REFINE);
    }
    shift
}

/// The shift `(dx, dy)` that aligns `image` to `reference` (OpenCV's `calculateShift`): moving
/// `image`'s content by it, `aligned(x, y) = image(x − dx, y − dy)`, puts it onto `reference`.
/// If `image` is `reference` moved by `(a, b)`, the result is `(−a, −b)`.
///
/// Both images must have the same size and depth; any channel count (grey is Ward's
/// `(54R + 183G + 19B)/256` for three channels, the mean otherwise).
pub fn calculate_shift(
    reference: &CodeImage,
    image: &CodeImage,
    params: &MtbParams,
) -> Result<(i32, i32)> {
    if (reference.width(), reference.height(), reference.bits())
        != (image.width(), image.height(), image.bits())
    {
        return Err(AlignError::Parameter(format!(
            "images differ: {}x{} {}-bit and {}x{} {}-bit",
            reference.width(),
            reference.height(),
            reference.bits(),
            image.width(),
            image.height(),
            image.bits()
        )));
    }
    params.validate(reference.width(), reference.height())?;
    let (r, i) = rayon::join(
        || grey_pyramid(reference, params),
        || grey_pyramid(image, params),
    );
    Ok(pair_shift(&r, &i, reference.bits(), params, (0, 0)))
}

/// The shift of every frame (stack order) that aligns it to the reference frame
/// ([`mtb_reference`]); the reference's own shift is `(0, 0)`. `aligned(x, y) = frame(x − dx,
/// y − dy)`: a frame whose content is the reference's moved by `(a, b)` gets `(−a, −b)`.
///
/// With `params.chain` (default) each frame is registered to its neighbour in exposure order,
/// towards the reference, searching around the neighbour's shift, and the links are summed;
/// otherwise each frame directly to the reference. Every registration takes the thresholds over
/// the region the two frames share at the current estimate and repeats the search until they
/// settle (at most 4 passes; a whole-frame percentile depends on what the motion brought into
/// view). The two sides of the reference, and the frames of the direct mode, run in parallel.
pub fn estimate_shifts(stack: &ExposureStack, params: &MtbParams) -> Result<Vec<(i32, i32)>> {
    params.validate(stack.width(), stack.height())?;
    let r = mtb_reference(stack, params)?;
    let n = stack.len();
    let bits = stack.bits();
    if !params.chain {
        let ref_pyr = grey_pyramid(&stack.frames()[r].image, params);
        return Ok(stack
            .frames()
            .par_iter()
            .enumerate()
            .map(|(i, f)| {
                if i == r {
                    (0, 0)
                } else {
                    pair_shift(
                        &ref_pyr,
                        &grey_pyramid(&f.image, params),
                        bits,
                        params,
                        (0, 0),
                    )
                }
            })
            .collect());
    }
    // Frames by increasing time; each is registered to the next one towards the reference, with
    // the search centred where that neighbour's shift puts it (the frame's own shift 0).
    let times = stack.times();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| times[a].total_cmp(&times[b]));
    let rank_r = order
        .iter()
        .position(|&i| i == r)
        .expect("reference is a frame");
    let pyramids: Vec<Vec<Grey>> = stack
        .frames()
        .par_iter()
        .map(|f| grey_pyramid(&f.image, params))
        .collect();
    let walk = |ranks: Vec<usize>, step_toward: fn(usize) -> usize| {
        let mut out = Vec::with_capacity(ranks.len());
        let mut prev = (0i32, 0i32);
        for k in ranks {
            let (i, j) = (order[k], order[step_toward(k)]);
            // Link l: frame i onto frame j; s_i = s_j + l, so s_i = 0 means l = −s_j.
            let l = pair_shift(&pyramids[j], &pyramids[i], bits, params, (-prev.0, -prev.1));
            prev = (prev.0 + l.0, prev.1 + l.1);
            out.push((i, prev));
        }
        out
    };
    let (down, up) = rayon::join(
        || walk((0..rank_r).rev().collect(), |k| k + 1),
        || walk((rank_r + 1..n).collect(), |k| k - 1),
    );
    let mut shifts = vec![(0, 0); n];
    for (i, s) in down.into_iter().chain(up) {
        shifts[i] = s;
    }
    Ok(shifts)
}

/// A stack aligned by [`align`], with the shifts applied.
#[derive(Clone, Debug)]
pub struct Aligned {
    /// The shifted (and, with `crop`, cropped) frames.
    pub stack: ExposureStack,
    /// The shift applied to each frame, stack order.
    pub shifts: Vec<(i32, i32)>,
    /// The reference frame.
    pub reference: usize,
    /// Top-left corner of the output in the reference frame's pixel coordinates ((0, 0) without
    /// cropping).
    pub origin: (usize, usize),
}

/// [`estimate_shifts`] then [`crate::apply_shifts`] with `params.crop`.
pub fn align(stack: &ExposureStack, params: &MtbParams) -> Result<Aligned> {
    let shifts = estimate_shifts(stack, params)?;
    let reference = mtb_reference(stack, params)?;
    let origin = if params.crop {
        crate::shift::common_region(stack.width(), stack.height(), &shifts)?.0
    } else {
        (0, 0)
    };
    let out = crate::shift::apply_shifts(stack, &shifts, params.crop)?;
    Ok(Aligned {
        stack: out,
        shifts,
        reference,
        origin,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_and_size_are_checked() {
        let p = MtbParams::default();
        assert!(p.validate(128, 128).is_ok());
        let e = p.validate(127, 400).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("127x400") && msg.contains("max_bits 5"),
            "{msg}"
        );
        assert!(p
            .validate(3, 400)
            .unwrap_err()
            .to_string()
            .contains("max_bits 0"));
        let p0 = MtbParams {
            max_bits: 0,
            ..MtbParams::default()
        };
        assert!(p0.validate(1000, 1000).is_err());
        assert_eq!(p.max_shift(), 63);
    }

    #[test]
    fn exclusion_scales_with_depth() {
        let p = MtbParams::default();
        assert_eq!(
            (
                p.exclude_at(8),
                p.exclude_at(10),
                p.exclude_at(16),
                p.exclude_at(6)
            ),
            (4, 16, 1024, 1)
        );
    }
}
