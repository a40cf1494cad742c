//! `hdrkit reexpose`: what a camera would record of a radiance map at another exposure time.

use crate::common::{read_radiance, say, Ctx, Format, Outputs};
use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_evaluate::{compare_codes, reexpose, WellExposed};
use serde_json::json;
use std::path::PathBuf;

/// Re-expose a radiance map: codes = f(E·t) through a response, with the clipping that implies.
///
/// With --compare, the prediction is scored against a real photo taken at that time (PSNR and
/// mean absolute code error over its well-exposed values, 5..95 % of the code range).
///
/// Example: hdrkit reexpose scene.exr --response response.csv --time 1/60 -o predicted.png --compare real.png
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Radiance map (.hdr, .exr, .pfm, float .tif).
    #[arg(value_name = "MAP")]
    pub map: PathBuf,
    /// Inverse response CSV the codes go through.
    #[arg(long, value_name = "CSV")]
    pub response: PathBuf,
    /// Exposure time in seconds (fractions allowed).
    #[arg(long, value_name = "SECONDS")]
    pub time: String,
    /// Output image (.png or .tif; 16-bit for responses deeper than 8 bits).
    #[arg(short, long, value_name = "out.png")]
    pub output: Option<PathBuf>,
    /// A real image to score the prediction against.
    #[arg(long, value_name = "IMAGE")]
    pub compare: Option<PathBuf>,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let time = hdrkit_io::parse_times(&a.time)?;
    let [time] = time[..] else {
        anyhow::bail!("--time takes one exposure time, got '{}'", a.time)
    };
    let mut inputs = vec![a.map.clone(), a.response.clone()];
    inputs.extend(a.compare.clone());
    Outputs::new()
        .with_opt(a.output.as_ref(), Format::Codes)
        .check(&inputs)?;
    let map = read_radiance(&a.map, false)?;
    let response = hdrkit_io::read_response(&a.response)?;
    let codes = reexpose(&map, &response, time)?;
    let score = match &a.compare {
        Some(p) => {
            let real = hdrkit_io::read_codes(p)?;
            let predicted = reexpose(&map, &response.resample(real.bits())?, time)?;
            let s = compare_codes(&predicted, &real, WellExposed::default())
                .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
            say(format!(
                "against {}: PSNR {:.2} dB, mean |error| {:.3} codes over {} values",
                p.display(),
                s.psnr_db,
                s.mean_abs_code_error,
                s.values
            ));
            Some(
                json!({ "image": p, "psnr_db": s.psnr_db, "mean_abs_code_error": s.mean_abs_code_error, "values": s.values }),
            )
        }
        None => None,
    };
    // Written last: a failed comparison leaves no output.
    if let Some(out) = &a.output {
        hdrkit_io::write_codes(out, &codes)?;
        say(format!("wrote {}", out.display()));
    }
    ctx.emit(json!({ "command": "reexpose", "map": a.map, "time": time, "output": a.output, "compare": score }));
    Ok(())
}
