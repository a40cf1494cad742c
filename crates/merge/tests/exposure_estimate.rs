//! Exposure estimation against the virtual camera's true times: brackets whose recorded times
//! are off by up to ±30 % come back within 2 % in every ratio, through several response curves
//! and with a moving object in one frame.

use hdrkit_core::ExposureStack;
use hdrkit_merge::{estimate_exposures, EstimateOptions};
use hdrkit_simulate::{Camera, Curve, Scene};
use rand::{Rng, SeedableRng};

/// A stack of `frames` with their `times`.
fn stack_of(frames: Vec<hdrkit_core::CodeImage>, times: &[f64]) -> ExposureStack {
    ExposureStack::new(
        frames
            .into_iter()
            .zip(times)
            .enumerate()
            .map(|(i, (image, &time))| hdrkit_core::Frame {
                image,
                time,
                name: format!("frame {i}"),
            })
            .collect(),
    )
    .unwrap()
}

/// Largest relative error of any ratio between estimated times against the true ones.
fn worst_ratio_error(estimated: &[f64], truth: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..truth.len() {
        for j in 0..truth.len() {
            let e = (estimated[j] / estimated[i]) / (truth[j] / truth[i]) - 1.0;
            worst = worst.max(e.abs());
        }
    }
    worst
}

#[test]
fn perturbed_times_are_recovered_within_two_percent() {
    let radiance = Scene::Window.render(320, 240, 3).unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(12);
    let cases = [
        (Curve::Srgb, 8u8, 7usize, 1.0),
        (Curve::Gamma(2.2), 8, 5, 2.0),
        (Curve::Filmic(1.6), 8, 9, 1.0),
        (Curve::Srgb, 12, 5, 1.5),
        (Curve::Linear, 14, 4, 2.5),
    ];
    for (k, (curve, bits, n, stops)) in cases.into_iter().enumerate() {
        let camera = Camera {
            curve: curve.clone(),
            bits,
            seed: k as u64,
            ..Camera::default()
        };
        let truth: Vec<f64> = (0..n).map(|i| 2e-3 * 2f64.powf(stops * i as f64)).collect();
        let frames = camera.render_stack(&radiance, &truth).unwrap();
        // What the camera recorded: off by up to ±30 % each.
        let nominal: Vec<f64> = truth
            .iter()
            .map(|t| t * (1.0 + rng.random_range(-0.3..0.3)))
            .collect();
        let stack = stack_of(frames, &nominal);
        let response = camera.inverse_response(3).unwrap();
        let est = estimate_exposures(&stack, &response, &EstimateOptions::default()).unwrap();
        let (before, after) = (
            worst_ratio_error(&nominal, &truth),
            worst_ratio_error(&est.estimated_s, &truth),
        );
        eprintln!(
            "{} {bits} bits, {n} frames {stops} stops: worst ratio error {before:.3} nominal, \
             {after:.5} estimated; rms residual {:.2e}",
            curve.name(),
            est.rms_residual
        );
        assert!(after < 0.02, "worst ratio error {after}");
        // The gauge: the geometric mean of the nominal times is kept.
        let gm = |t: &[f64]| (t.iter().map(|t| t.ln()).sum::<f64>() / t.len() as f64).exp();
        assert!((gm(&est.estimated_s) / gm(&nominal) - 1.0).abs() < 1e-9);
    }
}

#[test]
fn a_moving_object_is_an_outlier() {
    let radiance = Scene::Window.render(320, 240, 3).unwrap();
    let camera = Camera::default();
    let truth = [4e-3, 1.6e-2, 6.4e-2, 0.256];
    let mut frames = camera.render_stack(&radiance, &truth).unwrap();
    // A bright object crosses a fifth of frame 2.
    let mut codes: Vec<u8> = match frames[2].data() {
        hdrkit_core::CodeData::U8(v) => v.clone(),
        _ => unreachable!(),
    };
    for y in 60..180 {
        for x in 100..220 {
            for c in 0..3 {
                codes[(y * 320 + x) * 3 + c] = 200;
            }
        }
    }
    frames[2] = hdrkit_core::CodeImage::from_u8(320, 240, 3, codes).unwrap();
    let stack = stack_of(frames, &truth);
    let est = estimate_exposures(
        &stack,
        &camera.inverse_response(3).unwrap(),
        &EstimateOptions::default(),
    )
    .unwrap();
    let err = worst_ratio_error(&est.estimated_s, &truth);
    let rejected: usize = est.pairs.iter().map(|p| p.outliers).sum();
    eprintln!("moving object: worst ratio error {err:.4}, {rejected} samples rejected");
    assert!(err < 0.02 && rejected > 100, "{err} {rejected}");
}

#[test]
fn frames_without_overlap_are_named() {
    let radiance = Scene::Window.render(64, 48, 3).unwrap();
    let camera = Camera::noiseless(Curve::Srgb, 8);
    // Twenty stops apart: nothing is well exposed in both.
    let truth = [1e-4, 1e-4 * 2f64.powi(20)];
    let frames = camera.render_stack(&radiance, &truth).unwrap();
    let stack = stack_of(frames, &truth);
    let e = estimate_exposures(
        &stack,
        &camera.inverse_response(3).unwrap(),
        &EstimateOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("frame 1") && e.contains("too few"), "{e}");
}
