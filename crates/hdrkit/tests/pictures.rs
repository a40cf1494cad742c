//! Pictures of real data: the false-colour map and the stop histogram of Debevec's Memorial
//! Church radiance map, a contact sheet of its 16 exposures beside a tone-mapped result, and the
//! colour maps against OpenCV's. Copies go to `target/pictures/` for people to look at.

mod common;

use hdrkit::viz::{
    box_resize, contact_sheet, exposure_label, false_colour, false_colour_with_layout,
    histogram_data, radiance_histogram, BarTicks, ColourMap, ContactOptions, FalseColourOptions,
    HistogramOptions, RgbImage,
};
use std::path::{Path, PathBuf};

/// Writes `img` as `name` into `tmp` (read back to prove it is a valid PNG) and copies it to
/// `target/pictures/`.
fn save(tmp: &Path, name: &str, img: &RgbImage) {
    let png = hdrkit::viz::encode_png(img).unwrap();
    let path = tmp.join(name);
    std::fs::write(&path, &png).unwrap();
    let back = hdrkit::io::read_codes(&path).unwrap();
    assert_eq!(
        (back.width(), back.height(), back.channels()),
        (img.width() as usize, img.height() as usize, 3)
    );
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target"))
        .join("pictures");
    if std::fs::create_dir_all(&target).is_ok() {
        let _ = std::fs::write(target.join(name), &png);
        eprintln!("wrote {}", target.join(name).display());
    }
}

/// Index of the colour-map entry (of 256) nearest to `c`, and its distance (max channel).
fn nearest(table: &[[u8; 3]], c: [u8; 3]) -> (usize, i32) {
    table
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let d = (0..3)
                .map(|k| (i32::from(t[k]) - i32::from(c[k])).abs())
                .max()
                .unwrap();
            (i, d)
        })
        .min_by_key(|p| p.1)
        .unwrap()
}

/// The `k × k` block (on a k grid) of highest or lowest mean luminance among blocks without
/// zero pixels: its top-left corner.
fn extreme_block(lum: &[f32], w: usize, h: usize, k: usize, brightest: bool) -> (usize, usize) {
    let mut best = (0, 0, if brightest { f64::MIN } else { f64::MAX });
    for by in (0..h - k).step_by(k) {
        for bx in (0..w - k).step_by(k) {
            let vals: Vec<f32> = (by..by + k)
                .flat_map(|y| lum[y * w + bx..y * w + bx + k].to_vec())
                .collect();
            if vals.iter().any(|v| v.is_nan() || *v <= 0.0) {
                continue;
            }
            let m = vals.iter().map(|&v| f64::from(v)).sum::<f64>() / vals.len() as f64;
            if (brightest && m > best.2) || (!brightest && m < best.2) {
                best = (bx, by, m);
            }
        }
    }
    (best.0, best.1)
}

