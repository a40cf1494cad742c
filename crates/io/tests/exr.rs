//! OpenEXR: every sample image either decodes or is reported unsupported; sizes against the
//! data manifest; round trips in f32 (exact) and f16 (half precision); channel rules.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use hdrkit_core::Radiance;
use hdrkit_io::{read_radiance, write_radiance, write_radiance_with, IoError, WriteOptions};

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            walk(&p, out);
        } else if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
            out.push(p);
        }
    }
}

/// `info` column of the shared data MANIFEST.tsv, by path relative to the data folder.
fn manifest(data: &Path) -> HashMap<String, String> {
    let text = std::fs::read_to_string(data.join("MANIFEST.tsv")).unwrap_or_default();
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            (f.len() >= 4).then(|| (f[0].to_string(), f[3].to_string()))
        })
        .collect()
}

/// Files the `exr` crate cannot read, with the reason: OpenEXR's luminance/chroma images store
/// RY/BY subsampled 2×2, which the crate rejects ("channel subsampling not supported yet").
fn expected_unsupported(info: &str) -> bool {
    info.contains("ch=BY,RY,Y")
}

#[test]
fn every_sample_decodes_or_is_unsupported() {
    let Some(dir) = hdrkit_core::testdata::dir("openexr_images") else {
        return;
    };
    let data = dir.parent().unwrap().to_path_buf();
    let info = manifest(&data);
    let mut files = Vec::new();
    walk(&dir, &mut files);
    if let Some(c) = hdrkit_core::testdata::dir("colour_hdri_tests_datasets") {
        walk(&c, &mut files);
    }
    files.sort();
    assert!(files.len() >= 30, "{} files", files.len());
    let (mut decoded, mut unsupported, mut checked_sizes) = (0, 0, 0);
    for f in &files {
        let rel = f
            .strip_prefix(&data)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let meta = info.get(&rel).cloned().unwrap_or_default();
        match read_radiance(f) {
            Ok(img) => {
                decoded += 1;
                assert!(matches!(img.channels(), 1 | 3), "{rel}");
                assert!(
                    !expected_unsupported(&meta),
                    "{rel} decoded although {meta}"
                );
                // MANIFEST info looks like "EXR 610x406 ch=RGB".
                if let Some(size) = meta.split_whitespace().nth(1) {
                    let (w, h) = size.split_once('x').unwrap();
                    assert_eq!(
                        (img.width(), img.height()),
                        (w.parse().unwrap(), h.parse().unwrap()),
                        "{rel}: {meta}"
                    );
                    checked_sizes += 1;
                }
                if meta.contains("ch=Y") && !meta.contains("RY") {
                    assert_eq!(img.channels(), 1, "{rel}");
                }
                if meta.contains("ch=RGB") {
                    assert_eq!(img.channels(), 3, "{rel}");
                }
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains("unsupported"), "{rel}: {msg}");
                assert!(
                    msg.contains(f.file_name().unwrap().to_str().unwrap()),
                    "{msg}"
                );
                assert!(
                    expected_unsupported(&meta),
                    "{rel} ({meta}) unexpectedly unsupported: {msg}"
                );
                unsupported += 1;
            }
        }
    }
    eprintln!("{decoded} decoded, {unsupported} unsupported, {checked_sizes} sizes checked");
    assert!(decoded >= 25 && checked_sizes >= 25, "{decoded} decoded");
}

#[test]
fn sample_values() {
    let Some(dir) = hdrkit_core::testdata::dir("openexr_images") else {
        return;
    };
    // Tiled, max 685 (SOURCE.md).
    let gg = read_radiance(&dir.join("Tiles/GoldenGate.exr")).unwrap();
    assert_eq!((gg.width(), gg.height(), gg.channels()), (1262, 860, 3));
    let max = gg.data().iter().copied().fold(0f32, f32::max);
    assert!((600.0..800.0).contains(&max), "{max}");
    // Only a G channel, float32 up to 1.7e38: R and B are filled with 0.
    let wf = read_radiance(&dir.join("TestImages/WideFloatRange.exr")).unwrap();
    assert_eq!(wf.channels(), 3);
    assert!(wf
        .data()
        .chunks_exact(3)
        .all(|p| p[0] == 0.0 && p[2] == 0.0));
    let gmax = wf.data().iter().copied().fold(0f32, f32::max);
    assert!(gmax > 1.6e38, "{gmax}");
    // NaN/Inf are returned as stored and caught by ensure_finite.
    let p = dir.join("TestImages/BrightRingsNanInf.exr");
    let nan = read_radiance(&p).unwrap();
    let e = hdrkit_io::ensure_finite(&p, &nan).unwrap_err();
    assert!(
        matches!(e, IoError::NonFinite { .. }) && e.to_string().contains("BrightRingsNanInf"),
        "{e}"
    );
    hdrkit_io::ensure_finite(
        &p,
        &read_radiance(&dir.join("TestImages/BrightRings.exr")).unwrap(),
    )
    .unwrap();
    // Mip-mapped: the largest level.
    let b = read_radiance(&dir.join("MultiResolution/Bonita.exr")).unwrap();
    assert_eq!((b.width(), b.height()), (550, 832));
}

