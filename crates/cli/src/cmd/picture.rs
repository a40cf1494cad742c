//! `hdrkit picture`: pictures of radiance maps and stacks (false colour, histogram, contact sheet).

use crate::common::{
    parse_f64_pair, read_any_image, read_radiance, say, Ctx, Format, Outputs, Pair,
};
use anyhow::Result;
use clap::{Args as ClapArgs, Subcommand};
use hdrkit_core::Radiance;
use hdrkit_viz as viz;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Pictures of radiance maps and stacks: false colour, histograms in stops, contact sheets
///
/// Pictures people would rather look at than read: false-colour luminance, histograms in stops,
/// contact sheets of a stack beside its result. All write PNG.
///
/// Examples:
///   hdrkit picture false-colour scene.exr -o scene_luminance.png
///   hdrkit picture histogram --json scene.hdr -o scene_histogram.png
///   hdrkit picture contact-sheet --exposures stack.txt --result scene.exr -o sheet.png
#[derive(ClapArgs, Debug)]
#[command(verbatim_doc_comment)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// The pictures.
#[derive(Subcommand, Debug)]
pub enum What {
    /// Luminance on a log colour scale with a labelled colour bar (zero/NaN pixels in magenta).
    FalseColour(FalseColourArgs),
    /// Histogram of log2 luminance in stops, with the dynamic-range percentiles marked.
    Histogram(HistogramArgs),
    /// Thumbnails of an exposure stack, labelled with their times, beside the result.
    ContactSheet(ContactArgs),
}

/// The radiance map a picture is drawn from, and where it goes.
#[derive(ClapArgs, Debug)]
pub struct MapIo {
    /// Title above the picture.
    #[arg(long, default_value = "")]
    pub title: String,
    /// Treat NaN/Inf input values as 0 (drawn or counted as invalid) instead of failing.
    #[arg(long)]
    pub allow_non_finite: bool,
    /// Radiance map.
    #[arg(value_name = "IN")]
    pub input: PathBuf,
    /// Output PNG.
    #[arg(short, long, value_name = "out.png")]
    pub output: PathBuf,
}

impl MapIo {
    /// Checks the output and reads the map.
    fn read(&self) -> Result<Radiance> {
        check_png(&self.output, std::slice::from_ref(&self.input))?;
        read_radiance(&self.input, self.allow_non_finite)
    }
}

/// `picture false-colour`.
#[derive(ClapArgs, Debug)]
pub struct FalseColourArgs {
    /// Colour map: viridis (perceptually uniform, lightness rising; the default) or turbo (blue to
    /// red, rainbow-like, as the polarization seed's Fig. 9).
    #[arg(long, value_parser = crate::common::kinds::<viz::ColourMap>(viz::ColourMap::NAMES))]
    pub map: Option<viz::ColourMap>,
    /// Luminance range LOW,HIGH (default: the 0.1 and 99.9 percentiles).
    #[arg(long, value_name = "LOW,HIGH", value_parser = parse_f64_pair)]
    pub range: Option<(f64, f64)>,
    /// Unit written on the colour bar (e.g. cd/m2 for calibrated maps).
    #[arg(long, default_value_t = viz::FalseColourOptions::default().unit)]
    pub unit: String,
    /// Label the bar in stops instead of powers of ten.
    #[arg(long)]
    pub stops: bool,
    /// Draw iso-luminance contours every N stops.
    #[arg(long, value_name = "N")]
    pub contours: Option<f64>,
    #[command(flatten)]
    pub io: MapIo,
}

/// `picture histogram`.
#[derive(ClapArgs, Debug)]
pub struct HistogramArgs {
    /// Bins per stop.
    #[arg(long, default_value_t = viz::HistogramOptions::default().bins_per_stop)]
    pub bins_per_stop: u32,
    /// Luminance at 0 stops (default: the median of positive luminance).
    #[arg(long)]
    pub reference: Option<f64>,
    /// Also one curve per colour channel.
    #[arg(long)]
    pub per_channel: bool,
    /// Logarithmic count axis.
    #[arg(long)]
    pub log_y: bool,
    /// Pixel counts instead of fractions.
    #[arg(long)]
    pub counts: bool,
    /// Percentiles marked and used for the dynamic range.
    #[arg(long, default_value_t = viz::HistogramOptions::default().percentiles.into(), value_name = "LOW,HIGH")]
    pub percentiles: Pair,
    #[command(flatten)]
    pub io: MapIo,
}

/// `picture contact-sheet`.
#[derive(ClapArgs, Debug)]
pub struct ContactArgs {
    /// The result shown beside the stack: a picture, or a radiance map (tone mapped with the
    /// global Reinhard operator for display).
    #[arg(long, value_name = "FILE")]
    pub result: Option<PathBuf>,
    /// Longest side of a thumbnail in pixels.
    #[arg(long, default_value_t = viz::ContactOptions::default().thumb)]
    pub thumb: u32,
    /// Thumbnail columns (default: about the square root of the frame count).
    #[arg(long)]
    pub columns: Option<u32>,
    /// Title above the sheet.
    #[arg(long, default_value = "")]
    pub title: String,
    /// Exposure times in seconds (labels), as for merge.
    #[arg(long, value_name = "T1,T2,...")]
    pub times: Option<String>,
    /// File of lines `path seconds`, as for merge.
    #[arg(long, value_name = "FILE")]
    pub exposures: Option<PathBuf>,
    /// The frames (PNG, TIFF or JPEG).
    #[arg(value_name = "IMAGES")]
    pub images: Vec<PathBuf>,
    /// Output PNG.
    #[arg(short, long, value_name = "out.png")]
    pub output: PathBuf,
}

