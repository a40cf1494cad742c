//! Response recovery.

use hdrkit::calibrate::{calibrate_with, CalibrateOptions};
use numpy::PyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{bgr, response_array, stack_of};
use crate::fail;
use crate::kwargs::{no_more, take, take_named};

/// Recovers the inverse response: (levels × channels float64 f⁻¹, method name, report JSON).
#[pyfunction]
#[pyo3(signature = (images, times, method, bits, channel_order, options))]
fn calibrate<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    times: Vec<f64>,
    method: &str,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, String, String)> {
    let bgr = bgr(channel_order)?;
    let stack = stack_of(images, times, bits, bgr)?;
    let opts = calibrate_options(method, options)?;
    let done = py
        .detach(|| calibrate_with(&stack, &opts, &hdrkit::core::no_progress))
        .map_err(fail)?;
    let cal = done.calibration();
    let report = serde_json::json!({
        "method": done.method().name(),
        "method_report": cal.report,
        "repairs": cal.repairs.iter().map(|r| r.to_string()).collect::<Vec<_>>(),
        "auto": done.auto().map(|a| serde_json::json!({
            "chosen_settings": a.method.label(),
            "candidates": a.scores,
            "held_out_frames": a.folds,
        })),
    });
    Ok((
        response_array(py, &cal.response, bgr)?,
        done.method().name().to_string(),
        report.to_string(),
    ))
}

fn calibrate_options(method: &str, kw: &Bound<'_, PyDict>) -> PyResult<CalibrateOptions> {
    let o = take_calibrate_options(method, kw)?;
    no_more(kw, "calibrate")?;
    Ok(o)
}

/// The calibration keywords taken out of `kw`, leaving the rest (for callers that take more).
pub(crate) fn take_calibrate_options(
    method: &str,
    kw: &Bound<'_, PyDict>,
) -> PyResult<CalibrateOptions> {
    Ok(CalibrateOptions {
        method: method
            .parse()
            .map_err(|e| PyValueError::new_err(format!("method: {e}")))?,
        samples: take(kw, "samples")?,
        lambda: take(kw, "lambda_")?,
        sampling: take_named(kw, "sampling")?,
        patch_radius: take(kw, "patch_radius")?,
        percentile_step: take(kw, "percentile_step")?,
        quantiles: take(kw, "quantiles")?,
        exclude_fill: take::<(u16, u16, u16)>(kw, "exclude_fill")?.map(|(r, g, b)| [r, g, b]),
        seed: take(kw, "seed")?,
        weight: take_named(kw, "weight")?,
        max_order: take(kw, "max_order")?,
        order: take(kw, "order")?,
        refine_ratios: take(kw, "refine_ratios")?.unwrap_or(false),
        max_iter: take(kw, "max_iter")?,
        opencv_robertson: take(kw, "opencv_robertson")?.unwrap_or(false),
    })
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    Ok(())
}
