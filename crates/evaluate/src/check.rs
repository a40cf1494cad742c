//! Leave-one-out exposure prediction.

use crate::error::{EvaluateError, Result};
use crate::reexpose::reexpose;
use hdrkit_core::{CodeImage, CoreError, ExposureStack, Radiance, Response};

/// Which values of the real image count: codes within this fraction of the range, so that
/// clipped or noise-dominated values (which no radiance map can predict) are left out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WellExposed {
    /// Lowest normalised code counted. Default 0.05.
    pub low: f64,
    /// Highest normalised code counted. Default 0.95.
    pub high: f64,
}

impl Default for WellExposed {
    fn default() -> Self {
        WellExposed {
            low: 0.05,
            high: 0.95,
        }
    }
}

/// How well a predicted image matches a real one.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Prediction {
    /// PSNR in dB with the peak = largest code (255 at 8 bits); +∞ for a perfect prediction.
    pub psnr_db: f64,
    /// Mean absolute difference, in codes of the real image's depth.
    pub mean_abs_code_error: f64,
    /// Values (pixels × channels) compared.
    pub values: usize,
}

/// Scores `predicted` against `actual` over the values of `actual` that are well exposed.
pub fn compare_codes(
    predicted: &CodeImage,
    actual: &CodeImage,
    well: WellExposed,
) -> Result<Prediction> {
    if (predicted.width(), predicted.height(), predicted.channels())
        != (actual.width(), actual.height(), actual.channels())
    {
        return Err(CoreError::Parameter(format!(
            "predicted image is {}x{}x{}, the real one {}x{}x{}",
            predicted.width(),
            predicted.height(),
            predicted.channels(),
            actual.width(),
            actual.height(),
            actual.channels()
        ))
        .into());
    }
    let top = (actual.levels() - 1) as f64;
    // Compare at the real image's depth.
    let scale = top / (predicted.levels() - 1) as f64;
    let (lo, hi) = (well.low * top, well.high * top);
    let (mut se, mut ae, mut n) = (0.0, 0.0, 0usize);
    for i in 0..actual.data().len() {
        let a = actual.data().get(i) as f64;
        if a < lo || a > hi {
            continue;
        }
        let d = predicted.data().get(i) as f64 * scale - a;
        se += d * d;
        ae += d.abs();
        n += 1;
    }
    if n == 0 {
        return Err(CoreError::Parameter(
            "the real image has no well-exposed value to compare".into(),
        )
        .into());
    }
    let mse = se / n as f64;
    let psnr_db = if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (top * top / mse).log10()
    };
    Ok(Prediction {
        psnr_db,
        mean_abs_code_error: ae / n as f64,
        values: n,
    })
}

/// One held-out exposure of [`check_stack`].
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct HeldOut {
    /// Index of the frame left out.
    pub frame: usize,
    /// Its name.
    pub name: String,
    /// Its exposure time.
    pub time: f64,
    /// How well the others predicted it.
    #[cfg_attr(feature = "serde", serde(flatten))]
    pub prediction: Prediction,
}

/// The mean PSNR (dB) and the mean absolute code error over held-out frames (a plain mean in
/// frame order; +∞ PSNR when any prediction is perfect).
pub fn mean_scores(held: &[HeldOut]) -> (f64, f64) {
    let n = held.len() as f64;
    let sum = |f: fn(&Prediction) -> f64| held.iter().map(|h| f(&h.prediction)).sum::<f64>() / n;
    (sum(|p| p.psnr_db), sum(|p| p.mean_abs_code_error))
}

