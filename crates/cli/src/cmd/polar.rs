//! `hdrkit polar`: polarization cameras — angle planes, Stokes maps, single-shot HDR, dynamic range.

use crate::common::{is_png, say, with_report, Ctx, Format, Outputs, Pair};
use anyhow::Result;
use clap::{Args as ClapArgs, Subcommand};
use hdrkit_core::{CodeImage, Radiance, Response};
use hdrkit_polar as pol;
use hdrkit_repro as repro;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Polarization cameras: angle planes, Stokes/DoP/AoP, single-shot HDR, dynamic range (Table I)
///
/// Polarization cameras (Sony IMX250MZR/MYR-style 2x2 micro-polarizer mosaics): split the angle
/// planes, compute Stokes S0/S1/S2, DoP and AoP, reconstruct HDR from one shot (the
/// polarization seed's Algorithm 1), and analyse the dynamic range it gains (Eq. 9, Table I).
///
/// Input is one raw mosaic (PNG/TIFF, or headerless .raw with --width/--height/--bits), or four
/// per-angle images in the order 0°, 45°, 90°, 135°. Colour sensors (a Bayer pattern inside
/// each angle plane) take --colour PATTERN.
///
/// Examples:
///   hdrkit polar split frame.png -o planes/frame
///   hdrkit polar stokes frame.png --dop dop.png --aop aop.png --json
///   hdrkit polar hdr frame.raw --width 2448 --height 2048 --bits 12 --response r.csv --t0 0.01 -o hdr.exr
///   hdrkit polar dr-table --dop 0.2,0.5,0.8 --json
///
/// Conventions: planes are 0°, 45°, 90°, 135° (the seed's L1..L4); x right, y down; AoP in
/// degrees in [0, 180) measured from the 0° polarizer axis towards the 45° one.
#[derive(ClapArgs, Debug)]
#[command(verbatim_doc_comment)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// The polarization commands.
#[derive(Subcommand, Debug)]
pub enum What {
    /// Write the four angle planes (super-pixel or bilinear demosaic) as images.
    Split(SplitArgs),
    /// Stokes S0/S1/S2, degree and angle of polarization, with pictures and Eq. 9 dynamic range.
    Stokes(StokesArgs),
    /// Single-shot HDR: the four polarizers as four pixel-specific exposures (Algorithm 1).
    Hdr(HdrArgs),
    /// Expected dynamic-range gain for degrees of polarization, angle uniform (Table I).
    DrTable(DrTableArgs),
    /// Ground truth from a multi-exposure polarization sweep: HDR per angle, the pairs
    /// HDR(0°)+HDR(90°) and HDR(45°)+HDR(135°) (Eq. 15), their mean, and the model check.
    GroundTruth(TruthArgs),
}

/// Where the polarization data comes from.
#[derive(ClapArgs, Debug)]
pub struct PolarInput {
    /// One mosaic, or four per-angle images (0°, 45°, 90°, 135°).
    #[arg(value_name = "INPUT", required = true, num_args = 1..=4)]
    pub inputs: Vec<PathBuf>,
    #[command(flatten)]
    pub fmt: MosaicArgs,
}

/// How polarization frames are stored.
#[derive(ClapArgs, Debug, Clone)]
pub struct MosaicArgs {
    /// Mosaic cell layout: the angles at (0,0),(0,1),(1,0),(1,1), or imx250mzr (90,45,135,0).
    #[arg(long, default_value = "imx250mzr")]
    pub layout: String,
    /// Samples per row of a headerless .raw file.
    #[arg(long)]
    pub width: Option<usize>,
    /// Rows of a headerless .raw file.
    #[arg(long)]
    pub height: Option<usize>,
    /// Code depth (e.g. 12 for 12-bit codes in 16-bit files; .raw default 8).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=16))]
    pub bits: Option<u8>,
    /// Two-byte .raw samples are big-endian.
    #[arg(long)]
    pub big_endian: bool,
    /// Colour sensor: the Bayer pattern inside each angle plane (results are demosaiced),
    /// named by the colours at (0,0), (0,1), (1,0), (1,1): rggb (OpenCV's BayerBG; IMX250MYR
    /// angle planes), bggr, grbg, gbrg; or OpenCV's name as cv:BG, cv:GB, cv:RG, cv:GR.
    #[arg(long, value_name = "PATTERN")]
    pub colour: Option<pol::BayerPattern>,
}

