//! Debevec & Malik's log-domain merge (REFERENCE §2.1, seed 002 §3.6):
//! `ln E = Σ_j w(Z_j)(ln f⁻¹(Z_j) − ln t_j) / Σ_j w(Z_j)`.

use crate::error::Result;
use crate::fallback::Fallback;
use crate::fastexp;
use crate::lut::{row, Code, Pair, RowRef, Tables};
use crate::rows::merge_rows;
use hdrkit_core::{CodeSlice, Image, Radiance, Response, StackView, Weight};

/// Parameters of [`merge_debevec`].
#[derive(Clone, Debug, PartialEq, Default)]
pub struct MergeParams {
    /// Certainty weight of a code. Default the paper's hat. Whatever the weight, black (code 0) and
    /// clipped (max code) samples never enter the average (see [`MergeReport`] for the fallback).
    pub weight: Weight,
    /// Average the weight over channels and share it, as OpenCV's MergeDebevec does (fewer colour
    /// shifts where one channel clips first). Default false: each channel uses its own weights.
    pub shared_weight: bool,
}

/// What the merge had to do beyond the weighted average.
///
/// Policy for a channel with no usable sample (black or clipped in every exposure): if its code
/// in the shortest exposure is in the upper half of the range it is *clipped high* and takes the
/// shortest exposure's estimate `f⁻¹(z)/t_min` — a lower bound of the true radiance — raised to
/// the pixel's brightest channel if that is higher (so saturated highlights come out white, not
/// with the hue of whichever channel clipped last); otherwise it is *clipped low* and takes the
/// longest exposure's `f⁻¹(z)/t_max` — an upper bound.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct MergeReport {
    /// Pixels in the map.
    pub pixels: usize,
    /// Pixels with at least one channel clipped high in every exposure.
    pub clipped_high: usize,
    /// Pixels with at least one channel black in every exposure (and none clipped high).
    pub clipped_low: usize,
}

/// Merges `stack` through the inverse `response` (resampled to the stack's bit depth and, for a
/// one-channel response, repeated over its channels). `progress` receives (rows done, rows).
pub fn merge_debevec<'s>(
    stack: impl Into<StackView<'s>>,
    response: &Response,
    params: &MergeParams,
    progress: hdrkit_core::Progress<'_>,
) -> Result<(Radiance, MergeReport)> {
    merge_debevec_masked(stack, response, params, None, progress)
}

/// [`merge_debevec`] with optional per-frame masks (one channel, the stack's size; 0 = leave this
/// frame out at this pixel), e.g. ghost masks from deghosting.
pub fn merge_debevec_masked<'s>(
    stack: impl Into<StackView<'s>>,
    response: &Response,
    params: &MergeParams,
    masks: Option<&[Image<u8>]>,
    progress: hdrkit_core::Progress<'_>,
) -> Result<(Radiance, MergeReport)> {
    let stack = &stack.into();
    check_masks(stack, masks)?;
    let tables = Tables::new(stack, response, params.weight)?;
    let (w, h, ch) = (stack.width(), stack.height(), stack.channels());
    let ln_t: Vec<f32> = stack.times().iter().map(|t| t.ln() as f32).collect();
    // Tables for the storage each frame actually has: per-frame ones for 8-bit codes, one shared
    // set for 16-bit codes.
    let frame_u8: Vec<Vec<[Pair; 256]>> = stack
        .frames()
        .iter()
        .zip(&ln_t)
        .map(|(f, &lt)| {
            if matches!(f.image.data(), CodeSlice::U8(_)) {
                tables.frame_u8(lt)
            } else {
                vec![]
            }
        })
        .collect();
    let any_u16 = stack
        .frames()
        .iter()
        .any(|f| matches!(f.image.data(), CodeSlice::U16(_)));
    let shared_u16 = if any_u16 { tables.shared_u16() } else { vec![] };
    let fallback = Fallback::new(stack, &tables.lin);

    let row_len = w * ch;
    let init = || {
        (
            vec![[0f32; 2]; row_len],
            vec![[0f32; 2]; if masks.is_some() { row_len } else { 0 }],
        )
    };
    Ok(merge_rows(
        (w, h, ch),
        progress,
        init,
        |(acc, frame_acc), y, out_row| {
            acc.fill([0.0, 0.0]);
            for (j, frame) in stack.frames().iter().enumerate() {
                // With a mask, the frame is accumulated alone first and added where allowed.
                let target: &mut [Pair] = if masks.is_some() {
                    frame_acc.fill([0.0, 0.0]);
                    frame_acc
                } else {
                    acc
                };
                match (row(&frame.image, y), params.shared_weight && ch > 1) {
                    (RowRef::U8(r), false) => add_u8(r, ch, &frame_u8[j], target),
                    (RowRef::U16(r), false) => add_u16(r, ch, &shared_u16, ln_t[j], target),
                    (RowRef::U8(r), true) => add_shared_weight(r, ch, &tables, ln_t[j], target),
                    (RowRef::U16(r), true) => add_shared_weight(r, ch, &tables, ln_t[j], target),
                }
                if let Some(m) = masks {
                    add_where_allowed(acc, frame_acc, m[j].row(y), ch);
                }
            }
            finish_row(out_row, acc, ch, y, &fallback)
        },
    ))
}

