//! Physically valid inverse responses: a camera's f⁻¹ is positive and non-decreasing over
//! the codes it records (more light never gives a lower code), and strictly increasing somewhere.
//!
//! Least-squares and iterative recoveries need not return such a curve: Robertson's per-level
//! means wobble where few pixels see a level, Debevec's solve can dip in the sparsely sampled toe,
//! a high-order Mitsunaga polynomial can turn over near the ends. A curve that decreases makes the
//! forward response ambiguous (re-exposure, the merge's weights) and a non-positive value has no
//! logarithm. [`make_valid`] repairs a curve over the codes in use with the least change in the
//! least-squares sense (isotonic regression, weighted by how often each code occurs) and says what
//! it changed; [`check`] only finds the problems.

use crate::error::{CalibrateError, Result};
use hdrkit_core::{CodeData, ExposureStack, Response};

/// What was wrong with a curve at some codes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Problem {
    /// Values of zero ([`Response`] holds finite, non-negative values only).
    NonPositive,
    /// Values below an earlier code's value.
    Decreasing,
}

/// One repair (or, from [`check`], one problem): a channel, the kind, the code span.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Repair {
    /// Channel index.
    pub channel: usize,
    /// What was wrong.
    pub problem: Problem,
    /// First and last code concerned.
    pub codes: (usize, usize),
}

impl std::fmt::Display for Repair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.problem {
            Problem::NonPositive => "not positive",
            Problem::Decreasing => "decreasing",
        };
        let (a, b) = self.codes;
        write!(f, "channel {}: f⁻¹ {what} at codes {a}..={b}", self.channel)
    }
}

/// Per channel, how often each code occurs in the stack (all frames).
pub fn code_counts(stack: &ExposureStack) -> Vec<Vec<u64>> {
    let (levels, ch) = (stack.levels(), stack.channels());
    // One flat histogram indexed by code·channels + channel: no per-value dispatch.
    let mut flat = vec![0u64; levels * ch];
    for f in stack.frames() {
        match f.image.data() {
            CodeData::U8(v) => {
                for px in v.chunks_exact(ch) {
                    for (c, &z) in px.iter().enumerate() {
                        flat[z as usize * ch + c] += 1;
                    }
                }
            }
            CodeData::U16(v) => {
                for px in v.chunks_exact(ch) {
                    for (c, &z) in px.iter().enumerate() {
                        flat[z as usize * ch + c] += 1;
                    }
                }
            }
        }
    }
    (0..ch)
        .map(|c| (0..levels).map(|z| flat[z * ch + c]).collect())
        .collect()
}

/// The codes a merge can use in channel `c`: from the lowest to the highest code the stack
/// records strictly between black (0) and clipped (the top code). `None` if there is none.
fn used_span(counts: &[u64]) -> Option<(usize, usize)> {
    let top = counts.len() - 1;
    let lo = (1..top).find(|&z| counts[z] > 0)?;
    let hi = (1..top).rev().find(|&z| counts[z] > 0)?;
    Some((lo, hi))
}

/// Spans of consecutive codes in `lo..=hi` where `bad(z)` holds.
fn spans(lo: usize, hi: usize, bad: impl Fn(usize) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for z in lo..=hi + 1 {
        match (z <= hi && bad(z), start) {
            (true, None) => start = Some(z),
            (false, Some(s)) => {
                out.push((s, z - 1));
                start = None;
            }
            _ => {}
        }
    }
    out
}

fn problems(channel: usize, t: &[f64], lo: usize, hi: usize) -> Vec<Repair> {
    let mut out = Vec::new();
    let mut add = |problem, bad: &dyn Fn(usize) -> bool| {
        for codes in spans(lo, hi, bad) {
            out.push(Repair {
                channel,
                problem,
                codes,
            });
        }
    };
    add(Problem::NonPositive, &|z| t[z] <= 0.0);
    // A code is "decreasing" where its value is below the running maximum of the codes before it.
    let mut run = vec![f64::NEG_INFINITY; t.len()];
    let mut m = f64::NEG_INFINITY;
    for z in lo..=hi {
        run[z] = m;
        m = m.max(t[z]);
    }
    add(Problem::Decreasing, &|z| t[z] < run[z]);
    out
}

