//! Forward camera response curves f: normalised exposure → normalised code.

use crate::error::{Result, SimError};
use hdrkit_core::Response;

/// Base gamma of [`Curve::Filmic`]: the S-curve is applied to `x^(1/FILMIC_GAMMA)`.
pub const FILMIC_GAMMA: f64 = 2.2;

/// Contrast [`Curve::parse`] gives `filmic` without a number.
pub const FILMIC_DEFAULT_CONTRAST: f64 = 1.6;

/// A forward camera response `y = f(x)`: normalised exposure `x ∈ [0, 1]` (1 = the exposure that
/// saturates the sensor) to normalised code `y ∈ [0, 1]` (1 = the largest code). `x ≥ 1` gives 1.
///
/// Every curve is continuous, non-decreasing, with `f(0) = 0` and `f(1) = 1`, so the camera's
/// quantiser maps `x = 1` to the top code.
#[derive(Clone, Debug, PartialEq)]
pub enum Curve {
    /// `y = x`: a raw sensor.
    Linear,
    /// `y = x^(1/γ)`, γ > 0 (γ = 2.2 is the classic display gamma).
    Gamma(f64),
    /// The sRGB transfer function of IEC 61966-2-1: `12.92·x` for `x ≤ 0.0031308`, else
    /// `1.055·x^(1/2.4) − 0.055`.
    Srgb,
    /// A smooth S-shaped "film-like" curve with a toe and a shoulder: with `u = x^(1/2.2)`,
    /// `y = u^c / (u^c + (1 − u)^c)` for the contrast `c > 0`. `c = 1` is plain gamma 2.2; larger
    /// `c` crushes shadows and compresses highlights (zero slope at both ends for `c > 1`), like
    /// the tone curves of consumer cameras.
    Filmic(f64),
    /// A measured **inverse** response f⁻¹ (code → relative exposure), e.g. read from a CSV or
    /// produced by a calibration, used as the camera's curve. It is made monotone (running
    /// maximum), normalised so that its top code is `x = 1`, and inverted by linear
    /// interpolation; exposures below the table's value at code 0 give code 0. A one-channel table
    /// serves every channel; otherwise channel `c` uses table `c`.
    Table(Response),
    /// An **inverse** response given as a polynomial on the normalised code (Mitsunaga & Nayar's
    /// model, REFERENCE §1.3): `x = p(y) / p(1)` with `p(y) = Σ_n c_n yⁿ`, coefficients `c_0, c_1, …`
    /// in increasing power. `p` must be strictly increasing on `[0, 1]` with `p(0) ≥ 0` (checked
    /// on a grid of 4097 codes); the forward curve inverts it numerically (bracketed Newton, to
    /// about 1e-15). A positive `c_0` is an exposure floor: exposures below `p(0)/p(1)` give code
    /// 0. Gives a ground truth of known polynomial order.
    Polynomial(Vec<f64>),
    /// A sigmoid in log exposure — the shape of film's characteristic curve and of many camera
    /// tone curves, with a long toe and a long shoulder: `S(x) = x^c / (x^c + x_m^c)` with
    /// `x_m = 2^(−centre)`, normalised `y = S(x)/S(1)`. `contrast` c > 0 is the slope in log
    /// exposure (`dS/d ln x = c/4` at the centre); `centre` is how many stops below saturation the
    /// curve's midpoint lies (≥ 0). Small c gives toes and shoulders spanning many stops.
    Sigmoid {
        /// Slope c in log exposure.
        contrast: f64,
        /// Stops below saturation of the midpoint.
        centre: f64,
    },
    /// A logarithmic sensor (log-encoding video cameras, logarithmic HDR pixels): linear near
    /// black, logarithmic above, `y = ln(1 + a·x)/ln(1 + a)` with `a = 2^stops − 1`, so the
    /// code range spans about `stops` stops of exposure (> 0).
    Log(f64),
}

impl Default for Curve {
    /// [`Curve::Srgb`].
    fn default() -> Self {
        Curve::Srgb
    }
}

