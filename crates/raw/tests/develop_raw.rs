//! Developing a RAW bracket of the virtual camera: the colour image is the scene (linear sRGB),
//! and merging before or after demosaicing gives the same scale.

use hdrkit_core::Radiance;
use hdrkit_raw::colour::ColourSpace;
use hdrkit_raw::demosaic::Demosaic;
use hdrkit_raw::{develop_bracket, DevelopOptions, Order, RawMergeOptions};
use hdrkit_simulate::{RawCamera, Scene};

fn bracket(
    camera: &RawCamera,
    scene: &Radiance,
    n: usize,
    stops: f64,
) -> Vec<hdrkit_raw::RawFrame> {
    let peak = scene.data().iter().fold(0f32, |m, &v| m.max(v)) as f64;
    let times: Vec<f64> = (0..n)
        .map(|i| 0.8 / peak * 2f64.powf(stops * i as f64))
        .collect();
    camera.render_stack(scene, &times).unwrap()
}

/// Median of `f(a, b)` over the values where both are finite and the variance is.
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn develop(
    frames: &[hdrkit_raw::RawFrame],
    order: Order,
    demosaic: Demosaic,
) -> hdrkit_raw::Developed {
    develop_bracket(
        frames,
        &RawMergeOptions::default(),
        &DevelopOptions {
            demosaic,
            space: ColourSpace::LinearSrgb,
            order,
        },
        &hdrkit_core::no_progress,
    )
    .unwrap()
}

#[test]
fn both_orders_give_the_scene_on_one_scale() {
    let scene = Scene::Window.render(240, 180, 3).unwrap();
    for bits in [12u8, 14] {
        let mut camera = RawCamera::default();
        camera.sensor.bits = bits;
        camera.sensor.black_level = RawCamera::default_black_level(bits);
        let frames = bracket(&camera, &scene, 5, 2.0);
        for demosaic in [Demosaic::Bilinear, Demosaic::HamiltonAdams] {
            let first = develop(&frames, Order::MergeFirst, demosaic);
            let later = develop(&frames, Order::DemosaicFirst, demosaic);
            let (mut to_scene, mut between) = (Vec::new(), Vec::new());
            for ((&a, &b), (&t, (&va, &vb))) in
                first.radiance.data().iter().zip(later.radiance.data()).zip(
                    scene
                        .data()
                        .iter()
                        .zip(first.variance.data().iter().zip(later.variance.data())),
                )
            {
                if va.is_finite() && vb.is_finite() && t > 0.0 {
                    to_scene.push(f64::from(a) / f64::from(t));
                    between.push(f64::from(b) / f64::from(a));
                }
            }
            let (s, o) = (median(&mut to_scene), median(&mut between));
            eprintln!(
                "{bits} bits, {}: merge-first / scene {s:.5}, demosaic-first / merge-first {o:.5}",
                demosaic.name()
            );
            assert!((s - 1.0).abs() < 0.005, "scale against the scene {s}");
            assert!((o - 1.0).abs() < 0.005, "scale between the orders {o}");
            assert_eq!(first.transform.space, ColourSpace::LinearSrgb);
            assert!(first.cfa.is_some() && later.cfa.is_none());
        }
    }
}

#[test]
fn a_grey_scene_develops_grey_in_every_space() {
    let grey = Radiance::from_vec(64, 64, 3, vec![0.25; 64 * 64 * 3]).unwrap();
    let camera = RawCamera {
        sensor: hdrkit_simulate::Camera {
            full_well_electrons: 0.0,
            ..RawCamera::default().sensor
        },
        ..RawCamera::default()
    };
    let frames = camera.render_stack(&grey, &[0.5, 2.0]).unwrap();
    for space in [
        ColourSpace::Camera,
        ColourSpace::LinearSrgb,
        ColourSpace::Xyz,
    ] {
        let d = develop_bracket(
            &frames,
            &RawMergeOptions::default(),
            &DevelopOptions {
                space,
                ..DevelopOptions::default()
            },
            &hdrkit_core::no_progress,
        )
        .unwrap();
        let p = &d.radiance.data()[3 * (32 * 64 + 32)..][..3];
        eprintln!("{}: {p:?}", space.name());
        // A neutral surface reads its green raw signal (0.25 × the green row's sum, 1) in every
        // channel; in XYZ, Y does and X, Z follow D65's white.
        let expect = match space {
            ColourSpace::Xyz => [0.25 * 0.9505, 0.25, 0.25 * 1.089],
            _ => [0.25; 3],
        };
        for (a, e) in p.iter().zip(expect) {
            assert!((f64::from(*a) - e).abs() < 2e-3 * e, "{p:?} vs {expect:?}");
        }
    }
}
