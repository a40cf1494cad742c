//! A calibration as a user asks for it: the method (or the automatic choice) and the options
//! they gave, each `None` where they gave none. [`CalibrateOptions::plan`] lays the options over
//! the library's defaults and refuses any option the chosen method does not use, so that no
//! front end (the CLI, the Python package) has to know which option goes with which method;
//! [`calibrate_with`] runs the plan.

use crate::auto::{calibrate_auto, AutoCalibration, AutoParams};
use crate::error::{CalibrateError, Result};
use crate::method::{calibrate, Calibration, Method};
use crate::robertson::RobertsonParams;
use crate::sampling::{Exclusion, Sampling};
use crate::{DebevecParams, MitsunagaParams};
use hdrkit_core::{ExposureStack, Weight};

/// Which response recovery: the stack's own choice or one method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MethodKind {
    /// The stack chooses by predicting its own frames ([`calibrate_auto`]). The default.
    #[default]
    Auto,
    /// Debevec & Malik 1997.
    Debevec,
    /// Robertson, Borman & Stevenson 2003.
    Robertson,
    /// Mitsunaga & Nayar 1999.
    Mitsunaga,
}

hdrkit_core::named_enum!(MethodKind, "calibration method", {
    Auto => "auto",
    Debevec => "debevec",
    Robertson => "robertson",
    Mitsunaga => "mitsunaga",
});

/// How samples are drawn, without the numbers that go with each way ([`Sampling`] has them).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SamplingKind {
    /// Mean codes of small flat patches ([`Sampling::Patches`]).
    Patches,
    /// Single pixels at random positions ([`Sampling::Random`]).
    Random,
    /// Single pixels on OpenCV's grid ([`Sampling::Grid`]).
    Grid,
    /// Codes at percentiles of each exposure's histogram ([`Sampling::Percentile`]).
    Percentile,
    /// Grossberg & Nayar's quantiles ([`Sampling::Histogram`]).
    Histogram,
}

hdrkit_core::named_enum!(SamplingKind, "sampling", {
    Patches => "patches",
    Random => "random",
    Grid => "grid",
    Percentile => "percentile",
    Histogram => "histogram",
});

impl SamplingKind {
    /// The name in a sentence: `patch sampling`, `grid sampling`, …
    pub fn label(self) -> &'static str {
        match self {
            SamplingKind::Patches => "patch sampling",
            SamplingKind::Random => "random sampling",
            SamplingKind::Grid => "grid sampling",
            SamplingKind::Percentile => "percentile sampling",
            SamplingKind::Histogram => "histogram sampling",
        }
    }

    /// The kind of `sampling`.
    pub fn of(sampling: &Sampling) -> SamplingKind {
        match sampling {
            Sampling::Patches { .. } => SamplingKind::Patches,
            Sampling::Random { .. } => SamplingKind::Random,
            Sampling::Grid => SamplingKind::Grid,
            Sampling::Percentile { .. } => SamplingKind::Percentile,
            Sampling::Histogram { .. } => SamplingKind::Histogram,
        }
    }
}

/// Patch half-width when patches are asked for without one: 3×3 patches.
pub const DEFAULT_PATCH_RADIUS: usize = 1;
/// Percentile step (percent) when percentile sampling is asked for without one: every percent,
/// Mitsunaga–Nayar's default density.
pub const DEFAULT_OPTION_PERCENTILE_STEP: f64 = 1.0;
/// Seed of random and patch sampling when none is given.
pub const DEFAULT_SAMPLING_SEED: u64 = 0;

