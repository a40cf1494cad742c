//! `hdrkit merge`: an exposure stack to one radiance map.

use crate::cmd::calibrate::{calibrate, CalibArgs, CalibrationArg};
use crate::common::{
    progress_bar, read_response_for, say, with_report, Ctx, Format, Outputs, RepeatArgs, StackArgs,
};
use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_merge::{MergeError, MergeKind, MergeMethod, MergeOptions, UncertaintyKind};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Merge an exposure stack into a radiance map (.hdr, .exr, .pfm or float .tif/.tiff).
///
/// Without --response the response is first recovered from the same images (the calibration
/// options apply). Pixels black or clipped in every exposure take the longest or shortest
/// exposure's estimate (an upper or lower bound), are counted in the report and can be drawn
/// with --mask.
///
/// Camera RAW files (CR2, CR3, NEF, ARW, RAF, ORF, RW2, DNG, ...) are merged as the linear
/// sensor they are: black level subtracted, each frame's clip point found, the noise-optimal
/// merge on the colour filter array with a noise model fitted to the bracket, then
/// demosaicing, white balance and the camera's colour matrix into scene-linear sRGB (or XYZ, or
/// the camera's channels); times, ISO and f-number from the files. `-o scene.dng` keeps the
/// merged CFA as a floating-point DNG for a RAW developer.
///
/// Example: hdrkit merge --response response.csv --times 1/30,1/8,1/2,2 a.jpg b.jpg c.jpg d.jpg -o out.exr
///
/// Example: hdrkit merge a.CR2 b.CR2 c.CR2 -o scene.exr
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Merge method: noise-optimal (the default: inverse-variance weights from a noise model
    /// fitted to the stack, Granados et al. 2010; lowest noise, with a per-value uncertainty; most
    /// accurate on every reference in docs/RESULTS.md), debevec (Debevec & Malik 1997: weighted
    /// average of ln f⁻¹(z) − ln t, hat weight by default), robertson (Robertson et al. 2003:
    /// Σ w·t·f⁻¹(z) / Σ w·t², Robertson weight by default) or mertens (Mertens et al. 2007
    /// exposure fusion: no response, no times, no radiance; a display-ready picture blended from
    /// the best-exposed, most contrasted, most saturated parts of each frame, the paper's weights
    /// 1/1/1 — OpenCV's exposure weight defaults to 0; output .png/.tif or a float file).
    #[arg(long, default_value = "noise-optimal", value_parser = crate::common::kinds::<Method>(&Method::NAMES))]
    pub method: Method,
    /// Inverse response CSV (hdrkit's `code,r,g,b` or OpenCV's headerless B,G,R table).
    #[arg(long, value_name = "CSV")]
    pub response: Option<PathBuf>,
    /// Accept a response of another bit depth than the images, interpolated to theirs.
    #[arg(long)]
    pub resample_response: bool,
    /// Share one weight per pixel, averaged over channels (as OpenCV's MergeDebevec; debevec only).
    #[arg(long)]
    pub shared_weight: bool,
    /// Also write the uncertainty of every value (noise-optimal only): the relative standard
    /// error σ/x, or the variance with --uncertainty-kind variance; +inf where no exposure was
    /// usable.
    #[arg(long, value_name = "FILE")]
    pub uncertainty: Option<PathBuf>,
    /// What --uncertainty holds.
    #[arg(long, default_value = "relative", value_parser = crate::common::kinds::<UncertaintyKind>(UncertaintyKind::NAMES))]
    pub uncertainty_kind: UncertaintyKind,
    /// Leave moving objects out: per pixel, exposures whose radiance disagrees with a reference
    /// exposure beyond their noise are not merged there (see hdrkit-align's ghost_masks).
    #[arg(long)]
    pub deghost: bool,
    /// Estimate the exposures from the pixels instead of trusting the recorded times (Hanji et
    /// al. 2023: each pair of frames' ratio from the samples both expose well, outliers
    /// rejected, one least-squares solve; the geometric mean of the recorded times is kept). For
    /// images without --response the response is recovered with the recorded times, the
    /// exposures estimated through it, and the response recovered again with those. Reported
    /// beside the recorded times.
    #[arg(long)]
    pub estimate_exposures: bool,
    /// Also write a PNG marking pixels clipped in every exposure (255 clipped high, 128 black).
    #[arg(long, value_name = "PNG")]
    pub mask: Option<PathBuf>,
    #[command(flatten)]
    pub repeat: RepeatArgs,
    /// Write OpenEXR as 16-bit half floats instead of 32-bit floats.
    #[arg(long)]
    pub half: bool,
    /// Photometric calibration file from `hdrkit photometric calibrate`: the map is written in
    /// cd/m² (the file's scale applied, and its response used when --response is not given).
    /// (`--calibration cal.json` does the same.)
    #[arg(long, value_name = "cal.json")]
    pub calibration_file: Option<PathBuf>,
    #[command(flatten)]
    pub calib: CalibArgs,
    #[command(flatten)]
    pub stack: StackArgs,
    #[command(flatten)]
    pub raw: crate::cmd::merge_raw::RawArgs,
    /// Output radiance map; the format follows the extension (mertens: also .png; RAW inputs:
    /// also .dng, the merged CFA as a floating-point DNG).
    #[arg(short, long, value_name = "out.{hdr,exr,pfm,tiff}")]
    pub output: PathBuf,
}

