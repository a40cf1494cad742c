//! Dynamic range of the polarization camera (seed §II.B, Eq. 8–9 and Table I).
//!
//! A calculation unit whose four pixels see the equivalent exposures `t₁..t₄` (Eq. 7) measures
//! irradiance over `[L_min/t_max, L_max/t_min]`, so its dynamic range is (Eq. 9)
//!
//! ```text
//! DR = 20·log10(L_max·t_max / (L_min·t_min))  dB,    gain = log2(t_max/t_min)  bits
//! ```
//!
//! with `L_max = 2^bits − 1` and `L_min = 1` (the smallest non-zero code of an ideal camera; this
//! is how the seed's 48.13 dB = 20·log10 255 for 8 bits arises). `t_max/t_min =
//! (1 + d·m)/(1 − d·m)` with `m = max(|cos 2θ|, |sin 2θ|)` ([`crate::exposure_ratio`]).
//!
//! **How dB are averaged.** For an *image* the seed takes "the mean of the dynamic ranges of all
//! its calculation units": [`unit_range_report`] averages per-unit dB. For **Table I** (angle
//! uniformly distributed) the bits are the mean ± standard deviation of `log2(t_max/t_min)` over
//! θ, but the printed dB are `20·log10(E_θ[t_max/t_min])`, the dB of the *mean exposure ratio*:
//! that reproduces 3.2 / 8.5 / 16.4 dB at d = 0.2 / 0.5 / 0.8, whereas the mean of per-θ dB
//! (= 6.02 × mean bits) gives 3.2 / 8.4 / 16.0. [`ExpectedGain`] carries both. The expectations
//! are exact integrals over θ (composite Simpson rule), not Monte Carlo.

use crate::error::{PolarError, Result};
use crate::exposure::exposure_ratio;
use hdrkit_core::Image;
use rayon::prelude::*;

/// Largest DoP used in per-unit ranges: `d·m = 1` would make `t_min = 0` and the range infinite;
/// real micro-polarizers (extinction ratios of a few hundred) never reach it. 0.999 caps the
/// exposure ratio at 1999 (≈ 11 bits).
pub const MAX_DOP_FOR_RANGE: f64 = 0.999;

/// The degrees of polarization of the seed's Table I rows.
pub const TABLE_I_DOPS: [f64; 3] = [0.2, 0.5, 0.8];

/// The camera bit depth of the seed's Table I.
pub const TABLE_I_BITS: u8 = 8;

/// Dynamic range of an ideal `bits`-bit camera without polarization, `20·log10(2^bits − 1)` dB
/// (`L_min = 1`): 48.13 dB at 8 bits.
pub fn base_dynamic_range_db(bits: u8) -> f64 {
    20.0 * (((1u64 << bits.min(32)) - 1) as f64).log10()
}

/// Gain of one unit in bits, `log2(t_max/t_min)`, for DoP `d` (clamped to
/// `0..=`[`MAX_DOP_FOR_RANGE`]) and AoP `theta` (radians).
pub fn unit_gain_bits(d: f64, theta: f64) -> f64 {
    exposure_ratio(d.clamp(0.0, MAX_DOP_FOR_RANGE), theta).log2()
}

/// Eq. 9 for one unit: `20·log10(L_max·t_max/(L_min·t_min))` dB with `L_max = 2^bits − 1`,
/// `L_min = 1` (d clamped as in [`unit_gain_bits`]).
pub fn unit_dynamic_range_db(d: f64, theta: f64, bits: u8) -> f64 {
    base_dynamic_range_db(bits)
        + 20.0 * exposure_ratio(d.clamp(0.0, MAX_DOP_FOR_RANGE), theta).log10()
}

/// Expected gain in dynamic range for a DoP `d` with the AoP uniformly distributed (one row of the
/// seed's Table I).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ExpectedGain {
    /// Degree of polarization.
    pub dop: f64,
    /// Mean over θ of `log2(t_max/t_min)`, bits (Table I "# of bits").
    #[cfg_attr(feature = "serde", serde(rename = "gain_bits"))]
    pub mean_bits: f64,
    /// Standard deviation over θ of `log2(t_max/t_min)`, bits (Table I "±").
    #[cfg_attr(feature = "serde", serde(rename = "gain_bits_std"))]
    pub std_bits: f64,
    /// Smallest gain over θ (at θ = 22.5° + k·45°), bits.
    #[cfg_attr(feature = "serde", serde(rename = "gain_bits_min"))]
    pub min_bits: f64,
    /// Largest gain over θ (at θ = k·45°), bits.
    #[cfg_attr(feature = "serde", serde(rename = "gain_bits_max"))]
    pub max_bits: f64,
    /// `20·log10(E_θ[t_max/t_min])`, dB: Table I "ΔDR (dB)".
    pub gain_db: f64,
    /// `E_θ[20·log10(t_max/t_min)]` = 6.02 × `mean_bits`, dB (the mean of per-unit dB).
    pub mean_unit_gain_db: f64,
    /// Base range of the camera plus `gain_db`, dB (seed: 48.13 → 64.53 dB at d = 0.8, 8 bits).
    pub dynamic_range_db: f64,
}

