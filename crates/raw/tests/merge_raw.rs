//! The RAW merge against the virtual camera's truth: the fitted noise model is as good as the
//! true one (the oracle), the scale is the radiance's, clip points below the white level are
//! found, and bad brackets are refused.

use hdrkit_core::{CodeData, Radiance};
use hdrkit_raw::{merge_raw, Bayer, RawFrame, RawInfo, RawMergeOptions, RawNoise, RawNoiseSource};
use hdrkit_simulate::{Camera, Curve, Scene};

/// A linear sensor of `bits` with a black pedestal, full well `fw` e⁻ and `read` e⁻.
fn sensor(bits: u8, fw: f64, read: f64, seed: u64) -> Camera {
    Camera {
        curve: Curve::Linear,
        bits,
        full_well_electrons: fw,
        shot_noise: true,
        read_noise_electrons: read,
        black_level: (512u32 >> (14 - bits.min(14))) as u16,
        seed,
    }
}

/// The scene as one value per CFA site (the merge does not look at colour).
fn scene(w: usize, h: usize, stops: f64) -> Radiance {
    scene_of(Scene::Window, w, h, stops)
}

fn scene_of(kind: Scene, w: usize, h: usize, stops: f64) -> Radiance {
    let mut r = kind.render(w, h, 1).unwrap();
    // Rescale the log radiance to `stops` of range, the brightest at 1.
    let (lo, hi) = r.data().iter().fold((f32::INFINITY, 0f32), |(a, b), &v| {
        (a.min(v.max(1e-12)), b.max(v))
    });
    let (llo, lhi) = (f64::from(lo).log2(), f64::from(hi).log2());
    for v in r.data_mut() {
        let u = (f64::from(v.max(1e-12)).log2() - llo) / (lhi - llo);
        *v = (2f64.powf((u - 1.0) * stops)) as f32;
    }
    r
}

fn frames(cam: &Camera, radiance: &Radiance, times: &[f64]) -> Vec<RawFrame> {
    times
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let codes = cam.expose(radiance, t, i as u64).unwrap();
            let data = match codes.data() {
                CodeData::U16(v) => v.clone(),
                CodeData::U8(v) => v.iter().map(|&z| u16::from(z)).collect(),
            };
            RawFrame {
                width: radiance.width(),
                height: radiance.height(),
                data,
                cfa: Bayer::RGGB,
                black: [f32::from(cam.black_level); 4],
                white: ((1u32 << cam.bits) - 1) as f32,
                info: RawInfo {
                    make: "hdrkit".into(),
                    model: "test sensor".into(),
                    exposure_time_s: Some(t),
                    ..RawInfo::default()
                },
            }
        })
        .collect()
}

/// Median relative error against the truth over the sites some frame records unsaturated.
fn median_error(merged: &hdrkit_raw::RawMerged, truth: &Radiance) -> f64 {
    let mut e: Vec<f64> = merged
        .radiance
        .iter()
        .zip(&merged.variance)
        .zip(truth.data())
        .filter(|((_, v), _)| v.is_finite())
        .map(|((&x, _), &t)| (f64::from(x) / f64::from(t) - 1.0).abs())
        .collect();
    e.sort_by(f64::total_cmp);
    e[e.len() / 2]
}

/// Median of estimate / truth over the sites where `keep(estimate, variance, truth)`.
fn median_ratio(
    m: &hdrkit_raw::RawMerged,
    truth: &Radiance,
    keep: impl Fn(f64, f64, f64) -> bool,
) -> f64 {
    let mut r: Vec<f64> = m
        .radiance
        .iter()
        .zip(&m.variance)
        .zip(truth.data())
        .map(|((&x, &v), &t)| (f64::from(x), f64::from(v), f64::from(t)))
        .filter(|&(x, v, t)| v.is_finite() && keep(x, v, t))
        .map(|(x, _, t)| x / t)
        .collect();
    assert!(!r.is_empty());
    r.sort_by(f64::total_cmp);
    r[r.len() / 2]
}

/// `n` times `stops` apart from `shortest` (where the scene's brightest value, 1, records at
/// `shortest` of the range).
fn times(n: usize, stops: f64, shortest: f64) -> Vec<f64> {
    (0..n)
        .map(|i| shortest * 2f64.powf(stops * i as f64))
        .collect()
}

