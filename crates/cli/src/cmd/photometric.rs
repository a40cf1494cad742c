//! `hdrkit photometric`: absolute luminance (cd/m²) from any camera, HDR sensors included.

use crate::cmd::calibrate::{calibrate, CalibArgs};
use crate::common::{parse_f64_pair, say, with_report, Ctx, Format, Outputs, StackArgs};
use anyhow::{Context, Result};
use clap::{Args as ClapArgs, Subcommand};
use hdrkit_core::Radiance;
use hdrkit_photometric as ph;
use ph::calibration::Calibration;
use ph::report::Row;
use ph::{Encoding, Model, PatchBox};
use serde_json::json;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Photometric calibration: turn a camera into a luminance meter (cd/m² per pixel)
///
/// Following Krawczyk, Goesele & Seidel (seed 001), for ordinary and HDR cameras:
///
///   fit        fit code = a·log10(L) + b, a·L + b or a·L^g + b to codes vs measured luminance,
///              with its mean relative error; the fit extrapolates (and says so).
///   calibrate  patches of measured luminance (CSV) + a radiance map, an exposure stack or raw
///              sensor codes -> the scale (or fit) giving cd/m², a calibration file, Figures 4-5
///              and Table 1.
///   decode     raw sensor words (--encoding) -> linear values, or cd/m² with --calibration.
///
/// Encodings (--encoding): linear10, linear12, linear14, linear16 (plain raw), mantissa-exponent
/// (16-bit word eeee mmmm mmmm mmmm, value m·2^e; :m12e4 for the exponent in the low bits),
/// log10 (10-bit logarithmic sensor, codes below 341 are its unusable A/D offset; log10:MIN).
///
/// Patches CSV: header condition,x,y,w,h,luminance — a condition (illumination) name, a pixel box
/// (top-left x, y, width, height) and the luminance meter's reading in cd/m².
/// Points CSV: header code,luminance.
///
/// Examples:
///   hdrkit photometric fit --model log --points hdrc.csv --json
///   hdrkit photometric calibrate --patches patches.csv --radiance scene.exr -o cal.json --figure4 f4.png
///   hdrkit photometric calibrate --patches patches.csv --exposures stack.txt -o cal.json --json
///   hdrkit photometric calibrate --patches p.csv --codes dim=a.png --codes bright=b.png \
///       --encoding log10 --model log --range 1,10000 -o cal.json --table table1.md
///   hdrkit photometric decode --encoding mantissa-exponent words.png -o linear.exr
///   hdrkit merge --calibration-file cal.json --exposures stack.txt -o luminance.exr
#[derive(ClapArgs, Debug)]
#[command(verbatim_doc_comment)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// The photometric commands.
#[derive(Subcommand, Debug)]
pub enum What {
    /// Fit a parametric response to codes vs measured luminance (points CSV: code,luminance).
    Fit(FitArgs),
    /// Absolute calibration from patches of measured luminance; writes a calibration file.
    Calibrate(CalibrateArgs),
    /// Decode raw sensor words to linear values (or to cd/m² with --calibration).
    Decode(DecodeArgs),
}

/// `hdrkit photometric fit`.
#[derive(ClapArgs, Debug)]
pub struct FitArgs {
    /// The model, fitted by least squares in code: log (code = a·log10(luminance) + b, logarithmic
    /// sensors), linear (code = a·luminance + b) or gamma (code = a·luminance^g + b).
    #[arg(long, value_parser = crate::common::kinds::<Model>(Model::NAMES))]
    pub model: Model,
    /// Points CSV with the header `code,luminance` (luminance in cd/m², > 0).
    #[arg(long, value_name = "CSV")]
    pub points: PathBuf,
    /// Also write a calibration file with the fit (for `photometric decode --calibration`).
    #[arg(short, long, value_name = "cal.json")]
    pub output: Option<PathBuf>,
    /// Encoding recorded in the calibration file (default: log10 for --model log, else linear16).
    #[arg(long, value_name = "NAME")]
    pub encoding: Option<String>,
    #[command(flatten)]
    pub reports: ReportArgs,
}

