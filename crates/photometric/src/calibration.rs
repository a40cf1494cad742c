//! The calibration file: what `hdrkit photometric calibrate` writes and `hdrkit merge` /
//! `hdrkit photometric decode` apply to produce cd/m².
//!
//! JSON, one object:
//!
//! ```json
//! { "format": "hdrkit-photometric-calibration", "version": 1,
//!   "created": "2026-12-16T16:31:00Z", "encoding": "log10", "bits": 10, "channels": 1,
//!   "kind": "response" | "fit",
//!   "scale": 812.5,                    // cd/m² per unit of relative radiance ("response")
//!   "response": [[...2^bits values...]], // f⁻¹ per channel, f⁻¹(mid) = 1 ("response", optional)
//!   "fit": { "model": "log", "a": 83.5, "b": 343.0, "g": 1.0 },       // ("fit")
//!   "luminance_range": [5.3, 8796.0],  // the measured range the calibration covers, cd/m²
//!   "patches": 5, "mean_relative_error": 0.06, "notes": ["..."] }
//! ```
//!
//! A **response** calibration maps a merged radiance map (relative, from `response` or the
//! encoding's own decoding) to cd/m² by multiplying by `scale`; a **fit** calibration maps one
//! frame's codes (decoded for linear encodings) to cd/m² through the inverted fit, flagging
//! values outside `luminance_range` as extrapolated.

use crate::encoding::{Encoding, Validity};
use crate::error::{PhotometricError, Result};
use crate::fit::{Fit, Model};
use hdrkit_core::{CodeImage, Radiance, Response};
use std::path::Path;

/// Smallest accepted [`Calibration::scale`], cd/m² per unit of relative radiance.
pub const MIN_SCALE: f64 = 1e-20;
/// Largest accepted [`Calibration::scale`]: relative radiance up to 1e18 then stays within f32.
pub const MAX_SCALE: f64 = 1e20;

/// The `format` string of a calibration file.
pub const FORMAT: &str = "hdrkit-photometric-calibration";

/// Which kind of mapping a calibration holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Relative radiance × scale.
    Response,
    /// An inverted parametric fit of code vs luminance.
    Fit,
}

/// A fitted model's parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitParams {
    /// The model.
    pub model: Model,
    /// Slope.
    pub a: f64,
    /// Offset.
    pub b: f64,
    /// Exponent (1 except for gamma).
    pub g: f64,
}

/// A photometric calibration (see the module documentation for the file layout).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Calibration {
    /// Always [`FORMAT`].
    pub format: String,
    /// File version, 1.
    pub version: u32,
    /// UTC time of creation, ISO 8601.
    pub created: String,
    /// The sensor encoding's name ([`Encoding::parse`]).
    pub encoding: String,
    /// Bit depth of the codes.
    pub bits: u8,
    /// Channels of the response (1 for a fit).
    pub channels: usize,
    /// The kind of mapping.
    pub kind: Kind,
    /// cd/m² per unit of relative radiance (1 for a fit).
    pub scale: f64,
    /// The inverse response per channel (response kind; absent: the encoding's decoding).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response: Option<Vec<Vec<f64>>>,
    /// The fit (fit kind).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitParams>,
    /// Measured luminance range the calibration covers, cd/m².
    pub luminance_range: [f64; 2],
    /// Patches (or points) it was made from.
    pub patches: usize,
    /// Their mean relative error inside the range.
    pub mean_relative_error: f64,
    /// Free-form remarks (how it was made, warnings).
    #[serde(default)]
    pub notes: Vec<String>,
}

/// What applying a calibration to codes found.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ApplyReport {
    /// Values that could not be converted (invalid code, no inverse): 0 in the output.
    pub invalid: usize,
    /// Saturated codes (converted, a lower bound).
    pub saturated: usize,
    /// Values below the calibrated luminance range (extrapolated).
    pub extrapolated_below: usize,
    /// Values above the calibrated luminance range (extrapolated).
    pub extrapolated_above: usize,
}

impl ApplyReport {
    /// A warning line when any value was extrapolated or invalid.
    pub fn warning(&self, range: [f64; 2]) -> Option<String> {
        let n = self.extrapolated_below + self.extrapolated_above;
        (n > 0 || self.invalid > 0).then(|| {
            format!(
                "{} values below and {} above the calibrated range {}..{} cd/m² are extrapolated; {} values are invalid (0)",
                self.extrapolated_below, self.extrapolated_above, range[0], range[1], self.invalid
            )
        })
    }
}

