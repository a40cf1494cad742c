//! `--calibration auto`, the default of `calibrate` and of `merge` without `--response`: the
//! choice and every candidate's score are reported, and the response written is valid.

mod common;

use common::{hdrkit, ok_json, simulated};

#[test]
fn calibrate_and_merge_choose_their_calibration_and_say_why() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let sim = simulated(d);
    let list = sim.join("exposures.txt");
    let resp = d.join("response.csv");
    let o = hdrkit(
        &[
            "--json",
            "calibrate",
            "--exposures",
            list.to_str().unwrap(),
            "-o",
            resp.to_str().unwrap(),
        ],
        d,
    );
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let j = ok_json(&o);
    assert_eq!(j["method"], "auto");
    let auto = &j["report"]["auto"];
    let candidates = auto["candidates"].as_array().unwrap();
    assert!(candidates.len() >= 4, "{auto}");
    // Every candidate is either scored or says why not.
    assert!(candidates
        .iter()
        .all(|c| c["psnr_db"].is_number() || c["failure"].is_string()));
    let chosen = auto["chosen_settings"].as_str().unwrap();
    assert!(
        err.contains("automatic calibration: ") && err.contains(chosen),
        "{err}"
    );
    // The response is positive and non-decreasing above black.
    let csv = std::fs::read_to_string(&resp).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(1).map(|v| v.parse().unwrap()).collect())
        .collect();
    for c in 0..3 {
        assert!(rows[1..255].iter().all(|r| r[c] > 0.0));
        assert!(rows.windows(2).all(|p| p[1][c] >= p[0][c]));
    }

    let out = d.join("scene.exr");
    let o = hdrkit(
        &[
            "--json",
            "merge",
            "--exposures",
            list.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        d,
    );
    let j = ok_json(&o);
    assert_eq!(j["method"], "noise-optimal");
    assert!(j["calibration"]["auto"]["chosen"].is_string(), "{j}");
    assert!(j["noise_model"]["model_error"].is_number());
    // The explicit form keeps working exactly as before.
    let o = hdrkit(
        &[
            "--json",
            "merge",
            "--calibration",
            "debevec",
            "--exposures",
            list.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        d,
    );
    let j = ok_json(&o);
    assert_eq!(j["calibration"]["method"], "debevec");
    assert!(j["calibration"].get("auto").is_none());
}
