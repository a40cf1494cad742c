//! Arrays in and out: numpy images as the library's code images, radiance maps, stacks and
//! responses (refusing wrong dtypes, shapes and layouts), and results back as arrays without a
//! copy.

use hdrkit::core::{
    CodeData, CodeImage, CodeSlice, CodeView, ExposureStack, Frame, FrameView, Image, Radiance,
    Response, StackView,
};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::fail;

/// An array's layout as (height, width, channels), refusing what is not an image.
pub(crate) fn image_shape(
    shape: &[usize],
    contiguous: bool,
    what: &str,
) -> PyResult<(usize, usize, usize)> {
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
pub(crate) fn swap_rb<T>(data: &mut [T], channels: usize) {
    if channels == 3 {
        data.chunks_exact_mut(3).for_each(|p| p.swap(0, 2));
    }
}

/// An image array's values, copied in the library's RGB order, with its (height, width,
/// channels).
pub(crate) fn owned<T: numpy::Element + Copy>(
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

/// A numpy image of codes, borrowed where the layout allows (C-contiguous, in the library's RGB
/// order) and copied where it does not (BGR is swapped into RGB).
pub(crate) struct Codes<'py> {
    data: CodeStore<'py>,
    shape: (usize, usize, usize),
    bits: u8,
    name: String,
}

enum CodeStore<'py> {
    U8(PyReadonlyArrayDyn<'py, u8>),
    U16(PyReadonlyArrayDyn<'py, u16>),
    Copied(CodeData),
}

impl<'py> Codes<'py> {
    /// Borrows (or, for BGR, copies) an image of codes: uint8, or uint16 of `bits` bits.
    pub(crate) fn of(
        a: &Bound<'py, PyAny>,
        bits: Option<u8>,
        bgr: bool,
        what: &str,
    ) -> PyResult<Self> {
        fn store<'py, T: numpy::Element + Copy>(
            arr: PyReadonlyArrayDyn<'py, T>,
            bgr: bool,
            what: &str,
            borrowed: fn(PyReadonlyArrayDyn<'py, T>) -> CodeStore<'py>,
            copied: fn(Vec<T>) -> CodeData,
        ) -> PyResult<(CodeStore<'py>, (usize, usize, usize))> {
            let shape = image_shape(arr.shape(), arr.is_c_contiguous(), what)?;
            Ok(if bgr && shape.2 == 3 {
                let (v, _) = owned(&arr, true, what)?;
                (CodeStore::Copied(copied(v)), shape)
            } else {
                (borrowed(arr), shape)
            })
        }
        let ((data, shape), default_bits) =
            if let Ok(arr) = a.extract::<PyReadonlyArrayDyn<'py, u8>>() {
                (store(arr, bgr, what, CodeStore::U8, CodeData::U8)?, 8)
            } else if let Ok(arr) = a.extract::<PyReadonlyArrayDyn<'py, u16>>() {
                (store(arr, bgr, what, CodeStore::U16, CodeData::U16)?, 16)
            } else {
                return Err(PyTypeError::new_err(format!(
                    "{what}: expected a uint8 or uint16 numpy array, got {}",
                    describe(a)
                )));
            };
        Ok(Codes {
            data,
            shape,
            bits: bits.unwrap_or(default_bits),
            name: what.to_string(),
        })
    }

    /// The codes as the library's borrowed image (checked: sizes, depth, every code in range).
    pub(crate) fn view(&self) -> PyResult<CodeView<'_>> {
        let data = match &self.data {
            CodeStore::U8(a) => CodeSlice::U8(a.as_slice()?),
            CodeStore::U16(a) => CodeSlice::U16(a.as_slice()?),
            CodeStore::Copied(d) => d.as_slice(),
        };
        let (h, w, c) = self.shape;
        CodeView::new(w, h, c, self.bits, data)
            .map_err(|e| PyValueError::new_err(format!("{}: {e}", self.name)))
    }

    /// The codes as an image of their own (one copy where they were borrowed).
    pub(crate) fn into_image(self) -> PyResult<CodeImage> {
        let data = match self.data {
            CodeStore::U8(a) => CodeData::U8(a.as_slice()?.to_vec()),
            CodeStore::U16(a) => CodeData::U16(a.as_slice()?.to_vec()),
            CodeStore::Copied(d) => d,
        };
        let (h, w, c) = self.shape;
        CodeImage::new(w, h, c, self.bits, data)
            .map_err(|e| PyValueError::new_err(format!("{}: {e}", self.name)))
    }
}

