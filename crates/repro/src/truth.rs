//! Ground truth from a multi-exposure polarization sweep (seed §III.B), the check of the
//! radiometric model on real data (§III.A), and the scores of the seed's Table II.
//!
//! A *sweep* is the same scene shot at several exposure times t₀, each shot giving the four angle
//! planes L₁..L₄. Per angle the frames form an ordinary exposure stack, merged with the project's
//! merge into `HDR(Lᵢ)`; Eq. 15 then gives two estimates of the unpolarized irradiance,
//! `HDR(L₁) + HDR(L₃)` and `HDR(L₂) + HDR(L₄)`, and the ground truth is their mean.
//!
//! Frames are checked first ([`check_sweep`]): a camera that clamps the exposure time delivers a
//! copy of a shorter exposure under a longer label (`polarization_hdr_xie2023`: 110199 µs is the
//! 61222 µs picture, 357046 µs the 198359 µs one). Such frames are detected from the data — the
//! measured brightness ratio to the previous frame is ≈ 1 where the labels promise more — and
//! dropped, since their true time is only known to be that of the frame they copy.
//!
//! Scores ([`Scorer`]): PSNR and SSIM of the display pictures after Reinhard's global operator,
//! and PU21-PSNR / PU21-SSIM in absolute units. Every method's output is first brought to the
//! reference's scale (single-image methods cannot know the exposure), and the *same* tone curve —
//! the log-average and white point of the reference — maps reference and test, so the picture
//! difference is the radiance difference seen through one display mapping.

use hdrkit_core::{CodeImage, ExposureStack, Frame, Radiance, Response};
use hdrkit_merge::{
    merge_debevec, merge_noise_optimal, MergeParams, MergeReport, NoiseMergeParams,
};
use hdrkit_metrics::{
    display::scale_pair, pu21_psnr, pu21_ssim, ssim, Pu21Variant, ScaleAnchor, SsimParams,
};
use hdrkit_polar::{
    codes_to_unit, expand, reconstruct, AngleCodes, AngleRadiance, HdrParams, ItmMethod, ItmParams,
    PolarError, Result,
};
use hdrkit_tonemap::{log_average, reinhard_global, Encoding, ReinhardParams};
use rayon::prelude::*;

/// One shot of a sweep: the four angle planes and the exposure time.
#[derive(Clone, Debug)]
pub struct SweepFrame {
    /// Exposure time t₀ in seconds (any consistent unit works; the radiance is code/time).
    pub time: f64,
    /// The four angle planes of the shot.
    pub angles: AngleCodes,
    /// Where it came from, for messages and reports.
    pub name: String,
}

/// Parameters of [`check_sweep`].
#[derive(Clone, Debug, PartialEq)]
pub struct SweepParams {
    /// A frame is a copy of the previous kept one when its measured brightness ratio `m` to it
    /// falls short of the nominal ratio `r` by this much: `m − 1 < min_step·(r − 1)`. Default
    /// 0.25 (a copy measures m = 1.000; honest steps of 1.8× measure 1.77–1.81 on xie2023).
    pub min_step: f64,
}

impl Default for SweepParams {
    fn default() -> Self {
        SweepParams { min_step: 0.25 }
    }
}

/// What [`check_sweep`] found about one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameCheck {
    /// Index of the frame in the input.
    pub index: usize,
    /// Its name.
    pub name: String,
    /// Its labelled time.
    pub time: f64,
    /// Input index of the frame it was compared with: the previous kept frame in time order
    /// (`None` for the shortest).
    pub compared_with: Option<usize>,
    /// Labelled time ratio to that frame.
    pub nominal_ratio: Option<f64>,
    /// Measured ratio `Σ f⁻¹(z_this) / Σ f⁻¹(z_that)` over the values that are neither black nor
    /// clipped in both frames, all four planes (`None` when no value qualifies).
    pub measured_ratio: Option<f64>,
    /// Values the measured ratio used.
    pub samples: usize,
    /// `Some(i)`: the frame repeats frame `i`'s exposure (a clamped time) and is dropped.
    pub duplicate_of: Option<usize>,
}

/// Result of [`check_sweep`].
#[derive(Clone, Debug, PartialEq)]
pub struct SweepCheck {
    /// One entry per frame, in time order.
    pub frames: Vec<FrameCheck>,
    /// Input indices of the frames kept, in time order.
    pub kept: Vec<usize>,
}

fn param(msg: impl Into<String>) -> PolarError {
    PolarError::Parameter(msg.into())
}

/// The response as tables over the frames' codes, one per channel.
fn tables(response: &Response, bits: u8, channels: usize) -> Result<Vec<Vec<f64>>> {
    Ok(response
        .resample(bits)?
        .with_channels(channels)?
        .tables()
        .to_vec())
}

fn check_frames(frames: &[SweepFrame]) -> Result<()> {
    let Some(a) = frames.first() else {
        return Err(param("a sweep needs frames"));
    };
    for f in frames {
        let b = &f.angles;
        if (b.width(), b.height(), b.channels(), b.bits())
            != (
                a.angles.width(),
                a.angles.height(),
                a.angles.channels(),
                a.angles.bits(),
            )
        {
            return Err(PolarError::Mismatch(format!(
                "{} is {}x{}x{} at {} bits, {} is {}x{}x{} at {} bits",
                f.name,
                b.width(),
                b.height(),
                b.channels(),
                b.bits(),
                a.name,
                a.angles.width(),
                a.angles.height(),
                a.angles.channels(),
                a.angles.bits()
            )));
        }
        if !(f.time.is_finite() && f.time > 0.0) {
            return Err(param(format!(
                "{}: exposure time {} is not positive",
                f.name, f.time
            )));
        }
    }
    Ok(())
}

