//! Stereo HDR video: the spatial mode (one camera short, the other long: disparity) one stereo
//! pair at a time, and the temporal mode (each camera cycling through exposures: motion) as a
//! native stream object that keeps the library's streaming state (the last N frames).

use hdrkit::core::{CodeImage, Image, Response};
use hdrkit::stereo::spatial::SpatialParams;
use hdrkit::stereo::{
    MotionReport, SpatialReport, TemporalFrame, TemporalParams, TemporalStream, ViewReport,
};
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};
use serde_json::{json, Value};
use std::path::PathBuf;

use crate::convert::{bgr, codes_of, plane_array, radiance_array, response_of};
use crate::fail;
use crate::kwargs::{no_more, take, take_named};

/// A one-channel `Image<u8>` as an H×W uint8 array, without a copy.
fn u8_plane<'py>(py: Python<'py>, img: Image<u8>) -> PyResult<Bound<'py, PyAny>> {
    let (h, w) = (img.height(), img.width());
    let a = Array2::from_shape_vec((h, w), img.into_vec()).map_err(fail)?;
    Ok(a.into_pyarray(py).into_any())
}

/// The response given (levels × channels, the caller's order), or the linear one of the frames'
/// depth and channels, as `hdrkit stereo` assumes without `--response` (the seed's cameras).
fn response_for(given: Option<&Response>, frame: &CodeImage) -> PyResult<Response> {
    match given {
        Some(r) => Ok(r.clone()),
        None => Response::linear(frame.bits(), frame.channels()).map_err(fail),
    }
}

/// The library's spatial parameters with the CLI's options (same names) laid over them.
fn spatial_params(options: &Bound<'_, PyDict>) -> PyResult<SpatialParams> {
    let flag = |key: &str| -> PyResult<bool> { Ok(take::<bool>(options, key)?.unwrap_or(false)) };
    hdrkit::stereo::SpatialOptions {
        naive: flag("naive")?,
        cost: take_named(options, "cost")?,
        grid: take(options, "grid")?,
        cell: take(options, "cell")?,
        no_reexpose: flag("no_reexpose")?,
        no_classify: flag("no_classify")?,
        no_idp: flag("no_idp")?,
        no_consensus: flag("no_consensus")?,
        exhaustive: flag("exhaustive")?,
        max_disparity: take(options, "max_disparity")?,
        vertical: take(options, "vertical")?,
    }
    .resolve()
    .map_err(fail)
}

fn view_report(v: &ViewReport) -> Value {
    json!({
        "regions": v.regions,
        "clipped_there": v.clipped_there,
        "clipped_here": v.clipped_here,
        "matchable": v.matchable,
        "idp_iterations": v.idp_iterations,
        "unfilled": v.unfilled,
    })
}

// The stereo crate's reports have no serde feature: their fields, by the same names.
fn spatial_report(r: &SpatialReport) -> Value {
    json!({"left": view_report(&r.left), "right": view_report(&r.right)})
}

fn motion_report(m: &MotionReport) -> Value {
    json!({
        "regions": m.regions,
        "clipped_there": m.clipped_there,
        "clipped_here": m.clipped_here,
        "matchable": m.matchable,
        "still": m.still,
        "searched": m.searched,
        "near": m.near,
        "moved": m.moved,
        "rejected": m.rejected,
        "moving_pixels": m.moving_pixels,
        "noise": m.noise,
        "zero_threshold": m.zero_threshold,
    })
}