/// `hdrkit photometric calibrate`.
#[derive(ClapArgs, Debug)]
pub struct CalibrateArgs {
    /// Patches CSV: condition,x,y,w,h,luminance (pixel boxes, cd/m²).
    #[arg(long, value_name = "CSV")]
    pub patches: PathBuf,
    /// A radiance map the patches were measured in; `COND=FILE` for one condition's map, a plain
    /// FILE for every condition without its own. Repeatable.
    #[arg(long, value_name = "[COND=]FILE")]
    pub radiance: Vec<String>,
    /// A frame of raw sensor codes (PNG/TIFF), `COND=FILE` or FILE as for --radiance; needs
    /// --encoding. With --model, a parametric fit; otherwise the decoded values are scaled.
    #[arg(long, value_name = "[COND=]FILE")]
    pub codes: Vec<String>,
    /// Encoding of --codes (or of the stack, recorded in the file).
    #[arg(long, value_name = "NAME")]
    pub encoding: Option<String>,
    /// Fit this model to the patches' codes (with --codes) instead of scaling decoded values.
    #[arg(long, value_parser = crate::common::kinds::<Model>(Model::NAMES))]
    pub model: Option<Model>,
    /// Inverse response CSV for a stack (skips the Robertson recovery).
    #[arg(long, value_name = "CSV")]
    pub response: Option<PathBuf>,
    /// Calibrated luminance range LOW,HIGH in cd/m²: only patches inside set the scale or fit;
    /// errors are reported inside and outside (default: every patch).
    #[arg(long, value_name = "LOW,HIGH", value_parser = parse_f64_pair)]
    pub range: Option<(f64, f64)>,
    #[command(flatten)]
    pub stack: StackArgs,
    /// The calibration file to write (JSON).
    #[arg(short, long, value_name = "cal.json")]
    pub output: PathBuf,
    #[command(flatten)]
    pub reports: ReportArgs,
}

/// The seed's figures and table, for `fit` and `calibrate`.
#[derive(ClapArgs, Debug)]
pub struct ReportArgs {
    /// Figure 4 (camera or fitted vs measured luminance, log axes) as PNG.
    #[arg(long, value_name = "PNG")]
    pub figure4: Option<PathBuf>,
    /// Figure 5 (relative error per patch or point) as PNG.
    #[arg(long, value_name = "PNG")]
    pub figure5: Option<PathBuf>,
    /// Table 1 (measured, code, recovered and/or fitted) as Markdown.
    #[arg(long, value_name = "MD")]
    pub table: Option<PathBuf>,
}

/// `hdrkit photometric decode`.
#[derive(ClapArgs, Debug)]
pub struct DecodeArgs {
    /// Encoding of the words (see `hdrkit photometric --help`).
    #[arg(long, value_name = "NAME")]
    pub encoding: String,
    /// Convert to cd/m² with this calibration file (its encoding must match).
    #[arg(long, value_name = "cal.json")]
    pub calibration: Option<PathBuf>,
    /// Relative exposure of the frame against the calibration's, e.g. nd=10 or t=1/60,N=4
    /// (e = t·(ISO/100)·gain/N²/ND). Default: the calibration's own exposure.
    #[arg(long, value_name = "SPEC")]
    pub exposure: Option<String>,
    /// The code image (PNG or TIFF, 8 or 16 bits).
    pub input: PathBuf,
    /// Output radiance map (.exr, .hdr, .pfm, .tif); invalid values are 0.
    #[arg(short, long, value_name = "out.{exr,hdr,pfm,tif}")]
    pub output: PathBuf,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    match a.what {
        What::Fit(a) => fit(ctx, a),
        What::Calibrate(a) => calibrate_cmd(ctx, a),
        What::Decode(a) => decode(ctx, a),
    }
}

impl ReportArgs {
    /// The figures (PNG) and the table, for the command's output check.
    fn outputs<'a>(&'a self, o: Outputs<'a>) -> Outputs<'a> {
        o.with_opt(self.figure4.as_ref(), Format::Png)
            .with_opt(self.figure5.as_ref(), Format::Png)
            .with_opt(self.table.as_ref(), Format::Any)
    }