impl PolarInput {
    fn format(&self) -> hdrkit_io::MosaicFormat {
        hdrkit_io::MosaicFormat {
            width: self.fmt.width,
            height: self.fmt.height,
            bits: self.fmt.bits,
            big_endian: self.fmt.big_endian,
        }
    }

    fn layout(&self) -> Result<pol::MosaicLayout> {
        pol::MosaicLayout::parse(&self.fmt.layout)
            .map_err(|e| anyhow::anyhow!("--layout {}: {e}", self.fmt.layout))
    }

    /// The shot: one mosaic file with its layout, or four per-angle files.
    fn shot(&self) -> Result<pol::Shot> {
        match self.inputs.len() {
            1 => Ok(pol::Shot::Mosaic(
                hdrkit_io::read_mosaic(&self.inputs[0], &self.format())?,
                self.layout()?,
            )),
            4 => {
                let p: Vec<&Path> = self.inputs.iter().map(PathBuf::as_path).collect();
                let planes = hdrkit_io::read_angle_set([p[0], p[1], p[2], p[3]], &self.format())?;
                Ok(pol::Shot::Planes(pol::AngleCodes::new(planes)?))
            }
            n => anyhow::bail!(
                "give one mosaic or four per-angle images (0°, 45°, 90°, 135°), not {n} files"
            ),
        }
    }

    /// A library error about `shot`, naming the mosaic file it came from.
    fn about(&self, shot: &pol::Shot, e: pol::PolarError) -> anyhow::Error {
        match shot {
            pol::Shot::Mosaic(..) => anyhow::anyhow!("{}: {e}", self.inputs[0].display()),
            pol::Shot::Planes(_) => e.into(),
        }
    }

    /// One code sample per angle per calculation unit (colour: each plane still Bayer).
    fn codes(&self) -> Result<pol::AngleCodes> {
        let shot = self.shot()?;
        shot.codes().map_err(|e| self.about(&shot, e))
    }

    /// Linear angle planes (code values) and the codes' bit depth, reading each file once.
    fn planes(&self, demosaic: pol::Demosaic) -> Result<(pol::AngleRadiance, u8)> {
        let shot = self.shot()?;
        let planes = shot
            .planes(demosaic, self.fmt.colour)
            .map_err(|e| self.about(&shot, e))?;
        Ok((planes, shot.bits()))
    }
}

/// `polar split`.
#[derive(ClapArgs, Debug)]
pub struct SplitArgs {
    #[command(flatten)]
    pub input: PolarInput,
    /// Angle planes from a mono mosaic: superpixel (one sample per angle per 2x2 cell, half
    /// resolution; the default) or bilinear (full resolution, interpolated).
    #[arg(long, value_parser = crate::common::kinds::<pol::Demosaic>(pol::Demosaic::NAMES))]
    pub demosaic: Option<pol::Demosaic>,
    /// Output prefix: writes PREFIX_000.png, PREFIX_045.png, PREFIX_090.png, PREFIX_135.png.
    #[arg(short, long, value_name = "PREFIX")]
    pub output: PathBuf,
}

/// `polar stokes`.
#[derive(ClapArgs, Debug)]
pub struct StokesArgs {
    #[command(flatten)]
    pub input: PolarInput,
    /// Angle planes from a mono mosaic: superpixel (one sample per angle per 2x2 cell, half
    /// resolution; the default) or bilinear (full resolution, interpolated).
    #[arg(long, value_parser = crate::common::kinds::<pol::Demosaic>(pol::Demosaic::NAMES))]
    pub demosaic: Option<pol::Demosaic>,
    /// Inverse response CSV: Stokes of linear irradiance instead of raw codes.
    #[arg(long, value_name = "CSV")]
    pub response: Option<PathBuf>,
    /// Write S0, S1, S2 as radiance maps: PREFIX_s0.exr, _s1.exr, _s2.exr.
    #[arg(long, value_name = "PREFIX")]
    pub stokes: Option<PathBuf>,
    /// DoP: a .png picture (grey), or a radiance file (.exr/.pfm/.hdr/.tif) of values.
    #[arg(long, value_name = "FILE")]
    pub dop: Option<PathBuf>,
    /// AoP: a .png picture (hue = angle, brightness = DoP), or a radiance file of degrees.
    #[arg(long, value_name = "FILE")]
    pub aop: Option<PathBuf>,
    #[arg(long, help = format!(
        "DoP shown at full scale in the --dop/--aop pictures (natural scenes: 0.3-0.5 shows \
         more) [default: {}]", hdrkit_viz::DopPictureOptions::default().max_dop))]
    pub max_dop: Option<f32>,
    /// Colour input: one set of maps from the luminance instead of one per channel.
    #[arg(long)]
    pub luminance: bool,
}

