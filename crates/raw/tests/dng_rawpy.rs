//! hdrkit's DNG files read by rawpy (LibRaw 0.22, PyPI `rawpy`, run at test time on the same
//! files): integer frames come back exactly, with their CFA, levels, colour and exposure; float
//! frames come back as LibRaw's integers, equal to ours within the precision it can return.
//!
//! What rawpy exposes, and what it says about a DNG of a camera LibRaw does not know:
//!
//! - `raw_image_visible`: the codes, `uint16` always. Float data is converted when the file is
//!   opened (the rule is in the `dng` module's docs and in [`libraw_float`]).
//! - `raw_pattern` with `color_desc` "RGBG": the CFA (the second green is colour 3);
//!   `black_level_per_channel` in that colour order (R, G, B, G2); `white_level`.
//! - `color_matrix`: LibRaw's camera-to-sRGB matrix, `inverse(rows normalised to sum 1 of
//!   ColorMatrix · xyz_from_srgb)`, and `daylight_whitebalance`, the reciprocals of those row
//!   sums — together they pin `ColorMatrix1`. `rgb_xyz_matrix` stays zero for a DNG of a camera
//!   outside LibRaw's own tables (LibRaw keeps the DNG matrix to itself), so it is only checked
//!   to be zero or ours.
//! - `camera_whitebalance`: `1/AsShotNeutral`.
//! - `other`: `shutter_speed`, `aperture`, `iso_speed` (LibRaw reads the last only from the EXIF
//!   IFD, which hdrkit writes as well as IFD 0).

