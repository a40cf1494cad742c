//! Polarization cameras.

use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};

use crate::convert::{codes_of, plane_array};
use crate::fail;

/// Stokes maps of a one-channel polarization mosaic at super-pixel resolution: a dict of
/// H/2×W/2 float32 s0, s1, s2, dop, aop (radians, [0, π)), uint8 flags, and the report JSON.
#[pyfunction]
#[pyo3(signature = (mosaic, layout, bits))]
fn polar_stokes<'py>(
    py: Python<'py>,
    mosaic: &Bound<'py, PyAny>,
    layout: Option<&str>,
    bits: Option<u8>,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    let m = codes_of(mosaic, bits, false, "mosaic")?;
    let layout = match layout {
        Some(s) => hdrkit::polar::MosaicLayout::parse(s)
            .map_err(|e| PyValueError::new_err(format!("layout: {e}")))?,
        None => hdrkit::polar::MosaicLayout::default(),
    };
    let maps = py
        .detach(|| {
            let planes = hdrkit::polar::split_superpixel(&m, &layout)?;
            hdrkit::polar::stokes_codes(&planes, None, &hdrkit::polar::StokesParams::default())
        })
        .map_err(fail)?;
    let report = serde_json::to_string(&maps.report()).map_err(fail)?;
    let (h, w) = (maps.s0.height(), maps.s0.width());
    let out = PyDict::new(py);
    out.set_item(
        "flags",
        Array2::from_shape_vec((h, w), maps.flags)
            .map_err(fail)?
            .into_pyarray(py),
    )?;
    for (name, map) in [
        ("s0", maps.s0),
        ("s1", maps.s1),
        ("s2", maps.s2),
        ("dop", maps.dop),
        ("aop", maps.aop),
    ] {
        out.set_item(name, plane_array(py, map)?)?;
    }
    Ok((out, report))
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(polar_stokes, m)?)?;
    Ok(())
}
