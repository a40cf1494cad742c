//! `hdrkit capture`: synchronised stereo capture (seed 002 §2.5) from two virtual cameras
//! looking at a layered scene with known depth and a moving object.

use crate::common::{read_radiance, say, CameraArgs, Ctx, Format, Outputs, Times};
use anyhow::{bail, Result};
use clap::Args as ClapArgs;
use hdrkit_video::{
    capture_with, CapturedFrame, ExposureMode, LayeredScene, RigOptions, SyncMode, View,
};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Capture a stereo video from two virtual cameras, one thread per camera.
///
/// The scene is a background plane and fronto-parallel layers at known disparities (a bright
/// window, a dark doorway, textured boxes and discs, one disc moving), rendered for each camera
/// at each frame's exposure start on a simulated clock, through the virtual sensor (--curve,
/// --bits, noise). Textures come from --texture radiance maps (e.g. memorial.hdr), else
/// procedural ones.
///
/// Writes into --out: left/ and right/ with frame_NNNNN.png and exposures.txt (`file seconds`,
/// ready for `hdrkit stereo`), capture.csv (camera, frame, start, exposure: the per-frame start
/// times), response_true.csv (the sensor's inverse response) and, with --truth, truth/ with each
/// frame's true radiance (.exr) and disparity (.pfm).
///
/// Example: hdrkit capture --virtual --mode temporal --times 1/240,1/60 --frames 200 --out rig/
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Use virtual cameras (the only kind this build drives).
    #[arg(long = "virtual")]
    pub virtual_cameras: bool,
    /// Exposure mode: temporal (both cameras cycle through all the exposures, frame by frame,
    /// §2.1) or spatial (each camera keeps one: the left the long one, the right the short one,
    /// §2.2).
    #[arg(long, default_value_t = RigOptions::default().mode,
          value_parser = crate::common::kinds::<ExposureMode>(ExposureMode::NAMES))]
    pub mode: ExposureMode,
    /// Exposure times in seconds (fractions allowed): the cycle of each camera (temporal), or
    /// the short (right) and long (left) time (spatial). Default 4:1 as in the seed's Fig. 2.8.
    #[arg(long, default_value_t = RigOptions::default().times.into(), value_name = "T1,T2,...")]
    pub times: Times,
    /// Frames per camera (1..=1000000: over nine hours at 30 frames/s).
    #[arg(long, default_value_t = RigOptions::default().frames,
          value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub frames: u64,
    /// lockstep: the threads meet before every frame and start it together (Fig. 2.8(b));
    /// free: independent threads, the cameras drift apart (Fig. 2.8(a)).
    #[arg(long, default_value_t = RigOptions::default().sync,
          value_parser = crate::common::kinds::<SyncMode>(SyncMode::NAMES))]
    pub sync: SyncMode,
    /// Image width.
    #[arg(long, default_value_t = RigOptions::default().width)]
    pub width: usize,
    /// Image height.
    #[arg(long, default_value_t = RigOptions::default().height)]
    pub height: usize,
    /// Radiance maps used as layer textures, in turn (.hdr/.exr/.pfm/.tif).
    #[arg(long, value_name = "FILE")]
    pub texture: Vec<PathBuf>,
    /// Time after each exposure before a camera is ready again (readout, transfer), ms.
    #[arg(long, default_value_t = RigOptions::default().readout * 1e3)]
    pub readout_ms: f64,
    /// Largest random delay of an exposure start and of a readout, µs.
    #[arg(long, default_value_t = RigOptions::default().jitter * 1e6)]
    pub jitter_us: f64,
    /// Also write each frame's true radiance and disparity into truth/.
    #[arg(long)]
    pub truth: bool,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Output folder (created if needed).
    #[arg(short, long, value_name = "DIR")]
    pub out: PathBuf,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    if !a.virtual_cameras {
        bail!("only virtual cameras are supported: add --virtual");
    }
    Outputs::new().with(&a.out, Format::Folder).check(&[])?;
    let rig = RigOptions {
        mode: a.mode,
        times: a.times.0.clone(),
        frames: a.frames,
        sync: a.sync,
        width: a.width,
        height: a.height,
        readout: a.readout_ms * 1e-3,
        jitter: a.jitter_us * 1e-6,
    };
    let config = rig.config()?;
    let camera = a.camera.camera("srgb")?;
    let textures = a
        .texture
        .iter()
        .map(|p| read_radiance(p, false))
        .collect::<Result<Vec<_>>>()?;
    let scene = Arc::new(LayeredScene::demo(a.width, a.height, &textures)?);
    let mut cameras = rig.cameras(&camera, &scene)?;
    hdrkit_io::create_output_dir(&a.out)?;
    let views = [View::Left, View::Right];
    for v in views {
        let dir = a.out.join(view_name(v));
        hdrkit_io::create_output_dir(&dir)?;
    }
    if a.truth {
        let dir = a.out.join("truth");
        hdrkit_io::create_output_dir(&dir)?;
    }
    // Frames go to disk as they are grabbed, on their camera's thread: a long capture keeps one
    // frame per camera in memory.
    let exposures: [Mutex<Vec<f64>>; 2] = Default::default();
    let times = capture_with(&mut cameras, &config, &|k, f| {
        write_frame(&a.out, views[k], &f, a.truth.then_some(&*scene))
            .map_err(|e| hdrkit_video::VideoError::Parameter(format!("{e:#}")))?;
        if let Ok(mut v) = exposures[k].lock() {
            v.push(f.exposure);
        }
        Ok(())
    })?;
    let exposures = exposures.map(|m| m.into_inner().unwrap_or_default());
    for (k, v) in views.into_iter().enumerate() {
        write_exposures(&a.out, v, &exposures[k])?;
    }
    hdrkit_io::write_atomic(&a.out.join("capture.csv"), |w| {
        writeln!(w, "camera,frame,start_s,exposure_s")?;
        for (k, starts) in times.starts.iter().enumerate() {
            for (i, (start, t)) in starts.iter().zip(&exposures[k]).enumerate() {
                writeln!(w, "{k},{i},{start:.9},{t:.9}")?;
            }
        }
        Ok(())
    })?;
    hdrkit_io::write_response(
        &a.out.join("response_true.csv"),
        &camera.inverse_response(scene.channels())?,
    )?;
    let spread = times.start_spread();
    let max_spread = spread.iter().copied().fold(0.0, f64::max);
    let tolerance = rig.sync_tolerance();
    say(format!(
        "captured {} frames per camera ({:?}, {:?}) of {}x{} into {}; start times differ by up to {:.3} ms (lockstep tolerance {:.3} ms), last frame {:.3} ms",
        a.frames,
        a.mode,
        a.sync,
        a.width,
        a.height,
        a.out.display(),
        max_spread * 1e3,
        tolerance * 1e3,
        spread.last().copied().unwrap_or(0.0) * 1e3
    ));
    ctx.emit(json!({
        "command": "capture",
        "out": a.out,
        "mode": a.mode.name(),
        "sync": a.sync.name(),
        "frames": a.frames,
        "max_start_spread_s": max_spread,
        "last_start_spread_s": spread.last().copied().unwrap_or(0.0),
        "lockstep_tolerance_s": tolerance,
        "mean_period_s": [times.mean_period(0), times.mean_period(1)],
        "max_disparity_px": scene.max_disparity(),
    }));
    Ok(())
}

