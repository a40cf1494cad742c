//! The calibration a stack chooses for itself: every candidate pipeline (a response recovery and
//! the merge that will use it) is scored by how well it predicts the stack's own frames, and the
//! best is kept.
//!
//! No single recovery wins on every camera: Debevec's smoothness prior is biased on strong
//! S-curves, Robertson's per-level means are noisy where few pixels see a level and ambiguous on
//! wide equal-ratio brackets, Mitsunaga's polynomial cannot follow a film's shoulder. What a user
//! can check without a reference is leave-one-out exposure prediction (`hdrkit check-stack`):
//! calibrate and merge without frame k, re-expose the map to t_k through the recovered response,
//! compare with the real frame over its well-exposed values. [`calibrate_auto`] does exactly that
//! on a subsampled copy of the stack (every s-th pixel in both directions, so the cost stays a
//! small multiple of one calibration), for a few held-out frames spread over the bracket, and
//! then calibrates the whole stack with the winner. Each candidate's score is reported.

use crate::error::{CalibrateError, Result};
use crate::method::{calibrate, Calibration, Method};
use crate::{DebevecParams, MitsunagaParams, RobertsonParams};
use hdrkit_core::{CodeData, CodeImage, ExposureStack, Frame};
use hdrkit_evaluate::{compare_codes, reexpose, WellExposed};
use hdrkit_merge::{merge, MergeMethod};

/// Parameters of [`calibrate_auto`].
#[derive(Clone, Debug, PartialEq)]
pub struct AutoParams {
    /// The response recoveries tried. Default: Mitsunaga–Nayar, Debevec at λ 100 (its default),
    /// 30 and 10 — the smoothness a curve needs depends on the camera (strong S-curves and sparse
    /// brackets want less) — and Robertson, each with its defaults. The first is also the
    /// fallback when the stack is too short to score (two frames): Mitsunaga–Nayar, the single
    /// recovery with the lowest median error and the fewest cameras more than 10 % above the
    /// oracle on the fidelity benchmark's grid (docs/RESULTS.md).
    pub candidates: Vec<Method>,
    /// The merges each response is scored with. Default: the noise-optimal merge only (the merge
    /// hdrkit uses by default); pass several to let the stack choose its merge too.
    pub merges: Vec<MergeMethod>,
    /// Pixels per frame of the scoring copy (every s-th pixel in x and y, s ≥ 1). Default
    /// 40 000: about 200 pixels across, enough for every level of an 8-bit curve to be seen
    /// hundreds of times on a real scene, while each scored calibration costs a fraction of a
    /// full one.
    pub max_pixels: usize,
    /// Held-out frames per candidate, spread evenly over the bracket from the shortest to the
    /// longest exposure (every frame when the stack has no more). Default 6: more held-out frames
    /// bring the score closer to the full leave-one-out it estimates, at a cost linear in their
    /// number. On the fidelity benchmark's grid 4 and 6 choose equally well (median ratio to the
    /// oracle 1.042 and 1.040); on the real stacks 4 let a single badly predicted frame decide
    /// (the Xie et al. 135° stack: 33.7 dB, 36.3 with 6 or 8).
    pub folds: usize,
    /// Which values of a held-out frame are scored. Default 5..95 % of the code range.
    pub well: WellExposed,
}

impl Default for AutoParams {
    fn default() -> Self {
        AutoParams {
            candidates: vec![
                Method::Mitsunaga(MitsunagaParams::default()),
                Method::Debevec(DebevecParams::default()),
                Method::Debevec(DebevecParams {
                    lambda: 30.0,
                    ..DebevecParams::default()
                }),
                Method::Debevec(DebevecParams {
                    lambda: 10.0,
                    ..DebevecParams::default()
                }),
                Method::Robertson(RobertsonParams::default()),
            ],
            merges: vec![MergeMethod::default()],
            max_pixels: 40_000,
            folds: 6,
            well: WellExposed::default(),
        }
    }
}

/// One candidate pipeline's score.
#[derive(Clone, Debug, PartialEq)]
pub struct CandidateScore {
    /// The response recovery ([`Method::label`]).
    pub calibration: String,
    /// The merge ([`MergeMethod::name`]).
    pub merge: String,
    /// Mean leave-one-out prediction PSNR over the held-out frames it could predict, dB (higher
    /// is better); `None` when it could predict none.
    pub psnr_db: Option<f64>,
    /// How many held-out frames it predicted.
    pub scored_folds: usize,
    /// Why it could not predict some held-out frame (or was not tried).
    pub failure: Option<String>,
}

