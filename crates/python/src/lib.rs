//! The native half of the `hdrkit` Python package: translations between numpy arrays and the
//! library's types, and one call into each stage with the GIL released.
//!
//! Options arrive as keyword dictionaries and are laid over the library's option types here (an
//! unknown keyword is a `TypeError`, a value the library refuses an `HdrkitError` with its
//! message); the Python half (`python/hdrkit`) gives the functions their signatures, docstrings
//! and result objects. Reports cross as JSON text of the library's serde reports.
#![forbid(unsafe_code)]

use hdrkit::calibrate::{calibrate_with, CalibrateOptions};
use hdrkit::core::{CodeData, CodeImage, ExposureStack, Frame, Radiance, Response};
use hdrkit::merge::{MergeOptions, UncertaintyKind};
use hdrkit::tonemap::{OperatorKind, ToneOptions};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};
use std::path::PathBuf;
use std::str::FromStr;

pyo3::create_exception!(
    _hdrkit,
    HdrkitError,
    PyException,
    "An error hdrkit reports: the message names the input and the problem."
);

fn fail(e: impl std::fmt::Display) -> PyErr {
    HdrkitError::new_err(e.to_string())
}

/// An array's layout as (height, width, channels), refusing what is not an image.
fn image_shape(shape: &[usize], contiguous: bool, what: &str) -> PyResult<(usize, usize, usize)> {
    let (h, w, c) = match *shape {
        [h, w] => (h, w, 1),
        [h, w, c] => (h, w, c),
        _ => {
            return Err(PyValueError::new_err(format!(
                "{what}: expected an H×W or H×W×C array, got {} dimensions",
                shape.len()
            )))
        }
    };
    if !contiguous {
        return Err(PyValueError::new_err(format!(
            "{what}: the array is not C-contiguous (pass numpy.ascontiguousarray(a))"
        )));
    }
    Ok((h, w, c))
}

/// Swaps the first and third channel of every pixel (RGB ↔ BGR) of a 3-channel buffer.
fn swap_rb<T>(data: &mut [T], channels: usize) {
    if channels == 3 {
        data.chunks_exact_mut(3).for_each(|p| p.swap(0, 2));
    }
}

/// An image array's values, copied in the library's RGB order, with its (height, width,
/// channels).
fn owned<T: numpy::Element + Copy>(
    arr: &PyReadonlyArrayDyn<'_, T>,
    bgr: bool,
    what: &str,
) -> PyResult<(Vec<T>, (usize, usize, usize))> {
    let shape = image_shape(arr.shape(), arr.is_c_contiguous(), what)?;
    let mut data = arr.as_slice()?.to_vec();
    if bgr {
        swap_rb(&mut data, shape.2);
    }
    Ok((data, shape))
}

/// A numpy image of codes (uint8, or uint16 of `bits` bits) as a [`CodeImage`].
fn codes_of(a: &Bound<'_, PyAny>, bits: Option<u8>, bgr: bool, what: &str) -> PyResult<CodeImage> {
    let (data, (h, w, c), default_bits) = if let Ok(arr) = a.extract::<PyReadonlyArrayDyn<'_, u8>>()
    {
        let (v, shape) = owned(&arr, bgr, what)?;
        (CodeData::U8(v), shape, 8)
    } else if let Ok(arr) = a.extract::<PyReadonlyArrayDyn<'_, u16>>() {
        let (v, shape) = owned(&arr, bgr, what)?;
        (CodeData::U16(v), shape, 16)
    } else {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected a uint8 or uint16 numpy array, got {}",
            describe(a)
        )));
    };
    CodeImage::new(w, h, c, bits.unwrap_or(default_bits), data)
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

