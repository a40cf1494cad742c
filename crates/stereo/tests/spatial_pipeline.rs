//! The spatial mode on a synthetic stereo pair with known disparities: two fronto-parallel
//! textured layers (background at disparity 6, a foreground rectangle at 16) and a bright
//! textured patch on the background that clips in the long (left) view; radiance → codes through
//! a linear 8-bit response at two times 4:1.

use hdrkit_core::{stats::median, CodeImage, Image, Response};
use hdrkit_simulate::texture::value_noise;
use hdrkit_stereo::{spatial_hdr, Segmentation, SpatialHdr, SpatialParams, StereoError};

const W: usize = 192;
const H: usize = 128;
const D_BG: usize = 6;
const D_FG: usize = 16;
const T_LONG: f64 = 0.04;
const T_SHORT: f64 = 0.01;

/// Value noise in [0, 1) with features `s` pixels apart.
fn noise(u: f64, v: f64, s: f64, c: u64) -> f64 {
    value_noise(u / s, v / s, c)
}

fn in_fg(u: usize, v: usize) -> bool {
    (70..130).contains(&u) && (30..100).contains(&v)
}

fn in_patch(u: usize, v: usize) -> bool {
    (20..64).contains(&u) && (64..116).contains(&v)
}

/// Radiance of the background (scene column u) and the foreground, per channel.
fn background(u: usize, v: usize, c: usize) -> f64 {
    let t =
        0.6 * noise(u as f64, v as f64, 4.0, c as u64) + 0.4 * noise(u as f64, v as f64, 9.0, 7);
    let e = 4.0 + 40.0 * t;
    if in_patch(u, v) {
        70.0 + 90.0 * noise(u as f64, v as f64, 5.0, 11 + c as u64)
    } else {
        e
    }
}

fn foreground(u: usize, v: usize, c: usize) -> f64 {
    6.0 + 36.0 * noise(u as f64, v as f64, 3.0, 20 + c as u64)
}

/// True radiance and disparity of both views.
struct Truth {
    left: Image<f32>,
    right: Image<f32>,
    left_d: Vec<f32>,
    right_d: Vec<f32>,
}

fn truth() -> Truth {
    let mut left = Image::new(W, H, 3);
    let mut right = Image::new(W, H, 3);
    let mut left_d = vec![0f32; W * H];
    let mut right_d = vec![0f32; W * H];
    for y in 0..H {
        for x in 0..W {
            let i = y * W + x;
            let (fg_l, fg_r) = (in_fg(x, y), in_fg(x + D_FG, y));
            left_d[i] = if fg_l { D_FG } else { D_BG } as f32;
            right_d[i] = if fg_r { D_FG } else { D_BG } as f32;
            for c in 0..3 {
                left.data_mut()[i * 3 + c] = if fg_l {
                    foreground(x, y, c)
                } else {
                    background(x, y, c)
                } as f32;
                right.data_mut()[i * 3 + c] = if fg_r {
                    foreground(x + D_FG, y, c)
                } else {
                    background(x + D_BG, y, c)
                } as f32;
            }
        }
    }
    Truth {
        left,
        right,
        left_d,
        right_d,
    }
}

/// Linear 8-bit camera matching `Response::linear(8, _)`: f⁻¹(z) = z / 128.
fn capture(e: &Image<f32>, t: f64) -> CodeImage {
    let data = e
        .data()
        .iter()
        .map(|&e| (e as f64 * t * 128.0).round().clamp(0.0, 255.0) as u8)
        .collect();
    CodeImage::from_u8(e.width(), e.height(), 3, data).unwrap()
}

fn run(truth: &Truth, params: &SpatialParams) -> SpatialHdr {
    let left = capture(&truth.left, T_LONG);
    let right = capture(&truth.right, T_SHORT);
    let r = Response::linear(8, 3).unwrap();
    spatial_hdr(&left, T_LONG, &right, T_SHORT, &r, params).unwrap()
}