#[test]
fn fitted_noise_is_as_good_as_the_truth() {
    let truth = scene(240, 160, 16.0);
    // (bits, full well, read noise, frames, stops apart)
    let grid = [
        (12, 20_000.0, 5.0, 3, 3.0),
        (12, 4_000.0, 10.0, 5, 2.0),
        (14, 80_000.0, 3.0, 9, 1.0),
        (14, 20_000.0, 5.0, 5, 2.5),
        (14, 4_000.0, 10.0, 7, 1.5),
        (12, 80_000.0, 3.0, 4, 3.0),
    ];
    for (k, &(bits, fw, read, n, stops)) in grid.iter().enumerate() {
        let cam = sensor(bits, fw, read, k as u64);
        let fr = frames(&cam, &truth, &times(n, stops, 0.9));
        let fitted =
            merge_raw(&fr, &RawMergeOptions::default(), &hdrkit_core::no_progress).unwrap();
        let oracle = merge_raw(
            &fr,
            &RawMergeOptions {
                noise: RawNoiseSource::Given(RawNoise {
                    shot: 1.0 / fw,
                    read: read / fw,
                }),
                ..RawMergeOptions::default()
            },
            &hdrkit_core::no_progress,
        )
        .unwrap();
        let (ef, eo) = (median_error(&fitted, &truth), median_error(&oracle, &truth));
        let n_fit = fitted.report.noise;
        eprintln!(
            "{bits} bits, {fw} e-/{read} e-, {n} frames {stops} stops: median error fitted \
             {ef:.5} oracle {eo:.5} (ratio {:.3}); shot {:.3e} (true {:.3e}), read {:.3e} (true \
             {:.3e})",
            ef / eo,
            n_fit.shot,
            1.0 / fw,
            n_fit.read,
            read / fw
        );
        assert!(ef <= 1.10 * eo, "fitted {ef} against the oracle's {eo}");
        assert!(fitted.report.noise_fitted && !oracle.report.noise_fitted);
        // The shot term dominates the bright half; it is found to within 15 %.
        assert!(
            (n_fit.shot * fw - 1.0).abs() < 0.15,
            "shot {}",
            n_fit.shot * fw
        );
        // No bias: over the sites some frame records between 1/16 and 9/10 of its range, the
        // median ratio to the truth is 1 within 0.2 %.
        let es: Vec<f64> = fitted
            .report
            .frames
            .iter()
            .map(|f| f.relative_exposure)
            .collect();
        let bright =
            |_: f64, _: f64, t: f64| es.iter().any(|e| (1.0 / 16.0..0.9).contains(&(t * e)));
        let median = median_ratio(&fitted, &truth, bright);
        let n = truth
            .data()
            .iter()
            .filter(|&&t| bright(0.0, 0.0, f64::from(t)))
            .count();
        eprintln!("  median ratio {median:.5} over {n} sites");
        assert!((median - 1.0).abs() < 2e-3, "median ratio {median}");
    }
}

#[test]
fn uncertainty_is_calibrated() {
    let truth = scene(200, 150, 14.0);
    let cam = sensor(14, 20_000.0, 5.0, 7);
    let fr = frames(&cam, &truth, &times(5, 2.0, 0.9));
    let m = merge_raw(&fr, &RawMergeOptions::default(), &hdrkit_core::no_progress).unwrap();
    let (mut n, mut in1, mut in2) = (0usize, 0usize, 0usize);
    for ((&x, &v), &t) in m.radiance.iter().zip(&m.variance).zip(truth.data()) {
        if v.is_finite() {
            let z = (f64::from(x) - f64::from(t)).abs() / f64::from(v).sqrt();
            n += 1;
            in1 += usize::from(z <= 1.0);
            in2 += usize::from(z <= 2.0);
        }
    }
    let (c1, c2) = (in1 as f64 / n as f64, in2 as f64 / n as f64);
    eprintln!("coverage 1σ {c1:.3}, 2σ {c2:.3}");
    assert!(
        (c1 - 0.683).abs() < 0.05 && (c2 - 0.954).abs() < 0.03,
        "{c1} {c2}"
    );
}

#[test]
fn clip_points_below_the_white_level_are_found() {
    let truth = scene_of(Scene::Ramp, 200, 150, 12.0);
    let cam = sensor(14, 20_000.0, 5.0, 3);
    let mut fr = frames(&cam, &truth, &times(4, 2.0, 0.8));
    // This camera clips at 90 % of its range, not at the stated white level.
    let clip = 512 + ((16383 - 512) as f64 * 0.9) as u16;
    for f in &mut fr {
        for z in &mut f.data {
            *z = (*z).min(clip);
        }
    }
    let detect = merge_raw(&fr, &RawMergeOptions::default(), &hdrkit_core::no_progress).unwrap();
    let blind = merge_raw(
        &fr,
        &RawMergeOptions {
            detect_clip: false,
            ..RawMergeOptions::default()
        },
        &hdrkit_core::no_progress,
    )
    .unwrap();
    for f in &detect.report.frames {
        if f.saturated_fraction > 0.001 {
            assert!(f.clip_detected.iter().all(|&d| d), "{f:?}");
            assert!(f
                .clip_code
                .iter()
                .all(|&c| c <= f32::from(clip) && c > f32::from(clip) - 30.0));
        }
    }
    // Sites the longest frame would record between 92 % and 100 % of the range: it clipped
    // them at 90 %. Taken for measurements, they pull the estimate low.
    let longest = detect.report.frames.last().unwrap().relative_exposure;
    let near = |_: f64, _: f64, t: f64| (0.92..1.0).contains(&(t * longest));
    let (bd, bb) = (
        median_ratio(&detect, &truth, near),
        median_ratio(&blind, &truth, near),
    );
    eprintln!("median ratio near the clip: detected {bd:.4}, blind {bb:.4}");
    assert!((bd - 1.0).abs() < 0.003, "{bd}");
    assert!(bb < 0.99, "{bb}");
}

