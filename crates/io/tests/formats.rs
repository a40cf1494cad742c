//! PFM and float TIFF round trips, non-finite handling, extension dispatch, atomic writes.

use std::path::Path;

use hdrkit_core::Radiance;
use hdrkit_io::{ensure_finite, read_radiance, write_atomic, write_radiance, IoError};

fn test_image(w: usize, h: usize, c: usize) -> Radiance {
    let data = (0..w * h * c)
        .map(|i| ((i as f32) * 1.37).cos() * 10f32.powi((i % 11) as i32 - 5))
        .collect();
    Radiance::from_vec(w, h, c, data).unwrap()
}

#[test]
fn pfm_and_tiff_round_trip_exactly() {
    let d = tempfile::tempdir().unwrap();
    for ext in ["pfm", "PFM", "tif", "tiff"] {
        for c in [1, 3] {
            let img = test_image(19, 11, c);
            let p = d.path().join(format!("rt{c}.{ext}"));
            write_radiance(&p, &img).unwrap();
            assert_eq!(read_radiance(&p).unwrap(), img, "{ext} {c} channels");
        }
    }
}

#[test]
fn pfm_layout_is_bottom_to_top_little_endian() {
    let d = tempfile::tempdir().unwrap();
    let img = Radiance::from_vec(1, 2, 1, vec![1.0, 2.0]).unwrap();
    let p = d.path().join("g.pfm");
    write_radiance(&p, &img).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let mut want = b"Pf\n1 2\n-1.0\n".to_vec();
    want.extend_from_slice(&2f32.to_le_bytes());
    want.extend_from_slice(&1f32.to_le_bytes());
    assert_eq!(bytes, want);
}

/// PFM and float TIFF store NaN and ±∞ as they are; `ensure_finite` reports the first one.
#[test]
fn non_finite_values() {
    let d = tempfile::tempdir().unwrap();
    let img =
        Radiance::from_vec(3, 2, 1, vec![1.0, 2.0, 3.0, 4.0, f32::INFINITY, f32::NAN]).unwrap();
    for ext in ["pfm", "tif"] {
        let p = d.path().join(format!("nf.{ext}"));
        write_radiance(&p, &img).unwrap();
        let back = read_radiance(&p).unwrap();
        assert_eq!(back.data()[4], f32::INFINITY);
        assert!(back.data()[5].is_nan());
        let e = ensure_finite(&p, &back).unwrap_err();
        match &e {
            IoError::NonFinite { x, y, value, .. } => {
                assert_eq!((*x, *y, *value), (1, 1, f32::INFINITY))
            }
            other => panic!("{other}"),
        }
        assert!(
            e.to_string().contains(&format!("nf.{ext}")) && e.to_string().contains("(1, 1)"),
            "{e}"
        );
    }
    ensure_finite(Path::new("x"), &test_image(4, 4, 3)).unwrap();
}

#[test]
fn truncated_and_bad_pfm() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("ok.pfm");
    write_radiance(&p, &test_image(8, 8, 3)).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    for cut in [bytes.len() - 1, bytes.len() / 2, 12, 8, 2, 0] {
        let q = d.path().join(format!("cut{cut}.pfm"));
        std::fs::write(&q, &bytes[..cut]).unwrap();
        let e = read_radiance(&q).unwrap_err();
        assert!(matches!(e, IoError::Decode { .. }), "{cut}: {e}");
        assert!(e.to_string().contains(&format!("cut{cut}.pfm")), "{e}");
    }
    let q = d.path().join("huge.pfm");
    std::fs::write(&q, b"PF\n100000 100000\n-1\n\0\0\0\0").unwrap();
    assert!(read_radiance(&q)
        .unwrap_err()
        .to_string()
        .contains("truncated"));
}

#[test]
fn unknown_extensions_are_unsupported() {
    let d = tempfile::tempdir().unwrap();
    let img = test_image(2, 2, 3);
    for name in ["out.bmp", "out", "out.jpg"] {
        let p = d.path().join(name);
        let e = write_radiance(&p, &img).unwrap_err();
        assert!(
            matches!(e, IoError::Unsupported { .. }) && e.to_string().contains("unsupported"),
            "{e}"
        );
        assert!(e.to_string().contains(name), "{e}");
        assert!(!p.exists());
    }
    let p = d.path().join("in.bmp");
    std::fs::write(&p, b"BM").unwrap();
    assert!(read_radiance(&p)
        .unwrap_err()
        .to_string()
        .contains("unsupported"));
}

#[test]
fn channel_counts_the_formats_cannot_hold() {
    let d = tempfile::tempdir().unwrap();
    let two = Radiance::from_vec(2, 1, 2, vec![0.0; 4]).unwrap();
    for ext in ["hdr", "exr", "pfm", "tif"] {
        let p = d.path().join(format!("two.{ext}"));
        let e = write_radiance(&p, &two).unwrap_err();
        assert!(matches!(e, IoError::Encode { .. }), "{ext}: {e}");
        assert!(!p.exists());
    }
    assert_eq!(
        std::fs::read_dir(d.path()).unwrap().count(),
        0,
        "no temporary file left"
    );
}

#[test]
fn atomic_writes_leave_nothing_behind_on_failure() {
    let d = tempfile::tempdir().unwrap();
    // A folder that does not exist.
    let p = d.path().join("no/such/dir/out.hdr");
    let e = write_radiance(&p, &test_image(4, 4, 3)).unwrap_err();
    assert!(
        matches!(e, IoError::Output { .. }) && e.to_string().contains("out.hdr"),
        "{e}"
    );
    assert!(!p.exists());

    // An existing destination survives a failing write (an encoder error and a writer error).
    let keep = d.path().join("keep.pfm");
    std::fs::write(&keep, b"old contents").unwrap();
    let two = Radiance::from_vec(2, 1, 2, vec![0.0; 4]).unwrap();
    assert!(write_radiance(&keep, &two).is_err());
    let e = write_atomic(&keep, |w| {
        w.write_all(b"partial new contents")?;
        Err(std::io::Error::other("disk on fire"))
    })
    .unwrap_err();
    assert!(
        e.to_string().contains("keep.pfm") && e.to_string().contains("disk on fire"),
        "{e}"
    );
    assert_eq!(std::fs::read(&keep).unwrap(), b"old contents");
    // Even a panic inside the writer leaves no temporary file.
    let r = std::panic::catch_unwind(|| {
        let _ = write_atomic(&keep, |w| {
            w.write_all(b"x")?;
            panic!("boom");
        });
    });
    assert!(r.is_err());
    assert_eq!(std::fs::read(&keep).unwrap(), b"old contents");
    let names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        names,
        vec![std::ffi::OsString::from("keep.pfm")],
        "no temporary file left"
    );

    // A successful write replaces the file.
    write_atomic(&keep, |w| w.write_all(b"new")).unwrap();
    assert_eq!(std::fs::read(&keep).unwrap(), b"new");
    hdrkit_io::write_atomic_bytes(&keep, b"newer").unwrap();
    assert_eq!(std::fs::read(&keep).unwrap(), b"newer");
    // Writing onto a directory fails cleanly.
    let e = hdrkit_io::write_atomic_bytes(d.path(), b"x").unwrap_err();
    assert!(
        matches!(e, IoError::Output { .. }) && e.to_string().contains("folder"),
        "{e}"
    );
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
}
