//! Robertson, Borman & Stevenson's merge (REFERENCE §2.2, seed 001 §3.1): per channel,
//!
//! `x = Σ_j w(Z_j) t_j f⁻¹(Z_j) / Σ_j w(Z_j) t_j²`,
//!
//! the maximum-likelihood irradiance when every sample `f⁻¹(Z_j) = t_j x + noise` has variance
//! `1/w(Z_j)` (equivalently: the mean of the per-frame estimates `f⁻¹(Z_j)/t_j` weighted by
//! `w·t_j²`). Unlike Debevec's log-domain mean it averages in the linear domain and trusts long
//! exposures more.
//!
//! Built like the Debevec merge: per-channel tables (`[w·t·f⁻¹, w·t²]` per frame for 8-bit codes,
//! `[w·f⁻¹, w]` shared by the frames for 16-bit codes), one fused pass per output row, rows in
//! parallel with rayon, no per-pixel allocation. Black (code 0) and clipped (max code) samples never
//! count, whatever the weight; a channel without any usable sample takes the shared
//! clipped-everywhere policy of [`crate::MergeReport`] (OpenCV's MergeRobertson gives 0 there).
//!
//! [`RobertsonKernel`] is the per-row step on its own, for callers that need the raw sums (the
//! Robertson response recovery in `hdrkit-calibrate` runs it once per iteration).

use crate::debevec::check_masks;
use crate::error::Result;
use crate::fallback::Fallback;
use crate::lut::{row, Code, RowRef};
use crate::rows::merge_rows;
use crate::MergeReport;
use hdrkit_core::{CodeSlice, Image, Radiance, Response, StackView, Weight};

/// Parameters of [`merge_robertson`].
#[derive(Clone, Debug, PartialEq)]
pub struct RobertsonMergeParams {
    /// Certainty weight of a code, per channel. Default [`Weight::Robertson`] (the 1999 paper's
    /// Gaussian as OpenCV's `RobertsonWeights` lays it out, 0 at both ends), as OpenCV's
    /// MergeRobertson uses. Whatever the weight, black (0) and clipped (max) codes never count.
    pub weight: Weight,
}

impl Default for RobertsonMergeParams {
    fn default() -> Self {
        RobertsonMergeParams {
            weight: Weight::Robertson,
        }
    }
}

/// Merges `stack` through the inverse `response` (resampled to the stack's bit depth and, for a
/// one-channel response, repeated over its channels) with Robertson's estimator. `progress`
/// receives (rows done, rows). Channels no exposure saw usably follow [`MergeReport`]'s policy.
pub fn merge_robertson<'s>(
    stack: impl Into<StackView<'s>>,
    response: &Response,
    params: &RobertsonMergeParams,
    progress: hdrkit_core::Progress<'_>,
) -> Result<(Radiance, MergeReport)> {
    merge_robertson_masked(stack, response, params, None, progress)
}

/// [`merge_robertson`] with optional per-frame masks (one channel, the stack's size; 0 = leave
/// this frame out at this pixel), e.g. ghost masks from deghosting.
pub fn merge_robertson_masked<'s>(
    stack: impl Into<StackView<'s>>,
    response: &Response,
    params: &RobertsonMergeParams,
    masks: Option<&[Image<u8>]>,
    progress: hdrkit_core::Progress<'_>,
) -> Result<(Radiance, MergeReport)> {
    let stack = &stack.into();
    let kernel = RobertsonKernel::new(stack, response, params.weight, masks)?;
    let (w, h, ch) = (stack.width(), stack.height(), stack.channels());
    let fallback = Fallback::new(stack, &kernel.lin);
    let row_len = w * ch;
    Ok(merge_rows(
        (w, h, ch),
        progress,
        || vec![[0f32; 2]; row_len],
        |acc, y, out_row| {
            kernel.accumulate_row(y, acc);
            // Branch-free division first (it vectorises); where the denominator is 0 the
            // numerator is 0 too, so this writes 0 there until the fallback replaces it.
            for (o, &[n, d]) in out_row.iter_mut().zip(acc.iter()) {
                *o = n / d.max(f32::MIN_POSITIVE);
            }
            fallback.apply(out_row, |k| acc[k][1] > 0.0, ch, y)
        },
    ))
}

