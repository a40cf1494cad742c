//! Alignment (Ward's median threshold bitmaps) and ghost masks, and the masks a merge takes.

use hdrkit::align::{DeghostParams, MtbParams};
use hdrkit::core::{Image, Response, StackView};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{bgr, codes_array, plane_of, response_of, stack_of, Frames};
use crate::fail;
use crate::kwargs::{no_more, take, take_named};

/// MTB alignment: (aligned images in the caller's channel order, the shift (dx, dy) of every
/// frame, the reference frame, the crop's top-left corner (x, y) in the reference's pixels).
#[pyfunction]
#[pyo3(signature = (images, times, bits, channel_order, options))]
#[allow(clippy::type_complexity)]
fn align<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    times: Vec<f64>,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(
    Vec<Bound<'py, PyAny>>,
    Vec<(i32, i32)>,
    usize,
    (usize, usize),
)> {
    let bgr = bgr(channel_order)?;
    let stack = stack_of(images, times, bits, bgr)?;
    let d = MtbParams::default();
    let p = MtbParams {
        max_bits: take(options, "max_bits")?.unwrap_or(d.max_bits),
        exclude_range: take(options, "exclude_range")?.unwrap_or(d.exclude_range),
        reference: take(options, "reference")?.or(d.reference),
        crop: take(options, "crop")?.unwrap_or(d.crop),
        pyramid: take_named(options, "pyramid")?.unwrap_or(d.pyramid),
        chain: take(options, "chain")?.unwrap_or(d.chain),
        threshold: take_named(options, "threshold")?.unwrap_or(d.threshold),
    };
    no_more(options, "align")?;
    let aligned = py
        .detach(|| hdrkit::align::align(&stack, &p))
        .map_err(fail)?;
    let images = aligned
        .stack
        .frames()
        .iter()
        .map(|f| codes_array(py, f.image.clone(), bgr))
        .collect::<PyResult<Vec<_>>>()?;
    Ok((images, aligned.shifts, aligned.reference, aligned.origin))
}

/// Ghost masks: (one H×W uint8 mask per frame, 1 = use, 0 = leave out; the reference frame;
/// pixels rejected and inconsistent per frame; the noise model's widening per channel, in the
/// caller's channel order).
#[pyfunction]
#[pyo3(signature = (images, times, response, bits, channel_order, options))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn deghost<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    times: Vec<f64>,
    response: &Bound<'py, PyAny>,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(
    Vec<Bound<'py, PyArray2<u8>>>,
    usize,
    Vec<usize>,
    Vec<usize>,
    Vec<f64>,
)> {
    let bgr = bgr(channel_order)?;
    let frames = Frames::of(images, times, bits, bgr)?;
    let stack = frames.view()?;
    let response = response_of(response, bgr)?;
    let d = DeghostParams::default();
    let p = DeghostParams {
        reference: take(options, "reference")?.or(d.reference),
        valid_low: take(options, "valid_low")?.unwrap_or(d.valid_low),
        valid_high: take(options, "valid_high")?.unwrap_or(d.valid_high),
        code_noise: take(options, "code_noise")?.unwrap_or(d.code_noise),
        relative_noise: take(options, "relative_noise")?.unwrap_or(d.relative_noise),
        k: take(options, "k")?.unwrap_or(d.k),
        min_neighbours: take(options, "min_neighbours")?.unwrap_or(d.min_neighbours),
        min_region: take(options, "min_region")?.unwrap_or(d.min_region),
        dilate: take(options, "dilate")?.unwrap_or(d.dilate),
        neighbourhood: take(options, "neighbourhood")?.unwrap_or(d.neighbourhood),
        fit_noise: take(options, "fit_noise")?.unwrap_or(d.fit_noise),
        face_value: take(options, "face_value")?.unwrap_or(d.face_value),
    };
    no_more(options, "deghost")?;
    let g = py
        .detach(|| hdrkit::align::ghost_masks(&stack, &response, &p))
        .map_err(fail)?;
    let masks = g
        .masks
        .into_iter()
        .map(|m| {
            let (h, w) = (m.height(), m.width());
            Ok(Array2::from_shape_vec((h, w), m.into_vec())
                .map_err(fail)?
                .into_pyarray(py))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let mut noise_scale = g.noise_scale;
    if bgr && noise_scale.len() == 3 {
        noise_scale.reverse();
    }
    Ok((
        masks,
        g.reference,
        g.rejected_pixels,
        g.inconsistent_pixels,
        noise_scale,
    ))
}

/// The per-frame masks a merge leaves samples out by: none, the library's default ghost masks
/// (`deghost=True`, as `hdrkit merge --deghost`), or the caller's (`masks=`).
pub(crate) enum MergeMasks {
    None,
    Deghost,
    Given(Vec<Image<u8>>),
}

impl MergeMasks {
    /// Takes `deghost` and `masks` out of a merge's keywords.
    pub(crate) fn take(py: Python<'_>, kw: &Bound<'_, PyDict>) -> PyResult<Self> {
        let deghost = take::<bool>(kw, "deghost")?.unwrap_or(false);
        let masks = take::<Py<PyAny>>(kw, "masks")?;
        match (deghost, masks) {
            (true, Some(_)) => Err(PyValueError::new_err(
                "deghost and masks exclude each other (deghost=True makes the masks)",
            )),
            (true, None) => Ok(MergeMasks::Deghost),
            (false, None) => Ok(MergeMasks::None),
            (false, Some(m)) => {
                let m = m.bind(py);
                let masks = m
                    .try_iter()?
                    .enumerate()
                    .map(|(i, a)| plane_of::<u8>(&a?, &format!("masks[{i}]"), "mask"))
                    .collect::<PyResult<Vec<_>>>()?;
                Ok(MergeMasks::Given(masks))
            }
        }
    }

    /// The masks for merging `stack` through `response` (the library checks their sizes).
    pub(crate) fn resolve(
        self,
        py: Python<'_>,
        stack: &StackView<'_>,
        response: &Response,
    ) -> PyResult<Option<Vec<Image<u8>>>> {
        Ok(match self {
            MergeMasks::None => None,
            MergeMasks::Given(m) => Some(m),
            MergeMasks::Deghost => Some(
                py.detach(|| {
                    hdrkit::align::ghost_masks(stack, response, &DeghostParams::default())
                })
                .map_err(fail)?
                .masks,
            ),
        })
    }
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(align, m)?)?;
    m.add_function(wrap_pyfunction!(deghost, m)?)?;
    Ok(())
}