impl Calibration {
    /// A response calibration.
    pub fn from_response(
        encoding: &Encoding,
        response: Option<&Response>,
        scale: f64,
        range: (f64, f64),
        patches: usize,
        mean_relative_error: f64,
    ) -> Calibration {
        Calibration {
            format: FORMAT.into(),
            version: 1,
            created: utc_now(),
            encoding: encoding.name(),
            bits: response.map_or(encoding.bits(), |r| r.bits()),
            channels: response.map_or(1, |r| r.channels()),
            kind: Kind::Response,
            scale,
            response: response.map(|r| r.tables().to_vec()),
            fit: None,
            luminance_range: [range.0, range.1],
            patches,
            mean_relative_error,
            notes: vec![],
        }
    }

    /// A fit calibration.
    pub fn from_fit(encoding: &Encoding, fit: &Fit) -> Calibration {
        Calibration {
            format: FORMAT.into(),
            version: 1,
            created: utc_now(),
            encoding: encoding.name(),
            bits: encoding.bits(),
            channels: 1,
            kind: Kind::Fit,
            scale: 1.0,
            response: None,
            fit: Some(FitParams {
                model: fit.model,
                a: fit.a,
                b: fit.b,
                g: fit.g,
            }),
            luminance_range: [fit.luminance_range.0, fit.luminance_range.1],
            patches: fit.points,
            mean_relative_error: fit.mean_relative_error,
            notes: vec![],
        }
    }