/// `(Σ f⁻¹(z_b), Σ f⁻¹(z_a), n)` over the values usable in both shots.
fn brightness_sums(a: &AngleCodes, b: &AngleCodes, lin: &[Vec<f64>]) -> (f64, f64, usize) {
    let top = (a.planes()[0].levels() - 1) as u16;
    let ch = a.channels();
    a.planes()
        .par_iter()
        .zip(b.planes().par_iter())
        .map(|(pa, pb)| {
            let (da, db) = (pa.data(), pb.data());
            (0..da.len())
                .into_par_iter()
                .with_min_len(4096)
                .fold(
                    || (0.0, 0.0, 0usize),
                    |(sb, sa, n), i| {
                        let (za, zb) = (da.get(i), db.get(i));
                        if za == 0 || zb == 0 || za == top || zb == top {
                            (sb, sa, n)
                        } else {
                            let t = &lin[i % ch];
                            (sb + t[zb as usize], sa + t[za as usize], n + 1)
                        }
                    },
                )
                .reduce(|| (0.0, 0.0, 0), |x, y| (x.0 + y.0, x.1 + y.1, x.2 + y.2))
        })
        .reduce(|| (0.0, 0.0, 0), |x, y| (x.0 + y.0, x.1 + y.1, x.2 + y.2))
}

/// Sorts the frames by time and drops those whose content repeats the previous kept frame
/// although their label promises a longer exposure (see [`SweepParams::min_step`]). Frames with
/// equal labels are rejected later by the stack; the measured ratios of the kept frames are
/// reported so that a wrong label that is not a copy shows too.
pub fn check_sweep(
    frames: &[SweepFrame],
    response: &Response,
    p: &SweepParams,
) -> Result<SweepCheck> {
    check_frames(frames)?;
    if !(p.min_step.is_finite() && (0.0..1.0).contains(&p.min_step)) {
        return Err(param(format!("min_step {} is outside [0, 1)", p.min_step)));
    }
    let a0 = &frames[0].angles;
    let lin = tables(response, a0.bits(), a0.channels())?;
    let mut order: Vec<usize> = (0..frames.len()).collect();
    order.sort_by(|&i, &j| frames[i].time.total_cmp(&frames[j].time));
    let mut out = Vec::with_capacity(frames.len());
    let mut kept: Vec<usize> = Vec::new();
    for &i in &order {
        let f = &frames[i];
        let mut c = FrameCheck {
            index: i,
            name: f.name.clone(),
            time: f.time,
            compared_with: None,
            nominal_ratio: None,
            measured_ratio: None,
            samples: 0,
            duplicate_of: None,
        };
        if let Some(&prev) = kept.last() {
            let g = &frames[prev];
            let (sb, sa, n) = brightness_sums(&g.angles, &f.angles, &lin);
            let nominal = f.time / g.time;
            c.compared_with = Some(prev);
            c.nominal_ratio = Some(nominal);
            c.samples = n;
            if n > 0 && sa > 0.0 {
                let m = sb / sa;
                c.measured_ratio = Some(m);
                if nominal > 1.0 && m - 1.0 < p.min_step * (nominal - 1.0) {
                    c.duplicate_of = Some(prev);
                }
            }
        }
        if c.duplicate_of.is_none() {
            kept.push(i);
        }
        out.push(c);
    }
    Ok(SweepCheck { frames: out, kept })
}

/// How each angle's stack is merged.
#[derive(Clone, Debug, PartialEq)]
pub enum TruthMerge {
    /// Debevec & Malik's weighted log-domain average ([`hdrkit_merge::merge_debevec`]).
    Debevec(MergeParams),
    /// Inverse-variance weights with a noise model fitted to the stack
    /// ([`hdrkit_merge::merge_noise_optimal`]).
    NoiseOptimal(NoiseMergeParams),
}

impl Default for TruthMerge {
    /// Noise-optimal: in a sweep whose darkest angle stays within a few codes of black even at
    /// the longest exposure, weighting by signal-to-noise (not by distance from mid-grey) keeps
    /// the long exposures in charge of the shadows.
    fn default() -> Self {
        TruthMerge::NoiseOptimal(NoiseMergeParams::default())
    }
}

/// Parameters of [`ground_truth`].
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TruthParams {
    /// Frame checks (clamped-time copies).
    pub sweep: SweepParams,
    /// The merge of each angle's stack. Default noise-optimal.
    pub merge: TruthMerge,
    /// Which values the model check uses. Default [`ModelCheckParams::default`].
    pub model: ModelCheckParams,
}

/// Which values [`ModelCheck`] compares.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelCheckParams {
    /// Normalised range `[lo, hi]` both code sums `(L₁+L₃)/(2·max)` and `(L₂+L₄)/(2·max)` must lie
    /// in, with no code of the four clipped. Default `[0.1, 0.9]`.
    pub well_exposed: [f64; 2],
}

impl Default for ModelCheckParams {
    fn default() -> Self {
        ModelCheckParams {
            well_exposed: [0.1, 0.9],
        }
    }
}

/// Distribution of a relative difference `|a − b| / ((a + b)/2)`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RelDiff {
    /// Values compared.
    pub samples: usize,
    /// Median.
    pub median: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Mean.
    pub mean: f64,
}

