//! Parametric responses fitted directly to codes vs measured luminance (seed 001 §4.4).
//!
//! Models (`code` is the camera's output, decoded for linear encodings; `L` the luminance):
//!
//! - [`Model::Log`]: `code = a·log10(L) + b` (logarithmic sensors such as the HDRC);
//! - [`Model::Linear`]: `code = a·L + b` (linear or decoded mantissa/exponent sensors);
//! - [`Model::Gamma`]: `code = a·L^g + b` with `g > 0` (a power law with an offset).
//!
//! Every model is fitted by **least squares in code** (the sensor's noise is in code): Log and
//! Linear in closed form, Gamma by a closed-form (a, b) for each g and a golden-section search
//! over log g in [0.01, 10]. The fit's quality is reported in luminance, as the seed does: the
//! **mean relative error** `mean |L̂ − L| / L` of the inverted fit `L̂ = fit⁻¹(code)` over the
//! points. The inverse extrapolates beyond the fitted luminance range, and says so
//! ([`Prediction::extrapolated`]).

use crate::csv;
use crate::error::{PhotometricError, Result};
use std::path::Path;

/// A parametric response model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// `code = a·log10(L) + b`.
    Log,
    /// `code = a·L + b`.
    Linear,
    /// `code = a·L^g + b`.
    Gamma,
}

hdrkit_core::named_enum!(Model, "model", { Log => "log", Linear => "linear", Gamma => "gamma" });

impl Model {
    /// Parses `log` (or `log10`), `linear` or `gamma`, any case.
    pub fn parse(s: &str) -> Result<Model> {
        if s.trim().eq_ignore_ascii_case("log10") {
            return Ok(Model::Log);
        }
        s.parse().map_err(PhotometricError::Parameter)
    }
    /// Number of fitted parameters.
    pub fn parameters(&self) -> usize {
        match self {
            Model::Gamma => 3,
            _ => 2,
        }
    }
    /// The encoding a fit of this model reads its codes in when none is given: the 10-bit
    /// logarithmic sensor's for the log model, plain 16-bit codes for the others.
    pub fn default_encoding(&self) -> crate::Encoding {
        let spec = match self {
            Model::Log => "log10",
            Model::Linear | Model::Gamma => "linear16",
        };
        crate::Encoding::parse(spec).expect("a built-in encoding")
    }
    /// The formula, for reports.
    pub fn formula(&self) -> &'static str {
        match self {
            Model::Log => "code = a*log10(L) + b",
            Model::Linear => "code = a*L + b",
            Model::Gamma => "code = a*L^g + b",
        }
    }
}

/// One calibration point: a camera code (mean over a patch) and its measured luminance (cd/m²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// The camera's output.
    pub code: f64,
    /// Measured luminance, cd/m².
    pub luminance: f64,
}

/// A fitted response.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fit {
    /// The model.
    pub model: Model,
    /// Slope.
    pub a: f64,
    /// Offset.
    pub b: f64,
    /// Exponent (1 for Log and Linear).
    pub g: f64,
    /// Smallest and largest luminance fitted: outside them the inverse extrapolates.
    pub luminance_range: (f64, f64),
    /// Points fitted.
    pub points: usize,
    /// Root-mean-square residual in code.
    pub rms_code: f64,
    /// Mean of `|L̂ − L| / L` over the points, `L̂` the inverted fit.
    pub mean_relative_error: f64,
    /// Largest `|L̂ − L| / L`.
    pub max_relative_error: f64,
}

/// A luminance predicted from a code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// The luminance, `None` where the fit has no positive inverse there (e.g. a code below a
    /// linear fit's offset).
    pub luminance: Option<f64>,
    /// Whether it lies outside the fitted luminance range.
    pub extrapolated: bool,
}

impl Fit {
    /// The model's code for luminance `l`.
    pub fn code(&self, l: f64) -> f64 {
        match self.model {
            Model::Log => self.a * l.log10() + self.b,
            Model::Linear => self.a * l + self.b,
            Model::Gamma => self.a * l.powf(self.g) + self.b,
        }
    }

    /// The luminance whose model code is `code` (`None` where there is none).
    pub fn luminance(&self, code: f64) -> Option<f64> {
        let u = (code - self.b) / self.a;
        let l = match self.model {
            Model::Log => 10f64.powf(u),
            Model::Linear => u,
            Model::Gamma if u > 0.0 => u.powf(1.0 / self.g),
            Model::Gamma => return None,
        };
        (l.is_finite() && l > 0.0).then_some(l)
    }

