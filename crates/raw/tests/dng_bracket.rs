//! RAW brackets of the virtual camera written as DNG files, read back through the decoder and
//! merged on the CFA: the fitted noise model gives a median error within 10 % of the oracle's
//! (the camera's true noise model, same frames), over 3 to 9 frames, 12 and 14 bits and three
//! noise levels.
#![cfg(feature = "rawler")]

use hdrkit_raw::dng::write_dng;
use hdrkit_raw::{merge_raw, read_raw_file, RawMergeOptions, RawNoise, RawNoiseSource};
use hdrkit_simulate::{RawCamera, Scene};

fn median_error(m: &hdrkit_raw::RawMerged, truth: &[f32]) -> f64 {
    let mut e: Vec<f64> = m
        .radiance
        .iter()
        .zip(&m.variance)
        .zip(truth)
        .filter(|((_, v), &t)| v.is_finite() && t > 0.0)
        .map(|((&x, _), &t)| (f64::from(x) / f64::from(t) - 1.0).abs())
        .collect();
    e.sort_by(f64::total_cmp);
    e[e.len() / 2]
}

/// The scene with its log radiance rescaled to `stops` (the brightest value 1), so that every
/// bracket of the grid covers it and the score is not that of unexposed pixels.
fn scene(stops: f64) -> hdrkit_core::Radiance {
    let mut r = Scene::Window.render(200, 150, 3).unwrap();
    let (lo, hi) = r.data().iter().fold((f64::INFINITY, 0f64), |(a, b), &v| {
        let v = f64::from(v).max(1e-9);
        (a.min(v), b.max(v))
    });
    let (llo, lhi) = (lo.log2(), hi.log2());
    for v in r.data_mut() {
        let u = (f64::from(*v).max(1e-9).log2() - lhi) / (lhi - llo);
        *v = 2f64.powf(u * stops) as f32;
    }
    r
}

#[test]
fn dng_brackets_merge_within_ten_percent_of_the_oracle() {
    let dir = tempfile::tempdir().unwrap();
    // (bits, full well e⁻, read noise e⁻, frames, stops apart)
    let grid = [
        (12u8, 80_000.0, 3.0, 3usize, 3.0),
        (12, 20_000.0, 5.0, 5, 2.0),
        (12, 4_000.0, 10.0, 9, 1.0),
        (14, 80_000.0, 3.0, 9, 1.0),
        (14, 20_000.0, 5.0, 3, 3.0),
        (14, 4_000.0, 10.0, 5, 2.0),
    ];
    let mut worst: f64 = 0.0;
    for (k, &(bits, fw, read, n, stops)) in grid.iter().enumerate() {
        let scene = scene(stops * (n - 1) as f64 + 6.0);
        let peak = 1.0;
        let mut camera = RawCamera::default();
        camera.sensor.bits = bits;
        camera.sensor.black_level = RawCamera::default_black_level(bits);
        camera.sensor.full_well_electrons = fw;
        camera.sensor.read_noise_electrons = read;
        camera.sensor.seed = k as u64;
        let times: Vec<f64> = (0..n)
            .map(|i| 0.8 / peak * 2f64.powf(stops * i as f64))
            .collect();
        let mut frames = Vec::new();
        for (i, f) in camera
            .render_stack(&scene, &times)
            .unwrap()
            .iter()
            .enumerate()
        {
            let path = dir.path().join(format!("case{k}_frame{i}.dng"));
            write_dng(&path, &f.dng()).unwrap();
            let back = read_raw_file(&path).unwrap();
            assert!(
                back.data == f.data,
                "the DNG round trip changed the codes of frame {i}"
            );
            assert_eq!(
                (back.width, back.height, back.cfa, back.black, back.white),
                (f.width, f.height, f.cfa, f.black, f.white)
            );
            let (a, b) = (&back.info, &f.info);
            assert_eq!(
                (&a.make, &a.model, a.exposure_time_s, a.f_number, a.iso),
                (&b.make, &b.model, b.exposure_time_s, b.f_number, b.iso)
            );
            // The matrix is stored to 1/10 000, the neutral through the decoder's f32.
            let close =
                |x: &[f64], y: &[f64], tol: f64| x.iter().zip(y).all(|(p, q)| (p - q).abs() <= tol);
            assert!(close(
                a.xyz_to_camera.unwrap().as_flattened(),
                b.xyz_to_camera.unwrap().as_flattened(),
                5e-5
            ));
            assert!(close(
                &a.as_shot_neutral.unwrap(),
                &b.as_shot_neutral.unwrap(),
                1e-6
            ));
            frames.push(back);
        }
        let truth = camera.mosaic(&scene).unwrap();
        let fitted = merge_raw(
            &frames,
            &RawMergeOptions::default(),
            &hdrkit_core::no_progress,
        )
        .unwrap();
        let oracle = merge_raw(
            &frames,
            &RawMergeOptions {
                noise: RawNoiseSource::Given(RawNoise {
                    shot: 1.0 / fw,
                    read: read / fw,
                }),
                ..RawMergeOptions::default()
            },
            &hdrkit_core::no_progress,
        )
        .unwrap();
        let (ef, eo) = (
            median_error(&fitted, truth.data()),
            median_error(&oracle, truth.data()),
        );
        eprintln!(
            "{bits} bits, {fw} e-/{read} e-, {n} frames {stops} stops apart: median error {ef:.5}, \
             oracle {eo:.5}, ratio {:.4}",
            ef / eo
        );
        worst = worst.max(ef / eo);
    }
    eprintln!("worst ratio to the oracle {worst:.4}");
    assert!(worst <= 1.10, "worst ratio to the oracle {worst}");
}
