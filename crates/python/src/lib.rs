//! The native half of the `hdrkit` Python package: translations between numpy arrays and the
//! library's types, and one call into each stage with the GIL released.
//!
//! Options arrive as keyword dictionaries and are laid over the library's option types here (an
//! unknown keyword is a `TypeError`, a value the library refuses an `HdrkitError` with its
//! message); the Python half (`python/hdrkit`) gives the functions their signatures, docstrings
//! and result objects. Reports cross as JSON text of the library's serde reports.
#![forbid(unsafe_code)]

mod align;
mod calibrate;
mod convert;
mod evaluate;
mod io;
mod kwargs;
mod merge;
mod metrics;
mod photometric;
mod polar;
mod simulate;
mod stereo;
mod tonemap;

use pyo3::exceptions::PyException;
use pyo3::prelude::*;

pyo3::create_exception!(
    _hdrkit,
    HdrkitError,
    PyException,
    "An error hdrkit reports: the message names the input and the problem."
);

/// An error of the library as an [`HdrkitError`] with its message.
fn fail(e: impl std::fmt::Display) -> PyErr {
    HdrkitError::new_err(e.to_string())
}

/// The native module (`hdrkit._hdrkit`).
#[pymodule]
fn _hdrkit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("HdrkitError", m.py().get_type::<HdrkitError>())?;
    io::register(m)?;
    calibrate::register(m)?;
    merge::register(m)?;
    tonemap::register(m)?;
    metrics::register(m)?;
    polar::register(m)?;
    photometric::register(m)?;
    simulate::register(m)?;
    stereo::register(m)?;
    align::register(m)?;
    evaluate::register(m)?;
    Ok(())
}