/// What [`calibrate_auto`] chose.
#[derive(Clone, Debug)]
pub struct AutoCalibration {
    /// The winner's calibration of the whole stack.
    pub calibration: Calibration,
    /// The winning response recovery.
    pub method: Method,
    /// The merge it was scored with.
    pub merge: MergeMethod,
    /// Every candidate's score, in the order tried (calibrations outer, merges inner).
    pub scores: Vec<CandidateScore>,
    /// Index of the winner in `scores` (`None` when the stack was too short to score).
    pub chosen: Option<usize>,
    /// Held-out frames scored (indices into the stack).
    pub folds: Vec<usize>,
    /// Subsampling step of the scoring copy.
    pub step: usize,
}

impl AutoCalibration {
    /// One line saying what was chosen and why.
    pub fn summary(&self) -> String {
        match self.chosen {
            None if self.scores.is_empty() => format!(
                "{} (too few frames to score candidates)",
                self.method.label()
            ),
            None => format!(
                "{} (no candidate could predict any held-out frame; the first that calibrates \
                 the whole stack)",
                self.method.label()
            ),
            Some(i) => {
                let best = &self.scores[i];
                let others: Vec<String> = self
                    .scores
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, s)| match (s.psnr_db, &s.failure) {
                        (Some(p), _) => format!("{} + {} {p:.2} dB", s.calibration, s.merge),
                        (None, Some(f)) if f.starts_with("not tried") => {
                            format!("{} {}", s.calibration, f)
                        }
                        (None, _) => format!("{} + {} failed", s.calibration, s.merge),
                    })
                    .collect();
                format!(
                    "{} + {}: leave-one-out prediction {:.2} dB over {} held-out frames (others: {})",
                    best.calibration,
                    best.merge,
                    best.psnr_db.unwrap_or(f64::NAN),
                    best.scored_folds,
                    others.join("; ")
                )
            }
        }
    }
}

/// If every exposure ratio of `times` is a power of one ratio (every step between consecutive
/// times, in stops, an integer multiple of the smallest within 5 %), that smallest step in stops.
///
/// On such a bracket — equal steps, the usual kind — Robertson's curve is fixed by the data only
/// up to a factor periodic in log exposure (Grossberg & Nayar's ambiguity), and leave-one-out
/// prediction cannot see the error because every held-out frame is another power of the same
/// ratio; the fidelity benchmark measures it at 2–5× the oracle's radiance error.
pub fn equal_ratio_step(times: &[f64]) -> Option<f64> {
    let mut t: Vec<f64> = times.to_vec();
    t.sort_by(f64::total_cmp);
    let steps: Vec<f64> = t.windows(2).map(|p| (p[1] / p[0]).log2()).collect();
    let base = steps.iter().copied().fold(f64::INFINITY, f64::min);
    if !(base.is_finite() && base > 0.0) {
        return None;
    }
    steps
        .iter()
        .all(|s| {
            let k = s / base;
            (k - k.round()).abs() <= 0.05 * k.round().max(1.0)
        })
        .then_some(base)
}

/// Every `step`-th pixel of `img` in both directions.
fn decimate(img: &CodeImage, step: usize) -> Result<CodeImage> {
    let (w, h, ch) = (img.width(), img.height(), img.channels());
    let (nw, nh) = (w.div_ceil(step), h.div_ceil(step));
    let pick = |i: usize| {
        let (x, y, c) = ((i / ch) % nw, i / ch / nw, i % ch);
        (y * step * w + x * step) * ch + c
    };
    let n = nw * nh * ch;
    let data = match img.data() {
        CodeData::U8(v) => CodeData::U8((0..n).map(|i| v[pick(i)]).collect()),
        CodeData::U16(v) => CodeData::U16((0..n).map(|i| v[pick(i)]).collect()),
    };
    Ok(CodeImage::new(nw, nh, ch, img.bits(), data)?)
}

/// The held-out frames: `folds` indices spread evenly over the stack in time order.
fn fold_frames(stack: &ExposureStack, folds: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..stack.len()).collect();
    order.sort_by(|&a, &b| stack.frames()[a].time.total_cmp(&stack.frames()[b].time));
    let n = order.len();
    if folds >= n {
        return order;
    }
    let k = folds.max(1);
    let mut picked: Vec<usize> = (0..k)
        .map(|i| {
            if k == 1 {
                n / 2
            } else {
                (i * (n - 1) + (k - 1) / 2) / (k - 1)
            }
        })
        .map(|i| order[i])
        .collect();
    picked.dedup();
    picked
}

