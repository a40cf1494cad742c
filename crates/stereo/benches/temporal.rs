//! Temporal stereo HDR mode throughput for one camera at 1024x768 RGB 8-bit, N = 2 (4:1 cycle),
//! default parameters: a textured static background, a bright region that clips in the long
//! exposure, and a 160x120 textured object (2.4 % of the frame) moving (5, 3) px per frame (within
//! the near search), or (12, 8) px per frame (`fast`: the full ±16 search for its blocks); about
//! 1.5 codes of sensor noise in every frame.
//! Criterion reports elements per second = HDR frames per second. Run at the thread count to
//! report (RAYON_NUM_THREADS=2 for the 2-core figure).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hdrkit_core::{CodeImage, Response};
use hdrkit_simulate::texture::hash01;
use hdrkit_stereo::{align, MotionParams, TemporalParams, TemporalStream};
use std::time::Duration;

const W: usize = 1024;
const H: usize = 768;
const FRAMES: usize = 8;
const CYCLE: [f64; 2] = [0.02, 0.005];

fn hash(x: usize, y: usize, c: usize) -> f64 {
    hash01(x as i64, y as i64, c as u64)
}

/// Frame k at time t through a linear 8-bit camera with about 1.5 codes of noise:
/// z = round(E · t · 128 + n).
fn frame(k: usize, t: f64, v: (usize, usize)) -> CodeImage {
    let (ox, oy) = (200 + v.0 * k, 300 + v.1 * k);
    let mut data = Vec::with_capacity(W * H * 3);
    for y in 0..H {
        for x in 0..W {
            for c in 0..3 {
                let e = if (ox..ox + 160).contains(&x) && (oy..oy + 120).contains(&y) {
                    20.0 + 70.0 * hash(x - ox + 3000, y - oy + 2000, c)
                } else if (600..900).contains(&x) && (100..300).contains(&y) {
                    240.0 + 20.0 * hash(x, y, c)
                } else {
                    10.0 + 40.0 * hash(x / 2, y / 2, c)
                };
                let n: f64 = (0..4).map(|j| hash(x + 7919 * k, y, c + 3 * j)).sum();
                let noise = 1.5 * (n - 2.0) * 3f64.sqrt();
                data.push((e * t * 128.0 + noise).round().clamp(0.0, 255.0) as u8);
            }
        }
    }
    CodeImage::from_u8(W, H, 3, data).unwrap()
}

fn bench(c: &mut Criterion) {
    let response = Response::linear(8, 1).unwrap();
    let frames: Vec<CodeImage> = (0..FRAMES)
        .map(|k| frame(k, CYCLE[k % 2], (5, 3)))
        .collect();
    let fast: Vec<CodeImage> = (0..FRAMES)
        .map(|k| frame(k, CYCLE[k % 2], (12, 8)))
        .collect();
    let mut g = c.benchmark_group("temporal");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(6))
        .warm_up_time(Duration::from_secs(1));
    g.throughput(Throughput::Elements(FRAMES as u64));
    for (name, compensate, frames) in [
        ("compensated", true, &frames),
        ("compensated_fast", true, &fast),
        ("no_compensation", false, &frames),
    ] {
        let params = TemporalParams {
            motion: MotionParams {
                compensate,
                ..MotionParams::default()
            },
            ..TemporalParams::default()
        };
        g.bench_function(format!("stream_{FRAMES}x1024x768_rgb8_n2_{name}"), |b| {
            b.iter(|| {
                let mut s = TemporalStream::new(&CYCLE, &response, &params).unwrap();
                let mut n = 0;
                for (k, f) in frames.iter().enumerate() {
                    s.push(f.clone(), CYCLE[k % 2]).unwrap();
                    while s.pop().is_some() {
                        n += 1;
                    }
                }
                n + s.finish().unwrap().len()
            })
        });
    }
    g.throughput(Throughput::Elements(1));
    g.bench_function("align_1024x768_rgb8", |b| {
        b.iter(|| {
            align(
                &frames[0],
                CYCLE[0],
                &frames[1],
                CYCLE[1],
                &response,
                &MotionParams::default(),
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
