//! MTB alignment end to end: stacks from the virtual camera and Debevec's memorial series,
//! moved by known integer offsets (up to 31 px, both signs, fixed seeds), are realigned exactly.
//!
//! Camera motion is simulated by rendering (or taking) a larger image and cutting every frame
//! at `MARGIN + offset`: frame i is then the reference view moved by `−offset[i]`, and the shift
//! that aligns it is `offset[i]`.

mod common;

use common::{memorial, moved_stack, offsets, Rng};
use hdrkit_align::{
    align, apply_shifts, calculate_shift, estimate_shifts, mtb_reference, AlignError, MtbParams,
    Pyramid, Threshold,
};
use hdrkit_core::{CodeImage, ExposureStack, Frame};
use hdrkit_simulate::{auto_times, Bracketing, Camera, Scene};

const MARGIN: usize = 32;

/// `n` exposures of `scene` rendered at (w + 2·MARGIN) × (h + 2·MARGIN).
fn big_frames(
    scene: Scene,
    (w, h): (usize, usize),
    ch: usize,
    n: usize,
    camera: &Camera,
) -> (Vec<CodeImage>, Vec<f64>) {
    let radiance = scene.render(w + 2 * MARGIN, h + 2 * MARGIN, ch).unwrap();
    let times = auto_times(&radiance, n, camera, &Bracketing::default()).unwrap();
    (camera.render_stack(&radiance, &times).unwrap(), times)
}

/// `trials` stacks with random offsets in ±31 px: every estimated shift must equal the offset.
fn check_exact(
    frames: &[CodeImage],
    times: &[f64],
    params: &MtbParams,
    seed: u64,
    trials: usize,
    what: &str,
) {
    let mut rng = Rng(seed);
    let n = frames.len();
    let still = moved_stack(frames, times, &vec![(0, 0); n], MARGIN);
    let reference = mtb_reference(&still, params).unwrap();
    for trial in 0..trials {
        let off = offsets(&mut rng, n, reference, 31);
        let stack = moved_stack(frames, times, &off, MARGIN);
        let shifts = estimate_shifts(&stack, params).unwrap();
        assert_eq!(
            shifts, off,
            "{what}, trial {trial}: estimated vs camera offsets"
        );
    }
}

#[test]
fn window_scene_is_realigned_exactly() {
    let camera = Camera::default();
    for n in [5, 7] {
        let (frames, times) = big_frames(Scene::Window, (640, 480), 3, n, &camera);
        check_exact(
            &frames,
            &times,
            &MtbParams::default(),
            1,
            5,
            &format!("window, {n} frames"),
        );
    }
}

#[test]
fn chart_scene_is_realigned_exactly_with_either_pyramid() {
    let camera = Camera::default();
    let (frames, times) = big_frames(Scene::Chart, (640, 480), 3, 5, &camera);
    for pyramid in [Pyramid::Average, Pyramid::Decimate] {
        let p = MtbParams {
            pyramid,
            ..MtbParams::default()
        };
        check_exact(&frames, &times, &p, 2, 4, &format!("chart, {pyramid:?}"));
    }
}

#[test]
fn twelve_bit_grey_frames_are_realigned_exactly() {
    // u16 codes: the exclusion band scales to 64 codes; one channel: grey is the code.
    let camera = Camera {
        bits: 12,
        ..Camera::default()
    };
    let (frames, times) = big_frames(Scene::Window, (640, 480), 1, 6, &camera);
    assert_eq!(frames[0].bits(), 12);
    check_exact(
        &frames,
        &times,
        &MtbParams::default(),
        3,
        3,
        "window, 12-bit grey",
    );
}

#[test]
fn memorial_is_realigned_exactly() {
    let Some(stack) = memorial() else { return };
    let params = MtbParams::default();
    // The series is registered already: no shift at all.
    assert_eq!(estimate_shifts(&stack, &params).unwrap(), vec![(0, 0); 16]);
    let frames: Vec<CodeImage> = stack.frames().iter().map(|f| f.image.clone()).collect();
    check_exact(
        &frames,
        &stack.times(),
        &params,
        4,
        5,
        "memorial (420x650 cuts)",
    );
}

#[test]
fn direct_registration_and_the_median_lose_the_extreme_frames() {
    // Why chaining and the adaptive threshold are the defaults: the longest of 7 window
    // exposures is 91 % clipped and shares almost nothing with the middle one.
    let camera = Camera::default();
    let (frames, times) = big_frames(Scene::Window, (640, 480), 3, 7, &camera);
    let mut rng = Rng(5);
    let (mut direct_bad, mut median_bad, mut default_bad) = (0, 0, 0);
    let direct = MtbParams {
        chain: false,
        ..MtbParams::default()
    };
    let median = MtbParams {
        threshold: Threshold::Median,
        ..MtbParams::default()
    };
    for _ in 0..4 {
        let off = offsets(&mut rng, 7, 3, 31);
        let stack = moved_stack(&frames, &times, &off, MARGIN);
        let wrong = |p: &MtbParams| {
            let s = estimate_shifts(&stack, p).unwrap();
            s.iter().zip(&off).filter(|(a, b)| a != b).count()
        };
        direct_bad += wrong(&direct);
        median_bad += wrong(&median);
        default_bad += wrong(&MtbParams::default());
    }
    eprintln!(
        "wrong shifts over 4 stacks of 7: direct {direct_bad}, median {median_bad}, default {default_bad}"
    );
    assert_eq!(default_bad, 0);
    assert!(direct_bad > 0 && median_bad > 0);
}

