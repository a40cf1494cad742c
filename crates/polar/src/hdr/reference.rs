//! The planes path: Algorithm 1 on the four angle planes of a shot ([`reconstruct`]), or with
//! the polarization known from elsewhere ([`reconstruct_with_polarization`]), one fused pass
//! over the units, rows in parallel.

use super::fill::fill_maps;
use super::kernel::Kernel;
use super::params::{HdrMethod, HdrParams, CLIPPED_HIGH, CLIPPED_LOW, VALID};
use super::{Acc, HdrResult};
use crate::angles::AngleCodes;
use crate::error::{PolarError, Result};
use hdrkit_core::{CodeData, Image, Radiance, Response};
use rayon::prelude::*;

/// Algorithm 1 on one shot: `codes` (0°, 45°, 90°, 135° planes), exposure time `t0` (> 0), the
/// camera's inverse response (resampled to the codes' bit depth; one channel serves all). Fails
/// on a bad `t0`/parameter or a response whose channels do not fit.
pub fn reconstruct(
    codes: &AngleCodes,
    t0: f64,
    response: &Response,
    params: &HdrParams,
) -> Result<HdrResult> {
    run(codes, t0, response, None, params)
}

/// [`reconstruct`] with the polarization known from elsewhere (DoP 0..=1 and AoP in radians, one
/// channel or the codes' count, the units' size): Eq. 13 then uses the Eq. 7 exposures of the
/// given d, θ, so a unit stays valid as long as any one pixel is well exposed and the output
/// reaches the Eq. 9 range. Eq. 16 does not depend on d, θ.
pub fn reconstruct_with_polarization(
    codes: &AngleCodes,
    t0: f64,
    response: &Response,
    dop: &Image<f32>,
    aop: &Image<f32>,
    params: &HdrParams,
) -> Result<HdrResult> {
    for (name, m) in [("DoP", dop), ("AoP", aop)] {
        if m.width() != codes.width()
            || m.height() != codes.height()
            || (m.channels() != 1 && m.channels() != codes.channels())
        {
            return Err(PolarError::Mismatch(format!(
                "{name} map is {}x{}x{}, the angle planes {}x{}x{}",
                m.width(),
                m.height(),
                m.channels(),
                codes.width(),
                codes.height(),
                codes.channels()
            )));
        }
    }
    run(codes, t0, response, Some((dop, aop)), params)
}