/// The per-row step of the Robertson merge: for one output row, the numerator and denominator of
/// `x = Σ_j w t_j f⁻¹(Z_j) / Σ_j w t_j²` of every value. Tables are built once in
/// [`RobertsonKernel::new`]; [`RobertsonKernel::accumulate_row`] allocates nothing.
pub struct RobertsonKernel<'a> {
    stack: StackView<'a>,
    /// Per frame (8-bit storage only), per channel: `[w·t·f⁻¹(z), w·t²]` for every code.
    frame_u8: Vec<Vec<[[f32; 2]; 256]>>,
    /// Per channel (when any frame stores 16-bit codes): `[w·f⁻¹(z), w]`, shared by all frames.
    shared_u16: Vec<Box<[[f32; 2]; 65536]>>,
    /// Per frame: `(t, t²)`.
    times: Vec<(f32, f32)>,
    /// Per channel: f⁻¹ over the stack's codes, for the clipped-everywhere fallback.
    lin: Vec<Vec<f32>>,
    /// Optional per-frame masks (0 = leave the frame out at this pixel).
    masks: Option<&'a [Image<u8>]>,
}

impl<'a> RobertsonKernel<'a> {
    /// Tables for `stack` through `response` (resampled to the stack's depth, a one-channel
    /// response repeated over its channels) with the certainty `weight`. A code counts only when
    /// it is neither black (0) nor clipped (max) and maps to f⁻¹ > 0, the rule of every merge
    /// (see [`crate::clipping_mask`]). `masks` (one channel, the stack's size, one per frame;
    /// 0 = leave this frame out at this pixel) are checked here.
    pub fn new(
        stack: impl Into<StackView<'a>>,
        response: &Response,
        weight: Weight,
        masks: Option<&'a [Image<u8>]>,
    ) -> Result<Self> {
        let stack = stack.into();
        check_masks(&stack, masks)?;
        response.check_increasing()?;
        let r = response
            .resample(stack.bits())?
            .with_channels(stack.channels())?;
        let levels = stack.levels();
        // A weight must not be negative (Robertson's can round to −0.0) nor NaN.
        let w: Vec<f64> = weight.table(levels).iter().map(|v| v.max(0.0)).collect();
        let usable = |table: &[f64], z: usize| z > 0 && z < levels - 1 && table[z] > 0.0;
        let times: Vec<(f32, f32)> = stack
            .times()
            .iter()
            .map(|&t| (t as f32, (t * t) as f32))
            .collect();
        let frame_u8 = stack
            .frames()
            .iter()
            .zip(&times)
            .map(|(f, &(t, t2))| {
                if !matches!(f.image.data(), CodeSlice::U8(_)) {
                    return vec![];
                }
                r.tables()
                    .iter()
                    .map(|table| {
                        let mut e = [[0f32; 2]; 256];
                        for (z, e) in e.iter_mut().enumerate().take(levels) {
                            if usable(table, z) {
                                *e = [(w[z] * table[z]) as f32 * t, w[z] as f32 * t2];
                            }
                        }
                        e
                    })
                    .collect()
            })
            .collect();
        let any_u16 = stack
            .frames()
            .iter()
            .any(|f| matches!(f.image.data(), CodeSlice::U16(_)));
        let shared_u16 = if any_u16 {
            r.tables()
                .iter()
                .map(|table| {
                    let mut e: Box<[[f32; 2]; 65536]> = vec![[0f32; 2]; 65536]
                        .into_boxed_slice()
                        .try_into()
                        .expect("65536 entries");
                    for (z, e) in e.iter_mut().enumerate().take(levels) {
                        if usable(table, z) {
                            *e = [(w[z] * table[z]) as f32, w[z] as f32];
                        }
                    }
                    e
                })
                .collect()
        } else {
            vec![]
        };
        let lin = r
            .tables()
            .iter()
            .map(|t| t.iter().map(|&v| v as f32).collect())
            .collect();
        Ok(RobertsonKernel {
            stack,
            frame_u8,
            shared_u16,
            times,
            lin,
            masks,
        })
    }

    /// Values per output row, `width × channels`: the length `acc` must have.
    pub fn row_len(&self) -> usize {
        self.stack.width() * self.stack.channels()
    }