fn test_image(w: usize, h: usize, c: usize) -> Radiance {
    let data = (0..w * h * c)
        .map(|i| ((i as f32) * 0.731).sin() * 10f32.powi((i % 9) as i32 - 4) + (i % 5) as f32)
        .collect();
    Radiance::from_vec(w, h, c, data).unwrap()
}

#[test]
fn round_trip_f32_exact_and_f16_within_half_precision() {
    let d = tempfile::tempdir().unwrap();
    for c in [1, 3] {
        let img = test_image(37, 23, c);
        let p = d.path().join(format!("rt{c}.exr"));
        write_radiance(&p, &img).unwrap();
        assert_eq!(read_radiance(&p).unwrap(), img, "f32, {c} channels");

        let p = d.path().join(format!("rt{c}_half.EXR"));
        write_radiance_with(&p, &img, &WriteOptions { exr_half: true }).unwrap();
        let back = read_radiance(&p).unwrap();
        assert_eq!((back.width(), back.height(), back.channels()), (37, 23, c));
        for (&a, &b) in back.data().iter().zip(img.data()) {
            // Half: 11 significant bits (relative 2^-11 after rounding), subnormals below 6.1e-5
            // with an absolute step of 6e-8.
            assert!((a - b).abs() <= b.abs() / 2048.0 + 3e-8, "{b} -> {a}");
        }
    }
}

#[test]
fn non_finite_values_are_stored_as_is() {
    let d = tempfile::tempdir().unwrap();
    let img = Radiance::from_vec(
        2,
        1,
        3,
        vec![f32::NAN, f32::INFINITY, -1.0, f32::NEG_INFINITY, 0.0, 1e6],
    )
    .unwrap();
    let p = d.path().join("nf.exr");
    write_radiance(&p, &img).unwrap();
    let back = read_radiance(&p).unwrap();
    assert!(back.data()[0].is_nan());
    assert_eq!(&back.data()[1..], &img.data()[1..]);
    // 1e6 does not fit half precision: refused, naming the pixel, and the file is untouched.
    let e = write_radiance_with(&p, &img, &WriteOptions { exr_half: true }).unwrap_err();
    assert!(matches!(e, IoError::Encode { .. }), "{e}");
    assert!(
        e.to_string().contains("65504") && e.to_string().contains("(1, 0)"),
        "{e}"
    );
    assert_eq!(read_radiance(&p).unwrap().data()[5], 1e6);
    // Non-finite values alone are stored as they are.
    let nf = Radiance::from_vec(1, 1, 3, vec![f32::NAN, f32::INFINITY, 1.0]).unwrap();
    write_radiance_with(&p, &nf, &WriteOptions { exr_half: true }).unwrap();
    assert_eq!(read_radiance(&p).unwrap().data()[1], f32::INFINITY);
}

