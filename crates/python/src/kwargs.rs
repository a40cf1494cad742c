//! Keyword options laid over the library's option types: each is taken out of the dictionary by
//! name, and whatever is left is refused.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};
use std::str::FromStr;

/// Takes the keyword `key` out of `kw`, parsed as `T` (strings through `FromStr`).
pub(crate) fn take<T: for<'a, 'py> FromPyObject<'a, 'py>>(
    kw: &Bound<'_, PyDict>,
    key: &str,
) -> PyResult<Option<T>> {
    match kw.get_item(key)? {
        None => Ok(None),
        Some(v) if v.is_none() => {
            kw.del_item(key)?;
            Ok(None)
        }
        Some(v) => {
            let t = v
                .extract::<T>()
                .map_err(|_| PyTypeError::new_err(format!("{key}: unexpected value {v}")))?;
            kw.del_item(key)?;
            Ok(Some(t))
        }
    }
}

/// [`take`] for a named choice (a library enum with `FromStr`).
pub(crate) fn take_named<T: FromStr>(kw: &Bound<'_, PyDict>, key: &str) -> PyResult<Option<T>>
where
    T::Err: std::fmt::Display,
{
    take::<String>(kw, key)?
        .map(|s| T::from_str(&s).map_err(|e| PyValueError::new_err(format!("{key}: {e}"))))
        .transpose()
}

/// Refuses keywords nobody took.
pub(crate) fn no_more(kw: &Bound<'_, PyDict>, function: &str) -> PyResult<()> {
    match kw.keys().iter().next() {
        None => Ok(()),
        Some(k) => Err(PyTypeError::new_err(format!(
            "{function}() got an unexpected keyword argument {k}"
        ))),
    }
}
