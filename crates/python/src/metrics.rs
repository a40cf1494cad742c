//! Picture metrics and dynamic range.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};

use crate::convert::{metric_pair, radiance_of};
use crate::fail;

/// A picture metric of two images: `psnr` (dB), `ssim` (mean SSIM, Gaussian window σ 1.5) or
/// `ms_ssim` (five scales), with `peak` (the data range; default: the reference dtype's maximum,
/// 1 for float32).
#[pyfunction]
#[pyo3(signature = (name, reference, test, peak = None))]
fn metric(
    py: Python<'_>,
    name: &str,
    reference: &Bound<'_, PyAny>,
    test: &Bound<'_, PyAny>,
    peak: Option<f64>,
) -> PyResult<f64> {
    use hdrkit::metrics::{MsSsimParams, SsimParams};
    let (r, t, peak) = metric_pair(reference, test, peak)?;
    let ssim = SsimParams {
        data_range: peak,
        ..Default::default()
    };
    py.detach(|| match name {
        "psnr" => hdrkit::metrics::psnr(&r, &t, peak).map(Some),
        "ssim" => hdrkit::metrics::ssim(&r, &t, &ssim).map(|s| Some(s.mean)),
        "ms_ssim" => {
            let p = MsSsimParams {
                ssim,
                ..Default::default()
            };
            hdrkit::metrics::ms_ssim(&r, &t, &p).map(|s| Some(s.value))
        }
        _ => Ok(None),
    })
    .map_err(fail)?
    .ok_or_else(|| PyValueError::new_err(format!("no picture metric {name:?}")))
}

/// The dynamic range of a radiance map's luminance between two percentiles, over positive,
/// finite pixels with no channel at or above `clip_level`: a dict of low, high, ratio, stops,
/// decibels, orders and pixels.
#[pyfunction]
#[pyo3(signature = (radiance, low, high, clip_level))]
fn dynamic_range<'py>(
    py: Python<'py>,
    radiance: &Bound<'py, PyAny>,
    low: f64,
    high: f64,
    clip_level: Option<f32>,
) -> PyResult<Bound<'py, PyDict>> {
    let img = radiance_of(radiance, false, "radiance")?;
    let p = hdrkit::metrics::RangeParams {
        low_pct: low,
        high_pct: high,
        clip_level,
    };
    let r = py
        .detach(|| hdrkit::metrics::dynamic_range(&img, &p))
        .map_err(fail)?;
    let out = PyDict::new(py);
    for (k, v) in [
        ("low", r.low),
        ("high", r.high),
        ("ratio", r.ratio),
        ("stops", r.stops),
        ("decibels", r.decibels),
        ("orders", r.orders),
    ] {
        out.set_item(k, v)?;
    }
    out.set_item("pixels", r.pixels)?;
    Ok(out)
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(metric, m)?)?;
    m.add_function(wrap_pyfunction!(dynamic_range, m)?)?;
    Ok(())
}
