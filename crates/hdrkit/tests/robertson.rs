//! Robertson response recovery and merge: OpenCV's own test expectations
//! (../shared/data/opencv_hdr_testdata/TESTS.md), and ground truth from the virtual camera at 8, 12
//! and 16 bits through three response curves.

mod common;

use hdrkit::calibrate::robertson::{calibrate_robertson, RobertsonParams};
use hdrkit::core::{
    no_progress, testdata, CodeData, CodeImage, ExposureStack, Frame, Radiance, Response,
};
use hdrkit::merge::robertson::{merge_robertson, RobertsonMergeParams};
use hdrkit::simulate::{auto_times, Bracketing, Camera, Curve, Scene};
use hdrkit::tonemap::gamma_minmax;

/// Largest |a − b| over codes `lo..=hi` of every channel, with where it is.
fn max_abs_difference(a: &Response, b: &Response, lo: usize, hi: usize) -> (f64, usize, usize) {
    let mut worst = (0.0, 0, 0);
    for c in 0..a.channels() {
        for z in lo..=hi {
            let d = (a.channel(c)[z] - b.channel(c)[z]).abs();
            if d > worst.0 {
                worst = (d, c, z);
            }
        }
    }
    worst
}

fn assert_finite(r: &Response, what: &str) {
    for (c, t) in r.tables().iter().enumerate() {
        if let Some(z) = t.iter().position(|v| !v.is_finite() || *v < 0.0) {
            panic!("{what}: channel {c} code {z} is {}", t[z]);
        }
    }
}

/// The same stack with every code rounded down to an even value.
fn even_codes(stack: &ExposureStack) -> ExposureStack {
    let frames = stack
        .frames()
        .iter()
        .map(|f| {
            let im = &f.image;
            let data = match im.data() {
                CodeData::U8(v) => CodeData::U8(v.iter().map(|z| z & !1).collect()),
                CodeData::U16(v) => CodeData::U16(v.iter().map(|z| z & !1).collect()),
            };
            Frame {
                image: CodeImage::new(im.width(), im.height(), im.channels(), im.bits(), data)
                    .unwrap(),
                time: f.time,
                name: f.name.clone(),
            }
        })
        .collect();
    ExposureStack::new(frames).unwrap()
}

/// Photo_CalibrateRobertson.regression: OpenCV's defaults (30 iterations, threshold 0.01 on its
/// L1-sum criterion, Robertson weights, every pixel) against `calibrate/robertson.csv`, max abs
/// ≤ 0.1. Rows 0..=9 are excluded: no memorial pixel shows those codes, so the file has 0 there
/// and cv2 itself gives NaN (we fill them); every other row, the clipped code 255 (≈ 88, 120, 242)
/// included, is compared.
#[test]
fn calibrate_robertson_matches_opencv_expected_curve() {
    let Some(dir) = testdata::dir("opencv_hdr_testdata") else {
        return;
    };
    let stack = common::opencv_stack(&dir, None);
    let expected = hdrkit::io::read_response(&dir.join("calibrate/robertson.csv")).unwrap();
    let (ours, rep) =
        calibrate_robertson(&stack, &RobertsonParams::opencv(), &no_progress).unwrap();
    assert_finite(&ours, "OpenCV settings");
    let (worst, c, z) = max_abs_difference(&ours, &expected, 10, 255);
    eprintln!(
        "OpenCV settings: {} iterations, max |ours − robertson.csv| over codes 10..=255 = {worst:.4} \
         (channel {c}, code {z}; limit 0.1); observed levels {:?}",
        rep.iterations, rep.observed_levels
    );
    assert!(worst <= 0.1, "{worst} at channel {c} code {z}");
    assert!(rep.observed_levels.iter().all(|&n| n < 256), "{rep:?}");

    // hdrkit's defaults (leave-one-out update, Anderson acceleration, tighter criterion): another
    // estimator of the same curve; measured 2.4 % from OpenCV's over codes 13..250 (one scale).
    let (default, rep) = calibrate_robertson(&stack, &Default::default(), &no_progress).unwrap();
    assert_finite(&default, "defaults");
    let rel = common::response_rel_error(&default, &expected, 13, 250);
    eprintln!(
        "defaults: {} iterations, max relative difference from robertson.csv over codes 13..250 \
         = {rel:.4}",
        rep.iterations
    );
    assert!(rel < 0.05, "{rel}");
}

