//! The real half of the corpus: every multi-exposure stack in `../shared/data`, scored by
//! leave-one-out exposure prediction (no reference map needed).

use crate::pipeline::Pipeline;
use hdrkit_core::{CodeImage, ExposureStack, Frame};
use hdrkit_evaluate::{check_stack, mean_scores, WellExposed};
use serde::Serialize;
use std::path::Path;

/// A named real stack.
pub struct RealStack {
    /// Name in the tables.
    pub name: String,
    /// The frames.
    pub stack: ExposureStack,
    /// Frames left out, with why (e.g. exposures the camera clamped).
    pub dropped: Vec<String>,
}

fn listed(dir: &Path, list: &str, name: &str) -> Result<RealStack, String> {
    let rows = hdrkit_io::read_exposure_list(&dir.join(list)).map_err(|e| e.to_string())?;
    let stack = hdrkit_io::load_stack(&rows).map_err(|e| e.to_string())?;
    Ok(RealStack {
        name: name.to_string(),
        stack,
        dropped: Vec::new(),
    })
}

/// Frobisher's three JPEGs (colour-hdri's test data) with their EXIF times.
fn frobisher(dir: &Path) -> Result<RealStack, String> {
    let rows = ["IMG_2600.jpg", "IMG_2601.jpg", "IMG_2602.jpg"]
        .iter()
        .map(|f| {
            let p = dir.join(f);
            let t = hdrkit_io::read_exif(&p)
                .map_err(|e| e.to_string())?
                .exposure_time
                .ok_or_else(|| format!("{}: no EXIF exposure time", p.display()))?;
            Ok((p, t))
        })
        .collect::<Result<Vec<_>, String>>()?;
    let stack = hdrkit_io::load_stack(&rows).map_err(|e| e.to_string())?;
    Ok(RealStack {
        name: "frobisher (3 JPEGs)".into(),
        stack,
        dropped: Vec::new(),
    })
}

/// Size of the Xie et al. raw frames (8-bit, one polarizer angle, Bayer BG mosaic).
const XIE_SIZE: (usize, usize) = (1224, 1024);

/// One polarizer angle of the Xie et al. exposure sweep as a colour stack: each raw frame's
/// Bayer BG mosaic as a half-resolution RGB image (R, mean of the two G, B per 2×2 cell, rounded).
/// Exposures that record less than 5 % more light than the previous one although their nominal
/// time is ≥ 1.2× longer (the camera clamped them, SOURCE.md) are dropped.
fn xie_angle(dir: &Path, angle: u32) -> Result<RealStack, String> {
    let mut times: Vec<u64> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| {
            let n = e.ok()?.file_name().into_string().ok()?;
            let (t, a) = n.strip_suffix(".raw")?.split_once('_')?;
            (a == angle.to_string()).then(|| t.parse().ok())?
        })
        .collect();
    times.sort_unstable();
    let (w, h) = XIE_SIZE;
    let mut frames: Vec<Frame> = Vec::new();
    let mut dropped = Vec::new();
    for t in times {
        let path = dir.join(format!("{t}_{angle}.raw"));
        let raw = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        if raw.len() != w * h {
            return Err(format!(
                "{}: {} bytes, expected {}",
                path.display(),
                raw.len(),
                w * h
            ));
        }
        let (hw, hh) = (w / 2, h / 2);
        let mut rgb = Vec::with_capacity(hw * hh * 3);
        for y in 0..hh {
            for x in 0..hw {
                let at = |dy: usize, dx: usize| raw[(2 * y + dy) * w + 2 * x + dx] as u16;
                // BG pattern: B at (0,0), G at (0,1) and (1,0), R at (1,1).
                rgb.push(at(1, 1) as u8);
                rgb.push((at(0, 1) + at(1, 0)).div_ceil(2) as u8);
                rgb.push(at(0, 0) as u8);
            }
        }
        let image = CodeImage::from_u8(hw, hh, 3, rgb).map_err(|e| e.to_string())?;
        let name = path.display().to_string();
        if let Some(prev) = frames.last() {
            // Over the values clipped in neither frame, a longer exposure records more light.
            let (mut now, mut before) = (0u64, 0u64);
            for i in 0..image.data().len() {
                let (a, b) = (image.data().get(i), prev.image.data().get(i));
                if a < 255 && b < 255 {
                    now += u64::from(a);
                    before += u64::from(b);
                }
            }
            let time = t as f64 * 1e-6;
            let gain = now as f64 / before.max(1) as f64;
            if time >= 1.2 * prev.time && gain < 1.05 {
                dropped.push(format!(
                    "{name}: records {gain:.3}× the light of the {:.0} µs frame for a nominal {:.2}×: clamped exposure",
                    prev.time * 1e6,
                    time / prev.time
                ));
                continue;
            }
        }
        frames.push(Frame {
            image,
            time: t as f64 * 1e-6,
            name,
        });
    }
    Ok(RealStack {
        name: format!("xie2023 window, {angle}° ({} frames)", frames.len()),
        stack: ExposureStack::new(frames).map_err(|e| e.to_string())?,
        dropped,
    })
}

