//! Absolute calibration (seed 001 §3.3, §4.3): patches of known luminance fix the scale between
//! relative radiance and cd/m².
//!
//! **Patches** come as a CSV with the header `condition,x,y,w,h,luminance`: an illumination
//! condition's name, a pixel box (`x, y` its top-left corner, `w × h` pixels) and the patch's
//! luminance in cd/m² measured with a luminance meter.
//!
//! **Scale**: with `v_i` the camera's mean relative value in box `i` and `L_i` its measured
//! luminance, the scale `s` minimises the sum of squared **relative** errors
//! `Σ ((s·v_i − L_i) / L_i)²` (an L2 norm of the relative error), whose minimum is the closed form
//! `s = Σ (v_i/L_i) / Σ (v_i/L_i)²`. Only patches inside the **calibrated range** (a luminance
//! interval, default every patch) set the scale; the report gives the mean relative error
//! `|s·v − L| / L` inside that range and, separately, outside it.

use crate::calibration::Calibration;
use crate::csv;
use crate::encoding::Encoding;
use crate::error::{PhotometricError, Result};
use crate::fit::{fit, Model, Point};
use crate::report::Row;
use hdrkit_core::{Radiance, Response};
use std::path::Path;

/// One measured patch: a pixel box under one illumination condition.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PatchBox {
    /// Illumination condition (set-up) the patch was measured under.
    pub condition: String,
    /// First column.
    pub x: usize,
    /// First row.
    pub y: usize,
    /// Width in pixels.
    pub w: usize,
    /// Height in pixels.
    pub h: usize,
    /// Measured luminance, cd/m².
    pub luminance: f64,
}

/// Reads a patches CSV (`condition,x,y,w,h,luminance`; `#` comments and blank lines skipped).
/// Errors name the file and line: malformed numbers, empty boxes, non-positive luminance.
pub fn read_patches(path: &Path) -> Result<Vec<PatchBox>> {
    let text = hdrkit_io::inputs::read_to_string(path).map_err(|e| PhotometricError::File {
        path: path.into(),
        msg: e.to_string(),
    })?;
    parse_patches(&text, path)
}

/// Parses the text of a patches CSV (see [`read_patches`]); `path` names it in errors.
pub fn parse_patches(text: &str, path: &Path) -> Result<Vec<PatchBox>> {
    let header = ["condition", "x", "y", "w", "h", "luminance"];
    let mut out = Vec::new();
    for row in hdrkit_io::csv::table(text, path, &header, "patch")? {
        let (ln, f) = (row.line, row.fields);
        let int = |s: &str, what: &str| {
            s.parse::<usize>().map_err(|_| {
                csv::line_error(path, ln, format!("{what} '{s}' is not a whole number ≥ 0"))
            })
        };
        let (x, y, w, h) = (
            int(f[1], "x")?,
            int(f[2], "y")?,
            int(f[3], "w")?,
            int(f[4], "h")?,
        );
        if w == 0 || h == 0 {
            return Err(csv::line_error(
                path,
                ln,
                format!("the box {w}x{h} is empty"),
            ));
        }
        out.push(PatchBox {
            condition: f[0].to_string(),
            x,
            y,
            w,
            h,
            luminance: csv::luminance(path, ln, f[5])?,
        });
    }
    Ok(out)
}

/// Fails, naming the patch, when a box does not lie inside a `width × height` image.
pub fn check_box(index: usize, p: &PatchBox, width: usize, height: usize) -> Result<()> {
    let inside = p.x.checked_add(p.w).is_some_and(|r| r <= width)
        && p.y.checked_add(p.h).is_some_and(|b| b <= height);
    if inside {
        Ok(())
    } else {
        Err(PhotometricError::Patch {
            index,
            condition: p.condition.clone(),
            msg: format!(
                "box x {}..{} y {}..{} lies outside the {width}x{height} image",
                p.x,
                p.x.saturating_add(p.w),
                p.y,
                p.y.saturating_add(p.h)
            ),
        })
    }
}

