//! `hdrkit stereo`: HDR video from a stereo pair of LDR cameras (seed 002): the spatial mode
//! (one camera short, the other long: disparity) and the temporal mode (each camera alternating
//! exposures: motion).

use crate::common::{progress_bar, say, Ctx};
use anyhow::{bail, Context, Result};
use clap::{Args as ClapArgs, Subcommand};
use hdrkit_core::{CodeImage, Radiance, Response};
use hdrkit_evaluate::ViewMetric;
use hdrkit_stereo::spatial::{spatial_hdr, SpatialParams};
use hdrkit_stereo::Cost;
use hdrkit_video::{
    open_preview, open_sink, FrameFormat, FrameSequence, FramesSpec, HdrSink, PreviewSink,
    RawVideoInfo,
};
use serde_json::json;
use std::path::{Path, PathBuf};

/// Stereo HDR video from two ordinary cameras.
///
///   spatial:  the left camera keeps a long exposure, the right a short one (or the other way
///             round); every stereo pair gives an HDR left and right view, aligned by
///             exposure-aware disparity estimation (§3.4).
///   temporal: each camera cycles through N exposures; every frame gives an HDR frame from it
///             and the next N−1 frames, aligned by exposure-aware motion estimation (§3.5).
///
/// Frames: a folder per camera (numbered images, with an exposures.txt as `hdrkit capture`
/// writes), a pattern (left_%04d.png, frames/*.tif) or a single image, with times from
/// --left-times/--right-times (a file, or a list repeated over the frames: 1/240,1/60).
///
/// Example:
///   hdrkit capture --virtual --mode spatial --times 1/150,1/37 --out rig/
///   hdrkit stereo spatial --left rig/left --right rig/right --response rig/response_true.csv --out hdr/
#[derive(ClapArgs, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub command: StereoCommand,
}

/// The `stereo` subcommands.
#[derive(Subcommand, Debug)]
pub enum StereoCommand {
    /// One camera short, the other long: HDR views by disparity estimation (§3.4).
    Spatial(SpatialArgs),
    /// Each camera cycles through N exposures: one HDR frame per input frame by motion
    /// compensation (§2.1, §3.5).
    Temporal(TemporalArgs),
    /// Which (short, long) exposure pair is best, in both modes: a score for every pair of a
    /// still exposure series, drawn as heat maps (§4.2.2–4.2.3, Fig. 4.6).
    Pairs(PairsArgs),
}

/// `stereo temporal`.
#[derive(ClapArgs, Debug)]
pub struct TemporalArgs {
    #[command(flatten)]
    pub io: StereoIo,
    /// No motion compensation: every frame of a window is merged where it is (the seed's
    /// Fig. 3.20(a) baseline).
    #[arg(long)]
    pub no_motion: bool,
    #[arg(long, conflicts_with = "no_motion", value_name = "PIXELS",
          help = format!("Block size of the motion estimation, pixels [default: {}]", hdrkit_stereo::MotionParams::default().block))]
    pub block: Option<usize>,
    #[arg(long, conflicts_with = "no_motion", value_name = "PIXELS",
          help = format!("Motion search radius, pixels (both axes) [default: {}]", hdrkit_stereo::MotionParams::default().search))]
    pub search: Option<u32>,
    /// Exposures per cycle; frame i must have the time of frame i mod N (default: the
    /// period the times show).
    #[arg(long, value_name = "N")]
    pub cycle: Option<usize>,
}

/// `stereo pairs`.
#[derive(ClapArgs, Debug)]
pub struct PairsArgs {
    #[command(flatten)]
    pub cameras: Cameras,
    /// The right view's reference radiance (e.g. a ground truth), in the response's units.
    /// Default: the hat merge of the whole right series, as in the seed.
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
    /// Score: PU21-SSIM or PU21-PSNR (dB) of the right HDR view through the seed's HDR display
    /// (black 0.03, peak 2500 cd/m², §4.2.1).
    #[arg(long, default_value_t = ViewMetric::default(),
          value_parser = crate::common::kinds::<ViewMetric>(ViewMetric::NAMES))]
    pub metric: ViewMetric,
    /// Output folder: pairs_temporal.png, pairs_spatial.png (heat maps) and pairs.csv.
    #[arg(short, long, value_name = "DIR")]
    pub out: PathBuf,
}