#[test]
fn memorial_false_colour_map() {
    let Some((_, img)) = common::hdr::memorial() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let opts = FalseColourOptions {
        title: "Memorial Church: luminance".into(),
        ..Default::default()
    };
    let (pic, lay) = false_colour_with_layout(&img, &opts).unwrap();
    save(tmp.path(), "memorial_false_colour.png", &pic);
    let (w, h) = (img.width() as u32, img.height() as u32);
    assert!(
        pic.width() > w + 60 && pic.height() > h,
        "{:?}",
        pic.dimensions()
    );

    // The range is the 0.1/99.9 percentiles of the positive luminances.
    let lum = img.luminance();
    let (lo, hi, stops) = hdrkit::core::stats::dynamic_range(&lum, 0.1, 99.9).unwrap();
    assert_eq!(lay.range, (lo, hi));
    eprintln!(
        "range {lo:.4} .. {hi:.2} ({stops:.1} stops), {} invalid",
        lay.invalid_pixels
    );

    // The colour bar, read bottom to top, runs through the colour map in order, end to end.
    let table = ColourMap::Viridis.table(256);
    let (x0, y0, x1, y1) = lay.bar.unwrap();
    let xc = (x0 + x1) / 2;
    let idx: Vec<usize> = (y0..y1)
        .rev()
        .map(|y| {
            let (i, d) = nearest(&table, pic.get_pixel(xc, y).0);
            assert!(d <= 2, "bar row {y} is off the map by {d}");
            i
        })
        .collect();
    // Row r of n is the map at r/(n-1); nearest-entry lookups may step back where neighbouring
    // entries round to nearly one colour, never by more than 2 entries.
    let n = idx.len();
    for (r, y) in (y0..y1).rev().enumerate() {
        let want = ColourMap::Viridis.at(r as f64 / (n - 1) as f64);
        let got = pic.get_pixel(xc, y).0;
        let d = (0..3)
            .map(|k| (i32::from(want[k]) - i32::from(got[k])).abs())
            .max();
        assert!(d.unwrap() <= 2, "bar row {y}: {got:?} vs {want:?}");
    }
    let mut top = 0;
    for &i in &idx {
        assert!(i + 2 >= top, "bar not monotone: {idx:?}");
        top = top.max(i);
    }
    assert_eq!((idx[0], *idx.last().unwrap()), (0, 255));
    // Decade ticks, labelled.
    let labels: Vec<&str> = lay.ticks.iter().map(|t| t.2.as_str()).collect();
    eprintln!("ticks {labels:?}");
    assert!(labels.len() >= 3 && labels.contains(&"1"), "{labels:?}");

    // The brightest 16x16 block (in the windows) is in the top colours, the darkest in the
    // bottom ones.
    let (ox, oy) = lay.image_origin;
    let mean_index = |(bx, by): (usize, usize)| {
        let mut s = 0usize;
        for y in by..by + 16 {
            for x in bx..bx + 16 {
                s += nearest(&table, pic.get_pixel(ox + x as u32, oy + y as u32).0).0;
            }
        }
        s as f64 / 256.0
    };
    let bright = extreme_block(&lum, w as usize, h as usize, 16, true);
    let dark = extreme_block(&lum, w as usize, h as usize, 16, false);
    let (bi, di) = (mean_index(bright), mean_index(dark));
    eprintln!("brightest block {bright:?}: index {bi:.1}; darkest {dark:?}: index {di:.1}");
    assert!(bi >= 240.0, "{bi}");
    assert!(di <= 40.0, "{di}");

    // The seed's style (Fig. 9 of the polarization paper: blue low, red high), with contours
    // every 2 stops, for the eye.
    let seed = FalseColourOptions {
        map: ColourMap::Turbo,
        ticks: BarTicks::Stops,
        contour_stops: Some(2.0),
        title: "Memorial: turbo, contours every 2 stops".into(),
        ..Default::default()
    };
    let pic2 = false_colour(&img, &seed).unwrap();
    assert_eq!(pic2.height(), pic.height());
    save(tmp.path(), "memorial_false_colour_turbo.png", &pic2);

    // Zeroed pixels (a 40x40 corner) are magenta, counted, and explained under the bar.
    let mut holed = img.clone();
    for y in 0..40 {
        holed.data_mut()[y * img.width() * 3..(y * img.width() + 40) * 3].fill(0.0);
    }
    let (pic3, lay3) = false_colour_with_layout(&holed, &opts).unwrap();
    assert_eq!(lay3.invalid_pixels, 1600);
    assert_eq!(pic3.get_pixel(ox + 20, oy + 20).0, [255, 0, 255]);
    let (_, _, bx1, by1) = lay3.bar.unwrap();
    let swatch =
        (by1..pic3.height()).find(|&y| pic3.get_pixel((x0 + bx1) / 2, y).0 == [255, 0, 255]);
    assert!(swatch.is_some(), "no 0/NaN swatch under the bar");
    save(tmp.path(), "memorial_false_colour_zeros.png", &pic3);
}

