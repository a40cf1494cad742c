//! `hdrkit demo`: the whole pipeline on a real exposure stack embedded in the binary.

use crate::cmd::calibrate::{calibrate, write_plot, CalibArgs};
use crate::common::{progress_bar, say, Ctx, Format, Outputs};
use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_tonemap::{encode_u8, reinhard_global, Encoding, ReinhardParams};
use serde_json::json;
use std::path::PathBuf;

/// Six exposures of Debevec's Memorial Church (OpenCV's test stack, every third frame; see
/// crates/cli/assets/memorial/SOURCE.md), with their times in seconds.
const SAMPLE: [(&str, &[u8], f64); 6] = [
    (
        "memorial00.png",
        include_bytes!("../../assets/memorial/memorial00.png"),
        32.0,
    ),
    (
        "memorial03.png",
        include_bytes!("../../assets/memorial/memorial03.png"),
        4.0,
    ),
    (
        "memorial06.png",
        include_bytes!("../../assets/memorial/memorial06.png"),
        0.5,
    ),
    (
        "memorial09.png",
        include_bytes!("../../assets/memorial/memorial09.png"),
        1.0 / 16.0,
    ),
    (
        "memorial12.png",
        include_bytes!("../../assets/memorial/memorial12.png"),
        1.0 / 128.0,
    ),
    (
        "memorial15.png",
        include_bytes!("../../assets/memorial/memorial15.png"),
        1.0 / 1024.0,
    ),
];

/// Run the whole pipeline on a real exposure stack embedded in hdrkit.
///
/// Calibrates the response (Debevec-Malik), merges to a radiance map (noise-optimal), tone maps it (Reinhard
/// 2002) and plots the response, on six exposures of Debevec's Memorial Church. Writes the inputs,
/// response.csv, response.png, memorial.exr, memorial.hdr and memorial.png into --out and prints
/// where they are.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Output folder (created if needed).
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    Outputs::new().with(&a.out, Format::Folder).check(&[])?;
    let input = a.out.join("input");
    hdrkit_io::create_output_dir(&input)?;
    let mut list = Vec::new();
    for (name, bytes, t) in SAMPLE {
        let p = input.join(name);
        hdrkit_io::write_atomic_bytes(&p, bytes)?;
        list.push((p, t));
    }
    let stack = hdrkit_io::load_stack(&list)?;
    say(format!(
        "demo: {} exposures of Memorial Church, {}x{}, 32 s .. 1/1024 s",
        stack.len(),
        stack.width(),
        stack.height()
    ));
    let calib = CalibArgs::default();
    let (response, _) = calibrate(&stack, &calib, calib.method()?)?;
    let out = |n: &str| a.out.join(n);
    hdrkit_io::write_response(&out("response.csv"), &response)?;
    write_plot(&out("response.png"), &response, None)?;
    let bar = progress_bar(ctx, stack.height() as u64, "merging");
    let merged = hdrkit_merge::merge(
        &stack,
        &response,
        &hdrkit_merge::MergeMethod::default(),
        None,
        &|d, _| bar.set_position(d),
    )?;
    let (radiance, rep) = (merged.radiance, merged.report);
    bar.finish_and_clear();
    hdrkit_io::write_radiance(&out("memorial.exr"), &radiance)?;
    hdrkit_io::write_radiance(&out("memorial.hdr"), &radiance)?;
    let (mapped, tm) = reinhard_global(&radiance, &ReinhardParams::default());
    let png = encode_u8(&mapped, Encoding::Srgb);
    hdrkit_io::write_png8(
        &out("memorial.png"),
        mapped.width(),
        mapped.height(),
        mapped.channels(),
        &png,
    )?;
    let lum = radiance.luminance();
    let dr = hdrkit_core::stats::dynamic_range(&lum, 1.0, 99.0).map(|r| r.2);
    for n in [
        "response.csv",
        "response.png",
        "memorial.exr",
        "memorial.hdr",
        "memorial.png",
    ] {
        say(format!("  wrote {}", out(n).display()));
    }
    say(format!(
        "radiance map: robust dynamic range {:.1} stops; {} pixels clipped in every exposure",
        dr.unwrap_or(0.0),
        rep.clipped_high + rep.clipped_low
    ));
    ctx.emit(json!({
        "command": "demo",
        "out": a.out,
        "inputs": list.iter().map(|(p, t)| json!({ "file": p, "seconds": t })).collect::<Vec<_>>(),
        "response": out("response.csv"),
        "plot": out("response.png"),
        "radiance": [out("memorial.exr"), out("memorial.hdr")],
        "tonemapped": out("memorial.png"),
        "dynamic_range_stops": dr,
        "log_average": tm.log_average,
    }));
    Ok(())
}
