//! Stereo HDR video, spatial mode (seed 002, §3.4): two ordinary 8-bit cameras side by side, the
//! left exposing 4× longer than the right; each view borrows, through exposure-aware disparity,
//! what the other saw where it is itself clipped, and both become HDR.
//!
//! The pair comes from hdrkit-video's layered test scene (a background and fronto-parallel
//! layers of known disparity, a bright window and a dark doorway) through two virtual cameras
//! captured in lockstep, the way `hdrkit capture --virtual` does it; the result is compared with
//! the scene's true disparity and radiance.
//!
//! `cargo run --release -p hdrkit --example 05_stereo`

use std::sync::Arc;

use hdrkit::simulate::Camera;
use hdrkit::stereo::spatial::{spatial_hdr, SpatialParams};
use hdrkit::video::{capture, CaptureConfig, LayeredScene, SyncMode, Timing, View, VirtualCamera};

/// The seed's exposure times: 6.71 ms and four times that.
const SHORT: f64 = 6.71e-3;
const LONG: f64 = 4.0 * SHORT;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A small rig: 320 × 240 (the demo scene scales its disparities with the width).
    let scene = Arc::new(LayeredScene::demo(320, 240, &[])?);
    let camera = Camera::default(); // 8-bit sRGB with noise
    let mut rig = vec![
        VirtualCamera::stereo(
            0,
            camera.clone(),
            scene.clone(),
            View::Left,
            Timing::default(),
        )?,
        VirtualCamera::stereo(
            1,
            camera.clone(),
            scene.clone(),
            View::Right,
            Timing::default(),
        )?,
    ];
    let config = CaptureConfig {
        frames: 1,
        exposures: vec![vec![LONG], vec![SHORT]], // left long, right short
        mode: SyncMode::Lockstep,
    };
    let log = capture(&mut rig, &config)?;
    let (left, right) = (&log.frames[0][0], &log.frames[1][0]);

    // The spatial mode through the camera's inverse response (a calibration would recover it).
    let response = camera.inverse_response(3)?;
    let start = std::time::Instant::now();
    let hdr = spatial_hdr(
        &left.codes,
        left.exposure,
        &right.codes,
        right.exposure,
        &response,
        &SpatialParams::default(),
    )?;
    let elapsed = start.elapsed();
    let r = &hdr.report.left;
    println!(
        "left view: {} regions: {} kept (clipped in the other view), {} clipped here, {} matched; \
         {} ms",
        r.regions,
        r.clipped_there,
        r.clipped_here,
        r.matchable,
        elapsed.as_millis()
    );

    // Disparity against the truth, where the left view took one.
    let truth = scene.render(View::Left, left.start)?;
    let (mut err, mut within) = (Vec::new(), 0usize);
    for (e, t) in hdr.left_disparity.data().iter().zip(truth.disparity.data()) {
        if e.is_finite() {
            let d = (e - t).abs();
            within += usize::from(d <= 1.0);
            err.push(d);
        }
    }
    println!(
        "left disparity: {} pixels, mean error {:.2} px, {:.1} % within 1 px (max disparity {} px)",
        err.len(),
        err.iter().sum::<f32>() / err.len().max(1) as f32,
        100.0 * within as f64 / err.len().max(1) as f64,
        scene.max_disparity()
    );

    // Radiance where the long left view is clipped: alone it only knows "at least the top code";
    // the HDR view has the short view's measurement there. Exposure 1 is f⁻¹(255), per second.
    let gauge = response.channel(0)[255] as f32;
    let (mut alone, mut merged) = (Vec::new(), Vec::new());
    let top = gauge / LONG as f32;
    for (p, px) in truth.radiance.data().chunks_exact(3).enumerate() {
        let clipped = (0..3).any(|c| left.codes.code(p, c) == 255);
        if clipped {
            for (c, &t) in px.iter().enumerate() {
                let t = t * gauge;
                alone.push((top.min(t) / t).log2().abs());
                merged.push((hdr.left.data()[3 * p + c] / t).log2().abs());
            }
        }
    }
    let median = |v: &[f32]| hdrkit::core::stats::median(v).unwrap_or(f64::NAN);
    println!(
        "{} values clipped in the long left view: median |log2 error| {:.2} stops alone, {:.2} \
         stops after the spatial merge",
        alone.len(),
        median(&alone),
        median(&merged)
    );
    Ok(())
}
