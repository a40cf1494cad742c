//! The bad-input suite: hostile files, clashing outputs and out-of-range options, end to end.
//!
//! Every case must fail with a non-zero exit and a message naming the file or option and the
//! problem, without a panic, within 2 GiB of address space (`ulimit -v`), and leave the folder
//! exactly as it was: no output, no temporary file, no new folder, every input byte-identical.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{frame, hdrkit, simulated_frames, stderr};

/// Address space the binary may use in each case (bounded memory, whatever the file declares).
const ULIMIT_KIB: u64 = 2 * 1024 * 1024;

/// Every regular file under `dir` with its bytes, and every folder (as `None`).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                out.insert(p.clone(), None);
                stack.push(p);
            } else if t.is_file() {
                out.insert(p.clone(), Some(std::fs::read(&p).unwrap()));
            } else {
                // Links, FIFOs and devices: present, never read.
                out.insert(p, Some(Vec::new()));
            }
        }
    }
    out
}

/// Runs `hdrkit args` in `dir` under the address-space limit (and a time limit, so a read that
/// blocks fails the case instead of hanging the suite).
fn run_limited(dir: &Path, args: &[&str]) -> Output {
    let script = format!("ulimit -v {ULIMIT_KIB} 2>/dev/null; exec timeout 60 \"$0\" \"$@\"",);
    Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_hdrkit"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// One bad-input case: fails cleanly, says `needles`, and changes nothing under `dir`.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) {
    let before = snapshot(dir);
    let o = run_limited(dir, args);
    let e = stderr(&o);
    let case = args.join(" ");
    assert!(
        !o.status.success(),
        "{case}: expected a failure, got success: {e}"
    );
    assert_ne!(o.status.code(), Some(124), "{case}: timed out (blocked?)");
    assert!(!e.contains("panicked"), "{case}: panic: {e}");
    assert!(
        o.status.code().is_some(),
        "{case}: killed by a signal (abort?): {e}"
    );
    for n in needles {
        assert!(e.contains(n), "{case}: message lacks '{n}': {e}");
    }
    let after = snapshot(dir);
    let added: Vec<_> = after.keys().filter(|k| !before.contains_key(*k)).collect();
    assert!(added.is_empty(), "{case}: left behind {added:?}");
    for (p, bytes) in &before {
        assert_eq!(after.get(p), Some(bytes), "{case}: {} changed", p.display());
    }
}

/// A folder with a 4-frame simulated stack (frames `sim/frame_0K.png`, `sim/exposures.txt`).
fn stack_dir() -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let sim = simulated_frames(d.path(), 4);
    (d, sim)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A valid radiance map written by hdrkit itself.
fn radiance_file(dir: &Path, sim: &Path) -> PathBuf {
    let p = dir.join("map.pfm");
    let o = hdrkit(&["convert", s(&sim.join("truth.exr")), s(&p)], dir);
    assert!(o.status.success(), "{}", stderr(&o));
    p
}

/// Runs each `(arguments, needles)` case through [`refused`].
fn refused_all(dir: &Path, cases: &[(Vec<&str>, &[&str])]) {
    for (args, needles) in cases {
        refused(dir, args, needles);
    }
}

#[test]
fn side_outputs_never_replace_an_input_or_each_other() {
    let (d, sim) = stack_dir();
    let dir = d.path();
    let list = sim.join("exposures.txt");
    let (l, f0) = (s(&list), frame(&sim, 0));
    // The same file through another spelling and through a link.
    let other = format!("{}/./../sim/frame_01.png", s(&sim));
    std::os::unix::fs::symlink(sim.join("frame_02.png"), dir.join("link.png")).unwrap();
    let merge = |extra: &[&'static str]| {
        let mut v = vec!["merge", "--exposures", l, "-o", "a.exr"];
        v.extend_from_slice(extra);
        v
    };
    let mut mask_f0 = merge(&["--mask"]);
    mask_f0.push(&f0);
    let mut mask_other = merge(&["--mask"]);
    mask_other.push(&other);
    refused_all(
        dir,
        &[
            (mask_f0, &["frame_00.png", "input"]),
            (merge(&["--uncertainty", "a.exr"]), &["a.exr", "same file"]),
            (mask_other, &["input"]),
            (merge(&["--mask", "link.png"]), &["link.png"]),
            (
                vec!["calibrate", "--exposures", l, "-o", "r.csv", "--plot", &f0],
                &["frame_00.png", "input"],
            ),
            (
                vec!["picture", "contact-sheet", "--exposures", l, "-o", &f0],
                &["frame_00.png", "input"],
            ),
        ],
    );
}

