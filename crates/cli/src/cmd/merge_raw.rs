//! `hdrkit merge` on camera RAW files: the noise-optimal merge on the sensor's CFA, then
//! demosaicing, white balance and the colour matrix (hdrkit-raw). Chosen when the inputs are RAW.

use crate::cmd::merge::Args;
use crate::common::{extension, progress_bar, say, with_report, Ctx, Format, Outputs};
use anyhow::{bail, Result};
use hdrkit_raw::dng::{write_dng, DngData, DngImage};
use hdrkit_raw::{develop_bracket, DevelopOptions, Order, RawFrame, RawMergeOptions};
use rayon::prelude::*;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// The RAW options of `merge` (flattened into its arguments).
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "Camera RAW inputs (CR2, CR3, NEF, ARW, DNG, ...)")]
pub struct RawArgs {
    /// Demosaicing method: hamilton-adams (edge-directed, the default) or bilinear.
    #[arg(long, value_parser = crate::common::kinds::<hdrkit_raw::demosaic::Demosaic>(hdrkit_raw::demosaic::Demosaic::NAMES))]
    pub demosaic: Option<hdrkit_raw::demosaic::Demosaic>,
    /// Output colour space: srgb-linear (Rec. 709 primaries, D65; the default), xyz (CIE XYZ,
    /// D65) or camera (the sensor's channels, white-balanced).
    #[arg(long, value_parser = crate::common::kinds::<hdrkit_raw::colour::ColourSpace>(hdrkit_raw::colour::ColourSpace::NAMES))]
    pub colour_space: Option<hdrkit_raw::colour::ColourSpace>,
    /// Merge the CFA and then demosaic (merge-first, the default), or demosaic every frame and
    /// merge the colour images (demosaic-first). Both give the same scale.
    #[arg(long, value_parser = crate::common::kinds::<Order>(Order::NAMES))]
    pub raw_order: Option<Order>,
    /// A frame counts at a site only where the estimate predicts it below this fraction of the
    /// frame's clip level (default 0.98).
    #[arg(long, value_name = "FRACTION")]
    pub saturation: Option<f64>,
    /// Take each file's stated white level as its clip point (by default a lower clip point is
    /// detected where a frame's codes pile up below it).
    #[arg(long)]
    pub no_clip_detection: bool,
}

impl RawArgs {
    /// Whether any RAW-only option was given.
    fn any(&self) -> bool {
        self.demosaic.is_some()
            || self.colour_space.is_some()
            || self.raw_order.is_some()
            || self.saturation.is_some()
            || self.no_clip_detection
    }

    /// Refuses the RAW-only options for inputs that are not RAW.
    pub fn refuse_for_codes(&self) -> Result<()> {
        if self.any() {
            bail!(
                "--demosaic, --colour-space, --raw-order, --saturation and --no-clip-detection \
                 apply to camera RAW inputs only"
            );
        }
        Ok(())
    }
}

/// Whether the inputs are camera RAW files: all of them (by extension), or none; a mix is an
/// error.
pub fn inputs_are_raw(a: &Args) -> Result<bool> {
    let raw: Vec<bool> = a
        .stack
        .images
        .iter()
        .map(|p| hdrkit_raw::is_camera_raw(p))
        .collect();
    match (raw.iter().any(|&r| r), raw.iter().all(|&r| r)) {
        (false, _) => Ok(false),
        (true, true) => Ok(true),
        (true, false) => {
            let (r, c) = (
                a.stack.images[raw.iter().position(|&r| r).unwrap_or(0)].display(),
                a.stack.images[raw.iter().position(|&r| !r).unwrap_or(0)].display(),
            );
            bail!("{r} is a camera RAW file and {c} is not: a bracket is all RAW or all images")
        }
    }
}

