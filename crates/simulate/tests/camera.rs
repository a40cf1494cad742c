use hdrkit_core::{CodeData, CodeImage, Radiance};
use hdrkit_simulate::{auto_times, chart_patches, Bracketing, Camera, Curve, Scene, SimError};

fn flat(w: usize, h: usize, ch: usize, v: f32) -> Radiance {
    Radiance::from_vec(w, h, ch, vec![v; w * h * ch]).unwrap()
}

fn codes(img: &CodeImage) -> Vec<u16> {
    (0..img.data().len()).map(|i| img.data().get(i)).collect()
}

fn mean_var(v: &[u16]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().map(|&z| z as f64).sum::<f64>() / n;
    let var = v.iter().map(|&z| (z as f64 - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, var)
}

fn curves() -> Vec<Curve> {
    vec![
        Curve::Linear,
        Curve::Gamma(2.2),
        Curve::Srgb,
        Curve::Filmic(1.6),
    ]
}

#[test]
fn same_seed_same_codes_other_seed_other_codes() {
    let r = Scene::Window.render(96, 64, 3).unwrap();
    let cam = Camera {
        seed: 7,
        ..Camera::default()
    };
    let a = cam.expose(&r, 0.01, 0).unwrap();
    let b = cam.expose(&r, 0.01, 0).unwrap();
    assert_eq!(a, b);
    let c = Camera {
        seed: 8,
        ..cam.clone()
    }
    .expose(&r, 0.01, 0)
    .unwrap();
    assert_ne!(a, c);
    // Another frame index draws other noise, too.
    let d = cam.expose(&r, 0.01, 1).unwrap();
    assert_ne!(a, d);
    // A noise-free camera ignores the seed.
    let q = Camera::noiseless(Curve::Srgb, 8);
    assert_eq!(
        q.expose(&r, 0.01, 0).unwrap(),
        Camera {
            seed: 99,
            ..q.clone()
        }
        .expose(&r, 0.01, 3)
        .unwrap()
    );
}

#[test]
fn codes_do_not_depend_on_the_thread_count() {
    let r = Scene::Ramp.render(80, 120, 3).unwrap();
    let cam = Camera {
        bits: 12,
        seed: 3,
        ..Camera::default()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| cam.render_stack(&r, &[0.001, 0.01]).unwrap())
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn flat_patch_noise_matches_poisson_plus_read_noise() {
    // Linear 16-bit camera: codes = x·65535 + noise, so code statistics are electron statistics
    // scaled by 65535 / full well (plus 1/12 code² of quantisation).
    let r = flat(200, 200, 1, 0.3);
    for (fw, read, shot) in [
        (20_000.0, 5.0, true),
        (2_000.0, 20.0, true),
        (20_000.0, 50.0, false),
    ] {
        let cam = Camera {
            curve: Curve::Linear,
            bits: 16,
            full_well_electrons: fw,
            read_noise_electrons: read,
            shot_noise: shot,
            seed: 11,
            ..Camera::default()
        };
        let img = cam.expose(&r, 1.0, 0).unwrap();
        let (m, var) = mean_var(&codes(&img));
        let gain = 65535.0 / fw;
        let electrons = 0.3 * fw;
        let expect_var =
            ((if shot { electrons } else { 0.0 }) + read * read) * gain * gain + 1.0 / 12.0;
        let expect_mean = 0.3 * 65535.0;
        assert!(
            (m - expect_mean).abs() < 0.002 * expect_mean,
            "fw {fw}: mean {m} vs {expect_mean}"
        );
        assert!(
            (var / expect_var - 1.0).abs() < 0.03,
            "fw {fw} read {read}: var {var} vs {expect_var}"
        );
    }
}

#[test]
fn shot_noise_variance_grows_with_exposure() {
    // Photon-limited: variance ∝ mean (in electrons), the signature of Poisson noise.
    let cam = Camera {
        curve: Curve::Linear,
        bits: 16,
        read_noise_electrons: 0.0,
        seed: 5,
        ..Camera::default()
    };
    let r = flat(150, 150, 1, 1.0);
    let gain = 65535.0 / cam.full_well_electrons;
    for x in [0.02, 0.1, 0.5] {
        let (m, var) = mean_var(&codes(&cam.expose(&r, x, 0).unwrap()));
        let electrons = m / gain;
        let var_e = (var - 1.0 / 12.0) / (gain * gain);
        assert!(
            (var_e / electrons - 1.0).abs() < 0.04,
            "x {x}: var {var_e} e² for mean {electrons} e-"
        );
    }
}

#[test]
fn black_level_offsets_the_codes() {
    let cam = Camera {
        curve: Curve::Linear,
        bits: 12,
        black_level: 256,
        full_well_electrons: 0.0,
        ..Camera::default()
    };
    let img = cam.expose(&flat(4, 4, 1, 0.5), 1.0, 0).unwrap();
    assert_eq!(
        img.code(0, 0),
        (256.0 + 0.5 * (4095.0 - 256.0f64)).round() as u16
    );
    assert_eq!(
        cam.expose(&flat(4, 4, 1, 0.0), 1.0, 0).unwrap().code(0, 0),
        256
    );
    // Read noise in the dark dips below the pedestal with a linear curve.
    let noisy = Camera {
        full_well_electrons: 20_000.0,
        read_noise_electrons: 40.0,
        ..cam.clone()
    };
    let dark = codes(&noisy.expose(&flat(64, 64, 1, 0.0), 1.0, 0).unwrap());
    assert!(dark.iter().any(|&z| z < 256) && dark.iter().any(|&z| z > 256));
    let (m, _) = mean_var(&dark);
    assert!((m - 256.0).abs() < 0.2, "dark mean {m}");
    // The true response is zero at and below the pedestal and 1 at the middle code.
    let inv = cam.inverse_response(1).unwrap();
    assert_eq!(inv.channel(0)[256], 0.0);
    assert_eq!(inv.channel(0)[100], 0.0);
    assert!((inv.channel(0)[2048] - 1.0).abs() < 1e-12);
    assert!(Camera {
        black_level: 2048,
        ..cam
    }
    .validate()
    .is_err());
}

#[test]
fn inverse_response_pairs_with_the_forward_curve() {
    for curve in curves() {
        for (bits, black) in [(8u8, 0u16), (10, 0), (12, 200)] {
            let cam = Camera {
                curve: curve.clone(),
                bits,
                black_level: black,
                ..Camera::noiseless(Curve::Linear, 8)
            };
            let inv = cam.inverse_response(1).unwrap();
            let t = inv.channel(0);
            let top = *t.last().unwrap();
            assert!((t[inv.levels() / 2] - 1.0).abs() < 1e-12);
            for z in (black as usize..inv.levels()).step_by(3) {
                // Exposure recovered from the table (top code ↔ x = 1) reproduces code z.
                let x = t[z] / top;
                assert_eq!(
                    cam.ideal_code(x, 0).unwrap() as usize,
                    z,
                    "{curve:?} {bits} bits, code {z}"
                );
            }
        }
    }
}

#[test]
fn table_curve_from_a_measured_response_renders_like_the_original() {
    let r = Scene::Chart.render(60, 40, 3).unwrap();
    let srgb = Camera::noiseless(Curve::Srgb, 8);
    let table = Camera::noiseless(Curve::Table(srgb.inverse_response(3).unwrap()), 8);
    let a = codes(&srgb.expose(&r, 0.05, 0).unwrap());
    let b = codes(&table.expose(&r, 0.05, 0).unwrap());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(&p, &q)| (p as i32 - q as i32).abs())
        .max()
        .unwrap();
    assert!(worst <= 1, "table camera differs by {worst} codes");
    // A three-channel table cannot expose a one-channel radiance map.
    let grey = Scene::Chart.render(60, 40, 1).unwrap();
    assert!(matches!(
        table.expose(&grey, 0.05, 0),
        Err(SimError::Channels(_))
    ));
}

#[test]
fn codes_stay_in_range_for_every_bit_depth() {
    let r = Scene::Ramp.render(64, 32, 3).unwrap();
    for bits in [1u8, 4, 8, 10, 12, 14, 16] {
        let cam = Camera {
            bits,
            read_noise_electrons: 30.0,
            ..Camera::default()
        };
        let img = cam.expose(&r, 0.01, 0).unwrap();
        assert_eq!(img.bits(), bits);
        assert_eq!(matches!(img.data(), CodeData::U8(_)), bits <= 8);
        let top = (1u32 << bits) - 1;
        let c = codes(&img);
        assert!(c.iter().all(|&z| u32::from(z) <= top));
        assert_eq!(
            u32::from(*c.iter().max().unwrap()),
            top,
            "{bits} bits: the bright end saturates"
        );
        assert_eq!(
            *c.iter().min().unwrap(),
            0,
            "{bits} bits: the dark end reaches 0"
        );
    }
    assert!(Camera {
        bits: 0,
        ..Camera::default()
    }
    .validate()
    .is_err());
    assert!(Camera {
        bits: 17,
        ..Camera::default()
    }
    .validate()
    .is_err());
}

#[test]
fn saturation_gives_the_top_code_even_with_noise() {
    let cam = Camera {
        bits: 10,
        read_noise_electrons: 100.0,
        ..Camera::default()
    };
    for v in [1.0f32, 1.5, 1e6] {
        let c = codes(&cam.expose(&flat(32, 32, 3, v), 1.0, 0).unwrap());
        assert!(c.iter().all(|&z| z == 1023), "radiance {v}");
    }
    // Just below saturation most codes are below the top.
    let c = codes(&cam.expose(&flat(32, 32, 1, 0.9), 1.0, 0).unwrap());
    assert!(c.iter().all(|&z| z < 1023));
}

#[test]
fn expose_accepts_any_radiance_map_and_rejects_bad_input() {
    for ch in [1, 3] {
        let data: Vec<f32> = (0..5 * 4 * ch).map(|i| i as f32 * 0.01).collect();
        let r = Radiance::from_vec(5, 4, ch, data).unwrap();
        let img = Camera::default().expose(&r, 1.0, 0).unwrap();
        assert_eq!((img.width(), img.height(), img.channels()), (5, 4, ch));
    }
    let mut r = flat(3, 3, 1, 0.5);
    r.data_mut()[4] = -2.0;
    assert_eq!(
        Camera::noiseless(Curve::Linear, 8)
            .expose(&r, 1.0, 0)
            .unwrap()
            .code(4, 0),
        0
    );
    r.data_mut()[5] = f32::NAN;
    assert!(matches!(
        Camera::default().expose(&r, 1.0, 0),
        Err(SimError::NonFinite { x: 2, y: 1, .. })
    ));
    let r = flat(3, 3, 1, 0.5);
    assert!(Camera::default().expose(&r, 0.0, 0).is_err());
    assert!(Camera::default().expose(&r, f64::NAN, 0).is_err());
    assert!(Camera {
        read_noise_electrons: -1.0,
        ..Camera::default()
    }
    .expose(&r, 1.0, 0)
    .is_err());
}

#[test]
fn scenes_span_at_least_five_decades() {
    for scene in Scene::ALL {
        for (w, h) in [(48, 32), (320, 240)] {
            for ch in [1, 3] {
                let r = scene.render(w, h, ch).unwrap();
                assert_eq!((r.width(), r.height(), r.channels()), (w, h, ch));
                assert!(r.first_non_finite().is_none());
                let pos: Vec<f32> = r.data().iter().copied().filter(|v| *v > 0.0).collect();
                assert_eq!(
                    pos.len(),
                    r.data().len(),
                    "{scene}: radiance is positive everywhere"
                );
                let max = pos.iter().copied().fold(0.0f32, f32::max) as f64;
                let min = pos.iter().copied().fold(f32::INFINITY, f32::min) as f64;
                assert!(max / min >= 1e5, "{scene} {w}x{h}x{ch}: range {min}..{max}");
            }
        }
        assert_eq!(
            scene.render(40, 30, 3).unwrap(),
            scene.render(40, 30, 3).unwrap()
        );
        assert_eq!(Scene::parse(&scene.name().to_uppercase()).unwrap(), scene);
    }
    assert!(matches!(
        Scene::parse("beach"),
        Err(SimError::UnknownScene(..))
    ));
    assert!(Scene::Ramp.render(10, 10, 2).is_err());
    assert!(Scene::Ramp.render(0, 10, 3).is_err());
}

#[test]
fn chart_patches_are_uniform_and_log_spaced() {
    let (w, h) = (300, 200);
    let r = Scene::Chart.render(w, h, 3).unwrap();
    let patches = chart_patches(w, h);
    assert_eq!(patches.len(), 24);
    for p in &patches {
        assert!(p.x1 > p.x0 + 10 && p.y1 > p.y0 + 10);
        for y in p.y0..p.y1 {
            for x in p.x0..p.x1 {
                assert_eq!(r.pixel(x, y), &p.rgb);
            }
        }
    }
    assert!((patches[0].luminance - 1e-3).abs() < 1e-8);
    assert!((patches[17].luminance / 1e3 - 1.0).abs() < 1e-5);
    for k in 1..18 {
        let ratio = patches[k].luminance / patches[k - 1].luminance;
        assert!((ratio as f64 - 10f64.powf(6.0 / 17.0)).abs() < 1e-3);
    }
    for p in &patches[18..] {
        assert!((p.luminance - 1.0).abs() < 1e-5);
    }
}

#[test]
fn auto_times_bracket_each_scene() {
    for scene in Scene::ALL {
        let r = scene.render(200, 150, 3).unwrap();
        for curve in curves() {
            let cam = Camera::noiseless(curve.clone(), 8);
            let times = auto_times(&r, 5, &cam, &Bracketing::default()).unwrap();
            assert_eq!(times.len(), 5);
            let steps: Vec<f64> = times.windows(2).map(|p| (p[1] / p[0]).log2()).collect();
            assert!(
                steps
                    .iter()
                    .all(|s| (s - steps[0]).abs() < 1e-9 && *s > 0.0),
                "{steps:?}"
            );
            let shortest = codes(&cam.expose(&r, times[0], 0).unwrap());
            assert!(
                shortest.iter().all(|&z| z < 255),
                "{scene} {curve:?}: the shortest frame saturates"
            );
            let longest = codes(&cam.expose(&r, times[4], 4).unwrap());
            let dark_ok =
                longest.iter().filter(|&&z| z >= 60).count() as f64 / longest.len() as f64;
            assert!(
                dark_ok >= 0.985,
                "{scene} {curve:?}: only {dark_ok} of the longest frame is above code 60"
            );
        }
    }
    // A narrow scene gets exposures 1 stop apart around its middle.
    let cam = Camera::noiseless(Curve::Linear, 8);
    let t = auto_times(&flat(8, 8, 1, 0.5), 3, &cam, &Bracketing::default()).unwrap();
    assert!((t[1] / t[0] - 2.0).abs() < 1e-12 && (t[2] / t[1] - 2.0).abs() < 1e-12);
    assert_eq!(
        auto_times(&flat(8, 8, 1, 0.5), 1, &cam, &Bracketing::default())
            .unwrap()
            .len(),
        1
    );
    assert!(matches!(
        auto_times(&flat(8, 8, 1, 0.0), 3, &cam, &Bracketing::default()),
        Err(SimError::NoSignal)
    ));
    assert!(auto_times(&flat(8, 8, 1, 0.5), 0, &cam, &Bracketing::default()).is_err());
}

#[test]
fn stack_wraps_the_frames() {
    let r = Scene::Window.render(32, 24, 3).unwrap();
    let s = Camera::default().stack(&r, &[0.001, 0.01, 0.1]).unwrap();
    assert_eq!(s.len(), 3);
    assert_eq!(s.times(), vec![0.001, 0.01, 0.1]);
    assert!(Camera::default().stack(&r, &[0.01, 0.01]).is_err());
}