/// The two cameras' frames, their exposure times and their response.
#[derive(ClapArgs, Debug)]
pub struct Cameras {
    /// Left camera: folder, pattern (left_%04d.png, *.tif) or one image.
    #[arg(long, value_name = "FRAMES")]
    pub left: String,
    /// Right camera: folder, pattern or one image.
    #[arg(long, value_name = "FRAMES")]
    pub right: String,
    /// Left exposure times: a file (one time, or `file seconds`, per line) or a list repeated
    /// over the frames (1/60 or 1/240,1/60). Default: exposures.txt in the left folder.
    #[arg(long, value_name = "FILE|T1,T2,..")]
    pub left_times: Option<String>,
    /// Right exposure times, as --left-times.
    #[arg(long, value_name = "FILE|T1,T2,..")]
    pub right_times: Option<String>,
    /// Inverse camera response (hdrkit's CSV, from `hdrkit calibrate`). Default: linear, as the
    /// seed's cameras (§3.1.2).
    #[arg(long, value_name = "FILE")]
    pub response: Option<PathBuf>,
}

/// The two cameras and where HDR goes.
#[derive(ClapArgs, Debug)]
pub struct StereoIo {
    #[command(flatten)]
    pub cameras: Cameras,
    /// Output folder: left/ and right/ EXR sequences (NAME_00000.exr), or left.hkrv and
    /// right.hkrv with --raw.
    #[arg(short, long, value_name = "DIR")]
    pub out: PathBuf,
    /// Write raw radiance videos (.hkrv, docs/FORMATS.md) instead of EXR sequences.
    #[arg(long)]
    pub raw: bool,
    /// A tone-mapped side-by-side (left | right) preview: an .mp4 (needs ffmpeg) or a folder of PNGs.
    #[arg(long, value_name = "FILE|DIR")]
    pub preview: Option<PathBuf>,
    /// Frames per second of the preview video.
    #[arg(long, default_value_t = hdrkit_video::DEFAULT_PREVIEW_FPS, requires = "preview")]
    pub fps: f64,
    /// Replace existing outputs.
    #[arg(long)]
    pub overwrite: bool,
}