/// `polar hdr`.
#[derive(ClapArgs, Debug)]
pub struct HdrArgs {
    #[command(flatten)]
    pub input: PolarInput,
    /// Inverse response CSV (any calibration method; default: a linear camera).
    #[arg(long, value_name = "CSV")]
    pub response: Option<PathBuf>,
    /// Exposure time t0 of the shot in seconds.
    #[arg(long, value_name = "SECONDS")]
    pub t0: f64,
    /// Estimate: eq16 (pair sums, independent of d and θ; the default), eq13 (each pixel at its
    /// Eq. 7 exposure), hybrid (eq13 where all four are well exposed, else eq16).
    #[arg(long, default_value_t = pol::HdrParams::default().method, value_parser = parse_method)]
    pub method: pol::HdrMethod,
    /// σ of the Gaussian weight on normalised codes.
    #[arg(long, default_value_t = pol::HdrParams::default().sigma)]
    pub sigma: f64,
    /// Normalised code band that counts as well exposed.
    #[arg(long, value_name = "LOW,HIGH", default_value_t = pol::HdrParams::default().well_exposed.into())]
    pub well_exposed: Pair,
    /// Sample weights: exposure (the paper's Gaussian of the code × the pixel's exposure tᵢ/t₀;
    /// the default: it reaches Eq. 9's range in the shadows, where a brighter pixel is worth more),
    /// seed (the paper's Gaussian alone, as Eq. 13 states it), or noise (inverse variance under
    /// --full-well/--read-noise).
    #[arg(long, value_parser = parse_weighting)]
    pub weighting: Option<pol::Weighting>,
    #[arg(long, help = format!(
        "Full-well capacity in electrons, for --weighting noise [default: {}]",
        pol::NoiseModel::default().full_well))]
    pub full_well: Option<f64>,
    #[arg(long, help = format!(
        "Read noise in electrons, for --weighting noise [default: {}]",
        pol::NoiseModel::default().read_noise))]
    pub read_noise: Option<f64>,
    /// Units with two or more saturated (or dark) pixels cannot tell their own polarization:
    /// by default they borrow d and θ from the determined units around them (a normalised
    /// Gaussian of σ --fill-sigma units, coarser levels where that is not confident). This turns
    /// the fill off (the unit-alone reconstruction).
    #[arg(long)]
    pub no_fill: bool,
    #[arg(long, conflicts_with = "no_fill", help = format!(
        "σ of the polarization fill in units (0..=64; reach further comes from coarser levels) [default: {}]",
        pol::FillParams::default().sigma))]
    pub fill_sigma: Option<f64>,
    #[arg(long, conflicts_with = "no_fill", help = format!(
        "Smallest confidence (Gaussian mass on determined units, 0..1) a filled value needs [default: {}]",
        pol::FillParams::default().min_confidence))]
    pub fill_min_confidence: Option<f64>,
    /// Also write the DoP (.png picture, or a radiance file of values).
    #[arg(long, value_name = "FILE")]
    pub dop: Option<PathBuf>,
    /// Also write the AoP (.png picture, or a radiance file of degrees).
    #[arg(long, value_name = "FILE")]
    pub aop: Option<PathBuf>,
    /// Also write the summed weight of each unit (radiance file).
    #[arg(long, value_name = "FILE")]
    pub weight: Option<PathBuf>,
    /// Also write a PNG of unit validity (255 valid, 128 clipped high, 0 black everywhere).
    #[arg(long, value_name = "PNG")]
    pub validity: Option<PathBuf>,
    /// Output radiance map (.exr, .hdr, .pfm, .tif).
    #[arg(short, long, value_name = "out.exr")]
    pub output: PathBuf,
}

