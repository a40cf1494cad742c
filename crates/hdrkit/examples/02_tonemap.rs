//! Tone mapping: the nine operators of `hdrkit::tonemap` on one merged radiance map, each
//! written as an 8-bit PNG.
//!
//! The map is merged from a virtual camera's bracket of the `window` scene (a dim room, a sunlit
//! floor and a sun disc: about 7.5 decades), so no input file is needed. Operators return
//! display-linear values (1 = the display's white); `encode_u8` applies the display encoding.
//!
//! `cargo run --release -p hdrkit --example 02_tonemap [OUTPUT_FOLDER]`
//! (default: `hdrkit-examples/02_tonemap` in the system's temporary folder).

use std::path::PathBuf;

use hdrkit::core::{no_progress, Radiance};
use hdrkit::simulate::{auto_times, Bracketing, Camera, Scene};
use hdrkit::tonemap::{self as tm, Encoding};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out: PathBuf = match std::env::args_os().nth(1) {
        Some(dir) => dir.into(),
        None => std::env::temp_dir()
            .join("hdrkit-examples")
            .join("02_tonemap"),
    };
    hdrkit::io::create_output_dir(&out)?;

    // A radiance map: 7 exposures merged through the camera's true inverse response.
    let scene = Scene::Window.render(480, 360, 3)?;
    let camera = Camera::default();
    let times = auto_times(&scene, 7, &camera, &Bracketing::default())?;
    let stack = camera.stack(&scene, &times)?;
    let response = camera.inverse_response(3)?;
    let map =
        hdrkit::merge::merge(&stack, &response, &Default::default(), None, &no_progress)?.radiance;

    // Each operator with its paper's defaults, and the encoding its output wants: most are
    // display-linear (sRGB-encoded here); Drago's own Rec. 709-like curve, the retina model and
    // the min-max gamma already include their display curve.
    const SRGB: Encoding = Encoding::Srgb;
    type Operator = fn(&Radiance) -> Result<(Radiance, Encoding), Box<dyn std::error::Error>>;
    let operators: [(&str, Operator); 9] = [
        ("reinhard", |m| {
            Ok((tm::reinhard_global(m, &Default::default()).0, SRGB))
        }),
        ("reinhard_local", |m| {
            Ok((tm::reinhard_local(m, &Default::default()).0, SRGB))
        }),
        ("devlin", |m| {
            Ok((tm::reinhard_devlin(m, &Default::default()).0, SRGB))
        }),
        ("drago", |m| {
            let mut d = tm::drago(m, &Default::default()).0;
            tm::drago_gamma_in_place(&mut d);
            Ok((d, Encoding::Linear))
        }),
        ("mantiuk06", |m| {
            Ok((tm::mantiuk06(m, &Default::default()).0, SRGB))
        }),
        ("retina", |m| {
            Ok((tm::retina(m, &Default::default()).0, Encoding::Linear))
        }),
        ("clahe", |m| {
            let (c, _) = tm::clahe_tonemap(m, &Default::default(), &Default::default())?;
            Ok((c, SRGB))
        }),
        ("exposure", |m| {
            // Metered: the log-average luminance goes to 18 % grey.
            let p = tm::ExposureParams {
                metering: tm::Metering::LogAverage,
                ..Default::default()
            };
            Ok((tm::exposure(m, &p).0, SRGB))
        }),
        ("gamma", |m| {
            Ok((tm::gamma_minmax(m, 2.2), Encoding::Linear))
        }),
    ];

    println!(
        "{:<15} {:>9} {:>9}  file",
        "operator", "mean code", "clipped"
    );
    for (name, op) in operators {
        let start = std::time::Instant::now();
        let (display, encoding) = op(&map)?;
        let codes = tm::encode_u8(&display, encoding);
        let path = out.join(format!("{name}.png"));
        hdrkit::io::write_png8(&path, map.width(), map.height(), 3, &codes)?;
        let mean = codes.iter().map(|&c| f64::from(c)).sum::<f64>() / codes.len() as f64;
        let clipped = codes.iter().filter(|&&c| c == 255).count() as f64 / codes.len() as f64;
        println!(
            "{name:<15} {mean:>9.1} {:>8.2}%  {} ({} ms)",
            100.0 * clipped,
            path.display(),
            start.elapsed().as_millis()
        );
    }
    Ok(())
}