/// The spatial mode on one stereo pair (`hdrkit stereo spatial`, one frame): a dict of the HDR
/// views (float32 H×W×C), the disparity maps (float32 H×W, NaN where a region keeps its own
/// data), the region classes (uint8 H×W: 1, 2, 3 = R₁, R₂, R₃), and the report JSON.
#[pyfunction]
#[pyo3(signature = (left, right, t_left, t_right, response, bits, channel_order, options))]
#[allow(clippy::too_many_arguments)]
fn stereo_spatial<'py>(
    py: Python<'py>,
    left: &Bound<'py, PyAny>,
    right: &Bound<'py, PyAny>,
    t_left: f64,
    t_right: f64,
    response: Option<&Bound<'py, PyAny>>,
    bits: Option<u8>,
    channel_order: &str,
    options: &Bound<'py, PyDict>,
) -> PyResult<(Bound<'py, PyDict>, String)> {
    let bgr = bgr(channel_order)?;
    let params = spatial_params(options)?;
    no_more(options, "spatial")?;
    let l = codes_of(left, bits, bgr, "left")?;
    let r = codes_of(right, bits, bgr, "right")?;
    let given = response.map(|a| response_of(a, bgr)).transpose()?;
    let response = response_for(given.as_ref(), &l)?;
    let hdr = py
        .detach(|| hdrkit::stereo::spatial_hdr(&l, t_left, &r, t_right, &response, &params))
        .map_err(fail)?;
    let report = spatial_report(&hdr.report).to_string();
    let out = PyDict::new(py);
    out.set_item("left", radiance_array(py, hdr.left, bgr)?)?;
    out.set_item("right", radiance_array(py, hdr.right, bgr)?)?;
    out.set_item("left_disparity", plane_array(py, hdr.left_disparity)?)?;
    out.set_item("right_disparity", plane_array(py, hdr.right_disparity)?)?;
    out.set_item("left_classes", u8_plane(py, hdr.left_classes)?)?;
    out.set_item("right_classes", u8_plane(py, hdr.right_classes)?)?;
    Ok((out, report))
}

/// Refuses options [`stereo_spatial`] would refuse, before a stream's first pair.
#[pyfunction]
#[pyo3(signature = (options))]
fn stereo_spatial_check(options: &Bound<'_, PyDict>) -> PyResult<()> {
    spatial_params(options)?;
    no_more(options, "spatial")
}

/// The exposure cycle of a camera whose frames have `times` (one per frame, or the cycle
/// itself): the first `cycle` times, or the smallest period of the times, checked as
/// `hdrkit stereo temporal` checks a camera's frames.
#[pyfunction]
#[pyo3(signature = (times, cycle))]
fn stereo_cycle(times: Vec<f64>, cycle: Option<usize>) -> PyResult<Vec<f64>> {
    // The library's frame sequence decides the period; the paths only name frames in messages.
    let names = (0..times.len())
        .map(|i| PathBuf::from(format!("times[{i}]")))
        .collect();
    let seq = hdrkit::video::FrameSequence::new("this", names, times, cycle).map_err(fail)?;
    let c = seq.exposure_cycle().map_err(fail)?.to_vec();
    Ok(c)
}

/// One HDR frame of the temporal mode: (index, radiance H×W×C float32, moving mask H×W uint8,
/// report JSON).
type Temporal<'py> = (usize, Bound<'py, PyAny>, Bound<'py, PyAny>, String);

/// The temporal mode of one camera, streamed (`hdrkit stereo temporal` runs one per camera):
/// push frames in capture order, pop HDR frames as they are ready, finish for the last N − 1.
/// Only the library's stream state (the last N frames) is kept.
#[pyclass(module = "hdrkit._hdrkit")]
struct StereoTemporal {
    cycle: Vec<f64>,
    params: TemporalParams,
    response: Option<Response>,
    bits: Option<u8>,
    bgr: bool,
    stream: Option<TemporalStream>,
    finished: bool,
}

impl StereoTemporal {
    fn frame<'py>(&self, py: Python<'py>, f: TemporalFrame) -> PyResult<Temporal<'py>> {
        let report = json!({
            "window_start": f.report.window_start,
            "window_len": f.report.window_len,
            "motion": f.report.motion.iter().map(motion_report).collect::<Vec<_>>(),
            "moving_pixels": f.report.moving_pixels,
        })
        .to_string();
        let (h, w) = (f.radiance.height(), f.radiance.width());
        let moving = Array2::from_shape_vec((h, w), f.moving)
            .map_err(fail)?
            .into_pyarray(py)
            .into_any();
        Ok((
            f.index,
            radiance_array(py, f.radiance, self.bgr)?.into_any(),
            moving,
            report,
        ))
    }

    fn open(&mut self) -> PyResult<&mut TemporalStream> {
        if self.finished {
            return Err(PyValueError::new_err("the stream is finished"));
        }
        self.stream
            .as_mut()
            .ok_or_else(|| PyValueError::new_err("no frame has been pushed yet"))
    }
}

