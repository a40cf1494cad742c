//! `hdrkit batch`: a folder of ten RAW brackets of the virtual camera under shuffled names, one
//! file corrupt, is grouped by capture time, nine results are written and the bad bracket is
//! named; a second run does no work.
#![cfg(feature = "raw")]

mod common;

use common::{hdrkit, stderr};
use hdrkit_raw::dng::write_dng;
use hdrkit_simulate::{RawCamera, Scene};
use std::path::Path;

/// Ten brackets (3 to 5 frames, two stops apart, three scenes) shot 100 s apart, frames 0.3 s
/// apart, named by a scrambled number so that name order says nothing. Returns the file of
/// bracket 4, frame 1.
fn shoot(dir: &Path) -> std::path::PathBuf {
    let camera = RawCamera::default();
    let mut victim = None;
    for k in 0..10u64 {
        let scene = [Scene::Window, Scene::Ramp, Scene::Chart][k as usize % 3]
            .render(64, 48, 3)
            .unwrap();
        let peak = f64::from(scene.data().iter().fold(0f32, |m, &v| m.max(v)));
        let n = 3 + (k as usize % 3);
        let times: Vec<f64> = (0..n).map(|i| 0.8 / peak * 4f64.powi(i as i32)).collect();
        for (i, mut f) in camera
            .render_stack(&scene, &times)
            .unwrap()
            .into_iter()
            .enumerate()
        {
            f.info.capture_time_s = Some(1.8e9 + 100.0 * k as f64 + 0.3 * i as f64);
            let name = format!("IMG_{:04}.dng", (k * 7919 + i as u64 * 104_729) % 10_000);
            let path = dir.join(name);
            write_dng(&path, &f.dng()).unwrap();
            if (k, i) == (4, 1) {
                victim = Some(path);
            }
        }
    }
    victim.unwrap()
}

/// Corrupts a DNG's pixel data the way a cut-off copy does (the strips point past the end of
/// the file) while its header and metadata stay readable.
fn corrupt_strips(path: &Path) {
    let mut b = std::fs::read(path).unwrap();
    let u16_at = |b: &[u8], i: usize| u16::from_le_bytes([b[i], b[i + 1]]) as usize;
    let u32_at = |b: &[u8], i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap()) as usize;
    let ifd = u32_at(&b, 4);
    for e in (0..u16_at(&b, ifd)).map(|i| ifd + 2 + 12 * i) {
        if u16_at(&b, e) == 273 {
            let (count, at) = (u32_at(&b, e + 4), e + 8);
            let at = if count == 1 { at } else { u32_at(&b, at) };
            let past = (b.len() as u32 + 1_000_000).to_le_bytes();
            b[at..at + 4].copy_from_slice(&past);
        }
    }
    std::fs::write(path, b).unwrap();
}

#[test]
fn a_folder_of_brackets_is_merged_once() {
    let dir = tempfile::tempdir().unwrap();
    let shots = dir.path().join("shots");
    std::fs::create_dir(&shots).unwrap();
    let victim = shoot(&shots);
    corrupt_strips(&victim);
    let out = dir.path().join("merged");
    let o = hdrkit(
        &[
            "--json",
            "batch",
            shots.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    let e = stderr(&o);
    assert!(
        !o.status.success(),
        "a failed bracket must fail the run: {e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let merged: Vec<&serde_json::Value> =
        lines.iter().filter(|l| l["status"] == "merged").collect();
    let failed: Vec<&serde_json::Value> =
        lines.iter().filter(|l| l["status"] == "failed").collect();
    assert_eq!(merged.len(), 9, "{e}");
    assert_eq!(failed.len(), 1, "{e}");
    let victim_name = victim.file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        failed[0]["error"].as_str().unwrap().contains(&victim_name),
        "{:?}",
        failed[0]
    );
    assert!(e.contains(&victim_name), "{e}");
    // Frame counts as shot (3, 4, 5, 3, ...; the failed bracket had 4).
    let mut counts: Vec<usize> = merged
        .iter()
        .map(|l| l["inputs"].as_array().unwrap().len())
        .collect();
    counts.sort();
    assert_eq!(counts, vec![3, 3, 3, 3, 4, 4, 5, 5, 5], "{e}");
    let exr = std::fs::read_dir(&out)
        .unwrap()
        .filter(|f| {
            f.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "exr")
        })
        .count();
    assert_eq!(exr, 9);
    // Again: nothing to do but the failed bracket.
    let again = hdrkit(
        &[
            "--json",
            "batch",
            shots.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&again.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        lines
            .iter()
            .filter(|l| l["status"] == "done before")
            .count(),
        9,
        "{}",
        stderr(&again)
    );
    assert_eq!(lines.iter().filter(|l| l["status"] == "merged").count(), 0);
    assert!(
        stderr(&again).contains("9 done before"),
        "{}",
        stderr(&again)
    );
}