/// `polar dr-table`.
#[derive(ClapArgs, Debug)]
pub struct DrTableArgs {
    /// Degrees of polarization, comma-separated, each in [0, 1).
    #[arg(
        long,
        value_delimiter = ',',
        default_values_t = pol::TABLE_I_DOPS,
        allow_hyphen_values = true
    )]
    pub dop: Vec<f64>,
    /// Bit depth of the camera (the base range is 20·log10(2^bits − 1) dB).
    #[arg(long, default_value_t = pol::TABLE_I_BITS, value_parser = clap::value_parser!(u8).range(1..=32))]
    pub bits: u8,
}

/// `polar ground-truth`.
#[derive(ClapArgs, Debug)]
pub struct TruthArgs {
    /// The sweep: lines `SECONDS FILE` (a mosaic) or `SECONDS F0 F45 F90 F135` (per-angle
    /// files); `#` comments; paths relative to the list. Frames whose brightness shows a clamped
    /// exposure time (a copy of a shorter frame) are detected and dropped.
    #[arg(long, value_name = "FILE")]
    pub sweep: PathBuf,
    #[command(flatten)]
    pub fmt: MosaicArgs,
    /// Inverse response CSV (default: a linear camera).
    #[arg(long, value_name = "CSV")]
    pub response: Option<PathBuf>,
    /// Also write the two Eq. 15 estimates: PREFIX_pair13.exr and PREFIX_pair24.exr.
    #[arg(long, value_name = "PREFIX")]
    pub pairs: Option<PathBuf>,
    /// Output ground truth radiance map.
    #[arg(short, long, value_name = "out.exr")]
    pub output: PathBuf,
}

fn parse_method(s: &str) -> std::result::Result<pol::HdrMethod, String> {
    pol::HdrMethod::parse(s).ok_or_else(|| format!("{s:?}: one of eq13, eq16, hybrid"))
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    match a.what {
        What::Split(a) => split(ctx, a),
        What::Stokes(a) => stokes(ctx, a),
        What::Hdr(a) => hdr(ctx, a),
        What::DrTable(a) => dr_table(ctx, a),
        What::GroundTruth(a) => ground_truth(ctx, a),
    }
}

/// `PREFIX_tail`: a file beside the prefix, named from it (`fallback` when it has no name).
fn prefixed(prefix: &Path, tail: &str, fallback: &str) -> PathBuf {
    let stem = prefix
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or(fallback);
    prefix.with_file_name(format!("{stem}_{tail}"))
}

/// Picture outputs are PNG; value outputs any radiance format.
fn map_format(p: &Path) -> Format {
    if is_png(p) {
        Format::Png
    } else {
        Format::Radiance
    }
}

fn split(ctx: &Ctx, a: SplitArgs) -> Result<()> {
    let paths: Vec<PathBuf> = pol::ANGLES_DEG
        .iter()
        .map(|&deg| {
            let name = format!(
                "{}_{:03}.png",
                a.output
                    .file_name()
                    .and_then(|n| n.to_str())
                    .unwrap_or("angle"),
                deg as u32
            );
            a.output.with_file_name(name)
        })
        .collect();
    if let Some(dir) = paths[0].parent().filter(|d| !d.as_os_str().is_empty()) {
        Outputs::new()
            .with(dir, Format::Folder)
            .check(&a.input.inputs)?;
        hdrkit_io::create_output_dir(dir)?;
    }
    paths
        .iter()
        .fold(Outputs::new(), |o, p| o.with(p, Format::Png))
        .check(&a.input.inputs)?;
    let (planes, bits) = a.input.planes(a.demosaic.unwrap_or_default())?;
    let mut written = Vec::new();
    for (plane, path) in planes.planes().iter().zip(paths) {
        hdrkit_io::write_codes(&path, &CodeImage::quantize(plane, bits)?)?;
        written.push(path);
    }
    say(format!(
        "wrote {} angle planes of {}x{} ({}-bit)",
        written.len(),
        planes.width(),
        planes.height(),
        bits
    ));
    ctx.emit(json!({
        "command": "polar split",
        "demosaic": a.demosaic.unwrap_or_default().name(),
        "width": planes.width(),
        "height": planes.height(),
        "channels": planes.channels(),
        "bits": bits,
        "outputs": written,
    }));
    Ok(())
}

