//! `hdrkit simulate`: the virtual camera — an exposure stack with known ground truth.

use crate::common::{read_radiance, say, CameraArgs, Ctx, Format, Outputs};
use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_simulate::{auto_times, Bracketing, RenderSize, Scene, DEFAULT_EXPOSURES};
use serde_json::json;
use std::path::PathBuf;

/// Render an exposure stack from a known radiance map through a virtual camera.
///
/// Writes into --out: frame_NN.png (8-bit, or 16-bit PNG holding the raw codes for --bits > 8),
/// exposures.txt (`file seconds`, ready for --exposures), truth.exr (the radiance seen, i.e. the
/// ground truth) and response_true.csv (the camera's true inverse response, hdrkit's CSV form).
/// Deterministic for a --seed.
///
/// Example: hdrkit simulate --scene window --frames 7 --curve srgb --bits 8 --out sim/
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Built-in scene: window (interior + sunlit window, ~7.5 decades), ramp (log ramp, 6 decades), chart (patches).
    #[arg(long, default_value_t = Scene::default(), conflicts_with = "radiance")]
    pub scene: Scene,
    /// Use this radiance map (.hdr/.exr/.pfm/.tif) instead of a built-in scene.
    #[arg(long, value_name = "FILE")]
    pub radiance: Option<PathBuf>,
    /// Width of a built-in scene.
    #[arg(long, default_value_t = RenderSize::default().width, conflicts_with = "radiance")]
    pub width: usize,
    /// Height of a built-in scene.
    #[arg(long, default_value_t = RenderSize::default().height, conflicts_with = "radiance")]
    pub height: usize,
    /// Channels of a built-in scene (1 or 3).
    #[arg(long, default_value_t = RenderSize::default().channels, conflicts_with = "radiance")]
    pub channels: usize,
    /// Number of exposures (1..=64), chosen automatically to bracket the scene (equal steps in
    /// stops).
    #[arg(long, default_value_t = DEFAULT_EXPOSURES, conflicts_with = "times", value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u16).range(1..=64), usize::from))]
    pub frames: usize,
    /// Explicit exposure times in seconds instead of --frames (fractions allowed).
    #[arg(long, value_name = "T1,T2,...")]
    pub times: Option<String>,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Output folder (created if needed).
    #[arg(short, long, value_name = "DIR")]
    pub out: PathBuf,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    Outputs::new()
        .with(&a.out, Format::Folder)
        .check(&a.radiance.iter().cloned().collect::<Vec<_>>())?;
    let radiance = match &a.radiance {
        Some(p) => read_radiance(p, false)?,
        None => a.scene.render(a.width, a.height, a.channels)?,
    };
    let camera = a.camera.camera("srgb")?;
    let times = match &a.times {
        Some(t) => hdrkit_io::parse_times(t)?,
        None => auto_times(&radiance, a.frames, &camera, &Bracketing::default())?,
    };
    hdrkit_io::create_output_dir(&a.out)?;
    let frames = camera.render_stack(&radiance, &times)?;
    let mut names = Vec::new();
    for (i, img) in frames.iter().enumerate() {
        let name = format!("frame_{i:02}.png");
        hdrkit_io::write_codes(&a.out.join(&name), img)?;
        names.push(name);
    }
    let list = a.out.join("exposures.txt");
    hdrkit_io::write_atomic(&list, |w| {
        writeln!(
            w,
            "# hdrkit simulate: {} exposures, curve {}, {} bits, seed {}",
            times.len(),
            camera.curve.name(),
            camera.bits,
            camera.seed
        )?;
        if camera.bits > 8 && camera.bits < 16 {
            writeln!(
                w,
                "# {}-bit codes stored as they are in 16-bit PNGs: read them with --bits {}",
                camera.bits, camera.bits
            )?;
        }
        writeln!(w, "# file seconds")?;
        for (n, t) in names.iter().zip(&times) {
            writeln!(w, "{n} {t}")?;
        }
        Ok(())
    })?;
    let truth = a.out.join("truth.exr");
    hdrkit_io::write_radiance(&truth, &radiance)?;
    let response = a.out.join("response_true.csv");
    hdrkit_io::write_response(&response, &camera.inverse_response(radiance.channels())?)?;
    say(format!(
        "simulated {} exposures ({:.4}..{:.4} s) of {}x{} into {}",
        times.len(),
        times.iter().cloned().fold(f64::INFINITY, f64::min),
        times.iter().cloned().fold(0.0, f64::max),
        radiance.width(),
        radiance.height(),
        a.out.display()
    ));
    ctx.emit(json!({
        "command": "simulate",
        "out": a.out,
        "frames": names,
        "times": times,
        "exposures": list,
        "truth": truth,
        "response": response,
        "curve": camera.curve.name(),
        "bits": camera.bits,
        "seed": camera.seed,
    }));
    Ok(())
}
