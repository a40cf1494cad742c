//! `hdrkit merge --align homography` end to end: a hand-held bracket from the virtual camera
//! (rotation, scale and shift between the exposures, 2 stops apart) written as PNGs, merged.

mod common;

use common::{assert_fails, hdrkit, stderr};
use hdrkit_align::Homography;
use hdrkit_core::Radiance;
use hdrkit_simulate::{auto_times, Bracketing, Camera, Scene};
use std::path::Path;

const W: usize = 320;
const H: usize = 240;
const MARGIN: usize = 80;

/// Frame pixel → canvas pixel: rotation by `degrees` and scale `scale` about the frame's
/// centre, then a shift by `shift`, inside a canvas `MARGIN` px larger on every side.
fn motion(degrees: f64, scale: f64, shift: (f64, f64)) -> Homography {
    let (cx, cy) = ((W as f64 - 1.0) / 2.0, (H as f64 - 1.0) / 2.0);
    let (s, c) = degrees.to_radians().sin_cos();
    let (a, b) = (scale * c, scale * s);
    let (tx, ty) = (cx + MARGIN as f64 + shift.0, cy + MARGIN as f64 + shift.1);
    Homography([
        [a, -b, tx - a * cx + b * cy],
        [b, a, ty - b * cx - a * cy],
        [0.0, 0.0, 1.0],
    ])
}

/// The `W × H` radiance a frame sees of `canvas` through `g` (bilinear).
fn view(canvas: &Radiance, g: &Homography) -> Radiance {
    let mut data = Vec::with_capacity(W * H * 3);
    for y in 0..H {
        for x in 0..W {
            let (u, v) = g.map(x as f64, y as f64).unwrap();
            let (x0, y0) = (u as usize, v as usize);
            let (fx, fy) = ((u - x0 as f64) as f32, (v - y0 as f64) as f32);
            let p = |xx, yy| canvas.pixel(xx, yy);
            let (a, b, c, d) = (p(x0, y0), p(x0 + 1, y0), p(x0, y0 + 1), p(x0 + 1, y0 + 1));
            for k in 0..3 {
                let top = a[k] + fx * (b[k] - a[k]);
                let bot = c[k] + fx * (d[k] - c[k]);
                data.push(top + fy * (bot - top));
            }
        }
    }
    Radiance::from_vec(W, H, 3, data).unwrap()
}

/// Writes `scene` seen through `motions`, exposures 2 stops apart around the middle one (times
/// `gain` times those that bracket the scene), as `f0.png`, `f1.png`, ... in `dir`; returns
/// the paths and the `--times` list.
fn write_bracket(
    dir: &Path,
    scene: Scene,
    motions: &[Homography],
    gain: f64,
) -> (Vec<String>, String) {
    let camera = Camera::default();
    let canvas = scene.render(W + 2 * MARGIN, H + 2 * MARGIN, 3).unwrap();
    let still = view(&canvas, &motion(0.0, 1.0, (0.0, 0.0)));
    let mid = gain * auto_times(&still, 7, &camera, &Bracketing::default()).unwrap()[3];
    let n = motions.len();
    let mut paths = Vec::new();
    let mut times = Vec::new();
    for (i, g) in motions.iter().enumerate() {
        let t = mid * (2.0 * (i as f64 - (n / 2) as f64)).exp2();
        let codes = camera.expose(&view(&canvas, g), t, i as u64).unwrap();
        let path = dir.join(format!("f{i}.png"));
        hdrkit_io::write_codes(&path, &codes).unwrap();
        paths.push(path.to_string_lossy().into_owned());
        times.push(format!("{t}"));
    }
    (paths, times.join(","))
}

/// The number after `key` in `text` (e.g. "rotation " in "rotation -2.51° ...").
fn number_after(text: &str, key: &str) -> f64 {
    let rest = &text[text
        .find(key)
        .unwrap_or_else(|| panic!("no '{key}' in {text}"))
        + key.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '-' || c == '.'))
        .unwrap_or(rest.len());
    rest[..end].parse().unwrap()
}

#[test]
fn merge_aligns_a_rotated_bracket_by_homography() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let motions = [
        motion(2.5, 1.02, (-35.0, 20.0)),
        motion(0.0, 1.0, (0.0, 0.0)),
        motion(-2.0, 0.98, (30.0, -25.0)),
    ];
    let (frames, times) = write_bracket(d, Scene::Window, &motions, 1.0);
    let out = d.join("out.exr");
    let mut args = vec!["merge", "--align", "homography", "--times", &times];
    args.extend(frames.iter().map(String::as_str));
    args.extend(["-o", out.to_str().unwrap()]);
    let o = hdrkit(&args, d);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(out.is_file(), "{e}");
    let line = e
        .lines()
        .find(|l| l.starts_with("aligned to "))
        .unwrap_or_else(|| panic!("no alignment line: {e}"));
    eprintln!("{line}");
    assert!(line.contains("f1.png (homography)"), "{line}");
    // One entry per moved frame; the rotation and scale are the map's, reference → frame: the
    // inverse of the camera's.
    for (name, degrees, scale) in [("f0.png", 2.5, 1.02), ("f2.png", -2.0, 0.98)] {
        let part = &line[line.find(&format!("{name} shift (")).unwrap()..];
        let found = number_after(part, "rotation ");
        assert!(
            (found + degrees).abs() < 0.05,
            "{name}: rotation {found}: {line}"
        );
        let s = number_after(part, "scale ");
        assert!((s * scale - 1.0).abs() < 0.002, "{name}: scale {s}: {line}");
        assert!(part.contains("correlation 0.9"), "{line}");
    }
    // Cropped to the common area.
    let kept = line.rsplit("; ").next().unwrap();
    let (w, h) = kept.trim_end_matches(" kept").split_once('x').unwrap();
    let (w, h): (usize, usize) = (w.parse().unwrap(), h.parse().unwrap());
    assert!(w < W && h < H && w > 150 && h > 100, "{line}");
    let map = hdrkit_io::read_radiance(&out).unwrap();
    assert_eq!((map.width(), map.height()), (w, h));
}

#[test]
fn frames_of_another_scene_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let still = motion(0.0, 1.0, (0.0, 0.0));
    let (window, times) = write_bracket(d, Scene::Window, &[still, still, still], 1.0);
    // The first frame replaced by the chart, exposed short enough to stay the darkest.
    let chart = d.join("chart");
    std::fs::create_dir(&chart).unwrap();
    let (other, _) = write_bracket(&chart, Scene::Chart, &[still], 1.0 / 16.0);
    let out = d.join("out.exr");
    let mut args = vec!["merge", "--align", "homography", "--times", &times];
    args.extend([other[0].as_str(), window[1].as_str(), window[2].as_str()]);
    args.extend(["-o", out.to_str().unwrap()]);
    let o = hdrkit(&args, d);
    eprintln!("{}", stderr(&o));
    assert_fails(&o, &["f0.png", "did not converge"], Some(&out));
}