/// `acc += frame_acc` at the pixels whose mask value is non-zero.
fn add_where_allowed(acc: &mut [Pair], frame_acc: &[Pair], mask_row: &[u8], ch: usize) {
    for ((a, f), &m) in acc
        .chunks_exact_mut(ch)
        .zip(frame_acc.chunks_exact(ch))
        .zip(mask_row)
    {
        if m != 0 {
            for (a, f) in a.iter_mut().zip(f) {
                a[0] += f[0];
                a[1] += f[1];
            }
        }
    }
}

/// Per-frame masks must be one channel of the stack's size, one per frame.
pub(crate) fn check_masks(stack: &StackView<'_>, masks: Option<&[Image<u8>]>) -> Result<()> {
    let Some(m) = masks else { return Ok(()) };
    let bad = |msg: String| Err(hdrkit_core::CoreError::Parameter(msg).into());
    if m.len() != stack.len() {
        return bad(format!("{} masks for {} frames", m.len(), stack.len()));
    }
    for (i, mask) in m.iter().enumerate() {
        if mask.width() != stack.width() || mask.height() != stack.height() || mask.channels() != 1
        {
            return bad(format!(
                "mask {i} is {}x{}x{}, the frames are {}x{} (one channel expected)",
                mask.width(),
                mask.height(),
                mask.channels(),
                stack.width(),
                stack.height()
            ));
        }
    }
    Ok(())
}

/// Adds one 8-bit frame row: `acc[k] += [w·(ln f⁻¹ − ln t), w]` from the frame's own tables.
fn add_u8(codes: &[u8], ch: usize, luts: &[[Pair; 256]], acc: &mut [Pair]) {
    match ch {
        1 => add_fixed::<u8, 1>(codes, |_, z| luts[0][z as usize], acc),
        3 => add_fixed::<u8, 3>(codes, |c, z| luts[c][z as usize], acc),
        _ => add_any(codes, ch, |c, z| luts[c][z as usize], acc),
    }
}

/// Adds one 16-bit frame row through the shared tables: `acc[k] += [w·ln f⁻¹ − w·ln t, w]`.
fn add_u16(codes: &[u16], ch: usize, luts: &[Box<[Pair; 65536]>], ln_t: f32, acc: &mut [Pair]) {
    let entry = |c: usize, z: u16| {
        let [wl, w] = luts[c][z as usize];
        [wl - w * ln_t, w]
    };
    match ch {
        1 => add_fixed::<u16, 1>(codes, entry, acc),
        3 => add_fixed::<u16, 3>(codes, entry, acc),
        _ => add_any(codes, ch, entry, acc),
    }
}