fn write_dop_aop(
    maps: &pol::StokesMaps,
    dop: Option<&Path>,
    aop: Option<&Path>,
    max_dop: f32,
) -> Result<()> {
    if let Some(p) = dop {
        if is_png(p) {
            let pic = hdrkit_viz::dop_picture(
                &maps.dop,
                &maps.flags,
                &hdrkit_viz::DopPictureOptions {
                    max_dop,
                    ..Default::default()
                },
            )?;
            hdrkit_io::write_atomic_bytes(p, &hdrkit_viz::encode_png(&pic)?)?;
        } else {
            hdrkit_io::write_radiance(p, &maps.dop)?;
        }
        say(format!("wrote {}", p.display()));
    }
    if let Some(p) = aop {
        if is_png(p) {
            let pic = hdrkit_viz::aop_picture(
                &maps.aop,
                &maps.dop,
                &maps.flags,
                &hdrkit_viz::AopPictureOptions {
                    max_dop,
                    ..Default::default()
                },
            )?;
            hdrkit_io::write_atomic_bytes(p, &hdrkit_viz::encode_png(&pic)?)?;
        } else {
            hdrkit_io::write_radiance(p, &maps.aop_degrees())?;
        }
        say(format!("wrote {}", p.display()));
    }
    Ok(())
}

fn stokes(ctx: &Ctx, a: StokesArgs) -> Result<()> {
    let stokes_paths: Vec<PathBuf> = a
        .stokes
        .iter()
        .flat_map(|p| ["s0", "s1", "s2"].map(|s| prefixed(p, &format!("{s}.exr"), "stokes")))
        .collect();
    stokes_paths
        .iter()
        .chain(a.dop.iter())
        .chain(a.aop.iter())
        .fold(Outputs::new(), |o, p| o.with(p, map_format(p)))
        .check(&a.input.inputs)?;
    let max_dop = a
        .max_dop
        .unwrap_or(hdrkit_viz::DopPictureOptions::default().max_dop);
    if !(max_dop > 0.0 && max_dop <= 1.0) {
        anyhow::bail!("--max-dop must be in (0, 1], got {max_dop}");
    }
    let pictures = a.dop.iter().chain(a.aop.iter()).any(|p| is_png(p));
    if a.max_dop.is_some() && !pictures {
        anyhow::bail!("--max-dop applies only to .png pictures of --dop or --aop");
    }
    let shot = a.input.shot()?;
    let options = pol::ShotStokesOptions {
        demosaic: a.demosaic.unwrap_or_default(),
        colour: a.input.fmt.colour,
        response: a
            .response
            .as_deref()
            .map(hdrkit_io::read_response)
            .transpose()?,
        luminance: a.luminance,
    };
    let maps = shot.stokes(&options).map_err(|e| a.input.about(&shot, e))?;
    let bits = shot.bits();
    if !stokes_paths.is_empty() {
        for (path, m) in stokes_paths.iter().zip([&maps.s0, &maps.s1, &maps.s2]) {
            hdrkit_io::write_radiance(path, m)?;
            say(format!("wrote {}", path.display()));
        }
    }
    let pictured = maps.pictured()?;
    write_dop_aop(&pictured, a.dop.as_deref(), a.aop.as_deref(), max_dop)?;
    let rep = maps.report();
    let range = pol::unit_range_report(&pictured.dop, &pictured.aop, bits)?;
    say(format!(
        "{}x{} units, {} channel(s): mean DoP {:.3} over {} valid values ({} dark, {} clipped); \
         Eq. 9 range {:.2} dB mean ({:+.2} bits over {:.2} dB), {:.2} dB best",
        rep.width,
        rep.height,
        rep.channels,
        rep.mean_dop,
        rep.valid,
        rep.dark,
        rep.clipped,
        range.mean_db,
        range.mean_gain_bits,
        range.base_db,
        range.max_db
    ));
    ctx.emit(with_report(
        json!({
            "command": "polar stokes",
            "mean_aop_deg": rep.mean_aop.to_degrees(),
            "dynamic_range": range,
        }),
        &rep,
    ));
    Ok(())
}

fn parse_weighting(s: &str) -> std::result::Result<pol::Weighting, String> {
    pol::Weighting::parse(s)
        .ok_or_else(|| format!("unknown weighting {s:?} (seed, exposure, noise)"))
}

