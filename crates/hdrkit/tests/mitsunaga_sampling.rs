//! Mitsunaga–Nayar response recovery and the registration-free (percentile, histogram) and
//! exclusion-aware sample selection, against the virtual camera's ground truth and Debevec's
//! Memorial stack.

mod common;

use hdrkit::calibrate::mitsunaga::{calibrate_mitsunaga, MitsunagaParams};
use hdrkit::calibrate::sampling::{select_samples_with, Exclusion};
use hdrkit::calibrate::{calibrate_debevec, select_samples, DebevecParams, Sampling};
use hdrkit::core::{testdata, ExposureStack, Frame, Response};
use hdrkit::simulate::{auto_times, Bracketing, Camera, Curve, Scene};

/// A noisy virtual camera (default noise: shot noise, 20 000 e⁻ full well, 5 e⁻ read noise)
/// photographing the Window scene 12 times, 480×360 RGB.
fn shoot(curve: Curve, bits: u8) -> (ExposureStack, Response) {
    let truth = Scene::Window.render(480, 360, 3).unwrap();
    let camera = Camera {
        curve,
        bits,
        seed: 42,
        ..Camera::default()
    };
    let times = auto_times(&truth, 12, &camera, &Bracketing::default()).unwrap();
    (
        camera.stack(&truth, &times).unwrap(),
        camera.inverse_response(3).unwrap(),
    )
}

/// [`common::response_rel_error`] over normalised codes `lo..=hi`.
fn rel_error(got: &Response, truth: &Response, lo: f64, hi: f64) -> f64 {
    let top = (got.levels() - 1) as f64;
    common::response_rel_error(
        got,
        truth,
        (lo * top).round() as usize,
        (hi * top).round() as usize,
    )
}

const CUBIC: [f64; 4] = [0.0, 0.15, 0.35, 0.5];
const QUINTIC: [f64; 6] = [0.0, 0.1, 0.2, 0.3, -0.3, 0.7];

#[test]
fn mitsunaga_selects_the_true_order_of_polynomial_responses() {
    for bits in [8u8, 12, 16] {
        for poly in [CUBIC.to_vec(), QUINTIC.to_vec()] {
            let (stack, truth) = shoot(Curve::Polynomial(poly.clone()), bits);
            for (name, sampling) in [
                ("percentile 1 %", Sampling::percentiles(101)),
                ("20 000 random pixels", Sampling::Random { seed: 0 }),
            ] {
                let p = MitsunagaParams {
                    sampling,
                    ..Default::default()
                };
                let (r, rep) = calibrate_mitsunaga(&stack, &p).unwrap();
                let table: Vec<String> = rep
                    .orders
                    .iter()
                    .map(|o| format!("{}:{:.3e}/{:.6}", o.order, o.relative_error, o.r2))
                    .collect();
                let err = rel_error(&r, &truth, 0.05, 0.95);
                eprintln!(
                    "{bits:2}-bit order-{} polynomial, {name}: chose {}, error {err:.4} over \
                     codes 5..95 %; order:relative error/R² {}",
                    poly.len() - 1,
                    rep.order,
                    table.join(" ")
                );
                assert_eq!(rep.order, poly.len() - 1, "{bits} bits, {name}");
                assert!(err < 0.01, "{bits} bits, {name}: {err}");
                for c in &rep.coefficients {
                    for (got, want) in c.iter().zip(&poly) {
                        assert!((got - want).abs() < 0.05, "{c:?} vs {poly:?}");
                    }
                }
            }
        }
    }
}

#[test]
fn mitsunaga_recovers_srgb_gamma_and_filmic_within_3_percent() {
    for bits in [8u8, 12, 16] {
        for curve in [Curve::Srgb, Curve::Gamma(2.2), Curve::Filmic(1.6)] {
            let (stack, truth) = shoot(curve.clone(), bits);
            let (r, rep) = calibrate_mitsunaga(&stack, &MitsunagaParams::default()).unwrap();
            let (wide, judged) = (
                rel_error(&r, &truth, 0.05, 0.95),
                rel_error(&r, &truth, 0.1, 0.9),
            );
            let o = rep.orders.iter().find(|o| o.order == rep.order).unwrap();
            eprintln!(
                "{bits:2}-bit {:10}: order {}, R² {:.6}, rms {:.2e}; max error {judged:.4} over \
                 codes 10..90 %, {wide:.4} over 5..95 %",
                curve.name(),
                rep.order,
                o.r2,
                o.rms
            );
            assert!(judged < 0.03, "{bits} bits {}: {judged}", curve.name());
            assert!((r.channel(0)[r.levels() / 2] - 1.0).abs() < 1e-12);
        }
    }
}

