//! Polarization cameras: angle planes, Stokes/DoP/AoP, their pictures, single-shot HDR
//! (Algorithm 1) and the expected dynamic-range gain (Table I), as `hdrkit polar` runs them.

use hdrkit::core::{CodeData, CodeImage, Image};
use hdrkit::polar as pol;
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods, PyList, PyTuple};

use crate::convert::{
    bgr, codes_of, describe, plane_array, plane_of, radiance_array, response_of, swap_rb,
};
use crate::fail;
use crate::kwargs::{no_more, take, take_named};

/// A map as an H×W array (one channel) or H×W×C (colour, in the caller's order), without a copy.
fn map_array<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    img: Image<T>,
    bgr: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let (h, w, c) = (img.height(), img.width(), img.channels());
    per_value(py, (h, w, c), img.into_vec(), bgr)
}

/// Values per pixel and channel as an H×W (one channel) or H×W×C array.
fn per_value<'py, T: numpy::Element>(
    py: Python<'py>,
    (h, w, c): (usize, usize, usize),
    mut v: Vec<T>,
    bgr: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if c == 1 {
        return Ok(Array2::from_shape_vec((h, w), v)
            .map_err(fail)?
            .into_pyarray(py)
            .into_any());
    }
    if bgr {
        swap_rb(&mut v, c);
    }
    Ok(Array3::from_shape_vec((h, w, c), v)
        .map_err(fail)?
        .into_pyarray(py)
        .into_any())
}

/// The shot: one mosaic array (with its layout), or a list of four angle images (0°, 45°, 90°,
/// 135°), as the CLI's one-file and four-file forms.
fn shot_of(shot: &Bound<'_, PyAny>, layout: Option<&str>, bits: Option<u8>) -> PyResult<pol::Shot> {
    if shot.is_instance_of::<PyList>() || shot.is_instance_of::<PyTuple>() {
        let images: Vec<Bound<'_, PyAny>> = shot.try_iter()?.collect::<PyResult<_>>()?;
        if images.len() != 4 {
            return Err(PyValueError::new_err(format!(
                "give one mosaic or four per-angle images (0°, 45°, 90°, 135°), not {}",
                images.len()
            )));
        }
        if layout.is_some() {
            return Err(PyTypeError::new_err(
                "layout applies to a mosaic, not to four per-angle images",
            ));
        }
        let planes = images
            .iter()
            .zip(pol::ANGLES_DEG)
            .map(|(a, deg)| codes_of(a, bits, false, &format!("images[{deg}°]")))
            .collect::<PyResult<Vec<CodeImage>>>()?;
        let planes: [CodeImage; 4] = planes
            .try_into()
            .map_err(|_| PyValueError::new_err("four planes"))?;
        return Ok(pol::Shot::Planes(
            pol::AngleCodes::new(planes).map_err(fail)?,
        ));
    }
    let m = codes_of(shot, bits, false, "mosaic")?;
    let layout = match layout {
        Some(s) => pol::MosaicLayout::parse(s)
            .map_err(|e| PyValueError::new_err(format!("layout: {e}")))?,
        None => pol::MosaicLayout::default(),
    };
    Ok(pol::Shot::Mosaic(m, layout))
}

