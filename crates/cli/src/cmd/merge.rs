//! `hdrkit merge`: an exposure stack to one radiance map.

use crate::cmd::calibrate::{calibrate, report_json, CalibArgs};
use crate::common::{progress_bar, say, Ctx, StackArgs};
use anyhow::{bail, Result};
use clap::{Args as ClapArgs, ValueEnum};
use hdrkit_core::Weight;
use hdrkit_merge::{merge_debevec, MergeParams};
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
/// exposure's estimate (an upper or lower bound) and are counted in the report.
///
/// Example: hdrkit merge --response response.csv --times 1/30,1/8,1/2,2 a.jpg b.jpg c.jpg d.jpg -o out.exr
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Merge method.
    #[arg(long, value_enum, default_value_t = Method::Debevec)]
    pub method: Method,
    /// Inverse response CSV (hdrkit's `code,r,g,b` or OpenCV's headerless B,G,R table).
    #[arg(long, value_name = "CSV")]
    pub response: Option<PathBuf>,
    /// Share one weight per pixel, averaged over channels (as OpenCV's MergeDebevec).
    #[arg(long)]
    pub shared_weight: bool,
    /// Benchmarking: run the merge this many times and report the median time in --json
    /// (`timing_ms.merge`), as a peer's in-process timing would (decoding excluded).
    #[arg(long, default_value_t = 1, value_name = "N", hide_short_help = true)]
    pub repeat: usize,
    /// Write OpenEXR as 16-bit half floats instead of 32-bit floats.
    #[arg(long)]
    pub half: bool,
    #[command(flatten)]
    pub calib: CalibArgs,
    #[command(flatten)]
    pub stack: StackArgs,
    /// Output radiance map; the format follows the extension.
    #[arg(short, long, value_name = "out.{hdr,exr,pfm,tiff}")]
    pub output: PathBuf,
}

/// Merge methods.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Method {
    /// Debevec & Malik 1997: weighted average of ln f⁻¹(z) − ln t.
    Debevec,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    hdrkit_io::check_radiance_output(&a.output)?;
    let clock = Instant::now();
    let stack = a.stack.load(&a.output)?;
    let decode_ms = ms(clock);
    let clock = Instant::now();
    let (response, calibration) = match &a.response {
        Some(p) => (hdrkit_io::read_response(p)?, None),
        None => {
            let (r, rep) = calibrate(&stack, &a.calib)?;
            (r, Some(rep))
        }
    };
    let calibrate_ms = ms(clock);
    let Some(weight) = Weight::parse(&a.calib.weight) else {
        bail!("unknown weight '{}'", a.calib.weight)
    };
    let params = MergeParams {
        weight,
        shared_weight: a.shared_weight,
    };
    let bar = progress_bar(ctx, stack.height() as u64, "merging");
    let mut runs = Vec::new();
    let mut result = None;
    for _ in 0..a.repeat.max(1) {
        let clock = Instant::now();
        result = Some(merge_debevec(&stack, &response, &params, &|d, _| {
            bar.set_position(d)
        })?);
        runs.push(ms(clock));
    }
    let (radiance, rep) = result.expect("at least one run");
    runs.sort_by(f64::total_cmp);
    let merge_ms = runs[runs.len() / 2];
    bar.finish_and_clear();
    let clock = Instant::now();
    hdrkit_io::write_radiance_with(
        &a.output,
        &radiance,
        &hdrkit_io::WriteOptions { exr_half: a.half },
    )?;
    let write_ms = ms(clock);
    say(format!(
        "merged {} exposures ({}x{}) into {}; {} pixels clipped high and {} black in every exposure",
        stack.len(),
        stack.width(),
        stack.height(),
        a.output.display(),
        rep.clipped_high,
        rep.clipped_low
    ));
    ctx.emit(json!({
        "command": "merge",
        "method": "debevec",
        "images": stack.len(),
        "width": stack.width(),
        "height": stack.height(),
        "channels": stack.channels(),
        "output": a.output,
        "weight": weight.name(),
        "pixels": rep.pixels,
        "clipped_high": rep.clipped_high,
        "clipped_low": rep.clipped_low,
        "calibration": calibration.as_ref().map(report_json),
        "threads": rayon::current_num_threads(),
        "timing_ms": { "decode": decode_ms, "calibrate": calibrate_ms, "merge": merge_ms, "write": write_ms },
    }));
    Ok(())
}
