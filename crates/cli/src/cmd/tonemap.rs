//! `hdrkit tonemap`: a radiance map to an 8- or 16-bit picture.

use crate::common::{read_radiance, say, Ctx, Format, Outputs};
use anyhow::Result;
use clap::{Args as ClapArgs, ValueEnum};
use hdrkit_core::{CodeData, CodeImage, Radiance};
use hdrkit_tonemap as tm;
use hdrkit_tonemap::Encoding;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Instant;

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
    /// Operator.
    #[arg(long, value_enum, default_value_t = Operator::Reinhard)]
    pub operator: Operator,
    /// Reinhard key a (0.09 low-key, 0.18 normal, 0.36 / 0.72 high-key).
    #[arg(long, default_value_t = 0.18)]
    pub key: f32,
    /// Reinhard: choose the key from the image (Reinhard JGT 2002).
    #[arg(long)]
    pub auto_key: bool,
    /// Reinhard white point in scaled luminance (global default: the image maximum; local: none).
    #[arg(long)]
    pub white: Option<f32>,
    /// Reinhard: choose the white point from the image's dynamic range (Reinhard JGT 2002).
    #[arg(long)]
    pub auto_white: bool,
    /// Reinhard local: sharpening φ.
    #[arg(long, default_value_t = 8.0)]
    pub phi: f32,
    /// Reinhard local: scale-selection threshold ε.
    #[arg(long, default_value_t = 0.05)]
    pub epsilon: f32,
    /// Devlin: intensity f = e^-intensity (-8..8).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub intensity: f32,
    /// Devlin: light adaptation (0 global .. 1 per pixel).
    #[arg(long, default_value_t = 1.0)]
    pub light_adapt: f32,
    /// Devlin: chromatic adaptation (0 luminance .. 1 per channel).
    #[arg(long, default_value_t = 0.0)]
    pub color_adapt: f32,
    /// Drago: bias b (0.7..0.9).
    #[arg(long, default_value_t = 0.85)]
    pub bias: f32,
    /// Mantiuk: contrast-mapping factor (devlin: contrast m; default from the image's key).
    #[arg(long)]
    pub contrast: Option<f32>,
    /// Mantiuk: contrast equalisation instead of mapping (factor --contrast, default 1).
    #[arg(long)]
    pub equalize: bool,
    /// Colour saturation s in C = (C/L)^s · L' (default: the operator's; mantiuk 0.8, others 1).
    #[arg(long)]
    pub saturation: Option<f32>,
    /// Retina: lower luminance quantile clipped before the stretch.
    #[arg(long, default_value_t = 0.001)]
    pub clip_low: f64,
    /// Retina: upper luminance quantile clipped before the stretch.
    #[arg(long, default_value_t = 0.999)]
    pub clip_high: f64,
    /// CLAHE clip limit (OpenCV's clipLimit; 0 disables clipping).
    #[arg(long, default_value_t = 40.0)]
    pub clip_limit: f64,
    /// CLAHE tile grid, columns x rows.
    #[arg(long, default_value = "8x8", value_parser = parse_tiles)]
    pub tiles: (usize, usize),
    /// Exposure in stops (operator exposure).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub ev: f32,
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
    #[arg(long, default_value_t = 8, value_parser = parse_depth)]
    pub depth: u8,
    /// Run the operator N times and report the median time (for benchmarks).
    #[arg(long, default_value_t = 1, value_name = "N",
          value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u16).range(1..=1000), usize::from))]
    pub repeat: usize,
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
    /// Reinhard et al. 2002, local operator (dodging and burning).
    ReinhardLocal,
    /// Reinhard & Devlin 2005 photoreceptor operator.
    Devlin,
    /// Drago et al. 2003 adaptive logarithmic mapping.
    Drago,
    /// Mantiuk et al. 2006 contrast-domain operator.
    Mantiuk,
    /// Retina-inspired local operator with gamma and histogram stretch (stereo seed §3.7-3.8).
    Retina,
    /// CLAHE on log-luminance.
    Clahe,
    /// Plain exposure scaling.
    Exposure,
    /// Min-max normalisation and a power gamma (OpenCV's Tonemap).
    Gamma,
}

impl Operator {
    fn name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_string())
            .unwrap_or_default()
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

/// What one operator produced: values, the encoding still to apply, and its figures.
struct Mapped {
    img: Radiance,
    encoding: Encoding,
    figures: Value,
}

fn display_encoding(a: &Args) -> Encoding {
    a.gamma.map(Encoding::Gamma).unwrap_or(Encoding::Srgb)
}

