//! `hdrkit calibrate`: recover the inverse camera response from an exposure stack.

use crate::common::{say, with_report, Ctx, Format, Outputs, StackArgs};
use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_calibrate::{
    calibrate_with, CalibrateError, CalibrateOptions, MethodKind, MethodReport, SamplingKind,
};
use hdrkit_core::{ExposureStack, Response, Weight};
use serde_json::json;
use std::path::PathBuf;

/// Recover the camera's inverse response f⁻¹ (code → relative exposure) from an exposure stack.
///
/// Writes CSV with a header `code,r,g,b` (or `code,y`), one row per code value, f⁻¹(mid code) = 1
/// (code 128 at 8 bits). Methods: debevec (Debevec & Malik 1997, least squares with smoothness),
/// robertson (Robertson et al. 2003, iterative, any bit depth, every pixel), mitsunaga (Mitsunaga
/// & Nayar 1999, a polynomial whose order is chosen from the data; --json gives coefficients and
/// the fit of every order). OpenCV-compatible Debevec: --sampling grid --samples 70 --lambda 10
/// --weight triangle (OpenCV before 2025) or --weight hat (since).
///
/// Example: hdrkit calibrate --method robertson --exposures stack.txt -o response.csv --plot curve.png
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Recovery method (overrides --calibration): auto (the default: Debevec at three
    /// smoothness weights, Robertson and Mitsunaga-Nayar, with the options given, are each scored
    /// by leave-one-out prediction of the stack's own frames on a subsampled copy, and the best —
    /// the most conservative when the frames cannot tell them apart — calibrates the whole stack;
    /// Robertson is not tried on brackets whose ratios are all powers of one ratio, where its
    /// curve is ambiguous; --json gives every candidate's score), debevec (Debevec & Malik 1997:
    /// smoothness-regularised least squares on samples), robertson (Robertson, Borman & Stevenson
    /// 2003: alternating irradiance and response estimates over every pixel; any bit depth) or
    /// mitsunaga (Mitsunaga & Nayar 1999: polynomial inverse response, order selected from the
    /// data).
    #[arg(long, value_parser = crate::common::kinds::<MethodKind>(MethodKind::NAMES))]
    pub method: Option<MethodKind>,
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
    #[arg(long, value_name = "CSV", requires = "plot")]
    pub reference: Option<PathBuf>,
}

impl CalibArgs {
    /// The recovery method `--calibration` names; a calibration file is an error where a
    /// command recovers the response itself.
    pub fn method(&self) -> Result<MethodKind> {
        match &self.calibration {
            CalibrationArg::Method(m) => Ok(*m),
            CalibrationArg::File(p) => anyhow::bail!(
                "--calibration {}: a calibration file applies to `merge` only; give a method (auto, debevec, robertson, mitsunaga)",
                p.display()
            ),
        }
    }
}

/// What `--calibration` names: a response-recovery method, or (for `merge`) a photometric
/// calibration file from `hdrkit photometric calibrate`.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibrationArg {
    /// Recover the response from the stack with this method.
    Method(MethodKind),
    /// A calibration file (response + absolute scale).
    File(PathBuf),
}

/// Parses `--calibration`: a method name first, else the path of an existing file (or a
/// `.json` one, so a missing calibration file is reported as such, not as an unknown method).
fn parse_calibration(s: &str) -> std::result::Result<CalibrationArg, String> {
    if let Ok(m) = s.parse::<MethodKind>() {
        return Ok(CalibrationArg::Method(m));
    }
    let p = PathBuf::from(s);
    if p.is_file()
        || p.extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        return Ok(CalibrationArg::File(p));
    }
    Err(format!(
        "'{s}' is neither a method (auto, debevec, robertson, mitsunaga) nor a calibration file"
    ))
}