/// The problems of `response` over the codes `stack` uses (empty: the curve is valid there).
pub fn check(response: &Response, stack: &ExposureStack) -> Result<Vec<Repair>> {
    check_counts(response, stack, &code_counts(stack))
}

fn check_counts(
    response: &Response,
    stack: &ExposureStack,
    counts: &[Vec<u64>],
) -> Result<Vec<Repair>> {
    let r = response
        .resample(stack.bits())?
        .with_channels(stack.channels())?;
    Ok(r.tables()
        .iter()
        .zip(counts)
        .enumerate()
        .filter_map(|(c, (t, n))| used_span(n).map(|(lo, hi)| problems(c, t, lo, hi)))
        .flatten()
        .collect())
}

/// Weighted isotonic regression (pool adjacent violators): the non-decreasing sequence closest to
/// `v` in weighted least squares.
fn isotonic(v: &[f64], w: &[f64]) -> Vec<f64> {
    // Blocks of (mean, weight, length).
    let mut blocks: Vec<(f64, f64, usize)> = Vec::with_capacity(v.len());
    for (&x, &wt) in v.iter().zip(w) {
        blocks.push((x, wt, 1));
        while blocks.len() > 1 && blocks[blocks.len() - 2].0 > blocks[blocks.len() - 1].0 {
            let (m2, w2, n2) = blocks.pop().expect("two blocks");
            let (m1, w1, n1) = blocks.pop().expect("two blocks");
            let wsum = w1 + w2;
            blocks.push(((m1 * w1 + m2 * w2) / wsum, wsum, n1 + n2));
        }
    }
    blocks
        .into_iter()
        .flat_map(|(m, _, n)| std::iter::repeat_n(m, n))
        .collect()
}

