//! `hdrkit simulate`: the virtual camera — an exposure stack with known ground truth.

use crate::common::{read_radiance, say, CameraArgs, Ctx, Format, Outputs};
use anyhow::{bail, Context, Result};
use clap::Args as ClapArgs;
use hdrkit_core::Radiance;
use hdrkit_raw::dng::write_dng;
use hdrkit_raw::Bayer;
use hdrkit_simulate::{auto_times, Bracketing, RawCamera, RenderSize, Scene, DEFAULT_EXPOSURES};
use serde_json::json;
use std::path::PathBuf;

/// Render an exposure stack from a known radiance map through a virtual camera.
///
/// --format png (the default) writes into --out: frame_NN.png (8-bit, or 16-bit PNG holding the
/// raw codes for --bits > 8), exposures.txt (`file seconds`, ready for --exposures), truth.exr
/// (the radiance seen, i.e. the ground truth) and response_true.csv (the camera's true inverse
/// response, hdrkit's CSV form).
///
/// --format dng renders Bayer RAW frames through a linear sensor (14 bits by default, a black
/// level, a camera colour matrix): frame_NN.dng (with black/white levels, colour matrix, white
/// balance and exposure), exposures.txt, truth.exr (the scene in linear sRGB: what a RAW develop
/// must give), truth_cfa.exr (the one-channel CFA radiance in camera space: what a RAW merge
/// before demosaicing must give) and noise.json (the true noise model, in units of the
/// normalised signal (code − black)/(white − black)).
///
/// Deterministic for a --seed.
///
/// Example: hdrkit simulate --scene window --frames 7 --curve srgb --bits 8 --out sim/
///
/// Example: hdrkit simulate --format dng --bayer GRBG --frames 5 --out raw/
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
    /// Frame format: png (codes through --curve) or dng (Bayer RAW from a linear sensor).
    #[arg(long, value_enum, default_value_t = FrameFormat::Png)]
    pub format: FrameFormat,
    /// Colour filter pattern of the RAW sensor: RGGB, BGGR, GRBG or GBRG (--format dng only).
    /// Default: RGGB.
    #[arg(long, value_name = "PATTERN", value_parser = parse_bayer)]
    pub bayer: Option<Bayer>,
    /// Black level of the RAW sensor, in codes, below the middle code (--format dng only).
    /// Default: 512 at 14 bits, scaled with --bits (32 at 10, 2048 at 16).
    #[arg(long, value_name = "N")]
    pub black_level: Option<u16>,
    /// Output folder (created if needed).
    #[arg(short, long, value_name = "DIR")]
    pub out: PathBuf,
}

/// The frame format of `hdrkit simulate`: which files this command writes, not a library option.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)] // translation-only: allow (the command's file format)
pub enum FrameFormat {
    /// 8- or 16-bit PNG codes through a response curve.
    Png,
    /// Bayer RAW DNG frames from a linear sensor.
    Dng,
}

fn parse_bayer(s: &str) -> std::result::Result<Bayer, String> {
    Bayer::parse(s).map_err(|e| e.to_string())
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    Outputs::new()
        .with(&a.out, Format::Folder)
        .check(&a.radiance.iter().cloned().collect::<Vec<_>>())?;
    if a.format == FrameFormat::Dng {
        return run_dng(ctx, &a);
    }
    for (given, name) in [
        (a.bayer.is_some(), "--bayer"),
        (a.black_level.is_some(), "--black-level"),
    ] {
        if given {
            bail!("{name} applies only to --format dng (a RAW sensor), not to --format png");
        }
    }
    let radiance = scene(&a)?;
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
        "format": "png",
    }));
    Ok(())
}

/// The scene: the --radiance file or the built-in --scene.
fn scene(a: &Args) -> Result<Radiance> {
    Ok(match &a.radiance {
        Some(p) => read_radiance(p, false)?,
        None => a.scene.render(a.width, a.height, a.channels)?,
    })
}

