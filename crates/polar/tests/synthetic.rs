//! Synthetic truth for Algorithm 1: a virtual polarization camera renders a scene of known
//! irradiance, DoP and AoP through the seed's non-linear response with noise; the reconstruction
//! must recover the irradiance where the codes allow it and extend the dynamic range.
//!
//! Scene: 40 bands of 6 rows, one (d, θ) per band — d = 0, 0.1, …, 0.9 and θ = 0.1 rad + k·22.5°
//! (k = 0..3, from the most to the least favourable angle) — and along x an irradiance ramp over
//! 18 stops (2⁻¹¹ … 2⁷, 64 px per stop), well beyond 8 bits. Camera: 8 bits, the seed's inverse
//! response g(L) = 0.002 + 0.5278·L + 0.4702·L² (Curve::Polynomial), photon shot noise (20 000 e⁻
//! full well) and 5 e⁻ read noise, t₀ = 1. The inverse response given to the reconstruction is
//! the camera's true one (what a calibration recovers; calibration is tested elsewhere).

use hdrkit_core::{CodeData, CodeImage, Image, Radiance};
use hdrkit_polar::{
    exposure_ratio, reconstruct, reconstruct_with_polarization, render_angles, unit_gain_bits,
    AngleCodes, FillParams, HdrMethod, HdrParams, HdrResult, NoiseModel, PolarizedLight, Weighting,
    CLIPPED_HIGH, CLIPPED_LOW, VALID,
};
use hdrkit_simulate::{Camera, Curve};

const W: usize = 1152;
const PX_PER_STOP: usize = 64;
const LOG2_MIN: f64 = -11.0;
const ROWS_PER_BAND: usize = 6;
const DOPS: [f64; 10] = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];
const T0: f64 = 1.0;

struct Scene {
    light: PolarizedLight,
    /// (d, θ) of each band.
    bands: Vec<(f64, f64)>,
}

fn scene() -> Scene {
    let mut bands = Vec::new();
    for &d in &DOPS {
        for k in 0..4 {
            bands.push((d, 0.1 + k as f64 * std::f64::consts::PI / 8.0));
        }
    }
    let h = bands.len() * ROWS_PER_BAND;
    let mut rad = Vec::with_capacity(W * h);
    let mut dop = Vec::with_capacity(W * h);
    let mut aop = Vec::with_capacity(W * h);
    for y in 0..h {
        let (d, th) = bands[y / ROWS_PER_BAND];
        for x in 0..W {
            rad.push(irradiance(x) as f32);
            dop.push(d as f32);
            aop.push(th as f32);
        }
    }
    let light = PolarizedLight::new(
        Radiance::from_vec(W, h, 1, rad).unwrap(),
        Image::from_vec(W, h, 1, dop).unwrap(),
        Image::from_vec(W, h, 1, aop).unwrap(),
    )
    .unwrap();
    Scene { light, bands }
}

fn irradiance(x: usize) -> f64 {
    2f64.powf(LOG2_MIN + x as f64 / PX_PER_STOP as f64)
}

fn camera() -> Camera {
    Camera {
        curve: Curve::Polynomial(vec![0.002, 0.5278, 0.4702]),
        bits: 8,
        seed: 11,
        ..Camera::default()
    }
}

/// The camera's f⁻¹ is scaled so the middle code maps to 1; this factor takes the reconstruction
/// back to the scene's irradiance units.
fn gauge(cam: &Camera) -> f64 {
    cam.curve.inverse(128.0 / 255.0, 0).unwrap()
}

fn rel_errors(est: &[f32], truth: &[f32], scale: f64) -> Vec<f32> {
    est.iter()
        .zip(truth)
        .map(|(&e, &t)| (f64::from(e) * scale / f64::from(t) - 1.0) as f32)
        .collect()
}

fn quantiles(mut v: Vec<f32>) -> (f64, f64) {
    v.iter_mut().for_each(|e| *e = e.abs());
    let m = hdrkit_core::stats::median(&v).unwrap_or(f64::NAN);
    let p = hdrkit_core::stats::percentile(&v, 90.0).unwrap_or(f64::NAN);
    (m, p)
}

