//! `hdrkit compare`: image-quality metrics between a reference and a test image. The protocol
//! (which metrics, display model, scaling) is `hdrkit_evaluate::compare`'s; this module
//! translates the options and words the report.

use crate::common::{option_name, read_any_image, say, Ctx, LoadedImage, Pair};
use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_evaluate::{
    compare, CompareImage, CompareOptions, CompareReport, EvaluateError, Metric, Outcome,
};
use serde_json::{json, Value};
use std::path::PathBuf;

/// Compare a test image with a reference: PSNR, SSIM, PU21, HDR errors, ColorVideoVDP
///
/// PSNR, SSIM, MS-SSIM, PU21 metrics, HDR errors, dynamic range and ColorVideoVDP.
///
/// Any two of .hdr/.exr/.pfm/float .tif (radiance) and .png/.jpg/.tif (pictures, 8 or 16 bits)
/// of the same size and channel count. What is compared depends on what they are:
///   pictures   PSNR (peak 1 on codes scaled to 0..1, the same figure as peak 255 on 8-bit codes),
///              SSIM (Wang 2004: 11x11 Gaussian σ 1.5), MS-SSIM (5 scales)
///   radiance   PU21 PSNR/SSIM/MS-SSIM on absolute luminance (the reference's maximum is put at
///              --peak-luminance cd/m², the test scaled by the same factor; --absolute keeps
///              values as cd/m²), log2 errors, relative errors, dynamic range of both
/// Pictures enter the HDR metrics as a display shows them (GOG model: --display-peak cd/m²,
/// contrast 1000, γ 2.2), so a tone-mapped picture can be compared with a radiance map;
/// --fit-scale first removes one exposure factor between the two. --metric chooses (e.g. --metric psnr,cvvdp);
/// cvvdp (ColorVideoVDP, JOD: 10 = no visible difference) runs only when asked.
///
/// Example: hdrkit compare --json reference.exr result.exr
#[derive(ClapArgs, Debug)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// Metrics to compute (default: by the kind of the inputs, see above).
    ///
    /// pu-* are on PU21-encoded luminance, log: log2 errors (RMSE, median and mean |log2
    /// test/ref|), rel: relative errors |test − ref| / ref, dr: dynamic range of both (stops,
    /// dB = 20·log10, orders of magnitude), cvvdp: ColorVideoVDP (JOD), all: every one.
    #[arg(long, value_delimiter = ',', value_name = "M,...", value_parser = crate::common::kinds::<Metric>(Metric::NAMES))]
    pub metric: Vec<Metric>,
    /// PSNR peak (default: 1 for pictures, the reference's maximum for radiance).
    #[arg(long)]
    pub peak: Option<f64>,
    #[arg(long, value_name = "CD/M2", help = format!(
        "Luminance (cd/m²) the reference's maximum is mapped to for PU21 and cvvdp [default: {}]",
        CompareOptions::DEFAULT_PEAK_LUMINANCE))]
    pub peak_luminance: Option<f64>,
    /// Radiance values already are absolute luminance in cd/m² (no scaling).
    #[arg(long)]
    pub absolute: bool,
    /// Show radiance on the stereo seed's HDR display model instead (§4.2.1: luminance mapped
    /// linearly to 0.03..2500 cd/m² by the reference's maximum, chromaticity kept); with
    /// cvvdp, the seed's 22" 1680x1050 display at 0.6 m.
    #[arg(long, conflicts_with = "absolute")]
    pub seed_display: bool,
    #[arg(long, value_name = "CD/M2", help = format!(
        "Peak luminance of the display model for pictures (cd/m²) [default: {}]",
        CompareOptions::DEFAULT_DISPLAY_PEAK))]
    pub display_peak: Option<f64>,
    /// ColorVideoVDP display model name (cvvdp's display_models.json), e.g. standard_4k,
    /// standard_hdr_linear; "seed" is the stereo seed's 0.03-2500 cd/m² 22" display.
    #[arg(long)]
    pub vdp_display: Option<String>,
    #[arg(long, value_name = "LOW,HIGH", help = format!(
        "Dynamic-range percentiles (low,high) of positive luminance [default: {}]",
        Pair::from(CompareOptions::DEFAULT_RANGE_PERCENTILES)))]
    pub range_percentiles: Option<Pair>,
    /// Scale the test by the median luminance ratio to the reference first (radiance maps from
    /// different pipelines differ by an exposure factor).
    #[arg(long)]
    pub fit_scale: bool,
    /// Treat NaN/Inf input values as 0 instead of failing.
    #[arg(long)]
    pub allow_non_finite: bool,
    /// Reference image.
    #[arg(value_name = "REF")]
    pub reference: PathBuf,
    /// Test image.
    #[arg(value_name = "TEST")]
    pub test: PathBuf,
}

