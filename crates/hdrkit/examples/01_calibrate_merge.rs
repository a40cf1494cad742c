//! Calibrate and merge on a virtual camera, where the truth is known.
//!
//! A noisy 8-bit sRGB camera photographs the built-in `window` scene (about 7.5 decades) nine
//! times; each of the three response-recovery methods goes through the library's single entry
//! (`calibrate::calibrate`), the stack is merged through the recovered curve with the default
//! noise-optimal merge (`merge::merge`), and the map is compared with the scene's radiance.
//!
//! `cargo run --release -p hdrkit --example 01_calibrate_merge`

use hdrkit::calibrate::{self, Method};
use hdrkit::core::{no_progress, stats, Radiance};
use hdrkit::merge::{self, MergeMethod};
use hdrkit::simulate::{auto_times, Bracketing, Camera, Scene};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The scene (linear radiance, 3 channels) and a bracket that covers it.
    let truth = Scene::Window.render(320, 240, 3)?;
    let camera = Camera {
        seed: 7,
        ..Camera::default() // sRGB curve, 8 bits, shot and read noise
    };
    // auto_times brackets the scene in equal steps; every other time is moved by 0.4 stops,
    // because on a bracket whose ratios are all powers of one ratio Robertson's curve is fixed
    // only up to a factor periodic in log exposure (Grossberg & Nayar's ambiguity; see
    // `calibrate::equal_ratio_step`). Debevec and Mitsunaga do not mind either way.
    let mut times = auto_times(&truth, 9, &camera, &Bracketing::default())?;
    for t in times.iter_mut().skip(1).step_by(2) {
        *t *= 2f64.powf(0.4);
    }
    let stack = camera.stack(&truth, &times)?;
    println!(
        "stack: {} frames of {}x{}, {:.2e} .. {:.2e} s",
        times.len(),
        truth.width(),
        truth.height(),
        times[0],
        times[times.len() - 1]
    );

    let methods = [
        Method::Debevec(Default::default()),
        Method::Robertson(Default::default()),
        Method::Mitsunaga(Default::default()),
    ];
    for method in &methods {
        // One entry for every method; the curve comes back physically valid.
        let cal = calibrate::calibrate(&stack, method, &no_progress)?;
        // One entry for every merge; no ghost masks here.
        let merged = merge::merge(
            &stack,
            &cal.response,
            &MergeMethod::default(),
            None,
            &no_progress,
        )?;
        println!(
            "{:<10} repairs {:>2}  clipped {:>3}/{:<3}  median relative error {:.2} %",
            method.name(),
            cal.repairs.len(),
            merged.report.clipped_high,
            merged.report.clipped_low,
            100.0 * median_relative_error(&merged.radiance, &truth)
        );
    }
    Ok(())
}

/// Median `|k·x − t| / t` over the values, with `k` the median ratio `t / x`: a response is
/// recovered only up to a scale (hdrkit's gauge puts f⁻¹ of the middle code at 1), so the map
/// is first brought to the scene's units.
fn median_relative_error(got: &Radiance, truth: &Radiance) -> f64 {
    let pairs: Vec<(f32, f32)> = got
        .data()
        .iter()
        .zip(truth.data())
        .filter(|(&g, &t)| g > 0.0 && t > 0.0 && g.is_finite())
        .map(|(&g, &t)| (g, t))
        .collect();
    let ratios: Vec<f32> = pairs.iter().map(|(g, t)| t / g).collect();
    let k = stats::median(&ratios).unwrap_or(1.0) as f32;
    let errors: Vec<f32> = pairs.iter().map(|(g, t)| (k * g - t).abs() / t).collect();
    stats::median(&errors).unwrap_or(f64::NAN)
}