impl RelDiff {
    fn of(mut v: Vec<f32>) -> Option<RelDiff> {
        v.retain(|x| x.is_finite());
        let ps = hdrkit_core::stats::percentiles(&v, &[50.0, 90.0])?;
        Some(RelDiff {
            samples: v.len(),
            median: ps[0],
            p90: ps[1],
            mean: v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64,
        })
    }
}

/// The radiometric model on real data (seed §III.A, Eq. 15): the two polarizer pairs must see
/// the same irradiance, `f⁻¹(L₁) + f⁻¹(L₃) = f⁻¹(L₂) + f⁻¹(L₄)`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelCheck {
    /// Per shot and value, the two sums through the response, over the well-exposed values of
    /// every kept frame (the seed's test: summed pixel values at one exposure). `None` when no
    /// value qualifies.
    pub codes: Option<RelDiff>,
    /// `HDR(L₁)+HDR(L₃)` against `HDR(L₂)+HDR(L₄)` at the values well exposed in at least one
    /// kept frame.
    pub hdr: Option<RelDiff>,
}

/// Ground truth of a sweep.
#[derive(Clone, Debug)]
pub struct GroundTruth {
    /// `HDR(Lᵢ)` per angle, in the response's units per unit of time.
    pub angles: AngleRadiance,
    /// `HDR(L₁) + HDR(L₃)` (Eq. 15, first form).
    pub pair_13: Radiance,
    /// `HDR(L₂) + HDR(L₄)` (Eq. 15, second form).
    pub pair_24: Radiance,
    /// The ground truth I₀: the mean of the two pairs.
    pub radiance: Radiance,
    /// The frame check; `sweep.kept` are the frames merged.
    pub sweep: SweepCheck,
    /// Times of the merged frames, in time order.
    pub times: Vec<f64>,
    /// The merge's clipping counts per angle.
    pub reports: Vec<MergeReport>,
    /// The model check.
    pub model: ModelCheck,
}

/// Builds the ground truth of a sweep: checks the frames ([`check_sweep`]), merges each angle's
/// stack of kept frames through `response`, sums the pairs (Eq. 15) and runs the model check.
pub fn ground_truth(
    frames: &[SweepFrame],
    response: &Response,
    p: &TruthParams,
) -> Result<GroundTruth> {
    let sweep = check_sweep(frames, response, &p.sweep)?;
    if sweep.kept.len() < 2 {
        return Err(param(format!(
            "only {} distinct exposure(s) in the sweep; a ground truth needs 2",
            sweep.kept.len()
        )));
    }
    let mut hdr = Vec::with_capacity(4);
    let mut reports = Vec::with_capacity(4);
    for a in 0..4 {
        let stack = ExposureStack::new(
            sweep
                .kept
                .iter()
                .map(|&i| Frame {
                    image: frames[i].angles.planes()[a].clone(),
                    time: frames[i].time,
                    name: format!("{} ({}°)", frames[i].name, hdrkit_polar::ANGLES_DEG[a]),
                })
                .collect(),
        )?;
        let merged = match &p.merge {
            TruthMerge::Debevec(mp) => {
                merge_debevec(&stack, response, mp, &hdrkit_core::no_progress)
            }
            TruthMerge::NoiseOptimal(np) => {
                merge_noise_optimal(&stack, response, np, None, &hdrkit_core::no_progress)
                    .map(|m| (m.radiance, m.report))
            }
        }
        .map_err(|e| {
            param(format!(
                "merging the {}° stack: {e}",
                hdrkit_polar::ANGLES_DEG[a]
            ))
        })?;
        hdr.push(merged.0);
        reports.push(merged.1);
    }
    let angles = AngleRadiance::new(hdr.try_into().expect("four planes"))?;
    let [l1, l2, l3, l4] = angles.planes();
    let pair_13 = add(l1, l3);
    let pair_24 = add(l2, l4);
    let radiance = Radiance::from_vec(
        pair_13.width(),
        pair_13.height(),
        pair_13.channels(),
        pair_13
            .data()
            .par_iter()
            .zip(pair_24.data().par_iter())
            .map(|(a, b)| 0.5 * (a + b))
            .collect(),
    )?;
    let kept: Vec<&SweepFrame> = sweep.kept.iter().map(|&i| &frames[i]).collect();
    let model = model_check(&kept, response, &pair_13, &pair_24, &p.model)?;
    Ok(GroundTruth {
        angles,
        times: kept.iter().map(|f| f.time).collect(),
        pair_13,
        pair_24,
        radiance,
        sweep,
        reports,
        model,
    })
}

fn add(a: &Radiance, b: &Radiance) -> Radiance {
    let d = a
        .data()
        .par_iter()
        .zip(b.data().par_iter())
        .map(|(x, y)| x + y)
        .collect();
    Radiance::from_vec(a.width(), a.height(), a.channels(), d).expect("same size")
}

fn rel(a: f64, b: f64) -> f32 {
    let m = 0.5 * (a + b);
    if m > 0.0 {
        ((a - b).abs() / m) as f32
    } else {
        f32::NAN
    }
}

