//! Choosing exposure times that bracket a scene.

use crate::camera::Camera;
use crate::error::{Result, SimError};
use hdrkit_core::{stats, Radiance};

/// Exposures in a bracket when the caller does not say: seven, enough for the built-in
/// scenes' 6–7.5 decades at one to two stops apart on an 8-bit camera.
pub const DEFAULT_EXPOSURES: usize = 7;

/// How [`auto_times`] brackets a scene. The defaults suit the built-in scenes and 8-bit cameras.
#[derive(Clone, Debug, PartialEq)]
pub struct Bracketing {
    /// Percentile (0..=100) of the positive radiance values (all channels) taken as "the darkest"
    /// radiance; a low percentile rather than the minimum ignores a few black pixels. Default: 1.
    pub dark_percentile: f64,
    /// Normalised code (0..1) that the darkest radiance reaches in the longest exposure, through
    /// the camera's curve (for every channel). Default: 0.25 (code 64 of 255: mid-low, well above
    /// the noise floor).
    pub dark_code: f64,
    /// Normalised exposure (0..1) of the brightest value in the shortest exposure: below 1 keeps
    /// it below saturation, with headroom for noise. Default: 0.9.
    pub bright_exposure: f64,
    /// Smallest spacing between neighbouring exposures, in stops, used when the scene's range is
    /// narrower than the `n` exposures need (they are then centred on the range). Default: 1.
    pub min_step_stops: f64,
}

impl Default for Bracketing {
    fn default() -> Self {
        Bracketing {
            dark_percentile: 1.0,
            dark_code: 0.25,
            bright_exposure: 0.9,
            min_step_stops: 1.0,
        }
    }
}

/// `n` exposure times in seconds, shortest first, equally spaced in stops: the shortest puts the
/// brightest radiance value at `bright_exposure` (below saturation), the longest brings the
/// `dark_percentile` radiance to `dark_code` through `camera`'s curve. With `n = 1` the one time
/// is the geometric mean of the two.
pub fn auto_times(
    radiance: &Radiance,
    n: usize,
    camera: &Camera,
    opts: &Bracketing,
) -> Result<Vec<f64>> {
    if n == 0 {
        return Err(SimError::Parameter(
            "at least one exposure time is needed".into(),
        ));
    }
    let unit = |v: f64, what: &str| {
        if v.is_finite() && v > 0.0 && v < 1.0 {
            Ok(v)
        } else {
            Err(SimError::Parameter(format!(
                "{what} must lie strictly between 0 and 1, got {v}"
            )))
        }
    };
    let dark_code = unit(opts.dark_code, "bracketing dark code")?;
    let bright = unit(opts.bright_exposure, "bracketing bright exposure")?;
    if !(opts.dark_percentile.is_finite() && (0.0..=100.0).contains(&opts.dark_percentile)) {
        return Err(SimError::Parameter(format!(
            "dark percentile {} is outside 0..=100",
            opts.dark_percentile
        )));
    }
    if !(opts.min_step_stops.is_finite() && opts.min_step_stops > 0.0) {
        return Err(SimError::Parameter(format!(
            "minimum step {} stops must be positive",
            opts.min_step_stops
        )));
    }
    let positive: Vec<f32> = radiance
        .data()
        .iter()
        .copied()
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let (Some(dark), Some(max)) = (
        stats::percentile(&positive, opts.dark_percentile),
        positive.iter().copied().reduce(f32::max).map(f64::from),
    ) else {
        return Err(SimError::NoSignal);
    };
    let curve = camera.curve.prepare()?;
    curve.check_channels(radiance.channels())?;
    let x_dark = (0..radiance.channels())
        .map(|c| curve.inverse(dark_code, c))
        .fold(0.0, f64::max);
    let t_short = bright / max;
    let t_long = x_dark / dark;
    let centre = (t_short * t_long).sqrt();
    if n == 1 {
        return Ok(vec![centre]);
    }
    let span = (t_long / t_short).log2();
    let wanted = opts.min_step_stops * (n - 1) as f64;
    let (start, step) = if span >= wanted {
        (t_short, span / (n - 1) as f64)
    } else {
        (centre * (-0.5 * wanted).exp2(), opts.min_step_stops)
    };
    Ok((0..n).map(|i| start * (step * i as f64).exp2()).collect())
}