#[test]
fn aligned_frames_equal_the_unmoved_ones() {
    let camera = Camera::default();
    let (frames, times) = big_frames(Scene::Window, (640, 480), 3, 5, &camera);
    let off = [(12, -7), (-31, 20), (0, 0), (25, 31), (-3, -30)];
    let stack = moved_stack(&frames, &times, &off, MARGIN);
    let aligned = align(&stack, &MtbParams::default()).unwrap();
    assert_eq!(aligned.shifts, off);
    assert_eq!(aligned.reference, 2);
    // Common region: x from max dx = 25 to 640 + min dx = 640 − 31; y from 31 to 480 − 30.
    assert_eq!(aligned.origin, (25, 31));
    let (w, h) = (aligned.stack.width(), aligned.stack.height());
    assert_eq!((w, h), (640 - 56, 480 - 61));
    // Every aligned frame is the unmoved view of its own exposure, cut at the origin.
    for (i, f) in aligned.stack.frames().iter().enumerate() {
        let want = common::crop_codes(
            &frames[i],
            MARGIN + aligned.origin.0,
            MARGIN + aligned.origin.1,
            w,
            h,
        );
        assert_eq!(f.image, want, "frame {i}");
        assert_eq!(f.time, times[i]);
    }
    // Without cropping the size is kept and the uncovered border is code 0.
    let kept = apply_shifts(&stack, &aligned.shifts, false).unwrap();
    assert_eq!((kept.width(), kept.height()), (640, 480));
    let f1 = &kept.frames()[1].image; // shift (−31, 20): the right 31 columns and top 20 rows are new
    assert!((0..3).all(|c| f1.code(639, c) == 0 && f1.code(5 * 640 + 100, c) == 0));
    assert_eq!(
        f1.code(100 * 640 + 100, 1),
        frames[1].code((100 + MARGIN) * 704 + 100 + MARGIN, 1)
    );
}

#[test]
fn calculate_shift_is_minus_the_applied_shift() {
    let camera = Camera::default();
    let (frames, _) = big_frames(Scene::Window, (640, 480), 3, 3, &camera);
    let reference = common::crop_codes(&frames[1], MARGIN, MARGIN, 640, 480);
    // Content moved by (+9, −17): the frame is cut 9 px left of and 17 px below the reference.
    let moved = common::crop_codes(&frames[1], MARGIN - 9, MARGIN + 17, 640, 480);
    let p = MtbParams::default();
    assert_eq!(calculate_shift(&reference, &moved, &p).unwrap(), (-9, 17));
}

fn tiny_stack(w: usize, h: usize) -> ExposureStack {
    let frames = (0..3)
        .map(|i| Frame {
            image: CodeImage::from_u8(w, h, 1, vec![40 * (i + 1) as u8; w * h]).unwrap(),
            time: (1 << i) as f64,
            name: format!("tiny{i}.png"),
        })
        .collect();
    ExposureStack::new(frames).unwrap()
}

#[test]
fn bad_input_gives_clear_errors() {
    // 100 px is too small for shifts of 63 px (max_bits 6 needs 128 px a side).
    let stack = tiny_stack(100, 200);
    let e = estimate_shifts(&stack, &MtbParams::default()).unwrap_err();
    assert!(
        matches!(e, AlignError::TooSmall { largest: 5, .. }),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("100x200") && msg.contains("max_bits 5 or less"),
        "{msg}"
    );
    let five = MtbParams {
        max_bits: 5,
        ..MtbParams::default()
    };
    assert_eq!(estimate_shifts(&stack, &five).unwrap(), vec![(0, 0); 3]);
    // Out-of-range parameters.
    let zero = MtbParams {
        max_bits: 0,
        ..MtbParams::default()
    };
    assert!(estimate_shifts(&stack, &zero)
        .unwrap_err()
        .to_string()
        .contains("max_bits 0"));
    let bad_ref = MtbParams {
        reference: Some(3),
        max_bits: 5,
        ..MtbParams::default()
    };
    let e = estimate_shifts(&stack, &bad_ref).unwrap_err();
    assert!(e.to_string().contains("reference frame 3"), "{e}");
    // Images of different sizes or depths.
    let a = CodeImage::from_u8(200, 200, 1, vec![0; 40_000]).unwrap();
    let b = CodeImage::from_u8(200, 201, 1, vec![0; 40_200]).unwrap();
    assert!(calculate_shift(&a, &b, &MtbParams::default()).is_err());
    // Shifts that do not fit the stack.
    assert!(apply_shifts(&stack, &[(0, 0)], true).is_err());
    assert!(apply_shifts(&stack, &[(0, 0), (100, 0), (0, 0)], false).is_err());
}

#[test]
fn memorial_timing() {
    // Speed note (not a limit): 16 frames of 484 x 714.
    let Some(stack) = memorial() else { return };
    let params = MtbParams::default();
    let _ = estimate_shifts(&stack, &params).unwrap();
    let runs = 10;
    let mut best = f64::INFINITY;
    let mut total = 0.0;
    for _ in 0..runs {
        let t = std::time::Instant::now();
        std::hint::black_box(estimate_shifts(&stack, &params).unwrap());
        let ms = t.elapsed().as_secs_f64() * 1e3;
        best = best.min(ms);
        total += ms;
    }
    let ms = total / runs as f64;
    eprintln!(
        "MTB on memorial (16 x 484x714): {ms:.1} ms per stack (best {best:.1}), {:.2} ms per frame, {} threads",
        ms / 16.0,
        rayon::current_num_threads()
    );
}