/// Table I row for DoP `d` (0..1, exclusive of 1) on a `bits`-bit camera: the exact expectations
/// over θ uniform on a period. Since `t_max/t_min` depends on θ only through
/// `m = max(|cos 2θ|, |sin 2θ|)`, which repeats every 22.5° mirrored, the integral runs over
/// `φ = 2θ ∈ [0, π/4]` with `m = cos φ` (a smooth integrand), by Simpson's rule on 4096
/// intervals (error far below 1e-9).
pub fn expected_gain(d: f64, bits: u8) -> Result<ExpectedGain> {
    if !(0.0..1.0).contains(&d) {
        return Err(PolarError::Parameter(format!(
            "degree of polarization {d} is outside [0, 1)"
        )));
    }
    if !(1..=32).contains(&bits) {
        return Err(PolarError::Parameter(format!(
            "bit depth {bits} is outside 1..=32"
        )));
    }
    const N: usize = 4096;
    let h = std::f64::consts::FRAC_PI_4 / N as f64;
    let (mut s_bits, mut s_bits2, mut s_ratio) = (0.0, 0.0, 0.0);
    for k in 0..=N {
        let w = if k == 0 || k == N {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let m = d * (k as f64 * h).cos();
        let r = (1.0 + m) / (1.0 - m);
        let b = r.log2();
        s_bits += w * b;
        s_bits2 += w * b * b;
        s_ratio += w * r;
    }
    // Simpson: ∫ ≈ h/3 Σ w f; the mean divides by the interval π/4 = N·h.
    let norm = 1.0 / (3.0 * N as f64);
    let (mean_bits, mean_bits2, mean_ratio) = (s_bits * norm, s_bits2 * norm, s_ratio * norm);
    let gain_db = 20.0 * mean_ratio.log10();
    Ok(ExpectedGain {
        dop: d,
        mean_bits,
        std_bits: (mean_bits2 - mean_bits * mean_bits).max(0.0).sqrt(),
        min_bits: exposure_ratio(d, std::f64::consts::PI / 8.0).log2(),
        max_bits: exposure_ratio(d, 0.0).log2(),
        gain_db,
        mean_unit_gain_db: 20.0 * 2f64.log10() * mean_bits,
        dynamic_range_db: base_dynamic_range_db(bits) + gain_db,
    })
}

/// [`expected_gain`] for several DoPs (Table I is [`TABLE_I_DOPS`] at [`TABLE_I_BITS`]).
pub fn expected_gain_table(dops: &[f64], bits: u8) -> Result<Vec<ExpectedGain>> {
    dops.iter().map(|&d| expected_gain(d, bits)).collect()
}

/// Per-unit dynamic range over a DoP/AoP map (seed §II.B: the camera's range is the mean over
/// its units).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RangeReport {
    /// Units counted (finite DoP and AoP; other values are skipped).
    pub units: usize,
    /// Bit depth the code range comes from.
    pub bits: u8,
    /// Range of the camera without polarization, `20·log10(2^bits − 1)` dB.
    pub base_db: f64,
    /// Mean over units of Eq. 9, dB (the seed's image dynamic range).
    pub mean_db: f64,
    /// Largest unit range, dB.
    pub max_db: f64,
    /// Mean over units of `log2(t_max/t_min)`, bits.
    pub mean_gain_bits: f64,
    /// Largest unit gain, bits.
    pub max_gain_bits: f64,
    /// Mean DoP of the counted units.
    pub mean_dop: f64,
}

/// Eq. 9 per unit as a map (dB, same size and channels as the inputs; NaN where DoP or AoP is not
/// finite). DoP and AoP must agree in size and channels.
pub fn unit_range_map(dop: &Image<f32>, aop: &Image<f32>, bits: u8) -> Result<Image<f32>> {
    check_maps(dop, aop)?;
    let v: Vec<f32> = dop
        .data()
        .par_iter()
        .zip(aop.data().par_iter())
        .map(|(&d, &t)| {
            if d.is_finite() && t.is_finite() {
                unit_dynamic_range_db(d.into(), t.into(), bits) as f32
            } else {
                f32::NAN
            }
        })
        .collect();
    Ok(Image::from_vec(
        dop.width(),
        dop.height(),
        dop.channels(),
        v,
    )?)
}

