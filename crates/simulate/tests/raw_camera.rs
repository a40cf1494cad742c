//! The RAW virtual camera: its scale contract (a noiseless merge gives back the mosaic), white
//! balance, metadata and true noise model.

use hdrkit_core::Radiance;
use hdrkit_raw::{Bayer, CfaColour, RawFrame};
use hdrkit_simulate::{Camera, Curve, RawCamera, Scene};

fn flat(w: usize, h: usize, ch: usize, v: f32) -> Radiance {
    Radiance::from_vec(w, h, ch, vec![v; w * h * ch]).unwrap()
}

fn noiseless(bits: u8) -> RawCamera {
    RawCamera {
        sensor: Camera {
            bits,
            black_level: RawCamera::default_black_level(bits),
            ..Camera::noiseless(Curve::Linear, bits)
        },
        ..RawCamera::default()
    }
}

/// `(code − black)/(white − black)/time` at every pixel.
fn merge_one(f: &RawFrame, time: f64) -> Vec<f64> {
    let range = f64::from(f.white) - f64::from(f.black[0]);
    f.data
        .iter()
        .map(|&z| (f64::from(z) - f64::from(f.black[0])) / range / time)
        .collect()
}

#[test]
fn defaults_are_a_plausible_14_bit_camera() {
    let c = RawCamera::default();
    c.validate().unwrap();
    assert_eq!(c.sensor.bits, 14);
    assert_eq!(c.sensor.black_level, 512);
    assert_eq!(c.white_level(), 16383);
    assert_eq!(c.bayer, Bayer::RGGB);
    let sums: Vec<f64> = c.camera_from_srgb.iter().map(|r| r.iter().sum()).collect();
    assert_eq!(sums[1], 1.0);
    assert!((sums[0] - sums[2]).abs() > 0.05 && sums[0] < 0.9 && sums[2] < 0.9);
}

#[test]
fn a_noiseless_merge_gives_back_the_mosaic() {
    let scene = Scene::Window.render(64, 48, 3).unwrap();
    for bits in [10, 14, 16] {
        for bayer in [Bayer::RGGB, Bayer::GBRG] {
            let cam = RawCamera {
                bayer,
                ..noiseless(bits)
            };
            let cfa = cam.mosaic(&scene).unwrap();
            let m = &cam.camera_from_srgb;
            for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1), (37, 22)] {
                let row = m[bayer.colour(x, y).index()];
                let p = scene.pixel(x, y);
                let want: f64 = (0..3).map(|c| row[c] * f64::from(p[c])).sum();
                assert!((f64::from(cfa.pixel(x, y)[0]) - want).abs() <= 1e-6 * want.abs());
            }
            let max = cfa.data().iter().fold(0f32, |a, &v| a.max(v));
            // Unclipped everywhere: the brightest site just below full well.
            let time = 0.9 / f64::from(max);
            let frame = cam.expose(&scene, time, 0).unwrap();
            frame.validate().unwrap();
            assert_eq!(frame.cfa, bayer);
            let step = cam.noise_model().step;
            for (got, &want) in merge_one(&frame, time).iter().zip(cfa.data()) {
                // The code rounds to the nearest step: half a step, in radiance.
                let tol = 0.5 * step / time * (1.0 + 1e-6);
                let want = f64::from(want).max(0.0);
                assert!((got - want).abs() <= tol, "{bits} bits: {got} vs {want}");
            }
        }
    }
}

#[test]
fn grey_scenes_are_grey_after_white_balance() {
    let cam = RawCamera::default();
    let grey3 = flat(8, 6, 3, 0.37);
    let grey1 = flat(8, 6, 1, 0.37);
    let n = cam.info(0.01).as_shot_neutral.unwrap();
    for scene in [&grey3, &grey1] {
        let cfa = cam.mosaic(scene).unwrap();
        for y in 0..6 {
            for x in 0..8 {
                let c = cam.bayer.colour(x, y).index();
                let v = f64::from(cfa.pixel(x, y)[0]) / n[c];
                assert!((v - 0.37).abs() < 1e-6, "({x}, {y}): {v}");
            }
        }
    }
    // Without white balance, red and blue sites record less than green ones.
    let cfa = cam.mosaic(&grey3).unwrap();
    assert!(cfa.pixel(0, 0)[0] < cfa.pixel(1, 0)[0]);
    assert_eq!(cam.bayer.colour(0, 0), CfaColour::Red);
}

