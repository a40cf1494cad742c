//! Exposure merging and exposure fusion.

use hdrkit::calibrate::{calibrate_with, CalibrateOptions};
use hdrkit::merge::{MergeOptions, UncertaintyKind};
use numpy::PyArray3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{bgr, codes_of, radiance_array, response_of, Frames};
use crate::fail;
use crate::kwargs::{no_more, take, take_named};

/// Merges a stack: (radiance H×W×C float32, relative error or None, report JSON).
#[pyfunction]
#[pyo3(signature = (images, times, response, method, bits, channel_order, options))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn merge<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    times: Vec<f64>,
    response: Option<&Bound<'py, PyAny>>,
    method: &str,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(
    Bound<'py, PyArray3<f32>>,
    Option<Bound<'py, PyArray3<f32>>>,
    String,
)> {
    let bgr = bgr(channel_order)?;
    let frames = Frames::of(images, times, bits, bgr)?;
    let opts = MergeOptions {
        method: method
            .parse()
            .map_err(|e| PyValueError::new_err(format!("method: {e}")))?,
        weight: take_named(options, "weight")?,
        shared_weight: take(options, "shared_weight")?.unwrap_or(false),
    };
    let masks = crate::align::MergeMasks::take(py, options)?;
    no_more(options, "merge")?;
    let method = opts.resolve().map_err(fail)?;
    // With a response the merge reads the caller's arrays in place; without one, the stack
    // calibrates itself with the library's default method first (on frames of its own).
    let calibrated;
    let (stack, response) = match response {
        Some(r) => (frames.view()?, response_of(r, bgr)?),
        None => {
            calibrated = frames.into_stack()?;
            let response = py
                .detach(|| {
                    calibrate_with(
                        &calibrated,
                        &CalibrateOptions::default(),
                        &hdrkit::core::no_progress,
                    )
                })
                .map_err(fail)?
                .calibration()
                .response
                .clone();
            (calibrated.view(), response)
        }
    };
    let masks = masks.resolve(py, &stack, &response)?;
    let merged = py
        .detach(|| {
            let mask = masks.as_deref();
            hdrkit::merge::merge(&stack, &response, &method, mask, &hdrkit::core::no_progress)
        })
        .map_err(fail)?;
    let report = serde_json::to_string(&merged.report).map_err(fail)?;
    let (radiance, uncertainty) = merged.into_maps(UncertaintyKind::Relative);
    Ok((
        radiance_array(py, radiance, bgr)?,
        uncertainty
            .map(|u| radiance_array(py, u, bgr))
            .transpose()?,
        report,
    ))
}

/// Exposure fusion (Mertens et al.): display-referred float32 H×W×C, not clipped.
#[pyfunction]
#[pyo3(signature = (images, opencv, bits, channel_order, options))]
fn fuse_mertens<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    opencv: bool,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let bgr = bgr(channel_order)?;
    let images: Vec<Bound<'_, PyAny>> = images.try_iter()?.collect::<PyResult<_>>()?;
    let frames = images
        .iter()
        .enumerate()
        .map(|(i, a)| codes_of(a, bits, bgr, &format!("images[{i}]")))
        .collect::<PyResult<Vec<_>>>()?;
    let base = if opencv {
        hdrkit::merge::MertensParams::opencv()
    } else {
        hdrkit::merge::MertensParams::default()
    };
    let p = hdrkit::merge::MertensParams {
        contrast: take(options, "contrast")?.unwrap_or(base.contrast),
        saturation: take(options, "saturation")?.unwrap_or(base.saturation),
        exposure: take(options, "exposure")?.unwrap_or(base.exposure),
        sigma: take(options, "sigma")?.unwrap_or(base.sigma),
        levels: take(options, "levels")?.or(base.levels),
        ..base
    };
    no_more(options, "fuse_mertens")?;
    let fused = py
        .detach(|| hdrkit::merge::fuse_mertens_images(&frames, &p, &hdrkit::core::no_progress))
        .map_err(fail)?;
    radiance_array(py, fused, bgr)
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_function(wrap_pyfunction!(fuse_mertens, m)?)?;
    Ok(())
}
