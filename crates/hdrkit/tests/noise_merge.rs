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

/// The shared-pass leave-one-out estimates against merging the stack without each frame: equal
/// where the weights do not depend on the estimate's noise (a noiseless camera), and within a
/// fraction of the noise where they do.
#[test]
fn leave_one_out_matches_merging_without_the_frame() {
    use hdrkit::merge::{leave_one_out, NoiseModel, NoiseSource};
    let truth = Scene::Window.render(160, 120, 3).unwrap();
    let times: Vec<f64> = (0..7).map(|i| 2f64.powi(i - 5)).collect();
    let model = NoiseModel {
        shot: 1e-3,
        read: 2e-3,
        model_error: 0.01,
    };
    let params = NoiseMergeParams {
        noise: NoiseSource::Given(model),
        ..NoiseMergeParams::default()
    };
    let held = [0, 3, 6];
    for (camera, tolerance) in [
        (Camera::noiseless(Curve::Srgb, 8), 1e-4),
        (
            Camera {
                seed: 3,
                ..Camera::default()
            },
            0.01,
        ),
    ] {
        let stack = camera.stack(&truth, &times).unwrap();
        let response = camera.inverse_response(3).unwrap();
        let (used, maps) = leave_one_out(&stack, &response, &params, &held).unwrap();
        assert_eq!(used, model);
        for (&k, map) in held.iter().zip(&maps) {
            let sub = stack.without(k).unwrap();
            let direct =
                merge_noise_optimal(&sub, &response, &params, None, &hdrkit::core::no_progress)
                    .unwrap()
                    .radiance;
            let mut diffs: Vec<f32> = map
                .data()
                .iter()
                .zip(direct.data())
                .map(|(a, b)| (a - b).abs() / b.abs().max(1e-6))
                .collect();
            diffs.sort_by(f32::total_cmp);
            let median = diffs[diffs.len() / 2];
            let p99 = diffs[diffs.len() * 99 / 100];
            eprintln!("frame {k}: median relative difference {median:.2e}, 99th {p99:.2e}");
            assert!(median <= tolerance as f32 && p99 <= 10.0 * tolerance as f32);
        }
    }
    assert!(leave_one_out(
        &Camera::default().stack(&truth, &times).unwrap(),
        &Camera::default().inverse_response(3).unwrap(),
        &params,
        &[7]
    )
    .is_err());
}