/// `stereo spatial`.
#[derive(ClapArgs, Debug)]
pub struct SpatialArgs {
    #[command(flatten)]
    pub io: StereoIo,
    /// The seed's traditional matcher: 6×6 blocks, SAD without re-exposure, no region classes,
    /// no propagation (for comparison). It fixes the segmentation and the cost, so --grid,
    /// --cell and --cost are refused with it.
    #[arg(long, conflicts_with_all = ["grid", "cell", "cost"])]
    pub naive: bool,
    /// Matching cost: sad (sum of absolute differences on re-exposed images, the seed's choice
    /// and the default) or ncc (normalised cross-correlation: intensity invariant, slower).
    #[arg(long, value_parser = crate::common::kinds::<Cost>(Cost::NAMES))]
    pub cost: Option<Cost>,
    /// Square blocks of this size instead of the over-segmentation.
    #[arg(long, value_name = "PIXELS", conflicts_with = "cell", value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u32).range(1..=4096), |v| v as usize))]
    pub grid: Option<usize>,
    /// Initial cell of the over-segmentation, pixels (the seed: 15). Smaller cells follow depth
    /// edges more closely; larger ones match flat regions more robustly.
    #[arg(long, value_name = "PIXELS", value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u32).range(1..=4096), |v| v as usize))]
    pub cell: Option<usize>,
    /// Match the views as recorded, without re-exposing the short one.
    #[arg(long)]
    pub no_reexpose: bool,
    /// Do not classify regions (every region is matched).
    #[arg(long)]
    pub no_classify: bool,
    /// Do not propagate disparities into regions clipped in the current view.
    #[arg(long)]
    pub no_idp: bool,
    /// Keep the winner-takes-all offsets (no neighbour consensus afterwards).
    #[arg(long)]
    pub no_consensus: bool,
    /// Search every offset at full resolution (slower) instead of coarse to fine.
    #[arg(long)]
    pub exhaustive: bool,
    /// Largest disparity searched, pixels.
    #[arg(long, default_value_t = SpatialParams::default().max_disparity)]
    pub max_disparity: u32,
    /// Vertical tolerance, ± pixels.
    #[arg(long, default_value_t = SpatialParams::default().vertical)]
    pub vertical: u32,
    /// Also write the disparity maps into DIR/disparity/: VIEW_NNNNN.pfm (pixels, float; NaN
    /// where a region keeps its own data) and VIEW_NNNNN.png (viridis from 0 to the first frame's
    /// largest disparity, the same scale for every frame).
    #[arg(long)]
    pub disparity: bool,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    match a.command {
        StereoCommand::Spatial(a) => spatial(ctx, a),
        StereoCommand::Temporal(a) => temporal(ctx, a),
        StereoCommand::Pairs(a) => pairs(ctx, a),
    }
}

impl StereoIo {
    /// The two cameras' sequences, checked to hold the same number of frames of one format.
    /// `cycle`: the exposure cycle both cameras must follow (checked frame by frame), or `None`.
    fn open(&self, cycle: Option<usize>) -> Result<(FrameSequence, FrameSequence, FrameFormat)> {
        let c = &self.cameras;
        let left = open_camera("left", &c.left, c.left_times.as_deref(), cycle)?;
        let right = open_camera("right", &c.right, c.right_times.as_deref(), cycle)?;
        if left.len() != right.len() {
            bail!(
                "the left camera has {} frames ({}), the right {} ({}): a stereo video needs one frame per camera per instant",
                left.len(),
                c.left,
                right.len(),
                c.right
            );
        }
        let lf = left.check_frames()?;
        let rf = right.check_frames()?;
        if lf != rf {
            bail!(
                "the views differ: left {}x{}x{} at {} bits ({}), right {}x{}x{} at {} bits ({})",
                lf.width,
                lf.height,
                lf.channels,
                lf.bits,
                c.left,
                rf.width,
                rf.height,
                rf.channels,
                rf.bits,
                c.right
            );
        }
        Ok((left, right, lf))
    }

    fn response(&self, format: &FrameFormat) -> Result<Response> {
        response_for(self.cameras.response.as_deref(), format)
    }

    /// One HDR sink per view.
    fn sinks(&self, format: &FrameFormat, frames: usize) -> Result<[Box<dyn HdrSink>; 2]> {
        hdrkit_io::create_output_dir(&self.out)?;
        let sink = |name: &str, id: u32| -> Result<Box<dyn HdrSink>> {
            let info = RawVideoInfo {
                width: format.width as u32,
                height: format.height as u32,
                channels: format.channels as u32,
                frames: frames as u32,
                exposures: 2,
                camera_id: id,
            };
            let path = if self.raw {
                self.out.join(format!("{name}.hkrv"))
            } else {
                self.out.join(name)
            };
            Ok(open_sink(&path, "frame", info, self.overwrite)?)
        };
        Ok([sink("left", 0)?, sink("right", 1)?])
    }

    fn preview(&self, format: &FrameFormat) -> Result<Option<Box<dyn PreviewSink>>> {
        self.preview
            .as_ref()
            .map(|p| {
                open_preview(p, "preview", 2 * format.width, format.height, self.fps)
                    .map_err(anyhow::Error::from)
            })
            .transpose()
    }
}

