//! The spatial stereo HDR mode on a synthetic 1024x768 RGB 8-bit pair (two textured layers at
//! disparities 12 and 30, a bright patch clipping in the long view, 4:1 exposures), default
//! parameters, whole `spatial_hdr` (both views) and its stages, at the rayon pool's thread count
//! (the target: 2 cores, >= 5 stereo frames per second).

use criterion::{criterion_group, criterion_main, Criterion};
use hdrkit_core::{CodeImage, Response};
use hdrkit_simulate::texture::value_noise;
use hdrkit_stereo::{
    match_regions, match_regions_coarse_to_fine, oversegment, spatial_hdr, CodeLut, Cost, Search,
    SegmentParams, SpatialParams,
};
use std::time::Duration;

const W: usize = 1024;
const H: usize = 768;

/// Value noise with features `s` pixels apart.
fn noise(u: usize, v: usize, s: usize, c: u64) -> f32 {
    value_noise(u as f64 / s as f64, v as f64 / s as f64, c) as f32
}

/// Radiance at scene column u, row v (background behind a foreground rectangle).
fn radiance(u: usize, v: usize, c: usize, fg: bool) -> f32 {
    if fg {
        6.0 + 36.0 * noise(u, v, 3, 20 + c as u64)
    } else if (100..400).contains(&u) && (400..700).contains(&v) {
        70.0 + 90.0 * noise(u, v, 5, 11 + c as u64)
    } else {
        4.0 + 24.0 * noise(u, v, 4, c as u64) + 16.0 * noise(u, v, 9, 7)
    }
}

fn pair() -> (CodeImage, CodeImage) {
    let (d_bg, d_fg) = (12, 30);
    let in_fg = |u: usize, v: usize| (450..800).contains(&u) && (150..600).contains(&v);
    let mut left = Vec::with_capacity(W * H * 3);
    let mut right = Vec::with_capacity(W * H * 3);
    let code = |e: f32, t: f32| (e * t * 128.0).round().clamp(0.0, 255.0) as u8;
    for y in 0..H {
        for x in 0..W {
            for c in 0..3 {
                let l = radiance(x, y, c, in_fg(x, y));
                let r = if in_fg(x + d_fg, y) {
                    radiance(x + d_fg, y, c, true)
                } else {
                    radiance(x + d_bg, y, c, false)
                };
                left.push(code(l, 0.04));
                right.push(code(r, 0.01));
            }
        }
    }
    (
        CodeImage::from_u8(W, H, 3, left).unwrap(),
        CodeImage::from_u8(W, H, 3, right).unwrap(),
    )
}

/// Process CPU time (user + system) in seconds from /proc/self/stat, where there is one.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn bench(c: &mut Criterion) {
    let (left, right) = pair();
    let response = Response::linear(8, 3).unwrap();
    // CPU time per stereo frame: less sensitive than wall time to other work on shared cores.
    let frames = 20;
    let wall = std::time::Instant::now();
    if let Some(t0) = cpu_seconds() {
        for _ in 0..frames {
            spatial_hdr(
                &left,
                0.04,
                &right,
                0.01,
                &response,
                &SpatialParams::default(),
            )
            .unwrap();
        }
        if let Some(t1) = cpu_seconds() {
            println!(
                "spatial_hdr default: {:.1} ms CPU per stereo frame, {:.1} ms wall, {} rayon threads",
                (t1 - t0) * 1e3 / frames as f64,
                wall.elapsed().as_secs_f64() * 1e3 / frames as f64,
                rayon::current_num_threads()
            );
        }
    }
    let mut g = c.benchmark_group("spatial_1024x768");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    let p = SpatialParams::default();
    g.bench_function("spatial_hdr_default", |b| {
        b.iter(|| spatial_hdr(&left, 0.04, &right, 0.01, &response, &p).unwrap())
    });
    let exhaustive = SpatialParams {
        coarse_to_fine: false,
        ..SpatialParams::default()
    };
    g.bench_function("spatial_hdr_default_exhaustive", |b| {
        b.iter(|| spatial_hdr(&left, 0.04, &right, 0.01, &response, &exhaustive).unwrap())
    });
    let a = spatial_hdr(&left, 0.04, &right, 0.01, &response, &p).unwrap();
    let e = spatial_hdr(&left, 0.04, &right, 0.01, &response, &exhaustive).unwrap();
    let same = |x: &hdrkit_core::Image<f32>, y: &hdrkit_core::Image<f32>| {
        let n = x
            .data()
            .iter()
            .zip(y.data())
            .filter(|(a, b)| a == b || (a.is_nan() && b.is_nan()))
            .count();
        100.0 * n as f64 / x.data().len() as f64
    };
    println!(
        "coarse-to-fine vs exhaustive: same disparity at {:.2}% (left) and {:.2}% (right) of the pixels",
        same(&a.left_disparity, &e.left_disparity),
        same(&a.right_disparity, &e.right_disparity)
    );
    let naive = SpatialParams::naive();
    g.bench_function("spatial_hdr_naive", |b| {
        b.iter(|| spatial_hdr(&left, 0.04, &right, 0.01, &response, &naive).unwrap())
    });
    // Stages of one view.
    let plain = CodeLut::identity(8, 3).unwrap().to_u8();
    let long = plain.apply_u8(&left).unwrap();
    let short = CodeLut::reexpose(&response, 8, 3, 0.01, 0.04)
        .unwrap()
        .to_u8()
        .apply_u8(&right)
        .unwrap();
    let sp = SegmentParams::default();
    g.bench_function("oversegment", |b| {
        b.iter(|| oversegment(&long, &sp).unwrap())
    });
    let regions = oversegment(&long, &sp).unwrap();
    let search = Search {
        dx: (-50, 0),
        dy: (-2, 2),
    };
    g.bench_function("match_regions_reference", |b| {
        b.iter(|| match_regions(&regions, &long, &short, &search, Cost::Sad, None).unwrap())
    });
    g.bench_function("match_regions_coarse_to_fine", |b| {
        b.iter(|| {
            match_regions_coarse_to_fine(&regions, &long, &short, &search, Cost::Sad, None).unwrap()
        })
    });
    let fast =
        match_regions_coarse_to_fine(&regions, &long, &short, &search, Cost::Sad, None).unwrap();
    let full = match_regions(&regions, &long, &short, &search, Cost::Sad, None).unwrap();
    let same = fast
        .iter()
        .zip(&full)
        .filter(|(a, b)| a.map(|m| (m.dx, m.dy)) == b.map(|m| (m.dx, m.dy)))
        .count();
    println!(
        "coarse-to-fine = exhaustive offset for {same} of {} regions ({:.2}%)",
        full.len(),
        100.0 * same as f64 / full.len() as f64
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
