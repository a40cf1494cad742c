//! One entry for every radiance-map merge: the method and its parameters as one value, one
//! result type. Callers that choose a merge at run time (the CLI, the automatic pipeline choice,
//! benchmarks) go through [`merge`] instead of matching on the methods themselves.

use crate::debevec::{merge_debevec_masked, MergeParams, MergeReport};
use crate::error::MergeError;
use crate::error::Result;
use crate::noise::{merge_noise_optimal, NoiseMergeParams, NoiseModel};
use crate::robertson::{merge_robertson_masked, RobertsonMergeParams};
use hdrkit_core::{Image, Radiance, Response, StackView, Weight};

/// A merge method with its parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum MergeMethod {
    /// Inverse-variance weights from a noise model (Granados et al. 2010): [`merge_noise_optimal`].
    NoiseOptimal(NoiseMergeParams),
    /// Debevec & Malik's log-domain average: [`crate::merge_debevec`].
    Debevec(MergeParams),
    /// Robertson et al.'s `Σ w t f⁻¹(z) / Σ w t²`: [`crate::merge_robertson`].
    Robertson(RobertsonMergeParams),
}

impl Default for MergeMethod {
    /// The noise-optimal merge with its defaults.
    fn default() -> Self {
        MergeMethod::NoiseOptimal(NoiseMergeParams::default())
    }
}

impl MergeMethod {
    /// The method's name: `noise-optimal`, `debevec` or `robertson`.
    pub fn name(&self) -> &'static str {
        match self {
            MergeMethod::NoiseOptimal(_) => "noise-optimal",
            MergeMethod::Debevec(_) => "debevec",
            MergeMethod::Robertson(_) => "robertson",
        }
    }

    /// OpenCV's `MergeDebevec`: the never-zero triangle weight, shared over channels.
    pub fn opencv_debevec() -> MergeMethod {
        MergeMethod::Debevec(MergeParams {
            weight: hdrkit_core::Weight::Triangle,
            shared_weight: true,
        })
    }
}

/// Which merge, without its parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MergeKind {
    /// The noise-optimal merge. The default.
    #[default]
    NoiseOptimal,
    /// Debevec & Malik's log-domain average.
    Debevec,
    /// Robertson et al.'s least-squares merge.
    Robertson,
}

hdrkit_core::named_enum!(MergeKind, "merge", {
    NoiseOptimal => "noise-optimal",
    Debevec => "debevec",
    Robertson => "robertson",
});

/// A merge as a user asks for it: the kind and the options given (`None`/`false`: not given).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MergeOptions {
    /// The merge. Default: noise-optimal.
    pub method: MergeKind,
    /// Code weight of Debevec's (default hat) and Robertson's (default Robertson's) merges.
    pub weight: Option<Weight>,
    /// One weight per pixel, averaged over channels (Debevec's merge only; OpenCV's
    /// MergeDebevec does this).
    pub shared_weight: bool,
}

impl MergeOptions {
    /// The merge method with its parameters: the options laid over the method's defaults; an
    /// option the method does not use is [`MergeError::NotApplicable`].
    pub fn resolve(&self) -> Result<MergeMethod> {
        let refuse = |option, why| MergeError::NotApplicable {
            option,
            chosen: self.method.name(),
            why,
        };
        if self.shared_weight && self.method != MergeKind::Debevec {
            return Err(refuse("shared_weight", "Debevec's merge only"));
        }
        Ok(match self.method {
            MergeKind::NoiseOptimal => {
                if self.weight.is_some() {
                    return Err(refuse(
                        "weight",
                        "its weights come from the noise model fitted to the stack; the \
                         Debevec and Robertson merges take a code weight",
                    ));
                }
                MergeMethod::NoiseOptimal(NoiseMergeParams::default())
            }
            MergeKind::Debevec => {
                let d = MergeParams::default();
                MergeMethod::Debevec(MergeParams {
                    weight: self.weight.unwrap_or(d.weight),
                    shared_weight: self.shared_weight,
                })
            }
            MergeKind::Robertson => {
                let d = RobertsonMergeParams::default();
                MergeMethod::Robertson(RobertsonMergeParams {
                    weight: self.weight.unwrap_or(d.weight),
                })
            }
        })
    }
}