/// Calibration options (shared with `merge` and `check-stack`, which calibrate when no response is given).
#[derive(ClapArgs, Clone, Debug)]
pub struct CalibArgs {
    /// Calibration method when a command calibrates on its own (calibrate: --method): auto (the
    /// stack chooses by predicting its own frames), debevec, robertson or mitsunaga. `merge` also
    /// takes a photometric calibration file here (cal.json from `hdrkit photometric calibrate`;
    /// the same as --calibration-file).
    #[arg(long, value_name = "METHOD|cal.json", default_value = "auto", value_parser = parse_calibration)]
    pub calibration: CalibrationArg,
    /// Number of samples (patches or single pixels; Debevec and Mitsunaga). Default 200 for
    /// Debevec, 20000 for Mitsunaga.
    #[arg(long)]
    pub samples: Option<usize>,
    /// Debevec smoothness weight λ. It goes with the sample count: default 100 for 200 pixel or
    /// patch samples, 10 for the few quantile samples of percentile/histogram sampling (OpenCV
    /// uses 10 with its 70 samples).
    #[arg(long)]
    pub lambda: Option<f64>,
    /// Samples (Debevec and Mitsunaga): patches (mean codes of (2r+1)² patches at random
    /// positions: averages out sensor noise; Debevec's default), random (single pixels), grid
    /// (single pixels on OpenCV's grid), percentile (the codes at percentiles of each exposure's
    /// histogram: registration-free; Mitsunaga's default) or histogram (Grossberg-Nayar
    /// quantiles).
    #[arg(long, value_parser = crate::common::kinds::<SamplingKind>(SamplingKind::NAMES))]
    pub sampling: Option<SamplingKind>,
    #[arg(long, value_name = "R", help = format!(
        "Patch half-width r for patch sampling ((2r+1)² patches) [default: {}]",
        hdrkit_calibrate::DEFAULT_PATCH_RADIUS))]
    pub patch_radius: Option<usize>,
    #[arg(long, value_name = "PERCENT", help = format!(
        "Step between percentiles for percentile sampling, in percent (the stereo seed uses {}) \
         [default: {}]",
        hdrkit_calibrate::sampling::DEFAULT_PERCENTILE_STEP,
        hdrkit_calibrate::DEFAULT_OPTION_PERCENTILE_STEP))]
    pub percentile_step: Option<f64>,
    #[arg(long, value_name = "N", help = format!(
        "Quantile levels for histogram sampling [default: {}]",
        hdrkit_calibrate::sampling::DEFAULT_HISTOGRAM_QUANTILES))]
    pub quantiles: Option<usize>,
    /// Never sample pixels of this colour in any frame (codes R,G,B), e.g. the pure-blue border
    /// fill of registered stacks: --exclude-fill 0,0,255.
    #[arg(long, value_name = "R,G,B", value_parser = parse_rgb)]
    pub exclude_fill: Option<[u16; 3]>,
    #[arg(long, help = format!(
        "Seed of random and patch sampling [default: {}]",
        hdrkit_calibrate::DEFAULT_SAMPLING_SEED))]
    pub seed: Option<u64>,
    /// Code weight (Debevec and Robertson; with `merge`, the merge's too): hat (Debevec & Malik,
    /// 0 at both ends), triangle (OpenCV's, never 0), robertson (Robertson's Gaussian, 0 at both
    /// ends) or gaussian[:SIGMA] (normalised codes, σ 0.2). Default: hat for Debevec, robertson
    /// for Robertson.
    #[arg(long)]
    pub weight: Option<Weight>,
    #[arg(long, help = format!(
        "Mitsunaga: highest polynomial order tried [default: {}]",
        hdrkit_calibrate::MitsunagaParams::default().max_order))]
    pub max_order: Option<usize>,
    /// Mitsunaga: use this order instead of selecting one.
    #[arg(long)]
    pub order: Option<usize>,
    /// Mitsunaga: refine the exposure ratios (for approximate times).
    #[arg(long)]
    pub refine_ratios: bool,
    #[arg(long, help = format!(
        "Robertson: iteration limit [default: {}]",
        hdrkit_calibrate::RobertsonParams::default().max_iter))]
    pub max_iter: Option<usize>,
    /// Robertson: OpenCV's settings (every pixel, its L1-sum stopping rule with threshold 0.01,
    /// no acceleration) instead of hdrkit's.
    #[arg(long)]
    pub opencv_robertson: bool,
}

impl Default for CalibArgs {
    /// The command-line defaults: nothing given.
    fn default() -> Self {
        CalibArgs {
            calibration: CalibrationArg::Method(MethodKind::Auto),
            samples: None,
            lambda: None,
            sampling: None,
            patch_radius: None,
            percentile_step: None,
            quantiles: None,
            exclude_fill: None,
            seed: None,
            weight: None,
            max_order: None,
            order: None,
            refine_ratios: false,
            max_iter: None,
            opencv_robertson: false,
        }
    }
}

impl CalibArgs {
    /// The library's options for `method`: every field as given.
    pub fn options(&self, method: MethodKind) -> CalibrateOptions {
        CalibrateOptions {
            method,
            samples: self.samples,
            lambda: self.lambda,
            sampling: self.sampling,
            patch_radius: self.patch_radius,
            percentile_step: self.percentile_step,
            quantiles: self.quantiles,
            exclude_fill: self.exclude_fill,
            seed: self.seed,
            weight: self.weight,
            max_order: self.max_order,
            order: self.order,
            refine_ratios: self.refine_ratios,
            max_iter: self.max_iter,
            opencv_robertson: self.opencv_robertson,
        }
    }
}

fn parse_rgb(s: &str) -> std::result::Result<[u16; 3], String> {
    let v: Vec<u16> = s
        .split(',')
        .map(|x| x.trim().parse::<u16>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| format!("'{s}': {e}"))?;
    <[u16; 3]>::try_from(v).map_err(|_| format!("'{s}': expected three codes R,G,B"))
}

