//! Equivalent exposures of the four polarizers (seed Eq. 7).
//!
//! Light of irradiance `I₀`, degree of polarization `d` and angle `θ` reaches the pixel behind the
//! polarizer at `αᵢ` with `Iᵢ = ½·I₀·(1 + d·cos(2θ − 2αᵢ))` (Malus, seed Eq. 1), so over an
//! exposure `t₀` that pixel collects `I₀·tᵢ` with
//!
//! ```text
//! t₁, t₃ = t₀/2 · (1 ± d·cos 2θ)      (0°, 90°)
//! t₂, t₄ = t₀/2 · (1 ± d·sin 2θ)      (45°, 135°)
//! ```
//!
//! Pairs of opposite polarizers always sum to `t₀` (`t₁ + t₃ = t₂ + t₄ = t₀`, seed Eq. 15).

use crate::angles::AngleRadiance;
use crate::error::{PolarError, Result};
use hdrkit_core::{Image, Radiance};
use rayon::prelude::*;

/// The equivalent exposure times `[t₁, t₂, t₃, t₄]` (polarizers 0°, 45°, 90°, 135°) of a unit
/// exposed for `t0` under light of degree of polarization `d` (0..=1) and angle `theta` (radians,
/// any value; only `2θ` matters), seed Eq. 7.
pub fn equivalent_exposures(t0: f64, d: f64, theta: f64) -> [f64; 4] {
    let (s, c) = (2.0 * theta).sin_cos();
    let h = 0.5 * t0;
    [
        h * (1.0 + d * c),
        h * (1.0 + d * s),
        h * (1.0 - d * c),
        h * (1.0 - d * s),
    ]
}

/// The ratio `t_max / t_min` of the four equivalent exposures of a unit (the exposure spread that
/// seed Eq. 9 turns into dynamic range): `(1 + d·m)/(1 − d·m)` with `m = max(|cos 2θ|, |sin 2θ|)`.
/// Infinite for `d·m = 1` (one polarizer fully blocks the light).
pub fn exposure_ratio(d: f64, theta: f64) -> f64 {
    let (s, c) = (2.0 * theta).sin_cos();
    let m = d * c.abs().max(s.abs());
    (1.0 + m) / (1.0 - m)
}

/// Per-pixel equivalent exposure maps `t₁..t₄` (as four planes, 0°, 45°, 90°, 135°) for DoP and
/// AoP maps of the same size and channel count (AoP in radians); `t0` > 0. Rows run in parallel.
pub fn equivalent_exposure_maps(
    t0: f64,
    dop: &Image<f32>,
    aop: &Image<f32>,
) -> Result<AngleRadiance> {
    if !(t0.is_finite() && t0 > 0.0) {
        return Err(PolarError::Parameter(format!(
            "exposure time t0 = {t0} is not a positive finite number"
        )));
    }
    crate::range::check_maps(dop, aop)?;
    let n = dop.data().len();
    let mut t: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0f32; n]);
    let [a, b, c, e] = &mut t;
    a.par_iter_mut()
        .zip(b.par_iter_mut())
        .zip(c.par_iter_mut())
        .zip(e.par_iter_mut())
        .zip(dop.data().par_iter().zip(aop.data().par_iter()))
        .for_each(|((((a, b), c), e), (&d, &th))| {
            let v = equivalent_exposures(t0, f64::from(d), f64::from(th));
            (*a, *b, *c, *e) = (v[0] as f32, v[1] as f32, v[2] as f32, v[3] as f32);
        });
    let (w, h, ch) = (dop.width(), dop.height(), dop.channels());
    let planes = t.map(|v| Radiance::from_vec(w, h, ch, v));
    let [p0, p1, p2, p3] = planes;
    AngleRadiance::new([p0?, p1?, p2?, p3?])
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn eq7_by_hand() {
        // d = 0.5, θ = 30°: cos 60° = 0.5, sin 60° = √3/2; t0 = 2 so t0/2 = 1.
        let t = equivalent_exposures(2.0, 0.5, PI / 6.0);
        let s = 3f64.sqrt() / 2.0;
        assert!(close(t[0], 1.25), "{t:?}");
        assert!(close(t[1], 1.0 + 0.5 * s), "{t:?}");
        assert!(close(t[2], 0.75), "{t:?}");
        assert!(close(t[3], 1.0 - 0.5 * s), "{t:?}");
        // Fully polarized at 0°: the 0° pixel sees everything, the 90° pixel nothing.
        let t = equivalent_exposures(1.0, 1.0, 0.0);
        assert!(close(t[0], 1.0) && close(t[2], 0.0) && close(t[1], 0.5) && close(t[3], 0.5));
        // Unpolarized: every polarizer passes half.
        assert!(equivalent_exposures(4.0, 0.0, 1.234)
            .iter()
            .all(|&v| close(v, 2.0)));
    }

    #[test]
    fn eq7_is_malus_with_the_polarizer_angles() {
        for &(d, th) in &[(0.3, 0.2), (0.9, -1.1), (0.55, 2.9)] {
            let t = equivalent_exposures(1.0, d, th);
            for (i, a) in crate::ANGLES_DEG.iter().enumerate() {
                let malus = 0.5 * (1.0 + d * (2.0 * th - 2.0 * a.to_radians()).cos());
                assert!(close(t[i], malus), "{i}: {} vs {malus}", t[i]);
            }
            assert!(close(t[0] + t[2], 1.0) && close(t[1] + t[3], 1.0));
            let (mx, mn) = t
                .iter()
                .fold((0f64, 1f64), |(a, b), &v| (a.max(v), b.min(v)));
            assert!((exposure_ratio(d, th) - mx / mn).abs() < 1e-9);
        }
    }

    #[test]
    fn maps_match_the_scalar_formula() {
        let dop = Image::from_vec(2, 1, 1, vec![0.2f32, 0.8]).unwrap();
        let aop = Image::from_vec(2, 1, 1, vec![0.3f32, 2.0]).unwrap();
        let m = equivalent_exposure_maps(0.01, &dop, &aop).unwrap();
        for x in 0..2 {
            let t = equivalent_exposures(0.01, dop.data()[x].into(), aop.data()[x].into());
            for (plane, ti) in m.planes().iter().zip(t) {
                assert!((f64::from(plane.data()[x]) - ti).abs() < 1e-8);
            }
        }
        assert!(equivalent_exposure_maps(0.0, &dop, &aop).is_err());
    }
}