#[test]
fn special_files_are_neither_read_nor_replaced() {
    let (d, sim) = stack_dir();
    let dir = d.path();
    let map = radiance_file(dir, &sim);
    let fifo = dir.join("pipe.exr");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        println!("SKIPPED FIFO cases: mkfifo is not available");
        return;
    }
    refused(dir, &["convert", s(&map), s(&fifo)], &["pipe.exr", "FIFO"]);
    refused(dir, &["info", s(&fifo)], &["pipe.exr", "FIFO"]);
    refused(
        dir,
        &["convert", s(&fifo), "out.exr"],
        &["pipe.exr", "FIFO"],
    );
    // A character device, made inside the temporary folder (needs root; skipped otherwise).
    let dev = dir.join("null.exr");
    let node = Command::new("mknod")
        .arg(&dev)
        .args(["c", "1", "3"])
        .output();
    if node.is_ok_and(|o| o.status.success()) {
        refused(dir, &["convert", s(&map), s(&dev)], &["null.exr", "device"]);
    } else {
        println!("SKIPPED device-node case: mknod needs root");
    }
    // A link is not replaced by a regular file, even when it points into /proc.
    std::os::unix::fs::symlink("/proc/self/status", dir.join("proc.exr")).unwrap();
    refused(
        dir,
        &["convert", s(&map), "proc.exr"],
        &["proc.exr", "link"],
    );
    std::fs::create_dir(dir.join("folder.exr")).unwrap();
    refused(
        dir,
        &["convert", s(&map), "folder.exr"],
        &["folder.exr", "folder"],
    );
}