/// The RAW camera the options describe; options of the PNG camera are refused.
fn raw_camera(a: &Args) -> Result<RawCamera> {
    if let Some(c) = &a.camera.curve {
        bail!(
            "--curve {c} does not apply to --format dng: a RAW sensor records linear codes (leave \
             --curve out)"
        );
    }
    let default = RawCamera::default();
    let bits = a.camera.bits.unwrap_or(default.sensor.bits);
    if !(10..=16).contains(&bits) {
        bail!("--bits {bits} is outside 10..=16, the bit depths of RAW sensors (--format dng)");
    }
    let mut sensor = a.camera.camera_with("linear", bits)?;
    sensor.black_level = a
        .black_level
        .unwrap_or_else(|| RawCamera::default_black_level(bits));
    let camera = RawCamera {
        sensor,
        bayer: a.bayer.unwrap_or(default.bayer),
        ..default
    };
    camera.validate().with_context(|| match a.black_level {
        Some(b) => format!("--black-level {b} with --bits {bits}"),
        None => "the RAW camera".into(),
    })?;
    Ok(camera)
}

fn run_dng(ctx: &Ctx, a: &Args) -> Result<()> {
    let camera = raw_camera(a)?;
    let radiance = scene(a)?;
    let cfa = camera.mosaic(&radiance)?;
    // Bracketed on what the sensor sees (the CFA), not on the scene before the filters.
    let times = match &a.times {
        Some(t) => hdrkit_io::parse_times(t)?,
        None => auto_times(&cfa, a.frames, &camera.sensor, &Bracketing::default())?,
    };
    hdrkit_io::create_output_dir(&a.out)?;
    let frames = camera.render_stack(&radiance, &times)?;
    let mut names = Vec::new();
    for (i, f) in frames.iter().enumerate() {
        let name = format!("frame_{i:02}.dng");
        write_dng(&a.out.join(&name), &f.dng())?;
        names.push(name);
    }
    let sensor = &camera.sensor;
    let white = camera.white_level();
    let list = a.out.join("exposures.txt");
    hdrkit_io::write_atomic(&list, |w| {
        writeln!(
            w,
            "# hdrkit simulate: {} exposures, RAW {} {} bits, black level {}, white level {}, \
             seed {}",
            times.len(),
            camera.bayer.name(),
            sensor.bits,
            sensor.black_level,
            white,
            sensor.seed
        )?;
        writeln!(w, "# file seconds")?;
        for (n, t) in names.iter().zip(&times) {
            writeln!(w, "{n} {t}")?;
        }
        Ok(())
    })?;
    let truth = a.out.join("truth.exr");
    hdrkit_io::write_radiance(&truth, &radiance)?;
    let truth_cfa = a.out.join("truth_cfa.exr");
    hdrkit_io::write_radiance(&truth_cfa, &cfa)?;
    let noise = camera.noise_model();
    let noise_value = json!({
        "units": "normalised signal v = (code - black)/(white - black), 1 = full well",
        "variance": "shot*v + read^2 + step^2/12",
        "shot": noise.shot,
        "read": noise.read,
        "step": noise.step,
        "full_well_electrons": sensor.full_well_electrons,
        "read_noise_electrons": sensor.read_noise_electrons,
        "shot_noise": sensor.shot_noise,
        "black_level": sensor.black_level,
        "white_level": white,
    });
    let noise_file = a.out.join("noise.json");
    let text = format!("{}\n", serde_json::to_string_pretty(&noise_value)?);
    hdrkit_io::write_atomic_bytes(&noise_file, text.as_bytes())?;
    say(format!(
        "simulated {} RAW exposures ({:.4}..{:.4} s, {} {} bits) of {}x{} into {}",
        times.len(),
        times.iter().cloned().fold(f64::INFINITY, f64::min),
        times.iter().cloned().fold(0.0, f64::max),
        camera.bayer.name(),
        sensor.bits,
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
        "truth_cfa": truth_cfa,
        "noise_model": noise_file,
        "bits": sensor.bits,
        "seed": sensor.seed,
        "format": "dng",
        "bayer": camera.bayer.name(),
        "black_level": sensor.black_level,
        "white_level": white,
        "noise": noise_value,
    }));
    Ok(())
}