/// The hot loop for a fixed channel count (unrolled per pixel).
#[inline(always)]
fn add_fixed<T: Code, const C: usize>(
    codes: &[T],
    entry: impl Fn(usize, T) -> Pair,
    acc: &mut [Pair],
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
fn add_any<T: Code>(codes: &[T], ch: usize, entry: impl Fn(usize, T) -> Pair, acc: &mut [Pair]) {
    for (px, a) in codes.chunks_exact(ch).zip(acc.chunks_exact_mut(ch)) {
        for (c, (&z, a)) in px.iter().zip(a.iter_mut()).enumerate() {
            let p = entry(c, z);
            a[0] += p[0];
            a[1] += p[1];
        }
    }
}

/// OpenCV's variant: one weight per pixel, the mean over channels; a channel that is itself
/// black or clipped stays out.
fn add_shared_weight<T: Code>(codes: &[T], ch: usize, t: &Tables, ln_t: f32, acc: &mut [Pair]) {
    let inv = 1.0 / ch as f32;
    for (px, a) in codes.chunks_exact(ch).zip(acc.chunks_exact_mut(ch)) {
        let wv = px
            .iter()
            .enumerate()
            .map(|(c, &z)| t.weight[c][z.index()])
            .sum::<f32>()
            * inv;
        for (c, (&z, a)) in px.iter().zip(a.iter_mut()).enumerate() {
            if t.weight[c][z.index()] > 0.0 {
                a[0] += wv * (t.ln_f[c][z.index()] - ln_t);
                a[1] += wv;
            }
        }
    }
}

/// Writes exp(num/den), then applies the clipped-everywhere policy; returns (clipped high,
/// clipped low) pixels.
fn finish_row(out: &mut [f32], acc: &[Pair], ch: usize, y: usize, fb: &Fallback) -> (usize, usize) {
    // Branch-free pass first (it vectorises), then the rare pixels without any usable sample.
    // Where d = 0, n = 0 as well (both only grow with a positive weight), so this gives 0 there.
    for (o, &[n, d]) in out.iter_mut().zip(acc) {
        *o = n / d.max(f32::MIN_POSITIVE);
    }
    out.iter_mut().for_each(|v| *v = fastexp::exp(*v));
    fb.apply(out, |k| acc[k][1] > 0.0, ch, y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::{CodeImage, ExposureStack, Frame};

    fn stack_from(e: &[f64], times: &[f64]) -> ExposureStack {
        hdrkit_testkit::stack_from_fn(e.len(), 1, 8, times, |i, t| {
            ((e[i] * t / 2.0).min(1.0) * 255.0).round() as u32
        })
    }

    #[test]
    fn linear_camera_merges_to_radiance() {
        // code = 255·min(1, E·t/2) and f⁻¹(z) = z/128, so the merge gives E·255/(2·128).
        let e = [0.01, 0.1, 0.5, 1.0, 3.0, 10.0];
        let stack = stack_from(&e, &[0.1, 0.4, 1.6, 6.4]);
        let resp = Response::linear(8, 1).unwrap();
        let (out, rep) = merge_debevec(
            &stack,
            &resp,
            &MergeParams::default(),
            &hdrkit_core::no_progress,
        )
        .unwrap();
        for (o, &v) in out.data().iter().zip(&e) {
            let rel = (*o as f64 * 2.0 * 128.0 / 255.0) / v - 1.0;
            assert!(rel.abs() < 0.05, "{o} vs {v}");
        }
        assert_eq!(rep.clipped_high + rep.clipped_low, 0);
    }

    #[test]
    fn a_channel_clipped_everywhere_is_raised_to_the_brightest_channel() {
        // Channel 0 saturates in both exposures, channel 1 is well exposed and brighter than
        // channel 0's bound: channel 0 must not stay below it.
        let codes = |t: f64| vec![255u8, (60.0 * t) as u8];
        let frames = [1.0, 2.0]
            .iter()
            .map(|&t| Frame {
                image: CodeImage::from_u8(1, 1, 2, codes(t)).unwrap(),
                time: t,
                name: format!("{t}"),
            })
            .collect();
        let stack = ExposureStack::new(frames).unwrap();
        let resp = Response::new(
            8,
            vec![
                (0..256).map(|z| z as f64 / 1000.0).collect(),
                (0..256).map(|z| z as f64).collect(),
            ],
        )
        .unwrap();
        let (out, rep) = merge_debevec(
            &stack,
            &resp,
            &MergeParams::default(),
            &hdrkit_core::no_progress,
        )
        .unwrap();
        assert_eq!(rep.clipped_high, 1);
        let d = out.data();
        assert!((d[1] - 60.0).abs() < 1e-3, "{d:?}");
        assert_eq!(d[0], d[1], "clipped channel raised to the brightest: {d:?}");
    }

    #[test]
    fn the_clipping_mask_marks_what_the_report_counts() {
        let stack = stack_from(&[1000.0, 1e-6, 1.0], &[0.1, 0.4]);
        let resp = Response::linear(8, 1).unwrap();
        let mask = crate::clipping_mask(&stack, &resp).unwrap();
        assert_eq!(mask.data(), &[255, 128, 0]);
    }

    #[test]
    fn clipped_everywhere_takes_the_bounding_exposure() {
        let e = [1000.0, 1e-6];
        let times = [0.1, 0.4];
        let stack = stack_from(&e, &times);
        let resp = Response::linear(8, 1).unwrap();
        let (out, rep) = merge_debevec(
            &stack,
            &resp,
            &MergeParams::default(),
            &hdrkit_core::no_progress,
        )
        .unwrap();
        assert_eq!((rep.clipped_high, rep.clipped_low), (1, 1));
        assert!(
            (out.data()[0] - (255.0 / 128.0) / 0.1).abs() < 1e-4,
            "{:?}",
            out.data()
        );
        assert_eq!(out.data()[1], 0.0); // f⁻¹(0) = 0 for the linear curve
    }
}