/// Mean over box `p` of the image's luminance (Rec. 709 for RGB, the value for grey), counting
/// only finite values whose `valid` flag (per interleaved value, optional) is set; `None` when no
/// value in the box counts. The box must lie inside the image ([`check_box`]).
pub fn box_mean(img: &Radiance, p: &PatchBox, valid: Option<&[bool]>) -> Option<f64> {
    let ch = img.channels();
    let coef: &[f64] = match ch {
        3 => &hdrkit_core::REC709_F64,
        _ => &[1.0],
    };
    let (mut sum, mut n) = (0.0, 0usize);
    for y in p.y..p.y + p.h {
        for x in p.x..p.x + p.w {
            let i = (y * img.width() + x) * ch;
            let px = &img.data()[i..i + ch];
            let ok = valid.is_none_or(|v| v[i..i + ch].iter().all(|&b| b))
                && px.iter().all(|v| v.is_finite());
            if !ok {
                continue;
            }
            let l: f64 = if ch == 3 {
                px.iter().zip(coef).map(|(&v, c)| f64::from(v) * c).sum()
            } else {
                px.iter().map(|&v| f64::from(v)).sum::<f64>() / ch as f64
            };
            sum += l;
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// The scale `s` minimising `Σ ((s·v_i − L_i)/L_i)²`: `Σ r_i / Σ r_i²`, `r_i = v_i / L_i`, over
/// pairs with a positive finite camera value.
pub fn optimal_scale(pairs: &[(f64, f64)]) -> Result<f64> {
    let (mut num, mut den, mut n) = (0.0, 0.0, 0);
    for &(v, l) in pairs {
        if v.is_finite() && v > 0.0 && l.is_finite() && l > 0.0 {
            let r = v / l;
            num += r;
            den += r * r;
            n += 1;
        }
    }
    if n == 0 || den <= 0.0 {
        return Err(PhotometricError::Degenerate(
            "no patch has a usable camera value inside the calibrated range".into(),
        ));
    }
    Ok(num / den)
}

/// One patch's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PatchResult {
    /// Index in the patches given.
    pub index: usize,
    /// Its condition.
    pub condition: String,
    /// Measured luminance, cd/m².
    pub measured: f64,
    /// The camera's luminance (scaled), cd/m²; `None` where no value in the box was usable.
    pub camera: Option<f64>,
    /// Signed relative error `(camera − measured)/measured` (−1 where the camera has no value).
    pub relative_error: f64,
    /// Whether the measured luminance is inside the calibrated range.
    pub in_range: bool,
}

/// Errors inside and outside the calibrated range.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ErrorSummary {
    /// Calibrated luminance range, cd/m².
    pub range: (f64, f64),
    /// Patches inside it.
    pub patches_in_range: usize,
    /// Mean `|relative error|` inside it.
    pub mean_relative_error_in_range: f64,
    /// Largest `|relative error|` inside it.
    pub max_relative_error_in_range: f64,
    /// Patches outside it.
    pub patches_out_of_range: usize,
    /// Mean `|relative error|` outside it (`None` when every patch is inside).
    pub mean_relative_error_out_of_range: Option<f64>,
    /// Per patch.
    pub patches: Vec<PatchResult>,
}

/// Summarises camera luminances (already in cd/m²) against the patches' measurements.
pub fn summarise(patches: &[PatchBox], camera: &[Option<f64>], range: (f64, f64)) -> ErrorSummary {
    let inside = |l: f64| l >= range.0 * (1.0 - 1e-9) && l <= range.1 * (1.0 + 1e-9);
    let results: Vec<PatchResult> = patches
        .iter()
        .zip(camera)
        .enumerate()
        .map(|(index, (p, &c))| PatchResult {
            index,
            condition: p.condition.clone(),
            measured: p.luminance,
            camera: c,
            relative_error: c.map_or(-1.0, |c| (c - p.luminance) / p.luminance),
            in_range: inside(p.luminance),
        })
        .collect();
    let stats = |want: bool| {
        let e: Vec<f64> = results
            .iter()
            .filter(|r| r.in_range == want)
            .map(|r| r.relative_error.abs())
            .collect();
        let mean = (!e.is_empty()).then(|| e.iter().sum::<f64>() / e.len() as f64);
        (e.len(), mean, e.iter().copied().fold(0.0, f64::max))
    };
    let (n_in, mean_in, max_in) = stats(true);
    let (n_out, mean_out, _) = stats(false);
    ErrorSummary {
        range,
        patches_in_range: n_in,
        mean_relative_error_in_range: mean_in.unwrap_or(0.0),
        max_relative_error_in_range: max_in,
        patches_out_of_range: n_out,
        mean_relative_error_out_of_range: mean_out,
        patches: results,
    }
}

/// The result of [`absolute_calibration`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AbsoluteReport {
    /// cd/m² per unit of relative value.
    pub scale: f64,
    /// The errors after scaling.
    pub errors: ErrorSummary,
}