/// The parameters, refused before any work when a value is outside its documented range.
fn checked<P: tm::Validate>(params: P) -> Result<P> {
    params.validate().map_err(|e| {
        // The library's field names, as the options that set them.
        let option = match e.name {
            "t_low, t_high" => "clip-low, --clip-high".to_string(),
            n => n.replace('_', "-"),
        };
        anyhow::anyhow!("--{option} {} is outside its range: {}", e.value, e.range)
    })?;
    Ok(params)
}

fn apply(a: &Args, img: &Radiance) -> Result<Mapped> {
    let enc = checked(display_encoding(a))?;
    let saturation = a.saturation.unwrap_or(1.0);
    Ok(match a.operator {
        Operator::Reinhard => {
            let (m, r) = tm::reinhard_global(
                img,
                &checked(tm::ReinhardParams {
                    key: a.key,
                    white: a.white,
                    auto_key: a.auto_key,
                    auto_white: a.auto_white,
                    ..Default::default()
                })?,
            );
            Mapped {
                img: m,
                encoding: enc,
                figures: json!({ "log_average": r.log_average, "white": r.white, "key": r.key }),
            }
        }
        Operator::ReinhardLocal => {
            let (m, r) = tm::reinhard_local(
                img,
                &checked(tm::ReinhardLocalParams {
                    key: a.key,
                    auto_key: a.auto_key,
                    phi: a.phi,
                    epsilon: a.epsilon,
                    white: a.white,
                    auto_white: a.auto_white,
                    ..Default::default()
                })?,
            );
            Mapped {
                img: m,
                encoding: enc,
                figures: json!({
                    "log_average": r.log_average, "key": r.key, "white": r.white,
                    "pixels_per_scale": r.scale_counts, "phi": a.phi, "epsilon": a.epsilon,
                }),
            }
        }
        Operator::Devlin => {
            let (m, r) = tm::reinhard_devlin(
                img,
                &checked(tm::DevlinParams {
                    intensity: a.intensity,
                    light_adapt: a.light_adapt,
                    color_adapt: a.color_adapt,
                    contrast: a.contrast,
                    mode: if a.opencv {
                        tm::DevlinMode::OpenCv
                    } else {
                        tm::DevlinMode::Paper
                    },
                    ..Default::default()
                })?,
            );
            Mapped {
                img: m,
                encoding: enc,
                figures: json!({ "key": r.key, "contrast": r.contrast, "intensity": a.intensity,
                    "light_adapt": a.light_adapt, "color_adapt": a.color_adapt }),
            }
        }
        Operator::Drago => {
            let (m, r) = tm::drago(
                img,
                &checked(tm::DragoParams {
                    bias: a.bias,
                    saturation,
                    mode: if a.opencv {
                        tm::DragoMode::OpenCv
                    } else {
                        tm::DragoMode::Paper
                    },
                    ..Default::default()
                })?,
            );
            // The paper shows its output through its own Rec. 709-like curve; --gamma overrides.
            let (img, encoding) = match a.gamma {
                Some(g) => (m, Encoding::Gamma(g)),
                None => {
                    let mut m = m;
                    tm::drago_gamma_in_place(&mut m);
                    (m, Encoding::Linear)
                }
            };
            Mapped {
                img,
                encoding,
                figures: json!({ "bias": a.bias, "world_adaptation": r.world_adaptation,
                    "max_adapted": r.max_adapted }),
            }
        }
        Operator::Mantiuk => {
            let processing = if a.equalize {
                tm::ContrastProcessing::Equalization {
                    factor: a.contrast.unwrap_or(1.0),
                }
            } else {
                tm::ContrastProcessing::Mapping {
                    factor: a.contrast.unwrap_or(0.3),
                }
            };
            let defaults = tm::Mantiuk06Params::default();
            let (m, r) = tm::mantiuk06(
                img,
                &checked(tm::Mantiuk06Params {
                    processing,
                    saturation: a.saturation.unwrap_or(defaults.saturation),
                    ..defaults
                })?,
            );
            Mapped {
                img: m,
                encoding: enc,
                figures: json!({ "levels": r.levels, "iterations": r.iterations,
                    "relative_residual": r.relative_residual, "converged": r.converged }),
            }
        }
        Operator::Retina => {
            let (m, r) = tm::retina(
                img,
                &checked(tm::RetinaParams {
                    gamma: a.gamma.unwrap_or(0.7),
                    t_low: a.clip_low,
                    t_high: a.clip_high,
                    saturation,
                    ..Default::default()
                })?,
            );
            Mapped {
                img: m,
                encoding: Encoding::Linear,
                figures: json!({ "gamma": a.gamma.unwrap_or(0.7), "clip_low": a.clip_low,
                    "clip_high": a.clip_high, "low": r.low, "high": r.high,
                    "input_max": r.input_max, "input_mean": r.input_mean }),
            }
        }
        Operator::Clahe => {
            let (m, r) = tm::clahe_tonemap(
                img,
                &checked(tm::ClaheParams {
                    clip_limit: a.clip_limit,
                    tiles: a.tiles,
                })?,
                &checked(tm::ClaheTonemapParams {
                    display: enc,
                    saturation,
                    ..Default::default()
                })?,
            )?;
            Mapped {
                img: m,
                encoding: enc,
                figures: json!({ "clip_limit": a.clip_limit, "tiles": [a.tiles.0, a.tiles.1],
                    "black": r.black, "white": r.white, "stops": r.stops, "levels": r.levels }),
            }
        }
        Operator::Exposure => {
            let (m, r) = tm::exposure(
                img,
                &checked(tm::ExposureParams {
                    ev: a.ev,
                    metering: if a.auto_exposure {
                        tm::Metering::LogAverage
                    } else {
                        tm::Metering::None
                    },
                    ..Default::default()
                })?,
            );
            Mapped {
                img: m,
                encoding: enc,
                figures: json!({ "ev": a.ev, "factor": r.factor, "statistic": r.statistic }),
            }
        }
        Operator::Gamma => {
            let g = a.gamma.unwrap_or(2.2);
            tm::validate_gamma(g)
                .map_err(|e| anyhow::anyhow!("--gamma {}: {}", e.value, e.range))?;
            Mapped {
                img: tm::gamma_minmax(img, g),
                encoding: Encoding::Linear,
                figures: json!({ "gamma": g }),
            }
        }
    })
}

