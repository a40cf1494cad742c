//! `hdrkit tonemap`: a radiance map to an 8- or 16-bit picture.

use crate::common::{kinds, read_radiance, say, with_report, Ctx, Format, Outputs, RepeatArgs};
use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_tonemap as tm;
use hdrkit_tonemap::{Encoding, Operator, OperatorKind, Report, ToneOptions};
use serde_json::{json, Value};
use std::path::PathBuf;

/// Tone map a radiance map (.hdr, .exr, .pfm, float .tif) to a PNG or TIFF picture
///
/// Operators (each with its paper's defaults):
///   reinhard        Reinhard et al. 2002, global: log-average -> --key, --white -> display white
///   reinhard-local  the same with dodging and burning (--phi 8, --epsilon 0.05, 8 scales)
///   devlin          Reinhard & Devlin 2005 photoreceptor model (OpenCV's "TonemapReinhard")
///   drago           Drago et al. 2003 adaptive logarithm (--bias 0.85), with its Rec.709-like gamma
///   mantiuk         Mantiuk et al. 2006 contrast domain (--contrast 0.3, or --equalize)
///   retina          the stereo seed's retina model (two Naka-Rushton stages) + gamma and
///                   luminance-histogram stretch (--gamma 0.7, --clip-low 0.001, --clip-high 0.999)
///   clahe           CLAHE on log-luminance (--clip-limit 40, --tiles 8x8, as OpenCV's createCLAHE)
///   exposure        plain exposure: x 2^--ev (or --auto-exposure: log-average to 18% grey)
///   gamma           min-max normalisation then x^(1/γ) (OpenCV's plain Tonemap)
///
/// Output is sRGB-encoded unless --gamma G (a power law) is given; retina, drago and gamma bring
/// their own curves. --opencv makes devlin and drago normalise as OpenCV does (for comparisons).
///
/// Examples:
///   hdrkit tonemap --operator reinhard-local scene.exr -o scene.png
///   hdrkit tonemap --operator retina --gamma 0.7 scene.hdr -o scene.png
///   hdrkit tonemap --operator mantiuk --equalize --depth 16 scene.hdr -o scene.tif
#[derive(ClapArgs, Debug)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// Operator (default reinhard).
    #[arg(long, value_parser = kinds::<OperatorKind>(OperatorKind::NAMES))]
    pub operator: Option<OperatorKind>,
    /// Reinhard key a (0.09 low-key, 0.18 normal and the default, 0.36 / 0.72 high-key).
    #[arg(long)]
    pub key: Option<f32>,
    /// Reinhard: choose the key from the image (Reinhard JGT 2002).
    #[arg(long)]
    pub auto_key: bool,
    /// Reinhard white point in scaled luminance (global default: the image maximum; local: none).
    #[arg(long)]
    pub white: Option<f32>,
    /// Reinhard: choose the white point from the image's dynamic range (Reinhard JGT 2002).
    #[arg(long)]
    pub auto_white: bool,
    #[arg(long, help = format!("Reinhard local: sharpening φ [default: {}]",
        tm::ReinhardLocalParams::default().phi))]
    pub phi: Option<f32>,
    #[arg(long, help = format!("Reinhard local: scale-selection threshold ε [default: {}]",
        tm::ReinhardLocalParams::default().epsilon))]
    pub epsilon: Option<f32>,
    #[arg(long, allow_hyphen_values = true, help = format!(
        "Devlin: intensity f = e^-intensity (-8..8) [default: {}]",
        tm::DevlinParams::default().intensity))]
    pub intensity: Option<f32>,
    /// Devlin: light adaptation (0 global .. 1 per pixel, the default).
    #[arg(long)]
    pub light_adapt: Option<f32>,
    /// Devlin: chromatic adaptation (0 luminance, the default .. 1 per channel).
    #[arg(long)]
    pub color_adapt: Option<f32>,
    #[arg(long, help = format!("Drago: bias b (0.7..0.9) [default: {}]",
        tm::DragoParams::default().bias))]
    pub bias: Option<f32>,
    /// Mantiuk: contrast-mapping factor, default 0.3 (devlin: contrast m; default from the
    /// image's key).
    #[arg(long)]
    pub contrast: Option<f32>,
    /// Mantiuk: contrast equalisation instead of mapping (factor --contrast, default 1).
    #[arg(long)]
    pub equalize: bool,
    /// Colour saturation s in C = (C/L)^s · L' (drago, mantiuk, retina, clahe; default: the
    /// operator's, mantiuk 0.8, retina 1/2.2 for its display-encoded output, others 1).
    #[arg(long)]
    pub saturation: Option<f32>,
    #[arg(long, help = format!(
        "Retina: lower luminance quantile clipped before the stretch [default: {}]",
        tm::RetinaParams::default().t_low))]
    pub clip_low: Option<f64>,
    #[arg(long, help = format!(
        "Retina: upper luminance quantile clipped before the stretch [default: {}]",
        tm::RetinaParams::default().t_high))]
    pub clip_high: Option<f64>,
    #[arg(long, help = format!(
        "CLAHE clip limit (OpenCV's clipLimit; 0 disables clipping) [default: {}]",
        tm::ClaheParams::default().clip_limit))]
    pub clip_limit: Option<f64>,
    #[arg(long, value_parser = parse_tiles, help = {
        let (c, r) = tm::ClaheParams::default().tiles;
        format!("CLAHE tile grid, columns x rows [default: {c}x{r}]")
    })]
    pub tiles: Option<(usize, usize)>,
    #[arg(long, allow_hyphen_values = true, help = format!(
        "Exposure in stops (operator exposure) [default: {}]",
        tm::ExposureParams::default().ev))]
    pub ev: Option<f32>,
    /// Exposure: meter the log-average luminance to 18% grey before --ev.
    #[arg(long)]
    pub auto_exposure: bool,
    /// Display gamma: replaces the sRGB encoding by x^(1/γ) (gamma operator: default 2.2;
    /// retina: the post-processing gamma, default 0.7).
    #[arg(long)]
    pub gamma: Option<f32>,
    /// devlin/drago: OpenCV's normalisation (min-max over all channels) instead of the paper's.
    #[arg(long)]
    pub opencv: bool,
    /// Bits per sample of the picture (16: PNG or TIFF).
    #[arg(long, default_value_t = tm::DEFAULT_DEPTH, value_parser = parse_depth)]
    pub depth: u8,
    #[command(flatten)]
    pub repeat: RepeatArgs,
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

