//! Files: images, exposure lists and response tables, through hdrkit-io.

use numpy::{PyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use std::path::PathBuf;

use crate::convert::{
    bgr, codes_array, codes_of, radiance_array, radiance_of, response_array, response_of,
};
use crate::fail;

/// Reads an image file: codes (uint8/uint16 H×W×C) from PNG/JPEG/integer TIFF, radiance (float32)
/// from .hdr/.exr/.pfm/float TIFF.
#[pyfunction]
#[pyo3(signature = (path, channel_order = "rgb"))]
fn read<'py>(py: Python<'py>, path: PathBuf, channel_order: &str) -> PyResult<Bound<'py, PyAny>> {
    let bgr = bgr(channel_order)?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let radiance_only = matches!(ext.as_str(), "hdr" | "pic" | "rgbe" | "exr" | "pfm");
    if !radiance_only {
        match py.detach(|| hdrkit::io::read_codes(&path)) {
            Ok(c) => return codes_array(py, c, bgr),
            Err(e) if !matches!(ext.as_str(), "tif" | "tiff") => return Err(fail(e)),
            Err(_) => {}
        }
    }
    let r = py
        .detach(|| hdrkit::io::read_radiance(&path))
        .map_err(fail)?;
    Ok(radiance_array(py, r, bgr)?.into_any())
}

/// Writes an array: float32 as radiance (.hdr/.exr/.pfm/.tif), uint8/uint16 as codes (.png/.tif).
#[pyfunction]
#[pyo3(signature = (path, image, channel_order = "rgb", bits = None))]
fn write(
    py: Python<'_>,
    path: PathBuf,
    image: &Bound<'_, PyAny>,
    channel_order: &str,
    bits: Option<u8>,
) -> PyResult<()> {
    let bgr = bgr(channel_order)?;
    if image.extract::<PyReadonlyArrayDyn<'_, f32>>().is_ok() {
        let r = radiance_of(image, bgr, "image")?;
        py.detach(|| hdrkit::io::write_radiance(&path, &r))
            .map_err(fail)
    } else {
        let c = codes_of(image, bits, bgr, "image")?;
        py.detach(|| hdrkit::io::write_codes(&path, &c))
            .map_err(fail)
    }
}

/// An exposure list (`FILE SECONDS` per line, fractions allowed, `#` comments; files relative
/// to the list) as (path, seconds) pairs.
#[pyfunction]
fn read_exposure_list(path: PathBuf) -> PyResult<Vec<(PathBuf, f64)>> {
    hdrkit::io::read_exposure_list(&path).map_err(fail)
}

/// Reads a response CSV (`code,r,g,b` or `code,y`) as a levels × channels float64 array.
#[pyfunction]
#[pyo3(signature = (path, channel_order = "rgb"))]
fn read_response<'py>(
    py: Python<'py>,
    path: PathBuf,
    channel_order: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let r = hdrkit::io::read_response(&path).map_err(fail)?;
    response_array(py, &r, bgr(channel_order)?)
}

/// Writes a levels × channels float64 response as the CLI's CSV, atomically.
#[pyfunction]
#[pyo3(signature = (path, response, channel_order = "rgb"))]
fn write_response(path: PathBuf, response: &Bound<'_, PyAny>, channel_order: &str) -> PyResult<()> {
    let r = response_of(response, bgr(channel_order)?)?;
    hdrkit::io::write_response(&path, &r).map_err(fail)
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(write, m)?)?;
    m.add_function(wrap_pyfunction!(read_exposure_list, m)?)?;
    m.add_function(wrap_pyfunction!(read_response, m)?)?;
    m.add_function(wrap_pyfunction!(write_response, m)?)?;
    Ok(())
}
