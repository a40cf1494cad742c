//! Exposure settings from EXIF metadata.

use std::io::BufReader;
use std::path::Path;

use exif::{In, Tag, Value};

use crate::error::{no_panic, IoError, Result};

/// The exposure settings recorded in a file's EXIF block; a field is `None` when absent or blank.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExifExposure {
    /// `ExposureTime` in seconds.
    pub exposure_time: Option<f64>,
    /// `FNumber` (the N of f/N).
    pub f_number: Option<f64>,
    /// ISO sensitivity: `PhotographicSensitivity` (ISOSpeedRatings), else `ISOSpeed`.
    pub iso: Option<f64>,
    /// When the shot was taken (`DateTimeOriginal` with `SubSecTimeOriginal`, else `DateTime`),
    /// as seconds since 1970-01-01 00:00 of the camera's clock (EXIF records no time zone).
    pub capture_time_s: Option<f64>,
    /// `Make` and `Model`, "Make Model" (trimmed).
    pub camera: Option<String>,
}

/// Days from 1970-01-01 to the civil date (proleptic Gregorian; H. Hinnant's algorithm).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The civil date of a day count from 1970-01-01 (inverse of [`days_from_civil`]).
fn civil_from_days(z: i64) -> (i64, i64, i64) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// Seconds since 1970 of an EXIF date-time (`"YYYY:MM:DD HH:MM:SS"`) and its optional
/// sub-second digits (`"123"` = 0.123 s); `None` when blank or malformed.
pub fn exif_time_seconds(datetime: &str, subsec: Option<&str>) -> Option<f64> {
    let dt = exif::DateTime::from_ascii(datetime.trim_end_matches('\0').as_bytes()).ok()?;
    let days = days_from_civil(i64::from(dt.year), i64::from(dt.month), i64::from(dt.day));
    let secs = days * 86_400
        + i64::from(dt.hour) * 3600
        + i64::from(dt.minute) * 60
        + i64::from(dt.second);
    let frac = subsec
        .map(|s| s.trim().trim_end_matches('\0'))
        .filter(|s| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()))
        .and_then(|s| format!("0.{s}").parse::<f64>().ok())
        .unwrap_or(0.0);
    Some(secs as f64 + frac)
}

/// The EXIF date-time (`"YYYY:MM:DD HH:MM:SS"`) and sub-second digits (milliseconds, `"123"`)
/// of `seconds` since 1970 (the inverse of [`exif_time_seconds`] to the millisecond).
pub fn exif_time_text(seconds: f64) -> (String, String) {
    let ms = (seconds * 1000.0).round() as i64;
    let (secs, millis) = (ms.div_euclid(1000), ms.rem_euclid(1000));
    let (days, rest) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (y, m, d) = civil_from_days(days);
    (
        format!(
            "{y:04}:{m:02}:{d:02} {:02}:{:02}:{:02}",
            rest / 3600,
            rest / 60 % 60,
            rest % 60
        ),
        format!("{millis:03}"),
    )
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
    let text = |tag: Tag| -> Option<String> {
        let f = ex.get_field(tag, In::PRIMARY)?;
        match &f.value {
            Value::Ascii(v) => v
                .first()
                .map(|b| String::from_utf8_lossy(b).trim().to_string())
                .filter(|s| !s.is_empty()),
            _ => None,
        }
    };
    let capture_time_s = text(Tag::DateTimeOriginal)
        .and_then(|t| exif_time_seconds(&t, text(Tag::SubSecTimeOriginal).as_deref()))
        .or_else(|| {
            text(Tag::DateTime)
                .and_then(|t| exif_time_seconds(&t, text(Tag::SubSecTime).as_deref()))
        });
    let camera = match (text(Tag::Make), text(Tag::Model)) {
        (None, None) => None,
        (make, model) => Some(
            format!("{} {}", make.unwrap_or_default(), model.unwrap_or_default())
                .trim()
                .to_string(),
        ),
    };
    Ok(ExifExposure {
        exposure_time: num(Tag::ExposureTime),
        f_number: num(Tag::FNumber),
        iso: num(Tag::PhotographicSensitivity).or_else(|| num(Tag::ISOSpeed)),
        capture_time_s,
        camera,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exif_times_round_trip() {
        assert_eq!(exif_time_seconds("1970:01:01 00:00:00", None), Some(0.0));
        // 2000-03-01 is day 11 017 (a leap year's February behind it).
        assert_eq!(
            exif_time_seconds("2000:03:01 00:00:01", Some("5")),
            Some(11_017.0 * 86_400.0 + 1.5)
        );
        let t = exif_time_seconds("2026:12:22 10:15:30", Some("250")).unwrap();
        assert_eq!(
            exif_time_text(t),
            ("2026:12:22 10:15:30".into(), "250".into())
        );
        assert_eq!(exif_time_seconds("    :  :     :  :  ", None), None);
        assert_eq!(exif_time_seconds("garbage", None), None);
    }
}