/// The model check of [`ModelCheck`] over `frames` (all the same size) and the pair sums of
/// their HDR merges.
pub fn model_check(
    frames: &[&SweepFrame],
    response: &Response,
    pair_13: &Radiance,
    pair_24: &Radiance,
    p: &ModelCheckParams,
) -> Result<ModelCheck> {
    let [lo, hi] = p.well_exposed;
    if !(0.0..=1.0).contains(&lo) || !(lo..=1.0).contains(&hi) {
        return Err(param(format!(
            "well-exposed range [{lo}, {hi}] is not inside [0, 1]"
        )));
    }
    let Some(first) = frames.first() else {
        return Err(param("the model check needs frames"));
    };
    let n = pair_13.data().len();
    if first.angles.planes()[0].data().len() != n || pair_24.data().len() != n {
        return Err(PolarError::Mismatch(
            "the pair sums and the frames differ in size".into(),
        ));
    }
    let ch = first.angles.channels();
    let lin = tables(response, first.angles.bits(), ch)?;
    let top = (first.angles.planes()[0].levels() - 1) as u16;
    let (slo, shi) = (lo * 2.0 * top as f64, hi * 2.0 * top as f64);
    // Per frame: relative differences of the qualifying values, and which values qualified.
    let mut qualified = vec![false; n];
    let mut codes = Vec::new();
    for f in frames {
        let d: Vec<&hdrkit_core::CodeData> =
            f.angles.planes().iter().map(CodeImage::data).collect();
        let (r, q): (Vec<f32>, Vec<bool>) = (0..n)
            .into_par_iter()
            .map(|i| {
                let z = [d[0].get(i), d[1].get(i), d[2].get(i), d[3].get(i)];
                let (s13, s24) = ((z[0] + z[2]) as f64, (z[1] + z[3]) as f64);
                if z.contains(&top) || !(slo..=shi).contains(&s13) || !(slo..=shi).contains(&s24) {
                    return (f32::NAN, false);
                }
                let t = &lin[i % ch];
                let g = |k: usize| t[z[k] as usize];
                (rel(g(0) + g(2), g(1) + g(3)), true)
            })
            .unzip();
        codes.extend(r.into_iter().filter(|v| !v.is_nan()));
        qualified
            .par_iter_mut()
            .zip(q.par_iter())
            .for_each(|(a, &b)| *a |= b);
    }
    let hdr: Vec<f32> = (0..n)
        .into_par_iter()
        .filter(|&i| qualified[i])
        .map(|i| rel(pair_13.data()[i] as f64, pair_24.data()[i] as f64))
        .collect();
    Ok(ModelCheck {
        codes: RelDiff::of(codes),
        hdr: RelDiff::of(hdr),
    })
}

/// Mean of each 2×2 block per channel (an odd last row or column is dropped): a colour-filter
/// mosaic treated as grey becomes a half-resolution grey picture whose every pixel holds one
/// R, two G and one B sample.
pub fn bin_2x2(img: &Radiance) -> Result<Radiance> {
    let (w, h, c) = (img.width() / 2, img.height() / 2, img.channels());
    if w == 0 || h == 0 {
        return Err(param(format!(
            "a {}x{} image is too small to bin 2x2",
            img.width(),
            img.height()
        )));
    }
    let src = img.data();
    let stride = img.width() * c;
    let mut out = vec![0f32; w * h * c];
    out.par_chunks_mut(w * c).enumerate().for_each(|(y, row)| {
        let (r0, r1) = (2 * y * stride, (2 * y + 1) * stride);
        for x in 0..w {
            for k in 0..c {
                let i = 2 * x * c + k;
                row[x * c + k] =
                    0.25 * (src[r0 + i] + src[r0 + i + c] + src[r1 + i] + src[r1 + i + c]);
            }
        }
    });
    Ok(Radiance::from_vec(w, h, c, out)?)
}

/// How [`Scorer`] compares a test image with the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoreParams {
    /// Reinhard's global operator (key, δ). Its log-average and white point are taken from the
    /// reference and used for the test as well (`white` and `auto_*` are ignored). Default key
    /// 0.18, δ 1e-6 (the paper's and HDR Toolbox's).
    pub reinhard: ReinhardParams,
    /// Display encoding of the tone-mapped pictures before PSNR/SSIM (data range 1). Default
    /// gamma 2.2 (HDR Toolbox's display gamma).
    pub encoding: Encoding,
    /// Absolute scale of the PU21 metrics: the reference's largest luminance becomes this many
    /// cd/m² (the PU21 README's convention), the test gets the same factor. Default 4000.
    pub peak_luminance: f64,
    /// PU21 variant. Default banding + glare (the authors' recommendation).
    pub pu21: Pu21Variant,
    /// Bring the test to the reference's scale first: multiply it by the median of
    /// `reference/test` luminance over the pixels where both are positive. Default true (an
    /// inverse tone mapping of one picture has no absolute scale; the factor is reported).
    pub match_scale: bool,
}

impl Default for ScoreParams {
    fn default() -> Self {
        ScoreParams {
            reinhard: ReinhardParams::default(),
            encoding: Encoding::Gamma(2.2),
            peak_luminance: 4000.0,
            pu21: Pu21Variant::BandingGlare,
            match_scale: true,
        }
    }
}

/// Scores of one test image against the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scores {
    /// PSNR in dB of the tone-mapped, encoded pictures (peak 1).
    pub psnr: f64,
    /// SSIM of the same pictures (Wang's defaults, data range 1, mean over channels).
    pub ssim: f64,
    /// PU21-PSNR in dB (peak 256) of the luminance in absolute units.
    pub pu_psnr: f64,
    /// PU21-SSIM.
    pub pu_ssim: f64,
    /// Factor the test was multiplied by to match the reference's scale (1 without matching).
    pub scale: f64,
}