impl Args {
    /// The library's options, as given.
    fn options(&self) -> ToneOptions {
        ToneOptions {
            key: self.key,
            auto_key: self.auto_key,
            white: self.white,
            auto_white: self.auto_white,
            phi: self.phi,
            epsilon: self.epsilon,
            intensity: self.intensity,
            light_adapt: self.light_adapt,
            color_adapt: self.color_adapt,
            contrast: self.contrast,
            equalize: self.equalize,
            bias: self.bias,
            saturation: self.saturation,
            clip_low: self.clip_low,
            clip_high: self.clip_high,
            clip_limit: self.clip_limit,
            tiles: self.tiles,
            ev: self.ev,
            auto_exposure: self.auto_exposure,
            opencv: self.opencv,
            gamma: self.gamma,
        }
    }
}

fn parse_depth(s: &str) -> std::result::Result<u8, String> {
    match s {
        "8" => Ok(8),
        "16" => Ok(16),
        _ => Err(format!("{s:?}: the picture depth is 8 or 16")),
    }
}

fn parse_tiles(s: &str) -> std::result::Result<(usize, usize), String> {
    let (c, r) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?}: expected COLUMNSxROWS, e.g. 8x8"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<usize>()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| format!("{s:?}: tile counts must be positive integers"))
    };
    Ok((parse(c)?, parse(r)?))
}

/// The operator the options choose, with the library's refusals worded as options.
fn resolve(a: &Args, kind: OperatorKind) -> Result<(Operator, Option<Encoding>)> {
    a.options()
        .resolve(kind)
        .map_err(crate::common::tonemap_error)
}

/// The JSON report's figures: the operator's settings, with its report laid in.
fn figures(op: &Operator, report: &Report) -> Value {
    let settings = match op {
        Operator::ReinhardLocal(p) => json!({ "phi": p.phi, "epsilon": p.epsilon }),
        Operator::Devlin(p) => json!({ "intensity": p.intensity, "light_adapt": p.light_adapt,
            "color_adapt": p.color_adapt }),
        Operator::Drago(p) => json!({ "bias": p.bias }),
        Operator::Retina(p) => {
            json!({ "gamma": p.gamma, "clip_low": p.t_low, "clip_high": p.t_high })
        }
        Operator::Clahe(p, _) => {
            json!({ "clip_limit": p.clip_limit, "tiles": [p.tiles.0, p.tiles.1] })
        }
        Operator::Exposure(p) => json!({ "ev": p.ev }),
        Operator::Gamma(p) => json!({ "gamma": p.gamma }),
        _ => json!({}),
    };
    with_report(settings, report)
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    Outputs::new()
        .with(&a.output, Format::Codes)
        .check(std::slice::from_ref(&a.input))?;
    let kind = a.operator.unwrap_or_default();
    let (operator, display) = resolve(&a, kind)?;
    let img = read_radiance(&a.input, a.allow_non_finite)?;
    let (mapped, tonemap_ms, runs) = a
        .repeat
        .run(|| Ok(tm::tonemap(&img, &operator, display)?))?;
    let picture = mapped.encode(a.depth)?;
    let (w, h) = (picture.width(), picture.height());
    hdrkit_io::write_codes(&a.output, &picture)?;
    say(format!(
        "wrote {} ({} operator, {w}x{h}, {}-bit)",
        a.output.display(),
        kind,
        a.depth
    ));
    ctx.emit(json!({
        "command": "tonemap",
        "operator": kind.name(),
        "input": a.input,
        "output": a.output,
        "width": w,
        "height": h,
        "depth": a.depth,
        "encoding": format!("{:?}", mapped.encoding).to_lowercase(),
        "parameters": figures(&operator, &mapped.report),
        "timing_ms": { "tonemap": tonemap_ms, "runs": runs },
    }));
    Ok(())
}
