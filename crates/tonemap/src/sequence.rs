//! Tone mapping of a sequence (video, stereo previews): exposure metered on the log-average
//! and smoothed over frames so the picture does not flicker, or the retina operator frame by
//! frame.

use crate::{
    exposure, retina, Encoding, ExposureParams, Metering, OperatorKind, ParamError, Report,
    TonemapError, Tonemapped, Validate,
};
use hdrkit_core::Radiance;

/// Weight of the previous frames' level in the smoothed one, unless asked otherwise: about ten
/// frames' memory (a third of a second at 30 frames/s), slow enough that a person walking past
/// a window does not pump the exposure, fast enough to follow a pan into a darker room.
pub const DEFAULT_ADAPT: f64 = 0.9;

/// How the frames of a sequence are tone mapped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum SequenceOperator {
    /// Exposure metered on the log-average luminance, smoothed over frames ([`SmoothedExposure`]).
    #[default]
    Exposure,
    /// The retina operator of the stereo seed (§3.7) with its post-processing, per frame; it
    /// adapts locally within each frame and needs no smoothing.
    Retina,
}

hdrkit_core::named_enum!(SequenceOperator, "preview operator", {
    Exposure => "exposure",
    Retina => "retina",
});

/// Exposure metered on each frame's log-average luminance, smoothed over frames in the log
/// domain (`level = adapt·previous + (1 − adapt)·ln(frame's)`), then `ev` stops of compensation;
/// the result needs sRGB encoding. Grey frames stay grey; there is no per-frame contrast change.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothedExposure {
    adapt: f64,
    ev: f32,
    log_level: Option<f64>,
}

impl SmoothedExposure {
    /// `adapt` in [0, 1): the weight of the previous level (0 meters every frame on its own);
    /// `ev`: compensation in stops (as [`ExposureParams::ev`]).
    pub fn new(adapt: f64, ev: f32) -> Result<SmoothedExposure, ParamError> {
        if !(0.0..1.0).contains(&adapt) {
            return Err(ParamError {
                name: "adapt",
                value: adapt.to_string(),
                range: "0 <= adapt < 1",
            });
        }
        params(ev).validate()?;
        Ok(SmoothedExposure {
            adapt,
            ev,
            log_level: None,
        })
    }

    /// The next frame, exposed on the smoothed level.
    pub fn next(&mut self, frame: &Radiance) -> Tonemapped {
        let (mut out, report) = exposure(frame, &params(self.ev));
        if let Some(stat) = report.statistic.filter(|s| *s > 0.0) {
            let level = match self.log_level {
                Some(prev) => self.adapt * prev + (1.0 - self.adapt) * stat.ln(),
                None => stat.ln(),
            };
            self.log_level = Some(level);
            // The frame was metered on its own level; re-meter it on the smoothed one.
            let k = (stat.ln() - level).exp() as f32;
            out.data_mut().iter_mut().for_each(|v| *v *= k);
        }
        Tonemapped {
            image: out,
            encoding: Encoding::Srgb,
            report: Report::Exposure(report),
        }
    }
}

fn params(ev: f32) -> ExposureParams {
    ExposureParams {
        ev,
        metering: Metering::LogAverage,
        ..ExposureParams::default()
    }
}

/// Tone maps the frames of one sequence in order (each view of a stereo pair has its own).
#[derive(Clone, Debug, PartialEq)]
pub struct SequenceTonemapper {
    exposure: Option<SmoothedExposure>,
}

impl SequenceTonemapper {
    /// `operator` with `adapt` and `ev` (exposure only; `None` keeps [`DEFAULT_ADAPT`] and
    /// 0 stops). Retina refuses either, which it has no use for.
    pub fn new(
        operator: SequenceOperator,
        adapt: Option<f64>,
        ev: Option<f32>,
    ) -> Result<SequenceTonemapper, TonemapError> {
        match operator {
            SequenceOperator::Exposure => Ok(SequenceTonemapper {
                exposure: Some(SmoothedExposure::new(
                    adapt.unwrap_or(DEFAULT_ADAPT),
                    ev.unwrap_or(0.0),
                )?),
            }),
            SequenceOperator::Retina => {
                let given = [("adapt", adapt.is_some()), ("ev", ev.is_some())];
                if let Some((option, _)) = given.into_iter().find(|g| g.1) {
                    return Err(TonemapError::NotApplicable {
                        option,
                        operator: OperatorKind::Retina,
                        applies_to: SequenceOperator::Exposure.name().into(),
                    });
                }
                Ok(SequenceTonemapper { exposure: None })
            }
        }
    }

    /// The next frame.
    pub fn next(&mut self, frame: &Radiance) -> Tonemapped {
        match &mut self.exposure {
            Some(meter) => meter.next(frame),
            None => {
                let (image, report) = retina(frame, &Default::default());
                Tonemapped {
                    image,
                    encoding: Encoding::Linear,
                    report: Report::Retina(report),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(v: f32) -> Radiance {
        Radiance::from_vec(8, 8, 1, vec![v; 64]).unwrap()
    }

    #[test]
    fn a_step_in_brightness_is_followed_gradually() {
        let mut m = SmoothedExposure::new(0.5, 0.0).unwrap();
        let first = m.next(&flat(1.0)).image.data()[0];
        // Metered on its own, a flat frame lands on 18 % grey whatever its level.
        assert!((first - 0.18).abs() < 1e-4, "{first}");
        // Four times brighter: the smoothed level has moved half way (in log), so the frame is
        // shown 2x brighter than grey, then closer to grey each frame.
        let second = m.next(&flat(4.0)).image.data()[0];
        assert!((second / 0.18 - 2.0).abs() < 1e-3, "{second}");
        let third = m.next(&flat(4.0)).image.data()[0];
        assert!(third < second && third > 0.18);
        // Without smoothing every frame is on grey.
        let mut m = SmoothedExposure::new(0.0, 0.0).unwrap();
        m.next(&flat(1.0));
        assert!((m.next(&flat(4.0)).image.data()[0] - 0.18).abs() < 1e-4);
    }

    #[test]
    fn out_of_range_or_unused_options_are_refused() {
        assert!(SmoothedExposure::new(1.0, 0.0).is_err());
        assert!(SmoothedExposure::new(0.5, 1e4).is_err());
        assert!(SequenceTonemapper::new(SequenceOperator::Retina, Some(0.5), None).is_err());
        assert!(SequenceTonemapper::new(SequenceOperator::Retina, None, None).is_ok());
        let mut t = SequenceTonemapper::new(SequenceOperator::Exposure, None, None).unwrap();
        assert_eq!(t.next(&flat(2.0)).encoding, Encoding::Srgb);
    }
}