/// Scores test images against one reference (the reference's tone curve and PU21 scale are
/// computed once).
#[derive(Clone, Debug)]
pub struct Scorer {
    reference: Radiance,
    picture: Radiance,
    log_average: f64,
    white: f32,
    params: ScoreParams,
}

/// Non-finite and negative values set to 0 (what the tone mapper would treat them as).
fn clean(img: &Radiance) -> Radiance {
    img.map(|&v| if v.is_finite() && v > 0.0 { v } else { 0.0 })
}

impl Scorer {
    /// Prepares the reference (any channel count; finite non-negative values expected,
    /// others count as 0).
    pub fn new(reference: &Radiance, params: &ScoreParams) -> Result<Scorer> {
        if !(params.peak_luminance.is_finite() && params.peak_luminance > 0.0) {
            return Err(param(format!(
                "peak luminance {} is not positive",
                params.peak_luminance
            )));
        }
        let reference = clean(reference);
        let rp = ReinhardParams {
            white: None,
            auto_key: false,
            auto_white: false,
            ..params.reinhard.clone()
        };
        let (mapped, rep) = reinhard_global(&reference, &rp);
        if !(rep.log_average > 0.0 && rep.log_average.is_finite()) {
            return Err(param("the reference has no positive luminance"));
        }
        let picture = encode(&mapped, params.encoding);
        Ok(Scorer {
            reference,
            picture,
            log_average: rep.log_average,
            white: rep.white as f32,
            params: params.clone(),
        })
    }

    /// The reference as prepared (non-finite and negative values set to 0).
    pub fn reference(&self) -> &Radiance {
        &self.reference
    }

    /// The reference's display picture (tone-mapped and encoded, values in [0, 1]).
    pub fn reference_picture(&self) -> &Radiance {
        &self.picture
    }

    /// The factor that brings `test` to the reference's scale (see [`ScoreParams::match_scale`]).
    pub fn match_factor(&self, test: &Radiance) -> Result<f64> {
        let (lr, lt) = (self.reference.luminance(), clean(test).luminance());
        if lr.len() != lt.len() {
            return Err(PolarError::Mismatch(format!(
                "test is {}x{}x{}, the reference {}x{}x{}",
                test.width(),
                test.height(),
                test.channels(),
                self.reference.width(),
                self.reference.height(),
                self.reference.channels()
            )));
        }
        let ratios: Vec<f32> = lr
            .par_iter()
            .zip(lt.par_iter())
            .filter(|(r, t)| **r > 0.0 && **t > 0.0)
            .map(|(r, t)| r / t)
            .collect();
        hdrkit_core::stats::median(&ratios)
            .filter(|s| *s > 0.0 && s.is_finite())
            .ok_or_else(|| param("test and reference share no positive pixel"))
    }

    /// The test's display picture through the reference's tone curve, after scale matching when
    /// asked; returns the factor used too.
    pub fn picture(&self, test: &Radiance) -> Result<(Radiance, f64)> {
        let scale = if self.params.match_scale {
            self.match_factor(test)?
        } else {
            1.0
        };
        let s = scale as f32;
        let t = test.map(|&v| if v.is_finite() && v > 0.0 { v * s } else { 0.0 });
        // Reinhard scales by key / log-average; giving the test the key that turns its own
        // log-average into the reference's applies the reference's curve to it.
        let la = log_average(&t.luminance(), self.params.reinhard.delta);
        let rp = ReinhardParams {
            key: (self.params.reinhard.key as f64 * la / self.log_average) as f32,
            white: Some(self.white),
            auto_key: false,
            auto_white: false,
            delta: self.params.reinhard.delta,
        };
        let (mapped, _) = reinhard_global(&t, &rp);
        Ok((encode(&mapped, self.params.encoding), scale))
    }

    /// PSNR of the tone-mapped pictures alone (cheaper than [`Scorer::score`]).
    pub fn psnr(&self, test: &Radiance) -> Result<f64> {
        let (pic, _) = self.picture(test)?;
        hdrkit_metrics::psnr(&self.picture, &pic, 1.0).map_err(|e| param(format!("scoring: {e}")))
    }

    /// All four scores of `test` (same size and channels as the reference).
    pub fn score(&self, test: &Radiance) -> Result<Scores> {
        let (pic, scale) = self.picture(test)?;
        let metric = |e: hdrkit_metrics::MetricsError| param(format!("scoring: {e}"));
        let psnr = hdrkit_metrics::psnr(&self.picture, &pic, 1.0).map_err(metric)?;
        let ssim = ssim(&self.picture, &pic, &SsimParams::default())
            .map_err(metric)?
            .mean;
        let t = test.map(|&v| {
            if v.is_finite() && v > 0.0 {
                v * scale as f32
            } else {
                0.0
            }
        });
        let (r, t, _) = scale_pair(
            &self.reference,
            &t,
            ScaleAnchor::Max,
            self.params.peak_luminance,
        )
        .map_err(metric)?;
        let pu_psnr = pu21_psnr(&r, &t, self.params.pu21, true).map_err(metric)?;
        let pu_ssim = pu21_ssim(&r, &t, self.params.pu21).map_err(metric)?;
        Ok(Scores {
            psnr,
            ssim,
            pu_psnr,
            pu_ssim,
            scale,
        })
    }
}