#[test]
fn ratio_refinement_recovers_the_true_ratios() {
    let (stack, truth) = shoot(Curve::Srgb, 12);
    // Every time off by up to ±20 % (a fixed pattern, first and last included).
    let factors = [
        1.2, 0.85, 1.1, 0.8, 1.15, 0.9, 1.2, 0.8, 1.05, 0.95, 1.1, 0.9,
    ];
    let true_times = stack.times();
    let frames = stack
        .frames()
        .iter()
        .zip(factors)
        .map(|(f, k)| Frame {
            time: f.time * k,
            ..f.clone()
        })
        .collect();
    let off = ExposureStack::new(frames).unwrap();
    let plain = calibrate_mitsunaga(&off, &MitsunagaParams::default()).unwrap();
    let p = MitsunagaParams {
        refine_ratios: true,
        ..Default::default()
    };
    let (r, rep) = calibrate_mitsunaga(&off, &p).unwrap();
    let true_ratios: Vec<f64> = rep
        .frame_order
        .windows(2)
        .map(|w| true_times[w[0]] / true_times[w[1]])
        .collect();
    let worst = |ratios: &[f64]| {
        ratios
            .iter()
            .zip(&true_ratios)
            .map(|(a, b)| (a / b - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let (before, after) = (worst(&rep.nominal_ratios), worst(&rep.ratios));
    let (err_plain, err_refined) = (
        rel_error(&plain.0, &truth, 0.1, 0.9),
        rel_error(&r, &truth, 0.1, 0.9),
    );
    eprintln!(
        "ratios: worst error {before:.4} nominal, {after:.4} refined ({} iterations, converged \
         {}); response error over codes 10..90 %: {err_plain:.4} with the nominal times, \
         {err_refined:.4} refined",
        rep.iterations, rep.converged
    );
    assert!(rep.converged);
    assert!(before > 0.3, "{before}");
    assert!(after < 0.02, "{after}");
    assert!(err_refined < 0.03 && err_refined < err_plain / 3.0);
}

#[test]
fn percentile_samples_feed_the_debevec_solve() {
    for bits in [8u8, 12] {
        let (stack, truth) = shoot(Curve::Srgb, bits);
        for sampling in [Sampling::percentile(), Sampling::percentiles(101)] {
            // λ 10: the default 100 goes with 200 patch samples; 21 or 101 quantile samples
            // need less smoothing (λ 100 gave 13 % with 5 % steps at 8 bits, λ 10 2.6 %).
            let p = DebevecParams {
                sampling,
                lambda: 10.0,
                ..Default::default()
            };
            let (r, rep) = calibrate_debevec(&stack, &p).unwrap();
            let err = rel_error(&r, &truth, 10.0 / 255.0, 245.0 / 255.0);
            eprintln!(
                "{bits:2}-bit sRGB, Debevec with {:?} ({} samples): max error {err:.4} over codes \
                 10..245 (of 255)",
                sampling, rep.samples
            );
            assert!(err < 0.03, "{sampling:?}: {err}");
        }
    }
}

#[test]
fn percentile_samples_ignore_a_small_camera_shake() {
    let (stack, truth) = shoot(Curve::Srgb, 8);
    let shaken = common::shift_frame(&stack, 6, 3, 2);
    let mut changes = vec![];
    for (name, sampling, samples) in [
        ("percentile 5 %", Sampling::percentile(), 0),
        ("random pixels", Sampling::Random { seed: 0 }, 200),
    ] {
        let p = DebevecParams {
            sampling,
            samples,
            lambda: 10.0,
            ..Default::default()
        };
        let (still, _) = calibrate_debevec(&stack, &p).unwrap();
        let (moved, _) = calibrate_debevec(&shaken, &p).unwrap();
        let range = (10.0 / 255.0, 245.0 / 255.0);
        let change = rel_error(&moved, &still, range.0, range.1);
        eprintln!(
            "{name}: error {:.4} still, {:.4} with frame 6 moved by (3, 2) px; curves differ by \
             {change:.4} (codes 10..245)",
            rel_error(&still, &truth, range.0, range.1),
            rel_error(&moved, &truth, range.0, range.1),
        );
        changes.push(change);
    }
    assert!(changes[0] < 0.01, "{changes:?}");
    assert!(changes[1] > 5.0 * changes[0], "{changes:?}");
}

#[test]
fn memorial_border_fill_is_never_sampled() {
    let Some(dir) = testdata::dir("debevec_memorial") else {
        return;
    };
    let list = hdrkit::io::read_exposure_list(&dir.join("exposures.txt")).unwrap();
    let stack = hdrkit::io::load_stack(&list).unwrap();
    let w = stack.width();
    let blue = |p: usize| {
        stack.frames().iter().any(|f| {
            f.image.code(p, 0) == 0 && f.image.code(p, 1) == 0 && f.image.code(p, 2) == 255
        })
    };
    let fill = (0..stack.width() * stack.height())
        .filter(|&p| blue(p))
        .count();
    assert!(fill > 1000, "{fill} fill pixels");
    let touches = |s: &hdrkit::calibrate::Samples| {
        let r = s.radius;
        s.points.iter().any(|&p| {
            let (cx, cy) = (p % w, p / w);
            (cy - r..=cy + r).any(|y| (cx - r..=cx + r).any(|x| blue(y * w + x)))
        })
    };
    let ex = Exclusion::blue_fill(8);
    for method in [
        Sampling::Grid,
        Sampling::Random { seed: 0 },
        Sampling::Patches { seed: 0, radius: 1 },
        Sampling::Patches { seed: 5, radius: 3 },
    ] {
        let with = select_samples_with(method, 5000, &stack, &ex).unwrap();
        let without = select_samples(method, 5000, &stack).unwrap();
        eprintln!(
            "{method:?}: {} samples with exclusion, {} without; without, some touch the fill: {}",
            with.len(),
            without.len(),
            touches(&without)
        );
        assert!(!touches(&with), "{method:?}");
        assert!(touches(&without), "{method:?}: the test has no teeth");
        assert!(with.len() > 1000);
    }
    // Quantile methods build their histograms over the other pixels only.
    for method in [Sampling::percentile(), Sampling::histogram()] {
        let s = select_samples_with(method, 0, &stack, &ex).unwrap();
        assert_eq!(
            s.histogram_pixels(),
            Some(stack.width() * stack.height() - fill)
        );
    }
    // Mitsunaga–Nayar on the real film stack, fill excluded.
    let p = MitsunagaParams {
        exclusion: ex,
        ..Default::default()
    };
    let (r, rep) = calibrate_mitsunaga(&stack, &p).unwrap();
    let o = rep.orders.iter().find(|o| o.order == rep.order).unwrap();
    eprintln!(
        "memorial, Mitsunaga: order {}, R² {:.5}, rms {:.2e}, pairs {:?}",
        rep.order, o.r2, o.rms, rep.pairs
    );
    // The film scans hold no codes below about 10: judge from 20 up.
    for c in 0..3 {
        let t = r.channel(c);
        assert!(
            (20..254).all(|z| t[z + 1] > t[z]),
            "channel {c} is not increasing: {:?}",
            (20..254).filter(|&z| t[z + 1] <= t[z]).collect::<Vec<_>>()
        );
    }
    // Against Debevec's solve on the same stack (default patches, 200 samples, λ 100).
    let (d, _) = calibrate_debevec(&stack, &DebevecParams::default()).unwrap();
    for (lo, hi) in [(20, 240), (32, 224)] {
        eprintln!(
            "memorial: Mitsunaga vs Debevec, max relative difference {:.4} over codes {lo}..{hi}",
            common::response_rel_error(&r, &d, lo, hi)
        );
    }
    let reference =
        common::rgbe_centred(&hdrkit::io::read_radiance(&dir.join("memorial.hdr")).unwrap());
    for (name, resp) in [("Mitsunaga", &r), ("Debevec", &d)] {
        let (map, _) = hdrkit::merge::merge_debevec(
            &stack,
            resp,
            &hdrkit::merge::MergeParams::default(),
            &hdrkit::core::no_progress,
        )
        .unwrap();
        eprintln!(
            "memorial figure (median |log2| vs Debevec's map) with the {name} response: {:.4}",
            common::memorial_figure(&map, &reference, &stack)
        );
    }
}