/// Finds the scale from the patches inside `range` (default: every patch's luminance range) and
/// reports every patch's error. `values[i]` is patch `i`'s mean relative value (`None`: no usable
/// value).
pub fn absolute_calibration(
    patches: &[PatchBox],
    values: &[Option<f64>],
    range: Option<(f64, f64)>,
) -> Result<AbsoluteReport> {
    if patches.is_empty() || patches.len() != values.len() {
        return Err(PhotometricError::Parameter(format!(
            "{} patches with {} camera values",
            patches.len(),
            values.len()
        )));
    }
    let range = match range {
        Some((lo, hi)) if lo > 0.0 && hi >= lo && hi.is_finite() => (lo, hi),
        Some((lo, hi)) => {
            return Err(PhotometricError::Parameter(format!(
                "calibrated range {lo}..{hi} cd/m² must be positive and increasing"
            )))
        }
        None => patches.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
            (a.min(p.luminance), b.max(p.luminance))
        }),
    };
    let inside = |l: f64| l >= range.0 * (1.0 - 1e-9) && l <= range.1 * (1.0 + 1e-9);
    let pairs: Vec<(f64, f64)> = patches
        .iter()
        .zip(values)
        .filter(|(p, _)| inside(p.luminance))
        .filter_map(|(p, v)| v.map(|v| (v, p.luminance)))
        .collect();
    if pairs.is_empty() {
        return Err(PhotometricError::Degenerate(format!(
            "no patch with a usable camera value lies in the calibrated range {}..{} cd/m²",
            range.0, range.1
        )));
    }
    let scale = optimal_scale(&pairs)?;
    let camera: Vec<Option<f64>> = values
        .iter()
        .map(|v| v.filter(|v| v.is_finite() && *v > 0.0).map(|v| v * scale))
        .collect();
    Ok(AbsoluteReport {
        scale,
        errors: summarise(patches, &camera, range),
    })
}

/// How [`calibrate_patches`] turns patch readings into cd/m².
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PatchOptions {
    /// `None` (default): one scale (the seed's absolute calibration of a recovered response);
    /// `Some(model)`: a parametric fit of the readings (codes) to the measured luminance.
    pub model: Option<Model>,
    /// The calibrated luminance range, cd/m² (default: every patch's, or for a fit the range
    /// of the patches it used).
    pub range: Option<(f64, f64)>,
}

/// What [`calibrate_patches`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct PatchCalibration {
    /// The calibration file's content (notes: what is outside the calibrated range).
    pub calibration: Calibration,
    /// The errors against the patches, inside and outside the calibrated range.
    pub errors: ErrorSummary,
    /// One row per patch for Figures 4–5 and Table 1.
    pub rows: Vec<Row>,
    /// cd/m² per unit of relative value (`None` for a fit).
    pub scale: Option<f64>,
}

