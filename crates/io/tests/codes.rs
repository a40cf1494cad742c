//! Camera codes (PNG/TIFF/JPEG), EXIF, and bad input.

use std::path::Path;

use hdrkit_core::{CodeData, CodeImage};
use hdrkit_io::{read_codes, read_exif, read_radiance, write_codes, write_png8, IoError};

#[test]
fn memorial_png_and_frobisher_jpeg() {
    if let Some(dir) = hdrkit_core::testdata::dir("debevec_memorial") {
        let img = read_codes(&dir.join("memorial0061.png")).unwrap();
        assert_eq!(
            (img.width(), img.height(), img.channels(), img.bits()),
            (512, 768, 3, 8)
        );
        assert!(matches!(img.data(), CodeData::U8(_)));
    }
    if let Some(dir) = hdrkit_core::testdata::dir("colour_hdri_tests_datasets") {
        let img = read_codes(&dir.join("frobisher_001/IMG_2600.jpg")).unwrap();
        assert_eq!(
            (img.width(), img.height(), img.channels(), img.bits()),
            (640, 426, 3, 8)
        );
    }
}

#[test]
fn exif_exposure_times_of_frobisher() {
    let Some(dir) = hdrkit_core::testdata::dir("colour_hdri_tests_datasets") else {
        return;
    };
    let d = dir.join("frobisher_001");
    for (name, t) in [
        ("IMG_2600.jpg", 0.125),
        ("IMG_2601.jpg", 1.0),
        ("IMG_2602.jpg", 8.0),
    ] {
        let ex = read_exif(&d.join(name)).unwrap();
        assert_eq!(ex.exposure_time, Some(t), "{name}");
        assert_eq!(ex.f_number, Some(8.0), "{name}");
        assert_eq!(ex.iso, Some(100.0), "{name}");
    }
}

#[test]
fn exif_absent_gives_none() {
    let d = tempfile::tempdir().unwrap();
    let png = d.path().join("plain.png");
    write_png8(&png, 2, 2, 1, &[0, 1, 2, 3]).unwrap();
    assert_eq!(read_exif(&png).unwrap(), Default::default());
    let tif = d.path().join("plain.tif");
    write_codes(&tif, &CodeImage::from_u8(2, 1, 1, vec![4, 5]).unwrap()).unwrap();
    assert_eq!(read_exif(&tif).unwrap(), Default::default());
    if let Some(dir) = hdrkit_core::testdata::dir("debevec_memorial") {
        assert_eq!(
            read_exif(&dir.join("memorial0061.png")).unwrap(),
            Default::default()
        );
    }
    let txt = d.path().join("notes.txt");
    std::fs::write(&txt, "hello").unwrap();
    let e = read_exif(&txt).unwrap_err();
    assert!(
        e.to_string().contains("unsupported") && e.to_string().contains("notes.txt"),
        "{e}"
    );
}

fn sample(w: usize, h: usize, c: usize, bits: u8) -> CodeImage {
    let n = w * h * c;
    let max = (1u32 << bits) - 1;
    let v: Vec<u32> = (0..n as u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 7) % (max + 1))
        .collect();
    let data = if bits <= 8 {
        CodeData::U8(v.iter().map(|&x| x as u8).collect())
    } else {
        CodeData::U16(v.iter().map(|&x| x as u16).collect())
    };
    CodeImage::new(w, h, c, bits, data).unwrap()
}

#[test]
fn codes_round_trip_png_and_tiff() {
    let d = tempfile::tempdir().unwrap();
    for ext in ["png", "tif", "TIFF"] {
        for c in [1, 3] {
            for bits in [8u8, 16] {
                let img = sample(13, 7, c, bits);
                let p = d.path().join(format!("c{c}_{bits}.{ext}"));
                write_codes(&p, &img).unwrap();
                assert_eq!(read_codes(&p).unwrap(), img, "{ext} {c}ch {bits}-bit");
            }
        }
        // 12-bit codes are stored as they are in 16-bit samples; the container says 16.
        let img = sample(5, 4, 3, 12);
        let p = d.path().join(format!("twelve.{ext}"));
        write_codes(&p, &img).unwrap();
        let back = read_codes(&p).unwrap();
        assert_eq!(back.bits(), 16);
        assert_eq!(
            (0..60).map(|i| back.data().get(i)).collect::<Vec<_>>(),
            (0..60).map(|i| img.data().get(i)).collect::<Vec<_>>()
        );
    }
    let e = write_codes(&d.path().join("x.jpg"), &sample(2, 2, 1, 8)).unwrap_err();
    assert!(e.to_string().contains("unsupported"), "{e}");
}