    /// Figures and table, written only after everything else succeeded.
    fn write(&self, rows: &[Row], title: &str, output_label: &str) -> Result<()> {
        if let Some(p) = &self.figure4 {
            ph::report::write_bytes(p, &ph::report::figure4(rows, title)?)?;
            say(format!("wrote {}", p.display()));
        }
        if let Some(p) = &self.figure5 {
            ph::report::write_bytes(p, &ph::report::figure5(rows, title)?)?;
            say(format!("wrote {}", p.display()));
        }
        if let Some(p) = &self.table {
            ph::report::write_bytes(p, ph::report::table1(rows, output_label).as_bytes())?;
            say(format!("wrote {}", p.display()));
        }
        Ok(())
    }
}

fn fit(ctx: &Ctx, a: FitArgs) -> Result<()> {
    a.reports
        .outputs(Outputs::new().with_opt(a.output.as_ref(), Format::Any))
        .check(std::slice::from_ref(&a.points))?;
    let model = a.model;
    let encoding = match &a.encoding {
        Some(e) => Encoding::parse(e)?,
        None => model.default_encoding(),
    };
    let points = ph::read_points(&a.points)?;
    let f = ph::fit(model, &points).with_context(|| a.points.display().to_string())?;
    let predictions = f.check(&points);
    let rows: Vec<Row> = predictions
        .iter()
        .map(|p| Row {
            measured: p.luminance,
            code: Some(p.code),
            recovered: None,
            fitted: p.predicted,
        })
        .collect();
    if let Some(out) = &a.output {
        let mut cal = Calibration::from_fit(&encoding, &f);
        cal.notes.push(format!(
            "{} fitted to {} points of {}",
            model.formula(),
            f.points,
            a.points.display()
        ));
        cal.write(out)?;
        say(format!("wrote {}", out.display()));
    }
    a.reports
        .write(&rows, &format!("{} fit", model.name()), "code")?;
    say(format!(
        "{}: a {:.6} b {:.6}{} on {} points ({:.4}..{:.4} cd/m²); mean relative error {:.2}% (max {:.2}%), rms {:.3} codes",
        model.formula(),
        f.a,
        f.b,
        if model == Model::Gamma { format!(" g {:.6}", f.g) } else { String::new() },
        f.points,
        f.luminance_range.0,
        f.luminance_range.1,
        100.0 * f.mean_relative_error,
        100.0 * f.max_relative_error,
        f.rms_code
    ));
    ctx.emit(with_report(
        json!({
            "command": "photometric fit",
            "formula": model.formula(),
            "predictions": predictions,
            "output": a.output,
        }),
        &f,
    ));
    Ok(())
}

/// `COND=FILE` or `FILE` (condition "" = every condition without its own).
fn split_cond(s: &str) -> (String, PathBuf) {
    match s.split_once('=') {
        Some((c, f)) if !c.is_empty() && !c.contains('/') => (c.to_string(), PathBuf::from(f)),
        _ => (String::new(), PathBuf::from(s)),
    }
}

fn lookup<'a, T>(map: &'a HashMap<String, T>, cond: &str) -> Option<&'a T> {
    map.get(cond).or_else(|| map.get(""))
}

/// Relative values per condition, with validity, and the camera output (code) per patch.
struct Measured {
    values: Vec<Option<f64>>,
    codes: Vec<Option<f64>>,
}

fn measure(
    patches: &[PatchBox],
    images: &HashMap<String, (Radiance, Option<Vec<bool>>, PathBuf)>,
    patches_path: &Path,
) -> Result<Vec<Option<f64>>> {
    ph::patch_values(patches, |c| {
        lookup(images, c).map(|(r, v, _)| (r, v.as_deref()))
    })
    .map_err(|e| {
        let file = patches
            .first()
            .and_then(|p| lookup(images, &p.condition))
            .map(|(_, _, f)| format!(" (image {})", f.display()))
            .unwrap_or_default();
        anyhow::anyhow!("{}: {e}{file}", patches_path.display())
    })
}

