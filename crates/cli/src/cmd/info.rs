//! `hdrkit info`: what is in an image file.

use crate::common::{is_picture_file, say, Ctx};
use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_core::stats::Summary;
use serde_json::json;
use std::path::PathBuf;

/// Describe an image: size, channels, value range, dynamic range.
///
/// Prints size, channels, value type, per-channel min/max, luminance percentiles and dynamic range
/// in stops (robust: 1st..99th percentile of positive luminance; full: min positive to max).
/// Camera images (PNG/JPEG/integer TIFF) also show their bit depth and EXIF exposure; camera RAW
/// files (CR2, NEF, ARW, DNG, ...) show the sensor's pattern, levels, exposure, capture time and
/// colour metadata.
///
/// Example: hdrkit info --json scene.exr
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Count NaN/Inf values and summarise the finite ones instead of failing.
    #[arg(long)]
    pub allow_non_finite: bool,
    /// The file.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
}

/// A camera RAW file's metadata (no pixels decoded).
fn raw_info(ctx: &Ctx, p: &std::path::Path) -> Result<()> {
    let shot = hdrkit_raw::read_raw_info(p)?;
    let i = &shot.info;
    let layout = shot.layout.map_or(
        "layout unknown (the image data cannot be read)".to_string(),
        |l| {
            format!(
                "{}x{}, {} Bayer, black {:?}, white {}",
                l.width,
                l.height,
                l.cfa.name(),
                l.black,
                l.white
            )
        },
    );
    say(format!(
        "{}: camera RAW of a {}, {layout}",
        p.display(),
        i.camera()
    ));
    let opt =
        |v: Option<f64>, unit: &str| v.map_or("unknown".to_string(), |v| format!("{v}{unit}"));
    say(format!(
        "  exposure {}, f/{}, ISO {}",
        opt(i.exposure_time_s, " s"),
        opt(i.f_number, ""),
        opt(i.iso, "")
    ));
    if let Some(t) = i.capture_time_s {
        let (when, sub) = hdrkit_io::exif_time_text(t);
        say(format!("  taken {when}.{sub}"));
    }
    ctx.emit(json!({
        "command": "info",
        "input": p,
        "kind": "camera raw",
        "width": shot.layout.map(|l| l.width),
        "height": shot.layout.map(|l| l.height),
        "bayer": shot.layout.map(|l| l.cfa),
        "black_level": shot.layout.map(|l| l.black),
        "white_level": shot.layout.map(|l| l.white),
        "camera": i.camera(),
        "exposure_time_s": i.exposure_time_s,
        "f_number": i.f_number,
        "iso": i.iso,
        "capture_time_s": i.capture_time_s,
        "xyz_to_camera": i.xyz_to_camera,
        "as_shot_neutral": i.as_shot_neutral,
    }));
    Ok(())
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let p = &a.file;
    if hdrkit_raw::is_camera_raw(p) {
        return raw_info(ctx, p);
    }
    // Integer images are camera codes; float TIFFs fall through to the radiance reader.
    let codes = if is_picture_file(p) {
        hdrkit_io::read_codes(p).ok()
    } else {
        None
    };
    let (kind, values, extra) = match codes {
        Some(c) => {
            let exif = hdrkit_io::read_exif(p).unwrap_or_default();
            let extra = json!({
                "bits": c.bits(),
                "exposure_time": exif.exposure_time,
                "f_number": exif.f_number,
                "iso": exif.iso,
            });
            (format!("camera codes, {}-bit", c.bits()), c.values(), extra)
        }
        None => {
            let img = hdrkit_io::read_radiance(p)?;
            let bad = img.count_non_finite();
            if bad > 0 && !a.allow_non_finite {
                hdrkit_io::ensure_finite(p, &img).map_err(|e| {
                    anyhow::anyhow!(
                        "{e} ({bad} non-finite values; --allow-non-finite summarises the rest)"
                    )
                })?;
            }
            let extra = json!({ "non_finite": bad });
            ("radiance, 32-bit float".to_string(), img, extra)
        }
    };
    let (width, height, channels) = (values.width(), values.height(), values.channels());
    let pixels = width * height;
    let summary = Summary::of(&values);
    let per_channel: Vec<_> = summary
        .per_channel
        .iter()
        .map(|(lo, hi)| json!({ "min": lo, "max": hi }))
        .collect();
    let pct = Summary::PERCENTILES;
    let lp = &summary.luminance_percentiles;
    let (robust, full) = (summary.robust_range, summary.full_range);
    let fmt = |x: Option<(f64, f64, f64)>| {
        x.map(|(l, h, s)| format!("{s:.2} stops ({l:.4e} .. {h:.4e})"))
            .unwrap_or("n/a".into())
    };
    say(format!(
        "{}: {width}x{height}, {channels} channel(s), {kind}",
        p.display()
    ));
    for (c, pc) in per_channel.iter().enumerate() {
        say(format!(
            "  channel {c}: min {} max {}",
            pc["min"], pc["max"]
        ));
    }
    if !lp.is_empty() {
        say(format!(
            "  luminance percentiles 1/50/99 %: {:.4e} / {:.4e} / {:.4e}",
            lp[1], lp[3], lp[5]
        ));
    }
    say(format!(
        "  dynamic range: robust {}, full {}",
        fmt(robust),
        fmt(full)
    ));
    ctx.emit(json!({
        "command": "info",
        "file": p,
        "kind": kind,
        "width": width,
        "height": height,
        "channels": channels,
        "pixels": pixels,
        "per_channel": per_channel,
        "luminance_percentiles": pct.iter().zip(lp).map(|(p, v)| json!({ "p": p, "value": v })).collect::<Vec<_>>(),
        "dynamic_range_stops": robust.map(|r| r.2),
        "dynamic_range_stops_full": full.map(|r| r.2),
        "details": extra,
    }));
    Ok(())
}