fn check_args(a: &Args) -> Result<()> {
    let positive = |name: &str, v: f32| {
        if v.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            anyhow::bail!("--{name} must be positive, got {v}");
        }
        Ok(())
    };
    positive("key", a.key)?;
    positive("epsilon", a.epsilon)?;
    if let Some(g) = a.gamma {
        positive("gamma", g)?;
    }
    if let Some(w) = a.white {
        positive("white", w)?;
    }
    if !(a.bias > 0.0 && a.bias < 1.0) {
        anyhow::bail!("--bias must be in (0, 1), got {}", a.bias);
    }
    if !((0.0..1.0).contains(&a.clip_low) && a.clip_low < a.clip_high && a.clip_high <= 1.0) {
        anyhow::bail!(
            "--clip-low/--clip-high must satisfy 0 <= low < high <= 1, got {} and {}",
            a.clip_low,
            a.clip_high
        );
    }
    if let Some(s) = a.saturation {
        if !(s.is_finite() && (0.0..=tm::MAX_SATURATION).contains(&s)) {
            anyhow::bail!(
                "--saturation must be within 0..={}, got {s}",
                tm::MAX_SATURATION
            );
        }
    }
    if !a.clip_limit.is_finite() || !a.ev.is_finite() || !a.intensity.is_finite() {
        anyhow::bail!("--clip-limit, --ev and --intensity must be finite");
    }
    Ok(())
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    Outputs::new()
        .with(&a.output, Format::Codes)
        .check(std::slice::from_ref(&a.input))?;
    check_args(&a)?;
    let img = read_radiance(&a.input, a.allow_non_finite)?;
    let mut times = Vec::new();
    let mut mapped = None;
    for _ in 0..a.repeat.max(1) {
        let clock = Instant::now();
        let m = apply(&a, &img)?;
        times.push(clock.elapsed().as_secs_f64() * 1e3);
        mapped = Some(m);
    }
    let Mapped {
        img: mapped,
        encoding,
        figures,
    } = mapped.expect("at least one run");
    times.sort_by(f64::total_cmp);
    let (w, h, c) = (mapped.width(), mapped.height(), mapped.channels());
    let data = if a.depth == 16 {
        CodeData::U16(tm::encode_u16(&mapped, encoding))
    } else {
        CodeData::U8(tm::encode_u8(&mapped, encoding))
    };
    let picture = CodeImage::new(w, h, c, a.depth, data)?;
    hdrkit_io::write_codes(&a.output, &picture)?;
    say(format!(
        "wrote {} ({} operator, {w}x{h}, {}-bit)",
        a.output.display(),
        a.operator.name(),
        a.depth
    ));
    ctx.emit(json!({
        "command": "tonemap",
        "operator": a.operator.name(),
        "input": a.input,
        "output": a.output,
        "width": w,
        "height": h,
        "depth": a.depth,
        "encoding": format!("{encoding:?}").to_lowercase(),
        "parameters": figures,
        "timing_ms": { "tonemap": times[times.len() / 2], "runs": times.len() },
    }));
    Ok(())
}