#[test]
fn no_work_is_left_half_done() {
    let (d, sim) = stack_dir();
    let dir = d.path();
    let list = sim.join("exposures.txt");
    let l = s(&list);
    refused_all(
        dir,
        &[
            (
                vec![
                    "merge",
                    "--exposures",
                    l,
                    "-o",
                    "a.exr",
                    "--mask",
                    "nodir/m.png",
                ],
                &["nodir"],
            ),
            (
                vec!["merge", "--exposures", l, "-o", "a.exr", "--mask", "m.exr"],
                &["m.exr", "PNG"],
            ),
            (
                vec![
                    "calibrate",
                    "--exposures",
                    l,
                    "-o",
                    "r.csv",
                    "--plot",
                    "p.csv",
                ],
                &["p.csv", "PNG"],
            ),
        ],
    );
    // A comparison image of the wrong size: the prediction is not written either.
    let map = radiance_file(dir, &sim);
    let small = dir.join("small.png");
    let o = hdrkit(
        &[
            "simulate", "--width", "8", "--height", "8", "--frames", "1", "--out", "small",
        ],
        dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::rename(dir.join("small/frame_00.png"), &small).unwrap();
    std::fs::remove_dir_all(dir.join("small")).unwrap();
    refused(
        dir,
        &[
            "reexpose",
            s(&map),
            "--response",
            s(&sim.join("response_true.csv")),
            "--time",
            "1/30",
            "-o",
            "pred.png",
            "--compare",
            s(&small),
        ],
        &["small.png"],
    );
    // Multi-file outputs: a truncated video leaves no partial frame set and no folder.
    let seq = dir.join("seq");
    std::fs::create_dir(&seq).unwrap();
    for i in 0..3 {
        std::fs::copy(sim.join("truth.exr"), seq.join(format!("frame_{i:03}.exr"))).unwrap();
    }
    let video = dir.join("v.hkrv");
    let o = hdrkit(&["video", "convert", s(&seq), s(&video)], dir);
    if o.status.success() {
        let bytes = std::fs::read(&video).unwrap();
        let cut = dir.join("cut.hkrv");
        std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
        refused(dir, &["video", "convert", s(&cut), "frames"], &["cut.hkrv"]);
    } else {
        println!("SKIPPED truncated-video case: {}", stderr(&o));
    }
    // An output folder that is a file.
    refused(
        dir,
        &["simulate", "--frames", "2", "--out", s(&list)],
        &["exposures.txt", "not a folder"],
    );
}

#[test]
fn hostile_files_are_refused_with_their_name() {
    let (d, sim) = stack_dir();
    let dir = d.path();
    // A JPEG cut to a third: the decoder would fill the rest with grey and succeed.
    let jpg = dir.join("cut.jpg");
    let mut full = Vec::new();
    let pixels: Vec<u8> = (0..64 * 48 * 3).map(|i| (i * 7 % 251) as u8).collect();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut full, 90)
        .encode(&pixels, 64, 48, image::ExtendedColorType::Rgb8)
        .unwrap();
    std::fs::write(dir.join("whole.jpg"), &full).unwrap();
    let o = hdrkit(&["info", "whole.jpg"], dir);
    assert!(o.status.success(), "the whole JPEG reads: {}", stderr(&o));
    std::fs::write(&jpg, &full[..full.len() / 3]).unwrap();
    refused(dir, &["info", s(&jpg)], &["cut.jpg", "truncated"]);
    // Responses that cannot order radiance.
    let list = sim.join("exposures.txt");
    for (name, f) in [
        ("zero.csv", (|_: usize| 0.0) as fn(usize) -> f64),
        ("constant.csv", |_| 1.0),
        ("decreasing.csv", |z| (256 - z) as f64),
    ] {
        let mut text = String::from("code,r,g,b\n");
        for z in 0..256 {
            let v = f(z);
            text.push_str(&format!("{z},{v},{v},{v}\n"));
        }
        std::fs::write(dir.join(name), text).unwrap();
        refused(
            dir,
            &[
                "merge",
                "--exposures",
                s(&list),
                "--response",
                name,
                "-o",
                "a.exr",
            ],
            &[name, "increase"],
        );
    }
    // A negative radiance map cannot become RGBE.
    let pfm = dir.join("neg.pfm");
    let mut bytes = b"Pf\n2 1\n-1.0\n".to_vec();
    for v in [-0.5f32, 1.0] {
        bytes.extend(v.to_le_bytes());
    }
    std::fs::write(&pfm, bytes).unwrap();
    refused(
        dir,
        &["convert", s(&pfm), "neg.hdr"],
        &["neg.hdr", "negative"],
    );
    // A .hdr whose header declares 10¹⁰ pixels in a rotated orientation.
    std::fs::write(
        dir.join("bomb.hdr"),
        "#?RADIANCE\n\n+Y 100000 +X 100000\n\x02\x02\x00\x10",
    )
    .unwrap();
    refused(
        dir,
        &["convert", "bomb.hdr", "b.exr"],
        &["bomb.hdr", "limit"],
    );
    // A raw video whose header is not one.
    std::fs::write(dir.join("bad.hkrv"), b"HKRVxxxxxxxxxxxxxxxxxxxx").unwrap();
    refused(dir, &["video", "info", "bad.hkrv"], &["bad.hkrv"]);
}

