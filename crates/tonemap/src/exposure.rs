//! Plain exposure: radiance scaled by one factor, like a camera's exposure setting, with optional
//! metering that maps an image statistic to mid-grey. No compression: values above 1 are clipped
//! by the display encoding.

use crate::reinhard_local::{clean_luminance, log_average};
use hdrkit_core::Radiance;
use rayon::prelude::*;

/// What [`exposure`] meters before applying `ev`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Metering {
    /// No metering: the factor is `2^ev`.
    None,
    /// The log-average luminance `exp(mean ln(δ + L))` maps to `target` (then `ev` shifts it).
    LogAverage,
    /// The given percentile (0–100) of the luminance maps to `target`, e.g. 50 for the median.
    Percentile(f64),
}

/// Parameters of [`exposure`].
#[derive(Clone, Debug, PartialEq)]
pub struct ExposureParams {
    /// Exposure compensation in stops: each stop doubles the output. Default 0.
    pub ev: f32,
    /// Metering. Default [`Metering::None`].
    pub metering: Metering,
    /// Display-linear value a metered statistic maps to. Default 0.18 (mid-grey).
    pub target: f32,
    /// δ of the log-average. Default 1e-6.
    pub delta: f32,
}

impl Default for ExposureParams {
    fn default() -> Self {
        ExposureParams {
            ev: 0.0,
            metering: Metering::None,
            target: 0.18,
            delta: 1e-6,
        }
    }
}

/// Figures of one application of [`exposure`].
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ExposureReport {
    /// The metered statistic (`None` without metering).
    pub statistic: Option<f64>,
    /// The factor every value was multiplied by.
    pub factor: f64,
}

/// Multiplies every value by `2^ev` (times `target/statistic` when metering). Output:
/// display-linear values, *not* limited to [0, 1] (the encoding clips). Non-finite and negative
/// values become 0. A statistic of 0 meters as 1 (no gain from metering).
pub fn exposure(img: &Radiance, p: &ExposureParams) -> (Radiance, ExposureReport) {
    let statistic = match p.metering {
        Metering::None => None,
        Metering::LogAverage => Some(log_average(&clean_luminance(img), p.delta)),
        Metering::Percentile(q) => {
            Some(hdrkit_core::stats::percentile(&clean_luminance(img), q).unwrap_or(0.0))
        }
    };
    let meter = match statistic {
        Some(s) if s > 0.0 => p.target as f64 / s,
        _ => 1.0,
    };
    let factor = 2f64.powf(p.ev as f64) * meter;
    let k = factor as f32;
    let mut out = img.clone();
    out.data_mut().par_iter_mut().for_each(|v| {
        *v = if v.is_finite() {
            (*v * k).max(0.0)
        } else {
            0.0
        };
    });
    (out, ExposureReport { statistic, factor })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stops_and_metering_by_hand() {
        let img = Radiance::from_vec(3, 1, 1, vec![1.0, 4.0, 16.0]).unwrap();
        let (up, rep) = exposure(
            &img,
            &ExposureParams {
                ev: 1.0,
                ..Default::default()
            },
        );
        assert_eq!(up.data(), &[2.0, 8.0, 32.0]);
        assert_eq!(rep.factor, 2.0);
        // Log-average 4 → 0.18; median 4 → 0.18; then −1 EV halves.
        let (m, rep) = exposure(
            &img,
            &ExposureParams {
                metering: Metering::LogAverage,
                delta: 0.0,
                ev: -1.0,
                ..Default::default()
            },
        );
        assert!((rep.statistic.unwrap() - 4.0).abs() < 1e-9);
        assert!((m.data()[1] - 0.09).abs() < 1e-6);
        let (m, _) = exposure(
            &img,
            &ExposureParams {
                metering: Metering::Percentile(50.0),
                ..Default::default()
            },
        );
        assert!((m.data()[1] - 0.18).abs() < 1e-6);
    }
}
