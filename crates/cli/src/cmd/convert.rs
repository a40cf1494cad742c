//! `hdrkit convert`: a radiance map from one format to another.

use crate::common::{read_radiance, say, Ctx, Format, Outputs};
use anyhow::Result;
use clap::Args as ClapArgs;
use serde_json::json;
use std::path::PathBuf;

/// Convert a radiance map between .hdr, .exr, .pfm and float .tif (formats follow the extensions).
///
/// Example: hdrkit convert memorial.hdr memorial.exr --half
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Input radiance map.
    #[arg(value_name = "IN")]
    pub input: PathBuf,
    /// Output radiance map.
    #[arg(value_name = "OUT")]
    pub output: PathBuf,
    /// Write OpenEXR as 16-bit half floats.
    #[arg(long)]
    pub half: bool,
    /// Keep NaN/Inf values (they are an error otherwise; .hdr cannot store them).
    #[arg(long)]
    pub allow_non_finite: bool,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    Outputs::new()
        .with(&a.output, Format::Radiance)
        .check(std::slice::from_ref(&a.input))?;
    hdrkit_io::WriteOptions { exr_half: a.half }.check(&a.output)?;
    let img = if a.allow_non_finite {
        hdrkit_io::read_radiance(&a.input)?
    } else {
        read_radiance(&a.input, false)?
    };
    hdrkit_io::write_radiance_with(
        &a.output,
        &img,
        &hdrkit_io::WriteOptions { exr_half: a.half },
    )?;
    say(format!("wrote {}", a.output.display()));
    ctx.emit(json!({ "command": "convert", "input": a.input, "output": a.output, "width": img.width(), "height": img.height(), "channels": img.channels() }));
    Ok(())
}
