//! `hdrkit video`: HDR video files — the raw radiance video of seed 002 §3.9 and EXR sequences.

use crate::common::{read_radiance, say, Ctx};
use anyhow::{bail, Context, Result};
use clap::{Args as ClapArgs, Subcommand};
use hdrkit_core::Radiance;
use hdrkit_tonemap::{SequenceOperator, SequenceTonemapper};
use hdrkit_video::{open_sink, RawVideoInfo, RawVideoReader};
use serde_json::json;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

/// Inspect, convert and preview HDR videos.
///
/// An HDR video is either a raw radiance video (.hkrv: the seed's §3.9 layout, one small header
/// per frame and float planes, see docs/FORMATS.md) or a folder of numbered radiance files
/// (NAME_00000.exr, … ; .hdr and .pfm are read too).
///
/// Examples:
///   hdrkit video info out/left.hkrv
///   hdrkit video convert out/left.hkrv left_exr/
///   hdrkit video preview out/left/ -o left.mp4 --fps 30
#[derive(ClapArgs, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub command: VideoCommand,
}

/// The `video` subcommands.
#[derive(Subcommand, Debug)]
pub enum VideoCommand {
    /// Frame count, size, channels, camera and radiance range of an HDR video.
    Info(InfoArgs),
    /// Rewrite an HDR video in the other form (.hkrv ↔ EXR sequence folder).
    Convert(ConvertArgs),
    /// A tone-mapped preview: an .mp4 through ffmpeg, or a folder of PNGs.
    Preview(PreviewArgs),
}

/// `video info`.
#[derive(ClapArgs, Debug)]
pub struct InfoArgs {
    /// The video (.hkrv file or folder of radiance files).
    pub input: PathBuf,
}

/// `video convert`.
#[derive(ClapArgs, Debug)]
pub struct ConvertArgs {
    /// The video to read (.hkrv file or folder of radiance files).
    pub input: PathBuf,
    /// Where to write: a .hkrv file, or a folder for an EXR sequence.
    pub output: PathBuf,
    /// File-name prefix of an EXR sequence.
    #[arg(long, default_value = "frame")]
    pub prefix: String,
    /// Camera id stored in a .hkrv header (default: the input's, else 0).
    #[arg(long)]
    pub camera_id: Option<u32>,
    /// Replace an existing output.
    #[arg(long)]
    pub overwrite: bool,
}

/// `video preview`.
#[derive(ClapArgs, Debug)]
pub struct PreviewArgs {
    /// The video (.hkrv file or folder of radiance files).
    pub input: PathBuf,
    /// Output: an .mp4 (needs ffmpeg on PATH) or a folder of PNG frames.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Frames per second of the .mp4.
    #[arg(long, default_value_t = hdrkit_video::DEFAULT_PREVIEW_FPS)]
    pub fps: f64,
    /// Exposure compensation in stops, after metering (none by default; exposure only).
    #[arg(long, allow_hyphen_values = true)]
    pub ev: Option<f32>,
    /// Tone mapping: exposure (metered, smoothed over frames; the default) or retina (the
    /// seed's §3.7 local retina model, per frame).
    #[arg(long, value_parser = crate::common::kinds::<SequenceOperator>(SequenceOperator::NAMES))]
    pub operator: Option<SequenceOperator>,
    /// Smoothing of the metered brightness over frames: 0 meters every frame on its own
    /// (flicker), values near 1 adapt slowly. Default 0.9 (exposure only).
    #[arg(long)]
    pub adapt: Option<f64>,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    match a.command {
        VideoCommand::Info(a) => info(ctx, a),
        VideoCommand::Convert(a) => convert(ctx, a),
        VideoCommand::Preview(a) => preview(ctx, a),
    }
}

/// Frames of an HDR video, one at a time.
pub enum HdrSource {
    /// A raw radiance video.
    Raw(Box<RawVideoReader<BufReader<File>>>, PathBuf),
    /// Radiance files in name order.
    Files(Vec<PathBuf>, usize),
}

impl HdrSource {
    /// Opens a .hkrv file or a folder of .exr/.hdr/.pfm files.
    pub fn open(path: &Path) -> Result<HdrSource> {
        if path.is_dir() {
            // In frame-number order (frame_9 before frame_10), gaps refused.
            let files = hdrkit_video::list_frames_with(
                &hdrkit_video::FramesSpec::Folder(path.to_path_buf()),
                &hdrkit_video::sequence::RADIANCE_EXTENSIONS,
            )?;
            return Ok(HdrSource::Files(files, 0));
        }
        // Header errors do not carry the path; file errors already do.
        let reader = RawVideoReader::open(path).map_err(|e| match e {
            hdrkit_video::VideoError::Io { .. } => anyhow::Error::from(e),
            e => anyhow::anyhow!("{}: {e}", path.display()),
        })?;
        Ok(HdrSource::Raw(Box::new(reader), path.to_path_buf()))
    }

    /// The frame count, when known before reading.
    pub fn len(&self) -> Option<usize> {
        match self {
            HdrSource::Raw(r, _) => r.info().map(|i| i.frames as usize),
            HdrSource::Files(f, _) => Some(f.len()),
        }
    }