    /// [`Fit::luminance`] with the extrapolation flag.
    pub fn predict(&self, code: f64) -> Prediction {
        let luminance = self.luminance(code);
        let (lo, hi) = self.luminance_range;
        // A relative tolerance: the range's own end points are not extrapolations.
        let extrapolated = luminance.is_none_or(|l| l < lo * (1.0 - 1e-9) || l > hi * (1.0 + 1e-9));
        Prediction {
            luminance,
            extrapolated,
        }
    }
}

/// A calibration point beside what the fit predicts for its code.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PointCheck {
    /// The camera's output.
    pub code: f64,
    /// Measured luminance, cd/m².
    pub luminance: f64,
    /// The fit's luminance for the code (see [`Prediction::luminance`]).
    pub predicted: Option<f64>,
    /// `(predicted − measured) / measured`.
    pub relative_error: Option<f64>,
    /// Whether the prediction lies outside the fitted range.
    pub extrapolated: bool,
}

impl Fit {
    /// Each point beside the fit's prediction for it.
    pub fn check(&self, points: &[Point]) -> Vec<PointCheck> {
        points
            .iter()
            .map(|p| {
                let pr = self.predict(p.code);
                PointCheck {
                    code: p.code,
                    luminance: p.luminance,
                    predicted: pr.luminance,
                    relative_error: pr.luminance.map(|l| (l - p.luminance) / p.luminance),
                    extrapolated: pr.extrapolated,
                }
            })
            .collect()
    }
}

/// Checks points: finite codes, positive finite luminance.
pub fn check_points(points: &[Point]) -> Result<()> {
    for (i, p) in points.iter().enumerate() {
        if !p.code.is_finite() {
            return Err(PhotometricError::Parameter(format!(
                "point {}: code {} is not a finite number",
                i + 1,
                p.code
            )));
        }
        if !(p.luminance.is_finite() && p.luminance > 0.0) {
            return Err(PhotometricError::Parameter(format!(
                "point {}: luminance {} cd/m² is not positive (a luminance-meter reading must be > 0)",
                i + 1,
                p.luminance
            )));
        }
    }
    Ok(())
}

/// Fits `model` to `points` (least squares in code; see the module documentation).
pub fn fit(model: Model, points: &[Point]) -> Result<Fit> {
    check_points(points)?;
    if points.len() < model.parameters() {
        return Err(PhotometricError::Degenerate(format!(
            "the {} model has {} parameters but only {} point(s) were given",
            model.name(),
            model.parameters(),
            points.len()
        )));
    }
    let lmin = points
        .iter()
        .map(|p| p.luminance)
        .fold(f64::INFINITY, f64::min);
    let lmax = points.iter().map(|p| p.luminance).fold(0.0, f64::max);
    if lmax <= lmin * (1.0 + 1e-12) {
        return Err(PhotometricError::Degenerate(format!(
            "every point has the same luminance {lmin} cd/m²: the slope is undetermined"
        )));
    }
    let codes: Vec<f64> = points.iter().map(|p| p.code).collect();
    let (a, b, g) = match model {
        Model::Log => {
            let u: Vec<f64> = points.iter().map(|p| p.luminance.log10()).collect();
            let (a, b, _) = line(&u, &codes);
            (a, b, 1.0)
        }
        Model::Linear => {
            let u: Vec<f64> = points.iter().map(|p| p.luminance).collect();
            let (a, b, _) = line(&u, &codes);
            (a, b, 1.0)
        }
        Model::Gamma => {
            let sse = |lg: f64| {
                let g = 10f64.powf(lg);
                let u: Vec<f64> = points.iter().map(|p| p.luminance.powf(g)).collect();
                line(&u, &codes)
            };
            // Coarse scan, then golden-section refinement around the best cell.
            let (lo, hi, n) = (-2.0f64, 1.0f64, 120);
            let step = (hi - lo) / n as f64;
            let best = (0..=n)
                .map(|i| lo + step * i as f64)
                .min_by(|x, y| sse(*x).2.total_cmp(&sse(*y).2))
                .unwrap_or(0.0);
            let (mut x0, mut x1) = ((best - step).max(lo), (best + step).min(hi));
            let r = 0.5 * (5f64.sqrt() - 1.0);
            for _ in 0..80 {
                let c = x1 - r * (x1 - x0);
                let d = x0 + r * (x1 - x0);
                if sse(c).2 < sse(d).2 {
                    x1 = d;
                } else {
                    x0 = c;
                }
            }
            let lg = 0.5 * (x0 + x1);
            let (a, b, _) = sse(lg);
            (a, b, 10f64.powf(lg))
        }
    };
    if !(a.is_finite() && b.is_finite() && a != 0.0) {
        return Err(PhotometricError::Degenerate(format!(
            "the {} fit has slope {a}: the codes do not change with luminance",
            model.name()
        )));
    }
    let mut f = Fit {
        model,
        a,
        b,
        g,
        luminance_range: (lmin, lmax),
        points: points.len(),
        rms_code: 0.0,
        mean_relative_error: 0.0,
        max_relative_error: 0.0,
    };
    let mut sq = 0.0;
    let (mut sum, mut max) = (0.0, 0.0f64);
    for p in points {
        sq += (f.code(p.luminance) - p.code).powi(2);
        let e = f
            .luminance(p.code)
            .map_or(1.0, |l| (l - p.luminance).abs() / p.luminance);
        sum += e;
        max = max.max(e);
    }
    f.rms_code = (sq / points.len() as f64).sqrt();
    f.mean_relative_error = sum / points.len() as f64;
    f.max_relative_error = max;
    Ok(f)
}