/// opencv/opencv#18180 (Photo_CalibrateRobertson.bug_18180 needs images that are not here): code
/// levels that never occur gave NaN. The memorial stack with every code rounded down to even
/// leaves all odd levels empty; they must come out finite, between their neighbours.
#[test]
fn even_codes_only_calibrate_without_nan() {
    let Some(dir) = testdata::dir("opencv_hdr_testdata") else {
        return;
    };
    let stack = even_codes(&common::opencv_stack(&dir, None));
    for (what, p) in [
        ("OpenCV settings", RobertsonParams::opencv()),
        (
            "OpenCV settings, 2 iterations",
            RobertsonParams {
                max_iter: 2,
                ..RobertsonParams::opencv()
            },
        ),
        ("defaults", RobertsonParams::default()),
    ] {
        let (r, rep) = calibrate_robertson(&stack, &p, &no_progress).unwrap();
        assert_finite(&r, what);
        assert!(rep.observed_levels.iter().all(|&n| n <= 128), "{rep:?}");
        for t in r.tables() {
            for z in (11..255).step_by(2) {
                let (lo, hi) = (t[z - 1].min(t[z + 1]), t[z - 1].max(t[z + 1]));
                assert!(t[z] >= lo && t[z] <= hi, "{what}: code {z}");
            }
        }
        eprintln!("{what}: no NaN; observed levels {:?}", rep.observed_levels);
    }
}

/// Photo_MergeRobertson.regression_depth_consistency: 8-bit and ×257 16-bit stacks merge alike
/// after OpenCV's plain Tonemap (min–max, gamma 1), within 3e-2 — with OpenCV's default linear
/// response, and for the whole pipeline (Robertson calibration on each stack, then the merge).
#[test]
fn eight_and_sixteen_bit_stacks_merge_alike() {
    let Some(dir) = testdata::dir("opencv_hdr_testdata") else {
        return;
    };
    let s8 = common::opencv_stack(&dir, None);
    let s16 = common::widen_to_16(&s8);
    let (r8, _) = calibrate_robertson(&s8, &Default::default(), &no_progress).unwrap();
    let (r16, rep16) = calibrate_robertson(&s16, &Default::default(), &no_progress).unwrap();
    assert_eq!(r16.bits(), 16);
    assert!(rep16.observed_levels.iter().all(|&n| n <= 256), "{rep16:?}");
    let linear = Response::linear(8, 3).unwrap();
    let m = RobertsonMergeParams::default();
    for (a, b, what) in [(&linear, &linear, "linear"), (&r8, &r16, "calibrated")] {
        let (h8, rep8) = merge_robertson(&s8, a, &m, &no_progress).unwrap();
        let (h16, _) = merge_robertson(&s16, b, &m, &no_progress).unwrap();
        assert!(h8.first_non_finite().is_none() && h16.first_non_finite().is_none());
        let (t8, t16) = (gamma_minmax(&h8, 1.0), gamma_minmax(&h16, 1.0));
        let worst = t8
            .data()
            .iter()
            .zip(t16.data())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        eprintln!(
            "{what} response: max |8-bit − 16-bit| after Tonemap = {worst:e}; clipped {} / {}",
            rep8.clipped_high, rep8.clipped_low
        );
        assert!(worst <= 3e-2, "{what}: {worst}");
    }
}

/// 12 exposures of the Window scene, one stop apart on average, in steps of 0.7, 1.2 and 1.0
/// stops (so the ratios are not all powers of one number), centred on `auto_times`' bracket.
fn bracket(truth: &Radiance, camera: &Camera) -> Vec<f64> {
    let t = auto_times(truth, 12, camera, &Bracketing::default()).unwrap();
    let mid = (t[5] * t[6]).sqrt();
    let mut stops = vec![0.0];
    for i in 0..11 {
        stops.push(stops[i] + [0.7, 1.2, 1.0][i % 3]);
    }
    let centre = stops[11] / 2.0;
    stops.iter().map(|s| mid * 2f64.powf(s - centre)).collect()
}

/// Like `common::response_rel_error` (one best scale over `lo..=hi`, median log ratio), but on the
/// geometric mean of each bin of `bin` consecutive codes, per channel.
fn binned_rel_error(got: &Response, truth: &Response, lo: usize, hi: usize, bin: usize) -> f64 {
    let ratio = |c: usize, z: usize| (got.channel(c)[z] / truth.channel(c)[z]).ln();
    let logs = (0..got.channels())
        .flat_map(|c| (lo..=hi).map(move |z| ratio(c, z)))
        .collect();
    let scale = common::median(logs);
    let mut worst: f64 = 0.0;
    for c in 0..got.channels() {
        for start in (lo..=hi).step_by(bin) {
            let end = (start + bin - 1).min(hi);
            let mean = (start..=end).map(|z| ratio(c, z)).sum::<f64>() / (end - start + 1) as f64;
            worst = worst.max(((mean - scale).exp() - 1.0).abs());
        }
    }
    worst
}

