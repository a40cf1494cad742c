//! OpenCV's own HDR test expectations (../shared/data/opencv_hdr_testdata/TESTS.md), replayed.

mod common;

use hdrkit::calibrate::{calibrate_debevec, DebevecParams, Sampling};
use hdrkit::core::{testdata, Weight};
use hdrkit::merge::{merge_debevec, MergeParams};
use hdrkit::tonemap::gamma_minmax;

fn opencv_settings(samples: usize, weight: Weight) -> DebevecParams {
    DebevecParams {
        samples,
        lambda: 10.0,
        sampling: Sampling::Grid,
        weight,
        ..Default::default()
    }
}

fn max_relative_difference(
    ours: &hdrkit::core::Response,
    expected: &hdrkit::core::Response,
) -> f64 {
    let mut worst: f64 = 0.0;
    for c in 0..3 {
        for z in 0..256 {
            let (a, e) = (ours.channel(c)[z], expected.channel(c)[z]);
            worst = worst.max((a - e).abs() / a);
        }
    }
    worst
}

/// Photo_CalibrateDebevec.regression: max |resp − expected| / resp < 0.25 over all codes and
/// channels, with grid sampling, 70 samples and λ 10.
///
/// OpenCV changed its Debevec weight in 2025 (opencv/opencv#27270, for #24966): before, the
/// never-zero triangle (`calibrate/debevec_older_1a1ce12.csv` is that version's expected curve);
/// since, a hat that is zero at both ends (`calibrate/debevec.csv`, which cv2 5.1 reproduces to
/// 0.069). Both are replayed: triangle against the older file, hat against the current one.
#[test]
fn calibrate_debevec_matches_opencv_expected_curves() {
    let Some(dir) = testdata::dir("opencv_hdr_testdata") else {
        return;
    };
    let stack = common::opencv_stack(&dir, None);
    for (weight, file) in [
        (Weight::Triangle, "calibrate/debevec_older_1a1ce12.csv"),
        (Weight::Hat, "calibrate/debevec.csv"),
    ] {
        let (ours, _) = calibrate_debevec(&stack, &opencv_settings(70, weight)).unwrap();
        let expected = hdrkit::io::read_response(&dir.join(file)).unwrap();
        let worst = max_relative_difference(&ours, &expected);
        eprintln!(
            "{} weight vs {file}: max relative difference {worst:.4} (limit 0.25)",
            weight.name()
        );
        assert!(worst < 0.25, "{} vs {file}: {worst}", weight.name());
    }
}

/// Photo_MergeDebevec.regression_depth_consistency: 8-bit and ×257 16-bit stacks give the same map
/// after OpenCV's plain Tonemap (min–max, gamma 1), within 2e-2 — for our full pipeline (calibrate
/// on the same images, then merge) and for the linear response OpenCV's test uses.
#[test]
fn eight_and_sixteen_bit_stacks_merge_alike() {
    let Some(dir) = testdata::dir("opencv_hdr_testdata") else {
        return;
    };
    let s8 = common::opencv_stack(&dir, None);
    let s16 = common::widen_to_16(&s8);
    let p = DebevecParams::default();
    let (r8, _) = calibrate_debevec(&s8, &p).unwrap();
    let (r16, _) = calibrate_debevec(&s16, &p).unwrap();
    assert_eq!(r16.bits(), 16);
    let linear = hdrkit::core::Response::linear(8, 3).unwrap();
    for (a, b, what) in [(&r8, &r16, "calibrated"), (&linear, &linear, "linear")] {
        let m = MergeParams::default();
        let (h8, _) = merge_debevec(&s8, a, &m, &hdrkit::core::no_progress).unwrap();
        let (h16, _) = merge_debevec(&s16, b, &m, &hdrkit::core::no_progress).unwrap();
        let (t8, t16) = (gamma_minmax(&h8, 1.0), gamma_minmax(&h16, 1.0));
        let worst = t8
            .data()
            .iter()
            .zip(t16.data())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        eprintln!("{what} response: max |8-bit − 16-bit| after Tonemap = {worst:e}");
        assert!(worst <= 2e-2, "{what}: {worst}");
    }
}

/// Photo_CalibrateDebevec.bug_24966: exposures 1..5 (16..1 s), curves from 200, 300 and 400
/// samples agree within 5 over codes 15..239 (consecutive pairs).
#[test]
fn sample_count_does_not_change_the_curve() {
    let Some(dir) = testdata::dir("opencv_hdr_testdata") else {
        return;
    };
    let stack = common::opencv_stack(&dir, Some(&[1, 2, 3, 4, 5]));
    let curves: Vec<_> = [200, 300, 400]
        .iter()
        .map(|&n| {
            calibrate_debevec(&stack, &opencv_settings(n, Weight::Hat))
                .unwrap()
                .0
        })
        .collect();
    for pair in curves.windows(2) {
        let mut worst: f64 = 0.0;
        for c in 0..3 {
            for z in 15..=239 {
                worst = worst.max((pair[0].channel(c)[z] - pair[1].channel(c)[z]).abs());
            }
        }
        eprintln!("max |difference| between sample counts: {worst:.4}");
        assert!(worst < 5.0, "{worst}");
    }
}