/// For every frame of `stack` (when at least two others remain), runs `pipeline` (calibrate and
/// merge, or merge with a fixed response) on the other frames, re-exposes the radiance map to
/// the held-out time through the response it returns, and scores the prediction against the
/// real frame. The held-out frame never informs its own prediction.
pub fn check_stack<E: std::fmt::Display>(
    stack: &ExposureStack,
    well: WellExposed,
    pipeline: impl Fn(&ExposureStack) -> std::result::Result<(Response, Radiance), E>,
) -> Result<Vec<HeldOut>> {
    if stack.len() < 3 {
        return Err(CoreError::Stack(format!(
            "exposure prediction needs at least 3 exposures (2 to merge, 1 to predict), got {}",
            stack.len()
        ))
        .into());
    }
    let mut out = Vec::new();
    for k in 0..stack.len() {
        let held = &stack.frames()[k];
        let sub = stack.without(k)?;
        let fail = |msg: String| EvaluateError::Pipeline {
            frame: held.name.clone(),
            msg,
        };
        let (response, radiance) = pipeline(&sub).map_err(|e| fail(e.to_string()))?;
        let predicted = reexpose(&radiance, &response.resample(held.image.bits())?, held.time)?;
        let prediction = compare_codes(&predicted, &held.image, well)?;
        out.push(HeldOut {
            frame: k,
            name: held.name.clone(),
            time: held.time,
            prediction,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::Frame;

    #[test]
    fn mean_scores_average_in_frame_order() {
        let held = |frame, psnr_db, mean_abs_code_error| HeldOut {
            frame,
            name: format!("f{frame}"),
            time: 1.0,
            prediction: Prediction {
                psnr_db,
                mean_abs_code_error,
                values: 1,
            },
        };
        let h = [held(0, 30.0, 2.0), held(1, 40.0, 1.0), held(2, 35.0, 3.0)];
        assert_eq!(mean_scores(&h), (35.0, 2.0));
        assert_eq!(mean_scores(&h[..1]), (30.0, 2.0));
    }

    #[test]
    fn scores_are_exact_for_a_perfect_prediction_and_grow_with_error() {
        let a = CodeImage::from_u8(4, 1, 1, vec![10, 100, 200, 255]).unwrap();
        let p = compare_codes(&a, &a, WellExposed::default()).unwrap();
        // 10 and 255 lie outside 5..95 % of the range and are not compared.
        assert_eq!(
            (p.psnr_db, p.mean_abs_code_error, p.values),
            (f64::INFINITY, 0.0, 2)
        );
        let b = CodeImage::from_u8(4, 1, 1, vec![0, 102, 197, 0]).unwrap();
        let p = compare_codes(&b, &a, WellExposed::default()).unwrap();
        assert_eq!(p.mean_abs_code_error, 2.5);
        assert!((p.psnr_db - 10.0 * (255.0f64 * 255.0 / 6.5).log10()).abs() < 1e-9);
    }

    #[test]
    fn a_linear_camera_predicts_its_held_out_frames() {
        // Codes = min(255, round(E·t·100)); pipeline: a known linear response and a plain merge.
        let e: Vec<f32> = (0..64).map(|i| 0.05 + i as f32 * 0.04).collect();
        let frames = [0.5, 1.0, 2.0, 4.0]
            .iter()
            .map(|&t| Frame {
                image: CodeImage::from_u8(
                    64,
                    1,
                    1,
                    e.iter()
                        .map(|&v| (v as f64 * t * 100.0).round().min(255.0) as u8)
                        .collect(),
                )
                .unwrap(),
                time: t,
                name: format!("{t}s"),
            })
            .collect();
        let stack = ExposureStack::new(frames).unwrap();
        let response =
            Response::new(8, vec![(0..256).map(|z| z as f64 / 100.0).collect()]).unwrap();
        let truth = Radiance::from_vec(64, 1, 1, e.clone()).unwrap();
        let held = check_stack(&stack, WellExposed::default(), |_| {
            Ok::<_, String>((response.clone(), truth.clone()))
        })
        .unwrap();
        assert_eq!(held.len(), 4);
        assert!(
            held.iter().all(|h| h.prediction.mean_abs_code_error <= 0.5),
            "{held:?}"
        );
    }
}