/// What [`merge`] returns.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The radiance map.
    pub radiance: Radiance,
    /// Clipping counts.
    pub report: MergeReport,
    /// Per value, the variance of the estimate (noise-optimal only; +∞ where no exposure was
    /// usable).
    pub variance: Option<Radiance>,
    /// The noise model used (noise-optimal only).
    pub noise_model: Option<NoiseModel>,
}

/// How a merge's uncertainty is expressed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum UncertaintyKind {
    /// Relative standard error σ/x (dimensionless: 0.01 is 1 %), the default.
    #[default]
    Relative,
    /// Variance σ² in radiance units squared.
    Variance,
}

hdrkit_core::named_enum!(UncertaintyKind, "uncertainty kind", {
    Relative => "relative",
    Variance => "variance",
});

impl Merged {
    /// The uncertainty of every value as `kind` (noise-optimal only: `None` without a variance).
    pub fn uncertainty(&self, kind: UncertaintyKind) -> Option<Radiance> {
        match kind {
            UncertaintyKind::Variance => self.variance.clone(),
            UncertaintyKind::Relative => self.relative_error(),
        }
    }

    /// The relative standard error `σ/x` per value (noise-optimal only): +∞ where the estimate is
    /// not positive or no exposure was usable.
    pub fn relative_error(&self) -> Option<Radiance> {
        let mut rel = self.variance.clone()?;
        to_relative(rel.data_mut(), self.radiance.data());
        Some(rel)
    }

    /// The radiance map and the uncertainty as `kind`, the variance converted in place (no
    /// second map allocated): what a caller keeps when it needs nothing else of the merge.
    pub fn into_maps(self, kind: UncertaintyKind) -> (Radiance, Option<Radiance>) {
        let Merged {
            radiance,
            mut variance,
            ..
        } = self;
        if let (UncertaintyKind::Relative, Some(v)) = (kind, variance.as_mut()) {
            to_relative(v.data_mut(), radiance.data());
        }
        (radiance, variance)
    }
}

/// Variances `var` of the estimates `x` turned into relative errors `σ/x` in place (+∞ where
/// `x` is not positive), in parallel.
pub fn to_relative(var: &mut [f32], x: &[f32]) {
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 14;
    var.par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .for_each(|(var, x)| {
            for (r, &x) in var.iter_mut().zip(x) {
                *r = if x > 0.0 { r.sqrt() / x } else { f32::INFINITY };
            }
        });
}