impl Curve {
    /// Parses `linear`, `gamma` (2.2), `gamma:<γ>`, `srgb`, `filmic` (contrast 1.6),
    /// `filmic:<contrast>`, `sigmoid:<contrast>,<centre stops>` ([`Curve::Sigmoid`]),
    /// `log:<stops>` ([`Curve::Log`]) or `poly:<c0>,<c1>,…` (an inverse-response polynomial,
    /// [`Curve::Polynomial`]), case-insensitively. Tables are built with [`Curve::Table`] from a
    /// response read elsewhere (this crate does no file I/O).
    pub fn parse(spec: &str) -> Result<Curve> {
        let s = spec.trim().to_ascii_lowercase();
        let (name, arg) = match s.split_once(':') {
            Some((n, a)) => (n.trim(), Some(a.trim())),
            None => (s.as_str(), None),
        };
        let number = |a: &str| -> Result<f64> {
            a.parse::<f64>()
                .map_err(|_| SimError::UnknownCurve(spec.to_string()))
        };
        let curve = match (name, arg) {
            ("linear", None) => Curve::Linear,
            ("srgb", None) => Curve::Srgb,
            ("gamma", None) => Curve::Gamma(2.2),
            ("gamma", Some(a)) => Curve::Gamma(number(a)?),
            ("filmic", None) => Curve::Filmic(FILMIC_DEFAULT_CONTRAST),
            ("filmic", Some(a)) => Curve::Filmic(number(a)?),
            ("sigmoid", Some(a)) => match a.split_once(',') {
                Some((c, m)) => Curve::Sigmoid {
                    contrast: number(c.trim())?,
                    centre: number(m.trim())?,
                },
                None => return Err(SimError::UnknownCurve(spec.to_string())),
            },
            ("log", Some(a)) => Curve::Log(number(a)?),
            ("poly" | "polynomial", Some(a)) => Curve::Polynomial(
                a.split(',')
                    .map(|v| number(v.trim()))
                    .collect::<Result<Vec<f64>>>()?,
            ),
            _ => return Err(SimError::UnknownCurve(spec.to_string())),
        };
        curve.validate()?;
        Ok(curve)
    }

    /// The name [`Curve::parse`] reads back (`table` for a measured table, which it cannot).
    pub fn name(&self) -> String {
        match self {
            Curve::Linear => "linear".into(),
            Curve::Gamma(g) => format!("gamma:{g}"),
            Curve::Srgb => "srgb".into(),
            Curve::Filmic(c) => format!("filmic:{c}"),
            Curve::Table(_) => "table".into(),
            Curve::Sigmoid { contrast, centre } => format!("sigmoid:{contrast},{centre}"),
            Curve::Log(stops) => format!("log:{stops}"),
            Curve::Polynomial(c) => format!(
                "poly:{}",
                c.iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            ),
        }
    }

    /// Checks the parameters: γ and contrast finite and positive; a table whose top value is
    /// positive; a polynomial with finite coefficients that is strictly increasing on `[0, 1]`
    /// from `p(0) ≥ 0`.
    pub fn validate(&self) -> Result<()> {
        self.prepare().map(|_| ())
    }

    /// Forward response `f(x)` for channel `channel` (ignored except by multi-channel tables).
    /// Negative `x` gives 0 and `x ≥ 1` gives 1. For a table this prepares the inversion on every
    /// call (O(levels)); the camera prepares it once per image.
    pub fn forward(&self, x: f64, channel: usize) -> Result<f64> {
        Ok(self.prepare()?.forward(x, channel))
    }

    /// Inverse response `f⁻¹(y)`: the normalised exposure whose code is `y ∈ [0, 1]` (clamped).
    /// For a table this is the monotone, normalised table interpolated at `y·(levels − 1)`.
    pub fn inverse(&self, y: f64, channel: usize) -> Result<f64> {
        Ok(self.prepare()?.inverse(y, channel))
    }

    /// The true inverse response as hdrkit's calibrations report it, laid out over `2^bits`
    /// codes for `channels` channels: entry `z` is `f⁻¹(z / (M − 1))` divided by
    /// `f⁻¹((M/2) / (M − 1))`, so the middle code `M/2` maps to 1 (the Debevec/OpenCV gauge).
    ///
    /// A camera with a black level reports a different table; see [`crate::Camera::inverse_response`].
    pub fn inverse_response(&self, bits: u8, channels: usize) -> Result<Response> {
        inverse_table(&self.prepare()?, bits, channels, 0)
    }