#[test]
fn frames_carry_their_levels_and_metadata() {
    let cam = RawCamera {
        f_number: 5.6,
        iso: 400.0,
        bayer: Bayer::BGGR,
        ..RawCamera::default()
    };
    let frame = cam.expose(&flat(16, 8, 3, 1.0), 0.25, 2).unwrap();
    assert_eq!(frame.black, [512.0; 4]);
    assert_eq!(frame.white, 16383.0);
    let i = &frame.info;
    assert_eq!(
        (i.make.as_str(), i.model.as_str()),
        ("hdrkit", "virtual camera")
    );
    assert_eq!(i.exposure_time_s, Some(0.25));
    assert_eq!((i.f_number, i.iso), (Some(5.6), Some(400.0)));
    // xyz_to_camera · XYZ of the D65 white (sRGB [1, 1, 1]) is the neutral.
    let d65: [f64; 3] = hdrkit_raw::colour::XYZ_FROM_SRGB.map(|r| r.iter().sum());
    let m = i.xyz_to_camera.unwrap();
    for (row, n) in m.iter().zip(i.as_shot_neutral.unwrap()) {
        let v: f64 = row.iter().zip(d65).map(|(a, b)| a * b).sum();
        assert!((v - n).abs() < 1e-4, "{v} vs {n}");
    }
    // The stack: one frame per time, each its own noise.
    let scene = flat(16, 8, 3, 1.0);
    let stack = cam.render_stack(&scene, &[0.1, 0.2]).unwrap();
    assert_eq!(stack.len(), 2);
    assert_eq!(stack[1].info.exposure_time_s, Some(0.2));
    assert_eq!(stack[0], cam.expose(&scene, 0.1, 0).unwrap());
    assert_eq!(stack[1], cam.expose(&scene, 0.2, 1).unwrap());
}

#[test]
fn the_noise_on_a_flat_field_is_the_noise_model() {
    // A bright field (shot noise), and a dark one at 12 bits where read noise and quantisation
    // count as much as shot noise.
    for (bits, x, read) in [(14u8, 0.3f64, 5.0), (12, 0.002, 8.0)] {
        let cam = RawCamera {
            sensor: Camera {
                curve: Curve::Linear,
                bits,
                black_level: RawCamera::default_black_level(bits),
                read_noise_electrons: read,
                seed: 11,
                ..Camera::default()
            },
            ..RawCamera::default()
        };
        let (w, h) = (256, 256);
        // Grey 1: each colour's sites see its row sum; the time puts green at `x`.
        let frame = cam.expose(&flat(w, h, 1, 1.0), x, 0).unwrap();
        let noise = cam.noise_model();
        assert_eq!(noise.shot, 1.0 / 20_000.0);
        assert_eq!(noise.read, read / 20_000.0);
        let range = f64::from(frame.white - frame.black[0]);
        assert_eq!(noise.step, 1.0 / range);
        for site in 0..4 {
            let v: Vec<f64> = (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .filter(|&(x, y)| Bayer::site(x, y) == site)
                .map(|(x, y)| (f64::from(frame.code(x, y)) - f64::from(frame.black[0])) / range)
                .collect();
            let n = v.len() as f64;
            let mean = v.iter().sum::<f64>() / n;
            let var = v.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let row = cam.camera_from_srgb[cam.bayer.sites()[site].index()];
            let want_mean = x * row.iter().sum::<f64>();
            assert!(
                (mean - want_mean).abs() < 0.01 * want_mean,
                "mean {mean} vs {want_mean}"
            );
            let want = noise.variance(want_mean);
            // 16 384 samples: the variance is known to about 1 %.
            assert!(
                (var / want - 1.0).abs() < 0.04,
                "{bits} bits, x {x}, site {site}: variance {var} vs {want}"
            );
        }
    }
}

#[test]
fn bad_cameras_and_scenes_are_refused() {
    let srgb = RawCamera {
        sensor: Camera {
            curve: Curve::Srgb,
            ..RawCamera::default().sensor
        },
        ..RawCamera::default()
    };
    assert!(srgb.validate().unwrap_err().to_string().contains("linear"));
    let mut c = RawCamera::default();
    c.sensor.bits = 6;
    c.sensor.black_level = 4;
    assert!(c
        .validate()
        .unwrap_err()
        .to_string()
        .contains("8 to 16 bits"));
    let c = RawCamera {
        camera_from_srgb: [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        ..RawCamera::default()
    };
    assert!(c.validate().unwrap_err().to_string().contains("invertible"));
    let c = RawCamera {
        iso: 0.0,
        ..RawCamera::default()
    };
    assert!(c.validate().unwrap_err().to_string().contains("ISO"));
    let c = RawCamera::default();
    assert!(c.mosaic(&flat(5, 4, 3, 1.0)).is_err());
    assert!(c.mosaic(&flat(4, 4, 2, 1.0)).is_err());
}