/// A numpy float32 image as [`Radiance`].
fn radiance_of(a: &Bound<'_, PyAny>, bgr: bool, what: &str) -> PyResult<Radiance> {
    let arr = a.extract::<PyReadonlyArrayDyn<'_, f32>>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{what}: expected a float32 numpy array, got {} (use a.astype(numpy.float32))",
            describe(a)
        ))
    })?;
    let (data, (h, w, c)) = owned(&arr, bgr, what)?;
    Radiance::from_vec(w, h, c, data).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

/// What an argument is, for a TypeError: its numpy dtype, or its Python type.
fn describe(a: &Bound<'_, PyAny>) -> String {
    match a.getattr("dtype") {
        Ok(d) => format!("an array of {d}"),
        Err(_) => format!("a {}", a.get_type()),
    }
}

/// Values in the library's RGB order as an H×W×C array in the caller's order, without a copy.
fn array3<T: numpy::Element>(
    py: Python<'_>,
    (h, w, c): (usize, usize, usize),
    mut v: Vec<T>,
    bgr: bool,
) -> PyResult<Bound<'_, PyArray3<T>>> {
    if bgr {
        swap_rb(&mut v, c);
    }
    Ok(Array3::from_shape_vec((h, w, c), v)
        .map_err(fail)?
        .into_pyarray(py))
}

/// Radiance as an H×W×C float32 array, without a copy.
fn radiance_array(py: Python<'_>, r: Radiance, bgr: bool) -> PyResult<Bound<'_, PyArray3<f32>>> {
    let shape = (r.height(), r.width(), r.channels());
    array3(py, shape, r.into_vec(), bgr)
}

/// Codes as an H×W×C uint8 or uint16 array, without a copy.
fn codes_array(py: Python<'_>, img: CodeImage, bgr: bool) -> PyResult<Bound<'_, PyAny>> {
    let shape = (img.height(), img.width(), img.channels());
    Ok(match img.into_data() {
        CodeData::U8(v) => array3(py, shape, v, bgr)?.into_any(),
        CodeData::U16(v) => array3(py, shape, v, bgr)?.into_any(),
    })
}

/// The library's channel of column `c` of an array in the caller's order.
fn column(c: usize, channels: usize, bgr: bool) -> usize {
    if bgr && channels == 3 {
        2 - c
    } else {
        c
    }
}

/// A response as a levels × channels float64 array (f⁻¹, as in the CSV), columns in the
/// caller's channel order.
fn response_array<'py>(
    py: Python<'py>,
    r: &Response,
    bgr: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (levels, channels) = (r.levels(), r.channels());
    let a = Array2::from_shape_fn((levels, channels), |(z, c)| {
        r.channel(column(c, channels, bgr))[z]
    });
    Ok(a.into_pyarray(py))
}

/// A levels × channels float64 array (columns in the caller's channel order) as a response.
fn response_of(a: &Bound<'_, PyAny>, bgr: bool) -> PyResult<Response> {
    let arr = a.extract::<PyReadonlyArrayDyn<'_, f64>>().map_err(|_| {
        PyTypeError::new_err(format!(
            "response: expected a float64 levels × channels array, got {}",
            describe(a)
        ))
    })?;
    let (levels, channels) = match *arr.shape() {
        [l, c] => (l, c),
        [l] => (l, 1),
        _ => {
            return Err(PyValueError::new_err(
                "response: expected a levels × channels array",
            ))
        }
    };
    if !levels.is_power_of_two() || levels < 2 {
        return Err(PyValueError::new_err(format!(
            "response: {levels} levels is not a power of two (2^bits rows, one per code)"
        )));
    }
    let view = arr.as_array();
    let tables = (0..channels)
        .map(|c| {
            let col = column(c, channels, bgr);
            (0..levels).map(|z| view[[z, col].as_slice()]).collect()
        })
        .collect();
    Response::new(levels.trailing_zeros() as u8, tables)
        .map_err(|e| PyValueError::new_err(format!("response: {e}")))
}