/// The response in `path`, checked against the frames' depth and channels, or a linear one.
fn response_for(path: Option<&Path>, format: &FrameFormat) -> Result<Response> {
    match path {
        Some(p) => crate::common::read_response_checked(
            p,
            format.bits,
            format.channels,
            false,
            "recover the response from frames of this camera (hdrkit calibrate)",
        ),
        None => Ok(Response::linear(format.bits, format.channels)?),
    }
}

/// A camera's frames (a folder, a pattern or one image) and their exposure times: from `times`
/// (a list repeated over the frames, or a file: `file seconds` lines matched by file name, or
/// one time per line in frame order), else from an exposures.txt beside the frames (matched by
/// name), else from each frame's EXIF exposure time.
fn open_camera(
    name: &str,
    frames: &str,
    times: Option<&str>,
    cycle: Option<usize>,
) -> Result<FrameSequence> {
    let path = Path::new(frames);
    let paths = if path.is_file() {
        vec![path.to_path_buf()]
    } else {
        hdrkit_video::list_frames(&FramesSpec::parse(frames))?
    };
    let by_name = |list: &Path| -> Result<Vec<f64>> {
        Ok(hdrkit_io::resolve_times(&paths, None, Some(list))?
            .into_iter()
            .map(|(_, t)| t)
            .collect())
    };
    let times: Vec<f64> = match times {
        Some(t) if Path::new(t).is_file() => {
            let list = Path::new(t);
            // `file seconds` lines are matched by name; bare times are taken in frame order.
            if hdrkit_io::read_exposure_list(list).is_ok() {
                by_name(list)?
            } else {
                hdrkit_video::read_times_file(list)?
            }
        }
        Some(t) => {
            let cycle = hdrkit_io::parse_times(t)?;
            (0..paths.len()).map(|i| cycle[i % cycle.len()]).collect()
        }
        None => {
            let dir = if path.is_dir() {
                path
            } else {
                paths[0].parent().unwrap_or(Path::new("."))
            };
            let list = dir.join("exposures.txt");
            if list.is_file() {
                by_name(&list)?
            } else {
                hdrkit_io::resolve_times(&paths, None, None)
                    .with_context(|| {
                        format!(
                            "no exposure times for the {name} camera: pass --{name}-times (a file or a list such as 1/60), put an exposures.txt beside its frames, or use frames with EXIF"
                        )
                    })?
                    .into_iter()
                    .map(|(_, t)| t)
                    .collect()
            }
        }
    };
    Ok(FrameSequence::new(name, paths, times, cycle)?)
}