/// Every real stack under `data` (the `../shared/data` layout); absent folders are skipped and
/// named in the second list.
pub fn corpus(data: &Path) -> (Vec<RealStack>, Vec<String>) {
    let mut out = Vec::new();
    let mut missing = Vec::new();
    let mut add = |what: &str, r: Result<RealStack, String>| match r {
        Ok(s) => out.push(s),
        Err(e) => missing.push(format!("{what}: {e}")),
    };
    add(
        "memorial",
        listed(
            &data.join("debevec_memorial"),
            "exposures.txt",
            "memorial (16 PNGs)",
        ),
    );
    add(
        "opencv",
        listed(
            &data.join("opencv_hdr_testdata/exposures"),
            "exposures.txt",
            "opencv memorial crop (16 PNGs)",
        ),
    );
    add(
        "frobisher",
        frobisher(&data.join("colour_hdri_tests_datasets/frobisher_001")),
    );
    for angle in [0, 45, 90, 135] {
        add(
            "xie2023",
            xie_angle(&data.join("polarization_hdr_xie2023/window"), angle),
        );
    }
    (out, missing)
}

/// One real stack's scores.
#[derive(Clone, Debug, Serialize)]
pub struct StackResult {
    /// Stack name.
    pub stack: String,
    /// Frames scored.
    pub frames: usize,
    /// Per pipeline (in [`crate::pipelines`] order): mean leave-one-out PSNR, dB.
    pub psnr_db: Vec<Option<f64>>,
    /// Per pipeline: why it failed.
    pub failures: Vec<Option<String>>,
    /// What the automatic choice picked on the whole stack.
    pub choice: Option<String>,
    /// Frames left out of the stack, with why.
    pub dropped: Vec<String>,
}

/// Mean leave-one-out PSNR of `pipeline` on `stack` (every frame predicted from the others).
pub fn loo_psnr(pipeline: &Pipeline, stack: &ExposureStack) -> Result<f64, String> {
    let held = check_stack(stack, WellExposed::default(), |sub| {
        pipeline.run(sub).map(|o| (o.response, o.merged.radiance))
    })
    .map_err(|e| e.to_string())?;
    Ok(mean_scores(&held).0)
}

/// Scores every pipeline on `real`.
pub fn score_stack(real: &RealStack, pipelines: &[Pipeline]) -> StackResult {
    let mut psnr_db = Vec::new();
    let mut failures = Vec::new();
    let mut choice = None;
    for p in pipelines {
        match loo_psnr(p, &real.stack) {
            Ok(v) => {
                psnr_db.push(Some(v));
                failures.push(None);
            }
            Err(e) => {
                psnr_db.push(None);
                failures.push(Some(e));
            }
        }
        if matches!(p.calibration, crate::pipeline::Calibration::Auto(_)) {
            choice = p.run(&real.stack).ok().and_then(|o| o.choice);
        }
    }
    StackResult {
        stack: real.name.clone(),
        frames: real.stack.len(),
        psnr_db,
        failures,
        choice,
        dropped: real.dropped.clone(),
    }
}