impl Args {
    /// The library's options: every field is one of [`CompareOptions`]'.
    fn options(&self) -> CompareOptions {
        CompareOptions {
            metrics: self.metric.clone(),
            peak: self.peak,
            peak_luminance: self.peak_luminance,
            absolute: self.absolute,
            seed_display: self.seed_display,
            display_peak: self.display_peak,
            vdp_display: self.vdp_display.clone(),
            range_percentiles: self.range_percentiles.map(|p| (p.0, p.1)),
            fit_scale: self.fit_scale,
        }
    }

    /// The library's refusals worded with the command line's files and options.
    fn error(&self, e: EvaluateError) -> anyhow::Error {
        match e {
            EvaluateError::CompareSizes { reference: r, test: t } => anyhow::anyhow!(
                "{} is {}x{} with {} channel(s) but {} is {}x{} with {} channel(s): compare needs the same size and channels",
                self.reference.display(),
                r[0],
                r[1],
                r[2],
                self.test.display(),
                t[0],
                t[1],
                t[2]
            ),
            EvaluateError::NotPositive { options } => anyhow::anyhow!(
                "{} must be positive",
                options.iter().map(|o| option_name(o)).collect::<Vec<_>>().join(" and ")
            ),
            EvaluateError::Conflict { option, other, why } => anyhow::anyhow!(
                "{} does not apply with {} ({why})",
                option_name(option),
                option_name(other)
            ),
            EvaluateError::NotApplicable { option, applies_to } => {
                anyhow::anyhow!("{} applies only to {applies_to}", option_name(option))
            }
            EvaluateError::OptionFailed { option, why } => {
                anyhow::anyhow!("{}: {why}", option_name(option))
            }
            EvaluateError::MissingFeature { feature } => {
                anyhow::anyhow!("this hdrkit was built without the {feature} feature")
            }
            e => e.into(),
        }
    }
}

/// The library's view of a file read.
fn input(img: &LoadedImage) -> CompareImage<'_> {
    match img.bits {
        Some(bits) => CompareImage::picture(&img.img, bits),
        None => CompareImage::radiance(&img.img),
    }
}

/// The report's lines, in the order the protocol computes the metrics.
fn lines(report: &CompareReport) -> Vec<String> {
    let m = &report.metrics;
    let mut lines = Vec::new();
    if let Some(p) = &m.psnr {
        lines.push(format!("PSNR {:.4} dB (peak {})", p.value, p.peak));
    }
    if let Some(s) = &m.ssim {
        lines.push(format!("SSIM {:.6}", s.value));
    }
    match &m.ms_ssim {
        Some(Outcome::Computed(s)) => lines.push(format!("MS-SSIM {:.6}", s.value)),
        Some(Outcome::Skipped { reason }) => lines.push(format!("MS-SSIM skipped: {reason}")),
        None => {}
    }
    if let Some(p) = &m.pu21_psnr {
        lines.push(format!("PU21-PSNR {:.4} dB (peak {})", p.value, p.peak));
    }
    if let Some(s) = &m.pu21_ssim {
        lines.push(format!("PU21-SSIM {:.6}", s.value));
    }
    match &m.pu21_ms_ssim {
        Some(Outcome::Computed(s)) => lines.push(format!("PU21-MS-SSIM {:.6}", s.value)),
        Some(Outcome::Skipped { reason }) => lines.push(format!("PU21-MS-SSIM skipped: {reason}")),
        None => {}
    }
    if let Some(v) = &m.cvvdp {
        lines.push(format!("ColorVideoVDP {:.4} JOD", v.jod));
    }
    if let Some(e) = &m.log2_error {
        lines.push(format!(
            "log2 error: RMSE {:.4}, median |log2| {:.4} ({:.4} after one scale per channel)",
            e.rmse, e.median_abs, e.median_abs_best_scale
        ));
    }
    if let Some(e) = &m.relative_error {
        lines.push(format!(
            "relative error: mean {:.4}, median {:.4}",
            e.mean, e.median
        ));
    }
    if let Some(d) = &m.dynamic_range {
        for (name, r) in [("reference", &d.reference), ("test", &d.test)] {
            lines.push(format!(
                "dynamic range of {name}: {:.2} stops, {:.1} dB, {:.2} orders",
                r.stops, r.decibels, r.orders
            ));
        }
    }
    lines
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let r = read_any_image(&a.reference, a.allow_non_finite)?;
    let t = read_any_image(&a.test, a.allow_non_finite)?;
    let (ri, ti) = (input(&r), input(&t));
    let report = compare(&ri, &ti, &a.options()).map_err(|e| a.error(e))?;

    say(format!(
        "{} vs {} ({}x{}, {} channel(s)):",
        a.reference.display(),
        a.test.display(),
        report.width,
        report.height,
        report.channels
    ));
    for l in lines(&report) {
        say(format!("  {l}"));
    }
    let mut out = serde_json::to_value(&report)?;
    if let Value::Object(o) = &mut out {
        o.insert("command".into(), json!("compare"));
        o.insert("reference".into(), json!(a.reference));
        o.insert("test".into(), json!(a.test));
        o.insert("reference_kind".into(), json!(ri.kind.to_string()));
        o.insert("test_kind".into(), json!(ti.kind.to_string()));
    }
    ctx.emit(out);
    Ok(())
}