    /// Overwrites `acc` (`row_len()` entries) with `[Σ_j w t_j f⁻¹(Z_j), Σ_j w t_j²]` of every
    /// value of row `y`. A denominator of 0 means no exposure saw that value usably (black or
    /// clipped in all of them, masked out, or of zero weight); the numerator is then 0 too.
    /// Panics when `acc` has the wrong length or `y` is outside the image.
    pub fn accumulate_row(&self, y: usize, acc: &mut [[f32; 2]]) {
        assert_eq!(acc.len(), self.row_len(), "accumulator length");
        acc.fill([0.0, 0.0]);
        let ch = self.stack.channels();
        for (j, frame) in self.stack.frames().iter().enumerate() {
            let mask = self.masks.map(|m| m[j].row(y));
            match row(&frame.image, y) {
                RowRef::U8(r) => {
                    let luts = &self.frame_u8[j];
                    let entry = |c: usize, z: u8| luts[c][z as usize];
                    match (ch, mask) {
                        (_, Some(m)) => add_masked(r, ch, entry, m, acc),
                        (1, None) => add_fixed::<u8, 1>(r, entry, acc),
                        (3, None) => {
                            // The three tables by reference: no per-sample bounds check on `c`.
                            let (l0, l1, l2) = (&luts[0], &luts[1], &luts[2]);
                            let rgb = |c: usize, z: u8| match c {
                                0 => l0[z as usize],
                                1 => l1[z as usize],
                                _ => l2[z as usize],
                            };
                            add_fixed::<u8, 3>(r, rgb, acc)
                        }
                        _ => add_any(r, ch, entry, acc),
                    }
                }
                RowRef::U16(r) => {
                    let luts = &self.shared_u16;
                    let (t, t2) = self.times[j];
                    let entry = |c: usize, z: u16| {
                        let [wf, w] = luts[c][z as usize];
                        [wf * t, w * t2]
                    };
                    match (ch, mask) {
                        (_, Some(m)) => add_masked(r, ch, entry, m, acc),
                        (1, None) => add_fixed::<u16, 1>(r, entry, acc),
                        (3, None) => add_fixed::<u16, 3>(r, entry, acc),
                        _ => add_any(r, ch, entry, acc),
                    }
                }
            }
        }
    }
}

impl RobertsonKernel<'_> {
    /// Overwrites `num` (`row_len()` entries) with the numerators `Σ_j w t_j f⁻¹(Z_j)` of row `y`
    /// only — half the work of [`RobertsonKernel::accumulate_row`], for callers that keep the
    /// denominators (they do not depend on the response). Panics like `accumulate_row`.
    pub fn accumulate_numerator_row(&self, y: usize, num: &mut [f32]) {
        assert_eq!(num.len(), self.row_len(), "accumulator length");
        num.fill(0.0);
        let ch = self.stack.channels();
        for (j, frame) in self.stack.frames().iter().enumerate() {
            let mask = self.masks.map(|m| m[j].row(y));
            match (row(&frame.image, y), mask) {
                (RowRef::U8(r), None) if ch == 3 => {
                    let luts = &self.frame_u8[j];
                    let (l0, l1, l2) = (&luts[0], &luts[1], &luts[2]);
                    for (px, n) in r.chunks_exact(3).zip(num.chunks_exact_mut(3)) {
                        n[0] += l0[px[0] as usize][0];
                        n[1] += l1[px[1] as usize][0];
                        n[2] += l2[px[2] as usize][0];
                    }
                }
                (RowRef::U8(r), _) => {
                    let luts = &self.frame_u8[j];
                    add_numerators(r, ch, |c, z: u8| luts[c][z as usize][0], mask, num);
                }
                (RowRef::U16(r), _) => {
                    let (luts, t) = (&self.shared_u16, self.times[j].0);
                    add_numerators(r, ch, |c, z: u16| luts[c][z as usize][0] * t, mask, num);
                }
            }
        }
    }

    /// Overwrites `out` (`row_len()` entries) with frame `j`'s share of the denominator,
    /// `w(Z_j)·t_j²`, of every value of row `y` (0 where the frame's code does not count or the
    /// frame is masked out there). Divided by the row's denominator from
    /// [`RobertsonKernel::accumulate_row`] it is the weight the frame's own sample has in `x`.
    /// Panics when `out` has the wrong length or `j`, `y` are out of range.
    pub fn frame_denominator_row(&self, j: usize, y: usize, out: &mut [f32]) {
        assert_eq!(out.len(), self.row_len(), "output length");
        let ch = self.stack.channels();
        let mask = self.masks.map(|m| m[j].row(y));
        match row(&self.stack.frames()[j].image, y) {
            RowRef::U8(r) => {
                let luts = &self.frame_u8[j];
                for (px, o) in r.chunks_exact(ch).zip(out.chunks_exact_mut(ch)) {
                    for ((&z, o), lut) in px.iter().zip(o.iter_mut()).zip(luts) {
                        *o = lut[z as usize][1];
                    }
                }
            }
            RowRef::U16(r) => {
                let t2 = self.times[j].1;
                for (px, o) in r.chunks_exact(ch).zip(out.chunks_exact_mut(ch)) {
                    for ((&z, o), lut) in px.iter().zip(o.iter_mut()).zip(&self.shared_u16) {
                        *o = lut[z as usize][1] * t2;
                    }
                }
            }
        }
        if let Some(m) = mask {
            for (px, &m) in out.chunks_exact_mut(ch).zip(m) {
                if m == 0 {
                    px.fill(0.0);
                }
            }
        }
    }
}