/// Merges `stack` through `response` with `method`; `masks` as for
/// [`crate::merge_debevec_masked`], `progress` as each method reports it.
pub fn merge<'s>(
    stack: impl Into<StackView<'s>>,
    response: &Response,
    method: &MergeMethod,
    masks: Option<&[Image<u8>]>,
    progress: hdrkit_core::Progress<'_>,
) -> Result<Merged> {
    let stack = &stack.into();
    let plain = |(radiance, report)| Merged {
        radiance,
        report,
        variance: None,
        noise_model: None,
    };
    Ok(match method {
        MergeMethod::NoiseOptimal(p) => {
            let m = merge_noise_optimal(stack, response, p, masks, progress)?;
            Merged {
                radiance: m.radiance,
                report: m.report,
                variance: Some(m.variance),
                noise_model: Some(m.model),
            }
        }
        MergeMethod::Debevec(p) => {
            plain(merge_debevec_masked(stack, response, p, masks, progress)?)
        }
        MergeMethod::Robertson(p) => {
            plain(merge_robertson_masked(stack, response, p, masks, progress)?)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_resolve_to_each_methods_defaults_and_refuse_what_does_not_apply() {
        let with = |method| MergeOptions {
            method,
            ..Default::default()
        };
        assert_eq!(
            with(MergeKind::NoiseOptimal).resolve().unwrap(),
            MergeMethod::default()
        );
        assert_eq!(
            with(MergeKind::Debevec).resolve().unwrap(),
            MergeMethod::Debevec(MergeParams::default())
        );
        assert_eq!(
            with(MergeKind::Robertson).resolve().unwrap(),
            MergeMethod::Robertson(RobertsonMergeParams::default())
        );
        let opencv = MergeOptions {
            method: MergeKind::Debevec,
            weight: Some(Weight::Triangle),
            shared_weight: true,
        };
        assert_eq!(opencv.resolve().unwrap(), MergeMethod::opencv_debevec());
        for bad in [
            MergeOptions {
                weight: Some(Weight::Hat),
                ..with(MergeKind::NoiseOptimal)
            },
            MergeOptions {
                shared_weight: true,
                ..with(MergeKind::Robertson)
            },
        ] {
            let e = bad.resolve().unwrap_err().to_string();
            assert!(
                e.contains("does not apply") && e.contains(bad.method.name()),
                "{e}"
            );
        }
        for &k in MergeKind::ALL {
            assert_eq!(k.to_string().parse::<MergeKind>(), Ok(k));
        }
    }

    #[test]
    fn maps_taken_in_place_equal_the_uncertainty_computed_beside_them() {
        let radiance = Radiance::from_vec(2, 2, 1, vec![2.0, 0.0, -1.0, 0.5]).unwrap();
        let variance = Radiance::from_vec(2, 2, 1, vec![1.0, 4.0, 1.0, f32::INFINITY]).unwrap();
        let merged = Merged {
            radiance,
            report: MergeReport::default(),
            variance: Some(variance),
            noise_model: None,
        };
        let rel = merged.uncertainty(UncertaintyKind::Relative).unwrap();
        assert_eq!(
            rel.data(),
            &[0.5, f32::INFINITY, f32::INFINITY, f32::INFINITY]
        );
        let var = merged.uncertainty(UncertaintyKind::Variance).unwrap();
        let (x, taken) = merged.clone().into_maps(UncertaintyKind::Relative);
        assert_eq!(
            (x.data(), taken.unwrap().data()),
            (merged.radiance.data(), rel.data())
        );
        assert_eq!(
            merged
                .into_maps(UncertaintyKind::Variance)
                .1
                .unwrap()
                .data(),
            var.data()
        );
    }

    #[test]
    fn a_borrowed_stack_merges_to_the_same_values_as_an_owned_one() {
        use hdrkit_core::{CodeImage, CodeSlice, CodeView, ExposureStack, Frame, FrameView};
        let (w, h, c, times) = (9, 7, 3, [0.25, 1.0, 4.0]);
        let codes: Vec<Vec<u8>> = times
            .iter()
            .map(|&t| {
                (0..w * h * c)
                    .map(|i| ((i * 37 % 101) as f64 * 0.7 * t).min(255.0) as u8)
                    .collect()
            })
            .collect();
        let owned = ExposureStack::new(
            codes
                .iter()
                .zip(times)
                .map(|(v, time)| Frame {
                    image: CodeImage::from_u8(w, h, c, v.clone()).unwrap(),
                    time,
                    name: format!("{time}"),
                })
                .collect(),
        )
        .unwrap();
        let lent = StackView::new(
            codes
                .iter()
                .zip(times)
                .map(|(v, time)| FrameView {
                    image: CodeView::new(w, h, c, 8, CodeSlice::U8(v)).unwrap(),
                    time,
                    name: "lent",
                })
                .collect(),
        )
        .unwrap();
        let response =
            Response::new(8, vec![(0..256).map(|z| z as f64 / 255.0).collect()]).unwrap();
        for method in [
            MergeMethod::default(),
            MergeMethod::opencv_debevec(),
            MergeMethod::Robertson(RobertsonMergeParams::default()),
        ] {
            let a = merge(&owned, &response, &method, None, &hdrkit_core::no_progress).unwrap();
            let b = merge(&lent, &response, &method, None, &hdrkit_core::no_progress).unwrap();
            assert_eq!(a.radiance.data(), b.radiance.data(), "{}", method.name());
            assert_eq!(
                a.variance.map(|v| v.into_vec()),
                b.variance.map(|v| v.into_vec())
            );
        }
    }
}
