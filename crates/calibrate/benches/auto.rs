//! The automatic choice against the plain calibrations it chooses among, on a stack the size of
//! OpenCV's memorial test stack (714×484, 16 frames); the ratio is what docs/RESULTS.md reports.

use criterion::{criterion_group, criterion_main, Criterion};
use hdrkit_calibrate::{calibrate, calibrate_auto, AutoParams, Method};
use hdrkit_core::no_progress;
use hdrkit_simulate::{Camera, Scene};

fn bench(c: &mut Criterion) {
    let truth = Scene::Window.render(484, 714, 3).unwrap();
    // Uneven steps, so Robertson is among the candidates (it is skipped on equal-ratio brackets).
    let times: Vec<f64> = (0..16)
        .map(|i| 2f64.powf(i as f64 - 10.0 + 0.3 * (i % 3) as f64))
        .collect();
    let stack = Camera::default().stack(&truth, &times).unwrap();
    let mut g = c.benchmark_group("calibrate_16x484x714");
    g.sample_size(10);
    for m in [
        Method::Debevec(Default::default()),
        Method::Robertson(Default::default()),
        Method::Mitsunaga(Default::default()),
    ] {
        g.bench_function(m.name(), |b| {
            b.iter(|| calibrate(&stack, &m, &no_progress).unwrap())
        });
    }
    g.bench_function("auto", |b| {
        b.iter(|| calibrate_auto(&stack, &AutoParams::default(), &no_progress).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