fn median_rel_error(est: &Image<f32>, truth: &Image<f32>) -> f64 {
    let e: Vec<f32> = est
        .data()
        .iter()
        .zip(truth.data())
        .map(|(&a, &b)| (a - b).abs() / b)
        .collect();
    median(&e).unwrap()
}

/// Fraction of pixels of class `class` within 1 px of the true disparity, and their mean error.
fn disparity_score(
    d: &Image<f32>,
    classes: &Image<u8>,
    truth: &[f32],
    class: u8,
) -> (f64, f64, usize) {
    let (mut n, mut good, mut err) = (0usize, 0usize, 0f64);
    for ((&d, &c), &t) in d.data().iter().zip(classes.data()).zip(truth) {
        if c == class {
            n += 1;
            let e = (d - t).abs() as f64;
            good += (e <= 1.0) as usize;
            err += e;
        }
    }
    (good as f64 / n.max(1) as f64, err / n.max(1) as f64, n)
}

#[test]
fn default_pipeline_recovers_disparity_and_beats_the_naive_matcher() {
    let t = truth();
    let hdr = run(&t, &SpatialParams::default());
    let naive = run(&t, &SpatialParams::naive());
    println!("report {:?}", hdr.report);
    let (fl, el, nl) = disparity_score(&hdr.left_disparity, &hdr.left_classes, &t.left_d, 3);
    let (fr, er, nr) = disparity_score(&hdr.right_disparity, &hdr.right_classes, &t.right_d, 3);
    println!("matchable within 1 px: left {fl:.3} ({nl} px, mean error {el:.2}), right {fr:.3} ({nr} px, mean error {er:.2})");
    assert!(fl >= 0.85 && fr >= 0.85, "left {fl}, right {fr}");
    let (dl, dr) = (
        median_rel_error(&hdr.left, &t.left),
        median_rel_error(&hdr.right, &t.right),
    );
    let (nl, nr) = (
        median_rel_error(&naive.left, &t.left),
        median_rel_error(&naive.right, &t.right),
    );
    println!("median relative radiance error: default left {dl:.4} right {dr:.4}; naive left {nl:.4} right {nr:.4}");
    assert!(dl < nl && dr < nr);
    // The patch is clipped in the long (left) view and predicted clipped from the short one.
    assert!(hdr.report.left.clipped_here > 0 && hdr.report.right.clipped_there > 0);
    assert!(hdr.report.left.idp_iterations > 0);
}

#[test]
fn propagation_improves_the_clipped_regions() {
    let t = truth();
    let with = run(&t, &SpatialParams::default());
    let without = run(
        &t,
        &SpatialParams {
            propagate: false,
            ..SpatialParams::default()
        },
    );
    let (fw, ew, n) = disparity_score(&with.left_disparity, &with.left_classes, &t.left_d, 2);
    let (fo, eo, _) = disparity_score(&without.left_disparity, &without.left_classes, &t.left_d, 2);
    println!("clipped (R2) left pixels {n}: with IDP within 1 px {fw:.3}, mean error {ew:.2}; without {fo:.3}, {eo:.2}");
    assert!(n > 500);
    assert!(ew < eo && fw > fo, "IDP {ew} vs {eo}");
    let patch = |hdr: &SpatialHdr| {
        let mut e = Vec::new();
        for y in 0..H {
            for x in 0..W {
                if with.left_classes.data()[y * W + x] == 2 {
                    for c in 0..3 {
                        let i = (y * W + x) * 3 + c;
                        e.push((hdr.left.data()[i] - t.left.data()[i]).abs() / t.left.data()[i]);
                    }
                }
            }
        }
        median(&e).unwrap()
    };
    let (pw, po) = (patch(&with), patch(&without));
    println!("clipped patch median relative error: with IDP {pw:.4}, without {po:.4}");
    assert!(pw < po);
}