/// A numpy image of codes (uint8, or uint16 of `bits` bits) as a [`CodeImage`].
pub(crate) fn codes_of(
    a: &Bound<'_, PyAny>,
    bits: Option<u8>,
    bgr: bool,
    what: &str,
) -> PyResult<CodeImage> {
    Codes::of(a, bits, bgr, what)?.into_image()
}

/// A numpy float32 image as [`Radiance`].
pub(crate) fn radiance_of(a: &Bound<'_, PyAny>, bgr: bool, what: &str) -> PyResult<Radiance> {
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
pub(crate) fn describe(a: &Bound<'_, PyAny>) -> String {
    match a.getattr("dtype") {
        Ok(d) => format!("an array of {d}"),
        Err(_) => format!("a {}", a.get_type()),
    }
}

/// Values in the library's RGB order as an H×W×C array in the caller's order, without a copy.
pub(crate) fn array3<T: numpy::Element>(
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
pub(crate) fn radiance_array(
    py: Python<'_>,
    r: Radiance,
    bgr: bool,
) -> PyResult<Bound<'_, PyArray3<f32>>> {
    let shape = (r.height(), r.width(), r.channels());
    array3(py, shape, r.into_vec(), bgr)
}

/// Codes as an H×W×C uint8 or uint16 array, without a copy.
pub(crate) fn codes_array(py: Python<'_>, img: CodeImage, bgr: bool) -> PyResult<Bound<'_, PyAny>> {
    let shape = (img.height(), img.width(), img.channels());
    Ok(match img.into_data() {
        CodeData::U8(v) => array3(py, shape, v, bgr)?.into_any(),
        CodeData::U16(v) => array3(py, shape, v, bgr)?.into_any(),
    })
}

/// The library's channel of column `c` of an array in the caller's order.
pub(crate) fn column(c: usize, channels: usize, bgr: bool) -> usize {
    if bgr && channels == 3 {
        2 - c
    } else {
        c
    }
}

/// A response as a levels × channels float64 array (f⁻¹, as in the CSV), columns in the
/// caller's channel order.
pub(crate) fn response_array<'py>(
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
pub(crate) fn response_of(a: &Bound<'_, PyAny>, bgr: bool) -> PyResult<Response> {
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

/// The frames of a stack: `images` (uint8/uint16 arrays, borrowed where the layout allows) at
/// `times`.
pub(crate) struct Frames<'py> {
    images: Vec<Codes<'py>>,
    times: Vec<f64>,
}

impl<'py> Frames<'py> {
    /// Takes `images` (any iterable of arrays) and their exposure `times`.
    pub(crate) fn of(
        images: &Bound<'py, PyAny>,
        times: Vec<f64>,
        bits: Option<u8>,
        bgr: bool,
    ) -> PyResult<Self> {
        let images = images
            .try_iter()?
            .enumerate()
            .map(|(i, a)| Codes::of(&a?, bits, bgr, &format!("images[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        if images.len() != times.len() {
            return Err(PyValueError::new_err(format!(
                "{} images with {} exposure times",
                images.len(),
                times.len()
            )));
        }
        Ok(Frames { images, times })
    }

    /// The stack, borrowing the arrays (checked as [`StackView::new`] checks).
    pub(crate) fn view(&self) -> PyResult<StackView<'_>> {
        let frames = self
            .images
            .iter()
            .zip(&self.times)
            .map(|(c, &time)| {
                Ok(FrameView {
                    image: c.view()?,
                    time,
                    name: &c.name,
                })
            })
            .collect::<PyResult<Vec<_>>>()?;
        StackView::new(frames).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The stack as one of its own (the frames copied), for stages that keep or reorder them.
    pub(crate) fn into_stack(self) -> PyResult<ExposureStack> {
        let frames = self
            .images
            .into_iter()
            .zip(self.times)
            .map(|(c, time)| {
                let name = c.name.clone();
                Ok(Frame {
                    image: c.into_image()?,
                    time,
                    name,
                })
            })
            .collect::<PyResult<Vec<_>>>()?;
        ExposureStack::new(frames).map_err(|e| PyValueError::new_err(e.to_string()))
    }
}

/// The stack of `images` (uint8/uint16 arrays) at `times`, copied into the library's frames.
pub(crate) fn stack_of(
    images: &Bound<'_, PyAny>,
    times: Vec<f64>,
    bits: Option<u8>,
    bgr: bool,
) -> PyResult<ExposureStack> {
    Frames::of(images, times, bits, bgr)?.into_stack()
}

/// Whether `channel_order` asks for BGR (OpenCV's order) rather than the library's RGB.
pub(crate) fn bgr(order: &str) -> PyResult<bool> {
    match order {
        "rgb" => Ok(false),
        "bgr" => Ok(true),
        o => Err(PyValueError::new_err(format!(
            "channel_order: {o:?} is neither \"rgb\" nor \"bgr\""
        ))),
    }
}

/// the peak its dtype implies (255, 65535, or 1 for float32).
pub(crate) fn values_of(a: &Bound<'_, PyAny>, what: &str) -> PyResult<(Radiance, f64)> {
    if a.extract::<PyReadonlyArrayDyn<'_, f32>>().is_ok() {
        return Ok((radiance_of(a, false, what)?, 1.0));
    }
    let c = codes_of(a, None, false, what)?;
    let peak = f64::from((1u32 << c.bits()) - 1);
    Ok((c.values(), peak))
}

/// The reference and test images of a metric, with the peak (given, or the reference's dtype's).
pub(crate) fn metric_pair(
    reference: &Bound<'_, PyAny>,
    test: &Bound<'_, PyAny>,
    peak: Option<f64>,
) -> PyResult<(Radiance, Radiance, f64)> {
    let (r, implied) = values_of(reference, "reference")?;
    let (t, _) = values_of(test, "test")?;
    Ok((r, t, peak.unwrap_or(implied)))
}

/// One plane as an H×W float32 array, without a copy.
pub(crate) fn plane_array(py: Python<'_>, r: Radiance) -> PyResult<Bound<'_, PyAny>> {
    let (h, w) = (r.height(), r.width());
    let a = Array2::from_shape_vec((h, w), r.into_vec()).map_err(fail)?;
    Ok(a.into_pyarray(py).into_any())
}

/// One H×W (or H×W×1) array of `T` as a one-channel image: argument `what`, one `kind` of
/// plane (a mask, a map) in messages.
pub(crate) fn plane_of<T: numpy::Element + Copy>(
    a: &Bound<'_, PyAny>,
    what: &str,
    kind: &str,
) -> PyResult<Image<T>> {
    let arr = a.extract::<PyReadonlyArrayDyn<'_, T>>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{what}: expected a {} numpy array, got {}",
            numpy::dtype::<T>(a.py()),
            describe(a)
        ))
    })?;
    let (h, w) = match *arr.shape() {
        [h, w] | [h, w, 1] => (h, w),
        _ => {
            return Err(PyValueError::new_err(format!(
                "{what}: expected one H×W {kind}, got shape {:?}",
                arr.shape()
            )))
        }
    };
    if !arr.is_c_contiguous() {
        return Err(PyValueError::new_err(format!(
            "{what}: the array is not C-contiguous (pass numpy.ascontiguousarray(a))"
        )));
    }
    Image::from_vec(w, h, 1, arr.as_slice()?.to_vec())
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}
