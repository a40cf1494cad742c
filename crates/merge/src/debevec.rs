//! Debevec & Malik's log-domain merge (REFERENCE §2.1, seed 002 §3.6):
//! `ln E = Σ_j w(Z_j)(ln f⁻¹(Z_j) − ln t_j) / Σ_j w(Z_j)`.

use crate::error::Result;
use crate::lut::{with_row, Code, RowRef, Tables};
use hdrkit_core::{ExposureStack, Image, Radiance, Response, Weight};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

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
/// shortest exposure's estimate `f⁻¹(z)/t_min` — a lower bound of the true radiance; otherwise it
/// is *clipped low* and takes the longest exposure's `f⁻¹(z)/t_max` — an upper bound.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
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
pub fn merge_debevec(
    stack: &ExposureStack,
    response: &Response,
    params: &MergeParams,
    progress: hdrkit_core::Progress<'_>,
) -> Result<(Radiance, MergeReport)> {
    let tables = Tables::new(stack, response, params.weight)?;
    let (w, h, ch) = (stack.width(), stack.height(), stack.channels());
    let ln_t: Vec<f32> = stack.times().iter().map(|t| t.ln() as f32).collect();
    let times = stack.times();
    let shortest = (0..times.len())
        .min_by(|&a, &b| times[a].total_cmp(&times[b]))
        .unwrap_or(0);
    let longest = (0..times.len())
        .max_by(|&a, &b| times[a].total_cmp(&times[b]))
        .unwrap_or(0);
    let mut out = Image::<f32>::new(w, h, ch);
    let done = AtomicU64::new(0);
    let row_len = w * ch;
    let counts: (usize, usize) = out
        .data_mut()
        .par_chunks_mut(row_len)
        .enumerate()
        .map_init(
            || (vec![0f32; row_len], vec![0f32; row_len]),
            |(num, den), (y, out_row)| {
                num.fill(0.0);
                den.fill(0.0);
                for (frame, &lt) in stack.frames().iter().zip(&ln_t) {
                    with_row(&frame.image, y, |row| match row {
                        RowRef::U8(r) => {
                            accumulate(r, ch, &tables, lt, params.shared_weight, num, den)
                        }
                        RowRef::U16(r) => {
                            accumulate(r, ch, &tables, lt, params.shared_weight, num, den)
                        }
                    });
                }
                let fallback = Fallback {
                    tables: &tables,
                    short: &stack.frames()[shortest].image,
                    long: &stack.frames()[longest].image,
                    t_short: times[shortest] as f32,
                    t_long: times[longest] as f32,
                };
                let c = finish_row(out_row, num, den, ch, y, &fallback);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                if d % 64 == 0 || d == h as u64 {
                    progress(d, h as u64);
                }
                c
            },
        )
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let report = MergeReport {
        pixels: w * h,
        clipped_high: counts.0,
        clipped_low: counts.1,
    };
    Ok((out, report))
}

/// Adds one frame's row to the running weighted sums.
#[inline]
fn accumulate<T: Code>(
    codes: &[T],
    ch: usize,
    t: &Tables,
    ln_t: f32,
    shared: bool,
    num: &mut [f32],
    den: &mut [f32],
) {
    let l = t.levels;
    if ch == 1 || !shared {
        for (k, ((&z, n), d)) in codes
            .iter()
            .zip(num.iter_mut())
            .zip(den.iter_mut())
            .enumerate()
        {
            let i = (k % ch) * l + z.index();
            let wv = t.weight[i];
            *n += wv * (t.ln_f[i] - ln_t);
            *d += wv;
        }
    } else {
        let inv = 1.0 / ch as f32;
        for ((px, n), d) in codes
            .chunks_exact(ch)
            .zip(num.chunks_exact_mut(ch))
            .zip(den.chunks_exact_mut(ch))
        {
            let mut wsum = 0.0;
            for (c, &z) in px.iter().enumerate() {
                wsum += t.weight[c * l + z.index()];
            }
            let wv = wsum * inv;
            for (c, &z) in px.iter().enumerate() {
                let i = c * l + z.index();
                // A channel that is itself black/clipped stays out even with a shared weight.
                let wc = if t.weight[i] > 0.0 { wv } else { 0.0 };
                n[c] += wc * (t.ln_f[i] - ln_t);
                d[c] += wc;
            }
        }
    }
}

struct Fallback<'a> {
    tables: &'a Tables,
    short: &'a hdrkit_core::CodeImage,
    long: &'a hdrkit_core::CodeImage,
    t_short: f32,
    t_long: f32,
}

/// Writes exp(num/den), applying the clipped-everywhere policy; returns (clipped high, clipped low) pixels.
fn finish_row(
    out: &mut [f32],
    num: &[f32],
    den: &[f32],
    ch: usize,
    y: usize,
    fb: &Fallback,
) -> (usize, usize) {
    let (mut high, mut low) = (0, 0);
    let w = out.len() / ch;
    let l = fb.tables.levels;
    for x in 0..w {
        let (mut is_high, mut is_low) = (false, false);
        for c in 0..ch {
            let k = x * ch + c;
            out[k] = if den[k] > 0.0 {
                (num[k] / den[k]).exp()
            } else {
                let p = y * w + x;
                let zs = fb.short.code(p, c) as usize;
                if zs >= l / 2 {
                    is_high = true;
                    fb.tables.lin[c * l + zs] / fb.t_short
                } else {
                    is_low = true;
                    fb.tables.lin[c * l + fb.long.code(p, c) as usize] / fb.t_long
                }
            };
        }
        if is_high {
            high += 1;
        } else if is_low {
            low += 1;
        }
    }
    (high, low)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::{CodeImage, Frame};

    fn stack_from(e: &[f64], times: &[f64]) -> ExposureStack {
        let frames = times
            .iter()
            .map(|&t| {
                let data = e
                    .iter()
                    .map(|&v| ((v * t / 2.0).min(1.0) * 255.0).round() as u8)
                    .collect();
                Frame {
                    image: CodeImage::from_u8(e.len(), 1, 1, data).unwrap(),
                    time: t,
                    name: format!("{t}"),
                }
            })
            .collect();
        ExposureStack::new(frames).unwrap()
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