#[pymethods]
impl StereoTemporal {
    /// A stream cycling through `cycle` (seconds); options: the CLI's no_motion, block, search.
    #[new]
    #[pyo3(signature = (cycle, response, bits, channel_order, options))]
    fn new(
        cycle: Vec<f64>,
        response: Option<&Bound<'_, PyAny>>,
        bits: Option<u8>,
        channel_order: &str,
        options: &Bound<'_, PyDict>,
    ) -> PyResult<Self> {
        let bgr = bgr(channel_order)?;
        let motion = hdrkit::stereo::MotionOptions {
            no_motion: take(options, "no_motion")?.unwrap_or(false),
            block: take(options, "block")?,
            search: take(options, "search")?,
        };
        no_more(options, "temporal")?;
        let params = TemporalParams {
            motion: motion.resolve().map_err(fail)?,
            ..TemporalParams::default()
        };
        let response = response.map(|a| response_of(a, bgr)).transpose()?;
        let stream = match &response {
            Some(r) => Some(TemporalStream::new(&cycle, r, &params).map_err(fail)?),
            None => None,
        };
        Ok(StereoTemporal {
            cycle,
            params,
            response,
            bits,
            bgr,
            stream,
            finished: false,
        })
    }

    /// Adds the next frame (uint8/uint16 H×W×C), taken at `time` seconds.
    fn push(&mut self, py: Python<'_>, frame: &Bound<'_, PyAny>, time: f64) -> PyResult<()> {
        if self.finished {
            return Err(PyValueError::new_err("the stream is finished"));
        }
        let pushed = self.stream.as_ref().map_or(0, |s| s.pushed());
        let codes = codes_of(frame, self.bits, self.bgr, &format!("frames[{pushed}]"))?;
        if self.stream.is_none() {
            let r = response_for(self.response.as_ref(), &codes)?;
            self.stream = Some(TemporalStream::new(&self.cycle, &r, &self.params).map_err(fail)?);
        }
        let stream = self.open()?;
        py.detach(|| stream.push(codes, time)).map_err(fail)
    }

    /// The next finished HDR frame, or None.
    fn pop<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Temporal<'py>>> {
        match self.stream.as_mut().and_then(|s| s.pop()) {
            Some(f) => Ok(Some(self.frame(py, f)?)),
            None => Ok(None),
        }
    }

    /// Frames accepted so far.
    #[getter]
    fn pushed(&self) -> usize {
        self.stream.as_ref().map_or(0, |s| s.pushed())
    }

    /// Ends the stream: the HDR frames not popped yet (the last N − 1 among them).
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Vec<Temporal<'py>>> {
        self.open()?;
        self.finished = true;
        let stream = self.stream.take().ok_or_else(|| fail("no stream"))?;
        let frames = py.detach(|| stream.finish()).map_err(fail)?;
        frames.into_iter().map(|f| self.frame(py, f)).collect()
    }
}

/// The frames of a camera in frame order: a folder (numbered image files; radiance files with
/// `radiance`), or a pattern (left_%04d.png, frames/*.tif), as `hdrkit stereo` lists them.
#[pyfunction]
#[pyo3(signature = (spec, radiance))]
fn list_frames(spec: &str, radiance: bool) -> PyResult<Vec<String>> {
    use hdrkit::video::sequence::{list_frames_with, FRAME_EXTENSIONS, RADIANCE_EXTENSIONS};
    let exts: &[&str] = if radiance {
        &RADIANCE_EXTENSIONS
    } else {
        &FRAME_EXTENSIONS
    };
    let paths = list_frames_with(&hdrkit::video::FramesSpec::parse(spec), exts).map_err(fail)?;
    paths
        .into_iter()
        .map(|p| {
            p.into_os_string()
                .into_string()
                .map_err(|p| PyTypeError::new_err(format!("{p:?}: not a UTF-8 path")))
        })
        .collect()
}

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(stereo_spatial, m)?)?;
    m.add_function(wrap_pyfunction!(stereo_spatial_check, m)?)?;
    m.add_function(wrap_pyfunction!(stereo_cycle, m)?)?;
    m.add_function(wrap_pyfunction!(list_frames, m)?)?;
    m.add_class::<StereoTemporal>()?;
    Ok(())
}
