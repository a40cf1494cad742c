//! Resource limits end to end: sizes declared by files or asked for by options are refused
//! before memory is taken, with a message that names the file or option and the limit.

mod common;

use common::{assert_fails, hdrkit, stderr};

/// A valid 2×2 Radiance file (flat scanlines).
fn tiny_hdr() -> Vec<u8> {
    let mut f = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 2\n".to_vec();
    for _ in 0..4 {
        f.extend_from_slice(&[128, 64, 32, 129]);
    }
    f
}

#[test]
fn a_header_that_declares_billions_of_pixels_is_refused_in_every_orientation() {
    let d = tempfile::tempdir().unwrap();
    for (i, res) in [
        "+Y 100000 +X 100000",
        "-Y 100000 +X 100000",
        "+X 100000 +Y 100000",
    ]
    .iter()
    .enumerate()
    {
        let name = format!("hostile{i}.hdr");
        let p = d.path().join(&name);
        std::fs::write(&p, format!("#?RADIANCE\n\n{res}\n\x02\x02\x00\x10")).unwrap();
        let out = d.path().join("out.exr");
        let o = hdrkit(
            &["convert", p.to_str().unwrap(), out.to_str().unwrap()],
            d.path(),
        );
        assert_fails(&o, &[&name, "limit"], Some(&out));
    }
}

#[test]
fn the_limits_can_be_lowered_and_say_how_to_raise_them() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("tiny.hdr");
    std::fs::write(&p, tiny_hdr()).unwrap();
    let o = hdrkit(&["info", p.to_str().unwrap()], d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let o = hdrkit(
        &["--max-pixels", "3", "info", p.to_str().unwrap()],
        d.path(),
    );
    assert_fails(&o, &["tiny.hdr", "--max-pixels"], None);
    let o = hdrkit(
        &["--max-pixels", "0", "info", p.to_str().unwrap()],
        d.path(),
    );
    assert!(!o.status.success());
}

#[test]
fn options_that_ask_for_huge_work_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("sim");
    for command in [&["simulate"][..], &["capture", "--virtual"]] {
        let mut args = command.to_vec();
        let size = ["--width", "100000", "--height", "100000", "--out"];
        args.extend(size);
        args.push(out.to_str().unwrap());
        let o = hdrkit(&args, d.path());
        assert_fails(&o, &["limit"], None);
        assert!(
            !out.exists(),
            "{command:?}: no output folder is left behind"
        );
    }

    let p = d.path().join("tiny.hdr");
    std::fs::write(&p, tiny_hdr()).unwrap();
    let png = d.path().join("t.png");
    let o = hdrkit(
        &[
            "tonemap",
            "--operator",
            "clahe",
            "--tiles",
            "100000x100000",
            p.to_str().unwrap(),
            "-o",
            png.to_str().unwrap(),
        ],
        d.path(),
    );
    assert_fails(&o, &["tile"], Some(&png));

    // Thousands of threads are capped, with a warning, and the work still runs.
    let o = hdrkit(
        &["--threads", "100000", "info", p.to_str().unwrap()],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("capped"), "{}", stderr(&o));
}
