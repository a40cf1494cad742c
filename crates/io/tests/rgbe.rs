//! Radiance RGBE: reference decodings, Debevec's memorial.hdr, header and scanline variants,
//! orientations, round trips, the writer's non-finite policy, and bad input.

use std::path::Path;

use hdrkit_core::Radiance;
use hdrkit_io::{read_radiance, rgbe, tiff_float, write_radiance, IoError};

/// Largest |ours − reference| over a pixel, relative to that pixel's largest reference component.
fn worst_relative(ours: &[f32], reference: &[f32], channels: usize) -> f64 {
    ours.chunks_exact(channels)
        .zip(reference.chunks_exact(channels))
        .map(|(a, b)| {
            let m = b.iter().fold(0f64, |m, &v| m.max(f64::from(v).abs()));
            let d = a.iter().zip(b).fold(0f64, |d, (&x, &y)| {
                d.max((f64::from(x) - f64::from(y)).abs())
            });
            if m == 0.0 {
                d
            } else {
                d / m
            }
        })
        .fold(0.0, f64::max)
}

/// Tolerance: RGBE keeps 8 mantissa bits for the largest component (≥ 128), so one step is at
/// most 1/128 of it; our decoding equals image-rs's exactly, so we require identity, and report
/// the relative difference (which must be within 1/128) if not.
#[test]
fn image_rs_images_match_their_references() {
    let Some(dir) = hdrkit_core::testdata::dir("image-rs_hdr") else {
        return;
    };
    let mut n = 0;
    for entry in std::fs::read_dir(dir.join("images")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "hdr") {
            continue;
        }
        let name = path.file_name().unwrap().to_str().unwrap();
        // Also exercises the float TIFF reader (deflate + floating-point predictor).
        let reference =
            tiff_float::read_tiff_float(&dir.join("reference").join(format!("{name}.tiff")))
                .unwrap();
        let ours = read_radiance(&path).unwrap();
        assert_eq!(
            (ours.width(), ours.height(), ours.channels()),
            (reference.width(), reference.height(), 3),
            "{name}"
        );
        let worst = worst_relative(ours.data(), reference.data(), 3);
        assert!(
            worst <= 1.0 / 128.0,
            "{name}: worst relative difference {worst}"
        );
        assert_eq!(
            ours.data(),
            reference.data(),
            "{name}: worst relative difference {worst}"
        );
        n += 1;
    }
    assert_eq!(n, 4, "image1, old-rle, rgbr4x4 and scale");
}

#[test]
fn scale_hdr_reaches_the_top_exponent() {
    let Some(dir) = hdrkit_core::testdata::dir("image-rs_hdr") else {
        return;
    };
    let img = read_radiance(&dir.join("images/scale.hdr")).unwrap();
    let max = img.data().iter().copied().fold(0f32, f32::max);
    assert!((max / 1.695e38 - 1.0).abs() < 1e-3, "{max}");
    assert!(img.data().iter().all(|v| v.is_finite()));
}