fn spatial(ctx: &Ctx, a: SpatialArgs) -> Result<()> {
    let (left, right, format) = a.io.open(None)?;
    let response = a.io.response(&format)?;
    let params = hdrkit_stereo::SpatialOptions {
        naive: a.naive,
        cost: a.cost,
        grid: a.grid,
        cell: a.cell,
        no_reexpose: a.no_reexpose,
        no_classify: a.no_classify,
        no_idp: a.no_idp,
        no_consensus: a.no_consensus,
        exhaustive: a.exhaustive,
        max_disparity: Some(a.max_disparity),
        vertical: Some(a.vertical),
    }
    .resolve()?;

    let n = left.len();
    let mut sinks = a.io.sinks(&format, n)?;
    let mut preview = a.io.preview(&format)?;
    let mut side = hdrkit_video::StereoPreview::default();
    let disparity_dir = a.io.out.join("disparity");
    if a.disparity {
        hdrkit_io::create_output_dir(&disparity_dir)?;
    }
    let mut disparity_scale: Option<f32> = None;
    let bar = progress_bar(ctx, n as u64, "spatial");
    let mut totals = [0usize; 4];
    let start = std::time::Instant::now();
    for i in 0..n {
        let (l, tl) = left.load(i)?;
        let (r, tr) = right.load(i)?;
        let hdr = spatial_hdr(&l, tl, &r, tr, &response, &params).with_context(|| {
            format!(
                "frame {i} ({} at {tl} s, {} at {tr} s)",
                left.paths()[i].display(),
                right.paths()[i].display()
            )
        })?;
        sinks[0].write(&hdr.left)?;
        sinks[1].write(&hdr.right)?;
        if let Some(p) = preview.as_mut() {
            p.write_rgb8(&side.frame(&hdr.left, &hdr.right)?)?;
        }
        if a.disparity {
            for (name, d) in [
                ("left", &hdr.left_disparity),
                ("right", &hdr.right_disparity),
            ] {
                let stem = disparity_dir.join(format!("{name}_{i:05}"));
                hdrkit_io::write_radiance(&stem.with_extension("pfm"), d)?;
                let path = stem.with_extension("png");
                let scale = *disparity_scale.get_or_insert_with(|| hdrkit_viz::disparity_scale(d));
                hdrkit_io::write_codes(&path, &hdrkit_viz::disparity_picture(d, scale)?)?;
            }
        }
        for v in [&hdr.report.left, &hdr.report.right] {
            totals[0] += v.matchable;
            totals[1] += v.clipped_here;
            totals[2] += v.clipped_there;
            totals[3] += v.unfilled;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    for s in sinks.iter_mut() {
        s.finish()?;
    }
    if let Some(p) = preview.as_mut() {
        p.finish()?;
    }
    let secs = start.elapsed().as_secs_f64();
    say(format!(
        "spatial HDR: {n} stereo frames of {}x{} into {} ({:.2} stereo frames/s); regions matched {}, clipped here {} (propagated), clipped in the other view {}, unreachable {}",
        format.width,
        format.height,
        a.io.out.display(),
        n as f64 / secs.max(1e-9),
        totals[0],
        totals[1],
        totals[2],
        totals[3]
    ));
    ctx.emit(json!({
        "command": "stereo spatial",
        "out": a.io.out,
        "frames": n,
        "width": format.width,
        "height": format.height,
        "naive": a.naive,
        "regions": {
            "matchable": totals[0],
            "clipped_here": totals[1],
            "clipped_there": totals[2],
            "unfilled": totals[3],
        },
        "seconds": secs,
    }));
    Ok(())
}

fn temporal(ctx: &Ctx, a: TemporalArgs) -> Result<()> {
    use hdrkit_stereo::{TemporalFrame, TemporalParams, TemporalStream};
    let (left, right, format) = a.io.open(a.cycle)?;
    let response = a.io.response(&format)?;
    let params = TemporalParams {
        motion: hdrkit_stereo::MotionOptions {
            no_motion: a.no_motion,
            block: a.block,
            search: a.search,
        }
        .resolve()?,
        ..TemporalParams::default()
    };
    let stream = |seq: &FrameSequence| -> Result<TemporalStream> {
        let cycle = seq.exposure_cycle()?;
        Ok(TemporalStream::new(cycle, &response, &params)?)
    };
    let mut streams = [stream(&left)?, stream(&right)?];
    if left.cycle_len() != right.cycle_len() {
        bail!(
            "the left camera cycles through {} exposures, the right through {}: the cameras of a rig alternate in step",
            left.cycle_len(),
            right.cycle_len()
        );
    }
    let n = left.len();
    if n < streams[0].cycle().len().max(streams[1].cycle().len()) {
        bail!("{n} frames per camera: the temporal mode needs at least one whole exposure cycle");
    }
    let mut sinks = a.io.sinks(&format, n)?;
    let mut preview = a.io.preview(&format)?;
    let mut side = hdrkit_video::StereoPreview::default();
    let bar = progress_bar(ctx, n as u64, "temporal");
    let start = std::time::Instant::now();
    let mut moving = [0usize; 2];
    let mut emit = |pair: [TemporalFrame; 2], sinks: &mut [Box<dyn HdrSink>; 2]| -> Result<()> {
        for (k, f) in pair.iter().enumerate() {
            sinks[k].write(&f.radiance)?;
            moving[k] += f.report.moving_pixels;
        }
        if let Some(p) = preview.as_mut() {
            p.write_rgb8(&side.frame(&pair[0].radiance, &pair[1].radiance)?)?;
        }
        bar.inc(1);
        Ok(())
    };
    for i in 0..n {
        for (k, seq) in [&left, &right].into_iter().enumerate() {
            let (frame, t) = seq.load(i)?;
            streams[k]
                .push(frame, t)
                .with_context(|| format!("{}", seq.paths()[i].display()))?;
        }
        // Both streams are in step (same cycle): frame i completes the same HDR frame in each.
        while let Some(l) = streams[0].pop() {
            let r = streams[1]
                .pop()
                .context("the right camera's stream fell behind the left one")?;
            emit([l, r], &mut sinks)?;
        }
    }
    let [sl, sr] = streams;
    for pair in sl.finish()?.into_iter().zip(sr.finish()?) {
        emit([pair.0, pair.1], &mut sinks)?;
    }
    bar.finish_and_clear();
    for s in sinks.iter_mut() {
        s.finish()?;
    }
    if let Some(p) = preview.as_mut() {
        p.finish()?;
    }
    let written = sinks[0].frames_written();
    let secs = start.elapsed().as_secs_f64();
    say(format!(
        "temporal HDR: {written} HDR frames per camera from {n} ({}x{}) into {} ({:.1} frames/s per camera, both cameras in turn); moving pixels {} left, {} right",
        format.width,
        format.height,
        a.io.out.display(),
        2.0 * written as f64 / secs.max(1e-9),
        moving[0],
        moving[1]
    ));
    ctx.emit(json!({
        "command": "stereo temporal",
        "out": a.io.out,
        "frames": written,
        "cycle": [left.cycle_len(), right.cycle_len()],
        "width": format.width,
        "height": format.height,
        "motion_compensation": !a.no_motion,
        "moving_pixels": moving,
        "seconds": secs,
    }));
    Ok(())
}

fn pairs(ctx: &Ctx, a: PairsArgs) -> Result<()> {
    use hdrkit_stereo::{pair_study, study::merge_series, PairStudy, Series};
    let load = |name: &str, frames: &str, times: Option<&str>| -> Result<Vec<(CodeImage, f64)>> {
        let seq = open_camera(name, frames, times, None)?;
        // Loading checks that every frame has the first one's format.
        let mut v = seq.frames().collect::<std::result::Result<Vec<_>, _>>()?;
        v.sort_by(|x, y| x.1.total_cmp(&y.1));
        Ok(v)
    };
    let c = &a.cameras;
    let left = load("left", &c.left, c.left_times.as_deref())?;
    let right = load("right", &c.right, c.right_times.as_deref())?;
    let times: Vec<f64> = right.iter().map(|f| f.1).collect();
    let same = left.len() == right.len()
        && left
            .iter()
            .zip(&times)
            .all(|(l, t)| (l.1 - t).abs() <= 1e-6 * t.abs());
    if !same {
        bail!(
            "the two series must have the same exposure times: left {:?} s, right {times:?} s",
            left.iter().map(|f| f.1).collect::<Vec<_>>()
        );
    }
    let (l, r): (Vec<CodeImage>, Vec<CodeImage>) =
        left.into_iter().zip(right).map(|(l, r)| (l.0, r.0)).unzip();
    let (lf, rf) = (FrameFormat::of(&l[0]), FrameFormat::of(&r[0]));
    if lf != rf {
        bail!(
            "the views differ: left {}x{}x{}, right {}x{}x{}",
            lf.width,
            lf.height,
            lf.channels,
            rf.width,
            rf.height,
            rf.channels
        );
    }
    let response = response_for(c.response.as_deref(), &rf)?;
    let reference = match &a.reference {
        Some(p) => {
            let img = crate::common::read_radiance(p, false)?;
            if (img.width(), img.height(), img.channels()) != (rf.width, rf.height, rf.channels) {
                bail!(
                    "{}: the reference is {}x{}x{}, the views {}x{}x{}",
                    p.display(),
                    img.width(),
                    img.height(),
                    img.channels(),
                    rf.width,
                    rf.height,
                    rf.channels
                );
            }
            img
        }
        None => merge_series(&r, &times, &response)?,
    };
    let metric = a.metric;
    let score = move |reference: &Radiance, test: &Radiance| -> hdrkit_stereo::Result<f64> {
        metric
            .score(reference, test)
            .map_err(|e| hdrkit_stereo::StereoError::Parameter(format!("scoring: {e}")))
    };
    let n = times.len();
    let bar = progress_bar(ctx, (n * n.saturating_sub(1) / 2) as u64, "pairs");
    let study = pair_study(
        &Series {
            left: &l,
            right: &r,
            times: &times,
        },
        &response,
        &SpatialParams::default(),
        &reference,
        &score,
        &|done, _| bar.set_position(done as u64),
    )?;
    bar.finish_and_clear();

    hdrkit_io::create_output_dir(&a.out)?;
    let metric_name = metric.label();
    let label = |t: f64| hdrkit_viz::exposure_label(t);
    for (mode, table) in [("temporal", &study.temporal), ("spatial", &study.spatial)] {
        let map = hdrkit_viz::HeatMap {
            title: format!("{mode} mode: {metric_name} of the right view"),
            row_label: "short exposure".into(),
            col_label: "long exposure".into(),
            row_names: times[..n - 1].iter().map(|&t| label(t)).collect(),
            col_names: times[1..].iter().map(|&t| label(t)).collect(),
            values: table[..n - 1].iter().map(|row| row[1..].to_vec()).collect(),
            colour_map: hdrkit_viz::ColourMap::Viridis,
            decimals: metric.decimals(),
            best_is_high: metric.higher_is_better(),
        };
        let png = hdrkit_viz::encode_png(&hdrkit_viz::plot_heatmap(&map)?)?;
        hdrkit_io::write_atomic_bytes(&a.out.join(format!("pairs_{mode}.png")), &png)?;
    }
    hdrkit_io::write_atomic(&a.out.join("pairs.csv"), |w| {
        writeln!(w, "short_s,long_s,temporal,spatial")?;
        for i in 0..n {
            for j in i + 1..n {
                let v =
                    |t: &[Vec<Option<f64>>]| t[i][j].map_or(String::new(), |v| format!("{v:.6}"));
                writeln!(
                    w,
                    "{},{},{},{}",
                    times[i],
                    times[j],
                    v(&study.temporal),
                    v(&study.spatial)
                )?;
            }
        }
        Ok(())
    })?;
    let best = |t: &[Vec<Option<f64>>]| {
        PairStudy::best(t, metric.higher_is_better())
            .map(|(i, j, v)| json!({"short_s": times[i], "long_s": times[j], "score": v}))
    };
    let (bt, bs) = (best(&study.temporal), best(&study.spatial));
    say(format!(
        "{} pairs of {n} exposures scored ({metric_name}); best temporal {}, best spatial {}; heat maps in {}",
        n * (n - 1) / 2,
        bt.as_ref().map_or("-".into(), |b| b.to_string()),
        bs.as_ref().map_or("-".into(), |b| b.to_string()),
        a.out.display()
    ));
    ctx.emit(json!({
        "command": "stereo pairs",
        "out": a.out,
        "metric": metric_name,
        "times": times,
        "temporal": study.temporal,
        "spatial": study.spatial,
        "best_temporal": bt,
        "best_spatial": bs,
    }));
    Ok(())
}