/// Least-squares line `y = a·x + b`: (a, b, sum of squared residuals).
fn line(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let a = sxy / sxx;
    let b = my - a * mx;
    let sse: f64 = x.iter().zip(y).map(|(u, v)| (a * u + b - v).powi(2)).sum();
    (a, b, if sse.is_finite() { sse } else { f64::INFINITY })
}

/// Reads a points CSV with the header `code,luminance` (cd/m²); `#` comments and blank lines are
/// skipped; every error names the file and line.
pub fn read_points(path: &Path) -> Result<Vec<Point>> {
    let text = hdrkit_io::inputs::read_to_string(path).map_err(|e| PhotometricError::File {
        path: path.into(),
        msg: e.to_string(),
    })?;
    parse_points(&text, path)
}

/// Parses the text of a points CSV (see [`read_points`]); `path` names it in errors.
pub fn parse_points(text: &str, path: &Path) -> Result<Vec<Point>> {
    hdrkit_io::csv::table(text, path, &["code", "luminance"], "point")?
        .into_iter()
        .map(|r| {
            Ok(Point {
                code: csv::number(path, r.line, r.fields[0], "code")?,
                luminance: csv::luminance(path, r.line, r.fields[1])?,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(f: impl Fn(f64) -> f64, ls: &[f64]) -> Vec<Point> {
        ls.iter()
            .map(|&l| Point {
                code: f(l),
                luminance: l,
            })
            .collect()
    }

    #[test]
    fn exact_models_are_recovered() {
        let ls = [0.5, 3.0, 20.0, 150.0, 900.0];
        let f = fit(Model::Log, &pts(|l| 80.0 * l.log10() + 340.0, &ls)).unwrap();
        assert!((f.a - 80.0).abs() < 1e-9 && (f.b - 340.0).abs() < 1e-9);
        assert!(f.mean_relative_error < 1e-9);
        let f = fit(Model::Linear, &pts(|l| 4.0 * l + 12.0, &ls)).unwrap();
        assert!((f.a - 4.0).abs() < 1e-9 && (f.b - 12.0).abs() < 1e-9);
        let f = fit(Model::Gamma, &pts(|l| 30.0 * l.powf(0.45) + 5.0, &ls)).unwrap();
        assert!((f.g - 0.45).abs() < 1e-4, "{f:?}");
        assert!(f.mean_relative_error < 1e-3, "{f:?}");
        let p = f.predict(f.code(5000.0));
        assert!(p.extrapolated && (p.luminance.unwrap() / 5000.0 - 1.0).abs() < 1e-3);
        assert!(!f.predict(f.code(20.0)).extrapolated);
    }

    #[test]
    fn bad_points_are_refused() {
        let one = [Point {
            code: 3.0,
            luminance: 1.0,
        }];
        assert!(fit(Model::Log, &one)
            .unwrap_err()
            .to_string()
            .contains("parameters"));
        let two = pts(|l| l, &[1.0, 2.0]);
        assert!(fit(Model::Gamma, &two).is_err());
        let same = pts(|l| l, &[2.0, 2.0, 2.0]);
        assert!(fit(Model::Linear, &same).is_err());
        let flat = pts(|_| 7.0, &[1.0, 2.0, 3.0]);
        assert!(fit(Model::Linear, &flat).is_err());
        let neg = [
            Point {
                code: 1.0,
                luminance: -1.0,
            },
            Point {
                code: 2.0,
                luminance: 1.0,
            },
        ];
        assert!(fit(Model::Linear, &neg)
            .unwrap_err()
            .to_string()
            .contains("positive"));
        let p = Path::new("p.csv");
        let e = parse_points("code,luminance\n400,5\n420,0\n", p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.csv:3") && e.contains("positive"), "{e}");
        assert!(parse_points("code,lum\n1,2\n", p).is_err());
        assert!(parse_points("code,luminance\n1,x\n", p).is_err());
    }
}