/// Usable range of one band, in stops: the longest run of quarter-stop bins along x whose median
/// |relative error| is at most 5%.
fn usable_stops(err: &[f32], band: usize) -> f64 {
    usable_span(err, band).1
}

/// (log2 of the lowest usable irradiance, usable stops) of one band.
fn usable_span(err: &[f32], band: usize) -> (f64, f64) {
    let bin = PX_PER_STOP / 4;
    let (mut best, mut run, mut start, mut best_start) = (0usize, 0usize, 0usize, 0usize);
    for b in 0..W / bin {
        let mut v = Vec::with_capacity(bin * ROWS_PER_BAND);
        for y in band * ROWS_PER_BAND..(band + 1) * ROWS_PER_BAND {
            for x in b * bin..(b + 1) * bin {
                v.push(err[y * W + x].abs());
            }
        }
        if hdrkit_core::stats::median(&v).unwrap() <= 0.05 {
            if run == 0 {
                start = b;
            }
            run += 1;
            if run > best {
                best = run;
                best_start = start;
            }
        } else {
            run = 0;
        }
    }
    (LOG2_MIN + best_start as f64 / 4.0, best as f64 / 4.0)
}

/// Units where at least one polarizer pixel is well exposed: normalised code in [0.05, 0.95].
fn one_well_exposed(codes: &AngleCodes) -> Vec<bool> {
    let n = codes.width() * codes.height();
    (0..n)
        .map(|k| {
            codes.planes().iter().any(|p| {
                let z = p.code(k, 0);
                (13..=242).contains(&z)
            })
        })
        .collect()
}

fn masked(err: &[f32], mask: impl Fn(usize) -> bool) -> Vec<f32> {
    err.iter()
        .enumerate()
        .filter(|(k, _)| mask(*k))
        .map(|(_, &e)| e)
        .collect()
}

/// Per band: (low-end gain, high-end gain) over one pixel, Eq. 9's total and low-end gain.
type PixelGain = (f64, f64, f64, f64);

struct Run {
    name: &'static str,
    out: HdrResult,
    err: Vec<f32>,
}

/// Rows `y0..y1` of the four angle planes.
fn crop_rows(codes: &AngleCodes, y0: usize, y1: usize) -> AngleCodes {
    let w = codes.width();
    let planes: [CodeImage; 4] = std::array::from_fn(|i| {
        let p = &codes.planes()[i];
        let v: Vec<u16> = (y0 * w..y1 * w).map(|k| p.code(k, 0)).collect();
        CodeImage::new(w, y1 - y0, 1, codes.bits(), CodeData::U16(v)).unwrap()
    });
    AngleCodes::new(planes).unwrap()
}

/// The reconstruction with d, θ filled from the neighbourhood, each band on its own: the bands
/// are separate objects whose polarization jumps at their borders (a 22.5° or 0.1 step every 6
/// rows), which is exactly what the fill assumes does not happen inside an object; within a
/// band the polarization is constant and the radiance spans 18 stops. Returns the stitched
/// result (radiance, DoP, validity, filled) and the summed fill counts.
fn reconstruct_per_band(codes: &AngleCodes, p: &HdrParams) -> (HdrResult, usize, usize) {
    let bands = codes.height() / ROWS_PER_BAND;
    let (mut rad, mut dop, mut aop, mut wt, mut val, mut fil) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let (mut filled, mut low_conf) = (0, 0);
    let mut last = None;
    for b in 0..bands {
        let part = crop_rows(codes, b * ROWS_PER_BAND, (b + 1) * ROWS_PER_BAND);
        let out = reconstruct(&part, T0, &camera().inverse_response(1).unwrap(), p).unwrap();
        rad.extend_from_slice(out.radiance.data());
        dop.extend_from_slice(out.dop.data());
        aop.extend_from_slice(out.aop.data());
        wt.extend_from_slice(out.weight.data());
        val.extend_from_slice(out.validity.data());
        fil.extend_from_slice(out.filled.data());
        filled += out.report.filled;
        low_conf += out.report.fill_low_confidence;
        last = Some(out.report);
    }
    let h = bands * ROWS_PER_BAND;
    let mut report = last.unwrap();
    report.units = W * h;
    report.filled = filled;
    report.fill_low_confidence = low_conf;
    report.valid = val.iter().filter(|&&v| v == VALID).count();
    report.clipped_high = val.iter().filter(|&&v| v == CLIPPED_HIGH).count();
    report.clipped_low = val.iter().filter(|&&v| v == CLIPPED_LOW).count();
    let dv: Vec<f64> = (0..val.len())
        .filter(|&k| val[k] == VALID)
        .map(|k| f64::from(dop[k]))
        .collect();
    report.mean_dop = dv.iter().sum::<f64>() / dv.len().max(1) as f64;
    let out = HdrResult {
        radiance: Radiance::from_vec(W, h, 1, rad).unwrap(),
        dop: Image::from_vec(W, h, 1, dop).unwrap(),
        aop: Image::from_vec(W, h, 1, aop).unwrap(),
        weight: Image::from_vec(W, h, 1, wt).unwrap(),
        validity: Image::from_vec(W, h, 1, val).unwrap(),
        filled: Image::from_vec(W, h, 1, fil).unwrap(),
        report,
    };
    (out, filled, low_conf)
}