fn calibrate_cmd(ctx: &Ctx, a: CalibrateArgs) -> Result<()> {
    let stack_given = !a.stack.images.is_empty() || a.stack.exposures.is_some();
    let modes = usize::from(!a.radiance.is_empty())
        + usize::from(!a.codes.is_empty())
        + usize::from(stack_given);
    if modes != 1 {
        anyhow::bail!(
            "give exactly one input: --radiance FILE..., --codes FILE... (with --encoding), or an exposure stack (IMAGES with --times, or --exposures FILE)"
        );
    }
    if a.model.is_some() && a.codes.is_empty() {
        anyhow::bail!("--model fits codes: it needs --codes");
    }
    let mut inputs: Vec<PathBuf> = vec![a.patches.clone()];
    inputs.extend(a.radiance.iter().chain(&a.codes).map(|s| split_cond(s).1));
    inputs.extend(a.stack.images.iter().cloned());
    inputs.extend(a.stack.exposures.iter().cloned());
    let outputs = a
        .reports
        .outputs(Outputs::new().with(&a.output, Format::Any));
    outputs.check(&inputs)?;
    let patches = ph::read_patches(&a.patches)?;
    let mut notes = Vec::new();
    let mut encoding = a.encoding.as_deref().map(Encoding::parse).transpose()?;
    let mut response = None;
    let mut robertson = None;
    let measured = if !a.radiance.is_empty() {
        let mut images = HashMap::new();
        for s in &a.radiance {
            let (c, f) = split_cond(s);
            let r = crate::common::read_radiance(&f, false)?;
            images.insert(c, (r, None, f));
        }
        notes.push("scale for radiance maps".to_string());
        if let Some(p) = &a.response {
            response = Some(hdrkit_io::read_response(p)?);
        }
        let values = measure(&patches, &images, &a.patches)?;
        Measured {
            codes: vec![None; values.len()],
            values,
        }
    } else if !a.codes.is_empty() {
        let enc = encoding.ok_or_else(|| anyhow::anyhow!("--codes needs --encoding NAME"))?;
        let mut decoded = HashMap::new();
        let mut raw = HashMap::new();
        for s in &a.codes {
            let (c, f) = split_cond(s);
            let img = hdrkit_io::read_codes(&f)?;
            let d = enc.decode_image(&img).with_context(|| {
                format!(
                    "{}: codes do not fit the {} encoding",
                    f.display(),
                    enc.name()
                )
            })?;
            // The camera output per patch: the mean word for the table (decoded for linear).
            raw.insert(
                c.clone(),
                (d.values.clone(), Some(d.valid.clone()), f.clone()),
            );
            decoded.insert(c, (d.values, Some(d.valid), f));
        }
        let values = measure(&patches, &decoded, &a.patches)?;
        let codes = measure(&patches, &raw, &a.patches)?;
        Measured { values, codes }
    } else {
        let stack = a.stack.load(&outputs)?;
        let enc = match encoding {
            Some(e) => e,
            None => Encoding::Linear { bits: stack.bits() },
        };
        encoding = Some(enc);
        let r = match &a.response {
            Some(p) => crate::common::read_response_for(p, &stack, false)?,
            None => {
                let (r, rep) = calibrate(
                    &stack,
                    &CalibArgs::default(),
                    hdrkit_calibrate::MethodKind::Robertson,
                )?;
                robertson = Some(rep);
                r
            }
        };
        let (rad, _) = hdrkit_merge::merge_robertson(
            &stack,
            &r,
            &hdrkit_merge::RobertsonMergeParams::default(),
            &hdrkit_core::no_progress,
        )?;
        notes.push(format!("Robertson merge of {} exposures", stack.len()));
        response = Some(r);
        let mut images = HashMap::new();
        images.insert(
            String::new(),
            (rad, None, PathBuf::from("the merged stack")),
        );
        let values = measure(&patches, &images, &a.patches)?;
        Measured {
            codes: vec![None; values.len()],
            values,
        }
    };
    let enc = encoding.unwrap_or(Encoding::Linear { bits: 16 });
    let done = ph::calibrate_patches(
        &patches,
        &measured.values,
        &measured.codes,
        &enc,
        response.as_ref(),
        &ph::PatchOptions {
            model: a.model,
            range: a.range,
        },
    )
    .with_context(|| a.patches.display().to_string())?;
    let (mut cal, summary, rows, scale) = (done.calibration, done.errors, done.rows, done.scale);
    // The inputs' notes first, then the protocol's.
    notes.push(format!("patches from {}", a.patches.display()));
    notes.append(&mut cal.notes);
    cal.notes = notes;
    cal.write(&a.output)?;
    say(format!("wrote {}", a.output.display()));
    a.reports.write(&rows, "absolute calibration", "output")?;
    say(format!(
        "{}calibrated range {}..{} cd/m²: {} patches, mean relative error {:.2}%; outside: {} patches{}",
        scale.map_or(String::new(), |s| format!("scale {s:.6e} cd/m² per unit; ")),
        summary.range.0,
        summary.range.1,
        summary.patches_in_range,
        100.0 * summary.mean_relative_error_in_range,
        summary.patches_out_of_range,
        summary
            .mean_relative_error_out_of_range
            .map_or(String::new(), |e| format!(", mean relative error {:.1}%", 100.0 * e))
    ));
    ctx.emit(json!({
        "command": "photometric calibrate",
        "kind": cal.kind,
        "encoding": cal.encoding,
        "scale": scale,
        "fit": cal.fit,
        "range": [summary.range.0, summary.range.1],
        "patches_in_range": summary.patches_in_range,
        "mean_relative_error_in_range": summary.mean_relative_error_in_range,
        "max_relative_error_in_range": summary.max_relative_error_in_range,
        "patches_out_of_range": summary.patches_out_of_range,
        "mean_relative_error_out_of_range": summary.mean_relative_error_out_of_range,
        "patches": summary.patches,
        "robertson": robertson,
        "output": a.output,
    }));
    Ok(())
}