#[test]
fn either_view_may_be_the_short_one_and_blocks_work() {
    let t = truth();
    // Swap the roles: left short, right long.
    let left = capture(&t.left, T_SHORT);
    let right = capture(&t.right, T_LONG);
    let r = Response::linear(8, 3).unwrap();
    let p = SpatialParams {
        segmentation: Segmentation::Grid { block: 8 },
        ..SpatialParams::default()
    };
    let hdr = spatial_hdr(&left, T_SHORT, &right, T_LONG, &r, &p).unwrap();
    let (dl, dr) = (
        median_rel_error(&hdr.left, &t.left),
        median_rel_error(&hdr.right, &t.right),
    );
    println!("swapped exposures, 8x8 blocks: median relative error left {dl:.4} right {dr:.4}");
    assert!(dl < 0.05 && dr < 0.05);
    assert!(
        hdr.report.right.clipped_here > 0,
        "the long view is now the right one"
    );
}

#[test]
fn twelve_bit_views_and_huge_search_ranges_work() {
    let t = truth();
    let code12 = |e: &Image<f32>, tt: f64| {
        let data = e
            .data()
            .iter()
            .map(|&e| (e as f64 * tt * 2048.0).round().clamp(0.0, 4095.0) as u16)
            .collect();
        CodeImage::new(W, H, 3, 12, hdrkit_core::CodeData::U16(data)).unwrap()
    };
    let (left, right) = (code12(&t.left, T_LONG), code12(&t.right, T_SHORT));
    let r = Response::linear(12, 3).unwrap();
    let p = SpatialParams {
        max_disparity: u32::MAX,
        vertical: 1,
        ..SpatialParams::default()
    };
    let hdr = spatial_hdr(&left, T_LONG, &right, T_SHORT, &r, &p).unwrap();
    let (dl, dr) = (
        median_rel_error(&hdr.left, &t.left),
        median_rel_error(&hdr.right, &t.right),
    );
    println!(
        "12-bit views, search the whole width: median relative error left {dl:.4} right {dr:.4}"
    );
    assert!(dl < 0.05 && dr < 0.05);
    assert_eq!(hdr.left_fetched.bits(), 12);
}

#[test]
fn bad_inputs_are_clear_errors() {
    let r = Response::linear(8, 3).unwrap();
    let a = CodeImage::from_u8(8, 6, 3, vec![100; 8 * 6 * 3]).unwrap();
    let b = CodeImage::from_u8(7, 6, 3, vec![100; 7 * 6 * 3]).unwrap();
    let p = SpatialParams::default();
    let e = spatial_hdr(&a, 0.04, &b, 0.01, &r, &p).unwrap_err();
    assert!(matches!(e, StereoError::Mismatch(_)));
    assert!(
        e.to_string().contains("8x6") && e.to_string().contains("7x6"),
        "{e}"
    );
    let g = CodeImage::from_u8(8, 6, 1, vec![100; 8 * 6]).unwrap();
    assert!(matches!(
        spatial_hdr(&a, 0.04, &g, 0.01, &r, &p),
        Err(StereoError::Mismatch(_))
    ));
    let deep = CodeImage::new(
        8,
        6,
        3,
        12,
        hdrkit_core::CodeData::U16(vec![100; 8 * 6 * 3]),
    )
    .unwrap();
    assert!(matches!(
        spatial_hdr(&a, 0.04, &deep, 0.01, &r, &p),
        Err(StereoError::Mismatch(_))
    ));
    assert!(
        spatial_hdr(&a, 0.04, &a, 0.04, &r, &p).is_err(),
        "equal times"
    );
    assert!(spatial_hdr(&a, -1.0, &a, 0.04, &r, &p).is_err());
    assert!(spatial_hdr(&a, f64::NAN, &a, 0.04, &r, &p).is_err());
    let grid0 = SpatialParams {
        segmentation: Segmentation::Grid { block: 0 },
        ..SpatialParams::default()
    };
    assert!(spatial_hdr(&a, 0.04, &a, 0.01, &r, &grid0).is_err());
    // A tiny valid pair runs.
    assert!(spatial_hdr(&a, 0.04, &a, 0.01, &r, &p).is_ok());
}