/// A one-line summary and a JSON report of one method's calibration.
fn describe(
    method: &hdrkit_calibrate::Method,
    report: &MethodReport,
) -> (String, serde_json::Value) {
    match (method, report) {
        (hdrkit_calibrate::Method::Debevec(p), MethodReport::Debevec(rep)) => (
            format!(
                "Debevec-Malik: {} {} samples, λ {}, {} weight; rms log residual {}",
                rep.samples,
                p.sampling.name(),
                p.lambda,
                p.weight.name(),
                rep.rms_log_residual
                    .iter()
                    .map(|v| format!("{v:.4}"))
                    .collect::<Vec<_>>()
                    .join("/")
            ),
            with_report(
                json!({
                    "sampling": p.sampling.name(),
                    "lambda": p.lambda,
                    "weight": p.weight.name(),
                }),
                rep,
            ),
        ),
        (hdrkit_calibrate::Method::Robertson(p), MethodReport::Robertson(rep)) => (
            format!(
                "Robertson: {} iterations ({}), {} pixels, final change {:.2e}",
                rep.iterations,
                if rep.converged {
                    "converged"
                } else {
                    "iteration limit"
                },
                rep.pixels_used,
                rep.changes.last().copied().unwrap_or(0.0)
            ),
            with_report(json!({ "weight": p.weight.name() }), rep),
        ),
        (hdrkit_calibrate::Method::Mitsunaga(p), MethodReport::Mitsunaga(rep)) => (
            format!(
                "Mitsunaga-Nayar: order {} chosen of 1..{} from {} {} samples{}",
                rep.order,
                p.max_order,
                rep.samples,
                p.sampling.name(),
                if p.refine_ratios {
                    format!(", ratios refined in {} iterations", rep.iterations)
                } else {
                    String::new()
                }
            ),
            with_report(json!({ "sampling": p.sampling.name() }), rep),
        ),
        _ => (method.label(), json!({})),
    }
}

/// Runs a calibration and reports it (a line on stderr, a JSON report); shared with `merge`,
/// `check-stack`, `demo` and `photometric`. Every curve is made physically valid over the codes
/// the stack uses (positive, non-decreasing); what had to be repaired is said and reported.
pub fn calibrate(
    stack: &ExposureStack,
    args: &CalibArgs,
    method: MethodKind,
) -> Result<(Response, serde_json::Value)> {
    let names: Vec<&str> = stack.frames().iter().map(|f| f.name.as_str()).collect();
    let context = || format!("calibrating {}", names.join(", "));
    let done = calibrate_with(stack, &args.options(method), &hdrkit_core::no_progress).map_err(
        |e| match e {
            // The library names its option fields; here they are command-line options.
            CalibrateError::NotApplicable {
                option,
                chosen,
                applies_to,
            } => anyhow::anyhow!(
                "{} does not apply to {chosen} (only to {})",
                crate::common::option_name(option),
                applies_to.join(", ")
            ),
            e => anyhow::Error::new(e).context(context()),
        },
    )?;
    let auto = done.auto().map(|a| {
        say(format!("automatic calibration: {}", a.summary()));
        json!({
            "chosen": a.method.name(),
            "chosen_settings": a.method.label(),
            "candidates": a.scores,
            "held_out_frames": a.folds,
            "subsample_step": a.step,
        })
    });
    let (chosen, cal) = (done.method(), done.calibration());
    let (summary, mut report) = describe(chosen, &cal.report);
    for r in &cal.repairs {
        say(format!("warning: {r}; repaired (isotonic regression)"));
    }
    if let Some(obj) = report.as_object_mut() {
        obj.insert("method".into(), json!(chosen.name()));
        obj.insert(
            "repairs".into(),
            json!(cal
                .repairs
                .iter()
                .map(|r| r.to_string())
                .collect::<Vec<_>>()),
        );
        if let Some(a) = auto {
            obj.insert("auto".into(), a);
        }
    }
    say(format!(
        "calibrated {} exposures with {summary}",
        stack.len()
    ));
    Ok((cal.response.clone(), report))
}

/// Writes the response plot.
pub fn write_plot(
    path: &std::path::Path,
    response: &Response,
    reference: Option<&Response>,
) -> Result<()> {
    let png = hdrkit_viz::response_plot_png(response, reference)?;
    if !crate::common::is_png(path) {
        anyhow::bail!(
            "{}: unsupported: the plot is a PNG picture; name it .png",
            path.display()
        );
    }
    hdrkit_io::write_atomic_bytes(path, &png)?;
    Ok(())
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let outputs = Outputs::new()
        .with(&a.output, Format::Any)
        .with_opt(a.plot.as_ref(), Format::Png);
    let stack = a.stack.load(&outputs)?;
    let method = match a.method {
        Some(m) => m,
        None => a.calib.method()?,
    };
    let clock = std::time::Instant::now();
    let (response, report) = calibrate(&stack, &a.calib, method)?;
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
        "method": method.name(),
        "images": stack.len(),
        "bits": response.bits(),
        "channels": response.channels(),
        "output": a.output,
        "plot": a.plot,
        "report": report,
        "threads": rayon::current_num_threads(),
        "timing_ms": { "calibrate": calibrate_ms },
        "f_inv_at_mid": (0..response.channels()).map(|c| response.channel(c)[mid]).collect::<Vec<_>>(),
    }));
    Ok(())
}