    pub(crate) fn prepare(&self) -> Result<Prepared> {
        let positive = |v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(SimError::Parameter(format!(
                    "{what} must be a positive finite number, got {v}"
                )))
            }
        };
        Ok(match self {
            Curve::Linear => Prepared::Linear,
            Curve::Gamma(g) => Prepared::Gamma(positive(*g, "gamma")?),
            Curve::Srgb => Prepared::Srgb,
            Curve::Filmic(c) => Prepared::Filmic(positive(*c, "filmic contrast")?),
            Curve::Table(r) => {
                let tables = r
                    .tables()
                    .iter()
                    .enumerate()
                    .map(|(c, t)| {
                        let mut m = Vec::with_capacity(t.len());
                        let mut run = 0.0f64;
                        for &v in t {
                            run = run.max(v);
                            m.push(run);
                        }
                        let top = run;
                        if top <= 0.0 {
                            return Err(SimError::Parameter(format!(
                                "response table channel {c} has no positive value"
                            )));
                        }
                        m.iter_mut().for_each(|v| *v /= top);
                        Ok(m)
                    })
                    .collect::<Result<Vec<_>>>()?;
                Prepared::Table(tables)
            }
            Curve::Polynomial(c) => Prepared::Polynomial(PolyCurve::new(c)?),
            Curve::Sigmoid { contrast, centre } => {
                let c = positive(*contrast, "sigmoid contrast")?;
                if !(centre.is_finite() && *centre >= 0.0 && *centre <= 64.0) {
                    return Err(SimError::Parameter(format!(
                        "sigmoid centre must be 0..=64 stops below saturation, got {centre}"
                    )));
                }
                let xm = (-centre).exp2();
                Prepared::Sigmoid {
                    c,
                    xm_c: xm.powf(c),
                    top: 1.0 / (1.0 + xm.powf(c)),
                }
            }
            Curve::Log(stops) => {
                let s = positive(*stops, "log sensor stops")?;
                if s > 64.0 {
                    return Err(SimError::Parameter(format!(
                        "a log sensor spans at most 64 stops, got {s}"
                    )));
                }
                Prepared::Log(s.exp2() - 1.0)
            }
        })
    }
}

/// Builds the gauge-normalised inverse table of `curve` over `2^bits` codes with a black level.
pub(crate) fn inverse_table(
    curve: &Prepared,
    bits: u8,
    channels: usize,
    black: u16,
) -> Result<Response> {
    if !(1..=16).contains(&bits) {
        return Err(SimError::Parameter(format!(
            "bit depth {bits} is outside 1..=16"
        )));
    }
    if channels == 0 {
        return Err(SimError::Channels(
            "a response needs at least one channel".into(),
        ));
    }
    curve.check_channels(channels)?;
    let levels = 1usize << bits;
    let top = (levels - 1) as f64;
    let mid = levels / 2;
    let black = f64::from(black);
    if black >= mid as f64 {
        return Err(SimError::Parameter(format!(
            "black level {black} is not below the middle code {mid}"
        )));
    }
    let span = top - black;
    let tables = (0..channels)
        .map(|c| {
            let raw: Vec<f64> = (0..levels)
                .map(|z| curve.inverse(((z as f64 - black) / span).clamp(0.0, 1.0), c))
                .collect();
            let gauge = raw[mid];
            if gauge.is_nan() || gauge <= 0.0 {
                return Err(SimError::Parameter(format!(
                    "the curve maps the middle code {mid} to zero exposure; it has no gauge"
                )));
            }
            Ok(raw.into_iter().map(|v| v / gauge).collect())
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Response::new(bits, tables)?)
}

/// A curve ready for evaluation (tables made monotone and normalised).
#[derive(Clone, Debug)]
pub(crate) enum Prepared {
    Linear,
    Gamma(f64),
    Srgb,
    Filmic(f64),
    Table(Vec<Vec<f64>>),
    Polynomial(PolyCurve),
    /// `S(x) = x^c/(x^c + xm_c)`, `top = S(1)`.
    Sigmoid {
        c: f64,
        xm_c: f64,
        top: f64,
    },
    /// `a` of `ln(1 + a·x)/ln(1 + a)`.
    Log(f64),
}

/// Grid intervals of [`PolyCurve`]'s bracketing table.
const POLY_GRID: usize = 4096;

/// An inverse-response polynomial normalised to `p(1) = 1`, with its values on a grid of codes
/// (the brackets of the numerical inversion).
#[derive(Clone, Debug)]
pub(crate) struct PolyCurve {
    /// Coefficients in increasing power, divided by `p(1)`.
    c: Vec<f64>,
    /// `p(k / POLY_GRID)` for `k = 0..=POLY_GRID`.
    grid: Vec<f64>,
}

impl PolyCurve {
    fn new(c: &[f64]) -> Result<PolyCurve> {
        if c.len() < 2 || c.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Parameter(format!(
                "a response polynomial needs at least two finite coefficients, got {c:?}"
            )));
        }
        let top: f64 = c.iter().sum();
        if !(top.is_finite() && top > 0.0) {
            return Err(SimError::Parameter(format!(
                "the response polynomial {c:?} is not positive at code 1"
            )));
        }
        let c: Vec<f64> = c.iter().map(|v| v / top).collect();
        let grid: Vec<f64> = (0..=POLY_GRID)
            .map(|k| horner(&c, k as f64 / POLY_GRID as f64))
            .collect();
        if grid[0] < 0.0 {
            return Err(SimError::Parameter(format!(
                "the response polynomial is negative at code 0 ({})",
                grid[0]
            )));
        }
        if let Some(k) = grid.windows(2).position(|w| w[1] <= w[0]) {
            return Err(SimError::Parameter(format!(
                "the response polynomial is not increasing near code {:.4}",
                k as f64 / POLY_GRID as f64
            )));
        }
        Ok(PolyCurve { c, grid })
    }

    /// `p(y)` and `p'(y)`.
    fn eval(&self, y: f64) -> (f64, f64) {
        let (mut v, mut d) = (0.0, 0.0);
        for &a in self.c.iter().rev() {
            d = d * y + v;
            v = v * y + a;
        }
        (v, d)
    }

    /// The code `y ∈ [0, 1]` with `p(y) = x`, for `p(0) < x < 1`: bracketed by the grid, then
    /// Newton steps kept inside the bracket (bisection when a step would leave it).
    fn solve(&self, x: f64) -> f64 {
        let g = &self.grid;
        let k = g.partition_point(|&v| v < x).clamp(1, POLY_GRID);
        let step = 1.0 / POLY_GRID as f64;
        let (mut lo, mut hi) = ((k - 1) as f64 * step, k as f64 * step);
        let mut y = lo + step * ((x - g[k - 1]) / (g[k] - g[k - 1])).clamp(0.0, 1.0);
        for _ in 0..60 {
            let (v, d) = self.eval(y);
            let r = v - x;
            if r == 0.0 {
                break;
            }
            if r > 0.0 {
                hi = y;
            } else {
                lo = y;
            }
            let newton = y - r / d;
            let next = if d > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - y).abs() <= 1e-16 || hi - lo <= 1e-16 {
                y = next;
                break;
            }
            y = next;
        }
        y.clamp(0.0, 1.0)
    }
}

