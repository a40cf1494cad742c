//! Evaluation without a reference (leave-one-out exposure prediction) and the comparison
//! protocol of a test image against a reference (PU21, ColorVideoVDP and the other metrics).

use hdrkit::calibrate::{calibrate_with, MethodKind};
use hdrkit::core::{Radiance, Weight};
use hdrkit::evaluate::{CompareImage, CompareOptions, Metric, WellExposed};
use hdrkit::merge::{MergeKind, MergeOptions};
use numpy::PyReadonlyArrayDyn;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::calibrate::take_calibrate_options;
use crate::convert::{bgr, codes_of, describe, radiance_of, response_of, stack_of};
use crate::fail;
use crate::kwargs::{no_more, take, take_named};

/// Leave-one-out exposure prediction (`hdrkit check-stack`): (the report JSON — every held-out
/// frame and the means —, the merge's name, the calibration's name or "given").
#[pyfunction]
#[pyo3(signature = (images, times, response, bits, channel_order, options))]
fn check_stack<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    times: Vec<f64>,
    response: Option<&Bound<'py, PyAny>>,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(String, String, String)> {
    let bgr = bgr(channel_order)?;
    let stack = stack_of(images, times, bits, bgr)?;
    let kind: MergeKind = take_named(options, "merge")?.unwrap_or_default();
    // As the CLI's --weight: the merge's weight, and the calibration's when it calibrates.
    let weight: Option<Weight> = take_named(options, "weight")?;
    let well = match take::<(f64, f64)>(options, "well_exposed")? {
        Some((low, high)) => WellExposed { low, high },
        None => WellExposed::default(),
    };
    let merge = MergeOptions {
        method: kind,
        weight,
        shared_weight: false,
    }
    .resolve()
    .map_err(fail)?;
    // With a response given nothing is calibrated, so calibration keywords are refused.
    let (fixed, calibrate) = match response {
        Some(r) => {
            let r = response_of(r, bgr)?
                .resample(stack.bits())
                .and_then(|r| r.with_channels(stack.channels()))
                .map_err(fail)?;
            (Some(r), None)
        }
        None => {
            let method: MethodKind = take_named(options, "calibration")?.unwrap_or_default();
            let o = take_calibrate_options(method.name(), options)?;
            (
                None,
                Some(hdrkit::calibrate::CalibrateOptions { weight, ..o }),
            )
        }
    };
    no_more(options, "check_stack")?;
    let calibration = match &calibrate {
        Some(o) => o.method.name(),
        None => "given",
    };
    let held = py
        .detach(|| {
            hdrkit::evaluate::check_stack(&stack, well, |sub| {
                let response = match (&fixed, &calibrate) {
                    (Some(r), _) => r.clone(),
                    (None, Some(o)) => calibrate_with(sub, o, &hdrkit::core::no_progress)
                        .map_err(|e| e.to_string())?
                        .calibration()
                        .response
                        .clone(),
                    (None, None) => unreachable!("a response is given or calibrated"),
                };
                let merged =
                    hdrkit::merge::merge(sub, &response, &merge, None, &hdrkit::core::no_progress)
                        .map_err(|e| e.to_string())?;
                Ok::<_, String>((response, merged.radiance))
            })
        })
        .map_err(fail)?;
    let (mean_psnr_db, mean_abs_code_error) = hdrkit::evaluate::mean_scores(&held);
    let report = serde_json::json!({
        "frames": held,
        "mean_psnr_db": mean_psnr_db,
        "mean_abs_code_error": mean_abs_code_error,
    });
    Ok((
        report.to_string(),
        kind.name().to_string(),
        calibration.to_string(),
    ))
}

/// One side of a comparison: float32 radiance, or uint8/uint16 picture codes scaled to 0..1
/// with their depth.
fn compare_input(a: &Bound<'_, PyAny>, bgr: bool, what: &str) -> PyResult<(Radiance, Option<u8>)> {
    if a.extract::<PyReadonlyArrayDyn<'_, f32>>().is_ok() {
        return Ok((radiance_of(a, bgr, what)?, None));
    }
    if a.extract::<PyReadonlyArrayDyn<'_, u8>>().is_err()
        && a.extract::<PyReadonlyArrayDyn<'_, u16>>().is_err()
    {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected float32 radiance or a uint8/uint16 picture, got {}",
            describe(a)
        )));
    }
    let c = codes_of(a, None, bgr, what)?;
    Ok((c.normalized(), Some(c.bits())))
}

/// The comparison protocol (`hdrkit compare`): the library's report as JSON.
#[pyfunction]
#[pyo3(signature = (reference, test, metrics, channel_order, options))]
fn compare(
    py: Python<'_>,
    reference: &Bound<'_, PyAny>,
    test: &Bound<'_, PyAny>,
    metrics: Vec<String>,
    channel_order: &str,
    options: &Bound<'_, PyDict>,
) -> PyResult<String> {
    let bgr = bgr(channel_order)?;
    let (r, r_bits) = compare_input(reference, bgr, "reference")?;
    let (t, t_bits) = compare_input(test, bgr, "test")?;
    let metrics = metrics
        .iter()
        .map(|m| {
            m.parse::<Metric>()
                .map_err(|e| PyValueError::new_err(format!("metrics: {e}")))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let o = CompareOptions {
        metrics,
        peak: take(options, "peak")?,
        peak_luminance: take(options, "peak_luminance")?,
        absolute: take(options, "absolute")?.unwrap_or(false),
        seed_display: take(options, "seed_display")?.unwrap_or(false),
        display_peak: take(options, "display_peak")?,
        vdp_display: take(options, "vdp_display")?,
        range_percentiles: take(options, "range_percentiles")?,
        fit_scale: take(options, "fit_scale")?.unwrap_or(false),
    };
    no_more(options, "compare")?;
    let side = |img, bits: Option<u8>| match bits {
        Some(b) => CompareImage::picture(img, b),
        None => CompareImage::radiance(img),
    };
    let (ri, ti) = (side(&r, r_bits), side(&t, t_bits));
    let report = py
        .detach(|| hdrkit::evaluate::compare(&ri, &ti, &o))
        .map_err(fail)?;
    serde_json::to_string(&report).map_err(fail)
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(check_stack, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    Ok(())
}