/// The virtual camera (noise on: 20 000 e⁻ full well, shot and read noise) photographs the Window
/// scene 12 times ([`bracket`]) at 8, 12 and 16 bits through the sRGB, gamma 2.2 and filmic
/// (contrast 1.6) curves. Over the well-exposed codes, normalised 0.1..0.9, Robertson's curve
/// (defaults) is within 3 % of the truth after one scale: per level at 8 and 12 bits; at 16 bits,
/// where each level is the mean of ~30 observations and carries that much noise, in 256-level
/// bins (8-bit resolution), with the per-level error within 10 %. Below 0.1 the shot noise of
/// dark samples biases every level's mean (errors-in-variables: a code selects the pixels whose
/// noise pushed them there), a few percent at 0.05.
#[test]
fn synthetic_truth_at_8_12_and_16_bits() {
    let truth = Scene::Window.render(480, 360, 3).unwrap();
    let mut failures = vec![];
    for curve in [Curve::Srgb, Curve::Gamma(2.2), Curve::Filmic(1.6)] {
        for bits in [8u8, 12, 16] {
            let camera = Camera {
                curve: curve.clone(),
                bits,
                seed: 7,
                ..Camera::default()
            };
            let stack = camera.stack(&truth, &bracket(&truth, &camera)).unwrap();
            let (r, rep) = calibrate_robertson(&stack, &Default::default(), &no_progress).unwrap();
            assert_finite(&r, &curve.name());
            let true_response = camera.inverse_response(3).unwrap();
            let top = ((1usize << bits) - 1) as f64;
            let (lo, hi) = ((0.1 * top).round() as usize, (0.9 * top).round() as usize);
            let per_level = common::response_rel_error(&r, &true_response, lo, hi);
            let binned = binned_rel_error(&r, &true_response, lo, hi, 256);
            let wide = common::response_rel_error(
                &r,
                &true_response,
                (0.05 * top).round() as usize,
                (0.95 * top).round() as usize,
            );
            let bins = if bits == 16 {
                format!(", in 256-level bins {binned:.4}")
            } else {
                String::new()
            };
            eprintln!(
                "{} {bits}-bit: {} iterations, max relative error over codes {lo}..={hi}: per \
                 level {per_level:.4}{bins}; per level over 0.05..0.95: {wide:.4}",
                curve.name(),
                rep.iterations,
            );
            let ok = if bits < 16 {
                per_level <= 0.03
            } else {
                binned <= 0.03 && per_level <= 0.10
            };
            if !ok {
                failures.push(format!(
                    "{} {bits}-bit: {per_level} / {binned}",
                    curve.name()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// The Robertson merge through the true response recovers the scene (median relative error) and
/// never leaves a pixel black because it is clipped in every exposure (OpenCV's MergeRobertson
/// gives 0 there).
#[test]
fn merge_recovers_synthetic_radiance_and_clipped_pixels_are_not_black() {
    let truth = Scene::Window.render(320, 240, 3).unwrap();
    let camera = Camera {
        seed: 3,
        ..Camera::default()
    };
    let times = auto_times(&truth, 12, &camera, &Bracketing::default()).unwrap();
    let stack = camera.stack(&truth, &times).unwrap();
    let response = camera.inverse_response(3).unwrap();
    let (map, rep) = merge_robertson(&stack, &response, &Default::default(), &no_progress).unwrap();
    let med = common::median_rel_error(&map, &truth, |_| true);
    eprintln!(
        "radiance: median relative error {med:.4}; clipped {} / {}",
        rep.clipped_high, rep.clipped_low
    );
    assert!(med < 0.03, "{med}");
    // Only the three longest exposures: the bright window clips in all of them.
    let short = camera.stack(&truth, &times[9..]).unwrap();
    let (map, rep) = merge_robertson(&short, &response, &Default::default(), &no_progress).unwrap();
    assert!(rep.clipped_high > 0, "{rep:?}");
    let black = (0..map.pixel_count())
        .filter(|&p| {
            (0..3).all(|c| short.frames()[0].image.code(p, c) as usize == 255)
                && map.pixel(p % 320, p / 320).iter().any(|&v| v <= 0.0)
        })
        .count();
    assert_eq!(black, 0);
}
