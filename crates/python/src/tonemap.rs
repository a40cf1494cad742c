//! Tone mapping and CLAHE.

use hdrkit::core::{CodeData, CodeImage};
use hdrkit::tonemap::{OperatorKind, ToneOptions};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::str::FromStr;

use crate::convert::{bgr, codes_array, codes_of, radiance_of};
use crate::fail;
use crate::kwargs::{no_more, take};

/// Tone maps radiance to codes: (uint8/uint16 H×W×C picture, report JSON).
#[pyfunction]
#[pyo3(signature = (radiance, operator, depth, channel_order, options))]
fn tonemap<'py>(
    py: Python<'py>,
    radiance: &Bound<'py, PyAny>,
    operator: &str,
    depth: u8,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(Bound<'py, PyAny>, String)> {
    let bgr = bgr(channel_order)?;
    let img = radiance_of(radiance, bgr, "radiance")?;
    let kind = OperatorKind::from_str(operator)
        .map_err(|e| PyValueError::new_err(format!("operator: {e}")))?;
    let o = ToneOptions {
        key: take(options, "key")?,
        auto_key: take(options, "auto_key")?.unwrap_or(false),
        white: take(options, "white")?,
        auto_white: take(options, "auto_white")?.unwrap_or(false),
        phi: take(options, "phi")?,
        epsilon: take(options, "epsilon")?,
        intensity: take(options, "intensity")?,
        light_adapt: take(options, "light_adapt")?,
        color_adapt: take(options, "color_adapt")?,
        contrast: take(options, "contrast")?,
        equalize: take(options, "equalize")?.unwrap_or(false),
        bias: take(options, "bias")?,
        saturation: take(options, "saturation")?,
        clip_low: take(options, "clip_low")?,
        clip_high: take(options, "clip_high")?,
        clip_limit: take(options, "clip_limit")?,
        tiles: take(options, "tiles")?,
        ev: take(options, "ev")?,
        auto_exposure: take(options, "auto_exposure")?.unwrap_or(false),
        opencv: take(options, "opencv")?.unwrap_or(false),
        gamma: take(options, "gamma")?,
    };
    no_more(options, "tonemap")?;
    let (op, display) = o.resolve(kind).map_err(fail)?;
    let mapped = py
        .detach(|| hdrkit::tonemap::tonemap(&img, &op, display))
        .map_err(fail)?;
    let picture = mapped.encode(depth).map_err(fail)?;
    let report = serde_json::to_string(&mapped.report).map_err(fail)?;
    Ok((codes_array(py, picture, bgr)?, report))
}

/// Contrast-limited adaptive histogram equalisation of a one-channel uint8/uint16 image, as
/// OpenCV's createCLAHE (same histograms, clipping and interpolation).
#[pyfunction]
#[pyo3(signature = (image, clip_limit, tiles))]
fn clahe<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    clip_limit: Option<f64>,
    tiles: Option<(usize, usize)>,
) -> PyResult<Bound<'py, PyAny>> {
    let img = codes_of(image, None, false, "image")?;
    if img.channels() != 1 {
        return Err(PyValueError::new_err(format!(
            "image: CLAHE equalises one channel, this image has {}",
            img.channels()
        )));
    }
    let d = hdrkit::tonemap::ClaheParams::default();
    let p = hdrkit::tonemap::ClaheParams {
        clip_limit: clip_limit.unwrap_or(d.clip_limit),
        tiles: tiles.unwrap_or(d.tiles),
    };
    let (w, h) = (img.width(), img.height());
    let out = py
        .detach(|| match img.data() {
            CodeData::U8(v) => hdrkit::tonemap::clahe_u8(v, w, h, &p).map(CodeData::U8),
            CodeData::U16(v) => hdrkit::tonemap::clahe_u16(v, w, h, &p).map(CodeData::U16),
        })
        .map_err(fail)?;
    let out = CodeImage::new(w, h, 1, img.bits(), out).map_err(fail)?;
    codes_array(py, out, false)
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(tonemap, m)?)?;
    m.add_function(wrap_pyfunction!(clahe, m)?)?;
    Ok(())
}
