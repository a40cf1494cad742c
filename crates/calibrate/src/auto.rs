//! The calibration a stack chooses for itself: every candidate pipeline (a response recovery and
//! the merge that will use it) is scored by how well it predicts the stack's own frames, and the
//! best is kept.
//!
//! No single recovery wins on every camera: Debevec's smoothness prior is biased on strong
//! S-curves, Robertson's per-level means are noisy where few pixels see a level and ambiguous on
//! wide equal-ratio brackets, Mitsunaga's polynomial cannot follow a film's shoulder. What a user
//! can check without a reference is leave-one-out exposure prediction (`hdrkit check-stack`):
//! merge without frame k, re-expose the map to t_k through the recovered response, compare with
//! the real frame over its well-exposed values. [`calibrate_auto`] fits each candidate once to a
//! subsampled copy of the stack (every s-th pixel in both directions), predicts a few held-out
//! frames spread over the bracket from the others (one shared merge pass for all of them,
//! [`leave_one_out`]), keeps the earliest candidate the held-out frames cannot tell from the best
//! (the one-standard-error rule), and calibrates the whole stack with it. Each candidate's score
//! is reported.

use crate::error::{CalibrateError, Result};
use crate::method::{calibrate, Calibration, Method};
use crate::{DebevecParams, MitsunagaParams, RobertsonParams};
use hdrkit_core::{CodeData, CodeImage, ExposureStack, Frame, Radiance, Response};
use hdrkit_evaluate::{compare_codes, reexpose, WellExposed};
use hdrkit_merge::{leave_one_out, merge, MergeMethod};

/// Parameters of [`calibrate_auto`].
#[derive(Clone, Debug, PartialEq)]
pub struct AutoParams {
    /// The response recoveries tried, in the order of preference when the held-out frames cannot
    /// tell them apart ([`AutoParams::tolerance`]): from the strongest prior to the weakest.
    /// Default: Debevec at λ 100 (its default), 30 and 10 — the smoothness a curve needs
    /// depends on the camera (strong S-curves and sparse brackets want less) — then
    /// Mitsunaga–Nayar and Robertson, each with its defaults.
    pub candidates: Vec<Method>,
    /// The recovery used when the stack is too short to score (two frames). Default
    /// Mitsunaga–Nayar, the single recovery with the lowest median error and the fewest cameras
    /// more than 10 % above the oracle on the fidelity benchmark's grid (docs/RESULTS.md).
    pub fallback: Method,
    /// The merges each response is scored with. Default: the noise-optimal merge only (the merge
    /// hdrkit uses by default); pass several to let the stack choose its merge too.
    pub merges: Vec<MergeMethod>,
    /// Pixels per frame of the scoring copy (every s-th pixel in x and y, s ≥ 1). Default
    /// 40 000: about 200 pixels across, enough for every level of an 8-bit curve to be seen
    /// hundreds of times on a real scene, while each scored calibration costs a fraction of a
    /// full one.
    pub max_pixels: usize,
    /// Held-out frames per candidate, spread evenly over the bracket from the shortest to the
    /// longest exposure (every frame when the stack has no more). Default 6: on the fidelity
    /// benchmark 16 chose the same on the grid (74 of 100 cameras within 10 % of the oracle,
    /// median ratio 1.027) and on every real stack; with 4, under the earlier scoring, a single
    /// badly predicted frame decided the Xie et al. 135° stack.
    pub folds: usize,
    /// Which values of a held-out frame are scored. Default 5..95 % of the code range.
    pub well: WellExposed,
    /// How many standard errors of the paired per-frame difference an earlier candidate may
    /// trail the best by and still be chosen (0: always the best mean). Default 1, the
    /// one-standard-error rule.
    pub tolerance: f64,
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
            fallback: Method::Mitsunaga(MitsunagaParams::default()),
            merges: vec![MergeMethod::default()],
            max_pixels: 40_000,
            folds: 6,
            well: WellExposed::default(),
            tolerance: 1.0,
        }
    }
}