#[test]
fn memorial_histogram_in_stops() {
    let Some((_, img)) = common::hdr::memorial() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let opts = HistogramOptions {
        title: "Memorial Church: luminance in stops".into(),
        ..Default::default()
    };
    let hist = histogram_data(&img, &opts).unwrap();
    let lum = img.luminance();
    // The reported dynamic range is the shared statistic's.
    let dr = hdrkit::core::stats::dynamic_range(&lum, 0.1, 99.9).unwrap();
    assert_eq!(hist.dynamic_range, Some(dr));
    eprintln!(
        "median {:.4}, {} bins, {} zeros, dynamic range {:.2} stops",
        hist.reference,
        hist.luminance.len(),
        hist.zeros,
        dr.2
    );
    // Every pixel is counted once.
    let binned: u64 = hist.luminance.iter().sum();
    assert_eq!(
        binned + hist.zeros + hist.non_finite,
        img.pixel_count() as u64
    );
    // The percentiles fall in the bins where the cumulative count crosses 0.1 % and 99.9 %.
    let bin_of = |v: f64| ((hist.stops(v) * 4.0).round() as i64 - hist.first_bin) as usize;
    let cum = |i: usize| hist.luminance[..i].iter().sum::<u64>() as f64;
    for (v, p) in [(dr.0, 0.001), (dr.1, 0.999)] {
        let i = bin_of(v);
        let target = p * binned as f64;
        assert!(cum(i) <= target && target <= cum(i + 1), "{v} in bin {i}");
    }
    // A bin recounted from its definition: |log2(L/median)·4 − k| < ½.
    let k = hist.first_bin + hist.luminance.len() as i64 / 2;
    let direct = lum
        .iter()
        .filter(|&&l| {
            l > 0.0 && ((f64::from(l) / hist.reference).log2() * 4.0 - k as f64).abs() < 0.5
        })
        .count() as u64;
    assert_eq!(direct, hist.luminance[(k - hist.first_bin) as usize]);
    // The plot, and a log-count variant with R, G, B.
    let plot = radiance_histogram(&img, &opts).unwrap();
    assert_eq!(plot.dimensions(), (900, 600));
    save(tmp.path(), "memorial_histogram.png", &plot);
    let log = HistogramOptions {
        log_y: true,
        per_channel: true,
        y: hdrkit::viz::HistogramY::Count,
        ..opts
    };
    save(
        tmp.path(),
        "memorial_histogram_log.png",
        &radiance_histogram(&img, &log).unwrap(),
    );
    // The JSON parses (Python's json as the judge) and carries the bins and the range.
    let json = serde_json::to_string(&hist).unwrap();
    let parsed: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(parsed["dynamic_range"]["stops"].as_f64(), Some(dr.2));
    if let Some(py) = common::peer::python("memorial_histogram_in_stops", &["json"]) {
        let path = tmp.path().join("memorial_histogram.json");
        std::fs::write(&path, &json).unwrap();
        let script = "import sys, json\nh = json.load(open(sys.argv[1]))\n\
                      print(len(h['bins']), sum(b['luminance'] for b in h['bins']), \
                      h['dynamic_range']['stops'])";
        let out = common::peer::run_python(&py, script, &[path.to_str().unwrap()]);
        let f: Vec<f64> = out.split_whitespace().map(|t| t.parse().unwrap()).collect();
        assert_eq!(f[0] as usize, hist.luminance.len());
        assert_eq!(f[1] as u64, binned);
        assert!((f[2] - dr.2).abs() < 1e-12);
    }
}

/// Mean linear-light value of an 8-bit sRGB region.
fn linear_mean(img: &RgbImage, x0: u32, y0: u32, w: u32, h: u32) -> f64 {
    let lin = |v: u8| {
        let x = f64::from(v) / 255.0;
        if x <= 0.04045 {
            x / 12.92
        } else {
            ((x + 0.055) / 1.055).powf(2.4)
        }
    };
    let mut s = 0.0;
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            s += img.get_pixel(x, y).0.iter().map(|&v| lin(v)).sum::<f64>();
        }
    }
    s / f64::from(3 * w * h)
}