#[test]
fn alpha_is_dropped() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("rgba.png");
    write_png8(&p, 2, 1, 4, &[1, 2, 3, 255, 4, 5, 6, 0]).unwrap();
    let img = read_codes(&p).unwrap();
    assert_eq!(img.channels(), 3);
    assert_eq!(img.data(), &CodeData::U8(vec![1, 2, 3, 4, 5, 6]));
    let p = d.path().join("ga.png");
    write_png8(&p, 2, 1, 2, &[7, 255, 9, 128]).unwrap();
    assert_eq!(read_codes(&p).unwrap().data(), &CodeData::U8(vec![7, 9]));
    let p = d.path().join("rgba16.tiff");
    write_codes(
        &p,
        &CodeImage::new(1, 1, 4, 16, CodeData::U16(vec![1000, 2000, 3000, 65535])).unwrap(),
    )
    .unwrap();
    assert_eq!(
        read_codes(&p).unwrap().data(),
        &CodeData::U16(vec![1000, 2000, 3000])
    );
}

#[test]
fn integer_images_as_radiance_are_scaled_to_unit_range() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("g.png");
    write_png8(&p, 3, 1, 1, &[0, 51, 255]).unwrap();
    assert_eq!(read_radiance(&p).unwrap().data(), &[0.0, 0.2, 1.0]);
    let p = d.path().join("g16.tif");
    write_codes(
        &p,
        &CodeImage::new(2, 1, 1, 16, CodeData::U16(vec![0, 65535])).unwrap(),
    )
    .unwrap();
    assert_eq!(read_radiance(&p).unwrap().data(), &[0.0, 1.0]);
}

fn assert_names(e: &IoError, name: &str) {
    assert!(
        e.to_string().contains(name),
        "error does not name {name}: {e}"
    );
}

#[test]
fn bad_input_names_the_file() {
    let d = tempfile::tempdir().unwrap();
    // Truncated PNG: the first half of a real PNG.
    let png = d.path().join("whole.png");
    let img = sample(64, 64, 3, 8);
    write_codes(&png, &img).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    for (name, cut) in [
        ("half.png", bytes.len() / 2),
        ("tiny.png", 20),
        ("almost.png", bytes.len() - 5),
    ] {
        let p = d.path().join(name);
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let e = read_codes(&p).unwrap_err();
        assert!(matches!(e, IoError::Decode { .. }), "{name}: {e}");
        assert_names(&e, name);
    }
    // Truncated TIFF and JPEG.
    let tif = d.path().join("whole.tif");
    write_codes(&tif, &img).unwrap();
    let bytes = std::fs::read(&tif).unwrap();
    let p = d.path().join("half.tif");
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_codes(&p).unwrap_err();
    assert_names(&e, "half.tif");
    if let Some(dir) = hdrkit_core::testdata::dir("colour_hdri_tests_datasets") {
        let bytes = std::fs::read(dir.join("frobisher_001/IMG_2600.jpg")).unwrap();
        let p = d.path().join("half.jpg");
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        // Some JPEG decoders pad a truncated scan; either way: no panic, and errors name the file.
        if let Err(e) = read_codes(&p) {
            assert_names(&e, "half.jpg");
        }
        let p = d.path().join("head.jpg");
        std::fs::write(&p, &bytes[..600]).unwrap();
        let e = read_codes(&p).unwrap_err();
        assert_names(&e, "head.jpg");
    }
    // A non-image file.
    let p = d.path().join("notes.png");
    std::fs::write(&p, "just some text\n").unwrap();
    let e = read_codes(&p).unwrap_err();
    assert_names(&e, "notes.png");
    // A missing file.
    let e = read_codes(Path::new("/nonexistent/missing.png")).unwrap_err();
    assert!(matches!(e, IoError::Io { .. }), "{e}");
    assert_names(&e, "missing.png");
    let e = read_exif(Path::new("/nonexistent/missing.jpg")).unwrap_err();
    assert_names(&e, "missing.jpg");
    // A float TIFF is not camera codes.
    let f = d.path().join("float.tif");
    hdrkit_io::write_radiance(
        &f,
        &hdrkit_core::Radiance::from_vec(1, 1, 3, vec![0.5; 3]).unwrap(),
    )
    .unwrap();
    let e = read_codes(&f).unwrap_err();
    assert!(e.to_string().contains("unsupported"), "{e}");
}

#[test]
fn write_png8_checks_its_input() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("bad.png");
    assert!(matches!(
        write_png8(&p, 2, 2, 3, &[0; 11]).unwrap_err(),
        IoError::Encode { .. }
    ));
    assert!(matches!(
        write_png8(&p, 2, 2, 5, &[0; 20]).unwrap_err(),
        IoError::Encode { .. }
    ));
    assert!(matches!(
        write_png8(&p, 0, 2, 1, &[]).unwrap_err(),
        IoError::Encode { .. }
    ));
    assert!(!p.exists());
    assert_eq!(
        std::fs::read_dir(d.path()).unwrap().count(),
        0,
        "no temporary file left"
    );
}