fn hdr(ctx: &Ctx, a: HdrArgs) -> Result<()> {
    [&a.dop, &a.aop]
        .into_iter()
        .flatten()
        .fold(Outputs::new(), |o, p| o.with(p, map_format(p)))
        .with(&a.output, Format::Radiance)
        .with_opt(a.weight.as_ref(), Format::Radiance)
        .with_opt(a.validity.as_ref(), Format::Png)
        .check(&a.input.inputs)?;
    if !(a.t0 > 0.0 && a.t0.is_finite()) {
        anyhow::bail!(
            "--t0 must be a positive exposure time in seconds, got {}",
            a.t0
        );
    }
    let shot = a.input.shot()?;
    let colour = a.input.fmt.colour;
    let bits = shot.bits();
    let channels = shot.response_channels(colour);
    let response = match &a.response {
        // The reconstruction resamples the table to the codes' depth; channels must fit.
        Some(p) => crate::common::read_response_checked(p, bits, channels, true, "")?,
        None => {
            say("no --response: assuming a linear camera");
            Response::linear(bits, 1)?
        }
    };
    let params = pol::HdrOptions {
        method: Some(a.method),
        sigma: Some(a.sigma),
        well_exposed: Some([a.well_exposed.0, a.well_exposed.1]),
        weighting: a.weighting,
        full_well: a.full_well,
        read_noise: a.read_noise,
        no_fill: a.no_fill,
        fill_sigma: a.fill_sigma,
        fill_min_confidence: a.fill_min_confidence,
    }
    .resolve()?;
    let pol::ShotHdr { hdr: res, radiance } =
        pol::single_shot_hdr(&shot, colour, a.t0, &response, &params)
            .map_err(|e| a.input.about(&shot, e))?;
    hdrkit_io::write_radiance(&a.output, &radiance)?;
    say(format!("wrote {}", a.output.display()));
    if a.dop.is_some() || a.aop.is_some() {
        let maps = pol::hdr_polarization_maps(&res)?;
        write_dop_aop(&maps, a.dop.as_deref(), a.aop.as_deref(), 1.0)?;
    }
    if let Some(p) = &a.weight {
        hdrkit_io::write_radiance(p, &res.weight)?;
        say(format!("wrote {}", p.display()));
    }
    if let Some(p) = &a.validity {
        hdrkit_io::write_codes(p, &pol::validity_picture(&res)?)?;
        say(format!("wrote {}", p.display()));
    }
    let r = &res.report;
    say(format!(
        "{} units ({}): {} valid ({} values with borrowed polarization), {} clipped high, {} black; mean DoP {:.3}; radiance {:.4e} .. {:.4e} over valid units, {:.4e} .. {:.4e} written",
        r.units,
        r.method.name(),
        r.valid,
        r.filled,
        r.clipped_high,
        r.clipped_low,
        r.mean_dop,
        r.radiance_range.0,
        r.radiance_range.1,
        r.written_range.0,
        r.written_range.1
    ));
    ctx.emit(with_report(
        json!({
            "command": "polar hdr",
            "width": radiance.width(),
            "height": radiance.height(),
            "output": a.output,
        }),
        r,
    ));
    Ok(())
}

fn dr_table(ctx: &Ctx, a: DrTableArgs) -> Result<()> {
    let rows = pol::expected_gain_table(&a.dop, a.bits)?;
    say(format!(
        "dynamic-range gain, AoP uniform, {}-bit camera (base {:.2} dB); dB = 20·log10 of the mean exposure ratio",
        a.bits,
        pol::base_dynamic_range_db(a.bits)
    ));
    say("    d   gain (bits)        gain (dB)   range (dB)");
    for r in &rows {
        say(format!(
            "  {:.2}   {:.2} ± {:.2}        {:>5.1}       {:.2}",
            r.dop, r.mean_bits, r.std_bits, r.gain_db, r.dynamic_range_db
        ));
    }
    ctx.emit(json!({
        "command": "polar dr-table",
        "bits": a.bits,
        "base_db": pol::base_dynamic_range_db(a.bits),
        "db_definition": "20·log10(E_θ[t_max/t_min]); mean_unit_gain_db = E_θ[20·log10(t_max/t_min)]",
        "rows": rows,
    }));
    Ok(())
}

