//! `hdrkit tonemap`: a radiance map to an 8-bit picture.

use crate::common::{check_output_not_input, read_radiance, say, Ctx};
use anyhow::Result;
use clap::{Args as ClapArgs, ValueEnum};
use hdrkit_tonemap::{encode_u8, gamma_minmax, reinhard_global, Encoding, ReinhardParams};
use serde_json::json;
use std::path::PathBuf;

/// Tone map a radiance map (.hdr, .exr, .pfm, float .tif) to an 8-bit PNG or TIFF.
///
/// reinhard: Reinhard et al. 2002 photographic operator, global version: the log-average
/// luminance is mapped to --key, the --white luminance (default: the maximum) to display white;
/// output sRGB-encoded. gamma: min-max normalisation then x^(1/γ) (OpenCV's plain Tonemap).
///
/// Example: hdrkit tonemap --operator reinhard --key 0.18 scene.exr -o scene.png
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Operator.
    #[arg(long, value_enum, default_value_t = Operator::Reinhard)]
    pub operator: Operator,
    /// Reinhard key a (0.09 low-key, 0.18 normal, 0.36 / 0.72 high-key).
    #[arg(long, default_value_t = 0.18)]
    pub key: f32,
    /// Reinhard white point in scaled luminance (default: the image maximum).
    #[arg(long)]
    pub white: Option<f32>,
    /// Display gamma; for reinhard, replaces the sRGB encoding by x^(1/γ).
    #[arg(long)]
    pub gamma: Option<f32>,
    /// Treat NaN/Inf input values as 0 instead of failing.
    #[arg(long)]
    pub allow_non_finite: bool,
    /// Input radiance map.
    #[arg(value_name = "IN")]
    pub input: PathBuf,
    /// Output picture (.png, .tif or .tiff).
    #[arg(short, long, value_name = "out.png")]
    pub output: PathBuf,
}

/// Tone-mapping operators.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Operator {
    /// Reinhard et al. 2002, global photographic operator.
    Reinhard,
    /// Min-max normalisation and a power gamma (OpenCV's Tonemap).
    Gamma,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    check_output_not_input(&a.output, std::slice::from_ref(&a.input))?;
    if a.key.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        anyhow::bail!("--key must be positive, got {}", a.key);
    }
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if !matches!(ext.as_str(), "png" | "tif" | "tiff") {
        anyhow::bail!(
            "{}: unsupported picture format {ext:?} (use .png, .tif or .tiff)",
            a.output.display()
        );
    }
    let img = read_radiance(&a.input, a.allow_non_finite)?;
    let (mapped, enc, extra) = match a.operator {
        Operator::Reinhard => {
            let (m, rep) = reinhard_global(
                &img,
                &ReinhardParams {
                    key: a.key,
                    white: a.white,
                    ..Default::default()
                },
            );
            let enc = a.gamma.map(Encoding::Gamma).unwrap_or(Encoding::Srgb);
            (
                m,
                enc,
                json!({ "log_average": rep.log_average, "white": rep.white, "key": a.key }),
            )
        }
        Operator::Gamma => {
            let g = a.gamma.unwrap_or(2.2);
            (
                gamma_minmax(&img, g),
                Encoding::Linear,
                json!({ "gamma": g }),
            )
        }
    };
    let bytes = encode_u8(&mapped, enc);
    let picture =
        hdrkit_core::CodeImage::from_u8(mapped.width(), mapped.height(), mapped.channels(), bytes)?;
    hdrkit_io::write_codes(&a.output, &picture)?;
    say(format!("wrote {}", a.output.display()));
    ctx.emit(json!({
        "command": "tonemap",
        "operator": format!("{:?}", a.operator).to_lowercase(),
        "input": a.input,
        "output": a.output,
        "width": mapped.width(),
        "height": mapped.height(),
        "parameters": extra,
    }));
    Ok(())
}