    /// Checks the invariants a file must satisfy (format, finite positive scale and range, a
    /// parsable encoding, response tables of `2^bits` values, a fit for the fit kind).
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(PhotometricError::Parameter(m));
        if self.format != FORMAT {
            return bad(format!("format is '{}', expected '{FORMAT}'", self.format));
        }
        if self.version != 1 {
            return bad(format!("version {} is not supported (1 is)", self.version));
        }
        let encoding = Encoding::parse(&self.encoding)?;
        if !(1..=16).contains(&self.bits) {
            return bad(format!("bits {} is outside 1..=16", self.bits));
        }
        if self.bits != encoding.bits() {
            return bad(format!(
                "bits {} disagrees with the {}-bit encoding '{}'",
                self.bits,
                encoding.bits(),
                self.encoding
            ));
        }
        if !matches!(self.channels, 1 | 3) {
            return bad(format!("channels {} is not 1 or 3", self.channels));
        }
        // cd/m² per relative unit: beyond this range a radiance map overflows or underflows f32.
        if !(self.scale.is_finite() && (MIN_SCALE..=MAX_SCALE).contains(&self.scale)) {
            return bad(format!(
                "scale {} is outside {MIN_SCALE:e}..={MAX_SCALE:e} cd/m² per unit",
                self.scale
            ));
        }
        if !(self.mean_relative_error.is_finite() && self.mean_relative_error >= 0.0) {
            return bad(format!(
                "mean_relative_error {} is not a finite non-negative number",
                self.mean_relative_error
            ));
        }
        let [lo, hi] = self.luminance_range;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
            return bad(format!(
                "luminance range {lo}..{hi} is not a positive interval"
            ));
        }
        if let Some(t) = &self.response {
            if t.len() != self.channels {
                return bad(format!(
                    "{} response tables for {} channels",
                    t.len(),
                    self.channels
                ));
            }
            Response::new(self.bits, t.clone())?.check_increasing()?;
        }
        match (self.kind, &self.fit) {
            (Kind::Fit, None) => return bad("a fit calibration without a 'fit'".into()),
            (Kind::Fit, Some(f))
                if !(f.a.is_finite()
                    && f.a != 0.0
                    && f.b.is_finite()
                    && f.g.is_finite()
                    && f.g > 0.0) =>
            {
                return bad(format!(
                    "fit parameters a {} b {} g {} are unusable",
                    f.a, f.b, f.g
                ))
            }
            _ => {}
        }
        Ok(())
    }

    /// The encoding.
    pub fn encoding(&self) -> Result<Encoding> {
        Encoding::parse(&self.encoding)
    }

    /// The response it holds, if any.
    pub fn response(&self) -> Result<Option<Response>> {
        Ok(match &self.response {
            Some(t) => Some(Response::new(self.bits, t.clone())?),
            None => None,
        })
    }

    /// The fit as a [`Fit`] (fit kind).
    pub fn fitted(&self) -> Option<Fit> {
        self.fit.map(|f| Fit {
            model: f.model,
            a: f.a,
            b: f.b,
            g: f.g,
            luminance_range: (self.luminance_range[0], self.luminance_range[1]),
            points: self.patches,
            rms_code: 0.0,
            mean_relative_error: self.mean_relative_error,
            max_relative_error: 0.0,
        })
    }

    /// Writes the file atomically (temporary file, then rename).
    pub fn write(&self, path: &Path) -> Result<()> {
        self.validate()?;
        let text = serde_json::to_string_pretty(self).map_err(|e| PhotometricError::File {
            path: path.into(),
            msg: format!("cannot serialise: {e}"),
        })?;
        hdrkit_io::write_atomic_bytes(path, text.as_bytes())?;
        Ok(())
    }

    /// Reads and validates a file; errors name it.
    pub fn read(path: &Path) -> Result<Calibration> {
        let file = |msg: String| PhotometricError::File {
            path: path.into(),
            msg,
        };
        let text = hdrkit_io::inputs::read_to_string(path).map_err(|e| file(e.to_string()))?;
        let c: Calibration = serde_json::from_str(&text)
            .map_err(|e| file(format!("not a photometric calibration file: {e}")))?;
        c.validate().map_err(|e| file(e.to_string()))?;
        Ok(c)
    }

    /// Scales the variance of a relative radiance map to (cd/m²)², as [`Calibration::apply_radiance`]
    /// scales its values: by the scale squared.
    pub fn apply_variance(&self, variance: &mut Radiance) -> Result<()> {
        if self.kind != Kind::Response {
            return Err(PhotometricError::Parameter(
                "a fit calibration converts a frame's codes, not a radiance map's variance".into(),
            ));
        }
        let s2 = (self.scale * self.scale) as f32;
        variance.data_mut().iter_mut().for_each(|x| *x *= s2);
        Ok(())
    }

    /// Scales a relative radiance map to cd/m² (response kind) and counts values outside the
    /// calibrated range.
    pub fn apply_radiance(&self, radiance: &mut Radiance) -> Result<ApplyReport> {
        if self.kind != Kind::Response {
            return Err(PhotometricError::Parameter(
                "a fit calibration converts a frame's codes, not a radiance map; use `hdrkit photometric decode --calibration`".into(),
            ));
        }
        let mut rep = ApplyReport::default();
        let [lo, hi] = self.luminance_range;
        let s = self.scale as f32;
        for v in radiance.data_mut() {
            *v *= s;
            let l = f64::from(*v);
            if l > 0.0 && l < lo {
                rep.extrapolated_below += 1;
            } else if l > hi {
                rep.extrapolated_above += 1;
            }
        }
        Ok(rep)
    }

    /// Converts one frame's codes to cd/m² captured at relative exposure `exposure` (the one used
    /// at calibration time is 1): a fit inverts its model on the (decoded) codes; a response
    /// calibration maps codes through its response (or the encoding), divides by the exposure
    /// and scales. Invalid codes give 0 and are counted.
    pub fn apply_codes(&self, codes: &CodeImage, exposure: f64) -> Result<(Radiance, ApplyReport)> {
        if !(exposure.is_finite() && exposure > 0.0) {
            return Err(PhotometricError::Parameter(format!(
                "exposure {exposure} is not a positive finite number"
            )));
        }
        let enc = self.encoding()?;
        enc.check_codes(codes.data())?;
        let response = self.response()?;
        if let Some(r) = &response {
            if r.bits() != codes.bits() {
                return Err(PhotometricError::Parameter(format!(
                    "the calibration's response is {}-bit, the codes are {}-bit",
                    r.bits(),
                    codes.bits()
                )));
            }
            // One table for every channel, or at least one per channel: fewer has no table for
            // some channel (a 2-channel response on RGB codes indexed past its tables).
            if r.channels() != 1 && r.channels() < codes.channels() {
                return Err(PhotometricError::Parameter(format!(
                    "the calibration's response has {} channels, the codes have {} (one table \
                     for all channels or one per channel is needed)",
                    r.channels(),
                    codes.channels()
                )));
            }
        }
        let fit = self.fitted();
        let [lo, hi] = self.luminance_range;
        let mut rep = ApplyReport::default();
        let n = codes.data().len();
        let ch = codes.channels();
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let z = u32::from(codes.data().get(i));
            let (v, state) = enc.decode(z);
            if state == Validity::BelowRange {
                rep.invalid += 1;
                out.push(0.0);
                continue;
            }
            if state == Validity::Saturated {
                rep.saturated += 1;
            }
            let l = match (&fit, &response) {
                (Some(f), _) => f.luminance(v).map(|l| l / exposure),
                (None, Some(r)) => {
                    let t = r.channel(if r.channels() == 1 { 0 } else { i % ch });
                    Some(t[z as usize] * self.scale / exposure)
                }
                (None, None) => Some(v * self.scale / exposure),
            };
            match l {
                Some(l) if l.is_finite() && l >= 0.0 => {
                    if l < lo * (1.0 - 1e-9) {
                        rep.extrapolated_below += 1;
                    } else if l > hi * (1.0 + 1e-9) {
                        rep.extrapolated_above += 1;
                    }
                    out.push(l as f32);
                }
                _ => {
                    rep.invalid += 1;
                    out.push(0.0);
                }
            }
        }
        Ok((
            Radiance::from_vec(codes.width(), codes.height(), ch, out)?,
            rep,
        ))
    }
}

/// The current UTC time as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    utc_string(secs)
}