/// Parameters of [`table_ii`].
#[derive(Clone, Debug, PartialEq)]
pub struct TableParams {
    /// The polarization reconstruction (Algorithm 1). Default [`HdrParams::default`] (Eq. 16,
    /// σ 0.2).
    pub hdr: HdrParams,
    /// The baselines' parameters. Default [`ItmParams::default`] (γ 1.25, the seed's).
    pub itm: ItmParams,
    /// Which baselines run. Default all of [`ItmMethod::ALL`].
    pub itm_methods: Vec<ItmMethod>,
    /// How outputs are scored. Default [`ScoreParams::default`].
    pub score: ScoreParams,
    /// Score on 2×2-binned images ([`bin_2x2`]): the ground truth and the reconstruction are
    /// binned, and each baseline expands the binned picture of its channel. For angle planes
    /// that still carry a colour-filter mosaic, treated as grey. Default false.
    pub bin: bool,
}

impl Default for TableParams {
    fn default() -> Self {
        TableParams {
            hdr: HdrParams::default(),
            itm: ItmParams::default(),
            itm_methods: ItmMethod::ALL.to_vec(),
            score: ScoreParams::default(),
            bin: false,
        }
    }
}

/// One baseline at one exposure: run on each of the four channels, scored on the best one.
#[derive(Clone, Debug, PartialEq)]
pub struct BaselineScores {
    /// The operator.
    pub method: ItmMethod,
    /// Angle index (0..4 for 0°, 45°, 90°, 135°) of the channel with the highest PSNR — the
    /// seed's "optimal result of the ITM methods among the four channels".
    pub channel: usize,
    /// Its scores.
    pub scores: Scores,
    /// PSNR of every channel (`None` where the channel had no positive pixel).
    pub channel_psnr: [Option<f64>; 4],
}

/// One exposure of the sweep in [`TableII`].
#[derive(Clone, Debug, PartialEq)]
pub struct ExposureRow {
    /// Input index of the frame.
    pub index: usize,
    /// Its name.
    pub name: String,
    /// Its exposure time.
    pub time: f64,
    /// The polarization reconstruction's scores.
    pub ours: Scores,
    /// Fraction of the reconstruction's units flagged valid.
    pub ours_valid: f64,
    /// The baselines, in the order of [`TableParams::itm_methods`].
    pub baselines: Vec<BaselineScores>,
}

impl ExposureRow {
    /// The best baseline value of each metric (PSNR, SSIM, PU-PSNR, PU-SSIM), each over the
    /// baselines separately; `None` without baselines.
    pub fn best_baseline(&self) -> Option<[f64; 4]> {
        let f = |g: fn(&Scores) -> f64| {
            self.baselines
                .iter()
                .map(|b| g(&b.scores))
                .fold(f64::NEG_INFINITY, f64::max)
        };
        (!self.baselines.is_empty()).then(|| {
            [
                f(|s| s.psnr),
                f(|s| s.ssim),
                f(|s| s.pu_psnr),
                f(|s| s.pu_ssim),
            ]
        })
    }

    /// Whether the reconstruction beats the best baseline on all four metrics.
    pub fn ours_wins(&self) -> bool {
        let o = &self.ours;
        self.best_baseline()
            .is_none_or(|b| o.psnr > b[0] && o.ssim > b[1] && o.pu_psnr > b[2] && o.pu_ssim > b[3])
    }
}

/// Mean and standard deviation of a method's scores over the exposures.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodSummary {
    /// `ours` or the baseline's name.
    pub method: String,
    /// PSNR (mean, sample standard deviation).
    pub psnr: (f64, f64),
    /// SSIM.
    pub ssim: (f64, f64),
    /// PU21-PSNR.
    pub pu_psnr: (f64, f64),
    /// PU21-SSIM.
    pub pu_ssim: (f64, f64),
}

/// The seed's Table II on a sweep: per exposure, the polarization reconstruction and the
/// baselines on their best channel against the ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct TableII {
    /// One row per kept frame, in time order.
    pub rows: Vec<ExposureRow>,
    /// Mean ± standard deviation over the rows, `ours` first.
    pub summary: Vec<MethodSummary>,
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}

fn summarise(method: String, s: &[Scores]) -> MethodSummary {
    let col = |f: fn(&Scores) -> f64| mean_std(&s.iter().map(f).collect::<Vec<_>>());
    MethodSummary {
        method,
        psnr: col(|s| s.psnr),
        ssim: col(|s| s.ssim),
        pu_psnr: col(|s| s.pu_psnr),
        pu_ssim: col(|s| s.pu_ssim),
    }
}