use hdrkit_raw::dng::{write_dng, DngData, DngImage};
use hdrkit_raw::{Bayer, RawInfo};
use nalgebra::Matrix3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A `python3` that imports `modules` (rawpy brings numpy), or `None` after printing SKIPPED
/// naming the missing peer.
fn python(test: &str, modules: &[&str]) -> Option<PathBuf> {
    let py = std::env::var_os("HDRKIT_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| "python3".into());
    let probe = format!("import {}", modules.join(", "));
    match Command::new(&py).args(["-c", &probe]).output() {
        Ok(o) if o.status.success() => Some(py),
        _ => {
            eprintln!(
                "SKIPPED {test}: needs python3 with {} (python3 -m pip install rawpy)",
                modules.join(", ")
            );
            None
        }
    }
}

/// For every DNG named on the command line: `FILE <path>`, then `<key> <values…>` lines, and the
/// codes as little-endian u16 in `<path>.u16`.
const SCRIPT: &str = r#"
import sys, numpy as np, rawpy
def out(k, v):
    print(k, ' '.join(repr(float(x)) for x in np.ravel(v)))
for path in sys.argv[1:]:
    with rawpy.imread(path) as r:
        print('FILE', path)
        r.raw_image_visible.astype('<u2').tofile(path + '.u16')
        print('shape', *r.raw_image_visible.shape)
        print('cfa', ''.join(chr(r.color_desc[i]) for i in r.raw_pattern.ravel()))
        out('pattern', r.raw_pattern)
        out('black', r.black_level_per_channel)
        out('white', [r.white_level])
        out('color_matrix', np.asarray(r.color_matrix)[:3, :3])
        out('rgb_xyz', np.asarray(r.rgb_xyz_matrix)[:3, :3])
        out('daylight_wb', r.daylight_whitebalance[:3])
        out('camera_wb', r.camera_whitebalance[:3])
        o = r.other
        out('exposure', [o.shutter_speed, o.aperture, o.iso_speed])
"#;

type Report = HashMap<String, Vec<String>>;

/// Runs rawpy on `files`: one report per file.
fn rawpy(py: &Path, files: &[PathBuf]) -> HashMap<PathBuf, Report> {
    let out = Command::new(py)
        .arg("-c")
        .arg(SCRIPT)
        .args(files)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "rawpy failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut reports = HashMap::new();
    let mut current: Option<(PathBuf, Report)> = None;
    for line in String::from_utf8(out.stdout).unwrap().lines() {
        let mut words = line.split_whitespace();
        let key = words.next().unwrap_or_default().to_string();
        let rest: Vec<String> = words.map(str::to_string).collect();
        if key == "FILE" {
            reports.extend(current.take());
            current = Some((PathBuf::from(line[5..].trim()), Report::new()));
        } else if let Some((_, r)) = current.as_mut() {
            r.insert(key, rest);
        }
    }
    reports.extend(current);
    reports
}

fn numbers(r: &Report, key: &str) -> Vec<f64> {
    r.get(key)
        .unwrap_or_else(|| panic!("rawpy said nothing about {key}"))
        .iter()
        .map(|s| s.parse().unwrap())
        .collect()
}

fn read_u16(path: &Path, n: usize) -> Vec<u16> {
    let mut name = path.as_os_str().to_owned();
    name.push(".u16");
    let b = std::fs::read(&name).unwrap();
    assert_eq!(b.len(), 2 * n, "{}", path.display());
    b.chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect()
}

/// Linear sRGB (D65) to XYZ, as LibRaw has it (`xyz_rgb`).
const XYZ_FROM_SRGB: [[f64; 3]; 3] = [
    [0.412453, 0.357580, 0.180423],
    [0.212671, 0.715160, 0.072169],
    [0.019334, 0.119193, 0.950227],
];

fn info() -> RawInfo {
    RawInfo {
        make: "hdrkit".into(),
        model: "virtual camera".into(),
        exposure_time_s: Some(1.0 / 60.0),
        f_number: Some(4.0),
        iso: Some(200.0),
        xyz_to_camera: Some([
            [0.6722, -0.0635, -0.0963],
            [-0.4287, 1.2460, 0.2028],
            [-0.0908, 0.2162, 0.5668],
        ]),
        capture_time_s: Some(1_798_000_000.5),
        as_shot_neutral: Some([0.5, 1.0, 0.625]),
    }
}

/// The per-site black levels as LibRaw reports them: by colour R, G, B, G2 (`pattern` holds
/// the colour of each site).
fn black_by_site(r: &Report) -> [f64; 4] {
    let black = numbers(r, "black");
    let pattern = numbers(r, "pattern");
    std::array::from_fn(|s| black[pattern[s] as usize])
}

/// Everything but the data and the levels: CFA, colour and exposure.
fn check_metadata(r: &Report, name: &str, cfa: Bayer, info: &RawInfo) {
    assert_eq!(r["cfa"], [cfa.name()], "{name}: CFA");
    let m = Matrix3::from_fn(|i, j| info.xyz_to_camera.unwrap()[i][j]);
    let cam_rgb = m * Matrix3::from_fn(|i, j| XYZ_FROM_SRGB[i][j]);
    let sums: Vec<f64> = (0..3).map(|i| cam_rgb.row(i).sum()).collect();
    let normalised = Matrix3::from_fn(|i, j| cam_rgb[(i, j)] / sums[i]);
    let rgb_cam = normalised.try_inverse().unwrap();
    let got = numbers(r, "color_matrix");
    for (i, g) in got.iter().enumerate() {
        // The 1/10 000 steps of ColorMatrix1 and LibRaw's float arithmetic.
        let want = rgb_cam[(i / 3, i % 3)];
        assert!(
            (g - want).abs() < 2e-4,
            "{name}: color_matrix {got:?} vs {rgb_cam}"
        );
    }
    for (g, s) in numbers(r, "daylight_wb").iter().zip(&sums) {
        assert!((g * s - 1.0).abs() < 2e-4, "{name}: daylight white balance");
    }
    let rgb_xyz = numbers(r, "rgb_xyz");
    let ours = info.xyz_to_camera.unwrap();
    let ours: Vec<f64> = ours.iter().flatten().copied().collect();
    assert!(
        rgb_xyz.iter().all(|&v| v == 0.0)
            || rgb_xyz.iter().zip(&ours).all(|(a, b)| (a - b).abs() < 1e-4),
        "{name}: rgb_xyz_matrix {rgb_xyz:?}"
    );
    for (g, n) in numbers(r, "camera_wb")
        .iter()
        .zip(info.as_shot_neutral.unwrap())
    {
        assert!((g * n - 1.0).abs() < 1e-6, "{name}: camera white balance");
    }
    let e = numbers(r, "exposure");
    let want = [
        info.exposure_time_s.unwrap(),
        info.f_number.unwrap(),
        info.iso.unwrap(),
    ];
    for (g, w) in e.iter().zip(want) {
        // rawpy returns f32.
        assert!(
            (g / w - 1.0).abs() < 1e-6,
            "{name}: exposure {e:?} vs {want:?}"
        );
    }
}

/// Deterministic codes `0..=white`, a few under the black level.
fn codes(n: usize, white: u32, seed: usize) -> Vec<u16> {
    (0..n)
        .map(|i| (((i + seed) * 2_654_435_761) % (white as usize + 1)) as u16)
        .collect()
}

#[test]
fn rawpy_reads_integer_dngs_exactly() {
    let Some(py) = python("dng_rawpy", &["rawpy"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let info = info();
    let (w, h) = (64, 48);
    let mut cases = Vec::new();
    for (bits, base) in [(12u32, 128.0f32), (14, 512.0)] {
        for (k, cfa) in [Bayer::RGGB, Bayer::BGGR, Bayer::GRBG, Bayer::GBRG]
            .into_iter()
            .enumerate()
        {
            let white = (1u32 << bits) - 1;
            // Distinct per site, so a site read as another's colour shows.
            let black = [base, base + 3.0, base + 7.0, base + 12.0];
            let path = dir.path().join(format!("{bits}_{}.dng", cfa.name()));
            let data = codes(w * h, white, k);
            let image = DngImage {
                width: w,
                height: h,
                data: DngData::U16(&data),
                cfa,
                black,
                white: white as f32,
                info: &info,
            };
            write_dng(&path, &image).unwrap();
            cases.push((path, cfa, black, white, data));
        }
    }
    let files: Vec<PathBuf> = cases.iter().map(|c| c.0.clone()).collect();
    let reports = rawpy(&py, &files);
    for (path, cfa, black, white, data) in &cases {
        let name = path.file_name().unwrap().to_string_lossy();
        let r = &reports[path];
        assert_eq!(r["shape"], [h.to_string(), w.to_string()], "{name}");
        assert!(read_u16(path, w * h) == *data, "{name}: codes differ");
        assert_eq!(
            black_by_site(r),
            black.map(f64::from),
            "{name}: black levels"
        );
        assert_eq!(
            numbers(r, "white"),
            [f64::from(*white)],
            "{name}: white level"
        );
        check_metadata(r, &name, *cfa, &info);
    }
}

/// LibRaw's conversion of float samples to integers, as found by experiment (see the `dng`
/// module docs): the factor `k` and whether it applies.
fn libraw_float(white: f32, data: &[f32]) -> f32 {
    let m = data.iter().fold(white.max(1.0), |m, &v| m.max(v));
    if !(4096.0..=32767.0).contains(&m) {
        16383.0 / m
    } else {
        1.0
    }
}

#[test]
fn rawpy_reads_float_dngs_within_its_integer_precision() {
    let Some(py) = python("dng_rawpy", &["rawpy"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let info = info();
    let (w, h) = (64, 48);
    let wave = |i: usize| (i as f32 * 0.618_034).fract();
    // (name, white, black, data): normalised as a merge writes it (highlights above white, noise
    // below black: scaled to 16383 at the largest sample); code units LibRaw keeps (its largest
    // value in 4096..=32767: truncated only); code units above 32767 (scaled down).
    let cases: Vec<(&str, f32, [f32; 4], Vec<f32>)> = vec![
        (
            "normalised",
            1.0,
            [0.0; 4],
            (0..w * h).map(|i| wave(i) * 2.5 - 0.02).collect(),
        ),
        (
            "codes",
            16383.0,
            [512.0, 515.0, 519.0, 524.0],
            (0..w * h).map(|i| 400.0 + wave(i) * 19_000.0).collect(),
        ),
        (
            "large",
            65535.0,
            [2048.0, 2051.0, 2055.0, 2060.0],
            (0..w * h).map(|i| 1900.0 + wave(i) * 70_000.0).collect(),
        ),
    ];
    let cfa = Bayer::GRBG;
    let mut files = Vec::new();
    for (name, white, black, data) in &cases {
        let path = dir.path().join(format!("{name}.dng"));
        let image = DngImage {
            width: w,
            height: h,
            data: DngData::F32(data),
            cfa,
            black: *black,
            white: *white,
            info: &info,
        };
        write_dng(&path, &image).unwrap();
        files.push(path);
    }
    let reports = rawpy(&py, &files);
    for ((name, white, black, data), path) in cases.iter().zip(&files) {
        let r = &reports[path];
        let k = libraw_float(*white, data);
        let got = read_u16(path, w * h);
        // LibRaw truncates max(v, 0)·k: never above it, less than one code below.
        let worst = data
            .iter()
            .zip(&got)
            .map(|(&v, &g)| f64::from(v.max(0.0) * k) - f64::from(g))
            .fold(0.0f64, |a, d| {
                assert!((-1e-3..1.0 + 1e-3).contains(&d), "{name}: {d}");
                a.max(d)
            });
        assert!(
            worst > 0.0,
            "{name}: fractions are expected to be truncated"
        );
        let scaled = k != 1.0;
        let want_white = if scaled { 16383.0 } else { f64::from(*white) };
        assert_eq!(numbers(r, "white"), [want_white], "{name}: white level");
        let want_black = black.map(|b| f64::from((b.trunc() * k).trunc()));
        for (g, b) in black_by_site(r).iter().zip(want_black) {
            assert!((g - b).abs() <= 1.0, "{name}: black {g} vs {b}");
        }
        check_metadata(r, name, cfa, &info);
    }
}