/// Seconds since 1970 as an ISO 8601 UTC time (proleptic Gregorian calendar).
pub fn utc_string(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Days → civil date (H. Hinnant's algorithm, in eras of 400 years).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_are_civil() {
        assert_eq!(utc_string(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_string(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(utc_string(1_797_430_261), "2026-12-16T14:11:01Z");
    }

    #[test]
    fn a_variance_scales_so_the_relative_error_is_kept() {
        let enc = Encoding::parse("linear16").unwrap();
        let c = Calibration::from_response(&enc, None, 4.0, (1e-3, 1e6), 3, 0.0);
        let mut x = Radiance::from_vec(1, 1, 1, vec![2.0]).unwrap();
        let mut var = Radiance::from_vec(1, 1, 1, vec![0.25]).unwrap();
        c.apply_radiance(&mut x).unwrap();
        c.apply_variance(&mut var).unwrap();
        assert_eq!((x.data()[0], var.data()[0]), (8.0, 4.0));
        assert_eq!(var.data()[0].sqrt() / x.data()[0], 0.25);
        let points = [(10.0, 1.0), (20.0, 2.0)].map(|(c, l)| crate::fit::Point {
            code: c,
            luminance: l,
        });
        let fit = crate::fit::fit(Model::Linear, &points).unwrap();
        let fitted = Calibration::from_fit(&enc, &fit);
        assert!(fitted.apply_variance(&mut var).is_err());
    }

    #[test]
    fn files_round_trip_and_bad_ones_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let enc = Encoding::parse("log10").unwrap();
        let fit = crate::fit::fit(
            Model::Log,
            &[(404.0, 5.3), (497.0, 70.9), (673.0, 8796.0)].map(|(c, l)| crate::fit::Point {
                code: c,
                luminance: l,
            }),
        )
        .unwrap();
        let c = Calibration::from_fit(&enc, &fit);
        let p = dir.path().join("cal.json");
        c.write(&p).unwrap();
        let back = Calibration::read(&p).unwrap();
        assert_eq!(
            (back.kind, back.encoding.as_str(), back.bits),
            (c.kind, "log10", 10)
        );
        // Every number comes back with its bits (serde_json's float_roundtrip).
        assert_eq!(back.fit, c.fit);
        assert_eq!(back, c);
        let img =
            CodeImage::new(3, 1, 1, 10, hdrkit_core::CodeData::U16(vec![100, 497, 900])).unwrap();
        let (l, rep) = c.apply_codes(&img, 1.0).unwrap();
        assert_eq!(rep.invalid, 1);
        assert_eq!(rep.extrapolated_above, 1);
        assert!((f64::from(l.data()[1]) / 70.9 - 1.0).abs() < 0.2);
        std::fs::write(&p, "{\"format\": \"x\"}").unwrap();
        assert!(Calibration::read(&p)
            .unwrap_err()
            .to_string()
            .contains("cal.json"));
    }

    #[test]
    fn a_response_without_a_table_per_channel_is_refused_not_indexed_past() {
        // Found by the fuzz harness (crates/fuzz/regressions/calibration): a 2-channel
        // response applied to RGB codes indexed a third table that does not exist. Files with
        // 2 channels are now refused by `validate`; a calibration built in code still must not
        // index past its tables.
        let enc = Encoding::parse("linear:4").unwrap();
        let r = Response::linear(4, 2).unwrap();
        let c = Calibration::from_response(&enc, Some(&r), 2.0, (1.0, 10.0), 3, 0.1);
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("channels 2"), "{e}");
        let rgb = CodeImage::new(
            2,
            1,
            3,
            4,
            hdrkit_core::CodeData::U8(vec![0, 5, 9, 15, 1, 2]),
        )
        .unwrap();
        let e = c.apply_codes(&rgb, 1.0).unwrap_err().to_string();
        assert!(
            e.contains("2 channels") && e.contains("codes have 3"),
            "{e}"
        );
        // One table for all channels, or one per channel, still apply (grey codes use the
        // first table, as before).
        let grey = CodeImage::new(2, 1, 1, 4, hdrkit_core::CodeData::U8(vec![0, 15])).unwrap();
        assert!(c.apply_codes(&grey, 1.0).is_ok());
        let one = Calibration::from_response(
            &enc,
            Some(&Response::linear(4, 1).unwrap()),
            2.0,
            (1.0, 10.0),
            3,
            0.1,
        );
        assert!(one.apply_codes(&rgb, 1.0).is_ok() && one.apply_codes(&grey, 1.0).is_ok());
        let three = Calibration::from_response(
            &enc,
            Some(&Response::linear(4, 3).unwrap()),
            2.0,
            (1.0, 10.0),
            3,
            0.1,
        );
        assert!(three.apply_codes(&rgb, 1.0).is_ok() && three.apply_codes(&grey, 1.0).is_ok());
    }
}