/// The options of one calibration; `None` (or `false`) is "not given": the method's default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CalibrateOptions {
    /// The recovery. Default: the automatic choice.
    pub method: MethodKind,
    /// Samples (patches or pixels): Debevec and Mitsunaga.
    pub samples: Option<usize>,
    /// Debevec's smoothness weight λ. Default 100, or 10 with quantile samplings (their few
    /// samples need less smoothing; OpenCV uses 10 with 70 samples).
    pub lambda: Option<f64>,
    /// How samples are drawn: Debevec (default patches) and Mitsunaga (default percentiles).
    pub sampling: Option<SamplingKind>,
    /// Patch half-width r of patch sampling. Default [`DEFAULT_PATCH_RADIUS`].
    pub patch_radius: Option<usize>,
    /// Step of percentile sampling, percent. Default [`DEFAULT_OPTION_PERCENTILE_STEP`].
    pub percentile_step: Option<f64>,
    /// Quantile levels of histogram sampling. Default
    /// [`crate::sampling::DEFAULT_HISTOGRAM_QUANTILES`].
    pub quantiles: Option<usize>,
    /// Never sample pixels of this colour (codes R,G,B): Debevec and Mitsunaga.
    pub exclude_fill: Option<[u16; 3]>,
    /// Seed of random and patch sampling. Default 0.
    pub seed: Option<u64>,
    /// Code weight: Debevec (default hat) and Robertson (default Robertson's).
    pub weight: Option<Weight>,
    /// Mitsunaga: highest order tried.
    pub max_order: Option<usize>,
    /// Mitsunaga: this order instead of selecting one.
    pub order: Option<usize>,
    /// Mitsunaga: refine the exposure ratios.
    pub refine_ratios: bool,
    /// Robertson: iteration limit.
    pub max_iter: Option<usize>,
    /// Robertson: OpenCV's settings ([`RobertsonParams::opencv`]).
    pub opencv_robertson: bool,
}

/// What a [`CalibrateOptions`] resolves to.
#[derive(Clone, Debug, PartialEq)]
pub enum Plan {
    /// One method with its parameters.
    One(Method),
    /// The automatic choice among candidates with these parameters.
    Auto(AutoParams),
}

/// The result of [`calibrate_with`].
#[derive(Clone, Debug)]
pub enum Calibrated {
    /// One method's calibration.
    One {
        /// The method and its parameters.
        method: Method,
        /// Its calibration.
        calibration: Calibration,
    },
    /// The automatic choice, with every candidate's score.
    Auto(AutoCalibration),
}

impl Calibrated {
    /// The method that calibrated the stack.
    pub fn method(&self) -> &Method {
        match self {
            Calibrated::One { method, .. } => method,
            Calibrated::Auto(a) => &a.method,
        }
    }

    /// The calibration.
    pub fn calibration(&self) -> &Calibration {
        match self {
            Calibrated::One { calibration, .. } => calibration,
            Calibrated::Auto(a) => &a.calibration,
        }
    }

    /// The automatic choice's report, where it was made.
    pub fn auto(&self) -> Option<&AutoCalibration> {
        match self {
            Calibrated::Auto(a) => Some(a),
            Calibrated::One { .. } => None,
        }
    }
}

/// Which methods each option is for (auto takes every one: it passes them to its candidates).
const DEBEVEC: &[MethodKind] = &[MethodKind::Debevec];
const ROBERTSON: &[MethodKind] = &[MethodKind::Robertson];
const MITSUNAGA: &[MethodKind] = &[MethodKind::Mitsunaga];
const SAMPLED: &[MethodKind] = &[MethodKind::Debevec, MethodKind::Mitsunaga];
const WEIGHTED: &[MethodKind] = &[MethodKind::Debevec, MethodKind::Robertson];

impl CalibrateOptions {
    /// The options given, each with the methods it is for.
    fn given(&self) -> Vec<(&'static str, &'static [MethodKind])> {
        let mut v = Vec::new();
        let mut note = |given: bool, name, methods| {
            if given {
                v.push((name, methods));
            }
        };
        note(self.samples.is_some(), "samples", SAMPLED);
        note(self.lambda.is_some(), "lambda", DEBEVEC);
        note(self.sampling.is_some(), "sampling", SAMPLED);
        note(self.patch_radius.is_some(), "patch_radius", SAMPLED);
        note(self.percentile_step.is_some(), "percentile_step", SAMPLED);
        note(self.quantiles.is_some(), "quantiles", SAMPLED);
        note(self.exclude_fill.is_some(), "exclude_fill", SAMPLED);
        note(self.seed.is_some(), "seed", SAMPLED);
        note(self.weight.is_some(), "weight", WEIGHTED);
        note(self.max_order.is_some(), "max_order", MITSUNAGA);
        note(self.order.is_some(), "order", MITSUNAGA);
        note(self.refine_ratios, "refine_ratios", MITSUNAGA);
        note(self.max_iter.is_some(), "max_iter", ROBERTSON);
        note(self.opencv_robertson, "opencv_robertson", ROBERTSON);
        v
    }