/// Reads a sweep list: `SECONDS FILE` or `SECONDS F0 F45 F90 F135` per line.
fn read_sweep(a: &TruthArgs) -> Result<Vec<repro::SweepFrame>> {
    let text = hdrkit_io::inputs::read_to_string(&a.sweep)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.sweep.display()))?;
    let base = a.sweep.parent().unwrap_or(Path::new("."));
    let mut frames = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut it = line.split_whitespace();
        let t = it.next().unwrap_or("");
        let time = hdrkit_io::parse_times(t)
            .ok()
            .and_then(|v| v.first().copied())
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "{}:{}: {t:?} is not an exposure time",
                    a.sweep.display(),
                    n + 1
                )
            })?;
        let files: Vec<PathBuf> = it.map(|f| base.join(f)).collect();
        let input = PolarInput {
            inputs: files.clone(),
            fmt: a.fmt.clone(),
        };
        if !matches!(files.len(), 1 | 4) {
            anyhow::bail!(
                "{}:{}: expected SECONDS and one mosaic or four per-angle files, found {} file(s)",
                a.sweep.display(),
                n + 1,
                files.len()
            );
        }
        frames.push(repro::SweepFrame {
            time,
            angles: input.codes()?,
            name: files[0].display().to_string(),
        });
    }
    if frames.len() < 2 {
        anyhow::bail!(
            "{}: a sweep needs at least two exposures, found {}",
            a.sweep.display(),
            frames.len()
        );
    }
    Ok(frames)
}

fn ground_truth(ctx: &Ctx, a: TruthArgs) -> Result<()> {
    let pair_paths: Vec<PathBuf> = a
        .pairs
        .iter()
        .flat_map(|p| ["pair13", "pair24"].map(|s| prefixed(p, &format!("{s}.exr"), "truth")))
        .collect();
    pair_paths
        .iter()
        .fold(Outputs::new().with(&a.output, Format::Radiance), |o, p| {
            o.with(p, Format::Radiance)
        })
        .check(std::slice::from_ref(&a.sweep))?;
    // The frames the sweep names are inputs too: hdrkit-io refuses to write over any file read.
    let frames = read_sweep(&a)?;
    let bits = frames[0].angles.bits();
    let response = match &a.response {
        Some(p) => hdrkit_io::read_response(p)?,
        None => {
            say("no --response: assuming a linear camera");
            Response::linear(bits, 1)?
        }
    };
    let truth = repro::ground_truth(&frames, &response, &repro::TruthParams::default())?;
    let colour = |img: &Radiance| -> Result<Radiance> {
        Ok(match a.fmt.colour {
            Some(p) => pol::demosaic_bayer_radiance(img, p)?,
            None => img.clone(),
        })
    };
    hdrkit_io::write_radiance(&a.output, &colour(&truth.radiance)?)?;
    say(format!("wrote {}", a.output.display()));
    if !pair_paths.is_empty() {
        for (path, m) in pair_paths.iter().zip([&truth.pair_13, &truth.pair_24]) {
            hdrkit_io::write_radiance(path, &colour(m)?)?;
            say(format!("wrote {}", path.display()));
        }
    }
    let dropped: Vec<_> = truth
        .sweep
        .frames
        .iter()
        .filter_map(|f| f.duplicate_of.map(|d| (f, d)))
        .collect();
    for (f, d) in &dropped {
        say(format!(
            "dropped {} (labelled {} s): it repeats the exposure of {} (measured ratio {:.3})",
            f.name,
            f.time,
            frames[*d].name,
            f.measured_ratio.unwrap_or(f64::NAN)
        ));
    }
    if let Some(h) = &truth.model.hdr {
        say(format!(
            "model check (Eq. 15): HDR(0°)+HDR(90°) vs HDR(45°)+HDR(135°) differ by {:.2}% median, {:.2}% at the 90th percentile",
            100.0 * h.median,
            100.0 * h.p90
        ));
    }
    ctx.emit(json!({
        "command": "polar ground-truth",
        "frames": frames.len(),
        "kept": truth.sweep.kept.len(),
        "times": truth.times,
        "dropped": dropped.iter().map(|(f, d)| json!({
            "name": f.name, "time": f.time, "duplicate_of": frames[*d].name,
            "measured_ratio": f.measured_ratio, "nominal_ratio": f.nominal_ratio,
        })).collect::<Vec<_>>(),
        "model_check": { "codes": truth.model.codes, "hdr": truth.model.hdr },
        "output": a.output,
    }));
    Ok(())
}
