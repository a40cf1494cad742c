//! One entry for every response recovery: the method and its parameters as one value
//! ([`Method`]), one result ([`Calibration`]) whose response has passed the physical-validity
//! check of [`crate::validity`].

use crate::debevec::{calibrate_debevec, DebevecParams, DebevecReport};
use crate::error::Result;
use crate::mitsunaga::{calibrate_mitsunaga, MitsunagaParams, MitsunagaReport};
use crate::robertson::{calibrate_robertson, RobertsonParams, RobertsonReport};
use crate::sampling::Sampling;
use crate::validity::{make_valid, Repair};
use hdrkit_core::{ExposureStack, Response, Weight};

/// A response-recovery method with its parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// Debevec & Malik 1997: smoothness-regularised least squares on samples.
    Debevec(DebevecParams),
    /// Robertson, Borman & Stevenson 2003: alternating irradiance and response estimates.
    Robertson(RobertsonParams),
    /// Mitsunaga & Nayar 1999: a polynomial inverse response.
    Mitsunaga(MitsunagaParams),
}

impl Method {
    /// The method's name: `debevec`, `robertson` or `mitsunaga`.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Debevec(_) => "debevec",
            Method::Robertson(_) => "robertson",
            Method::Mitsunaga(_) => "mitsunaga",
        }
    }

    /// A short description of the settings, for reports (`debevec patches λ100 hat`).
    pub fn label(&self) -> String {
        match self {
            Method::Debevec(p) => format!(
                "debevec {} {} λ{} {}",
                p.sampling.name(),
                p.samples,
                p.lambda,
                p.weight.name()
            ),
            Method::Robertson(p) => format!("robertson {}", p.weight.name()),
            Method::Mitsunaga(p) => match p.order {
                Some(o) => format!("mitsunaga order {o}"),
                None => format!("mitsunaga orders 1..{}", p.max_order),
            },
        }
    }

    /// OpenCV's `CalibrateDebevec` defaults (70 single pixels on its grid, λ 10) with the hat
    /// weight OpenCV uses since 2025.
    pub fn opencv_debevec() -> Method {
        Method::Debevec(DebevecParams {
            samples: 70,
            lambda: 10.0,
            sampling: Sampling::Grid,
            weight: Weight::Hat,
            ..DebevecParams::default()
        })
    }
}

/// The method-specific part of a [`Calibration`] (serialised as the inner report's fields).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize), serde(untagged))]
pub enum MethodReport {
    /// What Debevec's solve saw.
    Debevec(DebevecReport),
    /// How Robertson's iteration went.
    Robertson(RobertsonReport),
    /// Mitsunaga's order selection.
    Mitsunaga(MitsunagaReport),
}

/// A recovered response and what it took.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The inverse response f⁻¹, f⁻¹(levels/2) = 1, positive and non-decreasing over the codes
    /// the stack uses.
    pub response: Response,
    /// The method's own report.
    pub report: MethodReport,
    /// Where the method's curve had to be repaired to be physically valid (empty when it was).
    pub repairs: Vec<Repair>,
}

/// Recovers the inverse response of `stack` with `method`, then makes it physically valid over
/// the codes the stack uses ([`make_valid`]: positive, non-decreasing), saying what was repaired.
/// `progress` receives (steps done, steps) where the method reports progress (Robertson's passes).
pub fn calibrate(
    stack: &ExposureStack,
    method: &Method,
    progress: hdrkit_core::Progress<'_>,
) -> Result<Calibration> {
    let (response, report) = match method {
        Method::Debevec(p) => {
            let (r, rep) = calibrate_debevec(stack, p)?;
            (r, MethodReport::Debevec(rep))
        }
        Method::Robertson(p) => {
            let (r, rep) = calibrate_robertson(stack, p, progress)?;
            (r, MethodReport::Robertson(rep))
        }
        Method::Mitsunaga(p) => {
            let (r, rep) = calibrate_mitsunaga(stack, p)?;
            (r, MethodReport::Mitsunaga(rep))
        }
    };
    let (response, repairs) = make_valid(&response, stack)?;
    Ok(Calibration {
        response,
        report,
        repairs,
    })
}