/// Chooses the response recovery (and, with several `merges`, the merge) that predicts the
/// stack's own held-out frames best, then calibrates the whole stack with it. `progress`
/// receives (scored fits, fits to score).
///
/// Stacks of two frames cannot be scored: the first candidate is used. A candidate that cannot
/// predict some held-out frame (it cannot calibrate without it) is reported and ranks below every
/// candidate that predicts more frames; if none predicts any, the first candidate that calibrates
/// the whole stack is used.
pub fn calibrate_auto(
    stack: &ExposureStack,
    params: &AutoParams,
    progress: hdrkit_core::Progress<'_>,
) -> Result<AutoCalibration> {
    if params.candidates.is_empty() || params.merges.is_empty() {
        return Err(CalibrateError::Parameter(
            "automatic calibration needs at least one candidate method and one merge".into(),
        ));
    }
    if params.max_pixels == 0 || params.folds == 0 {
        return Err(CalibrateError::Parameter(
            "automatic calibration needs max_pixels ≥ 1 and folds ≥ 1".into(),
        ));
    }
    let pixels = stack.width() * stack.height();
    let step = ((pixels as f64 / params.max_pixels as f64).sqrt().ceil() as usize).max(1);
    let folds = if stack.len() >= 3 {
        fold_frames(stack, params.folds)
    } else {
        Vec::new()
    };
    let first = &params.candidates[0];
    if folds.is_empty() {
        return Ok(AutoCalibration {
            calibration: calibrate(stack, first, &hdrkit_core::no_progress)?,
            method: first.clone(),
            merge: params.merges[0].clone(),
            scores: Vec::new(),
            chosen: None,
            folds,
            step,
        });
    }
    let small = ExposureStack::new(
        stack
            .frames()
            .iter()
            .map(|f| {
                Ok(Frame {
                    image: decimate(&f.image, step)?,
                    time: f.time,
                    name: f.name.clone(),
                })
            })
            .collect::<Result<Vec<_>>>()?,
    )?;
    let total = (params.candidates.len() * folds.len()) as u64;
    let equal_ratio = equal_ratio_step(&stack.times());
    let mut done = 0u64;
    // Per candidate and merge: the PSNR summed over the folds it could score, how many those
    // were, and the first failure.
    #[derive(Clone)]
    struct Tally {
        sum: f64,
        scored: usize,
        failure: Option<String>,
    }
    let empty = Tally {
        sum: 0.0,
        scored: 0,
        failure: None,
    };
    let mut tallies = vec![vec![empty; params.merges.len()]; params.candidates.len()];
    for &k in &folds {
        let sub = small.without(k)?;
        let held = &small.frames()[k];
        for (c, method) in params.candidates.iter().enumerate() {
            if let (Method::Robertson(_), Some(step)) = (method, equal_ratio) {
                for t in &mut tallies[c] {
                    t.failure = Some(format!(
                        "not tried: every exposure ratio is a power of 2^{step:.2}, where Robertson's \
                         curve is ambiguous and prediction cannot show it"
                    ));
                }
                continue;
            }
            let fit = calibrate(&sub, method, &hdrkit_core::no_progress);
            for (m, merge_method) in params.merges.iter().enumerate() {
                let score = fit
                    .as_ref()
                    .map_err(|e| e.to_string())
                    .and_then(|cal| predict_psnr(&sub, cal, merge_method, held, params.well));
                let t = &mut tallies[c][m];
                match score {
                    Ok(p) => {
                        t.sum += p;
                        t.scored += 1;
                    }
                    Err(e) => {
                        t.failure
                            .get_or_insert(format!("held-out {}: {e}", held.name));
                    }
                }
            }
            done += 1;
            progress(done, total);
        }
    }
    // The winner: the most held-out frames predicted, then the best mean PSNR over them (a
    // candidate that cannot calibrate without some frame is not excluded, but loses to one that
    // can).
    let mut scores = Vec::new();
    let mut best: Option<(usize, usize, usize, (usize, f64))> = None;
    for (c, method) in params.candidates.iter().enumerate() {
        for (m, merge_method) in params.merges.iter().enumerate() {
            let t = &tallies[c][m];
            let psnr_db = (t.scored > 0).then(|| t.sum / t.scored as f64);
            if let Some(p) = psnr_db {
                let key = (t.scored, p);
                if best.is_none_or(|b| key.0 > b.3 .0 || (key.0 == b.3 .0 && key.1 > b.3 .1)) {
                    best = Some((scores.len(), c, m, key));
                }
            }
            scores.push(CandidateScore {
                calibration: method.label(),
                merge: merge_method.name().to_string(),
                psnr_db,
                scored_folds: t.scored,
                failure: t.failure.clone(),
            });
        }
    }
    let Some((chosen, c, m, _)) = best else {
        // Nothing could be scored (every candidate failed on every held-out frame): the first
        // candidate, in order, that calibrates the whole stack; the first one's error if none
        // does.
        let mut first_error = None;
        for method in &params.candidates {
            match calibrate(stack, method, &hdrkit_core::no_progress) {
                Ok(calibration) => {
                    return Ok(AutoCalibration {
                        calibration,
                        method: method.clone(),
                        merge: params.merges[0].clone(),
                        scores,
                        chosen: None,
                        folds,
                        step,
                    })
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        return Err(first_error.expect("at least one candidate"));
    };
    let method = params.candidates[c].clone();
    Ok(AutoCalibration {
        calibration: calibrate(stack, &method, &hdrkit_core::no_progress)?,
        method,
        merge: params.merges[m].clone(),
        scores,
        chosen: Some(chosen),
        folds,
        step,
    })
}

/// Merges `sub` through the calibration's response, re-exposes to the held-out frame's time and
/// scores the prediction.
fn predict_psnr(
    sub: &ExposureStack,
    cal: &Calibration,
    merge_method: &MergeMethod,
    held: &Frame,
    well: WellExposed,
) -> std::result::Result<f64, String> {
    let merged = merge(
        sub,
        &cal.response,
        merge_method,
        None,
        &hdrkit_core::no_progress,
    )
    .map_err(|e| e.to_string())?;
    let predicted =
        reexpose(&merged.radiance, &cal.response, held.time).map_err(|e| e.to_string())?;
    let p = compare_codes(&predicted, &held.image, well).map_err(|e| e.to_string())?;
    // A perfect prediction (noise-free data) scores as a very high but finite PSNR.
    Ok(p.psnr_db.min(200.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_picks_every_step_th_pixel() {
        let img = CodeImage::from_u8(5, 3, 2, (0..30).collect()).unwrap();
        let d = decimate(&img, 2).unwrap();
        assert_eq!((d.width(), d.height()), (3, 2));
        // Pixels (0,0), (2,0), (4,0), (0,2), (2,2), (4,2), two channels each.
        let want: Vec<u16> = [0, 2, 4, 10, 12, 14]
            .iter()
            .flat_map(|&p| [2 * p, 2 * p + 1])
            .collect();
        let got: Vec<u16> = (0..12).map(|i| d.data().get(i)).collect();
        assert_eq!(got, want);
    }

    #[test]
    fn equal_ratio_brackets_are_recognised() {
        assert_eq!(equal_ratio_step(&[1.0, 2.0, 4.0, 8.0]), Some(1.0));
        // Steps of 1 and 2 stops: powers of 2 still.
        assert_eq!(equal_ratio_step(&[8.0, 1.0, 2.0]), Some(1.0));
        assert!(equal_ratio_step(&[1.0, 1.8, 4.0, 6.5]).is_none());
        // Memorial's 1-stop bracket, to the rounding of its list.
        let t: Vec<f64> = (0..16).map(|k| 32.0 / 2f64.powi(k)).collect();
        assert!((equal_ratio_step(&t).unwrap() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn folds_spread_over_the_bracket_in_time_order() {
        let frames = [4.0, 1.0, 8.0, 2.0, 16.0, 0.5]
            .iter()
            .map(|&t| Frame {
                image: CodeImage::from_u8(1, 1, 1, vec![1]).unwrap(),
                time: t,
                name: format!("{t}"),
            })
            .collect();
        let s = ExposureStack::new(frames).unwrap();
        // Time order: 0.5 (5), 1 (1), 2 (3), 4 (0), 8 (2), 16 (4).
        assert_eq!(fold_frames(&s, 3), vec![5, 0, 4]);
        assert_eq!(fold_frames(&s, 10), vec![5, 1, 3, 0, 2, 4]);
    }
}
