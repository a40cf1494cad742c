//! One entry for every radiance-map merge: the method and its parameters as one value, one
//! result type. Callers that choose a merge at run time (the CLI, the automatic pipeline choice,
//! benchmarks) go through [`merge`] instead of matching on the methods themselves.

use crate::debevec::{merge_debevec_masked, MergeParams, MergeReport};
use crate::error::Result;
use crate::noise::{merge_noise_optimal, NoiseMergeParams, NoiseModel};
use crate::robertson::{merge_robertson_masked, RobertsonMergeParams};
use hdrkit_core::{ExposureStack, Image, Radiance, Response};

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

impl Merged {
    /// The relative standard error `σ/x` per value (noise-optimal only): +∞ where the estimate is
    /// not positive or no exposure was usable.
    pub fn relative_error(&self) -> Option<Radiance> {
        let var = self.variance.as_ref()?;
        let mut rel = var.clone();
        for (r, &x) in rel.data_mut().iter_mut().zip(self.radiance.data()) {
            *r = if x > 0.0 { r.sqrt() / x } else { f32::INFINITY };
        }
        Some(rel)
    }
}

/// Merges `stack` through `response` with `method`; `masks` as for
/// [`crate::merge_debevec_masked`], `progress` as each method reports it.
pub fn merge(
    stack: &ExposureStack,
    response: &Response,
    method: &MergeMethod,
    masks: Option<&[Image<u8>]>,
    progress: hdrkit_core::Progress<'_>,
) -> Result<Merged> {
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
