//! The virtual camera.

use numpy::{PyArray2, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{codes_array, radiance_array, radiance_of, response_array};
use crate::fail;
use crate::kwargs::{no_more, take, take_named};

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

/// Adds this module's functions to the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