fn decode(ctx: &Ctx, a: DecodeArgs) -> Result<()> {
    let mut inputs = vec![a.input.clone()];
    inputs.extend(a.calibration.clone());
    Outputs::new()
        .with(&a.output, Format::Radiance)
        .check(&inputs)?;
    let enc = Encoding::parse(&a.encoding)?;
    let exposure = match &a.exposure {
        Some(spec) => ph::Exposure::parse(spec)?,
        None => ph::Exposure::default(),
    }
    .relative()?;
    let img = hdrkit_io::read_codes(&a.input)?;
    let (out, report) = match &a.calibration {
        Some(p) => {
            let cal = Calibration::read(p)?;
            if cal.encoding()? != enc {
                anyhow::bail!(
                    "{}: the calibration is for the {} encoding, not {}",
                    p.display(),
                    cal.encoding,
                    enc.name()
                );
            }
            let (l, rep) = cal
                .apply_codes(&img, exposure)
                .with_context(|| a.input.display().to_string())?;
            if let Some(w) = rep.warning(cal.luminance_range) {
                say(format!("warning: {w}"));
            }
            (l, json!(rep))
        }
        None => {
            let d = enc
                .decode_image(&img)
                .with_context(|| {
                    format!(
                        "{}: codes do not fit the {} encoding",
                        a.input.display(),
                        enc.name()
                    )
                })?
                .at_unit_exposure(exposure);
            (
                d.values,
                json!({ "below_range": d.below_range, "saturated": d.saturated }),
            )
        }
    };
    hdrkit_io::write_radiance(&a.output, &out)?;
    say(format!(
        "decoded {} ({}x{}, {}) into {}{}",
        a.input.display(),
        out.width(),
        out.height(),
        enc.name(),
        a.output.display(),
        if a.calibration.is_some() {
            " in cd/m²"
        } else {
            ""
        }
    ));
    ctx.emit(json!({
        "command": "photometric decode",
        "encoding": enc.name(),
        "input": a.input,
        "output": a.output,
        "calibrated": a.calibration.is_some(),
        "exposure": exposure,
        "report": report,
    }));
    Ok(())
}