/// The stack of `images` (uint8/uint16 arrays) at `times`.
fn stack_of(
    images: &Bound<'_, PyAny>,
    times: Vec<f64>,
    bits: Option<u8>,
    bgr: bool,
) -> PyResult<ExposureStack> {
    let images: Vec<Bound<'_, PyAny>> = images.try_iter()?.collect::<PyResult<_>>()?;
    if images.len() != times.len() {
        return Err(PyValueError::new_err(format!(
            "{} images with {} exposure times",
            images.len(),
            times.len()
        )));
    }
    let frames = images
        .iter()
        .zip(times)
        .enumerate()
        .map(|(i, (a, time))| {
            let name = format!("images[{i}]");
            Ok(Frame {
                image: codes_of(a, bits, bgr, &name)?,
                time,
                name,
            })
        })
        .collect::<PyResult<Vec<_>>>()?;
    ExposureStack::new(frames).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Takes the keyword `key` out of `kw`, parsed as `T` (strings through `FromStr`).
fn take<T: for<'a, 'py> FromPyObject<'a, 'py>>(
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
fn take_named<T: FromStr>(kw: &Bound<'_, PyDict>, key: &str) -> PyResult<Option<T>>
where
    T::Err: std::fmt::Display,
{
    take::<String>(kw, key)?
        .map(|s| T::from_str(&s).map_err(|e| PyValueError::new_err(format!("{key}: {e}"))))
        .transpose()
}

/// Refuses keywords nobody took.
fn no_more(kw: &Bound<'_, PyDict>, function: &str) -> PyResult<()> {
    match kw.keys().iter().next() {
        None => Ok(()),
        Some(k) => Err(PyTypeError::new_err(format!(
            "{function}() got an unexpected keyword argument {k}"
        ))),
    }
}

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

fn bgr(order: &str) -> PyResult<bool> {
    match order {
        "rgb" => Ok(false),
        "bgr" => Ok(true),
        o => Err(PyValueError::new_err(format!(
            "channel_order: {o:?} is neither \"rgb\" nor \"bgr\""
        ))),
    }
}

/// Recovers the inverse response: (levels × channels float64 f⁻¹, method name, report JSON).
#[pyfunction]
#[pyo3(signature = (images, times, method, bits, channel_order, options))]
fn calibrate<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    times: Vec<f64>,
    method: &str,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, String, String)> {
    let bgr = bgr(channel_order)?;
    let stack = stack_of(images, times, bits, bgr)?;
    let opts = calibrate_options(method, options)?;
    let done = py
        .detach(|| calibrate_with(&stack, &opts, &hdrkit::core::no_progress))
        .map_err(fail)?;
    let cal = done.calibration();
    let report = serde_json::json!({
        "method": done.method().name(),
        "method_report": cal.report,
        "repairs": cal.repairs.iter().map(|r| r.to_string()).collect::<Vec<_>>(),
        "auto": done.auto().map(|a| serde_json::json!({
            "chosen_settings": a.method.label(),
            "candidates": a.scores,
            "held_out_frames": a.folds,
        })),
    });
    Ok((
        response_array(py, &cal.response, bgr)?,
        done.method().name().to_string(),
        report.to_string(),
    ))
}

fn calibrate_options(method: &str, kw: &Bound<'_, PyDict>) -> PyResult<CalibrateOptions> {
    let o = CalibrateOptions {
        method: method
            .parse()
            .map_err(|e| PyValueError::new_err(format!("method: {e}")))?,
        samples: take(kw, "samples")?,
        lambda: take(kw, "lambda_")?,
        sampling: take_named(kw, "sampling")?,
        patch_radius: take(kw, "patch_radius")?,
        percentile_step: take(kw, "percentile_step")?,
        quantiles: take(kw, "quantiles")?,
        exclude_fill: take::<(u16, u16, u16)>(kw, "exclude_fill")?.map(|(r, g, b)| [r, g, b]),
        seed: take(kw, "seed")?,
        weight: take_named(kw, "weight")?,
        max_order: take(kw, "max_order")?,
        order: take(kw, "order")?,
        refine_ratios: take(kw, "refine_ratios")?.unwrap_or(false),
        max_iter: take(kw, "max_iter")?,
        opencv_robertson: take(kw, "opencv_robertson")?.unwrap_or(false),
    };
    no_more(kw, "calibrate")?;
    Ok(o)
}

/// Merges a stack: (radiance H×W×C float32, relative error or None, report JSON).
#[pyfunction]
#[pyo3(signature = (images, times, response, method, bits, channel_order, options))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn merge<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    times: Vec<f64>,
    response: Option<&Bound<'py, PyAny>>,
    method: &str,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(
    Bound<'py, PyArray3<f32>>,
    Option<Bound<'py, PyArray3<f32>>>,
    String,
)> {
    let bgr = bgr(channel_order)?;
    let stack = stack_of(images, times, bits, bgr)?;
    let opts = MergeOptions {
        method: method
            .parse()
            .map_err(|e| PyValueError::new_err(format!("method: {e}")))?,
        weight: take_named(options, "weight")?,
        shared_weight: take(options, "shared_weight")?.unwrap_or(false),
    };
    no_more(options, "merge")?;
    let method = opts.resolve().map_err(fail)?;
    // Without a response, the stack calibrates itself with the library's default method.
    let response = match response {
        Some(r) => response_of(r, bgr)?,
        None => py
            .detach(|| {
                calibrate_with(
                    &stack,
                    &CalibrateOptions::default(),
                    &hdrkit::core::no_progress,
                )
            })
            .map_err(fail)?
            .calibration()
            .response
            .clone(),
    };
    let response = response
        .resample(stack.bits())
        .and_then(|r| r.with_channels(stack.channels()))
        .map_err(fail)?;
    let merged = py
        .detach(|| {
            hdrkit::merge::merge(&stack, &response, &method, None, &hdrkit::core::no_progress)
        })
        .map_err(fail)?;
    let report = serde_json::to_string(&merged.report).map_err(fail)?;
    let uncertainty = merged.uncertainty(UncertaintyKind::Relative);
    Ok((
        radiance_array(py, merged.radiance, bgr)?,
        uncertainty
            .map(|u| radiance_array(py, u, bgr))
            .transpose()?,
        report,
    ))
}

/// Tone maps radiance to codes: (uint8/uint16 H×W×C picture, report JSON).
#[pyfunction]
#[pyo3(signature = (radiance, operator, depth, channel_order, options))]
fn tonemap<'py>(
    py: Python<'py>,
    radiance: &Bound<'py, PyAny>,
    operator: &str,
    depth: u8,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(Bound<'py, PyAny>, String)> {
    let bgr = bgr(channel_order)?;
    let img = radiance_of(radiance, bgr, "radiance")?;
    let kind = OperatorKind::from_str(operator)
        .map_err(|e| PyValueError::new_err(format!("operator: {e}")))?;
    let o = ToneOptions {
        key: take(options, "key")?,
        auto_key: take(options, "auto_key")?.unwrap_or(false),
        white: take(options, "white")?,
        auto_white: take(options, "auto_white")?.unwrap_or(false),
        phi: take(options, "phi")?,
        epsilon: take(options, "epsilon")?,
        intensity: take(options, "intensity")?,
        light_adapt: take(options, "light_adapt")?,
        color_adapt: take(options, "color_adapt")?,
        contrast: take(options, "contrast")?,
        equalize: take(options, "equalize")?.unwrap_or(false),
        bias: take(options, "bias")?,
        saturation: take(options, "saturation")?,
        clip_low: take(options, "clip_low")?,
        clip_high: take(options, "clip_high")?,
        clip_limit: take(options, "clip_limit")?,
        tiles: take(options, "tiles")?,
        ev: take(options, "ev")?,
        auto_exposure: take(options, "auto_exposure")?.unwrap_or(false),
        opencv: take(options, "opencv")?.unwrap_or(false),
        gamma: take(options, "gamma")?,
    };
    no_more(options, "tonemap")?;
    let (op, display) = o.resolve(kind).map_err(fail)?;
    let mapped = py
        .detach(|| hdrkit::tonemap::tonemap(&img, &op, display))
        .map_err(fail)?;
    let picture = mapped.encode(depth).map_err(fail)?;
    let report = serde_json::to_string(&mapped.report).map_err(fail)?;
    Ok((codes_array(py, picture, bgr)?, report))
}

/// Exposure fusion (Mertens et al.): display-referred float32 H×W×C, not clipped.
#[pyfunction]
#[pyo3(signature = (images, opencv, bits, channel_order, options))]
fn fuse_mertens<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    opencv: bool,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let bgr = bgr(channel_order)?;
    let images: Vec<Bound<'_, PyAny>> = images.try_iter()?.collect::<PyResult<_>>()?;
    let frames = images
        .iter()
        .enumerate()
        .map(|(i, a)| codes_of(a, bits, bgr, &format!("images[{i}]")))
        .collect::<PyResult<Vec<_>>>()?;
    let base = if opencv {
        hdrkit::merge::MertensParams::opencv()
    } else {
        hdrkit::merge::MertensParams::default()
    };
    let p = hdrkit::merge::MertensParams {
        contrast: take(options, "contrast")?.unwrap_or(base.contrast),
        saturation: take(options, "saturation")?.unwrap_or(base.saturation),
        exposure: take(options, "exposure")?.unwrap_or(base.exposure),
        sigma: take(options, "sigma")?.unwrap_or(base.sigma),
        levels: take(options, "levels")?.or(base.levels),
        ..base
    };
    no_more(options, "fuse_mertens")?;
    let fused = py
        .detach(|| hdrkit::merge::fuse_mertens_images(&frames, &p, &hdrkit::core::no_progress))
        .map_err(fail)?;
    radiance_array(py, fused, bgr)
}

/// Contrast-limited adaptive histogram equalisation of a one-channel uint8/uint16 image, as
/// OpenCV's createCLAHE (same histograms, clipping and interpolation).
#[pyfunction]
#[pyo3(signature = (image, clip_limit, tiles))]
fn clahe<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    clip_limit: Option<f64>,
    tiles: Option<(usize, usize)>,
) -> PyResult<Bound<'py, PyAny>> {
    let img = codes_of(image, None, false, "image")?;
    if img.channels() != 1 {
        return Err(PyValueError::new_err(format!(
            "image: CLAHE equalises one channel, this image has {}",
            img.channels()
        )));
    }
    let d = hdrkit::tonemap::ClaheParams::default();
    let p = hdrkit::tonemap::ClaheParams {
        clip_limit: clip_limit.unwrap_or(d.clip_limit),
        tiles: tiles.unwrap_or(d.tiles),
    };
    let (w, h) = (img.width(), img.height());
    let out = py
        .detach(|| match img.data() {
            CodeData::U8(v) => hdrkit::tonemap::clahe_u8(v, w, h, &p).map(CodeData::U8),
            CodeData::U16(v) => hdrkit::tonemap::clahe_u16(v, w, h, &p).map(CodeData::U16),
        })
        .map_err(fail)?;
    let out = CodeImage::new(w, h, 1, img.bits(), out).map_err(fail)?;
    codes_array(py, out, false)
}