/// The mean and largest Eq. 9 range over all units of a DoP/AoP map (every channel value counts
/// as a unit).
pub fn unit_range_report(dop: &Image<f32>, aop: &Image<f32>, bits: u8) -> Result<RangeReport> {
    check_maps(dop, aop)?;
    // (count, Σ bits, max bits, Σ dop)
    let (n, sb, mb, sd) = dop
        .data()
        .par_iter()
        .zip(aop.data().par_iter())
        .filter(|(d, t)| d.is_finite() && t.is_finite())
        .map(|(&d, &t)| {
            let b = unit_gain_bits(d.into(), t.into());
            (1usize, b, b, f64::from(d))
        })
        .reduce(
            || (0, 0.0, 0.0, 0.0),
            |a, b| (a.0 + b.0, a.1 + b.1, a.2.max(b.2), a.3 + b.3),
        );
    let base = base_dynamic_range_db(bits);
    let db_per_bit = 20.0 * 2f64.log10();
    let mean_bits = if n > 0 { sb / n as f64 } else { 0.0 };
    Ok(RangeReport {
        units: n,
        bits,
        base_db: base,
        mean_db: base + db_per_bit * mean_bits,
        max_db: base + db_per_bit * mb,
        mean_gain_bits: mean_bits,
        max_gain_bits: mb,
        mean_dop: if n > 0 { sd / n as f64 } else { 0.0 },
    })
}

/// DoP and AoP maps agree in size and channels (a [`PolarError::Mismatch`] naming both if not).
pub(crate) fn check_maps(dop: &Image<f32>, aop: &Image<f32>) -> Result<()> {
    if !dop.same_size(aop) || dop.channels() != aop.channels() {
        return Err(PolarError::Mismatch(format!(
            "DoP map is {}x{}x{}, AoP map {}x{}x{}",
            dop.width(),
            dop.height(),
            dop.channels(),
            aop.width(),
            aop.height(),
            aop.channels()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exposure::equivalent_exposures;

    #[test]
    fn eq9_by_hand() {
        assert!((base_dynamic_range_db(8) - 48.1308).abs() < 1e-4);
        // d = 0.6 at θ = 0: t = 0.8, 0.5, 0.2, 0.5 → ratio 4 → 2 bits, +12.04 dB.
        assert!((unit_gain_bits(0.6, 0.0) - 2.0).abs() < 1e-12);
        let db = unit_dynamic_range_db(0.6, 0.0, 8);
        assert!((db - 20.0 * (255.0f64 * 4.0).log10()).abs() < 1e-9);
        // From the exposures themselves.
        let t = equivalent_exposures(1.0, 0.6, 0.4);
        let r = t.iter().cloned().fold(0.0, f64::max) / t.iter().cloned().fold(1.0, f64::min);
        assert!((unit_gain_bits(0.6, 0.4) - r.log2()).abs() < 1e-12);
    }

    #[test]
    fn expectation_matches_a_brute_force_average_over_theta() {
        // An independent estimate: a fine uniform grid over a full period of θ, no symmetry used.
        for &d in &[0.1, 0.45, 0.85] {
            let g = expected_gain(d, 8).unwrap();
            let n = 720_000;
            let (mut sb, mut sb2, mut sr) = (0.0, 0.0, 0.0);
            for k in 0..n {
                let th = -std::f64::consts::FRAC_PI_2
                    + std::f64::consts::PI * (k as f64 + 0.5) / n as f64;
                let r = exposure_ratio(d, th);
                sb += r.log2();
                sb2 += r.log2().powi(2);
                sr += r;
            }
            let (mb, mr) = (sb / n as f64, sr / n as f64);
            let sd = (sb2 / n as f64 - mb * mb).sqrt();
            assert!(
                (g.mean_bits - mb).abs() < 1e-7,
                "{d}: {} vs {mb}",
                g.mean_bits
            );
            assert!(
                (g.std_bits - sd).abs() < 1e-6,
                "{d}: {} vs {sd}",
                g.std_bits
            );
            assert!((g.gain_db - 20.0 * mr.log10()).abs() < 1e-6);
            assert!(g.min_bits <= g.mean_bits && g.mean_bits <= g.max_bits);
        }
        assert!(expected_gain(1.0, 8).is_err());
    }

    #[test]
    fn image_report_averages_units() {
        let dop = Image::from_vec(2, 1, 1, vec![0.6f32, 0.0]).unwrap();
        let aop = Image::from_vec(2, 1, 1, vec![0.0f32, 1.0]).unwrap();
        let r = unit_range_report(&dop, &aop, 8).unwrap();
        assert_eq!(r.units, 2);
        assert!((r.mean_gain_bits - 1.0).abs() < 1e-6, "{r:?}");
        assert!((r.max_gain_bits - 2.0).abs() < 1e-6);
        assert!((r.mean_db - (48.1308 + 6.0206)).abs() < 1e-3, "{r:?}");
        let m = unit_range_map(&dop, &aop, 8).unwrap();
        assert!((f64::from(m.data()[1]) - 48.1308).abs() < 1e-3);
    }
}