    /// The stored camera id (raw videos).
    pub fn camera_id(&self) -> Option<u32> {
        match self {
            HdrSource::Raw(r, _) => r.info().map(|i| i.camera_id),
            HdrSource::Files(..) => None,
        }
    }

    /// The next frame, `None` at the end.
    pub fn next_frame(&mut self) -> Result<Option<Radiance>> {
        match self {
            HdrSource::Raw(r, path) => Ok(r
                .next_frame()
                .with_context(|| format!("{}", path.display()))?
                .map(|f| f.image)),
            HdrSource::Files(files, i) => {
                let Some(p) = files.get(*i) else {
                    return Ok(None);
                };
                *i += 1;
                Ok(Some(read_radiance(p, false)?))
            }
        }
    }
}

fn info(ctx: &Ctx, a: InfoArgs) -> Result<()> {
    let mut src = HdrSource::open(&a.input)?;
    let (mut frames, mut lo, mut hi) = (0usize, f32::INFINITY, f32::NEG_INFINITY);
    let mut shape = None;
    while let Some(f) = src.next_frame()? {
        let s = (f.width(), f.height(), f.channels());
        if *shape.get_or_insert(s) != s {
            bail!(
                "{}: frame {frames} is {}x{}x{}, frame 0 {}x{}x{}",
                a.input.display(),
                s.0,
                s.1,
                s.2,
                shape.unwrap().0,
                shape.unwrap().1,
                shape.unwrap().2
            );
        }
        if let Some((l, h)) = hdrkit_core::stats::positive_range(f.data()) {
            lo = lo.min(l);
            hi = hi.max(h);
        }
        frames += 1;
    }
    let (w, h, ch) = shape.unwrap_or((0, 0, 0));
    let range = if lo <= hi {
        format!("positive radiance {lo:.4e}..{hi:.4e}")
    } else {
        "no positive finite radiance".to_string()
    };
    say(format!(
        "{}: {frames} frames of {w}x{h}x{ch}, camera {}, {range}",
        a.input.display(),
        src.camera_id().map_or("-".into(), |c| c.to_string()),
    ));
    ctx.emit(json!({
        "command": "video info",
        "input": a.input,
        "frames": frames,
        "width": w,
        "height": h,
        "channels": ch,
        "camera_id": src.camera_id(),
        "min_positive": if lo.is_finite() { Some(lo) } else { None },
        "max": if hi.is_finite() { Some(hi) } else { None },
    }));
    Ok(())
}

fn convert(ctx: &Ctx, a: ConvertArgs) -> Result<()> {
    let mut src = HdrSource::open(&a.input)?;
    let Some(first) = src.next_frame()? else {
        bail!("{}: the video has no frames", a.input.display());
    };
    let frames = src.len().unwrap_or(1);
    let info = RawVideoInfo {
        width: first.width() as u32,
        height: first.height() as u32,
        channels: first.channels() as u32,
        frames: frames as u32,
        exposures: 1,
        camera_id: a.camera_id.or(src.camera_id()).unwrap_or(0),
    };
    let mut sink = open_sink(&a.output, &a.prefix, info, a.overwrite)?;
    sink.write(&first)?;
    while let Some(f) = src.next_frame()? {
        sink.write(&f)?;
    }
    sink.finish()?;
    say(format!(
        "converted {} frames: {} -> {}",
        sink.frames_written(),
        a.input.display(),
        a.output.display()
    ));
    ctx.emit(json!({
        "command": "video convert",
        "input": a.input,
        "output": a.output,
        "frames": sink.frames_written(),
    }));
    Ok(())
}

fn preview(ctx: &Ctx, a: PreviewArgs) -> Result<()> {
    let operator = a.operator.unwrap_or_default();
    let mut tonemapper =
        SequenceTonemapper::new(operator, a.adapt, a.ev).map_err(crate::common::tonemap_error)?;
    let mut src = HdrSource::open(&a.input)?;
    let mut frames = 0usize;
    let mut sink = None;
    let mut size = None;
    while let Some(f) = src.next_frame()? {
        let s = (f.width(), f.height());
        if *size.get_or_insert(s) != s {
            bail!(
                "{}: frame {} is {}x{}, the first {}x{}",
                a.input.display(),
                frames,
                s.0,
                s.1,
                size.unwrap().0,
                size.unwrap().1
            );
        }
        let rgb = hdrkit_video::rgb8(&tonemapper.next(&f));
        frames += 1;
        let sink = match &mut sink {
            Some(s) => s,
            None => sink.insert(hdrkit_video::open_preview(
                &a.out, "preview", s.0, s.1, a.fps,
            )?),
        };
        sink.write_rgb8(&rgb)?;
    }
    let Some(mut sink) = sink else {
        bail!("{}: the video has no frames", a.input.display());
    };
    sink.finish()?;
    say(format!(
        "preview of {} frames: {}",
        sink.frames_written(),
        a.out.display()
    ));
    ctx.emit(json!({
        "command": "video preview",
        "input": a.input,
        "out": a.out,
        "frames": sink.frames_written(),
    }));
    Ok(())
}
