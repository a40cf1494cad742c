//! End-to-end: `hdrkit capture --virtual`, `hdrkit stereo spatial|pairs`, `hdrkit video`, and
//! their answers to bad input.

mod common;

use common::{assert_fails, hdrkit, ok_json, stderr};
use std::path::{Path, PathBuf};

/// A small virtual capture in `dir/name` (96x64 unless `extra` gives --width).
fn capture(dir: &Path, name: &str, extra: &[&str]) -> (PathBuf, serde_json::Value) {
    let out = dir.join(name);
    let mut args = vec!["--json", "capture", "--virtual", "--height", "64"];
    if !extra.contains(&"--width") {
        args.extend_from_slice(&["--width", "96"]);
    }
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    args.extend_from_slice(extra);
    let json = ok_json(&hdrkit(&args, dir));
    (out, json)
}

/// `hdrkit [--json] stereo MODE --left L --right R --out OUT EXTRA…` in `dir`.
fn stereo(
    dir: &Path,
    mode: &str,
    (left, right): (&Path, &Path),
    out: &Path,
    extra: &[&str],
) -> std::process::Output {
    let mut args = vec![
        "--json",
        "stereo",
        mode,
        "--left",
        s(left),
        "--right",
        s(right),
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    hdrkit(&args, dir)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn capture_in_lockstep_stays_within_tolerance_and_free_running_drifts() {
    let tmp = tempfile::tempdir().unwrap();
    let spatial = [
        "--mode",
        "spatial",
        "--times",
        "1/150,1/37",
        "--frames",
        "200",
    ];
    let (rig, sync) = capture(tmp.path(), "sync", &spatial);
    let tol = sync["lockstep_tolerance_s"].as_f64().unwrap();
    assert!(sync["max_start_spread_s"].as_f64().unwrap() <= tol);
    let mut free_args = spatial.to_vec();
    free_args.extend_from_slice(&["--sync", "free"]);
    let (_, free) = capture(tmp.path(), "free", &free_args);
    // The short camera runs ahead by the exposure difference every frame.
    let last = free["last_start_spread_s"].as_f64().unwrap();
    assert!(last > 100.0 * tol, "free-running cameras drift: {last} s");
    assert_eq!(
        files(&rig.join("left")).len(),
        201,
        "200 frames and exposures.txt"
    );
    let csv = std::fs::read_to_string(rig.join("capture.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 200);
}

#[test]
fn spatial_mode_keeps_frame_count_and_order() {
    let tmp = tempfile::tempdir().unwrap();
    let (rig, _) = capture(
        tmp.path(),
        "rig",
        &[
            "--mode",
            "spatial",
            "--times",
            "1/150,1/37",
            "--frames",
            "3",
        ],
    );
    let out = tmp.path().join("hdr");
    let (left, right) = (rig.join("left"), rig.join("right"));
    let views = (left.as_path(), right.as_path());
    let response = rig.join("response_true.csv");
    let preview = tmp.path().join("preview");
    let j = ok_json(&stereo(
        tmp.path(),
        "spatial",
        views,
        &out,
        &[
            "--response",
            s(&response),
            "--disparity",
            "--preview",
            s(&preview),
        ],
    ));
    assert_eq!(j["frames"], 3);
    for view in ["left", "right"] {
        assert_eq!(
            files(&out.join(view)),
            ["frame_00000.exr", "frame_00001.exr", "frame_00002.exr"]
        );
    }
    assert_eq!(
        files(&out.join("disparity")).len(),
        12,
        "PFM and PNG per view and frame"
    );
    assert_eq!(files(&tmp.path().join("preview")).len(), 3);
    // Raw video output, read back.
    let raw = tmp.path().join("raw");
    let o = stereo(tmp.path(), "spatial", views, &raw, &["--raw"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info = ok_json(&hdrkit(
        &["--json", "video", "info", s(&raw.join("right.hkrv"))],
        tmp.path(),
    ));
    assert_eq!(
        (info["frames"].as_u64(), info["camera_id"].as_u64()),
        (Some(3), Some(1))
    );
    let back = tmp.path().join("back");
    let o = hdrkit(
        &["video", "convert", s(&raw.join("right.hkrv")), s(&back)],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files(&back).len(), 3);
}

#[test]
fn exposure_pairs_are_scored_and_drawn() {
    let tmp = tempfile::tempdir().unwrap();
    let (rig, _) = capture(tmp.path(), "still", &["--frames", "1", "--truth"]);
    for view in ["left", "right"] {
        let o = hdrkit(
            &[
                "simulate",
                "--radiance",
                s(&rig.join(format!("truth/{view}_00000.exr"))),
                "--times",
                "0.004,0.012,0.036,0.108",
                "--curve",
                "linear",
                "--out",
                s(&tmp.path().join(view)),
            ],
            tmp.path(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let out = tmp.path().join("pairs");
    let j = ok_json(&hdrkit(
        &[
            "--json",
            "stereo",
            "pairs",
            "--left",
            s(&tmp.path().join("left")),
            "--right",
            s(&tmp.path().join("right")),
            "--out",
            s(&out),
        ],
        tmp.path(),
    ));
    assert_eq!(
        files(&out),
        ["pairs.csv", "pairs_spatial.png", "pairs_temporal.png"]
    );
    assert!(
        j["best_temporal"]["score"].as_f64().unwrap()
            >= j["best_spatial"]["score"].as_f64().unwrap()
    );
}

#[test]
fn bad_stereo_input_is_refused_and_nothing_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let spatial = [
        "--mode",
        "spatial",
        "--times",
        "1/150,1/37",
        "--frames",
        "3",
    ];
    let (rig, _) = capture(tmp.path(), "rig", &spatial);
    let mut big = vec!["--width", "128"];
    big.extend_from_slice(&spatial);
    let (other, _) = capture(tmp.path(), "big", &big);
    let out = tmp.path().join("hdr");
    let run = |left: &Path, right: &Path| stereo(tmp.path(), "spatial", (left, right), &out, &[]);
    // Views of different sizes.
    let o = run(&rig.join("left"), &other.join("right"));
    assert_fails(&o, &["views differ", "96x64", "128x64"], Some(&out));
    // A response of another bit depth.
    let deep = tmp.path().join("deep.csv");
    let o = hdrkit(
        &[
            "simulate",
            "--scene",
            "window",
            "--bits",
            "12",
            "--frames",
            "2",
            "--out",
            s(&tmp.path().join("sim12")),
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::copy(tmp.path().join("sim12/response_true.csv"), &deep).unwrap();
    let (left, right) = (rig.join("left"), rig.join("right"));
    let o = stereo(
        tmp.path(),
        "spatial",
        (&left, &right),
        &out,
        &["--response", s(&deep)],
    );
    assert_fails(
        &o,
        &["deep.csv", "12-bit response", "8-bit images"],
        Some(&out),
    );
    // A missing frame.
    std::fs::remove_file(other.join("left/frame_00001.png")).unwrap();
    let o = run(&other.join("left"), &other.join("right"));
    assert_fails(&o, &["frame 1", "missing"], Some(&out));
    // No times anywhere.
    std::fs::remove_file(rig.join("right/exposures.txt")).unwrap();
    let o = run(&rig.join("left"), &rig.join("right"));
    assert_fails(&o, &["--right-times"], Some(&out));
    // A truncated raw video.
    let raw = tmp.path().join("cut.hkrv");
    std::fs::write(&raw, b"HKRV\x01\0\0\0\x03\0\0\0\0\0\0\0\x40\0\0\0").unwrap();
    let o = hdrkit(&["video", "info", s(&raw)], tmp.path());
    assert_fails(&o, &["cut.hkrv", "truncated"], None);
    // Capture needs --virtual.
    let o = hdrkit(&["capture", "--out", s(&tmp.path().join("x"))], tmp.path());
    assert_fails(&o, &["--virtual"], Some(&tmp.path().join("x")));
}

#[test]
fn temporal_mode_keeps_frame_count_and_refuses_a_broken_cycle() {
    let tmp = tempfile::tempdir().unwrap();
    let (rig, _) = capture(
        tmp.path(),
        "rig",
        &[
            "--mode",
            "temporal",
            "--times",
            "1/150,1/37",
            "--frames",
            "5",
        ],
    );
    let out = tmp.path().join("hdr");
    let views = (rig.join("left"), rig.join("right"));
    let views = (views.0.as_path(), views.1.as_path());
    let j = ok_json(&stereo(tmp.path(), "temporal", views, &out, &["--raw"]));
    assert_eq!(j["frames"], 5, "5 frames in, 5 HDR frames out per camera");
    assert_eq!(j["cycle"], serde_json::json!([2, 2]));
    let info = ok_json(&hdrkit(
        &["--json", "video", "info", s(&out.join("left.hkrv"))],
        tmp.path(),
    ));
    assert_eq!(info["frames"], 5);
    // Frame 3 taken at the wrong time for a 2-exposure cycle.
    let list = rig.join("right/exposures.txt");
    let text = std::fs::read_to_string(&list).unwrap();
    let broken: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with("frame_00003") {
                "frame_00003.png 0.0066666".into()
            } else {
                l.into()
            }
        })
        .collect();
    std::fs::write(&list, broken.join("\n")).unwrap();
    let bad = tmp.path().join("bad");
    let o = stereo(tmp.path(), "temporal", views, &bad, &["--cycle", "2"]);
    assert_fails(&o, &["frame 3"], Some(&bad));
    let o = stereo(tmp.path(), "temporal", views, &bad, &[]);
    assert_fails(&o, &["--cycle"], Some(&bad));
}

#[test]
fn single_images_take_their_own_time_from_the_list_beside_them() {
    let tmp = tempfile::tempdir().unwrap();
    // Alternating exposures: frame 0 is short, frame 1 long, in both folders.
    let (rig, _) = capture(
        tmp.path(),
        "rig",
        &[
            "--mode",
            "temporal",
            "--times",
            "1/150,1/37",
            "--frames",
            "2",
        ],
    );
    let out = tmp.path().join("pair");
    let (left, right) = (
        rig.join("left/frame_00001.png"),
        rig.join("right/frame_00000.png"),
    );
    let j = ok_json(&stereo(tmp.path(), "spatial", (&left, &right), &out, &[]));
    assert_eq!(j["frames"], 1);
    assert_eq!(files(&out.join("left")), ["frame_00000.exr"]);
}