fn view_name(view: View) -> &'static str {
    match view {
        View::Left => "left",
        View::Right => "right",
    }
}

/// One frame (and, with `truth`, what it saw: radiance and disparity at its exposure start).
fn write_frame(
    out: &Path,
    view: View,
    f: &CapturedFrame,
    truth: Option<&LayeredScene>,
) -> Result<()> {
    let dir = out.join(view_name(view));
    hdrkit_io::write_codes(&dir.join(frame_name(f.index)), &f.codes)?;
    if let Some(scene) = truth {
        let t = scene.render(view, f.start)?;
        let stem = out
            .join("truth")
            .join(format!("{}_{:05}", view_name(view), f.index));
        hdrkit_io::write_radiance(&stem.with_extension("exr"), &t.radiance)?;
        let disparity = format!("{}_disparity.pfm", stem.display());
        hdrkit_io::write_radiance(Path::new(&disparity), &t.disparity)?;
    }
    Ok(())
}

fn frame_name(index: u64) -> String {
    format!("frame_{index:05}.png")
}

/// A camera's exposures list (`file seconds`, ready for `hdrkit stereo`).
fn write_exposures(out: &Path, view: View, exposures: &[f64]) -> Result<()> {
    let dir = out.join(view_name(view));
    hdrkit_io::write_atomic(&dir.join("exposures.txt"), |w| {
        writeln!(
            w,
            "# hdrkit capture: {} camera, file seconds",
            view_name(view)
        )?;
        for (i, t) in exposures.iter().enumerate() {
            writeln!(w, "{} {t}", frame_name(i as u64))?;
        }
        Ok(())
    })?;
    Ok(())
}
