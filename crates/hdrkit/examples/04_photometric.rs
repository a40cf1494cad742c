//! Photometric calibration: a camera as a luminance meter (seed 001, Krawczyk, Goesele &
//! Seidel 2005, §4.4). A virtual logarithmic HDR sensor (the seed's HDRC: 10 bits, 8 decades,
//! the lowest third of the codes unusable) photographs a chart of 18 grey patches of known
//! luminance; a log model `code = a·log10(L) + b` is fitted to the patches inside a calibrated
//! range and inverted to read every patch back in cd/m², extrapolating outside that range.
//!
//! `cargo run --release -p hdrkit --example 04_photometric`

use hdrkit::photometric::absolute::summarise;
use hdrkit::photometric::sensor::chart;
use hdrkit::photometric::{fit, patch_values, Model, Point, VirtualSensor};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The chart (luminance 1e-3 .. 1e3 cd/m² before lighting) under an illumination of ×30, its
    // grey patches (boxes inset by 3 px) carrying the luminance a meter would read.
    let (scene, patches) = chart(240, 160, 30.0, "lit", 3)?;
    let sensor = VirtualSensor::log10(11);
    let exposure = 5e-6; // the top code at 2e5 cd/m²
    let codes = sensor.capture(&scene, exposure, 0)?;

    // Codes per patch: the sensor's encoding marks the A/D offset range and saturation invalid.
    let decoded = sensor.encoding().decode_image(&codes)?;
    let values = patch_values(&patches, |_| {
        Some((&decoded.values, Some(decoded.valid.as_slice())))
    })?;

    // Fit on the patches inside the calibrated range only.
    let range = (1.0, 1e4);
    let points: Vec<Point> = patches
        .iter()
        .zip(&values)
        .filter(|(p, _)| (range.0..=range.1).contains(&p.luminance))
        .filter_map(|(p, v)| {
            v.map(|code| Point {
                code,
                luminance: p.luminance,
            })
        })
        .collect();
    let f = fit(Model::Log, &points)?;
    let a_true = sensor.codes_per_decade().unwrap_or(f64::NAN);
    println!(
        "log fit on {} patches: a = {:.2} codes/decade (sensor {a_true:.2}), b = {:.1} \
         (sensor {:.1}), rms {:.2} codes",
        f.points,
        f.a,
        f.b,
        1023.0 + a_true * exposure.log10(),
        f.rms_code
    );

    // Every patch read back through the inverted fit, inside and outside the range.
    let camera: Vec<Option<f64>> = values
        .iter()
        .map(|v| v.and_then(|code| f.luminance(code)))
        .collect();
    let s = summarise(&patches, &camera, range);
    println!(
        "inside {:.0}..{:.0} cd/m²: {} patches, mean relative error {:.2} % (max {:.2} %)",
        range.0,
        range.1,
        s.patches_in_range,
        100.0 * s.mean_relative_error_in_range,
        100.0 * s.max_relative_error_in_range
    );
    println!(
        "outside (extrapolated): {} patches, mean relative error {}",
        s.patches_out_of_range,
        s.mean_relative_error_out_of_range
            .map_or("-".into(), |e| format!("{:.1} %", 100.0 * e))
    );
    for p in s.patches.iter().filter(|p| !p.in_range) {
        println!(
            "  {:>9.3} cd/m² read as {}",
            p.measured,
            p.camera
                .map_or("no usable value".into(), |c| format!("{c:.3}"))
        );
    }
    Ok(())
}
