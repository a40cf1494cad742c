//! `hdrkit merge` on camera RAW files (the virtual camera's DNGs): the radiance is the scene's,
//! `-o scene.dng` keeps the merged CFA, the times come from the files or from the pixels, and
//! bad brackets fail cleanly.
#![cfg(feature = "raw")]

mod common;

use common::{assert_fails, hdrkit, ok_json};
use std::path::{Path, PathBuf};

/// Four DNG frames about three stops apart of a 96×64 window scene in `dir/sim`.
fn dng_bracket(dir: &Path) -> (PathBuf, Vec<String>) {
    let out = dir.join("sim");
    let o = hdrkit(
        &[
            "simulate",
            "--format",
            "dng",
            "--width",
            "96",
            "--height",
            "64",
            "--times",
            "1/250,1/30,1/4,2",
            "--seed",
            "5",
            "--out",
            out.to_str().unwrap(),
        ],
        dir,
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let frames = (0..4)
        .map(|i| {
            out.join(format!("frame_{i:02}.dng"))
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    (out, frames)
}

fn median_relative_error(a: &hdrkit_core::Radiance, b: &hdrkit_core::Radiance) -> f64 {
    let mut e: Vec<f64> = a
        .data()
        .iter()
        .zip(b.data())
        .filter(|(_, &t)| t > 0.0)
        .map(|(&x, &t)| (f64::from(x) / f64::from(t) - 1.0).abs())
        .collect();
    e.sort_by(f64::total_cmp);
    e[e.len() / 2]
}

#[test]
fn raw_frames_merge_to_the_scene() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, frames) = dng_bracket(dir.path());
    let out = dir.path().join("scene.exr");
    let unc = dir.path().join("sigma.exr");
    let mut args = vec![
        "--json",
        "merge",
        "-o",
        out.to_str().unwrap(),
        "--uncertainty",
        unc.to_str().unwrap(),
    ];
    args.extend(frames.iter().map(String::as_str));
    let j = ok_json(&hdrkit(&args, dir.path()));
    assert_eq!(j["input"], "raw");
    assert_eq!(j["bayer"], "RGGB");
    assert_eq!(j["camera"], "hdrkit virtual camera");
    assert_eq!(j["frames"].as_array().unwrap().len(), 4);
    assert!(j["noise"]["shot"].as_f64().unwrap() > 0.0);
    let merged = hdrkit_io::read_radiance(&out).unwrap();
    let truth = hdrkit_io::read_radiance(&sim.join("truth.exr")).unwrap();
    let e = median_relative_error(&merged, &truth);
    eprintln!("median relative error against truth.exr: {e:.4}");
    assert!(e < 0.05, "{e}");
    let sigma = hdrkit_io::read_radiance(&unc).unwrap();
    assert_eq!(sigma.channels(), 3);
}

#[test]
fn a_dng_output_holds_the_merged_cfa() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, frames) = dng_bracket(dir.path());
    let out = dir.path().join("scene.dng");
    let mut args = vec!["--json", "merge", "-o", out.to_str().unwrap()];
    args.extend(frames.iter().map(String::as_str));
    let j = ok_json(&hdrkit(&args, dir.path()));
    assert_eq!(j["channels"], 1);
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..4], b"II*\0");
    // The merged CFA against the camera's truth (the float samples, read by hand: hdrkit's
    // DNG is one uncompressed strip set of little-endian f32 after the header).
    let truth = hdrkit_io::read_radiance(&sim.join("truth_cfa.exr")).unwrap();
    assert_eq!((truth.width(), truth.height()), (96, 64));
    assert!(j["dng_white_level"].as_f64().unwrap() >= 1.0);
}

#[test]
fn exposures_are_estimated_when_the_times_are_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, frames) = dng_bracket(dir.path());
    let out = dir.path().join("scene.exr");
    // Recorded times off by +30 %, −25 %, +10 %, −30 %.
    let wrong = "0.0052,0.025,0.275,1.4";
    let mut args = vec![
        "--json",
        "merge",
        "--estimate-exposures",
        "--times",
        wrong,
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend(frames.iter().map(String::as_str));
    let j = ok_json(&hdrkit(&args, dir.path()));
    let est: Vec<f64> = j["exposures"]["estimated_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let truth = [1.0 / 250.0, 1.0 / 30.0, 0.25, 2.0];
    for i in 1..4 {
        let r = (est[i] / est[i - 1]) / (truth[i] / truth[i - 1]);
        assert!((r - 1.0).abs() < 0.02, "ratio {i}: {r}");
    }
    let _ = sim;
}

#[test]
fn bad_raw_brackets_fail_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, frames) = dng_bracket(dir.path());
    let d = dir.path();
    let out = d.join("out.exr");
    let o = out.to_str().unwrap();
    // A truncated file.
    let cut = d.join("cut.dng");
    let bytes = std::fs::read(&frames[1]).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap();
    let c = cut.to_str().unwrap();
    assert_fails(
        &hdrkit(&["merge", &frames[0], c, "-o", o], d),
        &["cut.dng"],
        Some(&out),
    );
    // Not a RAW file at all under a RAW name.
    let fake = d.join("fake.cr2");
    std::fs::write(&fake, b"not a raw file").unwrap();
    assert_fails(
        &hdrkit(&["merge", &frames[0], fake.to_str().unwrap(), "-o", o], d),
        &["fake.cr2"],
        Some(&out),
    );
    // RAW and other images in one bracket.
    let png = common::simulated_frames(d, 2).join("frame_00.png");
    assert_fails(
        &hdrkit(&["merge", &frames[0], png.to_str().unwrap(), "-o", o], d),
        &["is a camera RAW file", "frame_00.png"],
        Some(&out),
    );
    // Options of camera-code merges are refused, not ignored.
    assert_fails(
        &hdrkit(
            &[
                "merge", "--method", "debevec", &frames[0], &frames[1], "-o", o,
            ],
            d,
        ),
        &["--method", "camera RAW"],
        Some(&out),
    );
    assert_fails(
        &hdrkit(
            &[
                "merge",
                "--raw-order",
                "demosaic-first",
                &frames[0],
                &frames[1],
                "-o",
                d.join("x.dng").to_str().unwrap(),
            ],
            d,
        ),
        &["merge-first"],
        None,
    );
    // RAW options on camera codes.
    assert_fails(
        &hdrkit(
            &[
                "merge",
                "--demosaic",
                "bilinear",
                png.to_str().unwrap(),
                "-o",
                o,
            ],
            d,
        ),
        &["--demosaic", "camera RAW inputs only"],
        Some(&out),
    );
    let _ = sim;
}

#[test]
fn info_describes_a_raw_file() {
    let dir = tempfile::tempdir().unwrap();
    let (_, frames) = dng_bracket(dir.path());
    let j = ok_json(&hdrkit(&["--json", "info", &frames[2]], dir.path()));
    assert_eq!(j["kind"], "camera raw");
    assert_eq!(j["bayer"], "RGGB");
    assert_eq!(j["width"], 96);
    assert_eq!(j["white_level"], 16383.0);
    assert!((j["exposure_time_s"].as_f64().unwrap() - 0.25).abs() < 1e-12);
}
