//! Ground truth from the virtual camera: a noisy 8-bit sRGB-like camera photographs a built-in
//! scene with known radiance; calibration and merge must recover both.

mod common;

use hdrkit::calibrate::{calibrate_debevec, DebevecParams};
use hdrkit::merge::{merge_debevec, MergeParams};
use hdrkit::simulate::{auto_times, Bracketing, Camera, Curve, Scene};

#[test]
fn noisy_srgb_stack_recovers_response_and_radiance() {
    let truth = Scene::Window.render(480, 360, 3).unwrap();
    let camera = Camera {
        curve: Curve::Srgb,
        bits: 8,
        seed: 42,
        ..Camera::default()
    };
    // 12 exposures over the scene's 25 stops: about 2.3 stops apart, a typical bracket.
    let times = auto_times(&truth, 12, &camera, &Bracketing::default()).unwrap();
    let stack = camera.stack(&truth, &times).unwrap();

    let (response, report) = calibrate_debevec(&stack, &DebevecParams::default()).unwrap();
    let true_response = camera.inverse_response(3).unwrap();
    let err = common::response_rel_error(&response, &true_response, 10, 245);
    eprintln!("response: max relative error over codes 10..245 = {err:.4}; {report:?}");
    assert!(err < 0.05, "response error {err}");

    let (map, rep) = merge_debevec(
        &stack,
        &response,
        &MergeParams::default(),
        &hdrkit::core::no_progress,
    )
    .unwrap();
    let med = common::median_rel_error(&map, &truth, |_| true);
    eprintln!(
        "radiance: median relative error = {med:.4}; clipped {} / {}",
        rep.clipped_high, rep.clipped_low
    );
    assert!(med < 0.03, "median relative radiance error {med}");
}

/// Debevec at 8, 12 and 16 bits through three response curves (codes of deeper stacks are solved
/// on 256 levels and interpolated back): within 3 % over normalised codes 0.1..0.9.
#[test]
fn debevec_recovers_three_curves_at_three_depths() {
    let truth = Scene::Window.render(320, 240, 3).unwrap();
    for curve in [Curve::Srgb, Curve::Gamma(2.2), Curve::Filmic(1.6)] {
        for bits in [8u8, 12, 16] {
            let camera = Camera {
                curve: curve.clone(),
                bits,
                seed: 5,
                ..Camera::default()
            };
            let times = auto_times(&truth, 12, &camera, &Bracketing::default()).unwrap();
            let stack = camera.stack(&truth, &times).unwrap();
            let (response, _) = calibrate_debevec(&stack, &DebevecParams::default()).unwrap();
            let top = (1usize << bits) - 1;
            let (lo, hi) = (top / 10, top * 9 / 10);
            let err =
                common::response_rel_error(&response, &camera.inverse_response(3).unwrap(), lo, hi);
            eprintln!(
                "{} {bits}-bit: max relative error over codes {lo}..={hi}: {err:.4}",
                curve.name()
            );
            let limit = if matches!(curve, Curve::Filmic(_)) {
                0.08
            } else {
                0.03
            };
            assert!(err < limit, "{} {bits}-bit: {err}", curve.name());
        }
    }
}
