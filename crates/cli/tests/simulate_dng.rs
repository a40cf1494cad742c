//! `hdrkit simulate --format dng`: the RAW virtual camera's files, their levels and CFA, the scale
//! contract against truth_cfa.exr, and the options that do not apply to a format.

mod common;

use common::{assert_fails, hdrkit, ok_json};
use std::path::Path;

/// What the test needs of a DNG, read from IFD 0 by hand (the `image` crate does not decode CFA
/// data): little-endian, uncompressed 16-bit strips, as hdrkit writes.
struct Dng {
    width: usize,
    height: usize,
    photometric: u32,
    bits: u32,
    cfa: Vec<u32>,
    black: Vec<f64>,
    white: u32,
    codes: Vec<u16>,
}

fn read_dng(path: &Path) -> Dng {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..4], b"II*\0", "{}", path.display());
    let u16_at = |i: usize| u32::from(u16::from_le_bytes([b[i], b[i + 1]]));
    let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
    let ifd = u32_at(4) as usize;
    let mut tags = std::collections::HashMap::new();
    for e in (0..u16_at(ifd) as usize).map(|i| ifd + 2 + 12 * i) {
        let (ty, count) = (u16_at(e + 2), u32_at(e + 4) as usize);
        let size = match ty {
            1 | 2 => 1,
            3 => 2,
            4 => 4,
            5 | 10 => 8,
            _ => panic!("unexpected field type {ty}"),
        };
        let at = if size * count <= 4 {
            e + 8
        } else {
            u32_at(e + 8) as usize
        };
        let values: Vec<f64> = (0..count)
            .map(|k| match ty {
                1 | 2 => f64::from(b[at + k]),
                3 => f64::from(u16_at(at + 2 * k)),
                4 => f64::from(u32_at(at + 4 * k)),
                5 => f64::from(u32_at(at + 8 * k)) / f64::from(u32_at(at + 8 * k + 4)),
                _ => {
                    f64::from(u32_at(at + 8 * k) as i32) / f64::from(u32_at(at + 8 * k + 4) as i32)
                }
            })
            .collect();
        tags.insert(u16_at(e), values);
    }
    let one = |t: u32| tags[&t][0] as u32;
    let mut codes = Vec::new();
    for (&off, &len) in tags[&273].iter().zip(&tags[&279]) {
        let (off, len) = (off as usize, len as usize);
        codes.extend(
            b[off..off + len]
                .chunks_exact(2)
                .map(|c| u16::from_le_bytes([c[0], c[1]])),
        );
    }
    Dng {
        width: one(256) as usize,
        height: one(257) as usize,
        photometric: one(262),
        bits: one(258),
        cfa: tags[&33422].iter().map(|&v| v as u32).collect(),
        black: tags[&50714].clone(),
        white: one(50717),
        codes,
    }
}

fn times(list: &Path) -> Vec<(String, f64)> {
    std::fs::read_to_string(list)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let (n, t) = l.split_once(' ').unwrap();
            (n.to_string(), t.parse().unwrap())
        })
        .collect()
}

#[test]
fn dng_frames_follow_the_scale_contract() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let out = d.join("raw");
    let j = ok_json(&hdrkit(
        &[
            "--json",
            "simulate",
            "--format",
            "dng",
            "--frames",
            "3",
            "--width",
            "64",
            "--height",
            "48",
            "--full-well",
            "0",
            "--out",
            out.to_str().unwrap(),
        ],
        d,
    ));
    for f in [
        "frame_00.dng",
        "frame_01.dng",
        "frame_02.dng",
        "exposures.txt",
        "truth.exr",
        "truth_cfa.exr",
        "noise.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(!out.join("response_true.csv").exists());
    assert_eq!(j["format"], "dng");
    assert_eq!(j["bayer"], "RGGB");
    assert_eq!(j["bits"], 14);
    assert_eq!(
        (j["black_level"].as_u64(), j["white_level"].as_u64()),
        (Some(512), Some(16383))
    );
    let step = 1.0 / (16383.0 - 512.0);
    assert_eq!(j["noise"]["step"].as_f64(), Some(step));
    // Full well 0: a noiseless sensor.
    assert_eq!(j["noise"]["shot"].as_f64(), Some(0.0));
    let noise: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("noise.json")).unwrap()).unwrap();
    assert_eq!(noise, j["noise"]);

    let scene = hdrkit_io::read_radiance(&out.join("truth.exr")).unwrap();
    assert_eq!(
        (scene.width(), scene.height(), scene.channels()),
        (64, 48, 3)
    );
    let cfa = hdrkit_io::read_radiance(&out.join("truth_cfa.exr")).unwrap();
    assert_eq!((cfa.width(), cfa.height(), cfa.channels()), (64, 48, 1));
    let list = times(&out.join("exposures.txt"));
    assert_eq!(list.len(), 3);
    let mut compared = 0;
    for (name, t) in &list {
        let dng = read_dng(&out.join(name));
        assert_eq!((dng.width, dng.height, dng.bits), (64, 48, 16));
        assert_eq!(dng.photometric, 32803);
        assert_eq!(dng.cfa, [0, 1, 1, 2]);
        assert_eq!(dng.black, [512.0; 4]);
        assert_eq!(dng.white, 16383);
        assert_eq!(dng.codes.len(), 64 * 48);
        // A noiseless merge of one frame gives back the CFA radiance, to half a code.
        for (&z, &m) in dng.codes.iter().zip(cfa.data()) {
            if z > 512 && z < 16383 {
                let v = (f64::from(z) - 512.0) / (16383.0 - 512.0) / t;
                let tol = 0.5 * step / t + 1e-6 * f64::from(m);
                assert!((v - f64::from(m)).abs() <= tol, "{name}: {v} vs {m}");
                compared += 1;
            }
        }
        #[cfg(feature = "raw")]
        {
            let frame = hdrkit_raw::read_raw_file(&out.join(name)).unwrap();
            assert_eq!(frame.data, dng.codes, "{name}");
            assert_eq!(frame.cfa, hdrkit_raw::Bayer::RGGB);
            assert_eq!((frame.black, frame.white), ([512.0; 4], 16383.0));
            assert_eq!(
                frame
                    .info
                    .exposure_time_s
                    .map(|e| (e / t - 1.0).abs() < 1e-9),
                Some(true)
            );
        }
    }
    assert!(compared > 64 * 48, "too few unclipped sites: {compared}");
}

