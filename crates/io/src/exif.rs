//! Exposure settings from EXIF metadata.

use std::io::BufReader;
use std::path::Path;

use exif::{In, Tag, Value};

use crate::error::{no_panic, IoError, Result};

/// The exposure settings recorded in a file's EXIF block; a field is `None` when absent or blank.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExifExposure {
    /// `ExposureTime` in seconds.
    pub exposure_time: Option<f64>,
    /// `FNumber` (the N of f/N).
    pub f_number: Option<f64>,
    /// ISO sensitivity: `PhotographicSensitivity` (ISOSpeedRatings), else `ISOSpeed`.
    pub iso: Option<f64>,
}

/// Reads the exposure settings from the EXIF metadata of a JPEG or TIFF (PNG, HEIF and WebP
/// EXIF are read too).
///
/// A file of such a format without EXIF gives all fields `None`, not an error. A file of another
/// format is [`IoError::Unsupported`]; a broken EXIF block or container is [`IoError::Decode`].
pub fn read_exif(path: &Path) -> Result<ExifExposure> {
    let file = crate::inputs::open(path).map_err(|e| IoError::io(path, e))?;
    let mut reader = BufReader::new(file);
    let parsed = no_panic(path, "EXIF", || {
        Ok(exif::Reader::new().read_from_container(&mut reader))
    })?;
    let ex = match parsed {
        Ok(ex) => ex,
        Err(exif::Error::NotFound(_)) | Err(exif::Error::BlankValue(_)) => {
            return Ok(ExifExposure::default())
        }
        Err(exif::Error::InvalidFormat("Unknown image format")) => {
            return Err(IoError::unsupported(
                path,
                "unsupported container for EXIF (JPEG, TIFF, PNG, HEIF or WebP expected)",
            ))
        }
        Err(exif::Error::Io(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            return Err(IoError::decode(
                path,
                "truncated file while looking for EXIF",
            ))
        }
        Err(exif::Error::Io(e)) => return Err(IoError::io(path, e)),
        Err(e) => return Err(IoError::decode(path, format!("bad EXIF data: {e}"))),
    };
    let num = |tag: Tag| -> Option<f64> {
        let f = ex.get_field(tag, In::PRIMARY)?;
        let v = match &f.value {
            Value::Rational(r) => r.first().filter(|r| r.denom != 0).map(|r| r.to_f64()),
            Value::SRational(r) => r.first().filter(|r| r.denom != 0).map(|r| r.to_f64()),
            Value::Float(v) => v.first().map(|&x| f64::from(x)),
            Value::Double(v) => v.first().copied(),
            _ => f.value.get_uint(0).map(f64::from),
        }?;
        (v.is_finite() && v > 0.0).then_some(v)
    };
    Ok(ExifExposure {
        exposure_time: num(Tag::ExposureTime),
        f_number: num(Tag::FNumber),
        iso: num(Tag::PhotographicSensitivity).or_else(|| num(Tag::ISOSpeed)),
    })
}