    /// Lays the options over the defaults: one method's parameters, or the automatic choice
    /// with the options passed to every candidate they apply to (a `lambda` replaces the Debevec
    /// candidates' own). An option the method does not use is
    /// [`CalibrateError::NotApplicable`], and so is a sampling detail (radius, step, quantiles,
    /// seed) of another sampling than the one in force.
    pub fn plan(&self) -> Result<Plan> {
        if self.method != MethodKind::Auto {
            if let Some((option, methods)) = self
                .given()
                .into_iter()
                .find(|(_, methods)| !methods.contains(&self.method))
            {
                return Err(CalibrateError::NotApplicable {
                    option,
                    chosen: self.method.name(),
                    applies_to: methods.iter().map(|m| m.name()).collect(),
                });
            }
        }
        self.check_sampling_details()?;
        let one = |kind| -> Result<Method> {
            Ok(match kind {
                MethodKind::Debevec => Method::Debevec(self.debevec()),
                MethodKind::Robertson => Method::Robertson(self.robertson()),
                MethodKind::Mitsunaga => Method::Mitsunaga(self.mitsunaga()),
                MethodKind::Auto => unreachable!("auto is not one method"),
            })
        };
        if self.method != MethodKind::Auto {
            return Ok(Plan::One(one(self.method)?));
        }
        let overlay = |c: Method| -> Result<Method> {
            Ok(match c {
                Method::Debevec(p) => {
                    let mut d = self.debevec();
                    if self.lambda.is_none() {
                        d.lambda = p.lambda;
                    }
                    Method::Debevec(d)
                }
                Method::Robertson(_) => one(MethodKind::Robertson)?,
                Method::Mitsunaga(_) => one(MethodKind::Mitsunaga)?,
            })
        };
        let defaults = AutoParams::default();
        let mut candidates = defaults
            .candidates
            .into_iter()
            .map(overlay)
            .collect::<Result<Vec<_>>>()?;
        candidates.dedup();
        Ok(Plan::Auto(AutoParams {
            candidates,
            fallback: overlay(defaults.fallback)?,
            ..AutoParams::default()
        }))
    }

    /// A radius, step, quantile count or seed needs a sampling that uses it: the one given, or
    /// (none given) the default sampling of some method the options are for.
    fn check_sampling_details(&self) -> Result<()> {
        let in_force: Vec<SamplingKind> = match self.sampling {
            Some(k) => vec![k],
            None => match self.method {
                MethodKind::Debevec => vec![SamplingKind::of(&DebevecParams::default().sampling)],
                MethodKind::Mitsunaga => {
                    vec![SamplingKind::of(&MitsunagaParams::default().sampling)]
                }
                MethodKind::Auto => vec![
                    SamplingKind::of(&DebevecParams::default().sampling),
                    SamplingKind::of(&MitsunagaParams::default().sampling),
                ],
                // Robertson takes no sampling option at all (refused above).
                MethodKind::Robertson => return Ok(()),
            },
        };
        let details: [(&'static str, bool, &'static [SamplingKind]); 4] = [
            (
                "patch_radius",
                self.patch_radius.is_some(),
                &[SamplingKind::Patches],
            ),
            (
                "percentile_step",
                self.percentile_step.is_some(),
                &[SamplingKind::Percentile],
            ),
            (
                "quantiles",
                self.quantiles.is_some(),
                &[SamplingKind::Histogram],
            ),
            (
                "seed",
                self.seed.is_some(),
                &[SamplingKind::Random, SamplingKind::Patches],
            ),
        ];
        for (option, given, uses) in details {
            if given && !in_force.iter().any(|k| uses.contains(k)) {
                return Err(CalibrateError::NotApplicable {
                    option,
                    chosen: in_force[0].label(),
                    applies_to: uses.iter().map(|k| k.label()).collect(),
                });
            }
        }
        Ok(())
    }