#[test]
fn dng_options_set_the_pattern_and_levels() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let out = d.join("raw12");
    let j = ok_json(&hdrkit(
        &[
            "--json",
            "simulate",
            "--format",
            "dng",
            "--bayer",
            "gbrg",
            "--bits",
            "12",
            "--black-level",
            "200",
            "--times",
            "0.01,0.1",
            "--width",
            "32",
            "--height",
            "16",
            "--out",
            out.to_str().unwrap(),
        ],
        d,
    ));
    assert_eq!(j["bayer"], "GBRG");
    assert_eq!(j["noise"]["shot"].as_f64(), Some(1.0 / 20_000.0));
    let dng = read_dng(&out.join("frame_01.dng"));
    assert_eq!(dng.cfa, [1, 2, 0, 1]);
    assert_eq!(dng.black, [200.0; 4]);
    assert_eq!(dng.white, 4095);
    assert!(dng.codes.iter().all(|&z| z <= 4095));
    // The default black level scales with the bits.
    let out = d.join("raw10");
    let j = ok_json(&hdrkit(
        &[
            "--json",
            "simulate",
            "--format",
            "dng",
            "--bits",
            "10",
            "--frames",
            "2",
            "--width",
            "16",
            "--height",
            "16",
            "--out",
            out.to_str().unwrap(),
        ],
        d,
    ));
    assert_eq!(
        (j["black_level"].as_u64(), j["white_level"].as_u64()),
        (Some(32), Some(1023))
    );
}

#[test]
fn options_of_the_other_format_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let out = d.join("x");
    let o = out.to_str().unwrap();
    let small = ["--width", "16", "--height", "16", "--frames", "2"];
    let run = |args: &[&str]| {
        let mut v = vec!["simulate"];
        v.extend_from_slice(&small);
        v.extend_from_slice(args);
        v.extend_from_slice(&["--out", o]);
        hdrkit(&v, d)
    };
    assert_fails(
        &run(&["--curve", "srgb", "--format", "dng"]),
        &["--curve"],
        Some(&out),
    );
    assert_fails(
        &run(&["--format", "dng", "--bits", "8"]),
        &["--bits", "10..=16"],
        Some(&out),
    );
    assert_fails(&run(&["--bayer", "GRBG"]), &["--bayer", "dng"], Some(&out));
    assert_fails(
        &run(&["--black-level", "64"]),
        &["--black-level", "dng"],
        Some(&out),
    );
    assert_fails(
        &run(&["--format", "dng", "--black-level", "9000"]),
        &["--black-level", "middle code"],
        Some(&out),
    );
    // A PNG stack is as it was: 8 bits by default, its response, no RAW files.
    let j = ok_json(&hdrkit(
        &[
            "--json", "simulate", "--width", "16", "--height", "16", "--frames", "2", "--out", o,
        ],
        d,
    ));
    assert_eq!(
        (j["format"].as_str(), j["bits"].as_u64()),
        (Some("png"), Some(8))
    );
    assert!(out.join("frame_00.png").is_file() && out.join("response_true.csv").is_file());
    assert!(!out.join("truth_cfa.exr").exists());
}