#[test]
fn calibration_files_are_range_checked() {
    let (d, sim) = stack_dir();
    let dir = d.path();
    let list = sim.join("exposures.txt");
    let good = serde_json::json!({
        "format": "hdrkit-photometric-calibration", "version": 1,
        "created": "2026-01-01T00:00:00Z", "encoding": "linear8", "bits": 8, "channels": 1,
        "kind": "response", "scale": 2.0, "luminance_range": [1.0, 100.0], "patches": 3,
        "mean_relative_error": 0.01,
    });
    for (field, value, needle) in [
        ("scale", serde_json::json!(1e308), "scale"),
        ("bits", serde_json::json!(200), "bits"),
        ("channels", serde_json::json!(0), "channels"),
    ] {
        let mut c = good.clone();
        c[field] = value;
        let name = format!("cal_{field}.json");
        std::fs::write(dir.join(&name), c.to_string()).unwrap();
        refused(
            dir,
            &[
                "merge",
                "--exposures",
                s(&list),
                "--calibration-file",
                &name,
                "-o",
                "a.exr",
            ],
            &[&name, needle],
        );
    }
}

#[test]
fn options_outside_their_documented_range_are_refused() {
    let (d, sim) = stack_dir();
    let dir = d.path();
    let map = s(&sim.join("truth.exr")).to_string();
    for (op, opt, value) in [
        ("reinhard", "--key", "inf"),
        ("devlin", "--intensity", "100"),
        ("reinhard", "--gamma", "inf"),
        ("drago", "--saturation", "nan"),
        ("drago", "--bias", "1.5"),
        ("retina", "--clip-low", "0.9999"),
        ("gamma", "--gamma", "0"),
        ("exposure", "--ev", "1000"),
    ] {
        refused(
            dir,
            &["tonemap", "--operator", op, opt, value, &map, "-o", "t.png"],
            &[opt],
        );
    }
    refused(
        dir,
        &[
            "tonemap",
            "--operator",
            "clahe",
            "--tiles",
            "100000x100000",
            &map,
            "-o",
            "t.png",
        ],
        &["tile"],
    );
    refused(
        dir,
        &[
            "simulate", "--width", "100000", "--height", "100000", "--out", "big",
        ],
        &["limit"],
    );
    // Options of another method are refused, not silently ignored.
    let list = sim.join("exposures.txt");
    let l = s(&list);
    refused_all(
        dir,
        &[
            (
                vec![
                    "merge",
                    "--exposures",
                    l,
                    "--weight",
                    "triangle",
                    "-o",
                    "a.exr",
                ],
                &["--weight", "noise-optimal"],
            ),
            (
                vec![
                    "merge",
                    "--exposures",
                    l,
                    "--method",
                    "robertson",
                    "--shared-weight",
                    "-o",
                    "a.exr",
                ],
                &["--shared-weight", "robertson"],
            ),
            (
                vec![
                    "stereo", "spatial", "--left", "l", "--right", "r", "--out", "o", "--naive",
                    "--cell", "8",
                ],
                &["--naive", "--cell"],
            ),
            (
                vec![
                    "tonemap",
                    "--operator",
                    "reinhard",
                    "--phi",
                    "4",
                    &map,
                    "-o",
                    "t.png",
                ],
                &["--phi", "reinhard", "reinhard-local"],
            ),
            (
                vec!["tonemap", "--saturation", "0.5", &map, "-o", "t.png"],
                &["--saturation", "reinhard"],
            ),
        ],
    );
}

#[test]
fn an_interrupted_command_leaves_nothing_behind() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let before = snapshot(dir);
    for signal in ["INT", "TERM"] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hdrkit"))
            .args([
                "simulate", "--width", "4000", "--height", "3000", "--frames", "9", "--out", "big",
            ])
            .current_dir(dir)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Wait until the command has started writing (its folder exists), then stop it.
        let start = std::time::Instant::now();
        while !dir.join("big").exists() && start.elapsed().as_secs() < 30 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(300));
        let killed = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let status = child.wait().unwrap();
        assert!(!status.success(), "SIG{signal}: the command finished first");
        assert_eq!(
            snapshot(dir),
            before,
            "SIG{signal}: something was left behind"
        );
    }
}