/// An image of any dtype hdrkit takes as values (codes as their numbers, float32 as stored) and
/// the peak its dtype implies (255, 65535, or 1 for float32).
fn values_of(a: &Bound<'_, PyAny>, what: &str) -> PyResult<(Radiance, f64)> {
    if a.extract::<PyReadonlyArrayDyn<'_, f32>>().is_ok() {
        return Ok((radiance_of(a, false, what)?, 1.0));
    }
    let c = codes_of(a, None, false, what)?;
    let peak = f64::from((1u32 << c.bits()) - 1);
    Ok((c.values(), peak))
}

/// The reference and test images of a metric, with the peak (given, or the reference's dtype's).
fn metric_pair(
    reference: &Bound<'_, PyAny>,
    test: &Bound<'_, PyAny>,
    peak: Option<f64>,
) -> PyResult<(Radiance, Radiance, f64)> {
    let (r, implied) = values_of(reference, "reference")?;
    let (t, _) = values_of(test, "test")?;
    Ok((r, t, peak.unwrap_or(implied)))
}

/// A picture metric of two images: `psnr` (dB), `ssim` (mean SSIM, Gaussian window σ 1.5) or
/// `ms_ssim` (five scales), with `peak` (the data range; default: the reference dtype's maximum,
/// 1 for float32).
#[pyfunction]
#[pyo3(signature = (name, reference, test, peak = None))]
fn metric(
    py: Python<'_>,
    name: &str,
    reference: &Bound<'_, PyAny>,
    test: &Bound<'_, PyAny>,
    peak: Option<f64>,
) -> PyResult<f64> {
    use hdrkit::metrics::{MsSsimParams, SsimParams};
    let (r, t, peak) = metric_pair(reference, test, peak)?;
    let ssim = SsimParams {
        data_range: peak,
        ..Default::default()
    };
    py.detach(|| match name {
        "psnr" => hdrkit::metrics::psnr(&r, &t, peak).map(Some),
        "ssim" => hdrkit::metrics::ssim(&r, &t, &ssim).map(|s| Some(s.mean)),
        "ms_ssim" => {
            let p = MsSsimParams {
                ssim,
                ..Default::default()
            };
            hdrkit::metrics::ms_ssim(&r, &t, &p).map(|s| Some(s.value))
        }
        _ => Ok(None),
    })
    .map_err(fail)?
    .ok_or_else(|| PyValueError::new_err(format!("no picture metric {name:?}")))
}