/// The hot loop for a fixed channel count (unrolled per pixel).
#[inline(always)]
fn add_fixed<T: Code, const C: usize>(
    codes: &[T],
    entry: impl Fn(usize, T) -> [f32; 2],
    acc: &mut [[f32; 2]],
) {
    for (px, a) in codes.chunks_exact(C).zip(acc.chunks_exact_mut(C)) {
        for c in 0..C {
            let p = entry(c, px[c]);
            a[c][0] += p[0];
            a[c][1] += p[1];
        }
    }
}

/// Any channel count.
fn add_any<T: Code>(
    codes: &[T],
    ch: usize,
    entry: impl Fn(usize, T) -> [f32; 2],
    acc: &mut [[f32; 2]],
) {
    for (px, a) in codes.chunks_exact(ch).zip(acc.chunks_exact_mut(ch)) {
        for (c, (&z, a)) in px.iter().zip(a.iter_mut()).enumerate() {
            let p = entry(c, z);
            a[0] += p[0];
            a[1] += p[1];
        }
    }
}

/// `num[k] += entry(c, z)` for any channel count, skipping pixels whose mask value is 0.
fn add_numerators<T: Code>(
    codes: &[T],
    ch: usize,
    entry: impl Fn(usize, T) -> f32,
    mask: Option<&[u8]>,
    num: &mut [f32],
) {
    for (p, (px, n)) in codes
        .chunks_exact(ch)
        .zip(num.chunks_exact_mut(ch))
        .enumerate()
    {
        if mask.is_some_and(|m| m[p] == 0) {
            continue;
        }
        for (c, (&z, n)) in px.iter().zip(n.iter_mut()).enumerate() {
            *n += entry(c, z);
        }
    }
}

