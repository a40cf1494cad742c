//! The fields of the small CSV tables of measurements (patches, points), read by
//! [`hdrkit_io::csv::table`] (a fixed header, comma-separated fields, `#` comments and blank lines
//! skipped): errors that name the file and line.

use crate::error::{PhotometricError, Result};
use std::path::Path;

/// An error at line `line` of `path`.
pub(crate) fn line_error(path: &Path, line: usize, msg: String) -> PhotometricError {
    hdrkit_io::csv::CsvError::Line {
        path: path.into(),
        line,
        msg,
    }
    .into()
}

/// A finite number, or an error naming the field.
pub(crate) fn number(path: &Path, line: usize, s: &str, what: &str) -> Result<f64> {
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| line_error(path, line, format!("{what} '{s}' is not a finite number")))
}

/// A luminance-meter reading: finite and positive.
pub(crate) fn luminance(path: &Path, line: usize, s: &str) -> Result<f64> {
    let l = number(path, line, s, "luminance")?;
    if l <= 0.0 {
        return Err(line_error(
            path,
            line,
            format!("luminance {l} cd/m² is not positive (a luminance-meter reading must be > 0)"),
        ));
    }
    Ok(l)
}
