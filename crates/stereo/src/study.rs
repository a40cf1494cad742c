//! The exposure-pair study (seed 002 §4.2.2–4.2.3, Fig. 4.6): for an exposure series of a still
//! scene taken by both cameras, which (short, long) pair gives the best HDR view, in either mode.
//!
//! - Temporal: both exposures from the right camera (on a still scene they are aligned), merged
//!   with the hat weight.
//! - Spatial: the short exposure from the right camera, the long one from the left camera, the
//!   right HDR view enhanced by [`spatial_hdr`] (the seed's §4.2.3 set-up).
//!
//! Each HDR right view is scored against a reference (the true radiance, or the merge of the
//! whole right series) by a caller-supplied metric, e.g. PU21-SSIM through the seed's display.

use crate::error::{Result, StereoError};
use crate::merge::HatMerge;
use crate::spatial::{spatial_hdr, SpatialParams};
use hdrkit_core::{CodeImage, Radiance, Response};

/// Scores of every pair: `temporal[i][j]` for short exposure `i` and long exposure `j` (series
/// order, shortest first); `None` where `j ≤ i`.
#[derive(Clone, Debug, PartialEq)]
pub struct PairStudy {
    /// The series' exposure times, ascending.
    pub times: Vec<f64>,
    /// Temporal-mode scores.
    pub temporal: Vec<Vec<Option<f64>>>,
    /// Spatial-mode scores.
    pub spatial: Vec<Vec<Option<f64>>>,
}

impl PairStudy {
    /// The best pair `(i, j, score)` of one table (highest score when `high_is_better`).
    pub fn best(table: &[Vec<Option<f64>>], high_is_better: bool) -> Option<(usize, usize, f64)> {
        table
            .iter()
            .enumerate()
            .flat_map(|(i, row)| row.iter().enumerate().map(move |(j, v)| (i, j, *v)))
            .filter_map(|(i, j, v)| v.filter(|v| v.is_finite()).map(|v| (i, j, v)))
            .max_by(|a, b| {
                let o = a.2.total_cmp(&b.2);
                if high_is_better {
                    o
                } else {
                    o.reverse()
                }
            })
    }
}

/// The hat merge of a whole series (the reference when the truth is unknown).
pub fn merge_series(frames: &[CodeImage], times: &[f64], response: &Response) -> Result<Radiance> {
    let first = frames
        .first()
        .ok_or_else(|| StereoError::Parameter("empty exposure series".into()))?;
    let merge = HatMerge::new(
        response,
        first.bits(),
        first.channels(),
        times,
        hdrkit_core::Weight::Hat,
    )?;
    merge.merge(&frames.iter().collect::<Vec<_>>())
}

/// An exposure series of a still scene from both cameras: `left[k]` and `right[k]` taken at
/// `times[k]` (ascending, distinct).
#[derive(Clone, Copy, Debug)]
pub struct Series<'a> {
    /// The left camera's frames.
    pub left: &'a [CodeImage],
    /// The right camera's frames.
    pub right: &'a [CodeImage],
    /// Their exposure times, seconds.
    pub times: &'a [f64],
}

/// Runs the study on `series` through the inverse `response`. `reference` is the right view's
/// reference radiance; `score(reference, test)` rates an HDR right view. `progress` is called
/// after each pair with (pairs done, pairs).
pub fn pair_study(
    series: &Series<'_>,
    response: &Response,
    spatial: &SpatialParams,
    reference: &Radiance,
    score: &dyn Fn(&Radiance, &Radiance) -> Result<f64>,
    progress: &dyn Fn(usize, usize),
) -> Result<PairStudy> {
    let Series { left, right, times } = *series;
    let n = times.len();
    if n < 2 || left.len() != n || right.len() != n {
        return Err(StereoError::Mismatch(format!(
            "an exposure-pair study needs at least two times and one frame per time and camera: \
             {n} times, {} left and {} right frames",
            left.len(),
            right.len()
        )));
    }
    if let Some(k) =
        (1..n).find(|&k| times[k].partial_cmp(&times[k - 1]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(StereoError::Parameter(format!(
            "exposure times must be ascending and distinct: {} s follows {} s",
            times[k],
            times[k - 1]
        )));
    }
    let first = &right[0];
    let mut temporal = vec![vec![None; n]; n];
    let mut spatial_scores = vec![vec![None; n]; n];
    let pairs = n * (n - 1) / 2;
    let mut done = 0;
    for i in 0..n {
        for j in i + 1..n {
            let merge = HatMerge::new(
                response,
                first.bits(),
                first.channels(),
                &[times[i], times[j]],
                hdrkit_core::Weight::Hat,
            )?;
            let t = merge.merge(&[&right[i], &right[j]])?;
            temporal[i][j] = Some(score(reference, &t)?);
            let s = spatial_hdr(&left[j], times[j], &right[i], times[i], response, spatial)?;
            spatial_scores[i][j] = Some(score(reference, &s.right)?);
            done += 1;
            progress(done, pairs);
        }
    }
    Ok(PairStudy {
        times: times.to_vec(),
        temporal,
        spatial: spatial_scores,
    })
}