/// What `--method` names: one of the library's radiance merges, or exposure fusion (a separate
/// stage that makes a picture, not a radiance map).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// A radiance merge.
    Merge(MergeKind),
    /// Mertens et al.'s exposure fusion.
    Mertens,
}

impl Method {
    /// Every name `--method` takes.
    const NAMES: [&'static str; 4] = ["noise-optimal", "debevec", "robertson", "mertens"];

    /// The name as given on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Merge(k) => k.name(),
            Method::Mertens => "mertens",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s.eq_ignore_ascii_case("mertens") {
            Ok(Method::Mertens)
        } else {
            s.parse().map(Method::Merge)
        }
    }
}

/// The library's merge for `options`, its refusal of an option that does not apply worded with
/// the command-line names; shared with `check-stack` and `demo`.
pub fn merge_method(options: &MergeOptions) -> Result<MergeMethod> {
    options.resolve().map_err(|e| match e {
        MergeError::NotApplicable {
            option,
            chosen,
            why,
        } => anyhow::anyhow!(
            "{} does not apply to --method {chosen} ({why})",
            crate::common::option_name(option)
        ),
        e => e.into(),
    })
}

/// Prints the estimated exposures beside the recorded ones.
pub fn say_exposures(est: &hdrkit_merge::ExposureEstimate) {
    let cells: Vec<String> = est
        .nominal_s
        .iter()
        .zip(&est.estimated_s)
        .map(|(n, e)| format!("{n:.4e} → {e:.4e} s ({:+.1} %)", (e / n - 1.0) * 100.0))
        .collect();
    say(format!(
        "exposures from the pixels (recorded → estimated): {}",
        cells.join(", ")
    ));
}

