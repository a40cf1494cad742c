//! Exposure estimation on the real stacks of ../shared/data: through the response recovered
//! with the recorded times, the pixels agree with the times where those are right (the
//! Memorial list, OpenCV's list, frobisher's EXIF), and with the times perturbed by ±30 % they
//! still give the recorded ratios back (the response recovered from the recorded times, as a
//! user with a camera calibrated once would have).

use hdrkit::calibrate::{calibrate_debevec, DebevecParams};
use hdrkit::core::{testdata, ExposureStack};
use hdrkit::merge::{estimate_exposures, EstimateOptions};

fn stacks() -> Vec<(&'static str, ExposureStack)> {
    let mut out = Vec::new();
    if let Some(dir) = testdata::dir("debevec_memorial") {
        let list = hdrkit::io::read_exposure_list(&dir.join("exposures.txt")).unwrap();
        out.push(("Memorial", hdrkit::io::load_stack(&list).unwrap()));
    }
    if let Some(stack) = hdrkit_testkit::opencv_memorial() {
        out.push(("OpenCV", stack));
    }
    if let Some(dir) = testdata::dir("colour_hdri_tests_datasets") {
        let d = dir.join("frobisher_001");
        let list: Vec<_> = ["IMG_2600.jpg", "IMG_2601.jpg", "IMG_2602.jpg"]
            .iter()
            .map(|f| {
                let p = d.join(f);
                let t = hdrkit::io::read_exif(&p).unwrap().exposure_time.unwrap();
                (p, t)
            })
            .collect();
        out.push(("frobisher", hdrkit::io::load_stack(&list).unwrap()));
    }
    if out.is_empty() {
        eprintln!("SKIPPED exposure_estimate: ../shared/data is absent");
    }
    out
}

fn worst_ratio_error(a: &[f64], b: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..a.len() {
        for j in i + 1..a.len() {
            worst = worst.max(((a[j] / a[i]) / (b[j] / b[i]) - 1.0).abs());
        }
    }
    worst
}

#[test]
fn the_real_stacks_agree_with_their_recorded_times() {
    for (name, stack) in stacks() {
        let recorded = stack.times();
        let (response, _) = calibrate_debevec(&stack, &DebevecParams::default()).unwrap();
        let est = estimate_exposures(&stack, &response, &EstimateOptions::default()).unwrap();
        let mut order: Vec<usize> = (0..recorded.len()).collect();
        order.sort_by(|&i, &j| recorded[i].total_cmp(&recorded[j]));
        let adjacent: Vec<f64> = order
            .windows(2)
            .map(|p| {
                (est.estimated_s[p[1]] / est.estimated_s[p[0]]) / (recorded[p[1]] / recorded[p[0]])
                    - 1.0
            })
            .collect();
        let shown: Vec<String> = adjacent
            .iter()
            .map(|e| format!("{:+.1}", e * 100.0))
            .collect();
        let worst = worst_ratio_error(&est.estimated_s, &recorded);
        eprintln!(
            "{name}: adjacent ratios against the recorded ones (%, shortest first): {}; over the \
             whole bracket {:.1} %",
            shown.join(" "),
            worst * 100.0
        );
        // Shutters are not exact (a nominal 2× step of a mechanical shutter is typically right to
        // a few per cent): every step agrees with the recorded one within 6 %.
        let step = adjacent.iter().fold(0f64, |m, e| m.max(e.abs()));
        assert!(step < 0.06, "{name}: a step {step} off the recorded one");
        // Perturbed by up to ±30 %, the recorded ratios come back (the same response).
        let perturbed: Vec<f64> = recorded
            .iter()
            .enumerate()
            .map(|(i, t)| t * [1.3, 0.75, 1.1, 0.7, 1.25][i % 5])
            .collect();
        let again = estimate_exposures(
            &stack.clone().with_times(&perturbed).unwrap(),
            &response,
            &EstimateOptions::default(),
        )
        .unwrap();
        let drift = worst_ratio_error(&again.estimated_s, &est.estimated_s);
        eprintln!(
            "{name}: perturbed ±30 %, estimates within {:.3} % of the unperturbed",
            drift * 100.0
        );
        assert!(drift < 0.02, "{name}: {drift}");
    }
}