#[test]
fn reconstruction_recovers_radiance_and_extends_the_range() {
    let sc = scene();
    let cam = camera();
    let codes = render_angles(&cam, &sc.light, T0, 0).unwrap();
    let resp = cam.inverse_response(1).unwrap();
    let scale = gauge(&cam);
    let truth = sc.light.radiance().data();
    let n = truth.len();

    let mut runs = Vec::new();
    for (name, m) in [
        ("eq13", HdrMethod::Eq13),
        ("eq16", HdrMethod::Eq16),
        ("hybrid", HdrMethod::Hybrid),
    ] {
        // The unit alone: no neighbourhood fill.
        let p = HdrParams {
            method: m,
            fill_polarization: None,
            ..HdrParams::default()
        };
        let out = reconstruct(&codes, T0, &resp, &p).unwrap();
        let err = rel_errors(out.radiance.data(), truth, scale);
        runs.push(Run { name, out, err });
    }
    let p13 = HdrParams {
        method: HdrMethod::Eq13,
        ..HdrParams::default()
    };
    let known =
        reconstruct_with_polarization(&codes, T0, &resp, sc.light.dop(), sc.light.aop(), &p13)
            .unwrap();
    let err = rel_errors(known.radiance.data(), truth, scale);
    runs.push(Run {
        name: "eq13, known d/θ",
        out: known,
        err,
    });
    // Without outside knowledge: d, θ of under-determined units from their band's determined
    // units (the default fill), for Eq. 16 and Eq. 13 with the seed's literal weights.
    for (name, m) in [
        ("eq16 + fill", HdrMethod::Eq16),
        ("eq13 + fill", HdrMethod::Eq13),
    ] {
        let p = HdrParams {
            method: m,
            weighting: Weighting::Seed,
            ..HdrParams::default()
        };
        assert_eq!(p.fill_polarization, Some(FillParams::default()));
        let (out, filled, low_conf) = reconstruct_per_band(&codes, &p);
        eprintln!("{name}: {filled} values filled, {low_conf} left below the confidence floor");
        assert!(filled > 0);
        let err = rel_errors(out.radiance.data(), truth, scale);
        runs.push(Run { name, out, err });
    }
    // The exposure-aware weightings (runs 6..): with d, θ known (Eq. 13) and with the default
    // estimate + fill, for W·t and for the noise-optimal t²/σ² (the camera's own noise model).
    let noise = Weighting::NoiseOptimal(NoiseModel {
        full_well: cam.full_well_electrons,
        read_noise: cam.read_noise_electrons,
    });
    for (wname, wt) in [("W·t", Weighting::Exposure), ("t²/σ²", noise)] {
        let pk = HdrParams {
            weighting: wt,
            ..p13.clone()
        };
        let out =
            reconstruct_with_polarization(&codes, T0, &resp, sc.light.dop(), sc.light.aop(), &pk)
                .unwrap();
        let err = rel_errors(out.radiance.data(), truth, scale);
        let name = if wt == Weighting::Exposure {
            "known d/θ, W·t"
        } else {
            "known d/θ, t²/σ²"
        };
        runs.push(Run { name, out, err });
        let pf = HdrParams {
            weighting: wt,
            ..HdrParams::default()
        };
        // The default is Eq. 16 + fill with W·t.
        if wt == Weighting::Exposure {
            assert_eq!(pf, HdrParams::default());
        }
        let (out, filled, _) = reconstruct_per_band(&codes, &pf);
        eprintln!("eq16 + fill, {wname}: {filled} values filled");
        let err = rel_errors(out.radiance.data(), truth, scale);
        let name = if wt == Weighting::Exposure {
            "eq16+fill, W·t"
        } else {
            "eq16+fill, t²/σ²"
        };
        runs.push(Run { name, out, err });
    }
    // The default fill on the whole scene at once, for the record: the bands' polarization
    // jumps every 6 rows, so units near a band border borrow a neighbour's d, θ.
    {
        let out = reconstruct(&codes, T0, &resp, &HdrParams::default()).unwrap();
        let err = rel_errors(out.radiance.data(), truth, scale);
        let (med, p90) = quantiles(masked(&err, |k| out.validity.data()[k] == VALID));
        let (fmed, fp90) = quantiles(masked(&err, |k| out.filled.data()[k] > 0));
        eprintln!(
            "eq16 + fill over the whole banded scene: valid {}, filled {}; |rel err| on valid median {med:.4} p90 {p90:.4}, on filled median {fmed:.4} p90 {fp90:.4}",
            out.report.valid, out.report.filled
        );
    }
    // A single unpolarized 8-bit exposure of the same camera: the pixel behind no polarizer
    // sees half the light of... it is the polarizer pixel at d = 0, i.e. I0/2 for t0.
    let half = Radiance::from_vec(
        W,
        truth.len() / W,
        1,
        truth.iter().map(|v| 0.5 * v).collect(),
    )
    .unwrap();
    let single = cam.expose(&half, T0, 1000).unwrap();
    let lut = resp.channel(0);
    let single_est: Vec<f32> = (0..n)
        .map(|k| (lut[usize::from(single.code(k, 0))] / (0.5 * T0)) as f32)
        .collect();
    let single_err = rel_errors(&single_est, truth, scale);

    // 1. Accuracy where the reconstruction (or the codes) say a channel is well exposed.
    let wexp = one_well_exposed(&codes);
    let n_wexp = wexp.iter().filter(|&&b| b).count();
    eprintln!(
        "units {n}; with at least one pixel in [0.05, 0.95]: {n_wexp} ({:.1}%)",
        100.0 * n_wexp as f64 / n as f64
    );
    for r in &runs {
        let valid = |k: usize| r.out.validity.data()[k] == VALID;
        let nv = (0..n).filter(|&k| valid(k)).count();
        let (med, p90) = quantiles(masked(&r.err, valid));
        let (wmed, wp90) = quantiles(masked(&r.err, |k| wexp[k]));
        eprintln!(
            "{:>16}: valid {:6} ({:5.1}%)  |rel err| on valid: median {:.4} p90 {:.4};  on 'one pixel well exposed': median {:.4} p90 {:.4};  report {:?}",
            r.name, nv, 100.0 * nv as f64 / n as f64, med, p90, wmed, wp90, r.out.report
        );
        assert!(med <= 0.03, "{}: median error {med} on valid units", r.name);
        assert!(p90 <= 0.10, "{}: p90 error {p90} on valid units", r.name);
        // Validity is not vacuous: it keeps most of the units the codes can measure.
        assert!(
            nv as f64 >= 0.6 * n_wexp as f64,
            "{}: only {nv} valid",
            r.name
        );
    }
    // The acceptance: within 3% where at least one pixel is well exposed, with d, θ
    // known and, without outside knowledge, with the fill.
    for r in &runs[3..] {
        let (wmed, _) = quantiles(masked(&r.err, |k| wexp[k]));
        assert!(
            wmed <= 0.03,
            "{} on 'one pixel well exposed': {wmed}",
            r.name
        );
    }
    let (smed, sp90) = quantiles(masked(&single_err, |k| {
        (13..=242).contains(&single.code(k, 0))
    }));
    eprintln!("single unpolarized exposure, well exposed: median {smed:.4} p90 {sp90:.4}");

    // DoP and AoP of the self-contained runs, where the light is clearly polarized.
    let dop = sc.light.dop().data();
    let aop = sc.light.aop().data();
    let r16 = &runs[1];
    let sel = |k: usize| r16.out.validity.data()[k] == VALID && dop[k] >= 0.3;
    let dd: Vec<f32> = (0..n)
        .filter(|&k| sel(k))
        .map(|k| r16.out.dop.data()[k] - dop[k])
        .collect();
    let da: Vec<f32> = (0..n)
        .filter(|&k| sel(k))
        .map(|k| {
            let e = (r16.out.aop.data()[k] - aop[k]).rem_euclid(std::f32::consts::PI);
            e.min(std::f32::consts::PI - e)
        })
        .collect();
    let (dmed, dp90) = quantiles(dd);
    let (amed, ap90) = quantiles(da);
    eprintln!(
        "DoP |error| (d ≥ 0.3, valid): median {dmed:.4} p90 {dp90:.4}; AoP |error| median {:.2}° p90 {:.2}°",
        amed.to_degrees(),
        ap90.to_degrees()
    );
    assert!(dmed < 0.02 && amed.to_degrees() < 1.5);

    // 2. Dynamic range per band, from the usable span of the irradiance ramp (quarter-stop
    // bins, median |error| ≤ 5%). Eq. 9 predicts log2(t_max/t_min) = log2(1 + d·m) at the low end
    // (the brightest pixel) + log2(1/(1 − d·m)) at the high end (the dimmest), m = max(|cos 2θ|,
    // |sin 2θ|). Two references: (a) the same unit without polarization (the d = 0 band, same
    // θ, same method), which already averages four pixels at the low end; (b) Eq. 9's own, one
    // pixel of the sensor (Eq. 8's L_max/L_min: the single unpolarized exposure above).
    let span = |r: &[f32], b: usize| {
        let (lo, st) = usable_span(r, b);
        (lo, lo + st)
    };
    let mut sums = [0.0f64; 10];
    // Per weighting (runs 6..9): mean total and low-end gain.
    let mut wsums = [[0.0f64; 2]; 4];
    let mut wrows = Vec::new();
    let mut vs_pixel: Vec<Vec<PixelGain>> = vec![Vec::new(); runs.len()];
    eprintln!("  d    θ°  | single px stops | Eq.9 gain (low+high) | known d/θ: gain (low,high) | eq16: gain (low,high) | pair bound | eq16+fill (low,high) | eq13+fill (low,high)");
    for (b, &(d, th)) in sc.bands.iter().enumerate() {
        let b0 = b % 4; // the d = 0 band with the same θ
        let (s, c) = (2.0 * th).sin_cos();
        let m = c.abs().max(s.abs());
        let (low9, high9) = ((1.0 + d * m).log2(), -(1.0 - d * m).log2());
        let eq9 = unit_gain_bits(d, th);
        assert!(
            (exposure_ratio(d, th).log2() - eq9).abs() < 1e-9 && (low9 + high9 - eq9).abs() < 1e-9
        );
        let gain = |r: &[f32]| {
            let ((l, h), (l0, h0)) = (span(r, b), span(r, b0));
            (l0 - l, h - h0)
        };
        let (kl, kh) = gain(&runs[3].err);
        let (pl, ph) = gain(&runs[1].err);
        let (fl, fh) = gain(&runs[4].err);
        let (gl, gh) = gain(&runs[5].err);
        // What the unit alone can reach (the hdr module docs): the high end is set by the pair
        // whose brighter pixel is dimmer.
        let pair = ((1.0 + d * m) / (1.0 + d * c.abs().min(s.abs()))).log2();
        eprintln!(
            "  {d:.1} {:5.1} |     {:5.2}       |  {eq9:4.2} ({low9:4.2}+{high9:4.2})    |   {:5.2} ({kl:5.2},{kh:5.2})      |  {:5.2} ({pl:5.2},{ph:5.2})   |    {pair:4.2}    |  {:5.2} ({fl:5.2},{fh:5.2})  |  {:5.2} ({gl:5.2},{gh:5.2})",
            th.to_degrees(),
            usable_stops(&single_err, b),
            kl + kh,
            pl + ph,
            fl + fh,
            gl + gh
        );
        let mut row = format!("  {d:.1} {:5.1} | {low9:4.2} {eq9:4.2} |", th.to_degrees());
        for (j, acc) in wsums.iter_mut().enumerate() {
            let (l, h) = gain(&runs[6 + j].err);
            acc[0] += l + h;
            acc[1] += l;
            row += &format!("  {:5.2} ({l:5.2},{h:5.2})  |", l + h);
        }
        wrows.push(row);
        // (b): gains over one pixel, per run.
        let (sl, sh) = span(&single_err, b);
        for (acc, r) in vs_pixel.iter_mut().zip(&runs) {
            let (l, h) = span(&r.err, b);
            acc.push((sl - l, h - sh, eq9, low9));
        }
        for (acc, v) in sums.iter_mut().zip([
            eq9,
            kl + kh,
            kh,
            high9,
            pl + ph,
            pair,
            fl + fh,
            fh,
            gl + gh,
            gh,
        ]) {
            *acc += v;
        }
        // With d, θ known the high end follows Eq. 9 to the bin size (0.25 stop) and edge
        // effects: the dimmest pixel stays usable until it saturates.
        assert!(
            (kh - high9).abs() <= 0.5,
            "band d {d} θ {th}: high-end gain {kh} vs Eq. 9 {high9}"
        );
        // Without outside knowledge, d, θ filled from the band's determined units: the high end
        // follows Eq. 9 as closely as with d, θ known (same tolerance), for Eq. 16 + fill and
        // Eq. 13 + fill alike.
        for (name, g) in [("eq16+fill", fh), ("eq13+fill", gh)] {
            assert!(
                (g - high9).abs() <= 0.5,
                "band d {d} θ {th}: {name} high-end gain {g} vs Eq. 9 {high9}"
            );
        }
        // The unit alone cannot go beyond its complete pairs at the top.
        assert!(
            ph <= pair + 0.5,
            "band d {d} θ {th}: eq16 high-end gain {ph}"
        );
        // The low end does not gain: the seed's Gaussian weights let the dimmer pixels' coarse
        // codes into the mean (measured −0.75..+0.25 stop); it must not lose more than a stop.
        assert!(
            kl >= -1.0 && pl >= -1.0,
            "band d {d} θ {th}: low end {kl} / {pl}"
        );
    }
    let nb = sc.bands.len() as f64;
    eprintln!(
        "  d    θ°  | Eq.9 low, total | {} | {} | {} | {}   (total (low,high))",
        runs[6].name, runs[7].name, runs[8].name, runs[9].name
    );
    for r in &wrows {
        eprintln!("{r}");
    }
    for (j, [t, l]) in wsums.iter().enumerate() {
        eprintln!(
            "mean over bands, {}: total gain {:.2}, low end {:.2} bits",
            runs[6 + j].name,
            t / nb,
            l / nb
        );
        // The weighting changes the mix of pixels, not what the codes can measure: the high end
        // stays within the same 0.15 stop of Eq. 9 as with the seed's weights.
        let high = (t - l) / nb;
        let high9 = sums[3] / nb;
        assert!(
            (high - high9).abs() <= 0.15,
            "{}: mean high-end gain {high} vs Eq. 9 {high9}",
            runs[6 + j].name
        );
    }
    // Where every pixel is below the well-exposed band (flagged CLIPPED_LOW, which is where the
    // usable low end lies: codes ≈ 2..12) the exposure-aware weights estimate dark units from
    // their Eq. 13 mean under the known/filled exposures. t²/σ² then gains at the low end
    // (measured 0.24 bit mean with the fill, 0.26 known, seed −0.29; Eq. 9's low part 0.46) and
    // in total (1.10 / 1.12 vs 0.57; Eq. 9 1.41). It is not the default: per band it stays more
    // than 0.5 stop short of Eq. 9 in several bands (θ = 73°, d ≥ 0.7), and the gap of the
    // mean (0.31) is above the 0.3 we could defend.
    let seed_total = sums[6] / nb;
    let low9 = (sums[0] - sums[3]) / nb;
    for j in [2, 3] {
        let (t, l) = (wsums[j][0] / nb, wsums[j][1] / nb);
        assert!(
            t >= seed_total + 0.4 && l >= 0.15 && l <= low9 + 0.1,
            "{}: total {t} (seed + fill {seed_total}), low end {l} (Eq. 9 {low9})",
            runs[6 + j].name
        );
    }
    let [eq9, known, known_high, high9, eq16, pair, fill16, fill16_high, fill13, fill13_high] =
        sums.map(|v| v / nb);
    eprintln!(
        "mean over bands (bits): Eq. 9 gain {eq9:.2} (high-end part {high9:.2}); known d/θ {known:.2} (high end {known_high:.2}); eq16 {eq16:.2} (pair bound {pair:.2}); eq16+fill {fill16:.2} (high end {fill16_high:.2}); eq13+fill {fill13:.2} (high end {fill13_high:.2})"
    );
    assert!(
        (known_high - high9).abs() <= 0.15,
        "mean high-end gain {known_high} vs {high9}"
    );
    // The acceptance ("extends the dynamic range by what Eq. 9 predicts") at the top end,
    // without outside knowledge: the filled reconstruction's mean high-end gain within 0.15
    // stop of Eq. 9's high-end part (measured 0.86 vs 0.95; the unit alone: −0.39 in all).
    for (name, g) in [("eq16+fill", fill16_high), ("eq13+fill", fill13_high)] {
        assert!(
            (g - high9).abs() <= 0.15,
            "{name}: mean high-end gain {g} vs Eq. 9 {high9}"
        );
    }
    assert!(fill16 > eq16 + 0.5, "fill {fill16} vs unit alone {eq16}");

    // (b) Against Eq. 9's own reference, one pixel: the unit without polarization is already
    // ≈ 1.25 stop deeper at the low end (four pixels averaged), which Eq. 9 does not count; a
    // polarized unit must add at least Eq. 9's t_max/t_min on top of one pixel.
    eprintln!("gain over one unpolarized pixel (Eq. 9's reference), mean over bands (bits): Eq. 9 {eq9:.2}");
    for (r, g) in runs.iter().zip(&vs_pixel) {
        let mean = |f: &dyn Fn(&PixelGain) -> f64| g.iter().map(f).sum::<f64>() / nb;
        let worst = g
            .iter()
            .map(|&(l, h, e, _)| l + h - e)
            .fold(f64::INFINITY, f64::min);
        let d0 = g[..4].iter().map(|&(l, h, _, _)| l + h).sum::<f64>() / 4.0;
        eprintln!(
            "{:>18}: total {:.2} (low {:.2}, high {:.2}); worst band vs Eq. 9 {worst:+.2}; at d = 0 {d0:.2}",
            r.name,
            mean(&|&(l, h, _, _)| l + h),
            mean(&|&(l, _, _, _)| l),
            mean(&|&(_, h, _, _)| h),
        );
    }
    // Every self-contained reconstruction that takes d, θ from the neighbourhood beats Eq. 9 on
    // average; with exposure-aware weights (the default W·t, and t²/σ²) in every band to
    // within one bin (0.25 stop; measured −0.25 worst), with the seed's literal W within two
    // (measured −0.5: at d = 0.9 the dim pixels' coarse codes cost the low end half a stop).
    for (k, tol) in [(4, 0.5), (5, 0.5), (7, 0.25), (9, 0.25)] {
        let g = &vs_pixel[k];
        let total = g.iter().map(|&(l, h, _, _)| l + h).sum::<f64>() / nb;
        assert!(
            total >= eq9,
            "{}: mean gain over one pixel {total} vs Eq. 9 {eq9}",
            runs[k].name
        );
        for (b, &(l, h, e, _)) in g.iter().enumerate() {
            assert!(
                l + h >= e - tol,
                "{} band {b}: gain over one pixel {} vs Eq. 9 {e}",
                runs[k].name,
                l + h
            );
        }
    }
}