/// `Σ c_n yⁿ` by Horner's rule.
fn horner(c: &[f64], y: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &a| acc * y + a)
}

impl Prepared {
    /// Fails when a multi-channel table cannot serve `channels` channels.
    pub(crate) fn check_channels(&self, channels: usize) -> Result<()> {
        match self {
            Prepared::Table(t) if t.len() != 1 && t.len() != channels => {
                Err(SimError::Channels(format!(
                    "the response table has {} channels but {channels} are needed",
                    t.len()
                )))
            }
            _ => Ok(()),
        }
    }

    pub(crate) fn is_linear(&self) -> bool {
        matches!(self, Prepared::Linear)
    }

    #[inline]
    pub(crate) fn forward(&self, x: f64, channel: usize) -> f64 {
        if x.is_nan() || x <= 0.0 {
            return 0.0;
        }
        if x >= 1.0 {
            return 1.0;
        }
        match self {
            Prepared::Linear => x,
            Prepared::Gamma(g) => x.powf(1.0 / g),
            Prepared::Srgb => {
                if x <= 0.0031308 {
                    12.92 * x
                } else {
                    1.055 * x.powf(1.0 / 2.4) - 0.055
                }
            }
            Prepared::Filmic(c) => {
                let u = x.powf(1.0 / FILMIC_GAMMA);
                let a = u.powf(*c);
                a / (a + (1.0 - u).powf(*c))
            }
            Prepared::Table(t) => {
                let n = &t[channel.min(t.len() - 1)];
                // First code whose exposure reaches x; interpolate from the one before it.
                let k = n.partition_point(|&v| v < x);
                if k == 0 {
                    return 0.0;
                }
                if k >= n.len() {
                    return 1.0;
                }
                let f = (x - n[k - 1]) / (n[k] - n[k - 1]);
                ((k - 1) as f64 + f) / (n.len() - 1) as f64
            }
            Prepared::Polynomial(p) => {
                if x <= p.grid[0] {
                    0.0
                } else {
                    p.solve(x)
                }
            }
            Prepared::Sigmoid { c, xm_c, top } => {
                let a = x.powf(*c);
                a / (a + xm_c) / top
            }
            Prepared::Log(a) => (a * x).ln_1p() / a.ln_1p(),
        }
    }