/// Stokes maps as the CLI's `polar stokes` computes them: the shot's linear angle planes
/// (`demosaic`, `colour`), through `response` when given, clipped at the codes' top (or the
/// response's top). Returns the maps (s0, s1, s2, dop, aop — in degrees with `degrees` — and
/// flags), the report JSON and the Eq. 9 range JSON of the pictured (green for colour) maps.
#[pyfunction]
#[pyo3(signature = (shot, layout, bits, degrees, channel_order, options))]
fn polar_stokes<'py>(
    py: Python<'py>,
    shot: &Bound<'py, PyAny>,
    layout: Option<&str>,
    bits: Option<u8>,
    degrees: bool,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(Bound<'py, PyDict>, String, String)> {
    let bgr = bgr(channel_order)?;
    let shot = shot_of(shot, layout, bits)?;
    let demosaic: Option<pol::Demosaic> = take_named(options, "demosaic")?;
    let colour: Option<pol::BayerPattern> = take_named(options, "colour")?;
    let response = take::<Py<PyAny>>(options, "response")?
        .map(|r| response_of(r.bind(py), bgr))
        .transpose()?;
    let luminance = take(options, "luminance")?.unwrap_or(false);
    no_more(options, "stokes")?;
    let options = pol::ShotStokesOptions {
        demosaic: demosaic.unwrap_or_default(),
        colour,
        response,
        luminance,
    };
    let (maps, pictured) = py
        .detach(|| {
            let maps = shot.stokes(&options)?;
            let pictured = maps.pictured()?;
            Ok::<_, pol::PolarError>((maps, pictured))
        })
        .map_err(fail)?;
    let bits = shot.bits();
    let report = serde_json::to_string(&maps.report()).map_err(fail)?;
    let range = pol::unit_range_report(&pictured.dop, &pictured.aop, bits).map_err(fail)?;
    let range = serde_json::to_string(&range).map_err(fail)?;
    let shape = (maps.s0.height(), maps.s0.width(), maps.channels());
    let out = PyDict::new(py);
    let aop = if degrees {
        maps.aop_degrees()
    } else {
        maps.aop
    };
    out.set_item("flags", per_value(py, shape, maps.flags, bgr)?)?;
    for (name, map) in [
        ("s0", maps.s0),
        ("s1", maps.s1),
        ("s2", maps.s2),
        ("dop", maps.dop),
        ("aop", aop),
    ] {
        let a = if map.channels() == 1 {
            plane_array(py, map)?
        } else {
            map_array(py, map, bgr)?
        };
        out.set_item(name, a)?;
    }
    Ok((out, report, range))
}

/// The four angle planes (0°, 45°, 90°, 135°) as codes, as `hdrkit polar split` writes them.
#[pyfunction]
#[pyo3(signature = (shot, layout, bits, options))]
fn polar_split<'py>(
    py: Python<'py>,
    shot: &Bound<'py, PyAny>,
    layout: Option<&str>,
    bits: Option<u8>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let shot = shot_of(shot, layout, bits)?;
    let demosaic: Option<pol::Demosaic> = take_named(options, "demosaic")?;
    let colour: Option<pol::BayerPattern> = take_named(options, "colour")?;
    no_more(options, "split")?;
    let bits = shot.bits();
    let planes = py
        .detach(|| {
            let planes = shot.planes(demosaic.unwrap_or_default(), colour)?;
            planes
                .planes()
                .iter()
                .map(|p| Ok(CodeImage::quantize(p, bits)?))
                .collect::<Result<Vec<_>, pol::PolarError>>()
        })
        .map_err(fail)?;
    planes
        .into_iter()
        .map(|p| {
            let shape = (p.height(), p.width(), p.channels());
            match p.into_data() {
                CodeData::U8(v) => per_value(py, shape, v, false),
                CodeData::U16(v) => per_value(py, shape, v, false),
            }
        })
        .collect()
}

