//! `hdrkit calibrate`: recover the inverse camera response from an exposure stack.

use crate::common::{say, Ctx, StackArgs};
use anyhow::{Context, Result};
use clap::{Args as ClapArgs, ValueEnum};
use hdrkit_calibrate::{calibrate_debevec, DebevecParams, DebevecReport, Sampling};
use hdrkit_core::{ExposureStack, Response, Weight};
use serde_json::json;
use std::path::PathBuf;

/// Recover the camera's inverse response f⁻¹ (code → relative exposure) from an exposure stack.
///
/// Writes CSV with a header `code,r,g,b` (or `code,y`), one row per code value, f⁻¹(128) = 1 at
/// 8 bits. OpenCV-compatible settings: --sampling grid --samples 70 --lambda 10 --weight triangle.
///
/// Example: hdrkit calibrate --exposures stack.txt -o response.csv --plot curve.png
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Recovery method.
    #[arg(long, value_enum, default_value_t = Method::Debevec)]
    pub method: Method,
    #[command(flatten)]
    pub calib: CalibArgs,
    #[command(flatten)]
    pub stack: StackArgs,
    /// Output response CSV.
    #[arg(short, long, value_name = "response.csv")]
    pub output: PathBuf,
    /// Also draw the response curves to this PNG.
    #[arg(long, value_name = "curve.png")]
    pub plot: Option<PathBuf>,
    /// Reference response CSV to draw beside the recovered curves in --plot.
    #[arg(long, value_name = "CSV")]
    pub reference: Option<PathBuf>,
}

/// Response-recovery methods.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Method {
    /// Debevec & Malik 1997: smoothness-regularised least squares on sample pixels.
    Debevec,
}

/// Options of the Debevec-Malik solve (shared with `merge`, which calibrates when no response is given).
#[derive(ClapArgs, Clone, Debug)]
pub struct CalibArgs {
    /// Number of samples (patches or single pixels).
    #[arg(long, default_value_t = 200)]
    pub samples: usize,
    /// Smoothness weight λ (goes with the sample count; OpenCV uses 10 with its 70 samples).
    #[arg(long, default_value_t = 100.0)]
    pub lambda: f64,
    /// Samples: patches (mean codes of (2r+1)² patches at random positions: averages out sensor
    /// noise), random (single pixels) or grid (single pixels on OpenCV's grid).
    #[arg(long, default_value = "patches", value_parser = ["patches", "random", "grid"])]
    pub sampling: String,
    /// Patch half-width r for --sampling patches.
    #[arg(long, default_value_t = 1, value_name = "R")]
    pub patch_radius: usize,
    /// Seed of random and patch sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Code weight: hat (Debevec & Malik, 0 at both ends), triangle (OpenCV's, never 0),
    /// robertson (Robertson's Gaussian, 0 at both ends) or gaussian[:SIGMA] (normalised codes, σ 0.2).
    /// Default: hat (robertson for the Robertson merge).
    #[arg(long, value_parser = parse_weight)]
    pub weight: Option<String>,
}

impl CalibArgs {
    /// The library parameters these options describe.
    pub fn params(&self) -> Result<DebevecParams> {
        let sampling = match self.sampling.as_str() {
            "grid" => Sampling::Grid,
            "random" => Sampling::Random { seed: self.seed },
            _ => Sampling::Patches {
                seed: self.seed,
                radius: self.patch_radius,
            },
        };
        let weight = self.weight_or(Weight::Hat)?;
        Ok(DebevecParams {
            samples: self.samples,
            lambda: self.lambda,
            sampling,
            weight,
            ..Default::default()
        })
    }
}

impl CalibArgs {
    /// The --weight given, or `default`.
    pub fn weight_or(&self, default: Weight) -> Result<Weight> {
        match &self.weight {
            None => Ok(default),
            Some(w) => Weight::parse(w).ok_or_else(|| anyhow::anyhow!("unknown weight '{w}'")),
        }
    }
}

/// Checks a --weight value.
fn parse_weight(s: &str) -> std::result::Result<String, String> {
    Weight::parse(s).map(|_| s.to_string()).ok_or_else(|| {
        format!("unknown weight '{s}' (hat, triangle, robertson, gaussian or gaussian:SIGMA)")
    })
}

/// Runs the calibration and reports it; shared with `merge` and `demo`.
pub fn calibrate(stack: &ExposureStack, args: &CalibArgs) -> Result<(Response, DebevecReport)> {
    let p = args.params()?;
    let names: Vec<&str> = stack.frames().iter().map(|f| f.name.as_str()).collect();
    let (r, rep) = calibrate_debevec(stack, &p)
        .with_context(|| format!("calibrating {}", names.join(", ")))?;
    say(format!(
        "calibrated {} exposures with Debevec-Malik: {} {} samples, λ {}, {} weight; rms log residual {}",
        stack.len(),
        rep.samples,
        p.sampling.name(),
        p.lambda,
        p.weight.name(),
        rep.rms_log_residual.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join("/")
    ));
    Ok((r, rep))
}

/// JSON form of a calibration report.
pub fn report_json(rep: &DebevecReport) -> serde_json::Value {
    json!({
        "samples": rep.samples,
        "solve_levels": rep.solve_levels,
        "usable_observations": rep.usable_observations,
        "rms_log_residual": rep.rms_log_residual,
    })
}

/// Writes the response plot.
pub fn write_plot(
    path: &std::path::Path,
    response: &Response,
    reference: Option<&Response>,
) -> Result<()> {
    let png = hdrkit_viz::response_plot_png(response, reference)?;
    hdrkit_io::write_atomic_bytes(path, &png)?;
    Ok(())
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let stack = a.stack.load(Some(&a.output))?;
    let clock = std::time::Instant::now();
    let (response, rep) = calibrate(&stack, &a.calib)?;
    let calibrate_ms = clock.elapsed().as_secs_f64() * 1e3;
    hdrkit_io::write_response(&a.output, &response)?;
    say(format!("wrote {}", a.output.display()));
    if let Some(plot) = &a.plot {
        let reference = a
            .reference
            .as_deref()
            .map(hdrkit_io::read_response)
            .transpose()?;
        write_plot(plot, &response, reference.as_ref())?;
        say(format!("wrote {}", plot.display()));
    }
    let mid = response.levels() / 2;
    ctx.emit(json!({
        "command": "calibrate",
        "method": "debevec",
        "images": stack.len(),
        "bits": response.bits(),
        "channels": response.channels(),
        "output": a.output,
        "plot": a.plot,
        "report": report_json(&rep),
        "threads": rayon::current_num_threads(),
        "timing_ms": { "calibrate": calibrate_ms },
        "f_inv_at_mid": (0..response.channels()).map(|c| response.channel(c)[mid]).collect::<Vec<_>>(),
    }));
    Ok(())
}

impl Default for CalibArgs {
    /// The command-line defaults.
    fn default() -> Self {
        CalibArgs {
            samples: 200,
            lambda: 100.0,
            sampling: "patches".into(),
            patch_radius: 1,
            seed: 0,
            weight: None,
        }
    }
}
