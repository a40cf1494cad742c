//! `hdrkit batch`: a folder (or a tree) of shots, grouped into brackets and merged one by one.

use crate::common::{progress_bar, say, Ctx, Format, Outputs};
use anyhow::{bail, Context, Result};
use clap::Args as ClapArgs;
use hdrkit_io::brackets::{group_brackets, GroupOptions, Shot};
use serde_json::json;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Merge every bracket in a folder: shots are grouped into brackets by camera, image size,
/// capture time and exposure sequence (see hdrkit-io's `brackets`), each bracket is merged —
/// camera RAW files on the sensor's CFA, other images through a response recovered once per
/// camera and image size and reused — and written as OUT/NAME.exr with a tone-mapped preview
/// OUT/NAME.png and a report OUT/NAME.json (NAME: the bracket's first frame, its folders joined
/// by '_'). A bracket whose report lists the same inputs (sizes and modification times) is
/// skipped, so a second run does only what is new; a bracket that fails is reported and the rest
/// go on (the exit status is then 1). One JSON line per bracket with --json.
///
/// Example: hdrkit batch shoot/ --out merged/
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// The folder of shots (searched recursively; PNG, TIFF, JPEG and camera RAW files).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Output folder (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Longest pause between two frames of one bracket, beyond the earlier frame's exposure
    /// (seconds; default 2).
    #[arg(long, value_name = "SECONDS")]
    pub max_gap: Option<f64>,
}

/// Image files under `dir`, sorted.
fn shots_in(dir: &Path, out: &Path, found: &mut Vec<PathBuf>) -> Result<()> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the folder", dir.display()))?;
    for e in entries {
        let p = e?.path();
        // The output folder may sit inside the input tree: its previews are not shots.
        if p == out
            || p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        {
            continue;
        }
        if p.is_dir() {
            shots_in(&p, out, found)?;
        } else if hdrkit_raw::is_camera_raw(&p)
            || matches!(
                crate::common::extension(&p).as_str(),
                "png" | "tif" | "tiff" | "jpg" | "jpeg"
            )
        {
            found.push(p);
        }
    }
    Ok(())
}

/// What a file says about itself, for grouping.
fn describe(path: &Path) -> Result<Shot> {
    if hdrkit_raw::is_camera_raw(path) {
        let f = hdrkit_raw::read_raw_info(path)?;
        Ok(Shot {
            path: path.to_path_buf(),
            camera: f.info.camera(),
            size: f.layout.map(|l| (l.width, l.height)),
            raw: true,
            capture_time_s: f.info.capture_time_s,
            exposure_s: f.info.exposure_time_s,
        })
    } else {
        let (width, height) = hdrkit_io::image_dimensions(path)?;
        let exif = hdrkit_io::read_exif(path)?;
        Ok(Shot {
            path: path.to_path_buf(),
            camera: exif.camera.unwrap_or_default(),
            size: Some((width, height)),
            raw: false,
            capture_time_s: exif.capture_time_s,
            exposure_s: exif.exposure_time,
        })
    }
}

/// The inputs as a report lists them: path, size and modification time.
fn fingerprint(bracket: &[Shot]) -> serde_json::Value {
    json!(bracket
        .iter()
        .map(|s| {
            let meta = std::fs::metadata(&s.path).ok();
            json!({
                "path": s.path,
                "bytes": meta.as_ref().map(|m| m.len()),
                "modified": meta
                    .and_then(|m| m.modified().ok())
                    .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                    .map(|d| d.as_secs_f64()),
            })
        })
        .collect::<Vec<_>>())
}

/// NAME of a bracket: its first frame's path below `dir`, folders joined by '_', no extension.
fn bracket_name(dir: &Path, first: &Path) -> String {
    let rel = first.strip_prefix(dir).unwrap_or(first).with_extension("");
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("_")
}

/// A response per camera and image size, recovered from the first bracket that needs it.
type Responses = HashMap<(String, usize, usize, u8), hdrkit_core::Response>;

/// Merges one bracket into its radiance map; returns it with the bracket's own report.
fn merge_bracket(
    bracket: &[Shot],
    responses: &mut Responses,
) -> Result<(hdrkit_core::Radiance, serde_json::Value)> {
    if bracket[0].raw {
        let mut frames = bracket
            .iter()
            .map(|s| hdrkit_raw::read_raw_file(&s.path))
            .collect::<hdrkit_raw::Result<Vec<_>>>()?;
        for (f, s) in frames.iter_mut().zip(bracket) {
            if f.info.exposure_time_s.is_none() {
                bail!("{}: the file gives no exposure time", s.path.display());
            }
        }
        let d = hdrkit_raw::develop_bracket(
            &frames,
            &hdrkit_raw::RawMergeOptions::default(),
            &hdrkit_raw::DevelopOptions::default(),
            &hdrkit_core::no_progress,
        )?;
        let report = json!({ "input": "raw", "noise": d.report.noise, "colour": d.transform });
        return Ok((d.radiance, report));
    }
    let list: Vec<(PathBuf, f64)> = bracket
        .iter()
        .map(|s| match s.exposure_s {
            Some(t) => Ok((s.path.clone(), t)),
            None => bail!("{}: no exposure time in its EXIF", s.path.display()),
        })
        .collect::<Result<_>>()?;
    let stack = hdrkit_io::load_stack(&list)?;
    let key = (
        bracket[0].camera.clone(),
        stack.width(),
        stack.height(),
        stack.bits(),
    );
    let reused = responses.contains_key(&key);
    if !reused {
        let done = hdrkit_calibrate::calibrate_with(
            &stack,
            &hdrkit_calibrate::CalibrateOptions::default(),
            &hdrkit_core::no_progress,
        )?;
        responses.insert(key.clone(), done.calibration().response.clone());
    }
    let response = &responses[&key];
    let merged = hdrkit_merge::merge(
        &stack,
        response,
        &hdrkit_merge::MergeMethod::default(),
        None,
        &hdrkit_core::no_progress,
    )?;
    let report = json!({ "input": "images", "response_reused": reused });
    Ok((merged.radiance, report))
}

