//! A polarization camera: simulate a 0°/45°/90°/135° micro-polarizer mosaic of a scene with
//! known irradiance, degree (DoP) and angle (AoP) of polarization, recover the Stokes maps, DoP
//! and AoP, then single-shot HDR from the four polarizers (Algorithm 1 of the polarization seed).
//!
//! Scene: 160 × 120 units (one 2 × 2 cell each, so a 320 × 240 mosaic), irradiance rising over
//! 14 stops along x, DoP from 0.1 to 0.9 along x and AoP from 0 towards π down the rows. One
//! 8-bit sRGB shot saturates the brightest third; the polarizers that see less light than the
//! others keep it within range wherever the light is polarized enough.
//!
//! `cargo run --release -p hdrkit --example 03_polar`

use std::f32::consts::PI;

use hdrkit::core::{stats, Radiance};
use hdrkit::polar::{
    ramp_fields, reconstruct_mosaic, render_mosaic, stokes_mosaic, HdrParams, MosaicLayout,
    PolarizedLight, StokesParams, VALID,
};
use hdrkit::simulate::Camera;

const W: usize = 160;
const H: usize = 120;
/// Irradiance (exposure at `t0`, 1 = the top code) at the left and right columns, log2.
const LOG2_RANGE: (f32, f32) = (-10.0, 4.0);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The light: irradiance ramp, and DoP/AoP test fields from the simulate module.
    let irradiance: Vec<f32> = (0..W * H)
        .map(|i| {
            let f = (i % W) as f32 / (W - 1) as f32;
            (LOG2_RANGE.0 + f * (LOG2_RANGE.1 - LOG2_RANGE.0)).exp2()
        })
        .collect();
    let truth = Radiance::from_vec(W, H, 1, irradiance)?;
    let (dop, aop) = ramp_fields(W, H, [0.1, 0.9])?;
    let light = PolarizedLight::new(truth.clone(), dop.clone(), aop.clone())?;

    // One shot of a mono polarization sensor (Sony IMX250MZR cell layout), 8-bit sRGB, noisy.
    let camera = Camera {
        seed: 3,
        ..Camera::default()
    };
    let layout = MosaicLayout::default();
    let t0 = 1.0;
    let mosaic = render_mosaic(&camera, &light, t0, 0, &layout)?;
    println!(
        "mosaic {}x{}, {} bits",
        mosaic.width(),
        mosaic.height(),
        mosaic.bits()
    );

    // Stokes S0/S1/S2, DoP and AoP from the mosaic, on linearised codes (the camera's f⁻¹ as a
    // lookup table; DoP and AoP do not depend on its scale).
    let response = camera.inverse_response(1)?;
    let lut: Vec<f32> = response.channel(0).iter().map(|&v| v as f32).collect();
    let maps = stokes_mosaic(&mosaic, &layout, Some(&lut), &StokesParams::default())?;
    let (mut dop_err, mut aop_err) = (Vec::new(), Vec::new());
    for k in 0..W * H {
        if maps.flags[k] != 0 {
            continue; // dark, clipped or clamped
        }
        dop_err.push((maps.dop.data()[k] - dop.data()[k]).abs());
        let d = (maps.aop.data()[k] - aop.data()[k]).rem_euclid(PI);
        aop_err.push(d.min(PI - d).to_degrees());
    }
    println!(
        "stokes: {} of {} units unflagged; median |DoP error| {:.3}, median |AoP error| {:.2}°",
        dop_err.len(),
        W * H,
        stats::median(&dop_err).unwrap_or(f64::NAN),
        stats::median(&aop_err).unwrap_or(f64::NAN)
    );

    // Single-shot HDR (default: Eq. 16 with the neighbourhood fill of d, θ).
    let hdr = reconstruct_mosaic(&mosaic, &layout, t0, &response, &HdrParams::default())?;
    // The response puts code 255 at f⁻¹(255): exposure 1 in the scene's units is that value.
    let gauge = response.channel(0)[255] as f32;
    let mut rel = Vec::new();
    let (mut lo, mut hi) = (f32::INFINITY, 0f32);
    for k in 0..W * H {
        if hdr.validity.data()[k] == VALID {
            let t = truth.data()[k];
            rel.push((hdr.radiance.data()[k] / gauge - t).abs() / t);
            lo = lo.min(t);
            hi = hi.max(t);
        }
    }
    println!(
        "hdr: {} valid units ({} clipped high, {} low); median relative error {:.2} %",
        hdr.report.valid,
        hdr.report.clipped_high,
        hdr.report.clipped_low,
        100.0 * stats::median(&rel).unwrap_or(f64::NAN)
    );
    // An ordinary shot clips at exposure 1; where the light is polarized, the polarizer that
    // passes least of it still measures above that.
    println!(
        "hdr: valid irradiance {lo:.2e} .. {hi:.2e} ({:.1} stops of the scene's {:.0}), up to \
         {:.1} stops above an ordinary shot's clipping point",
        (hi / lo).log2(),
        LOG2_RANGE.1 - LOG2_RANGE.0,
        hi.log2()
    );
    Ok(())
}