/// One candidate pipeline's score.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CandidateScore {
    /// The response recovery ([`Method::label`]).
    pub calibration: String,
    /// The merge ([`MergeMethod::name`]).
    pub merge: String,
    /// Mean leave-one-out prediction PSNR over the held-out frames it could predict, dB (higher
    /// is better); `None` when it could predict none.
    pub psnr_db: Option<f64>,
    /// How many held-out frames it predicted.
    #[cfg_attr(feature = "serde", serde(rename = "held_out_scored"))]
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
/// stack's own held-out frames best (see [`AutoParams::tolerance`]), then calibrates the whole
/// stack with it. `progress` receives (candidates scored, candidates).
///
/// Stacks of two frames cannot be scored: the fallback is used. A candidate that cannot
/// predict some held-out frame (or cannot calibrate the copy at all) is reported and ranks below
/// every candidate that predicts more frames; if none predicts any, the first candidate that
/// calibrates the whole stack is used.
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
    if folds.is_empty() {
        let fallback = &params.fallback;
        return Ok(AutoCalibration {
            calibration: calibrate(stack, fallback, &hdrkit_core::no_progress)?,
            method: fallback.clone(),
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
    let total = params.candidates.len() as u64;
    let equal_ratio = equal_ratio_step(&stack.times());
    // Per candidate and merge: the PSNR of each held-out frame it predicted and the first
    // failure.
    #[derive(Clone)]
    struct Tally {
        per_fold: Vec<Option<f64>>,
        failure: Option<String>,
    }
    impl Tally {
        fn record(&mut self, fold: usize, name: &str, score: std::result::Result<f64, String>) {
            match score {
                Ok(p) => self.per_fold[fold] = Some(p),
                Err(e) => {
                    self.failure.get_or_insert(format!("held-out {name}: {e}"));
                }
            }
        }
    }
    let empty = Tally {
        per_fold: vec![None; folds.len()],
        failure: None,
    };
    let none = &hdrkit_core::no_progress;
    let refit = small.len() <= params.folds;
    let mut tallies = vec![vec![empty; params.merges.len()]; params.candidates.len()];
    for (c, method) in params.candidates.iter().enumerate() {
        progress(c as u64, total);
        if let (Method::Robertson(_), Some(step)) = (method, equal_ratio) {
            for t in &mut tallies[c] {
                t.failure = Some(format!(
                    "not tried: every exposure ratio is a power of 2^{step:.2}, where Robertson's \
                     curve is ambiguous and prediction cannot show it"
                ));
            }
            continue;
        }
        if refit {
            // A short stack: every frame is a large share of the data, so each held-out frame
            // is predicted by a fit that has not seen it.
            for (i, &k) in folds.iter().enumerate() {
                let held = &small.frames()[k];
                let sub = small.without(k)?;
                let fit = calibrate(&sub, method, none).map_err(|e| e.to_string());
                for (m, merge_method) in params.merges.iter().enumerate() {
                    let score = fit.as_ref().map_err(Clone::clone).and_then(|cal| {
                        let merged = merge(&sub, &cal.response, merge_method, None, none)
                            .map_err(|e| e.to_string())?;
                        predict_psnr(&merged.radiance, &cal.response, held, params.well)
                    });
                    tallies[c][m].record(i, &held.name, score);
                }
            }
            continue;
        }
        // Otherwise one fit per candidate on the whole copy: one frame among many barely moves
        // a response fitted to tens of thousands of values. Refitting for every held-out frame
        // cost 3.4× as much and, with the best mean deciding, placed fewer cameras of the
        // fidelity grid within 10 % of the oracle than this does (72 against 73,
        // docs/RESULTS.md).
        let fit = match calibrate(&small, method, none) {
            Ok(fit) => fit,
            Err(e) => {
                for t in &mut tallies[c] {
                    t.failure = Some(e.to_string());
                }
                continue;
            }
        };
        for (m, merge_method) in params.merges.iter().enumerate() {
            let t = &mut tallies[c][m];
            let predictions = match held_out_maps(&small, &folds, &fit, merge_method) {
                Ok(maps) => maps,
                Err(e) => {
                    t.failure = Some(e);
                    continue;
                }
            };
            for (i, (&k, radiance)) in folds.iter().zip(&predictions).enumerate() {
                let held = &small.frames()[k];
                t.record(
                    i,
                    &held.name,
                    predict_psnr(radiance, &fit.response, held, params.well),
                );
            }
        }
    }
    progress(total, total);
    let flat: Vec<&Tally> = tallies.iter().flatten().collect();
    let per_fold: Vec<Vec<Option<f64>>> = flat.iter().map(|t| t.per_fold.clone()).collect();
    let best = choose(&per_fold, params.tolerance);
    let mut scores = Vec::new();
    for (c, method) in params.candidates.iter().enumerate() {
        for (m, merge_method) in params.merges.iter().enumerate() {
            let t = flat[c * params.merges.len() + m];
            scores.push(CandidateScore {
                calibration: method.label(),
                merge: merge_method.name().to_string(),
                psnr_db: mean_score(&t.per_fold),
                scored_folds: t.per_fold.iter().flatten().count(),
                failure: t.failure.clone(),
            });
        }
    }
    let best = best.map(|i| (i, i / params.merges.len(), i % params.merges.len()));
    let Some((chosen, c, m)) = best else {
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

/// The mean of the scores present.
fn mean_score(per_fold: &[Option<f64>]) -> Option<f64> {
    let v: Vec<f64> = per_fold.iter().flatten().copied().collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The winner among candidates' per-fold scores (`None` where a candidate could not predict that
/// held-out frame), in the order of preference: among those that predicted the most frames, the
/// best mean — unless an earlier one trails it by at most `tolerance` standard errors of their
/// paired difference over the frames both predicted, in which case the earliest such (the
/// one-standard-error rule of cross-validation: a difference the folds cannot resolve does not
/// overrule the stronger prior). `None` when nothing was scored.
fn choose(per_fold: &[Vec<Option<f64>>], tolerance: f64) -> Option<usize> {
    let count = |s: &[Option<f64>]| s.iter().flatten().count();
    let most = per_fold.iter().map(|s| count(s)).max().filter(|&n| n > 0)?;
    let eligible: Vec<usize> = (0..per_fold.len())
        .filter(|&i| count(&per_fold[i]) == most)
        .collect();
    let mean = |i: usize| mean_score(&per_fold[i]).unwrap_or(f64::NEG_INFINITY);
    let leader = eligible
        .iter()
        .copied()
        .reduce(|a, b| if mean(b) > mean(a) { b } else { a })?;
    eligible.into_iter().find(|&i| {
        let d: Vec<f64> = per_fold[leader]
            .iter()
            .zip(&per_fold[i])
            .filter_map(|(a, b)| Some(a.as_ref()? - b.as_ref()?))
            .collect();
        let n = d.len() as f64;
        let mean_d = d.iter().sum::<f64>() / n.max(1.0);
        let se = if d.len() >= 2 {
            (d.iter().map(|x| (x - mean_d).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
        } else {
            0.0
        };
        i == leader || mean_d <= tolerance * se
    })
}

/// Per held-out frame `folds[i]`, the radiance map merged from the other frames. The
/// noise-optimal merge fits its noise model once to the whole copy and shares one pass over it
/// between the held-out frames ([`leave_one_out`]); the other merges merge the copy without each.
fn held_out_maps(
    small: &ExposureStack,
    folds: &[usize],
    cal: &Calibration,
    merge_method: &MergeMethod,
) -> std::result::Result<Vec<Radiance>, String> {
    let none = &hdrkit_core::no_progress;
    match merge_method {
        MergeMethod::NoiseOptimal(p) => leave_one_out(small, &cal.response, p, folds)
            .map(|(_, maps)| maps)
            .map_err(|e| e.to_string()),
        other => folds
            .iter()
            .map(|&k| {
                let sub = small.without(k).map_err(|e| e.to_string())?;
                merge(&sub, &cal.response, other, None, none)
                    .map(|m| m.radiance)
                    .map_err(|e| e.to_string())
            })
            .collect(),
    }
}

/// Re-exposes `radiance` to the held-out frame's time through `response` and scores the
/// prediction.
fn predict_psnr(
    radiance: &Radiance,
    response: &Response,
    held: &Frame,
    well: WellExposed,
) -> std::result::Result<f64, String> {
    let predicted = reexpose(radiance, response, held.time).map_err(|e| e.to_string())?;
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
    fn the_earliest_candidate_the_folds_cannot_tell_from_the_best_wins() {
        let s = |v: &[f64]| v.iter().map(|&x| Some(x)).collect::<Vec<_>>();
        // The second is better on average, but by less than the scatter of the differences.
        let noisy = vec![s(&[30.0, 34.0, 31.0]), s(&[31.0, 33.0, 32.5])];
        assert_eq!(choose(&noisy, 1.0), Some(0));
        assert_eq!(choose(&noisy, 0.0), Some(1));
        // Consistently better by 0.5 dB on every frame: resolved, the second wins.
        let clear = vec![s(&[30.0, 34.0, 31.0]), s(&[30.5, 34.5, 31.6])];
        assert_eq!(choose(&clear, 1.0), Some(1));
        // A candidate that predicts more frames beats a better one that predicts fewer.
        let partial = vec![vec![Some(40.0), None, Some(40.0)], s(&[30.0, 30.0, 30.0])];
        assert_eq!(choose(&partial, 1.0), Some(1));
        assert_eq!(choose(&[vec![None, None]], 1.0), None);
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