    /// The sampling these options describe, or `default` when none was asked for.
    fn sampling_or(&self, default: Sampling) -> Sampling {
        let seed = self.seed.unwrap_or(DEFAULT_SAMPLING_SEED);
        match self.sampling {
            None => match default {
                Sampling::Patches { radius, .. } => Sampling::Patches {
                    seed,
                    radius: self.patch_radius.unwrap_or(radius),
                },
                Sampling::Random { .. } => Sampling::Random { seed },
                Sampling::Percentile { step } => Sampling::Percentile {
                    step: self.percentile_step.unwrap_or(step),
                },
                Sampling::Histogram { quantiles } => Sampling::Histogram {
                    quantiles: self.quantiles.unwrap_or(quantiles),
                },
                Sampling::Grid => Sampling::Grid,
            },
            Some(SamplingKind::Grid) => Sampling::Grid,
            Some(SamplingKind::Random) => Sampling::Random { seed },
            Some(SamplingKind::Patches) => Sampling::Patches {
                seed,
                radius: self.patch_radius.unwrap_or(DEFAULT_PATCH_RADIUS),
            },
            Some(SamplingKind::Percentile) => Sampling::Percentile {
                step: self
                    .percentile_step
                    .unwrap_or(DEFAULT_OPTION_PERCENTILE_STEP),
            },
            Some(SamplingKind::Histogram) => Sampling::Histogram {
                quantiles: self
                    .quantiles
                    .unwrap_or(crate::sampling::DEFAULT_HISTOGRAM_QUANTILES),
            },
        }
    }

    fn exclusion(&self, default: Exclusion) -> Exclusion {
        Exclusion {
            fill: self.exclude_fill,
            ..default
        }
    }

    /// Debevec's parameters under these options (the others ignored).
    pub fn debevec(&self) -> DebevecParams {
        let d = DebevecParams::default();
        let sampling = self.sampling_or(d.sampling);
        DebevecParams {
            samples: self.samples.unwrap_or(d.samples),
            lambda: self.lambda.unwrap_or(if sampling.is_quantile() {
                10.0
            } else {
                d.lambda
            }),
            sampling,
            weight: self.weight.unwrap_or(d.weight),
            exclusion: self.exclusion(d.exclusion),
            ..d
        }
    }

    /// Mitsunaga–Nayar's parameters under these options (the others ignored).
    pub fn mitsunaga(&self) -> MitsunagaParams {
        let d = MitsunagaParams::default();
        MitsunagaParams {
            max_order: self.max_order.unwrap_or(d.max_order),
            order: self.order.or(d.order),
            sampling: self.sampling_or(d.sampling),
            samples: self.samples.unwrap_or(d.samples),
            exclusion: self.exclusion(d.exclusion),
            refine_ratios: self.refine_ratios || d.refine_ratios,
            ..d
        }
    }

    /// Robertson's parameters under these options (the others ignored).
    pub fn robertson(&self) -> RobertsonParams {
        let base = if self.opencv_robertson {
            RobertsonParams::opencv()
        } else {
            RobertsonParams::default()
        };
        RobertsonParams {
            max_iter: self.max_iter.unwrap_or(base.max_iter),
            weight: self.weight.unwrap_or(base.weight),
            ..base
        }
    }
}

