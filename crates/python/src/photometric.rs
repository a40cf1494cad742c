//! Photometric calibration: parametric fits of codes to luminance, the absolute calibration
//! protocol on measured patches, sensor decoding to linear values or cd/m², and the calibration
//! file, as `hdrkit photometric fit|calibrate|decode` run them.

use hdrkit::core::{CodeImage, Radiance, Response};
use hdrkit::photometric as ph;
use ph::calibration::Calibration;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};
use serde_json::json;
use std::collections::HashMap;
use std::path::Path;

use crate::convert::{bgr, codes_of, radiance_array, radiance_of, response_of, stack_of};
use crate::fail;

/// A named choice parsed by the library, refused as a ValueError naming the keyword.
fn parse<T>(what: &str, s: &str, f: impl Fn(&str) -> ph::Result<T>) -> PyResult<T> {
    f(s).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

/// The encoding named `s` (`Encoding::parse`).
fn encoding_of(s: &str) -> PyResult<ph::Encoding> {
    parse("encoding", s, ph::Encoding::parse)
}

/// The model named `s`.
fn model_of(s: &str) -> PyResult<ph::Model> {
    s.parse::<ph::Model>()
        .map_err(|e| PyValueError::new_err(format!("model: {e}")))
}

/// A calibration from its JSON text, validated as a file is.
fn calibration_from(text: &str) -> PyResult<Calibration> {
    let c: Calibration = serde_json::from_str(text)
        .map_err(|e| crate::HdrkitError::new_err(format!("not a photometric calibration: {e}")))?;
    c.validate().map_err(fail)?;
    Ok(c)
}

/// A calibration as the JSON text of its file (what `Calibration::write` writes).
fn calibration_text(c: &Calibration) -> PyResult<String> {
    c.validate().map_err(fail)?;
    serde_json::to_string_pretty(c).map_err(fail)
}

/// Points from a CSV file (`code,luminance`) or the same table's text.
fn points_of(path: Option<&str>, csv: Option<&str>) -> PyResult<Vec<ph::Point>> {
    match (path, csv) {
        (Some(p), _) => ph::read_points(Path::new(p)).map_err(fail),
        (None, Some(t)) => ph::fit::parse_points(t, Path::new("points")).map_err(fail),
        (None, None) => Err(PyValueError::new_err("points: none given")),
    }
}

/// `hdrkit photometric fit`: (the fit as the CLI's JSON, the calibration file's JSON text).
#[pyfunction]
#[pyo3(signature = (points_path, points_csv, model, encoding))]
fn photometric_fit(
    py: Python<'_>,
    points_path: Option<&str>,
    points_csv: Option<&str>,
    model: &str,
    encoding: Option<&str>,
) -> PyResult<(String, String)> {
    let model = model_of(model)?;
    let encoding = match encoding {
        Some(e) => encoding_of(e)?,
        None => model.default_encoding(),
    };
    let points = points_of(points_path, points_csv)?;
    let f = py
        .detach(|| ph::fit(model, &points))
        .map_err(|e| match points_path {
            Some(p) => crate::HdrkitError::new_err(format!("{p}: {e}")),
            None => fail(e),
        })?;
    let predictions = f.check(&points);
    let mut cal = Calibration::from_fit(&encoding, &f);
    cal.notes.push(match points_path {
        Some(p) => format!("{} fitted to {} points of {p}", model.formula(), f.points),
        None => format!("{} fitted to {} points", model.formula(), f.points),
    });
    // The fit's own fields, with the formula and the predictions beside them (as the CLI's).
    let mut report = serde_json::to_value(&f).map_err(fail)?;
    report["formula"] = json!(model.formula());
    report["predictions"] = json!(predictions);
    Ok((report.to_string(), calibration_text(&cal)?))
}

/// Images by condition (`""`: every condition without its own), from a dict of arrays.
fn by_condition<T>(
    d: &Bound<'_, PyDict>,
    mut f: impl FnMut(&str, &Bound<'_, PyAny>) -> PyResult<T>,
) -> PyResult<HashMap<String, T>> {
    d.iter()
        .map(|(k, v)| {
            let c: String = k.extract()?;
            let t = f(&c, &v)?;
            Ok((c, t))
        })
        .collect()
}

/// Mean value of every patch in its condition's image (the condition's own, else `""`'s).
fn measure(
    patches: &[ph::PatchBox],
    images: &HashMap<String, (Radiance, Option<Vec<bool>>)>,
) -> PyResult<Vec<Option<f64>>> {
    ph::patch_values(patches, |c| {
        images
            .get(c)
            .or_else(|| images.get(""))
            .map(|(r, v)| (r, v.as_deref()))
    })
    .map_err(fail)
}

/// `hdrkit photometric calibrate`: the absolute calibration protocol on measured patches, from
/// radiance maps, frames of raw codes (with an encoding) or an exposure stack (Robertson
/// recovery unless a response is given, then Robertson's merge). Returns (calibration JSON text,
/// the error summary JSON, the scale or None).
#[pyfunction]
#[pyo3(signature = (patches_path, patches_csv, radiance, codes, images, times, encoding, model, response, range, bits, channel_order))]
#[allow(clippy::too_many_arguments)]
fn photometric_calibrate(
    py: Python<'_>,
    patches_path: Option<&str>,
    patches_csv: Option<&str>,
    radiance: Option<&Bound<'_, PyDict>>,
    codes: Option<&Bound<'_, PyDict>>,
    images: Option<&Bound<'_, PyAny>>,
    times: Option<Vec<f64>>,
    encoding: Option<&str>,
    model: Option<&str>,
    response: Option<&Bound<'_, PyAny>>,
    range: Option<(f64, f64)>,
    bits: Option<u8>,
    channel_order: &str,
) -> PyResult<(String, String, Option<f64>)> {
    let bgr = bgr(channel_order)?;
    let stack_given = images.is_some() || times.is_some();
    let modes =
        usize::from(radiance.is_some()) + usize::from(codes.is_some()) + usize::from(stack_given);
    if modes != 1 {
        return Err(PyValueError::new_err(
            "give exactly one input: radiance=, codes= (with encoding=), or an exposure stack (images= with times=)",
        ));
    }
    let model = model.map(model_of).transpose()?;
    if model.is_some() && codes.is_none() {
        return Err(PyValueError::new_err("model fits codes: it needs codes="));
    }
    let patches = match (patches_path, patches_csv) {
        (Some(p), _) => ph::read_patches(Path::new(p)).map_err(fail)?,
        (None, Some(t)) => ph::absolute::parse_patches(t, Path::new("patches")).map_err(fail)?,
        (None, None) => return Err(PyValueError::new_err("patches: none given")),
    };
    let mut encoding = encoding.map(encoding_of).transpose()?;
    let mut notes = Vec::new();
    let mut resp: Option<Response> = None;
    let (values, camera) = if let Some(d) = radiance {
        let maps = by_condition(d, |c, a| {
            Ok((radiance_of(a, bgr, &format!("radiance[{c:?}]"))?, None))
        })?;
        notes.push("scale for radiance maps".to_string());
        resp = response.map(|r| response_of(r, bgr)).transpose()?;
        let values = measure(&patches, &maps)?;
        (values.clone(), vec![None; values.len()])
    } else if let Some(d) = codes {
        let enc = encoding.ok_or_else(|| PyValueError::new_err("codes= needs encoding="))?;
        let frames: HashMap<String, CodeImage> =
            by_condition(d, |c, a| codes_of(a, bits, bgr, &format!("codes[{c:?}]")))?;
        let decoded = py
            .detach(|| {
                frames
                    .iter()
                    .map(|(c, img)| {
                        let d = enc.decode_image(img).map_err(|e| {
                            format!(
                                "codes[{c:?}]: codes do not fit the {} encoding: {e}",
                                enc.name()
                            )
                        })?;
                        Ok((c.clone(), (d.values, Some(d.valid))))
                    })
                    .collect::<Result<HashMap<_, _>, String>>()
            })
            .map_err(crate::HdrkitError::new_err)?;
        // The camera output per patch (for the table) is the mean decoded word, as the CLI's.
        let values = measure(&patches, &decoded)?;
        (values.clone(), values)
    } else {
        let (images, times) = match (images, times) {
            (Some(i), Some(t)) => (i, t),
            _ => {
                return Err(PyValueError::new_err(
                    "an exposure stack needs images= and times=",
                ))
            }
        };
        let stack = stack_of(images, times, bits, bgr)?;
        let enc = encoding.unwrap_or(ph::Encoding::Linear { bits: stack.bits() });
        encoding = Some(enc);
        let r = match response {
            Some(r) => response_of(r, bgr)?,
            None => py
                .detach(|| {
                    hdrkit::calibrate::calibrate_with(
                        &stack,
                        &hdrkit::calibrate::CalibrateOptions {
                            method: hdrkit::calibrate::MethodKind::Robertson,
                            ..Default::default()
                        },
                        &hdrkit::core::no_progress,
                    )
                })
                .map_err(fail)?
                .calibration()
                .response
                .clone(),
        };
        let (rad, _) = py
            .detach(|| {
                hdrkit::merge::merge_robertson(
                    &stack,
                    &r,
                    &hdrkit::merge::RobertsonMergeParams::default(),
                    &hdrkit::core::no_progress,
                )
            })
            .map_err(fail)?;
        notes.push(format!("Robertson merge of {} exposures", stack.len()));
        resp = Some(r);
        let maps = HashMap::from([(String::new(), (rad, None))]);
        let values = measure(&patches, &maps)?;
        (values.clone(), vec![None; values.len()])
    };
    let enc = encoding.unwrap_or(ph::Encoding::Linear { bits: 16 });
    let done = py
        .detach(|| {
            ph::calibrate_patches(
                &patches,
                &values,
                &camera,
                &enc,
                resp.as_ref(),
                &ph::PatchOptions { model, range },
            )
        })
        .map_err(|e| match patches_path {
            Some(p) => crate::HdrkitError::new_err(format!("{p}: {e}")),
            None => fail(e),
        })?;
    let mut cal = done.calibration;
    if let Some(p) = patches_path {
        notes.push(format!("patches from {p}"));
    }
    notes.append(&mut cal.notes);
    cal.notes = notes;
    let summary = serde_json::to_string(&done.errors).map_err(fail)?;
    Ok((calibration_text(&cal)?, summary, done.scale))
}

/// `hdrkit photometric decode`: raw sensor words to linear values, or to cd/m² with a
/// calibration (JSON text, or a file); (values H×W×C float32, report JSON).
#[pyfunction]
#[pyo3(signature = (codes, encoding, calibration_json, calibration_path, exposure, bits, channel_order))]
#[allow(clippy::too_many_arguments)]
fn photometric_decode<'py>(
    py: Python<'py>,
    codes: &Bound<'py, PyAny>,
    encoding: Option<&str>,
    calibration_json: Option<&str>,
    calibration_path: Option<&str>,
    exposure: Option<&str>,
    bits: Option<u8>,
    channel_order: &str,
) -> PyResult<(Bound<'py, PyAny>, String, f64)> {
    let bgr = bgr(channel_order)?;
    let img = codes_of(codes, bits, bgr, "codes")?;
    let exposure = match exposure {
        Some(spec) => parse("exposure", spec, ph::Exposure::parse)?,
        None => ph::Exposure::default(),
    }
    .relative()
    .map_err(fail)?;
    let cal = match (calibration_json, calibration_path) {
        (Some(t), _) => Some(calibration_from(t)?),
        (None, Some(p)) => Some(Calibration::read(Path::new(p)).map_err(fail)?),
        (None, None) => None,
    };
    let (out, report) = match cal {
        Some(cal) => {
            let own = cal.encoding().map_err(fail)?;
            if let Some(e) = encoding {
                let enc = encoding_of(e)?;
                if own != enc {
                    return Err(crate::HdrkitError::new_err(format!(
                        "the calibration is for the {} encoding, not {}",
                        cal.encoding,
                        enc.name()
                    )));
                }
            }
            let (l, rep) = py
                .detach(|| cal.apply_codes(&img, exposure))
                .map_err(fail)?;
            (l, serde_json::to_string(&rep).map_err(fail)?)
        }
        None => {
            let enc = encoding_of(encoding.ok_or_else(|| {
                PyValueError::new_err("decode needs encoding= (or a calibration)")
            })?)?;
            let d = py
                .detach(|| enc.decode_image(&img))
                .map_err(|e| {
                    crate::HdrkitError::new_err(format!(
                        "codes do not fit the {} encoding: {e}",
                        enc.name()
                    ))
                })?
                .at_unit_exposure(exposure);
            (
                d.values,
                json!({ "below_range": d.below_range, "saturated": d.saturated }).to_string(),
            )
        }
    };
    Ok((radiance_array(py, out, bgr)?.into_any(), report, exposure))
}

/// A calibration file read and validated: its JSON text.
#[pyfunction]
fn photometric_read_calibration(path: &str) -> PyResult<String> {
    let c = Calibration::read(Path::new(path)).map_err(fail)?;
    serde_json::to_string(&c).map_err(fail)
}

/// A calibration's JSON text as its file holds it (validated; the bytes `save` writes).
#[pyfunction]
fn photometric_calibration_text(json: &str) -> PyResult<String> {
    calibration_text(&calibration_from(json)?)
}

/// Writes a calibration (JSON text) as its file, atomically.
#[pyfunction]
fn photometric_write_calibration(json: &str, path: &str) -> PyResult<()> {
    calibration_from(json)?.write(Path::new(path)).map_err(fail)
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(photometric_fit, m)?)?;
    m.add_function(wrap_pyfunction!(photometric_calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(photometric_decode, m)?)?;
    m.add_function(wrap_pyfunction!(photometric_read_calibration, m)?)?;
    m.add_function(wrap_pyfunction!(photometric_calibration_text, m)?)?;
    m.add_function(wrap_pyfunction!(photometric_write_calibration, m)?)?;
    Ok(())
}