#[test]
fn flat_noiseless_patches_are_not_clips() {
    // A noise-free flat scene piles every code at one value: not a clip (it moves with the
    // exposure).
    let flat = Radiance::from_vec(64, 64, 1, vec![0.3; 64 * 64]).unwrap();
    let cam = Camera::noiseless(Curve::Linear, 12);
    let fr = frames(&cam, &flat, &[0.5, 1.0, 2.0]);
    let m = merge_raw(&fr, &RawMergeOptions::default(), &hdrkit_core::no_progress).unwrap();
    assert!(m
        .report
        .frames
        .iter()
        .all(|f| f.clip_detected == [false; 4]));
    assert!(
        m.radiance.iter().all(|&x| (x - 0.3).abs() < 1e-3),
        "{:?}",
        &m.radiance[..4]
    );
}

#[test]
fn saturated_everywhere_is_a_counted_lower_bound() {
    let mut r = Radiance::from_vec(32, 32, 1, vec![0.1; 32 * 32]).unwrap();
    for v in &mut r.data_mut()[..64] {
        *v = 1e6;
    }
    let cam = sensor(12, 20_000.0, 5.0, 1);
    let fr = frames(&cam, &r, &[0.1, 0.4]);
    let m = merge_raw(&fr, &RawMergeOptions::default(), &hdrkit_core::no_progress).unwrap();
    assert_eq!(m.report.saturated_everywhere, 64);
    assert!(m.variance[..64].iter().all(|v| v.is_infinite()));
    // The shortest frame's clip level: (white − black)/(white − black) / 0.1.
    assert!(
        m.radiance[..64].iter().all(|&x| (x - 10.0).abs() < 0.05),
        "{}",
        m.radiance[0]
    );
}

#[test]
fn bad_brackets_are_refused_with_the_reason() {
    let truth = scene(16, 16, 8.0);
    let cam = sensor(12, 20_000.0, 5.0, 1);
    let fr = frames(&cam, &truth, &[0.1, 0.4]);
    let merge = |fr: &[RawFrame]| {
        merge_raw(fr, &RawMergeOptions::default(), &hdrkit_core::no_progress)
            .unwrap_err()
            .to_string()
    };
    let mut other = fr.clone();
    other[1].info.model = "other camera".into();
    assert!(merge(&other).contains("mixed cameras"), "{}", merge(&other));
    let mut other = fr.clone();
    other[1].cfa = Bayer::BGGR;
    assert!(merge(&other).contains("Bayer pattern BGGR"));
    let mut other = fr.clone();
    other[0].info.exposure_time_s = None;
    assert!(merge(&other).contains("frame 1 has no exposure time"));
    let mut other = fr.clone();
    other[1].width = 8;
    other[1].data.truncate(8 * 16);
    assert!(merge(&other).contains("8×16"));
    assert!(merge(&[]).contains("at least one frame"));
}

#[test]
fn exposures_are_estimated_from_the_sites() {
    let truth = scene(240, 160, 14.0);
    let cam = sensor(14, 20_000.0, 5.0, 9);
    let true_times = times(5, 2.0, 0.8);
    let mut fr = frames(&cam, &truth, &true_times);
    // Recorded times off by up to ±30 %.
    for (f, p) in fr.iter_mut().zip([1.3, 0.72, 1.15, 0.8, 1.25]) {
        f.info.exposure_time_s = Some(f.info.exposure_time_s.unwrap() * p);
    }
    let est = hdrkit_raw::merge::estimate_exposures(&fr, &Default::default()).unwrap();
    let mut worst: f64 = 0.0;
    for i in 0..5 {
        for j in 0..5 {
            let r = (est.estimated_s[j] / est.estimated_s[i]) / (true_times[j] / true_times[i]);
            worst = worst.max((r - 1.0).abs());
        }
    }
    eprintln!("RAW exposure estimate: worst ratio error {worst:.5}");
    assert!(worst < 0.02, "{worst}");
    hdrkit_raw::merge::with_exposures(&mut fr, &est);
    let m = merge_raw(&fr, &RawMergeOptions::default(), &hdrkit_core::no_progress).unwrap();
    // On the estimated times the merge is unbiased up to the gauge (one common factor).
    let es: Vec<f64> = m
        .report
        .frames
        .iter()
        .map(|f| f.relative_exposure)
        .collect();
    let bright = |_: f64, _: f64, t: f64| es.iter().any(|e| (1.0 / 16.0..0.9).contains(&(t * e)));
    let ratio = median_ratio(&m, &truth, bright);
    let gauge = (true_times
        .iter()
        .zip(&est.estimated_s)
        .map(|(t, e)| (e / t).ln())
        .sum::<f64>()
        / 5.0)
        .exp();
    eprintln!("median ratio {ratio:.4}, gauge {gauge:.4}");
    assert!((ratio * gauge - 1.0).abs() < 0.01, "{ratio} {gauge}");
}
