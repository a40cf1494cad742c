//! The plain operator of OpenCV's `Tonemap(gamma)`: min–max normalise all values to [0, 1], then
//! `x^(1/γ)`. Used for OpenCV-parity checks and quick looks.

use hdrkit_core::Radiance;
use rayon::prelude::*;

/// Min–max normalises every value (all channels together) and applies `x^(1/gamma)`.
/// Non-finite values become 0. A constant image maps to 0.
pub fn gamma_minmax(img: &Radiance, gamma: f32) -> Radiance {
    let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
    let (lo, hi) = img
        .data()
        .par_iter()
        .map(|&v| (finite(v), finite(v)))
        .reduce(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        );
    let range = hi - lo;
    let inv_g = 1.0 / gamma;
    let mut out = img.clone();
    out.data_mut().par_iter_mut().for_each(|v| {
        let x = if range > 0.0 {
            (finite(*v) - lo) / range
        } else {
            0.0
        };
        *v = x.powf(inv_g);
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_then_applies_gamma() {
        let img = Radiance::from_vec(3, 1, 1, vec![1.0, 2.0, 5.0]).unwrap();
        let out = gamma_minmax(&img, 2.0);
        assert_eq!(out.data(), &[0.0, 0.5, 1.0]);
    }
}