/// The dynamic range of a radiance map's luminance between two percentiles, over positive,
/// finite pixels with no channel at or above `clip_level`: a dict of low, high, ratio, stops,
/// decibels, orders and pixels.
#[pyfunction]
#[pyo3(signature = (radiance, low, high, clip_level))]
fn dynamic_range<'py>(
    py: Python<'py>,
    radiance: &Bound<'py, PyAny>,
    low: f64,
    high: f64,
    clip_level: Option<f32>,
) -> PyResult<Bound<'py, PyDict>> {
    let img = radiance_of(radiance, false, "radiance")?;
    let p = hdrkit::metrics::RangeParams {
        low_pct: low,
        high_pct: high,
        clip_level,
    };
    let r = py
        .detach(|| hdrkit::metrics::dynamic_range(&img, &p))
        .map_err(fail)?;
    let out = PyDict::new(py);
    for (k, v) in [
        ("low", r.low),
        ("high", r.high),
        ("ratio", r.ratio),
        ("stops", r.stops),
        ("decibels", r.decibels),
        ("orders", r.orders),
    ] {
        out.set_item(k, v)?;
    }
    out.set_item("pixels", r.pixels)?;
    Ok(out)
}

/// One plane as an H×W float32 array, without a copy.
fn plane_array(py: Python<'_>, r: Radiance) -> PyResult<Bound<'_, PyAny>> {
    let (h, w) = (r.height(), r.width());
    let a = Array2::from_shape_vec((h, w), r.into_vec()).map_err(fail)?;
    Ok(a.into_pyarray(py).into_any())
}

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

/// The virtual camera: a scene (or the given radiance) through a response curve, shot and read
/// noise and quantisation at exposure times (given, or chosen to cover the scene): the frames,
/// their times, the true radiance and the camera's true inverse response.
#[pyfunction]
#[pyo3(signature = (radiance, options))]
#[allow(clippy::type_complexity)]
fn simulate<'py>(
    py: Python<'py>,
    radiance: Option<&Bound<'py, PyAny>>,
    options: &Bound<'py, PyDict>,
) -> PyResult<(
    Vec<Bound<'py, PyAny>>,
    Vec<f64>,
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray2<f64>>,
)> {
    use hdrkit::simulate::{auto_times, Bracketing, Camera, Curve, RenderSize, Scene};
    let scene: Option<Scene> = take_named(options, "scene")?;
    let (width, height, channels) = (
        take::<usize>(options, "width")?,
        take::<usize>(options, "height")?,
        take::<usize>(options, "channels")?,
    );
    let times: Option<Vec<f64>> = take(options, "times")?;
    let frames: Option<usize> = take(options, "frames")?;
    let d = Camera::default();
    let camera = Camera {
        curve: match take::<String>(options, "curve")? {
            Some(s) => {
                Curve::parse(&s).map_err(|e| PyValueError::new_err(format!("curve: {e}")))?
            }
            None => d.curve.clone(),
        },
        bits: take(options, "bits")?.unwrap_or(d.bits),
        full_well_electrons: take(options, "full_well")?.unwrap_or(d.full_well_electrons),
        read_noise_electrons: take(options, "read_noise")?.unwrap_or(d.read_noise_electrons),
        shot_noise: take(options, "shot_noise")?.unwrap_or(d.shot_noise),
        seed: take(options, "seed")?.unwrap_or(d.seed),
        ..d
    };
    no_more(options, "simulate")?;
    camera.validate().map_err(fail)?;
    if frames.is_some() && times.is_some() {
        return Err(PyValueError::new_err(
            "frames does not apply with times (the times say how many)",
        ));
    }
    let radiance = match radiance {
        Some(r) => {
            if scene.is_some() || width.is_some() || height.is_some() || channels.is_some() {
                return Err(PyValueError::new_err(
                    "scene, width, height and channels do not apply to a given radiance map",
                ));
            }
            radiance_of(r, false, "radiance")?
        }
        None => {
            let size = RenderSize::default();
            let (w, h, c) = (
                width.unwrap_or(size.width),
                height.unwrap_or(size.height),
                channels.unwrap_or(size.channels),
            );
            py.detach(|| scene.unwrap_or_default().render(w, h, c))
                .map_err(fail)?
        }
    };
    let n = frames.unwrap_or(hdrkit::simulate::DEFAULT_EXPOSURES);
    let (codes, times, response) = py
        .detach(|| {
            let times = match times {
                Some(t) => t,
                None => auto_times(&radiance, n, &camera, &Bracketing::default())?,
            };
            let codes = camera.render_stack(&radiance, &times)?;
            let response = camera.inverse_response(radiance.channels())?;
            Ok::<_, hdrkit::simulate::SimError>((codes, times, response))
        })
        .map_err(fail)?;
    let images = codes
        .into_iter()
        .map(|c| codes_array(py, c, false))
        .collect::<PyResult<Vec<_>>>()?;
    let response = response_array(py, &response, false)?;
    Ok((
        images,
        times,
        radiance_array(py, radiance, false)?,
        response,
    ))
}

/// The native module (`hdrkit._hdrkit`).
#[pymodule]
fn _hdrkit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("HdrkitError", m.py().get_type::<HdrkitError>())?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(write, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_function(wrap_pyfunction!(tonemap, m)?)?;
    m.add_function(wrap_pyfunction!(fuse_mertens, m)?)?;
    m.add_function(wrap_pyfunction!(clahe, m)?)?;
    m.add_function(wrap_pyfunction!(metric, m)?)?;
    m.add_function(wrap_pyfunction!(polar_stokes, m)?)?;
    m.add_function(wrap_pyfunction!(read_exposure_list, m)?)?;
    m.add_function(wrap_pyfunction!(dynamic_range, m)?)?;
    m.add_function(wrap_pyfunction!(read_response, m)?)?;
    m.add_function(wrap_pyfunction!(write_response, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