/// Calibrates `stack` as `options` ask ([`CalibrateOptions::plan`]): one method through
/// [`calibrate`], or the automatic choice through [`calibrate_auto`]. `progress` receives the
/// chosen path's progress.
pub fn calibrate_with(
    stack: &ExposureStack,
    options: &CalibrateOptions,
    progress: hdrkit_core::Progress<'_>,
) -> Result<Calibrated> {
    Ok(match options.plan()? {
        Plan::One(method) => Calibrated::One {
            calibration: calibrate(stack, &method, progress)?,
            method,
        },
        Plan::Auto(params) => Calibrated::Auto(calibrate_auto(stack, &params, progress)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(method: MethodKind) -> CalibrateOptions {
        CalibrateOptions {
            method,
            ..Default::default()
        }
    }

    #[test]
    fn no_options_give_each_methods_defaults() {
        assert_eq!(
            with(MethodKind::Debevec).plan().unwrap(),
            Plan::One(Method::Debevec(DebevecParams::default()))
        );
        assert_eq!(
            with(MethodKind::Mitsunaga).plan().unwrap(),
            Plan::One(Method::Mitsunaga(MitsunagaParams::default()))
        );
        assert_eq!(
            with(MethodKind::Robertson).plan().unwrap(),
            Plan::One(Method::Robertson(RobertsonParams::default()))
        );
        assert_eq!(
            CalibrateOptions::default().plan().unwrap(),
            Plan::Auto(AutoParams::default())
        );
    }

    #[test]
    fn an_option_of_another_method_is_refused_naming_both() {
        type Set = fn(&mut CalibrateOptions);
        let cases: [(MethodKind, Set); 6] = [
            (MethodKind::Robertson, |o| o.lambda = Some(10.0)),
            (MethodKind::Robertson, |o| o.samples = Some(50)),
            (MethodKind::Debevec, |o| o.max_iter = Some(5)),
            (MethodKind::Debevec, |o| o.order = Some(3)),
            (MethodKind::Mitsunaga, |o| o.weight = Some(Weight::Triangle)),
            (MethodKind::Mitsunaga, |o| o.opencv_robertson = true),
        ];
        for (method, set) in cases {
            let mut o = with(method);
            set(&mut o);
            let e = o.plan().unwrap_err().to_string();
            assert!(
                e.contains(method.name()) && e.contains("does not apply"),
                "{method}: {e}"
            );
        }
        // Auto passes every option on to the candidates it applies to.
        let o = CalibrateOptions {
            lambda: Some(30.0),
            max_iter: Some(5),
            order: Some(3),
            ..Default::default()
        };
        let Plan::Auto(p) = o.plan().unwrap() else {
            panic!("auto")
        };
        for c in &p.candidates {
            match c {
                Method::Debevec(d) => assert_eq!(d.lambda, 30.0),
                Method::Robertson(r) => assert_eq!(r.max_iter, 5),
                Method::Mitsunaga(m) => assert_eq!(m.order, Some(3)),
            }
        }
        // One Debevec candidate is left once --lambda makes the three alike.
        let debevecs = p
            .candidates
            .iter()
            .filter(|c| matches!(c, Method::Debevec(_)))
            .count();
        assert_eq!(debevecs, 1);
    }

    #[test]
    fn sampling_details_need_their_sampling() {
        let mut o = with(MethodKind::Debevec);
        o.sampling = Some(SamplingKind::Grid);
        o.patch_radius = Some(2);
        assert!(o.plan().unwrap_err().to_string().contains("patch_radius"));
        // Mitsunaga samples percentiles by default: a seed means nothing there.
        let mut o = with(MethodKind::Mitsunaga);
        o.seed = Some(3);
        assert!(o.plan().unwrap_err().to_string().contains("seed"));
        // Debevec's default patches take a radius and a seed.
        let mut o = with(MethodKind::Debevec);
        o.patch_radius = Some(2);
        o.seed = Some(3);
        let Plan::One(Method::Debevec(p)) = o.plan().unwrap() else {
            panic!("debevec")
        };
        assert_eq!(p.sampling, Sampling::Patches { seed: 3, radius: 2 });
        // Quantile samplings lower λ to 10 unless it is given.
        let mut o = with(MethodKind::Debevec);
        o.sampling = Some(SamplingKind::Histogram);
        let Plan::One(Method::Debevec(p)) = o.plan().unwrap() else {
            panic!("debevec")
        };
        assert_eq!(p.lambda, 10.0);
    }

    #[test]
    fn kinds_parse_their_names_in_any_case() {
        for &k in MethodKind::ALL {
            assert_eq!(k.name().to_uppercase().parse::<MethodKind>(), Ok(k));
            assert_eq!(k.to_string(), k.name());
        }
        for &k in SamplingKind::ALL {
            assert_eq!(k.name().parse::<SamplingKind>(), Ok(k));
        }
        assert!("fast"
            .parse::<MethodKind>()
            .unwrap_err()
            .contains("debevec"));
    }
}