/// Writes a bracket's map, preview and report.
fn write_bracket(
    out: &Path,
    name: &str,
    radiance: &hdrkit_core::Radiance,
    report: &serde_json::Value,
) -> Result<()> {
    hdrkit_io::write_radiance(&out.join(format!("{name}.exr")), radiance)?;
    let preview = hdrkit_tonemap::tonemap(
        radiance,
        &hdrkit_tonemap::Operator::new(hdrkit_tonemap::OperatorKind::default()),
        None,
    )?
    .encode(8)?;
    hdrkit_io::write_codes(&out.join(format!("{name}.png")), &preview)?;
    // The report last: its presence says the bracket is done.
    let text = format!("{}\n", serde_json::to_string_pretty(report)?);
    hdrkit_io::write_atomic_bytes(&out.join(format!("{name}.json")), text.as_bytes())?;
    Ok(())
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    if !a.dir.is_dir() {
        bail!("{}: not a folder", a.dir.display());
    }
    Outputs::new().with(&a.out, Format::Folder).check(&[])?;
    let mut files = Vec::new();
    shots_in(&a.dir, &a.out, &mut files)?;
    files.sort();
    let mut failures: Vec<String> = Vec::new();
    let mut lines: Vec<serde_json::Value> = Vec::new();
    let mut shots = Vec::new();
    for p in &files {
        match describe(p) {
            Ok(s) => shots.push(s),
            Err(e) => {
                say(format!("skipping {}: {e:#}", p.display()));
                failures.push(p.display().to_string());
                lines.push(json!({ "inputs": [p], "status": "failed", "error": format!("{e:#}") }));
            }
        }
    }
    let opts = GroupOptions {
        max_gap_s: a.max_gap.unwrap_or(GroupOptions::default().max_gap_s),
    };
    let brackets = group_brackets(shots, &opts);
    hdrkit_io::create_output_dir(&a.out)?;
    hdrkit_io::checkpoint_outputs()?;
    let bar = progress_bar(ctx, brackets.len() as u64, "brackets");
    let mut responses = Responses::new();
    let (mut done, mut skipped) = (0usize, 0usize);
    for (i, bracket) in brackets.iter().enumerate() {
        bar.set_position(i as u64);
        let name = bracket_name(&a.dir, &bracket[0].path);
        let inputs = fingerprint(bracket);
        if bracket.len() < 2 {
            say(format!("{name}: a single shot, not a bracket; left out"));
            lines.push(json!({ "name": name, "inputs": inputs, "status": "single" }));
            continue;
        }
        let report_path = a.out.join(format!("{name}.json"));
        let previous: Option<serde_json::Value> = std::fs::read_to_string(&report_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        if previous.as_ref().is_some_and(|p| p["inputs"] == inputs)
            && a.out.join(format!("{name}.exr")).is_file()
        {
            skipped += 1;
            lines.push(json!({ "name": name, "inputs": inputs, "status": "done before" }));
            continue;
        }
        let result = merge_bracket(bracket, &mut responses).and_then(|(map, mut report)| {
            if let Some(o) = report.as_object_mut() {
                o.insert("name".into(), json!(name));
                o.insert("inputs".into(), inputs.clone());
                o.insert("status".into(), json!("merged"));
                o.insert("output".into(), json!(a.out.join(format!("{name}.exr"))));
                o.insert("width".into(), json!(map.width()));
                o.insert("height".into(), json!(map.height()));
            }
            write_bracket(&a.out, &name, &map, &report)?;
            Ok(report)
        });
        match result {
            Ok(report) => {
                hdrkit_io::checkpoint_outputs()?;
                done += 1;
                lines.push(report);
            }
            Err(e) => {
                hdrkit_io::discard_staged_outputs();
                bar.suspend(|| say(format!("{name}: failed: {e:#}")));
                failures.push(name.clone());
                lines.push(json!({ "name": name, "inputs": inputs, "status": "failed", "error": format!("{e:#}") }));
            }
        }
    }
    bar.finish_and_clear();
    if ctx.json {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        for l in &lines {
            let _ = writeln!(out, "{}", serde_json::to_string(l).unwrap_or_default());
        }
    }
    say(format!(
        "{} brackets: {done} merged, {skipped} done before, {} failed, into {}",
        brackets.len(),
        failures.len(),
        a.out.display()
    ));
    if !failures.is_empty() {
        bail!("failed: {}", failures.join(", "));
    }
    Ok(())
}
