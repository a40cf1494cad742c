//! Debevec calibration on a stack the size of OpenCV's memorial test stack (714×484, 16 frames).

use criterion::{criterion_group, criterion_main, Criterion};
use hdrkit_calibrate::{calibrate_debevec, DebevecParams, Sampling};
use hdrkit_core::Weight;
use hdrkit_simulate::{Camera, Scene};

fn bench(c: &mut Criterion) {
    let truth = Scene::Window.render(484, 714, 3).unwrap();
    let times: Vec<f64> = (0..16).map(|i| 2f64.powi(i - 10)).collect();
    let stack = Camera::default().stack(&truth, &times).unwrap();
    let opencv = DebevecParams {
        samples: 70,
        sampling: Sampling::Grid,
        weight: Weight::Triangle,
        ..Default::default()
    };
    c.bench_function("debevec_opencv_settings_16x484x714", |b| {
        b.iter(|| calibrate_debevec(&stack, &opencv).unwrap())
    });
    let ours = DebevecParams::default();
    c.bench_function("debevec_default_16x484x714", |b| {
        b.iter(|| calibrate_debevec(&stack, &ours).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
