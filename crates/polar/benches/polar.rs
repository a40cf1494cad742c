//! Video-rate polarization HDR on a real 2448×2048 8-bit IMX250MZR mosaic (polanalyser's
//! `camera_IMX250MZR.png`, from the shared data folder; skipped with a message when absent), at
//! the rayon pool's thread count (set RAYON_NUM_THREADS to compare):
//!
//! - `mosaic_hdr_default`: mosaic → radiance + DoP + AoP, default parameters (Eq. 16, the
//!   neighbourhood fill on), fresh output maps;
//! - `mosaic_hdr_nofill`: the same without the fill;
//! - `mosaic_hdr_into`: default parameters into reused maps (the video loop);
//! - `mosaic_hdr_into_nofill`: reused maps, no fill;
//! - `split_reconstruct_default`: the two-step reference (`split_superpixel` + `reconstruct`);
//! - `stokes_mosaic` / `stokes_mosaic_into`: super-pixel S0, S1, S2, DoP, AoP from the mosaic;
//! - `split_stokes_codes`: the two-step Stokes path.
//!
//! The response is the seed-like polynomial `g(L) = 0.002 + 0.5278 L + 0.4702 L²`.
//! `scripts/compare_polanalyser.py` puts these figures beside polanalyser's.

use criterion::{criterion_group, criterion_main, Criterion};
use hdrkit_core::{CodeImage, Response};
use hdrkit_io::{read_mosaic, MosaicFormat};
use hdrkit_polar::{
    reconstruct, reconstruct_mosaic, reconstruct_mosaic_into, split_superpixel, stokes_codes,
    stokes_mosaic, stokes_mosaic_into, HdrParams, HdrResult, MosaicLayout, StokesMaps,
    StokesParams,
};
use std::path::PathBuf;

fn frame() -> Option<CodeImage> {
    let dir = std::env::var_os("HDRKIT_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        })
        .join("polanalyser");
    let path = dir.join("camera_IMX250MZR.png");
    if !path.is_file() {
        eprintln!(
            "SKIPPED polar benchmarks: {} is absent (set HDRKIT_DATA to the shared data folder)",
            path.display()
        );
        return None;
    }
    Some(read_mosaic(&path, &MosaicFormat::default()).expect("read the mosaic"))
}

fn seed_response() -> Response {
    let t = (0..256)
        .map(|z| {
            let l = f64::from(z) / 255.0;
            0.002 + 0.5278 * l + 0.4702 * l * l
        })
        .collect();
    Response::new(8, vec![t]).expect("response")
}

fn bench(c: &mut Criterion) {
    let Some(m) = frame() else {
        return;
    };
    let layout = MosaicLayout::default();
    let resp = seed_response();
    let on = HdrParams::default();
    let off = HdrParams {
        fill_polarization: None,
        ..HdrParams::default()
    };
    let mut g = c.benchmark_group("polar_2448x2048");
    g.sample_size(30);
    g.bench_function("mosaic_hdr_default", |b| {
        b.iter(|| reconstruct_mosaic(&m, &layout, 1.0, &resp, &on).unwrap())
    });
    g.bench_function("mosaic_hdr_nofill", |b| {
        b.iter(|| reconstruct_mosaic(&m, &layout, 1.0, &resp, &off).unwrap())
    });
    let mut out = HdrResult::empty();
    g.bench_function("mosaic_hdr_into", |b| {
        b.iter(|| reconstruct_mosaic_into(&m, &layout, 1.0, &resp, &on, &mut out).unwrap())
    });
    g.bench_function("mosaic_hdr_into_nofill", |b| {
        b.iter(|| reconstruct_mosaic_into(&m, &layout, 1.0, &resp, &off, &mut out).unwrap())
    });
    g.bench_function("split_reconstruct_default", |b| {
        b.iter(|| {
            let codes = split_superpixel(&m, &layout).unwrap();
            reconstruct(&codes, 1.0, &resp, &on).unwrap()
        })
    });
    let sp = StokesParams::default();
    g.bench_function("stokes_mosaic", |b| {
        b.iter(|| stokes_mosaic(&m, &layout, None, &sp).unwrap())
    });
    let mut maps = StokesMaps::empty();
    g.bench_function("stokes_mosaic_into", |b| {
        b.iter(|| stokes_mosaic_into(&m, &layout, None, &sp, &mut maps).unwrap())
    });
    g.bench_function("split_stokes_codes", |b| {
        b.iter(|| {
            let codes = split_superpixel(&m, &layout).unwrap();
            stokes_codes(&codes, None, &sp).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