/// Exposure fusion: the frames need no times (EXIF or --times are used only to order them).
fn run_mertens(ctx: &Ctx, a: &Args) -> Result<()> {
    let picture = crate::common::is_png(&a.output);
    let outputs = Outputs::new().with(
        &a.output,
        if picture {
            Format::Png
        } else {
            Format::Radiance
        },
    );
    if a.response.is_some()
        || a.uncertainty.is_some()
        || a.mask.is_some()
        || a.deghost
        || a.estimate_exposures
    {
        anyhow::bail!(
            "--response, --uncertainty, --mask, --deghost and --estimate-exposures do not apply \
             to mertens"
        );
    }
    let clock = Instant::now();
    let untimed = a.stack.times.is_none() && a.stack.exposures.is_none();
    let images = match a.stack.load(&outputs) {
        Ok(stack) => stack.frames().iter().map(|f| f.image.clone()).collect(),
        // Fusion does not need times: frames without EXIF are fused in the order given.
        Err(_) if untimed && a.stack.align.is_none() => a.stack.load_untimed(&outputs)?,
        Err(e) => return Err(e),
    };
    let decode_ms = ms(clock);
    let bar = progress_bar(ctx, 2 * images.len() as u64, "fusing");
    let (fused, merge_ms, _) = a.repeat.run(|| {
        Ok(hdrkit_merge::fuse_mertens_images(
            &images,
            &hdrkit_merge::MertensParams::default(),
            &|d, _| bar.set_position(d),
        )?)
    })?;
    bar.finish_and_clear();
    if picture {
        let bytes = hdrkit_tonemap::encode_u8(&fused, hdrkit_tonemap::Encoding::Linear);
        let pic = hdrkit_core::CodeImage::from_u8(
            fused.width(),
            fused.height(),
            fused.channels(),
            bytes,
        )?;
        hdrkit_io::write_codes(&a.output, &pic)?;
    } else {
        hdrkit_io::write_radiance_with(
            &a.output,
            &fused,
            &hdrkit_io::WriteOptions { exr_half: a.half },
        )?;
    }
    say(format!(
        "fused {} exposures ({}x{}) with mertens into {}",
        images.len(),
        fused.width(),
        fused.height(),
        a.output.display()
    ));
    ctx.emit(json!({
        "command": "merge",
        "method": "mertens",
        "images": images.len(),
        "width": fused.width(),
        "height": fused.height(),
        "channels": fused.channels(),
        "output": a.output,
        "threads": rayon::current_num_threads(),
        "timing_ms": { "decode": decode_ms, "merge": merge_ms },
    }));
    Ok(())
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    if crate::cmd::merge_raw::inputs_are_raw(&a)? {
        return crate::cmd::merge_raw::run(ctx, &a);
    }
    a.raw.refuse_for_codes()?;
    hdrkit_io::WriteOptions { exr_half: a.half }.check(&a.output)?;
    let kind = match a.method {
        Method::Mertens => return run_mertens(ctx, &a),
        Method::Merge(k) => k,
    };
    if a.uncertainty.is_some() && kind != MergeKind::NoiseOptimal {
        anyhow::bail!("--uncertainty needs --method noise-optimal");
    }
    // Options of another method are refused, not ignored.
    let method = merge_method(&MergeOptions {
        method: kind,
        weight: a.calib.weight,
        shared_weight: a.shared_weight,
    })?;
    let outputs = Outputs::new()
        .with(&a.output, Format::Radiance)
        .with_opt(a.uncertainty.as_ref(), Format::Radiance)
        .with_opt(a.mask.as_ref(), Format::Png);
    // `--calibration cal.json` is the same as `--calibration-file cal.json`.
    let calibration_file = match (&a.calibration_file, &a.calib.calibration) {
        (Some(p), _) | (None, CalibrationArg::File(p)) => Some(p.clone()),
        _ => None,
    };
    let photometric = calibration_file
        .as_deref()
        .map(hdrkit_photometric::Calibration::read)
        .transpose()?;
    if let (Some(c), Some(p)) = (&photometric, &calibration_file) {
        if c.kind != hdrkit_photometric::calibration::Kind::Response {
            anyhow::bail!(
                "{}: a fitted calibration converts single frames; use `hdrkit photometric decode --calibration`",
                p.display()
            );
        }
    }
    let clock = Instant::now();
    let stack = a.stack.load(&outputs)?;
    let decode_ms = ms(clock);
    let clock = Instant::now();
    let photometric_response = match (&photometric, &a.response) {
        (Some(c), None) => c.response()?,
        _ => None,
    };
    if let (Some(r), Some(p)) = (&photometric_response, &calibration_file) {
        if r.bits() != stack.bits() {
            anyhow::bail!(
                "{}: the calibration's response is {}-bit, the images are {}-bit",
                p.display(),
                r.bits(),
                stack.bits()
            );
        }
    }
    let (response, calibration) = match (&a.response, photometric_response) {
        (Some(p), _) => (read_response_for(p, &stack, a.resample_response)?, None),
        (None, Some(r)) => (r.with_channels(stack.channels())?, None),
        (None, None) => {
            let method = match &a.calib.calibration {
                CalibrationArg::Method(m) => *m,
                // A calibration file without a response table: recover one as by default.
                CalibrationArg::File(_) => hdrkit_calibrate::MethodKind::Auto,
            };
            let (r, rep) = calibrate(&stack, &a.calib, method)?;
            (r, Some(rep))
        }
    };
    let (stack, response, calibration, exposures) = if a.estimate_exposures {
        let est = hdrkit_merge::estimate_exposures(
            &stack,
            &response,
            &hdrkit_merge::EstimateOptions::default(),
        )?;
        say_exposures(&est);
        let stack = stack.with_times(&est.estimated_s)?;
        // A response recovered from this stack was fitted to the recorded times: again.
        let (response, calibration) = match calibration {
            Some(_) => {
                let method = match &a.calib.calibration {
                    CalibrationArg::Method(m) => *m,
                    CalibrationArg::File(_) => hdrkit_calibrate::MethodKind::Auto,
                };
                let (r, rep) = calibrate(&stack, &a.calib, method)?;
                (r, Some(rep))
            }
            None => (response, None),
        };
        (stack, response, calibration, Some(est))
    } else {
        (stack, response, calibration, None)
    };
    let calibrate_ms = ms(clock);
    let ghosts = if a.deghost {
        let g =
            hdrkit_align::ghost_masks(&stack, &response, &hdrkit_align::DeghostParams::default())?;
        say(format!(
            "deghosting against {}: {} samples left out",
            stack.frames()[g.reference].name,
            g.rejected_pixels.iter().sum::<usize>()
        ));
        Some(g)
    } else {
        None
    };
    let masks = ghosts.as_ref().map(|g| g.masks.as_slice());
    let bar = progress_bar(ctx, stack.height() as u64, "merging");
    let (mut merged, merge_ms, _) = a.repeat.run(|| {
        Ok(hdrkit_merge::merge(
            &stack,
            &response,
            &method,
            masks,
            &|d, _| bar.set_position(d),
        )?)
    })?;
    let photometric_report = match &photometric {
        Some(c) => {
            let rep = c.apply_radiance(&mut merged.radiance)?;
            if let Some(v) = merged.variance.as_mut() {
                c.apply_variance(v)?;
            }
            if let Some(w) = rep.warning(c.luminance_range) {
                say(format!("warning: {w}"));
            }
            Some(
                serde_json::json!({ "scale": c.scale, "luminance_range": c.luminance_range, "report": rep }),
            )
        }
        None => None,
    };
    bar.finish_and_clear();
    let clock = Instant::now();
    hdrkit_io::write_radiance_with(
        &a.output,
        &merged.radiance,
        &hdrkit_io::WriteOptions { exr_half: a.half },
    )?;
    let write_ms = ms(clock);
    if let (Some(path), Some(map)) = (&a.uncertainty, merged.uncertainty(a.uncertainty_kind)) {
        hdrkit_io::write_radiance(path, &map)?;
        say(format!("wrote {}", path.display()));
    }
    if let Some(path) = &a.mask {
        let mask = hdrkit_merge::clipping_mask(&stack, &response)?;
        hdrkit_io::write_png8(path, mask.width(), mask.height(), 1, mask.data())?;
        say(format!("wrote {}", path.display()));
    }
    let rep = &merged.report;
    say(format!(
        "merged {} exposures ({}x{}) with {} into {}; {} pixels clipped high and {} black in every exposure",
        stack.len(),
        stack.width(),
        stack.height(),
        a.method.name(),
        a.output.display(),
        rep.clipped_high,
        rep.clipped_low
    ));
    ctx.emit(with_report(json!({
        "command": "merge",
        "method": a.method.name(),
        "images": stack.len(),
        "width": stack.width(),
        "height": stack.height(),
        "channels": stack.channels(),
        "output": a.output,
        "uncertainty": a.uncertainty,
        "mask": a.mask,
        "weight": a.calib.weight.map(|w| w.name()),
        "noise_model": merged.noise_model,
        "deghost": ghosts.as_ref().map(|g| json!({ "reference": g.reference, "rejected_pixels": g.rejected_pixels })),
        "calibration": calibration,
        "exposures": exposures,
        "photometric": photometric_report,
        "threads": rayon::current_num_threads(),
        "timing_ms": { "decode": decode_ms, "calibrate": calibrate_ms, "merge": merge_ms, "write": write_ms },
    }), rep));
    Ok(())
}