/// Makes `response` physically valid over the codes `stack` uses (per channel, from its lowest
/// to its highest recorded code strictly between black and clipped):
///
/// 1. a decreasing stretch is replaced by the closest non-decreasing curve (isotonic regression
///    weighted by each code's count in the stack, so rarely seen codes give way to common ones);
/// 2. values of zero at the bottom become the proportional curve `f⁻¹(z₀)·z/z₀` below
///    the first positive code `z₀`;
/// 3. the rest of the table is made monotone around the span (running maximum above it, never
///    above the span's lowest value below it), and the gauge `f⁻¹(levels/2) = 1` restored.
///
/// A curve already valid over the span is returned unchanged (bit for bit). An error if a
/// channel has no positive value or is constant over the span.
pub fn make_valid(response: &Response, stack: &ExposureStack) -> Result<(Response, Vec<Repair>)> {
    let counts = code_counts(stack);
    let found = check_counts(response, stack, &counts)?;
    if found.is_empty() {
        return Ok((response.clone(), found));
    }
    // Repair at the stack's depth and channel count (the merge's layout).
    let r = response
        .resample(stack.bits())?
        .with_channels(stack.channels())?;
    let levels = r.levels();
    let mid = levels / 2;
    let mut tables = Vec::with_capacity(r.channels());
    for (c, t) in r.tables().iter().enumerate() {
        let mut t = t.clone();
        let Some((lo, hi)) = used_span(&counts[c]) else {
            tables.push(t);
            continue;
        };
        // 1. Isotonic regression over the span.
        let weights: Vec<f64> = (lo..=hi).map(|z| counts[c][z] as f64 + 1e-3).collect();
        let mono = isotonic(&t[lo..=hi], &weights);
        t[lo..=hi].copy_from_slice(&mono);
        // 2. Positivity at the bottom.
        let Some(z0) = (lo..=hi).find(|&z| t[z] > 0.0) else {
            return Err(CalibrateError::Parameter(format!(
                "channel {c}: the recovered f⁻¹ is not positive at any code of {lo}..={hi}"
            )));
        };
        for z in lo..z0 {
            t[z] = t[z0] * z as f64 / z0 as f64;
        }
        if t[hi] <= t[lo] {
            return Err(CalibrateError::Parameter(format!(
                "channel {c}: the recovered f⁻¹ is constant over codes {lo}..={hi}"
            )));
        }
        // 3. Monotone around the span.
        for z in (0..lo).rev() {
            if t[z] > t[z + 1] {
                t[z] = t[z + 1] * z as f64 / (z + 1) as f64;
            }
        }
        for z in hi + 1..levels {
            if t[z] < t[z - 1] {
                t[z] = t[z - 1];
            }
        }
        let gauge = t[mid];
        if gauge > 0.0 {
            t.iter_mut().for_each(|v| *v /= gauge);
        }
        tables.push(t);
    }
    Ok((Response::new(r.bits(), tables)?, found))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::{CodeImage, Frame};

    fn stack_of_every_code() -> ExposureStack {
        let codes: Vec<u8> = (0..=255).collect();
        let frames = [1.0, 2.0]
            .iter()
            .map(|&t| Frame {
                image: CodeImage::from_u8(256, 1, 1, codes.clone()).unwrap(),
                time: t,
                name: format!("{t}"),
            })
            .collect();
        ExposureStack::new(frames).unwrap()
    }

    #[test]
    fn a_valid_curve_is_returned_unchanged() {
        let s = stack_of_every_code();
        let r = Response::new(8, vec![(0..256).map(|z| z as f64 / 128.0).collect()]).unwrap();
        let (v, rep) = make_valid(&r, &s).unwrap();
        assert!(rep.is_empty());
        assert_eq!(v, r);
    }

    #[test]
    fn dips_and_negative_toes_are_found_and_repaired() {
        let s = stack_of_every_code();
        let mut t: Vec<f64> = (0..256).map(|z| z as f64 / 128.0).collect();
        // A zero toe (codes 1..=4, as a clamped polynomial) and a dip at 12 (as Robertson's curve
        // on frobisher).
        for v in &mut t[1..=4] {
            *v = 0.0;
        }
        t[12] = t[9] - 0.01;
        let r = Response::new(8, vec![t]).unwrap();
        let found = check(&r, &s).unwrap();
        let kinds: Vec<Problem> = found.iter().map(|p| p.problem).collect();
        assert!(kinds.contains(&Problem::NonPositive), "{found:?}");
        assert!(kinds.contains(&Problem::Decreasing), "{found:?}");
        let (v, rep) = make_valid(&r, &s).unwrap();
        assert_eq!(rep, found);
        assert!(check(&v, &s).unwrap().is_empty());
        let c = v.channel(0);
        assert!((c[128] - 1.0).abs() < 1e-12);
        assert!(c[1..255].iter().all(|&x| x > 0.0));
        assert!(c.windows(2).all(|p| p[1] >= p[0]));
        // Far from the repairs the curve is untouched.
        assert!((c[100] - 100.0 / 128.0).abs() < 1e-12);
    }

    #[test]
    fn isotonic_regression_pools_violators_by_weight() {
        let v = isotonic(&[1.0, 3.0, 2.0, 4.0], &[1.0, 1.0, 3.0, 1.0]);
        assert_eq!(v, vec![1.0, 2.25, 2.25, 4.0]);
    }

    #[test]
    fn a_curve_without_any_positive_value_is_an_error() {
        let s = stack_of_every_code();
        let r = Response::new(8, vec![vec![0.0; 256]]).unwrap();
        assert!(make_valid(&r, &s).is_err());
    }
}
