//! The noise-aware merge against Debevec's on the virtual camera, where the truth is known.

mod common;

use hdrkit::calibrate::{calibrate_debevec, DebevecParams};
use hdrkit::merge::{merge_debevec, merge_noise_optimal, MergeParams, NoiseMergeParams};
use hdrkit::simulate::{auto_times, Bracketing, Camera, Curve, Scene};

#[test]
fn noise_optimal_merge_beats_debevec_and_finds_the_sensor_noise() {
    let truth = Scene::Window.render(480, 360, 3).unwrap();
    let camera = Camera {
        curve: Curve::Srgb,
        bits: 8,
        seed: 7,
        ..Camera::default()
    };
    let times = auto_times(&truth, 12, &camera, &Bracketing::default()).unwrap();
    let stack = camera.stack(&truth, &times).unwrap();
    let true_response = camera.inverse_response(3).unwrap();
    let (calibrated, _) = calibrate_debevec(&stack, &DebevecParams::default()).unwrap();
    for (name, response) in [
        ("true response", &true_response),
        ("calibrated response", &calibrated),
    ] {
        let (debevec, _) = merge_debevec(
            &stack,
            response,
            &MergeParams::default(),
            &hdrkit::core::no_progress,
        )
        .unwrap();
        let noisy = merge_noise_optimal(
            &stack,
            response,
            &NoiseMergeParams::default(),
            None,
            &hdrkit::core::no_progress,
        )
        .unwrap();
        let e_debevec = common::median_rel_error(&debevec, &truth, |_| true);
        let e_noise = common::median_rel_error(&noisy.radiance, &truth, |_| true);
        eprintln!("{name}: median relative error Debevec {e_debevec:.4}, noise-optimal {e_noise:.4}; model {:?}", noisy.model);
        assert!(
            e_noise < e_debevec,
            "{name}: noise-optimal {e_noise} vs Debevec {e_debevec}"
        );
        assert!(noisy.variance.data().iter().all(|v| *v > 0.0));
    }
    // The fitted model against the camera's: in units of f⁻¹ (f⁻¹(code 128) = 1), shot noise is
    // 1/(full well · x_mid) with x_mid the normalised exposure of code 128.
    let x_mid = Curve::Srgb.inverse(128.0 / 255.0, 0).unwrap();
    let shot_true = 1.0 / (camera.full_well_electrons * x_mid);
    let fitted = merge_noise_optimal(
        &stack,
        &true_response,
        &NoiseMergeParams::default(),
        None,
        &hdrkit::core::no_progress,
    )
    .unwrap()
    .model;
    eprintln!(
        "shot factor: fitted {:.3e}, true {shot_true:.3e}",
        fitted.shot
    );
    assert!(
        fitted.shot > 0.5 * shot_true && fitted.shot < 2.0 * shot_true,
        "{fitted:?} vs {shot_true}"
    );
}