/// Borrowed code planes of either storage.
pub(super) enum Planes<'a> {
    U8([&'a [u8]; 4]),
    U16([&'a [u16]; 4]),
}

impl Planes<'_> {
    #[inline]
    pub(super) fn get(&self, k: usize) -> [u32; 4] {
        match self {
            Planes::U8(p) => p.map(|v| u32::from(v[k])),
            Planes::U16(p) => p.map(|v| u32::from(v[k])),
        }
    }
}

fn run(
    codes: &AngleCodes,
    t0: f64,
    response: &Response,
    known: Option<(&Image<f32>, &Image<f32>)>,
    params: &HdrParams,
) -> Result<HdrResult> {
    if !(t0.is_finite() && t0 > 0.0) {
        return Err(PolarError::Parameter(format!(
            "exposure time t0 = {t0} is not a positive finite number"
        )));
    }
    let (w, h, ch) = (codes.width(), codes.height(), codes.channels());
    let kernel = Kernel::new(codes.bits(), ch, response, params)?;
    let pl = codes.planes();
    let planes = match (pl[0].data(), pl[1].data(), pl[2].data(), pl[3].data()) {
        (CodeData::U8(a), CodeData::U8(b), CodeData::U8(c), CodeData::U8(d)) => {
            Planes::U8([a, b, c, d])
        }
        (CodeData::U16(a), CodeData::U16(b), CodeData::U16(c), CodeData::U16(d)) => {
            Planes::U16([a, b, c, d])
        }
        _ => {
            return Err(PolarError::Mismatch(
                "angle planes mix 8-bit and 16-bit storage".into(),
            ))
        }
    };
    let n = w * h * ch;
    let fill = match (&params.fill_polarization, known) {
        (Some(fp), None) if n > 0 => fill_maps(&kernel, &planes, (w, h, ch), fp)?,
        _ => None,
    };
    let mut rad = vec![0f32; n];
    let mut dop = vec![0f32; n];
    let mut aop = vec![0f32; n];
    let mut wt = vec![0f32; n];
    let mut valid = vec![VALID; w * h];
    let mut filled = vec![0u8; w * h];
    let inv_t0 = (1.0 / t0) as f32;
    let row = w * ch;
    let acc = if n == 0 {
        Acc::ZERO
    } else {
        rad.par_chunks_mut(row)
            .zip(dop.par_chunks_mut(row))
            .zip(aop.par_chunks_mut(row))
            .zip(wt.par_chunks_mut(row))
            .zip(valid.par_chunks_mut(w).zip(filled.par_chunks_mut(w)))
            .enumerate()
            .map(|(y, ((((r, d), a), wr), (v, fl)))| {
                let mut acc = Acc::ZERO;
                for x in 0..w {
                    let (mut high, mut low) = (0u64, false);
                    for c in 0..ch {
                        let k = (y * w + x) * ch + c;
                        let kn = known.map(|(dm, am)| {
                            let kk = if dm.channels() == 1 { y * w + x } else { k };
                            let ka = if am.channels() == 1 { y * w + x } else { k };
                            let (dd, th) = (dm.data()[kk].clamp(0.0, 1.0), am.data()[ka]);
                            let (s, co) = (2.0 * th).sin_cos();
                            [dd * co, dd * s, dd, th]
                        });
                        let z = planes.get(k);
                        let mut u = kernel.unit(z, c, kn, kernel.method);
                        if u.status != 0 {
                            if let Some(f) = &fill {
                                match f.at(k) {
                                    Some(p) => {
                                        let mut e = kernel.unit(z, c, Some(p), HdrMethod::Eq13);
                                        if e.status == 0 {
                                            e.filled = true;
                                            e.completed = u.completed;
                                            u = e;
                                        } else if e.status == 2 && u.status == 2 && kernel.tpow > 0
                                        {
                                            // Still dark, but the filled exposures give the
                                            // better estimate (flag and counts unchanged).
                                            u.value = e.value;
                                        }
                                    }
                                    // Count only values the fill could have made valid.
                                    None => {
                                        acc.low_conf += usize::from((0..4).any(|i| {
                                            (kernel.lo..=kernel.hi).contains(&z[i])
                                                && z[i] != kernel.top
                                        }))
                                    }
                                }
                            }
                        }
                        let o = x * ch + c;
                        r[o] = u.value * inv_t0;
                        d[o] = u.dop;
                        a[o] = u.aop;
                        wr[o] = u.weight;
                        high |= u64::from(u.status == 1) << c.min(63);
                        low |= u.status == 2;
                        acc.eq13 += usize::from(u.eq13);
                        acc.completed += usize::from(u.completed);
                        acc.filled += usize::from(u.filled);
                        fl[x] += u8::from(u.filled);
                    }
                    let px = x * ch..(x + 1) * ch;
                    if high != 0 {
                        // Raise clipped-high channels to the brightest one (module docs).
                        let top = r[px.clone()].iter().cloned().fold(0f32, f32::max);
                        for (c, v) in r[px].iter_mut().enumerate() {
                            if high & (1 << c.min(63)) != 0 {
                                *v = v.max(top);
                            }
                        }
                        v[x] = CLIPPED_HIGH;
                        acc.high += 1;
                    } else if low {
                        v[x] = CLIPPED_LOW;
                        acc.low += 1;
                    } else {
                        acc.valid += 1;
                        for o in px {
                            acc.dop_sum += f64::from(d[o]);
                            acc.min = acc.min.min(r[o]);
                            acc.max = acc.max.max(r[o]);
                        }
                    }
                }
                acc
            })
            .reduce(|| Acc::ZERO, Acc::merge)
    };
    let report = acc.report(params.method, w * h, ch, t0, &rad);
    Ok(HdrResult {
        radiance: Radiance::from_vec(w, h, ch, rad)?,
        dop: Image::from_vec(w, h, ch, dop)?,
        aop: Image::from_vec(w, h, ch, aop)?,
        weight: Image::from_vec(w, h, ch, wt)?,
        validity: Image::from_vec(w, h, 1, valid)?,
        filled: Image::from_vec(w, h, 1, filled)?,
        report,
    })
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::{NoiseModel, Weighting};
    use super::*;
    use crate::exposure::equivalent_exposures;
    use hdrkit_core::CodeImage;

    /// Codes of a noiseless linear camera (f⁻¹(z) = z/2^(bits−1), Response::linear) for units of
    /// irradiance `i0`, DoP `d`, AoP `th`, exposed for t0: zᵢ = round(I₀·tᵢ·2^(bits−1)), clipped.
    pub(in crate::hdr) fn linear_codes(units: &[(f64, f64, f64)], t0: f64, bits: u8) -> AngleCodes {
        let half = f64::from(1u32 << (bits - 1));
        let top = f64::from((1u32 << bits) - 1);
        let planes: [CodeImage; 4] = std::array::from_fn(|i| {
            let v: Vec<u16> = units
                .iter()
                .map(|&(i0, d, th)| {
                    (i0 * equivalent_exposures(t0, d, th)[i] * half)
                        .round()
                        .min(top) as u16
                })
                .collect();
            CodeImage::new(units.len(), 1, 1, bits, CodeData::U16(v)).unwrap()
        });
        AngleCodes::new(planes).unwrap()
    }

    pub(in crate::hdr) fn params(method: HdrMethod) -> HdrParams {
        HdrParams {
            method,
            ..HdrParams::default()
        }
    }

    #[test]
    fn noiseless_linear_camera_is_reconstructed_exactly() {
        // 16-bit linear codes, nothing clipped: Eq. 13, Eq. 16 and hybrid all return I0 to the
        // quantisation error, and d, θ come back.
        let units: Vec<(f64, f64, f64)> = (0..60)
            .map(|k| {
                let d = 0.9 * (k % 10) as f64 / 9.0;
                let th = 0.05 + (k / 10) as f64 * 0.5;
                (0.8 + 0.024 * k as f64, d, th)
            })
            .collect();
        let t0 = 0.5;
        let codes = linear_codes(&units, t0, 16);
        let resp = Response::linear(16, 1).unwrap();
        for m in [HdrMethod::Eq13, HdrMethod::Eq16, HdrMethod::Hybrid] {
            let out = reconstruct(&codes, t0, &resp, &params(m)).unwrap();
            assert_eq!(out.report.valid, units.len(), "{m:?} {:?}", out.report);
            for (k, &(i0, d, th)) in units.iter().enumerate() {
                let got = f64::from(out.radiance.data()[k]);
                assert!(
                    (got - i0).abs() < 2e-4 * i0,
                    "{m:?} unit {k}: {got} vs {i0}"
                );
                let gd = f64::from(out.dop.data()[k]);
                assert!((gd - d).abs() < 1e-3, "{m:?} dop {gd} vs {d}");
                if d > 0.05 {
                    let ga = f64::from(out.aop.data()[k]);
                    let want = th.rem_euclid(std::f64::consts::PI);
                    assert!((ga - want).abs() < 1e-2, "{m:?} aop {ga} vs {want} (d {d})");
                }
            }
        }
    }

    #[test]
    fn one_saturated_pixel_is_completed_from_the_model() {
        // d = 0.8, θ = 0: t = t0·(0.9, 0.5, 0.1, 0.5). With I0·t0 = 1.2 (8-bit, f⁻¹(255) ≈ 1.99)
        // the 0° pixel (code 1.08·128 → 138) is fine; at I0·t0 = 2.4 it saturates (2.16 > 1.99)
        // while 45°/135° (1.2) and 90° (0.24) do not.
        let t0 = 1.0;
        let codes = linear_codes(&[(2.4, 0.8, 0.0)], t0, 8);
        assert_eq!(codes.planes()[0].code(0, 0), 255);
        let resp = Response::linear(8, 1).unwrap();
        for m in [HdrMethod::Eq13, HdrMethod::Eq16] {
            let out = reconstruct(&codes, t0, &resp, &params(m)).unwrap();
            let got = out.radiance.data()[0];
            assert!((got - 2.4).abs() < 0.02, "{m:?}: {got}");
            assert_eq!(out.validity.data()[0], VALID, "{m:?}");
            assert!(
                (out.dop.data()[0] - 0.8).abs() < 0.02,
                "{m:?} {}",
                out.dop.data()[0]
            );
        }
        // Literal Eq. 13 (no rejection, the seed's weights) is biased low by the clipped pixel;
        // the exposure weight would hide most of that (the clipped pixel is the most exposed).
        let seed = HdrParams {
            weighting: Weighting::Seed,
            ..params(HdrMethod::Eq13)
        };
        let out = reconstruct(&codes, t0, &resp, &seed).unwrap();
        assert_eq!(out.report.completed, 1);
        let err = (out.radiance.data()[0] - 2.4).abs();
        let lit = HdrParams {
            reject_clipped: false,
            ..seed
        };
        let got = reconstruct(&codes, t0, &resp, &lit)
            .unwrap()
            .radiance
            .data()[0];
        assert!(
            (got - 2.4).abs() > 3.0 * err,
            "literal Eq. 13 should be biased: {got} (completed error {err})"
        );
    }

    #[test]
    fn two_saturated_pixels_need_known_polarization() {
        // d = 0.8, θ = 0, I0·t0 = 4.8: 0°, 45°, 135° saturate, only 90° (0.48 → code 61) is seen.
        let t0 = 1.0;
        let (i0, d, th) = (4.8, 0.8, 0.0);
        let codes = linear_codes(&[(i0, d, th)], t0, 8);
        let resp = Response::linear(8, 1).unwrap();
        let out = reconstruct(&codes, t0, &resp, &HdrParams::default()).unwrap();
        assert_eq!(out.validity.data()[0], CLIPPED_HIGH);
        assert_eq!(out.report.clipped_high, 1);
        let bound = f64::from(out.radiance.data()[0]);
        assert!(bound < i0 && bound > 2.0, "lower bound {bound}");
        // The same unit with d, θ known: Eq. 13 divides the 90° pixel by t3 = 0.1·t0.
        let dm = Image::from_vec(1, 1, 1, vec![d as f32]).unwrap();
        let am = Image::from_vec(1, 1, 1, vec![th as f32]).unwrap();
        for m in [HdrMethod::Eq13, HdrMethod::Hybrid] {
            let k = reconstruct_with_polarization(&codes, t0, &resp, &dm, &am, &params(m)).unwrap();
            let got = f64::from(k.radiance.data()[0]);
            assert!((got - i0).abs() < 0.02 * i0, "{m:?} {got}");
            assert_eq!(k.validity.data()[0], VALID);
        }
    }

    #[test]
    fn polarization_from_elsewhere_never_undercuts_the_clipped_pixels() {
        // Truth d = 0.8, θ = 0 (0°, 45°, 135° saturate); a wrong d = 0.95 would put the 0° pixel
        // at t₁ = 0.975 and divide the 90° pixel by t₃ = 0.025, i.e. I₀ ≈ 0.48/0.025 = 19.2.
        // A too-low d = 0.3 would give 0.48/0.35 = 1.4, below what the clipped 45° pixel proves
        // (f⁻¹(255)/t₂ = 1.99/0.5): the estimate is raised to that bound.
        let codes = linear_codes(&[(4.8, 0.8, 0.0)], 1.0, 8);
        let resp = Response::linear(8, 1).unwrap();
        let am = Image::from_vec(1, 1, 1, vec![0f32]).unwrap();
        let dm = Image::from_vec(1, 1, 1, vec![0.3f32]).unwrap();
        let out =
            reconstruct_with_polarization(&codes, 1.0, &resp, &dm, &am, &params(HdrMethod::Eq13))
                .unwrap();
        let bound = 2.0 * resp.channel(0)[255] as f32 / 1.0;
        assert!(
            out.radiance.data()[0] >= bound - 1e-4,
            "{}",
            out.radiance.data()[0]
        );
    }

    #[test]
    fn dark_units_are_flagged_low_and_colour_highlights_go_white() {
        let resp = Response::linear(8, 3).unwrap();
        // Pixel 0: all codes tiny (dark). Pixel 1: red saturated in all four, green/blue fine.
        let mk = |v: [u8; 6]| CodeImage::from_u8(2, 1, 3, v.to_vec()).unwrap();
        let p = mk([1, 1, 1, 255, 100, 60]);
        let codes = AngleCodes::new([p.clone(), p.clone(), p.clone(), p]).unwrap();
        let out = reconstruct(&codes, 1.0, &resp, &HdrParams::default()).unwrap();
        assert_eq!(out.validity.data(), &[CLIPPED_LOW, CLIPPED_HIGH]);
        let r = &out.radiance.data()[3..6];
        assert!(r[0] >= r[1] && r[0] >= r[2], "clipped red raised: {r:?}");
        assert_eq!((out.report.clipped_low, out.report.clipped_high), (1, 1));
    }

    #[test]
    fn weightings_follow_their_formulas() {
        // One unit whose four gᵢ/tᵢ disagree (codes not from the given d, θ): Eq. 13 must be
        // Σ wᵢ·gᵢ/tᵢ / Σ wᵢ with wᵢ = W(zᵢ), W(zᵢ)·tᵢ or tᵢ²/σ²(gᵢ), computed here from the
        // definitions (linear 8-bit response g = z/128, d = 0.5, θ = 0: t = (0.75, 0.5, 0.25, 0.5)).
        let z = [200u8, 120, 70, 140];
        let planes = z.map(|v| CodeImage::from_u8(1, 1, 1, vec![v]).unwrap());
        let codes = AngleCodes::new(planes).unwrap();
        let resp = Response::linear(8, 1).unwrap();
        let dm = Image::from_vec(1, 1, 1, vec![0.5f32]).unwrap();
        let am = Image::from_vec(1, 1, 1, vec![0f32]).unwrap();
        let t = [0.75, 0.5, 0.25, 0.5];
        let g = z.map(|v| resp.channel(0)[usize::from(v)]);
        let gauss = |v: u8| (-(f64::from(v) / 255.0 - 0.5).powi(2) / 0.08).exp();
        let nm = NoiseModel::default();
        let k = nm.full_well / resp.channel(0)[255];
        let q = resp.channel(0)[1] - resp.channel(0)[0];
        let var = |gi: f64| (nm.read_noise.powi(2) + k * gi + (k * q).powi(2) / 12.0) / (k * k);
        for (wt, wf) in [
            (
                Weighting::Seed,
                &(|i: usize| gauss(z[i])) as &dyn Fn(usize) -> f64,
            ),
            (Weighting::Exposure, &|i: usize| gauss(z[i]) * t[i]),
            (Weighting::NoiseOptimal(nm), &|i: usize| {
                t[i] * t[i] / var(g[i])
            }),
        ] {
            let p = HdrParams {
                weighting: wt,
                ..params(HdrMethod::Eq13)
            };
            let out = reconstruct_with_polarization(&codes, 1.0, &resp, &dm, &am, &p).unwrap();
            let (num, den) =
                (0..4).fold((0.0, 0.0), |(n, d), i| (n + wf(i) * g[i] / t[i], d + wf(i)));
            let got = f64::from(out.radiance.data()[0]);
            assert!(
                (got - num / den).abs() < 1e-5 * got,
                "{wt:?}: {got} vs {}",
                num / den
            );
            assert_eq!(
                Weighting::parse(wt.name()).map(|w| w.name()),
                Some(wt.name())
            );
        }
        // A dark unit (no code in 13..=242, none saturated) stays CLIPPED_LOW; the seed reports
        // the pair sums, the noise-optimal weight its Eq. 13 mean under the given exposures.
        let zd = [10u8, 6, 2, 6];
        let dark =
            AngleCodes::new(zd.map(|v| CodeImage::from_u8(1, 1, 1, vec![v]).unwrap())).unwrap();
        let gd = zd.map(|v| resp.channel(0)[usize::from(v)]);
        for (wt, want) in [
            (Weighting::Seed, (gd[0] + gd[2]).max(gd[1] + gd[3])),
            (Weighting::NoiseOptimal(nm), {
                let w = |i: usize| t[i] * t[i] / var(gd[i]);
                (0..4).map(|i| w(i) * gd[i] / t[i]).sum::<f64>() / (0..4).map(w).sum::<f64>()
            }),
        ] {
            let p = HdrParams {
                weighting: wt,
                ..params(HdrMethod::Eq13)
            };
            let out = reconstruct_with_polarization(&dark, 1.0, &resp, &dm, &am, &p).unwrap();
            assert_eq!(out.validity.data()[0], CLIPPED_LOW, "{wt:?}");
            let got = f64::from(out.radiance.data()[0]);
            assert!((got - want).abs() < 1e-5 * want, "{wt:?}: {got} vs {want}");
        }
        let bad = HdrParams {
            weighting: Weighting::NoiseOptimal(NoiseModel {
                full_well: 0.0,
                read_noise: 1.0,
            }),
            ..HdrParams::default()
        };
        assert!(reconstruct(&codes, 1.0, &resp, &bad).is_err());
    }

    #[test]
    fn bad_parameters_are_errors() {
        let codes = linear_codes(&[(1.0, 0.0, 0.0)], 1.0, 8);
        let resp = Response::linear(8, 1).unwrap();
        assert!(reconstruct(&codes, 0.0, &resp, &HdrParams::default()).is_err());
        let p = HdrParams {
            sigma: 0.0,
            ..HdrParams::default()
        };
        assert!(reconstruct(&codes, 1.0, &resp, &p).is_err());
        let two = Response::linear(8, 2).unwrap();
        assert!(reconstruct(&codes, 1.0, &two, &HdrParams::default()).is_err());
        assert_eq!(HdrMethod::parse("EQ13"), Some(HdrMethod::Eq13));
        assert_eq!(
            HdrMethod::parse(HdrMethod::Hybrid.name()),
            Some(HdrMethod::Hybrid)
        );
    }
}
