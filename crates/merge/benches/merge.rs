//! Debevec merge of a stack the size of OpenCV's memorial test stack (714×484, 16 frames, 8-bit)
//! and of a 16-bit stack, at the rayon pool's thread count (set RAYON_NUM_THREADS to compare);
//! Mertens fusion of the same 16-frame 8-bit stack (compare with `opencv_run.py merge-mertens
//! --threads 2` on the OpenCV stack: same size and frame count); the noise-optimal merge (hdrkit's
//! default) of the 16-frame 8-bit stack, with its noise model fitted and with a given model (the
//! weighted passes alone).

use criterion::{criterion_group, criterion_main, Criterion};
use hdrkit_core::{no_progress, Response};
use hdrkit_merge::{
    fuse_mertens, merge_debevec, merge_noise_optimal, MergeParams, MertensParams, NoiseMergeParams,
    NoiseSource,
};
use hdrkit_simulate::{Camera, Scene};

fn bench(c: &mut Criterion) {
    let truth = Scene::Window.render(484, 714, 3).unwrap();
    let times: Vec<f64> = (0..16).map(|i| 2f64.powi(i - 10)).collect();
    for (bits, frames) in [(8u8, 2usize), (8, 16), (16, 16)] {
        let camera = Camera {
            bits,
            ..Camera::default()
        };
        let stack = camera.stack(&truth, &times[..frames]).unwrap();
        let response: Response = camera.inverse_response(3).unwrap();
        let p = MergeParams::default();
        c.bench_function(&format!("merge_debevec_{frames}x484x714_{bits}bit"), |b| {
            b.iter(|| merge_debevec(&stack, &response, &p, &no_progress).unwrap())
        });
    }
}

fn mertens(c: &mut Criterion) {
    let truth = Scene::Window.render(484, 714, 3).unwrap();
    let times: Vec<f64> = (0..16).map(|i| 2f64.powi(i - 10)).collect();
    let stack = Camera::default().stack(&truth, &times).unwrap();
    let mut g = c.benchmark_group("mertens");
    for (name, p) in [
        ("paper", MertensParams::default()),
        ("opencv", MertensParams::opencv()),
    ] {
        g.bench_function(format!("fuse_16x484x714_8bit_{name}"), |b| {
            b.iter(|| fuse_mertens(&stack, &p, &no_progress).unwrap())
        });
    }
    g.finish();
}

fn noise_optimal(c: &mut Criterion) {
    let truth = Scene::Window.render(484, 714, 3).unwrap();
    let times: Vec<f64> = (0..16).map(|i| 2f64.powi(i - 10)).collect();
    let camera = Camera::default();
    let stack = camera.stack(&truth, &times).unwrap();
    let response: Response = camera.inverse_response(3).unwrap();
    let fitted = NoiseMergeParams::default();
    let model = merge_noise_optimal(&stack, &response, &fitted, None, &no_progress)
        .unwrap()
        .model;
    let given = NoiseMergeParams {
        noise: NoiseSource::Given(model),
        ..fitted.clone()
    };
    let mut g = c.benchmark_group("noise_optimal_16x484x714_8bit");
    g.sample_size(20);
    for (name, p) in [("fitted", fitted), ("given", given)] {
        g.bench_function(name, |b| {
            b.iter(|| merge_noise_optimal(&stack, &response, &p, None, &no_progress).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench, mertens, noise_optimal);
criterion_main!(benches);