/// Runs the comparison of the seed's Table II for every frame `truth` kept: the four angle
/// planes of the shot through Algorithm 1 ([`reconstruct`], with `response` and the shot's
/// time), and each baseline on each single channel (its codes normalised to [0, 1]), all scored
/// against `truth.radiance` with one [`Scorer`].
pub fn table_ii(
    frames: &[SweepFrame],
    truth: &GroundTruth,
    response: &Response,
    p: &TableParams,
) -> Result<TableII> {
    let prep = |img: Radiance| if p.bin { bin_2x2(&img) } else { Ok(img) };
    let scorer = Scorer::new(&prep(truth.radiance.clone())?, &p.score)?;
    let mut rows = Vec::new();
    for &i in &truth.sweep.kept {
        let f = frames
            .get(i)
            .ok_or_else(|| param(format!("the ground truth kept frame {i}, not in the sweep")))?;
        let rec = reconstruct(&f.angles, f.time, response, &p.hdr)?;
        let ours_valid = rec.report.valid as f64 / rec.report.units.max(1) as f64;
        let ours = scorer.score(&prep(rec.radiance)?)?;
        let pictures = f
            .angles
            .planes()
            .iter()
            .map(|c| prep(codes_to_unit(c)))
            .collect::<Result<Vec<_>>>()?;
        let mut baselines = Vec::new();
        for &m in &p.itm_methods {
            let mut channel_psnr = [None; 4];
            let mut expanded = Vec::with_capacity(4);
            for (k, pic) in pictures.iter().enumerate() {
                let e = expand(pic, m, &p.itm)?;
                // A channel without any positive pixel cannot be matched or scored.
                channel_psnr[k] = scorer.psnr(&e).ok();
                expanded.push(e);
            }
            let best = (0..4)
                .filter_map(|k| channel_psnr[k].map(|v| (k, v)))
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(k, _)| k)
                .ok_or_else(|| param(format!("{}: every channel is black", f.name)))?;
            baselines.push(BaselineScores {
                method: m,
                channel: best,
                scores: scorer.score(&expanded[best])?,
                channel_psnr,
            });
        }
        rows.push(ExposureRow {
            index: i,
            name: f.name.clone(),
            time: f.time,
            ours,
            ours_valid,
            baselines,
        });
    }
    let mut summary = vec![summarise(
        "ours".into(),
        &rows.iter().map(|r| r.ours).collect::<Vec<_>>(),
    )];
    for (k, m) in p.itm_methods.iter().enumerate() {
        summary.push(summarise(
            m.name().into(),
            &rows
                .iter()
                .map(|r| r.baselines[k].scores)
                .collect::<Vec<_>>(),
        ));
    }
    Ok(TableII { rows, summary })
}