/// The options of other inputs, refused here rather than ignored.
fn refuse_code_options(a: &Args) -> Result<()> {
    let mut given: Vec<&str> = Vec::new();
    let c = &a.calib;
    if a.method.name() != "noise-optimal" {
        given.push("--method");
    }
    for (set, name) in [
        (a.response.is_some(), "--response"),
        (a.resample_response, "--resample-response"),
        (a.shared_weight, "--shared-weight"),
        (a.deghost, "--deghost"),
        (a.mask.is_some(), "--mask"),
        (a.calibration_file.is_some(), "--calibration-file"),
        (
            !matches!(
                c.calibration,
                crate::cmd::calibrate::CalibrationArg::Method(hdrkit_calibrate::MethodKind::Auto)
            ),
            "--calibration",
        ),
        (c.samples.is_some(), "--samples"),
        (c.lambda.is_some(), "--lambda"),
        (c.sampling.is_some(), "--sampling"),
        (c.patch_radius.is_some(), "--patch-radius"),
        (c.percentile_step.is_some(), "--percentile-step"),
        (c.quantiles.is_some(), "--quantiles"),
        (c.exclude_fill.is_some(), "--exclude-fill"),
        (c.seed.is_some(), "--seed"),
        (c.weight.is_some(), "--weight"),
        (
            c.max_order.is_some() || c.order.is_some(),
            "--order/--max-order",
        ),
        (
            c.refine_ratios || c.max_iter.is_some() || c.opencv_robertson,
            "Robertson's options",
        ),
        (a.stack.bits.is_some(), "--bits"),
        (a.stack.align.is_some(), "--align"),
    ] {
        if set {
            given.push(name);
        }
    }
    if !given.is_empty() {
        bail!(
            "{} {} not apply to camera RAW inputs: the sensor is linear (no response to recover) \
             and they are merged noise-optimally on the CFA",
            given.join(", "),
            if given.len() == 1 { "does" } else { "do" }
        );
    }
    Ok(())
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Merges camera RAW files into a radiance map (or a floating-point DNG of the merged CFA).
pub fn run(ctx: &Ctx, a: &Args) -> Result<()> {
    refuse_code_options(a)?;
    let r = &a.raw;
    let dng = extension(&a.output) == "dng";
    let order = r.raw_order.unwrap_or_default();
    if dng && order != Order::MergeFirst {
        bail!("a DNG output holds the merged CFA: it needs --raw-order merge-first");
    }
    if dng && (r.demosaic.is_some() || r.colour_space.is_some()) {
        bail!("--demosaic and --colour-space do not apply to a DNG output (it holds the CFA)");
    }
    if dng && a.half {
        bail!("--half applies to OpenEXR outputs, not DNG");
    }
    let outputs = Outputs::new()
        .with(&a.output, if dng { Format::Any } else { Format::Radiance })
        .with_opt(a.uncertainty.as_ref(), Format::Radiance);
    if a.stack.images.is_empty() {
        bail!("no images given");
    }
    // --times or --exposures override the files' own exposure times.
    let given_times = if a.stack.times.is_some() || a.stack.exposures.is_some() {
        let list = hdrkit_io::resolve_times(
            &a.stack.images,
            a.stack.times.as_deref(),
            a.stack.exposures.as_deref(),
        )?;
        Some(list)
    } else {
        None
    };
    let paths: Vec<PathBuf> = match &given_times {
        Some(list) => list.iter().map(|(p, _)| p.clone()).collect(),
        None => a.stack.images.clone(),
    };
    let inputs: Vec<PathBuf> = paths
        .iter()
        .cloned()
        .chain(a.stack.exposures.clone())
        .collect();
    outputs.check(&inputs)?;
    let clock = Instant::now();
    let mut frames: Vec<RawFrame> = paths
        .par_iter() // translation-only: allow (one decode per file, in parallel)
        .map(|p| hdrkit_raw::read_raw_file(p))
        .collect::<hdrkit_raw::Result<_>>()?;
    for (i, (f, p)) in frames.iter_mut().zip(&paths).enumerate() {
        if let Some(list) = &given_times {
            f.info.exposure_time_s = Some(list[i].1);
        } else if f.info.exposure_time_s.is_none() {
            bail!(
                "{}: the file gives no exposure time; pass --times or --exposures",
                p.display()
            );
        }
    }
    let exposures = if a.estimate_exposures {
        let est = hdrkit_raw::merge::estimate_exposures(
            &frames,
            &hdrkit_merge::EstimateOptions::default(),
        )?;
        crate::cmd::merge::say_exposures(&est);
        hdrkit_raw::merge::with_exposures(&mut frames, &est);
        Some(est)
    } else {
        None
    };
    let decode_ms = ms(clock);
    let merge_opts = RawMergeOptions {
        saturation: r
            .saturation
            .unwrap_or(RawMergeOptions::default().saturation),
        detect_clip: !r.no_clip_detection,
        ..RawMergeOptions::default()
    };
    let develop = DevelopOptions {
        demosaic: r.demosaic.unwrap_or_default(),
        space: r.colour_space.unwrap_or_default(),
        order,
    };
    let bar = progress_bar(ctx, merge_opts.passes as u64 + 2, "merging RAW");
    let clock = Instant::now();
    let developed = if dng {
        None
    } else {
        Some(develop_bracket(&frames, &merge_opts, &develop, &|d, _| {
            bar.set_position(d)
        })?)
    };
    let merged_cfa = match &developed {
        Some(d) => d.cfa.clone(),
        None => Some(hdrkit_raw::merge_raw(&frames, &merge_opts, &|d, _| {
            bar.set_position(d)
        })?),
    };
    bar.finish_and_clear();
    let merge_ms = ms(clock);
    let clock = Instant::now();
    let first = &frames[0];
    let report = match (&developed, &merged_cfa) {
        (Some(d), _) => d.report.clone(),
        (None, Some(m)) => m.report.clone(),
        (None, None) => unreachable!("a DNG output merges the CFA"),
    };
    let mut dng_white = None;
    if dng {
        let m = merged_cfa.as_ref().expect("merged CFA");
        // The radiance as it is, with a whole white level at or above the largest value: both
        // LibRaw and rawler read a float sample as (v − black)/(white − black).
        let peak = m.radiance.iter().fold(0f32, |a, &v| a.max(v));
        let white = peak.ceil().max(1.0);
        dng_white = Some(white);
        write_dng(
            &a.output,
            &DngImage {
                width: m.width,
                height: m.height,
                data: DngData::F32(&m.radiance),
                cfa: m.cfa,
                black: [0.0; 4],
                white,
                info: &m.info,
            },
        )?;
        if let Some(path) = &a.uncertainty {
            write_uncertainty(path, &m.uncertainty(a.uncertainty_kind)?)?;
        }
    } else {
        let d = developed.as_ref().expect("developed");
        hdrkit_io::write_radiance_with(
            &a.output,
            &d.radiance,
            &hdrkit_io::WriteOptions { exr_half: a.half },
        )?;
        if let Some(path) = &a.uncertainty {
            write_uncertainty(path, &d.uncertainty(a.uncertainty_kind))?;
        }
    }
    let write_ms = ms(clock);
    say(format!(
        "merged {} RAW frames of a {} ({}x{}, {}) {} into {}; {} values clipped in every frame",
        frames.len(),
        first.info.camera(),
        first.width,
        first.height,
        first.cfa.name(),
        if dng {
            "on the CFA".to_string()
        } else {
            format!(
                "{}, {} demosaicing, {}",
                order.name(),
                develop.demosaic.name(),
                develop.space.name()
            )
        },
        a.output.display(),
        report.saturated_everywhere
    ));
    ctx.emit(with_report(
        json!({
            "command": "merge",
            "input": "raw",
            "method": "noise-optimal",
            "images": frames.len(),
            "inputs": paths,
            "camera": first.info.camera(),
            "bayer": first.cfa,
            "black_level": first.black,
            "white_level": first.white,
            "width": first.width,
            "height": first.height,
            "channels": if dng { 1 } else { 3 },
            "output": a.output,
            "uncertainty": a.uncertainty,
            "order": order,
            "demosaic": (!dng).then_some(develop.demosaic),
            "colour": developed.as_ref().map(|d| &d.transform),
            "dng_white_level": dng_white,
            "exposures": exposures,
            "threads": rayon::current_num_threads(),
            "timing_ms": { "decode": decode_ms, "merge": merge_ms, "write": write_ms },
        }),
        &report,
    ));
    Ok(())
}

/// Writes the uncertainty map.
fn write_uncertainty(path: &std::path::Path, map: &hdrkit_core::Radiance) -> Result<()> {
    hdrkit_io::write_radiance(path, map)?;
    say(format!("wrote {}", path.display()));
    Ok(())
}