/// Single-shot HDR as `hdrkit polar hdr`: (maps dict, report JSON). The dict holds radiance
/// (H×W×C float32, demosaiced for a colour sensor), the per-unit dop, aop, weight, validity
/// and filled maps, the validity picture, and the pictured polarization (`shown_dop`,
/// `shown_aop`, `flags`: one channel, non-valid units flagged clipped).
#[pyfunction]
#[pyo3(signature = (shot, t0, response, method, layout, bits, channel_order, options))]
#[allow(clippy::too_many_arguments)]
fn polar_hdr<'py>(
    py: Python<'py>,
    shot: &Bound<'py, PyAny>,
    t0: f64,
    response: Option<&Bound<'py, PyAny>>,
    method: Option<&str>,
    layout: Option<&str>,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    let bgr = bgr(channel_order)?;
    let shot = shot_of(shot, layout, bits)?;
    let d = pol::HdrParams::default();
    let method = match method {
        Some(s) => pol::HdrMethod::parse(s).ok_or_else(|| {
            PyValueError::new_err(format!("method: {s:?}: one of eq13, eq16, hybrid"))
        })?,
        None => d.method,
    };
    let colour: Option<pol::BayerPattern> = take_named(options, "colour")?;
    let weighting = match take::<String>(options, "weighting")? {
        Some(s) => Some(pol::Weighting::parse(&s).ok_or_else(|| {
            PyValueError::new_err(format!(
                "weighting: unknown weighting {s:?} (seed, exposure, noise)"
            ))
        })?),
        None => None,
    };
    let params = pol::HdrOptions {
        method: Some(method),
        sigma: take(options, "sigma")?,
        well_exposed: take::<(f64, f64)>(options, "well_exposed")?.map(|(lo, hi)| [lo, hi]),
        weighting,
        full_well: take(options, "full_well")?,
        read_noise: take(options, "read_noise")?,
        no_fill: take(options, "no_fill")?.unwrap_or(false),
        fill_sigma: take(options, "fill_sigma")?,
        fill_min_confidence: take(options, "fill_min_confidence")?,
    };
    no_more(options, "hdr")?;
    let params = params.resolve().map_err(fail)?;
    let response = match response {
        Some(r) => response_of(r, bgr)?,
        None => hdrkit::core::Response::linear(shot.bits(), 1).map_err(fail)?,
    };
    let (done, shown, validity) = py
        .detach(|| {
            let done = pol::single_shot_hdr(&shot, colour, t0, &response, &params)?;
            let shown = pol::hdr_polarization_maps(&done.hdr)?;
            let validity = pol::validity_picture(&done.hdr)?;
            Ok::<_, pol::PolarError>((done, shown, validity))
        })
        .map_err(fail)?;
    let report = serde_json::to_string(&done.hdr.report).map_err(fail)?;
    let r = done.hdr;
    let out = PyDict::new(py);
    out.set_item("radiance", radiance_array(py, done.radiance, bgr)?)?;
    out.set_item("dop", map_array(py, r.dop, bgr)?)?;
    out.set_item("aop", map_array(py, r.aop, bgr)?)?;
    out.set_item("weight", map_array(py, r.weight, bgr)?)?;
    out.set_item("validity", map_array(py, r.validity, false)?)?;
    out.set_item("filled", map_array(py, r.filled, false)?)?;
    let vshape = (validity.height(), validity.width(), 1);
    let vpic = match validity.into_data() {
        CodeData::U8(v) => per_value(py, vshape, v, false)?,
        CodeData::U16(v) => per_value(py, vshape, v, false)?,
    };
    out.set_item("validity_picture", vpic)?;
    let shape = (shown.dop.height(), shown.dop.width(), 1);
    out.set_item("flags", per_value(py, shape, shown.flags, false)?)?;
    out.set_item("shown_dop", map_array(py, shown.dop, false)?)?;
    out.set_item("shown_aop", map_array(py, shown.aop, false)?)?;
    Ok((out, report))
}

/// The flags of an H×W map (uint8, the Stokes maps' or a reconstruction's).
fn flags_of(a: &Bound<'_, PyAny>) -> PyResult<Vec<u8>> {
    let arr = a.extract::<PyReadonlyArrayDyn<'_, u8>>().map_err(|_| {
        PyTypeError::new_err(format!(
            "flags: expected a uint8 numpy array, got {}",
            describe(a)
        ))
    })?;
    if !arr.is_c_contiguous() {
        return Err(PyValueError::new_err(
            "flags: the array is not C-contiguous (pass numpy.ascontiguousarray(a))",
        ));
    }
    Ok(arr.as_slice()?.to_vec())
}