#[test]
fn bad_exr_input() {
    let d = tempfile::tempdir().unwrap();
    let img = test_image(64, 40, 3);
    let full = d.path().join("full.exr");
    write_radiance(&full, &img).unwrap();
    let bytes = std::fs::read(&full).unwrap();
    for cut in [bytes.len() - 10, bytes.len() / 2, 300, 40, 3] {
        let p = d.path().join(format!("cut{cut}.exr"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let e = read_radiance(&p).unwrap_err();
        assert!(e.to_string().contains(&format!("cut{cut}.exr")), "{e}");
        assert!(
            matches!(e, IoError::Decode { .. } | IoError::Unsupported { .. }),
            "{cut}: {e}"
        );
    }
    let p = d.path().join("text.exr");
    std::fs::write(&p, b"this is not an image\n").unwrap();
    assert!(matches!(
        read_radiance(&p).unwrap_err(),
        IoError::Decode { .. }
    ));
    // 2 channels cannot be written.
    let two = Radiance::from_vec(2, 2, 2, vec![0.0; 8]).unwrap();
    let e = write_radiance(&d.path().join("two.exr"), &two).unwrap_err();
    assert!(matches!(e, IoError::Encode { .. }), "{e}");
    assert!(!d.path().join("two.exr").exists());
}

/// A full-resolution luminance/chroma file (written here with the exr crate) is converted to RGB
/// with OpenEXR's formulas.
#[test]
fn full_resolution_luminance_chroma_is_converted() {
    use exr::prelude::*;
    let (w, h) = (4usize, 3usize);
    let rgb: Vec<[f32; 3]> = (0..w * h)
        .map(|i| [0.1 + i as f32 * 0.3, 0.5, 2.0 - i as f32 * 0.1])
        .collect();
    let wts = [0.212_639f32, 0.715_169, 0.072_192];
    let y: Vec<f32> = rgb
        .iter()
        .map(|p| wts[0] * p[0] + wts[1] * p[1] + wts[2] * p[2])
        .collect();
    let ry: Vec<f32> = rgb.iter().zip(&y).map(|(p, y)| (p[0] - y) / y).collect();
    let by: Vec<f32> = rgb.iter().zip(&y).map(|(p, y)| (p[2] - y) / y).collect();
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![
        AnyChannel::new("Y", FlatSamples::F32(y)),
        AnyChannel::new("RY", FlatSamples::F32(ry)),
        AnyChannel::new("BY", FlatSamples::F32(by)),
    ]));
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("yc.exr");
    Image::from_channels((w, h), channels)
        .write()
        .to_file(&p)
        .unwrap();
    let img = read_radiance(&p).unwrap();
    assert_eq!(img.channels(), 3);
    for (got, want) in img.data().chunks_exact(3).zip(&rgb) {
        for c in 0..3 {
            assert!(
                (got[c] - want[c]).abs() < 1e-4 * (1.0 + want[c]),
                "{got:?} vs {want:?}"
            );
        }
    }
}

/// Damaged EXR files (bytes changed in the header and data) give errors or images, never a
/// panic through `read_radiance` (the `exr` crate is wrapped in `catch_unwind`).
#[test]
fn mutated_exr_never_panics() {
    let d = tempfile::tempdir().unwrap();
    let full = d.path().join("m.exr");
    write_radiance(&full, &test_image(16, 8, 3)).unwrap();
    let base = std::fs::read(&full).unwrap();
    let mut seed = 0x1234_5678_9abc_def1u64;
    let p = d.path().join("mut.exr");
    for _ in 0..300 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let mut f = base.clone();
        let i = (seed as usize) % f.len();
        f[i] = (seed >> 32) as u8;
        std::fs::write(&p, &f).unwrap();
        if let Err(e) = read_radiance(&p) {
            assert!(e.to_string().contains("mut.exr"), "{e}");
        }
    }
}

/// A small file whose data window claims 60000×60000 pixels is refused from its header, before
/// the decoder reserves memory for it.
#[test]
fn huge_data_windows_are_refused_before_allocating() {
    let d = tempfile::tempdir().unwrap();
    let full = d.path().join("small.exr");
    write_radiance(&full, &test_image(16, 8, 3)).unwrap();
    let mut bytes = std::fs::read(&full).unwrap();
    let key = b"dataWindow\0box2i\0";
    let at = bytes
        .windows(key.len())
        .position(|w| w == key)
        .expect("a data window")
        + key.len()
        + 4;
    // box2i: xMin, yMin, xMax, yMax.
    bytes[at + 8..at + 12].copy_from_slice(&59_999i32.to_le_bytes());
    bytes[at + 12..at + 16].copy_from_slice(&59_999i32.to_le_bytes());
    let p = d.path().join("huge.exr");
    std::fs::write(&p, &bytes).unwrap();
    let e = read_radiance(&p).unwrap_err().to_string();
    assert!(e.contains("huge.exr") && e.contains("limit"), "{e}");
}