fn encode(img: &Radiance, enc: Encoding) -> Radiance {
    img.map(|&v| enc.apply(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn codes(w: usize, h: usize, f: impl Fn(usize) -> u8) -> CodeImage {
        CodeImage::from_u8(w, h, 1, (0..w * h).map(f).collect()).unwrap()
    }

    /// A fully polarized scene along 0° (L₃ ≈ 0) seen by a linear 8-bit camera: irradiance
    /// `e(i)` per pixel, shot at `t`.
    fn shot(t: f64, e: &[f64], name: &str) -> SweepFrame {
        let n = e.len();
        let code = |v: f64| (v * t).round().clamp(0.0, 255.0) as u8;
        // Malus: I_i = I₀/2 (1 + cos 2(θ − α_i)) with θ = 0 → 1, ½, 0, ½ of I₀.
        let fr = [1.0, 0.5, 0.0, 0.5];
        let planes = fr.map(|k| codes(n, 1, |i| code(k * e[i])));
        SweepFrame {
            time: t,
            angles: AngleCodes::new(planes).unwrap(),
            name: name.into(),
        }
    }

    fn scene() -> Vec<f64> {
        // Irradiances spread over 10 stops.
        (0..2000).map(|i| 2f64.powf(i as f64 / 200.0)).collect()
    }

    #[test]
    fn a_clamped_copy_is_found_and_dropped() {
        let e = scene();
        let mut frames: Vec<SweepFrame> = [0.25, 0.5, 1.0]
            .iter()
            .map(|&t| shot(t, &e, &format!("t{t}")))
            .collect();
        // A frame labelled 2.0 that is the 1.0 shot again (a camera clamping its exposure).
        let mut copy = shot(1.0, &e, "t2 (really t1)");
        copy.time = 2.0;
        frames.insert(1, copy);
        let r = Response::linear(8, 1).unwrap();
        let c = check_sweep(&frames, &r, &SweepParams::default()).unwrap();
        assert_eq!(c.kept, vec![0, 2, 3], "{c:#?}");
        let dup = c.frames.iter().find(|f| f.index == 1).unwrap();
        assert_eq!(dup.duplicate_of, Some(3));
        assert!((dup.measured_ratio.unwrap() - 1.0).abs() < 1e-9);
        // The honest steps measure their nominal 2× within rounding.
        for f in c
            .frames
            .iter()
            .filter(|f| f.duplicate_of.is_none() && f.compared_with.is_some())
        {
            let m = f.measured_ratio.unwrap();
            assert!((m / f.nominal_ratio.unwrap() - 1.0).abs() < 0.02, "{f:?}");
        }
    }

    #[test]
    fn ground_truth_recovers_the_irradiance_and_the_model_holds() {
        let e = scene();
        let frames: Vec<SweepFrame> = [0.125, 0.5, 2.0, 8.0, 32.0]
            .iter()
            .map(|&t| shot(t, &e, &format!("t{t}")))
            .collect();
        let r = Response::linear(8, 1).unwrap();
        for merge in [
            TruthMerge::Debevec(MergeParams::default()),
            TruthMerge::default(),
        ] {
            let p = TruthParams {
                merge,
                ..Default::default()
            };
            let gt = ground_truth(&frames, &r, &p).unwrap();
            assert_eq!(gt.times, vec![0.125, 0.5, 2.0, 8.0, 32.0]);
            // Linear response f⁻¹(z) = z/128: the truth is e/128 where the scene is within the
            // sweep's range; rounding limits the darkest values.
            let mut worst = 0f64;
            for (i, &v) in gt.radiance.data().iter().enumerate() {
                let want = e[i] / 128.0;
                if e[i] * 32.0 >= 20.0 && e[i] * 0.125 <= 250.0 {
                    worst = worst.max((v as f64 / want - 1.0).abs());
                }
            }
            assert!(worst < 0.03, "{:?}: worst relative error {worst}", p.merge);
            let m = gt.model.codes.unwrap();
            // One-code rounding of a sum of at least 51 codes: well under 2 %.
            assert!(m.samples > 1000 && m.p90 < 0.02, "{m:?}");
            let h = gt.model.hdr.unwrap();
            assert!(h.median < 0.01, "{h:?}");
        }
    }

    #[test]
    fn model_check_sees_a_broken_model() {
        // A "camera" whose 45° and 135° planes get 30 % more light than Malus allows.
        let e = scene();
        let mut frames: Vec<SweepFrame> = [0.5, 2.0]
            .iter()
            .map(|&t| shot(t, &e, &format!("t{t}")))
            .collect();
        for f in &mut frames {
            let [a, b, c, d] = f.angles.clone().into_planes();
            let boost = |p: &CodeImage| {
                codes(p.width(), 1, |i| {
                    ((p.code(i, 0) as f64 * 1.3).round().min(255.0)) as u8
                })
            };
            f.angles = AngleCodes::new([a, boost(&b), c, boost(&d)]).unwrap();
        }
        let r = Response::linear(8, 1).unwrap();
        let refs: Vec<&SweepFrame> = frames.iter().collect();
        let gt = ground_truth(&frames, &r, &TruthParams::default()).unwrap();
        let m = model_check(
            &refs,
            &r,
            &gt.pair_13,
            &gt.pair_24,
            &ModelCheckParams::default(),
        )
        .unwrap();
        let c = m.codes.unwrap();
        // |1 − 1.3| / 1.15 = 0.26.
        assert!((c.median - 0.3 / 1.15).abs() < 0.02, "{c:?}");
    }

    #[test]
    fn binning_averages_blocks() {
        let img = Radiance::from_vec(3, 2, 1, vec![1.0, 2.0, 9.0, 3.0, 4.0, 9.0]).unwrap();
        let b = bin_2x2(&img).unwrap();
        assert_eq!((b.width(), b.height()), (1, 1));
        assert_eq!(b.data(), &[2.5]);
        assert!(bin_2x2(&Radiance::from_vec(1, 4, 1, vec![0.0; 4]).unwrap()).is_err());
    }

    fn ramp(w: usize, h: usize) -> Radiance {
        Radiance::from_vec(
            w,
            h,
            1,
            (0..w * h)
                .map(|i| {
                    let (x, y) = ((i % w) as f32, (i / w) as f32);
                    0.01 + (x / w as f32).powi(2) * 50.0 + (y * 0.7).sin().abs()
                })
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn scores_are_perfect_for_a_scaled_copy_and_fall_with_distortion() {
        let r = ramp(64, 48);
        let s = Scorer::new(&r, &ScoreParams::default()).unwrap();
        let copy = r.map(|v| v * 0.001);
        let sc = s.score(&copy).unwrap();
        assert!((sc.scale - 1000.0).abs() < 1e-2, "{sc:?}");
        assert!(
            sc.psnr > 90.0 && sc.ssim > 0.9999 && sc.pu_ssim > 0.9999,
            "{sc:?}"
        );
        assert!(sc.pu_psnr > 80.0, "{sc:?}");
        // Clipping the highlights at a tenth of the peak hurts every score.
        let clipped = r.map(|v| v.min(5.0));
        let sc2 = s.score(&clipped).unwrap();
        assert!(sc2.psnr < 40.0 && sc2.pu_psnr < 40.0, "{sc2:?}");
        assert!(sc2.ssim < sc.ssim && sc2.pu_ssim < sc.pu_ssim, "{sc2:?}");
        // Without matching, a wrong scale is an error in the PU metrics (not in Reinhard's,
        // which uses one curve but where the scale still shows).
        let nm = Scorer::new(
            &r,
            &ScoreParams {
                match_scale: false,
                ..Default::default()
            },
        )
        .unwrap();
        let sc3 = nm.score(&copy).unwrap();
        assert_eq!(sc3.scale, 1.0);
        assert!(sc3.pu_psnr < 20.0 && sc3.psnr < 20.0, "{sc3:?}");
    }

    #[test]
    fn the_test_goes_through_the_references_tone_curve() {
        // With the reference's curve, a picture is the reference's picture wherever the two
        // radiances agree, even if the test is black elsewhere (its own log-average would be
        // far lower and brighten it all).
        let r = ramp(40, 30);
        let s = Scorer::new(
            &r,
            &ScoreParams {
                match_scale: false,
                ..Default::default()
            },
        )
        .unwrap();
        let half: Vec<f32> = r
            .data()
            .iter()
            .enumerate()
            .map(|(i, &v)| if i % 40 < 20 { 0.0 } else { v })
            .collect();
        let half = Radiance::from_vec(40, 30, 1, half).unwrap();
        let (pic, _) = s.picture(&half).unwrap();
        for (i, (a, b)) in s
            .reference_picture()
            .data()
            .iter()
            .zip(pic.data())
            .enumerate()
        {
            if i % 40 >= 20 {
                assert!((a - b).abs() < 1e-5, "pixel {i}: {a} vs {b}");
            } else {
                assert_eq!(*b, 0.0);
            }
        }
    }
}