    #[inline]
    pub(crate) fn inverse(&self, y: f64, channel: usize) -> f64 {
        let y = if y.is_nan() { 0.0 } else { y.clamp(0.0, 1.0) };
        match self {
            Prepared::Linear => y,
            Prepared::Gamma(g) => y.powf(*g),
            Prepared::Srgb => {
                if y <= 0.04045 {
                    y / 12.92
                } else {
                    ((y + 0.055) / 1.055).powf(2.4)
                }
            }
            Prepared::Filmic(c) => {
                if y >= 1.0 {
                    return 1.0;
                }
                let r = (y / (1.0 - y)).powf(1.0 / c);
                (r / (1.0 + r)).powf(FILMIC_GAMMA)
            }
            Prepared::Table(t) => {
                let n = &t[channel.min(t.len() - 1)];
                let s = y * (n.len() - 1) as f64;
                let i = (s.floor() as usize).min(n.len() - 2);
                let f = s - i as f64;
                n[i] * (1.0 - f) + n[i + 1] * f
            }
            Prepared::Polynomial(p) => horner(&p.c, y),
            Prepared::Sigmoid { c, xm_c, top } => {
                let s = y * top;
                if s >= 1.0 {
                    return 1.0;
                }
                (s * xm_c / (1.0 - s)).powf(1.0 / c).min(1.0)
            }
            Prepared::Log(a) => (y * a.ln_1p()).exp_m1() / a,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curves() -> Vec<Curve> {
        vec![
            Curve::Linear,
            Curve::Gamma(2.2),
            Curve::Gamma(1.8),
            Curve::Srgb,
            Curve::Filmic(1.6),
            Curve::Polynomial(vec![0.0, 0.3, 0.5, 0.2]),
            Curve::Sigmoid {
                contrast: 0.9,
                centre: 3.5,
            },
            Curve::Sigmoid {
                contrast: 2.5,
                centre: 0.0,
            },
            Curve::Log(12.0),
        ]
    }

    #[test]
    fn parse_round_trips_names() {
        for c in curves() {
            assert_eq!(Curve::parse(&c.name()).unwrap(), c);
        }
        assert_eq!(Curve::parse(" Gamma ").unwrap(), Curve::Gamma(2.2));
        assert_eq!(
            Curve::parse("filmic").unwrap(),
            Curve::Filmic(FILMIC_DEFAULT_CONTRAST)
        );
        assert!(matches!(
            Curve::parse("log"),
            Err(SimError::UnknownCurve(_))
        ));
        assert!(Curve::parse("gamma:x").is_err());
        assert!(matches!(
            Curve::parse("gamma:-1"),
            Err(SimError::Parameter(_))
        ));
    }

    #[test]
    fn curves_are_monotone_with_fixed_ends() {
        for c in curves() {
            let p = c.prepare().unwrap();
            assert_eq!(p.forward(0.0, 0), 0.0, "{c:?}");
            assert_eq!(p.forward(1.0, 0), 1.0, "{c:?}");
            assert_eq!(p.forward(3.0, 0), 1.0, "{c:?}");
            assert_eq!(p.forward(-1.0, 0), 0.0, "{c:?}");
            let mut last = 0.0;
            for i in 1..=1000 {
                let y = p.forward(i as f64 / 1000.0, 0);
                assert!(y >= last, "{c:?} not monotone at {i}");
                last = y;
            }
        }
    }

    #[test]
    fn inverse_undoes_forward() {
        for c in curves() {
            let p = c.prepare().unwrap();
            for i in 0..=200 {
                let x = i as f64 / 200.0;
                let back = p.inverse(p.forward(x, 0), 0);
                assert!((back - x).abs() < 1e-9, "{c:?}: x={x} back={back}");
            }
        }
    }

    #[test]
    fn srgb_matches_the_standard_at_known_points() {
        let p = Curve::Srgb.prepare().unwrap();
        // 18% grey encodes to ≈ 0.4614 (118/255); the linear segment joins at 0.0031308 → 0.04045.
        assert!((p.forward(0.18, 0) - 0.461356).abs() < 1e-5);
        assert!((p.forward(0.0031308, 0) - 0.04045).abs() < 1e-6);
        assert!((p.inverse(0.5, 0) - 0.214041).abs() < 1e-5);
    }

    #[test]
    fn inverse_response_uses_the_mid_code_gauge() {
        let r = Curve::Linear.inverse_response(8, 3).unwrap();
        let lin = Response::linear(8, 3).unwrap();
        assert_eq!(r.channels(), 3);
        for (a, b) in r
            .tables()
            .iter()
            .flatten()
            .zip(lin.tables().iter().flatten())
        {
            assert!((a - b).abs() < 1e-12);
        }
        let r = Curve::Gamma(2.2).inverse_response(10, 1).unwrap();
        assert_eq!(r.levels(), 1024);
        assert!((r.channel(0)[512] - 1.0).abs() < 1e-15);
        let expect = (1023.0f64 / 512.0).powf(2.2);
        assert!((r.channel(0)[1023] - expect).abs() < 1e-12);
        assert_eq!(r.channel(0)[0], 0.0);
    }

    #[test]
    fn a_table_curve_reproduces_the_curve_it_came_from() {
        // Invert the sRGB table: the forward curve of the table matches sRGB at the codes.
        let table = Curve::Srgb.inverse_response(8, 1).unwrap();
        let t = Curve::Table(table.clone()).prepare().unwrap();
        let s = Curve::Srgb.prepare().unwrap();
        for z in 0..256 {
            let y = z as f64 / 255.0;
            let x = s.inverse(y, 0);
            assert!((t.forward(x, 0) - y).abs() < 1e-9, "code {z}");
        }
        // And the table's own inverse response is the table itself.
        let again = Curve::Table(table.clone()).inverse_response(8, 1).unwrap();
        for z in 0..256 {
            assert!((again.channel(0)[z] - table.channel(0)[z]).abs() < 1e-12);
        }
    }

    #[test]
    fn table_curves_are_made_monotone_and_check_channels() {
        let mut t: Vec<f64> = (0..16).map(|z| z as f64 / 8.0).collect();
        t[5] = 0.1; // a dip from measurement noise
        let r = Response::new(4, vec![t.clone(), t.clone(), t]).unwrap();
        let c = Curve::Table(r);
        let p = c.prepare().unwrap();
        let mut last = 0.0;
        for i in 0..=100 {
            let y = p.forward(i as f64 / 100.0, 1);
            assert!(y >= last);
            last = y;
        }
        assert!(c.inverse_response(4, 1).is_err());
        assert!(c.inverse_response(4, 3).is_ok());
        assert!(
            Curve::Table(Response::new(1, vec![vec![0.0, 0.0]]).unwrap())
                .validate()
                .is_err()
        );
    }

    #[test]
    fn polynomial_curves_parse_validate_and_invert() {
        let c = Curve::parse("poly:0, 0.25,0.5,0.25").unwrap();
        assert_eq!(c, Curve::Polynomial(vec![0.0, 0.25, 0.5, 0.25]));
        assert_eq!(Curve::parse(&c.name()).unwrap(), c);
        // Coefficients are scaled to p(1) = 1; a positive c0 is an exposure floor.
        let p = Curve::Polynomial(vec![0.1, 0.9, 1.0]).prepare().unwrap();
        assert!((p.inverse(1.0, 0) - 1.0).abs() < 1e-15);
        assert!((p.inverse(0.0, 0) - 0.05).abs() < 1e-15);
        assert_eq!(p.forward(0.04, 0), 0.0);
        for i in 0..=1000 {
            let y = i as f64 / 1000.0;
            assert!((p.forward(p.inverse(y, 0), 0) - y).abs() < 1e-12, "y={y}");
        }
        // The table of an order-5 polynomial is the polynomial at the codes, mid code 1.
        let c5 = vec![0.0, 0.4, 0.2, 0.3, -0.2, 0.3];
        let r = Curve::Polynomial(c5.clone())
            .inverse_response(12, 1)
            .unwrap();
        let at = |y: f64| horner(&c5, y);
        for z in (0..4096).step_by(37) {
            let want = at(z as f64 / 4095.0) / at(2048.0 / 4095.0);
            assert!((r.channel(0)[z] - want).abs() < 1e-12, "code {z}");
        }
        for bad in [
            vec![0.0],
            vec![0.0, f64::NAN],
            vec![-0.1, 1.1],
            vec![0.0, 2.0, -2.0], // decreasing above 0.5
            vec![0.0, -1.0],
        ] {
            assert!(
                matches!(
                    Curve::Polynomial(bad.clone()).validate(),
                    Err(SimError::Parameter(_))
                ),
                "{bad:?}"
            );
        }
        assert!(Curve::parse("poly:0,x").is_err());
        assert!(Curve::parse("poly").is_err());
    }
}