/// An RGB picture as an H×W×3 uint8 array.
fn picture_array(py: Python<'_>, pic: hdrkit::viz::RgbImage) -> PyResult<Bound<'_, PyAny>> {
    let (w, h) = (pic.width() as usize, pic.height() as usize);
    Ok(Array3::from_shape_vec((h, w, 3), pic.into_raw())
        .map_err(fail)?
        .into_pyarray(py)
        .into_any())
}

/// An RGB colour option (three 0..255 values).
fn take_rgb(options: &Bound<'_, PyDict>, key: &str) -> PyResult<Option<[u8; 3]>> {
    Ok(take::<(u8, u8, u8)>(options, key)?.map(|(r, g, b)| [r, g, b]))
}

/// The DoP picture (`hdrkit_viz::dop_picture`): H×W×3 uint8, as the CLI's `--dop x.png`.
#[pyfunction]
#[pyo3(signature = (dop, flags, options))]
fn dop_picture<'py>(
    py: Python<'py>,
    dop: &Bound<'py, PyAny>,
    flags: &Bound<'py, PyAny>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyAny>> {
    let dop = plane_of::<f32>(dop, "dop", "map")?;
    let flags = flags_of(flags)?;
    let d = hdrkit::viz::DopPictureOptions::default();
    let o = hdrkit::viz::DopPictureOptions {
        colour_map: take_named(options, "colour_map")?.or(d.colour_map),
        max_dop: take(options, "max_dop")?.unwrap_or(d.max_dop),
        dark: take_rgb(options, "dark")?.unwrap_or(d.dark),
        clipped: take_rgb(options, "clipped")?.or(d.clipped),
    };
    no_more(options, "dop_picture")?;
    let pic = py
        .detach(|| hdrkit::viz::dop_picture(&dop, &flags, &o))
        .map_err(fail)?;
    picture_array(py, pic)
}

/// The AoP picture (`hdrkit_viz::aop_picture`: hue = angle, weighted by DoP): H×W×3 uint8, as
/// the CLI's `--aop x.png`.
#[pyfunction]
#[pyo3(signature = (aop, dop, flags, options))]
fn aop_picture<'py>(
    py: Python<'py>,
    aop: &Bound<'py, PyAny>,
    dop: &Bound<'py, PyAny>,
    flags: &Bound<'py, PyAny>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyAny>> {
    let aop = plane_of::<f32>(aop, "aop", "map")?;
    let dop = plane_of::<f32>(dop, "dop", "map")?;
    let flags = flags_of(flags)?;
    let d = hdrkit::viz::AopPictureOptions::default();
    let weight = take_named(options, "weight")?.unwrap_or(d.weight);
    let o = hdrkit::viz::AopPictureOptions {
        weight,
        max_dop: take(options, "max_dop")?.unwrap_or(d.max_dop),
        dark: take_rgb(options, "dark")?.unwrap_or(d.dark),
        clipped: take_rgb(options, "clipped")?.or(d.clipped),
    };
    no_more(options, "aop_picture")?;
    let pic = py
        .detach(|| hdrkit::viz::aop_picture(&aop, &dop, &flags, &o))
        .map_err(fail)?;
    picture_array(py, pic)
}

/// Table I / Eq. 9 as `hdrkit polar dr-table --json`: (bits, base dB, rows JSON).
#[pyfunction]
#[pyo3(signature = (dop, bits))]
fn polar_dr_table(dop: Option<Vec<f64>>, bits: Option<u8>) -> PyResult<(u8, f64, String)> {
    let bits = bits.unwrap_or(pol::TABLE_I_BITS);
    let dops = dop.unwrap_or_else(|| pol::TABLE_I_DOPS.to_vec());
    let rows = pol::expected_gain_table(&dops, bits).map_err(fail)?;
    Ok((
        bits,
        pol::base_dynamic_range_db(bits),
        serde_json::to_string(&rows).map_err(fail)?,
    ))
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(polar_stokes, m)?)?;
    m.add_function(wrap_pyfunction!(polar_split, m)?)?;
    m.add_function(wrap_pyfunction!(polar_hdr, m)?)?;
    m.add_function(wrap_pyfunction!(dop_picture, m)?)?;
    m.add_function(wrap_pyfunction!(aop_picture, m)?)?;
    m.add_function(wrap_pyfunction!(polar_dr_table, m)?)?;
    Ok(())
}