fn check_png(out: &Path, inputs: &[PathBuf]) -> Result<()> {
    Outputs::new().with(out, Format::Png).check(inputs)
}

fn write_png(out: &Path, img: &viz::RgbImage) -> Result<()> {
    hdrkit_io::write_atomic_bytes(out, &viz::encode_png(img)?)?;
    say(format!("wrote {}", out.display()));
    Ok(())
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    match a.what {
        What::FalseColour(a) => false_colour(ctx, a),
        What::Histogram(a) => histogram(ctx, a),
        What::ContactSheet(a) => contact_sheet(ctx, a),
    }
}

fn false_colour(ctx: &Ctx, a: FalseColourArgs) -> Result<()> {
    let img = a.io.read()?;
    let defaults = viz::FalseColourOptions::default();
    let opts = viz::FalseColourOptions {
        map: a.map.unwrap_or(defaults.map),
        range: a.range,
        unit: a.unit.clone(),
        ticks: if a.stops {
            viz::BarTicks::Stops
        } else {
            viz::BarTicks::Decades
        },
        contour_stops: a.contours,
        title: a.io.title.clone(),
        ..defaults
    };
    let (pic, layout) = viz::false_colour_with_layout(&img, &opts)?;
    write_png(&a.io.output, &pic)?;
    ctx.emit(json!({
        "command": "picture false-colour",
        "input": a.io.input,
        "output": a.io.output,
        "range": [layout.range.0, layout.range.1],
        "invalid_pixels": layout.invalid_pixels,
        "map": opts.map.name(),
    }));
    Ok(())
}

fn histogram(ctx: &Ctx, a: HistogramArgs) -> Result<()> {
    let img = a.io.read()?;
    let opts = viz::HistogramOptions {
        bins_per_stop: a.bins_per_stop,
        reference: match a.reference {
            Some(v) => viz::Reference::Value(v),
            None => viz::Reference::Median,
        },
        per_channel: a.per_channel,
        y: if a.counts {
            viz::HistogramY::Count
        } else {
            viz::HistogramY::Fraction
        },
        log_y: a.log_y,
        percentiles: (a.percentiles.0, a.percentiles.1),
        title: a.io.title.clone(),
        ..Default::default()
    };
    let data = viz::histogram_data(&img, &opts)?;
    let pic = viz::plot_histogram(&data, &opts)?;
    write_png(&a.io.output, &pic)?;
    if let Some((lo, hi, stops)) = data.dynamic_range {
        say(format!(
            "dynamic range ({}..{} percentiles): {stops:.2} stops ({lo:.4e} .. {hi:.4e})",
            a.percentiles.0, a.percentiles.1
        ));
    }
    ctx.emit(json!({
        "command": "picture histogram",
        "input": a.io.input,
        "output": a.io.output,
        "histogram": data,
    }));
    Ok(())
}

fn contact_sheet(ctx: &Ctx, a: ContactArgs) -> Result<()> {
    if a.images.is_empty() && a.exposures.is_none() {
        anyhow::bail!("no images given: pass IMAGES... or --exposures FILE");
    }
    // Times label the thumbnails; without them (and without EXIF) the file names do.
    let frames: Vec<(PathBuf, Option<f64>)> =
        match hdrkit_io::resolve_times(&a.images, a.times.as_deref(), a.exposures.as_deref()) {
            Ok(list) => list.into_iter().map(|(p, t)| (p, Some(t))).collect(),
            Err(e) if a.times.is_some() || a.exposures.is_some() => return Err(e.into()),
            Err(_) => a.images.iter().map(|p| (p.clone(), None)).collect(),
        };
    let mut inputs: Vec<PathBuf> = frames.iter().map(|(p, _)| p.clone()).collect();
    inputs.extend(a.result.clone());
    inputs.extend(a.exposures.clone());
    check_png(&a.output, &inputs)?;
    let mut thumbs = Vec::with_capacity(frames.len());
    for (path, t) in &frames {
        let codes = hdrkit_io::read_codes(path)?;
        let label = match t {
            Some(t) => viz::exposure_label(*t),
            None => path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
        };
        thumbs.push((label, viz::rgb8_of_codes(&codes)?));
    }
    let result = match &a.result {
        None => None,
        Some(p) => {
            let loaded = read_any_image(p, false)?;
            let img = if loaded.is_picture() {
                viz::rgb8_of_unit(&loaded.img)?
            } else {
                let reinhard = hdrkit_tonemap::Operator::Reinhard(Default::default());
                let shown = hdrkit_tonemap::tonemap(&loaded.img, &reinhard, None)
                    .map_err(crate::common::tonemap_error)?;
                viz::rgb8_of_codes(&shown.encode(8).map_err(crate::common::tonemap_error)?)?
            };
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            Some((name, img))
        }
    };
    let opts = viz::ContactOptions {
        thumb: a.thumb,
        columns: a.columns,
        title: a.title.clone(),
        ..Default::default()
    };
    let sheet = viz::contact_sheet(
        &thumbs,
        result.as_ref().map(|(n, i)| (n.as_str(), i)),
        &opts,
    )?;
    write_png(&a.output, &sheet)?;
    ctx.emit(json!({
        "command": "picture contact-sheet",
        "frames": frames.len(),
        "result": a.result,
        "output": a.output,
        "width": sheet.width(),
        "height": sheet.height(),
    }));
    Ok(())
}