/// The absolute calibration protocol (seed §3.3–§4.4): `values[i]` is patch `i`'s mean camera
/// value (relative radiance, or decoded codes for a fit), `codes[i]` its mean camera output for
/// the table (`None` where not known). With a model, the patches inside the range are fitted and
/// every patch's luminance comes from the fit; without one, the scale of
/// [`absolute_calibration`] applies to `response` (the recovered response, `None` for radiance
/// maps). `encoding` is the one the calibration file records.
pub fn calibrate_patches(
    patches: &[PatchBox],
    values: &[Option<f64>],
    codes: &[Option<f64>],
    encoding: &Encoding,
    response: Option<&Response>,
    opts: &PatchOptions,
) -> Result<PatchCalibration> {
    if codes.len() != values.len() {
        return Err(PhotometricError::Parameter(format!(
            "{} camera values with {} camera outputs",
            values.len(),
            codes.len()
        )));
    }
    let row = |measured: f64, code: Option<f64>, recovered, fitted| Row {
        measured,
        code,
        recovered,
        fitted,
    };
    let (mut calibration, errors, rows, scale) = match opts.model {
        Some(model) => {
            let inside = |l: f64| opts.range.is_none_or(|(lo, hi)| l >= lo && l <= hi);
            let points: Vec<Point> = patches
                .iter()
                .zip(values)
                .filter(|(p, _)| inside(p.luminance))
                .filter_map(|(p, v)| {
                    v.map(|code| Point {
                        code,
                        luminance: p.luminance,
                    })
                })
                .collect();
            let f = fit(model, &points).map_err(|e| {
                PhotometricError::Parameter(format!(
                    "fitting {} patches in range: {e}",
                    points.len()
                ))
            })?;
            let camera: Vec<Option<f64>> = values
                .iter()
                .map(|v| v.and_then(|c| f.luminance(c)))
                .collect();
            let range = opts.range.unwrap_or(f.luminance_range);
            let errors = summarise(patches, &camera, range);
            let rows = patches
                .iter()
                .zip(codes)
                .zip(&camera)
                .map(|((p, &c), &l)| row(p.luminance, c, None, l))
                .collect();
            let mut cal = Calibration::from_fit(encoding, &f);
            cal.luminance_range = [range.0, range.1];
            cal.mean_relative_error = errors.mean_relative_error_in_range;
            (cal, errors, rows, None)
        }
        None => {
            let r = absolute_calibration(patches, values, opts.range)?;
            let rows = r
                .errors
                .patches
                .iter()
                .zip(codes)
                .map(|(p, &c)| row(p.measured, c, p.camera, None))
                .collect();
            let cal = Calibration::from_response(
                encoding,
                response,
                r.scale,
                r.errors.range,
                patches.len(),
                r.errors.mean_relative_error_in_range,
            );
            (cal, r.errors, rows, Some(r.scale))
        }
    };
    if let Some(e) = errors.mean_relative_error_out_of_range {
        calibration.notes.push(format!(
            "outside the calibrated range: {} patches, mean relative error {:.1}%",
            errors.patches_out_of_range,
            100.0 * e
        ));
    }
    Ok(PatchCalibration {
        calibration,
        errors,
        rows,
        scale,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patch(l: f64) -> PatchBox {
        PatchBox {
            condition: "a".into(),
            x: 0,
            y: 0,
            w: 1,
            h: 1,
            luminance: l,
        }
    }

    #[test]
    fn the_protocol_scales_a_response_or_fits_the_codes() {
        // Relative values exactly L/10, one patch far outside the range and 20 % off: the scale
        // is 10, the range's error 0, the outsider's 20 %, and the file says so.
        let ps: Vec<PatchBox> = [10.0, 20.0, 40.0, 1000.0].map(patch).to_vec();
        let values = [Some(1.0), Some(2.0), Some(4.0), Some(120.0)];
        let codes = [Some(3.0), None, Some(5.0), None];
        let enc = Encoding::Linear { bits: 12 };
        let opts = PatchOptions {
            range: Some((5.0, 50.0)),
            ..Default::default()
        };
        let r = calibrate_patches(&ps, &values, &codes, &enc, None, &opts).unwrap();
        assert!((r.scale.unwrap() - 10.0).abs() < 1e-12);
        assert!((r.calibration.scale - 10.0).abs() < 1e-12);
        assert!(r.errors.mean_relative_error_in_range < 1e-12);
        assert!((r.errors.mean_relative_error_out_of_range.unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(r.rows.len(), 4);
        assert_eq!((r.rows[0].code, r.rows[1].code), (Some(3.0), None));
        assert!((r.rows[3].recovered.unwrap() - 1200.0).abs() < 1e-9);
        assert!(r.calibration.notes[0].contains("outside the calibrated range: 1 patches"));

        // Codes exactly 2·L + 5 fitted linearly inside the range; the fit's prediction for the
        // outsider (code 2·1000 + 5) is exact too, and there is no scale.
        let values: Vec<Option<f64>> = ps.iter().map(|p| Some(2.0 * p.luminance + 5.0)).collect();
        let fit = PatchOptions {
            model: Some(Model::Linear),
            ..opts
        };
        let r = calibrate_patches(&ps, &values, &values, &enc, None, &fit).unwrap();
        assert_eq!(r.scale, None);
        let f = r.calibration.fit.as_ref().unwrap();
        assert!(
            (f.a - 2.0).abs() < 1e-9 && (f.b - 5.0).abs() < 1e-9,
            "{f:?}"
        );
        assert!((r.rows[3].fitted.unwrap() - 1000.0).abs() < 1e-6);
        assert_eq!(r.calibration.luminance_range, [5.0, 50.0]);
        // Mismatched lengths are refused.
        assert!(calibrate_patches(&ps, &values, &codes[..2], &enc, None, &fit).is_err());
    }

    #[test]
    fn scale_minimises_the_squared_relative_error() {
        let pairs = [(1.0, 10.0), (2.2, 20.0), (3.9, 40.0)];
        let s = optimal_scale(&pairs).unwrap();
        let cost = |s: f64| -> f64 { pairs.iter().map(|(v, l)| ((s * v - l) / l).powi(2)).sum() };
        assert!(cost(s) <= cost(s * 1.001) && cost(s) <= cost(s * 0.999));
        let ps: Vec<PatchBox> = [10.0, 20.0, 40.0, 1000.0].map(patch).to_vec();
        let r = absolute_calibration(
            &ps,
            &[Some(1.0), Some(2.0), Some(4.0), Some(50.0)],
            Some((5.0, 50.0)),
        )
        .unwrap();
        assert!((r.scale - 10.0).abs() < 1e-12);
        assert!(r.errors.mean_relative_error_in_range < 1e-12);
        assert_eq!(r.errors.patches_out_of_range, 1);
        assert!((r.errors.mean_relative_error_out_of_range.unwrap() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn boxes_outside_the_image_and_bad_rows_are_refused() {
        let p = PatchBox {
            x: 8,
            w: 4,
            ..patch(1.0)
        };
        let e = check_box(3, &p, 10, 10).unwrap_err().to_string();
        assert!(e.contains("patch 3") && e.contains("outside"), "{e}");
        let path = Path::new("patches.csv");
        let h = "condition,x,y,w,h,luminance\n";
        for (body, needle) in [
            ("a,0,0,2,2,-3\n", "positive"),
            ("a,0,0,2,2,0\n", "positive"),
            ("a,0,0,0,2,3\n", "empty"),
            ("a,-1,0,2,2,3\n", "whole number"),
            ("a,0,0,2,2\n", "6 fields"),
        ] {
            let e = parse_patches(&format!("{h}{body}"), path)
                .unwrap_err()
                .to_string();
            assert!(e.contains("patches.csv:2") && e.contains(needle), "{e}");
        }
    }
}