#[test]
fn debevec_memorial_decodes() {
    let Some(dir) = hdrkit_core::testdata::dir("debevec_memorial") else {
        return;
    };
    let path = dir.join("memorial.hdr");
    let t = std::time::Instant::now();
    let img = read_radiance(&path).unwrap();
    let ms = t.elapsed().as_secs_f64() * 1e3;
    eprintln!("memorial.hdr decoded in {ms:.1} ms");
    assert_eq!((img.width(), img.height(), img.channels()), (512, 768, 3));
    let max = img.data().iter().copied().fold(0f32, f32::max);
    assert!((max - 274.0).abs() < 1.0, "max {max}");
    assert!(img.data().iter().all(|v| v.is_finite() && *v >= 0.0));
    // Generous bound (the machine may be busy): milliseconds are expected.
    assert!(ms < 2000.0, "{ms} ms");
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn test_image(w: usize, h: usize, c: usize) -> Radiance {
    let data = (0..w * h * c)
        .map(|i| {
            let x = i as f32;
            // Spans many exponents, with exact zeros too.
            if i % 17 == 0 {
                0.0
            } else {
                (x * 0.37).sin().abs() * 10f32.powi((i % 13) as i32 - 6)
            }
        })
        .collect();
    Radiance::from_vec(w, h, c, data).unwrap()
}

/// Round trip within RGBE precision: |error| ≤ half a step of the pixel's largest component
/// (rounding to nearest), i.e. ≤ 1/256 of it.
#[test]
fn round_trip_within_rgbe_precision() {
    let d = tmp();
    for (w, h) in [(64, 9), (5, 3), (8, 2), (40000, 1), (32767, 1)] {
        let img = test_image(w, h, 3);
        let p = d.path().join(format!("rt_{w}x{h}.hdr"));
        write_radiance(&p, &img).unwrap();
        let back = read_radiance(&p).unwrap();
        assert_eq!((back.width(), back.height(), back.channels()), (w, h, 3));
        let worst = worst_relative(back.data(), img.data(), 3);
        assert!(worst <= 1.0 / 256.0 + 1e-7, "{w}x{h}: {worst}");
    }
    // Values representable exactly (integers up to 255, [0, 1] steps of 1/128) come back exactly.
    let exact = Radiance::from_vec(9, 1, 3, (0..27).map(|i| i as f32).collect()).unwrap();
    let p = d.path().join("exact.HDR");
    write_radiance(&p, &exact).unwrap();
    assert_eq!(read_radiance(&p).unwrap(), exact);
}

#[test]
fn grey_is_written_as_equal_rgb() {
    let d = tmp();
    let img = Radiance::from_vec(3, 2, 1, vec![0.0, 1.0, 2.0, 0.25, 100.0, 3.0]).unwrap();
    let p = d.path().join("grey.pic");
    write_radiance(&p, &img).unwrap();
    let back = read_radiance(&p).unwrap();
    assert_eq!(back.channels(), 3);
    for (px, &v) in back.data().chunks_exact(3).zip(img.data()) {
        assert_eq!(px, [v, v, v]);
    }
}

/// Writer policy: negative, −∞ and NaN → 0; +∞ and anything above 255·2^119 → the largest RGBE
/// value (≈ 1.69e38, finite).
#[test]
fn writer_non_finite_policy() {
    let d = tmp();
    let data = vec![
        f32::NAN,
        1.0,
        2.0,
        f32::NAN,
        0.0,
        0.5,
        f32::INFINITY,
        0.0,
        0.0,
        f32::MAX,
        1.0,
        1.0,
    ];
    let img = Radiance::from_vec(4, 1, 3, data.clone()).unwrap();
    let p = d.path().join("nonfinite.hdr");
    // RGBE has no sign: negative values (−∞ too) are refused, naming the pixel.
    for bad in [-5.0, f32::NEG_INFINITY] {
        let mut v = data.clone();
        v[4] = bad;
        let e = write_radiance(&p, &Radiance::from_vec(4, 1, 3, v).unwrap()).unwrap_err();
        assert!(
            e.to_string().contains("negative") && e.to_string().contains("(1, 0)"),
            "{e}"
        );
        assert!(!p.exists());
    }
    write_radiance(&p, &img).unwrap();
    let back = read_radiance(&p).unwrap();
    let v = back.data();
    assert_eq!(&v[0..3], &[0.0, 1.0, 2.0]);
    assert_eq!(&v[3..6], &[0.0, 0.0, 0.5]);
    assert_eq!(v[6], rgbe::RGBE_MAX);
    assert_eq!(v[9], rgbe::RGBE_MAX);
    assert!((rgbe::RGBE_MAX / 1.6947657e38 - 1.0).abs() < 1e-6);
    assert!(v.iter().all(|x| x.is_finite()));
}

/// Builds a Radiance file with the given header lines, resolution line and flat pixel bytes.
fn build(header: &str, res: &str, pixels: &[[u8; 4]]) -> Vec<u8> {
    let mut f = format!("{header}\n\n{res}\n").into_bytes();
    for p in pixels {
        f.extend_from_slice(p);
    }
    f
}

fn decode_bytes(bytes: &[u8], name: &str) -> Result<Radiance, IoError> {
    let d = tmp();
    let p = d.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    read_radiance(&p)
}

/// Pixel k of a 3 × 2 test image: R = k + 1 (exponent byte 136 gives values M · 1).
fn px(k: u8) -> [u8; 4] {
    [k + 1, 0, 0, 136]
}

/// All 8 orientations of the same 3-wide, 2-high image [[1 2 3] [4 5 6]] (top row first).
#[test]
fn all_orientations_reoriented_top_down_left_right() {
    let want = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    // (resolution line, file order of the pixel values)
    let cases: [(&str, [u8; 6]); 8] = [
        ("-Y 2 +X 3", [1, 2, 3, 4, 5, 6]),
        ("-Y 2 -X 3", [3, 2, 1, 6, 5, 4]),
        ("+Y 2 +X 3", [4, 5, 6, 1, 2, 3]),
        ("+Y 2 -X 3", [6, 5, 4, 3, 2, 1]),
        ("+X 3 -Y 2", [1, 4, 2, 5, 3, 6]),
        ("+X 3 +Y 2", [4, 1, 5, 2, 6, 3]),
        ("-X 3 -Y 2", [3, 6, 2, 5, 1, 4]),
        ("-X 3 +Y 2", [6, 3, 5, 2, 4, 1]),
    ];
    for (res, order) in cases {
        let pixels: Vec<[u8; 4]> = order.iter().map(|&v| px(v - 1)).collect();
        let img = decode_bytes(
            &build("#?RADIANCE\nFORMAT=32-bit_rle_rgbe", res, &pixels),
            "o.hdr",
        )
        .unwrap();
        assert_eq!((img.width(), img.height()), (3, 2), "{res}");
        let r: Vec<f32> = img.data().chunks_exact(3).map(|p| p[0]).collect();
        assert_eq!(r, want, "{res}");
    }
}

#[test]
fn header_variants() {
    let pixels = [px(0), px(1)];
    // Signature on a later line, CRLF-free comment and other variables: fine.
    let ok = decode_bytes(
        &build(
            "VIEW= -vtv\n#?RADIANCE\npvalue -r\nEXPOSURE=2",
            "-Y 1 +X 2",
            &pixels,
        ),
        "a.hdr",
    );
    assert_eq!(
        ok.unwrap().data(),
        &[1.0, 0.0, 0.0, 2.0, 0.0, 0.0],
        "EXPOSURE is not applied"
    );
    // FORMAT line only, no signature: fine.
    assert!(decode_bytes(
        &build("FORMAT=32-bit_rle_rgbe", "-Y 1 +X 2", &pixels),
        "b.hdr"
    )
    .is_ok());
    // CRLF header lines are tolerated.
    let crlf = build("#?RGBE\r\nFORMAT=32-bit_rle_rgbe\r", "-Y 1 +X 2", &pixels);
    assert!(decode_bytes(&crlf, "c.hdr").is_ok());
    // Neither: not a Radiance file.
    let e = decode_bytes(&build("HELLO=1", "-Y 1 +X 2", &pixels), "d.hdr").unwrap_err();
    assert!(
        matches!(e, IoError::Decode { .. }) && e.to_string().contains("not a Radiance file"),
        "{e}"
    );
    assert!(e.to_string().contains("d.hdr"), "{e}");
    // Another pixel format: unsupported.
    let e = decode_bytes(
        &build("#?RADIANCE\nFORMAT=16-bit_rgb", "-Y 1 +X 2", &pixels),
        "e.hdr",
    )
    .unwrap_err();
    assert!(e.to_string().contains("unsupported"), "{e}");
    // Bad resolution lines.
    for res in ["-Y 1 -Y 2", "-Y 0 +X 2", "Y 1 X 2", "-Y 1 +X"] {
        let e = decode_bytes(&build("#?RADIANCE", res, &pixels), "f.hdr").unwrap_err();
        assert!(matches!(e, IoError::Decode { .. }), "{res}: {e}");
    }
}

/// XYZE is converted to Rec. 709 RGB with an equal-energy white: XYZ = (1,1,1) stays grey.
#[test]
fn xyze_converted_to_rgb() {
    let img = decode_bytes(
        &build(
            "#?RADIANCE\nFORMAT=32-bit_rle_xyze",
            "-Y 1 +X 1",
            &[[128, 128, 128, 129]],
        ),
        "x.hdr",
    )
    .unwrap();
    for v in img.data() {
        assert!((v - 1.0).abs() < 1e-5, "{:?}", img.data());
    }
}

/// Old-style RLE: `1,1,1,n` repeats the previous pixel n times; a second consecutive repeat code
/// counts in units of 256.
#[test]
fn old_style_rle() {
    let a = [10, 20, 30, 136];
    let b = [5, 5, 5, 136];
    let img = decode_bytes(
        &build(
            "#?RADIANCE",
            "-Y 1 +X 262",
            &[a, [1, 1, 1, 4], [1, 1, 1, 1], b],
        ),
        "old.hdr",
    )
    .unwrap();
    let r: Vec<f32> = img.data().chunks_exact(3).map(|p| p[0]).collect();
    assert_eq!(r.len(), 262);
    assert!(r[..261].iter().all(|&v| v == 10.0), "1 + 4 + 256 copies");
    assert_eq!(r[261], 5.0);
    // A run overrunning the scanline, or a run before any pixel, is corrupt.
    let e = decode_bytes(
        &build("#?RADIANCE", "-Y 1 +X 3", &[a, [1, 1, 1, 9]]),
        "o1.hdr",
    )
    .unwrap_err();
    assert!(matches!(e, IoError::Decode { .. }), "{e}");
    let e = decode_bytes(&build("#?RADIANCE", "-Y 1 +X 3", &[[1, 1, 1, 3]]), "o2.hdr").unwrap_err();
    assert!(matches!(e, IoError::Decode { .. }), "{e}");
}

#[test]
fn corrupt_new_style_rle_is_an_error() {
    // Marker says width 9 for a width-8 image.
    let mut f = b"#?RADIANCE\n\n-Y 1 +X 8\n".to_vec();
    f.extend_from_slice(&[2, 2, 0, 9, 136, 1]);
    let e = decode_bytes(&f, "m.hdr").unwrap_err();
    assert!(e.to_string().contains("length"), "{e}");
    // A run longer than the row.
    let mut f = b"#?RADIANCE\n\n-Y 1 +X 8\n".to_vec();
    f.extend_from_slice(&[2, 2, 0, 8, 128 + 9, 1]);
    assert!(matches!(
        decode_bytes(&f, "r.hdr").unwrap_err(),
        IoError::Decode { .. }
    ));
    // A zero literal count.
    let mut f = b"#?RADIANCE\n\n-Y 1 +X 8\n".to_vec();
    f.extend_from_slice(&[2, 2, 0, 8, 0, 1]);
    assert!(matches!(
        decode_bytes(&f, "z.hdr").unwrap_err(),
        IoError::Decode { .. }
    ));
}

#[test]
fn truncated_files_name_the_file() {
    let d = tmp();
    let img = test_image(64, 16, 3);
    let full = d.path().join("full.hdr");
    write_radiance(&full, &img).unwrap();
    let bytes = std::fs::read(&full).unwrap();
    let header_end = bytes.windows(2).position(|w| w == b"\n\n").unwrap();
    for cut in [
        bytes.len() - 1,
        bytes.len() / 2,
        header_end + 6,
        header_end + 1,
        5,
        0,
    ] {
        let p = d.path().join(format!("cut{cut}.hdr"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let e = read_radiance(&p).unwrap_err();
        assert!(matches!(e, IoError::Decode { .. }), "{cut}: {e}");
        assert!(e.to_string().contains(&format!("cut{cut}.hdr")), "{e}");
    }
    // A huge claimed size on a tiny file fails quickly without allocating it.
    let e = decode_bytes(
        b"#?RADIANCE\n\n-Y 16000000 +X 16000000\n\x02\x02",
        "huge.hdr",
    )
    .unwrap_err();
    assert!(matches!(e, IoError::Decode { .. }), "{e}");
    // Not a Radiance file at all.
    let e = decode_bytes(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR", "png.hdr").unwrap_err();
    assert!(matches!(e, IoError::Decode { .. }), "{e}");
    let e = read_radiance(Path::new("/nonexistent/dir/missing.hdr")).unwrap_err();
    assert!(
        matches!(e, IoError::Io { .. }) && e.to_string().contains("missing.hdr"),
        "{e}"
    );
}
