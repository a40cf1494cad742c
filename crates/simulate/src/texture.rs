//! Deterministic procedural textures: a lattice hash and smooth value noise. The built-in
//! scenes use them, and tests and benchmarks build synthetic scenes from them.

/// A hash of a lattice point and a salt, uniform in [0, 1) (SplitMix64's finaliser).
pub fn hash01(ix: i64, iy: i64, salt: u64) -> f64 {
    let mut z = (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ salt.wrapping_mul(0x1656_67B1_9E37_79F9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1): [`hash01`] at the integer lattice, interpolated with a
/// smoothstep. Scale the coordinates to set the feature size (`value_noise(x / 8.0, …)` has
/// features about 8 units apart).
pub fn value_noise(x: f64, y: f64, salt: u64) -> f64 {
    let (fx, fy) = (x.floor(), y.floor());
    let (ix, iy) = (fx as i64, fy as i64);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (tx, ty) = (s(x - fx), s(y - fy));
    let a = hash01(ix, iy, salt) * (1.0 - tx) + hash01(ix + 1, iy, salt) * tx;
    let b = hash01(ix, iy + 1, salt) * (1.0 - tx) + hash01(ix + 1, iy + 1, salt) * tx;
    a * (1.0 - ty) + b * ty
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_is_uniform_and_noise_interpolates_it() {
        let n = 100_000;
        let mean: f64 = (0..n).map(|i| hash01(i, 7, 3)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
        assert!((0..n).all(|i| (0.0..1.0).contains(&hash01(i, -i, 1))));
        assert_eq!(
            value_noise(3.0, 4.0, 9),
            hash01(3, 4, 9),
            "lattice points are the hash"
        );
        let mid = value_noise(3.5, 4.0, 9);
        assert!((mid - 0.5 * (hash01(3, 4, 9) + hash01(4, 4, 9))).abs() < 1e-12);
    }
}