#[test]
fn memorial_contact_sheet() {
    let (Some((_, img)), Some(list)) = (common::hdr::memorial(), common::memorial_exposures())
    else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    assert_eq!(list.len(), 16);
    let frames: Vec<(String, RgbImage)> = list
        .iter()
        .map(|(path, t)| {
            let c = hdrkit::io::read_codes(path).unwrap();
            let v = common::hdr::u8_codes(&c);
            let rgb = RgbImage::from_raw(c.width() as u32, c.height() as u32, v).unwrap();
            (exposure_label(*t), rgb)
        })
        .collect();
    assert_eq!(frames[0].0, "32 s");
    assert_eq!(frames[15].0, "1/1024 s");
    let (mapped, _) = hdrkit::tonemap::reinhard_global(&img, &Default::default());
    let codes = hdrkit::tonemap::encode_u8(&mapped, hdrkit::tonemap::Encoding::Srgb);
    let result = RgbImage::from_raw(img.width() as u32, img.height() as u32, codes).unwrap();
    let opts = ContactOptions {
        title: "Memorial Church, 32 s to 1/1024 s".into(),
        ..Default::default()
    };
    let sheet = contact_sheet(&frames, Some(("Reinhard global", &result)), &opts).unwrap();
    save(tmp.path(), "memorial_contact_sheet.png", &sheet);

    // Layout: 4x4 thumbnails of 107x160 (512x768 scaled to a 160 longest side), labels at
    // scale 2 (18 px) under each after an 8 px gap, 8 px between cells and around the sheet,
    // a title at scale 3 (27 px and a gap); the result as tall as the grid less its label,
    // aspect kept.
    let (tw, th, gap, label_h, title_h) = (107u32, 160u32, 8u32, 8 + 18u32, 27 + 8u32);
    let grid_w = 4 * tw + 3 * gap;
    let grid_h = 4 * (th + label_h) + 3 * gap;
    let rh = grid_h - label_h;
    let rw = (512.0 * f64::from(rh) / 768.0).round() as u32;
    assert_eq!(
        sheet.dimensions(),
        (
            gap + grid_w + 2 * gap + rw + gap,
            gap + title_h + grid_h + gap
        )
    );
    // Each thumbnail keeps its frame's mean light (area averaging in linear light), and so
    // does the result.
    for (i, (_, f)) in frames.iter().enumerate() {
        let (col, row) = (i as u32 % 4, i as u32 / 4);
        let x = gap + col * (tw + gap);
        let y = gap + title_h + row * (th + label_h + gap);
        let want = linear_mean(f, 0, 0, f.width(), f.height());
        let got = linear_mean(&sheet, x, y, tw, th);
        assert!(
            (got - want).abs() <= 0.01 * want + 2e-4,
            "frame {i}: {got} vs {want}"
        );
    }
    let want = linear_mean(&result, 0, 0, 512, 768);
    let got = linear_mean(&sheet, gap + grid_w + 2 * gap, gap + title_h, rw, rh);
    assert!((got - want).abs() <= 0.01 * want, "result: {got} vs {want}");
    // The thumbnail is the box filter's output, placed where the layout says.
    let t0 = box_resize(&frames[5].1, tw, th);
    let (x, y) = (gap + (tw + gap), gap + title_h + (th + label_h + gap));
    assert_eq!(sheet.get_pixel(x + 50, y + 80), t0.get_pixel(50, 80));
}

/// hdrkit's colour maps against OpenCV's 256-entry `COLORMAP_VIRIDIS` / `COLORMAP_TURBO` tables
/// (peer: cv2.applyColorMap on the codes 0..255).
#[test]
fn colour_maps_match_opencv() {
    let Some(py) = common::peer::python("colour_maps_match_opencv", &["cv2", "numpy"]) else {
        return;
    };
    let script = r#"
import sys, cv2, numpy as np
ramp = np.arange(256, dtype=np.uint8).reshape(1, 256)
for name in sys.argv[1:]:
    bgr = cv2.applyColorMap(ramp, getattr(cv2, 'COLORMAP_' + name))[0]
    print(' '.join(f'{r},{g},{b}' for b, g, r in bgr))
"#;
    let out = common::peer::run_python(&py, script, &["VIRIDIS", "TURBO"]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2, "{out}");
    // Measured: viridis max 14 / mean 1.1 levels, turbo max 10 / mean 2.0 (8-bit).
    for ((map, line), (max_tol, mean_tol)) in [ColourMap::Viridis, ColourMap::Turbo]
        .iter()
        .zip(&lines)
        .zip([(15, 1.3), (11, 2.2)])
    {
        let peer: Vec<[i32; 3]> = line
            .split_whitespace()
            .map(|t| {
                let v: Vec<i32> = t.split(',').map(|x| x.parse().unwrap()).collect();
                [v[0], v[1], v[2]]
            })
            .collect();
        let ours = map.table(256);
        let diffs: Vec<i32> = ours
            .iter()
            .zip(&peer)
            .flat_map(|(a, b)| (0..3).map(move |k| (i32::from(a[k]) - b[k]).abs()))
            .collect();
        let max = *diffs.iter().max().unwrap();
        let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
        eprintln!("{}: max {max}, mean {mean:.2} levels vs OpenCV", map.name());
        assert!(
            max <= max_tol && mean <= mean_tol,
            "{}: {max} {mean}",
            map.name()
        );
        assert_eq!(ours[0].map(i32::from), peer[0]);
    }
}