/// Any channel count, skipping the pixels whose mask value is 0.
fn add_masked<T: Code>(
    codes: &[T],
    ch: usize,
    entry: impl Fn(usize, T) -> [f32; 2],
    mask: &[u8],
    acc: &mut [[f32; 2]],
) {
    for ((px, a), &m) in codes
        .chunks_exact(ch)
        .zip(acc.chunks_exact_mut(ch))
        .zip(mask)
    {
        if m == 0 {
            continue;
        }
        for (c, (&z, a)) in px.iter().zip(a.iter_mut()).enumerate() {
            let p = entry(c, z);
            a[0] += p[0];
            a[1] += p[1];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::{no_progress, CodeImage, ExposureStack, Frame};

    fn stack_from(e: &[f64], times: &[f64], bits: u8) -> ExposureStack {
        let top = hdrkit_testkit::top_code(bits);
        hdrkit_testkit::stack_from_fn(e.len(), 1, bits, times, |i, t| {
            ((e[i] * t / 2.0).min(1.0) * top).round() as u32
        })
    }

    #[test]
    fn linear_camera_merges_to_radiance_at_8_and_16_bits() {
        // code = top·min(1, E·t/2) and f⁻¹(z) = z/(levels/2), so x = E·top/(2·levels/2).
        let e = [0.01, 0.1, 0.5, 1.0, 3.0, 10.0];
        for bits in [8u8, 12, 16] {
            let stack = stack_from(&e, &[0.1, 0.4, 1.6, 6.4], bits);
            let resp = Response::linear(bits, 1).unwrap();
            let (out, rep) =
                merge_robertson(&stack, &resp, &Default::default(), &no_progress).unwrap();
            let top = ((1u32 << bits) - 1) as f64;
            let half = (1u32 << (bits - 1)) as f64;
            for (o, &v) in out.data().iter().zip(&e) {
                let rel = (*o as f64 * 2.0 * half / top) / v - 1.0;
                assert!(rel.abs() < 0.05, "{bits} bits: {o} vs {v}");
            }
            assert_eq!(rep.clipped_high + rep.clipped_low, 0);
        }
    }

    #[test]
    fn matches_the_formula_and_skips_black_and_clipped_codes() {
        // Two frames of one 3-channel pixel; the second clips channel 0 and is black in channel 2.
        let f = |codes: Vec<u8>, t: f64| Frame {
            image: CodeImage::from_u8(1, 1, 3, codes).unwrap(),
            time: t,
            name: format!("{t}"),
        };
        let stack = ExposureStack::new(vec![f(vec![200, 100, 50], 1.0), f(vec![255, 180, 0], 2.0)])
            .unwrap();
        let resp =
            Response::new(8, vec![(0..256).map(|z| (z as f64 + 1.0) / 50.0).collect()]).unwrap();
        // A weight that is positive at both ends, to show they are skipped anyway.
        let weight = Weight::Triangle;
        let (out, _) = merge_robertson(
            &stack,
            &resp,
            &RobertsonMergeParams { weight },
            &no_progress,
        )
        .unwrap();
        let finv = |z: usize| (z as f64 + 1.0) / 50.0;
        let w = |z: usize| weight.eval(z, 256);
        let expect = [
            finv(200) / 1.0,
            (w(100) * finv(100) + w(180) * 2.0 * finv(180)) / (w(100) + w(180) * 4.0),
            finv(50) / 1.0,
        ];
        for (o, e) in out.data().iter().zip(expect) {
            assert!((*o as f64 / e - 1.0).abs() < 1e-5, "{o} vs {e}");
        }
    }

    #[test]
    fn clipped_everywhere_is_never_black() {
        let e = [1000.0, 1e-6, 1.0];
        let stack = stack_from(&e, &[0.1, 0.4], 8);
        let resp = Response::linear(8, 1).unwrap();
        let (out, rep) = merge_robertson(&stack, &resp, &Default::default(), &no_progress).unwrap();
        assert_eq!((rep.clipped_high, rep.clipped_low), (1, 1));
        assert!(
            (out.data()[0] - (255.0 / 128.0) / 0.1).abs() < 1e-4,
            "{:?}",
            out.data()
        );
        assert!(out.first_non_finite().is_none());
    }

    #[test]
    fn a_mask_leaves_a_frame_out() {
        // Frame 2 (t = 0.4) is masked out at pixel 1: that pixel then equals frame 1's estimate.
        let e = [1.0, 2.0];
        let stack = stack_from(&e, &[0.1, 0.4], 8);
        let resp = Response::linear(8, 1).unwrap();
        let masks = vec![
            Image::from_vec(2, 1, 1, vec![1u8, 1]).unwrap(),
            Image::from_vec(2, 1, 1, vec![1u8, 0]).unwrap(),
        ];
        let (out, _) = merge_robertson_masked(
            &stack,
            &resp,
            &Default::default(),
            Some(&masks),
            &no_progress,
        )
        .unwrap();
        let z1 = stack.frames()[0].image.code(1, 0) as f32;
        assert!(
            (out.data()[1] - z1 / 128.0 / 0.1).abs() < 1e-4,
            "{:?}",
            out.data()
        );
        let bad = vec![Image::from_vec(2, 1, 1, vec![1u8, 1]).unwrap()];
        assert!(merge_robertson_masked(
            &stack,
            &resp,
            &Default::default(),
            Some(&bad),
            &no_progress
        )
        .is_err());
    }

    #[test]
    fn numerator_rows_match_the_full_rows() {
        let e: Vec<f64> = (0..12).map(|i| 0.05 * 1.7f64.powi(i)).collect();
        for bits in [8u8, 16] {
            let stack = stack_from(&e, &[0.1, 0.4, 1.6, 6.4], bits);
            let resp = Response::linear(bits, 1).unwrap();
            let masks: Vec<Image<u8>> = (0..4)
                .map(|j| Image::from_vec(12, 1, 1, (0..12).map(|p| ((p + j) % 3) as u8).collect()))
                .collect::<hdrkit_core::Result<_>>()
                .unwrap();
            for m in [None, Some(&masks[..])] {
                let k = RobertsonKernel::new(&stack, &resp, Weight::Robertson, m).unwrap();
                let (mut acc, mut num) = (vec![[0f32; 2]; 12], vec![0f32; 12]);
                k.accumulate_row(0, &mut acc);
                k.accumulate_numerator_row(0, &mut num);
                let d: f32 = (0..4)
                    .map(|j| {
                        let mut o = vec![0f32; 12];
                        k.frame_denominator_row(j, 0, &mut o);
                        o[5]
                    })
                    .sum();
                assert!((d - acc[5][1]).abs() <= 1e-6 * d.max(1.0), "{bits} bits");
                for (a, n) in acc.iter().zip(&num) {
                    assert!((a[0] - n).abs() <= 1e-6 * n.abs().max(1.0), "{bits} bits");
                }
            }
        }
    }
}
