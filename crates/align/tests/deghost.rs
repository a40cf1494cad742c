//! Deghosting end to end: a stack from the virtual camera with an object that sits at another
//! place in some exposures, merged with and without the ghost masks.

mod common;

use hdrkit_align::{ghost_masks, AlignError, DeghostParams, GhostMasks};
use hdrkit_core::{
    no_progress, CodeData, CodeImage, ExposureStack, Frame, Image, Radiance, Response,
};
use hdrkit_merge::{merge_debevec_masked, MergeParams};
use hdrkit_simulate::{auto_times, Bracketing, Camera, Scene};

const W: usize = 480;
const H: usize = 360;

/// A rectangle `x0..x1 × y0..y1`.
#[derive(Clone, Copy, Debug)]
struct Rect(usize, usize, usize, usize);

impl Rect {
    fn contains(&self, x: usize, y: usize) -> bool {
        (self.0..self.1).contains(&x) && (self.2..self.3).contains(&y)
    }
    /// Grown by `d` pixels on every side.
    fn grown(&self, d: usize) -> Rect {
        Rect(
            self.0.saturating_sub(d),
            self.1 + d,
            self.2.saturating_sub(d),
            self.3 + d,
        )
    }
}

/// `scene` with a uniform `rgb` object painted over `r`.
fn with_object(scene: &Radiance, r: Rect, rgb: [f32; 3]) -> Radiance {
    let mut out = scene.clone();
    let ch = out.channels();
    for y in r.2..r.3 {
        for x in r.0..r.1 {
            let i = (y * W + x) * ch;
            out.data_mut()[i..i + 3].copy_from_slice(&rgb);
        }
    }
    out
}

struct Moving {
    stack: ExposureStack,
    /// Radiance each frame saw.
    truths: Vec<Radiance>,
    response: Response,
    /// Where the object is in some frame.
    places: Vec<Rect>,
}

/// 7 exposures of the window scene; a light grey object (a lit figure, radiance ≈ 0.4, 2–6 ×
/// the wall) stands at `places[0]` in the three shortest frames, at `places[1]` in the middle one
/// and at `places[2]` in the three longest.
fn moving_stack(bits: u8) -> Moving {
    let camera = Camera {
        bits,
        ..Camera::default()
    };
    let scene = Scene::Window.render(W, H, 3).unwrap();
    let times = auto_times(&scene, 7, &camera, &Bracketing::default()).unwrap();
    let places = vec![
        Rect(150, 195, 140, 250), // the wall left of the window, below the picture
        Rect(60, 105, 150, 260),  // in front of the bookshelf
        Rect(425, 470, 120, 240), // the wall right of the window
    ];
    let obj = [0.45, 0.4, 0.35];
    let at = [0, 0, 0, 1, 2, 2, 2];
    let truths: Vec<Radiance> = at
        .iter()
        .map(|&k| with_object(&scene, places[k], obj))
        .collect();
    let frames = truths
        .iter()
        .zip(&times)
        .enumerate()
        .map(|(i, (r, &t))| Frame {
            image: camera.expose(r, t, i as u64).unwrap(),
            time: t,
            name: format!("moving{i}"),
        })
        .collect();
    Moving {
        stack: ExposureStack::new(frames).unwrap(),
        truths,
        response: camera.inverse_response(3).unwrap(),
        places,
    }
}

/// log2(a/b) of the luminances at pixel i.
fn log_ratio(a: &Radiance, b: &Radiance, i: usize) -> f64 {
    let la = a.pixel(i % W, i / W);
    let lb = b.pixel(i % W, i / W);
    let y = |p: &[f32]| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
    (y(la).max(1e-12) / y(lb).max(1e-12)).log2()
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p / 100.0).round() as usize]
}

fn merge(stack: &ExposureStack, response: &Response, masks: Option<&[Image<u8>]>) -> Radiance {
    merge_debevec_masked(
        stack,
        response,
        &MergeParams::default(),
        masks,
        &no_progress,
    )
    .unwrap()
    .0
}

/// Fraction of the pixels `keep(x, y)` selects that every mask keeps, worst frame.
fn kept(g: &GhostMasks, w: usize, keep: impl Fn(usize, usize) -> bool) -> f64 {
    g.masks
        .iter()
        .map(|m| {
            let (mut n, mut k) = (0usize, 0usize);
            for (i, &v) in m.data().iter().enumerate() {
                if keep(i % w, i / w) {
                    n += 1;
                    k += usize::from(v);
                }
            }
            k as f64 / n as f64
        })
        .fold(1.0, f64::min)
}

#[test]
fn deghosted_merge_shows_the_reference_view() {
    for bits in [8, 12] {
        deghosted_merge_at(bits);
    }
}

fn deghosted_merge_at(bits: u8) {
    eprintln!("{bits}-bit codes:");
    let m = moving_stack(bits);
    let g = ghost_masks(&m.stack, &m.response, &DeghostParams::default()).unwrap();
    assert_eq!(g.reference, 4, "the best exposed frame on average");
    assert_eq!(
        g.masks[g.reference]
            .data()
            .iter()
            .filter(|&&v| v == 0)
            .count(),
        0
    );
    let truth = &m.truths[g.reference];
    let plain = merge(&m.stack, &m.response, None);
    let clean = merge(&m.stack, &m.response, Some(&g.masks));
    let near_object = |x: usize, y: usize| m.places.iter().any(|r| r.grown(4).contains(x, y));
    // The response's gauge (f⁻¹(mid code) = 1) fixes the merge's scale only up to a factor: take
    // it from the static part of the scene.
    let scale = percentile(
        (0..W * H)
            .filter(|&i| !near_object(i % W, i / W))
            .map(|i| log_ratio(&plain, truth, i))
            .collect(),
        50.0,
    );
    let err = |a: &Radiance, i: usize| (log_ratio(a, truth, i) - scale).abs();
    let stats = |a: &Radiance, sel: &dyn Fn(usize, usize) -> bool| {
        let v: Vec<f64> = (0..W * H)
            .filter(|&i| sel(i % W, i / W))
            .map(|i| err(a, i))
            .collect();
        (percentile(v.clone(), 50.0), percentile(v, 95.0))
    };
    // Each place the object visited: the deghosted merge shows what the reference saw.
    for (k, r) in m.places.iter().enumerate() {
        let inside = |x: usize, y: usize| r.contains(x, y);
        let (pm, p95) = stats(&plain, &inside);
        let (cm, c95) = stats(&clean, &inside);
        eprintln!(
            "place {k}: |log2 error| plain median {pm:.3} p95 {p95:.3}, deghosted median {cm:.3} p95 {c95:.3}"
        );
        assert!(cm < 0.1 && c95 < 0.3, "place {k}: deghosted {cm} {c95}");
    }
    let in_object = |x: usize, y: usize| m.places.iter().any(|r| r.contains(x, y));
    let (pm, p95) = stats(&plain, &in_object);
    let (cm, c95) = stats(&clean, &in_object);
    eprintln!("object regions: plain median {pm:.3} p95 {p95:.3}; deghosted median {cm:.3} p95 {c95:.3} (stops)");
    assert!(
        pm > 0.5 && p95 > 3.0,
        "the plain merge shows the ghosts: {pm} {p95}"
    );
    assert!(cm < 0.06 && c95 < 0.2, "deghosted {cm} {c95}");
    // Static regions: every mask keeps them, so the merge is the plain merge there.
    let outside = |x: usize, y: usize| !near_object(x, y);
    let keep = kept(&g, W, outside);
    let same = (0..W * H)
        .filter(|&i| outside(i % W, i / W))
        .filter(|&i| plain.pixel(i % W, i / W) == clean.pixel(i % W, i / W))
        .count() as f64
        / (0..W * H).filter(|&i| outside(i % W, i / W)).count() as f64;
    let (sm, s95) = stats(&clean, &outside);
    eprintln!(
        "static: worst mask keeps {:.4} %, merge unchanged at {:.4} %, |log2 error| median {sm:.3} p95 {s95:.3}",
        100.0 * keep,
        100.0 * same
    );
    assert!(keep >= 0.999 && same >= 0.999);
    eprintln!(
        "reference {}, noise scale {:?}, rejected {:?}, inconsistent {:?}",
        g.reference, g.noise_scale, g.rejected_pixels, g.inconsistent_pixels
    );
}

#[test]
fn a_static_stack_keeps_nearly_everything() {
    let camera = Camera::default();
    let scene = Scene::Window.render(W, H, 3).unwrap();
    let times = auto_times(&scene, 7, &camera, &Bracketing::default()).unwrap();
    let stack = camera.stack(&scene, &times).unwrap();
    let g = ghost_masks(
        &stack,
        &camera.inverse_response(3).unwrap(),
        &DeghostParams::default(),
    )
    .unwrap();
    let worst = *g.rejected_pixels.iter().max().unwrap();
    eprintln!(
        "static virtual-camera stack: rejected {:?}, noise scale {:?}",
        g.rejected_pixels, g.noise_scale
    );
    assert!(worst <= W * H / 1000, "{worst} false ghost pixels");
}

/// Memorial with hdrkit's own Debevec calibration.
fn memorial_with_response() -> Option<(ExposureStack, Response)> {
    let stack = common::memorial()?;
    let (response, _) = hdrkit_calibrate::calibrate_debevec(&stack, &Default::default()).unwrap();
    Some((stack, response))
}

#[test]
fn memorial_static_and_with_a_pasted_ghost() {
    let Some((stack, response)) = memorial_with_response() else {
        return;
    };
    let (w, h) = (stack.width(), stack.height());
    // As a ghost detector only (codes outside the valid range merely bound the radiance): the
    // series is static, so every frame should keep nearly everything.
    let bounds_only = DeghostParams {
        face_value: false,
        ..DeghostParams::default()
    };
    let t = std::time::Instant::now();
    let g = ghost_masks(&stack, &response, &bounds_only).unwrap();
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let worst = *g.rejected_pixels.iter().max().unwrap() as f64 / (w * h) as f64;
    eprintln!(
        "memorial (static, face_value off): {ms:.0} ms, reference {}, noise scale {:?}, rejected {:?} (worst {:.2} %)",
        g.reference,
        g.noise_scale,
        g.rejected_pixels,
        100.0 * worst
    );
    assert!(worst < 0.01);

    // A "moving object" on real data: in the shortest frames, a 60 × 60 block of the altar
    // steps is replaced by the same frame's codes of the rosette window (a bright thing that was
    // there only while those frames were taken). The reference (a long exposure) saw the steps.
    // Measured in the block: (a) against the reference exposure's own estimate f⁻¹(z)/t (the
    // steps are well exposed in it); (b) against the untouched series merged with the same masks,
    // which isolates what the pasted samples still do. Frame 15 (1/1024 s) reads 13–22 there,
    // the black pedestal, with or without the paste: tested at face value
    // (`DeghostParams::face_value`) those codes go too.
    for last in [14, 15] {
        let ghosted = paste(&stack, 8..=last, (146, 78), (200, 560), 60);
        let g = ghost_masks(&ghosted, &response, &DeghostParams::default()).unwrap();
        assert!(g.reference < 8);
        let plain = merge(&ghosted, &response, None);
        let clean = merge(&ghosted, &response, Some(&g.masks));
        let same_masks = merge(&stack, &response, Some(&g.masks));
        let rf = &ghosted.frames()[g.reference];
        let ref_estimate: Vec<f32> = (0..w * h * 3)
            .map(|k| {
                (response.channel(k % 3)[usize::from(rf.image.data().get(k))] / rf.time) as f32
            })
            .collect();
        let ref_estimate = Radiance::from_vec(w, h, 3, ref_estimate).unwrap();
        let block = |x: usize, y: usize| (200..260).contains(&x) && (560..620).contains(&y);
        let err = |a: &Radiance, b: &Radiance| {
            let v: Vec<f64> = (0..w * h)
                .filter(|&i| block(i % w, i / w))
                .map(|i| log_ratio_at(a, b, i % w, i / w).abs())
                .collect();
            (percentile(v.clone(), 50.0), percentile(v, 95.0))
        };
        let (pm, p95) = err(&plain, &ref_estimate);
        let (cm, c95) = err(&clean, &ref_estimate);
        let (sm, s95) = err(&clean, &same_masks);
        let away =
            |x: usize, y: usize| !(block(x, y) || block(x.saturating_sub(8), y.saturating_sub(8)));
        eprintln!(
            "memorial, block pasted into frames 8..={last}, |log2| in the block: vs the reference \
             exposure plain median {pm:.3} p95 {p95:.3}, deghosted median {cm:.3} p95 {c95:.3}; \
             deghosted vs untouched with the same masks median {sm:.4} p95 {s95:.4}; masks keep \
             {:.2} % elsewhere (worst frame: pedestal codes at face value)",
            100.0 * kept(&g, w, away)
        );
        assert!(pm > 3.0, "{pm}");
        // A 16-frame merge against one exposure, through a calibrated response: 0.07–0.10
        // median depending on the calibration's sampling; the ghost itself is gone (next line).
        assert!(cm < 0.15 && c95 < 0.45, "{cm} {c95}");
        assert!(sm < 1e-3 && s95 < 1e-3, "{sm} {s95}");
    }
}

/// `stack` with, in the frames `which`, the `side × side` block at `dst` replaced by the one at
/// `src` of the same frame.
fn paste(
    stack: &ExposureStack,
    which: std::ops::RangeInclusive<usize>,
    src: (usize, usize),
    dst: (usize, usize),
    side: usize,
) -> ExposureStack {
    let (w, h) = (stack.width(), stack.height());
    let frames = stack
        .frames()
        .iter()
        .enumerate()
        .map(|(i, f)| {
            if !which.contains(&i) {
                return f.clone();
            }
            let CodeData::U8(mut v) = f.image.data().clone() else {
                unreachable!("memorial is 8-bit")
            };
            for y in 0..side {
                for x in 0..side {
                    for c in 0..3 {
                        v[((dst.1 + y) * w + dst.0 + x) * 3 + c] =
                            v[((src.1 + y) * w + src.0 + x) * 3 + c];
                    }
                }
            }
            Frame {
                image: CodeImage::new(w, h, 3, 8, CodeData::U8(v)).unwrap(),
                ..f.clone()
            }
        })
        .collect();
    ExposureStack::new(frames).unwrap()
}

fn log_ratio_at(a: &Radiance, b: &Radiance, x: usize, y: usize) -> f64 {
    let l = |p: &[f32]| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
    (l(a.pixel(x, y)).max(1e-12) / l(b.pixel(x, y)).max(1e-12)).log2()
}

#[test]
fn bad_input_gives_clear_errors() {
    let m = moving_stack(8);
    // A two-channel response for RGB frames.
    let two = Response::new(
        8,
        vec![
            m.response.channel(0).to_vec(),
            m.response.channel(1).to_vec(),
        ],
    )
    .unwrap();
    let e = ghost_masks(&m.stack, &two, &DeghostParams::default()).unwrap_err();
    assert!(matches!(e, AlignError::Response(_)), "{e:?}");
    assert!(
        e.to_string().contains("2 channels") && e.to_string().contains("3"),
        "{e}"
    );
    // A one-channel response serves every channel.
    let one = Response::new(8, vec![m.response.channel(1).to_vec()]).unwrap();
    assert!(ghost_masks(&m.stack, &one, &DeghostParams::default()).is_ok());
    // RGB response, grey frames.
    let grey: Vec<Frame> = m
        .stack
        .frames()
        .iter()
        .map(|f| {
            let v: Vec<u8> = (0..W * H).map(|p| f.image.code(p, 1) as u8).collect();
            Frame {
                image: CodeImage::from_u8(W, H, 1, v).unwrap(),
                ..f.clone()
            }
        })
        .collect();
    let grey = ExposureStack::new(grey).unwrap();
    let e = ghost_masks(&grey, &m.response, &DeghostParams::default()).unwrap_err();
    assert!(e.to_string().contains("3 channels"), "{e}");
    // … while a one-channel response works on them (the green channel saw the object too).
    let g = ghost_masks(&grey, &one, &DeghostParams::default()).unwrap();
    assert!(
        g.rejected_pixels.iter().sum::<usize>() > 10_000,
        "{:?}",
        g.rejected_pixels
    );
    // A response that is zero over the valid codes.
    let zero = Response::new(8, vec![vec![0.0; 256]; 3]).unwrap();
    assert!(ghost_masks(&m.stack, &zero, &DeghostParams::default()).is_err());
    // Parameters.
    let bad = DeghostParams {
        reference: Some(7),
        ..DeghostParams::default()
    };
    assert!(ghost_masks(&m.stack, &m.response, &bad)
        .unwrap_err()
        .to_string()
        .contains("reference frame 7"));
    let bad = DeghostParams {
        valid_low: 0.95,
        ..DeghostParams::default()
    };
    assert!(matches!(
        ghost_masks(&m.stack, &m.response, &bad),
        Err(AlignError::Parameter(_))
    ));
}

#[test]
fn hand_held_bracket_end_to_end() {
    // Camera motion and a moving object together: align (MTB, cropped), then deghost, then merge.
    let camera = Camera::default();
    let margin = 32;
    let (bw, bh) = (W + 2 * margin, H + 2 * margin);
    let scene = Scene::Window.render(bw, bh, 3).unwrap();
    let times = auto_times(&scene, 7, &camera, &Bracketing::default()).unwrap();
    let places = [Rect(60, 105, 150, 260), Rect(425, 470, 120, 240)]; // reference-view coordinates
    let at = [0, 0, 0, 0, 1, 1, 1];
    // Camera offsets; frame 3, the middle exposure, is the MTB reference.
    let offsets = [
        (9, -14),
        (-21, 5),
        (30, 17),
        (0, 0),
        (-6, -25),
        (14, 28),
        (-31, -3),
    ];
    let obj = [0.45f32, 0.4, 0.35];
    let mut truth_big = Vec::new();
    let frames: Vec<Frame> = (0..7)
        .map(|i| {
            let r = places[at[i]];
            let mut big = scene.clone();
            for y in r.2 + margin..r.3 + margin {
                for x in r.0 + margin..r.1 + margin {
                    let k = (y * bw + x) * 3;
                    big.data_mut()[k..k + 3].copy_from_slice(&obj);
                }
            }
            let codes = camera.expose(&big, times[i], i as u64).unwrap();
            truth_big.push(big);
            let (ox, oy) = offsets[i];
            Frame {
                image: common::crop_codes(
                    &codes,
                    (margin as i32 + ox) as usize,
                    (margin as i32 + oy) as usize,
                    W,
                    H,
                ),
                time: times[i],
                name: format!("hand-held {i}"),
            }
        })
        .collect();
    let stack = ExposureStack::new(frames).unwrap();
    let aligned = hdrkit_align::align(&stack, &hdrkit_align::MtbParams::default()).unwrap();
    assert_eq!(aligned.shifts, offsets);
    let response = camera.inverse_response(3).unwrap();
    let g = ghost_masks(&aligned.stack, &response, &DeghostParams::default()).unwrap();
    let (w, h) = (aligned.stack.width(), aligned.stack.height());
    let (x0, y0) = aligned.origin;
    // The truth the reference saw, in the aligned frame's coordinates.
    let truth = common::crop_radiance(&truth_big[g.reference], margin + x0, margin + y0, w, h);
    let plain = merge(&aligned.stack, &response, None);
    let clean = merge(&aligned.stack, &response, Some(&g.masks));
    let inside = |x: usize, y: usize| places.iter().any(|r| r.contains(x + x0, y + y0));
    let near = |x: usize, y: usize| places.iter().any(|r| r.grown(4).contains(x + x0, y + y0));
    let ratio = |a: &Radiance, i: usize| log_ratio_at(a, &truth, i % w, i / w);
    let scale = percentile(
        (0..w * h)
            .filter(|&i| !near(i % w, i / w))
            .map(|i| ratio(&plain, i))
            .collect(),
        50.0,
    );
    let med = |a: &Radiance| {
        percentile(
            (0..w * h)
                .filter(|&i| inside(i % w, i / w))
                .map(|i| (ratio(a, i) - scale).abs())
                .collect(),
            50.0,
        )
    };
    let (pm, cm) = (med(&plain), med(&clean));
    for (k, r) in places.iter().enumerate() {
        let v: Vec<f64> = (0..w * h)
            .filter(|&i| r.contains(i % w + x0, i / w + y0))
            .map(|i| (ratio(&clean, i) - scale).abs())
            .collect();
        let kp: Vec<f64> = g
            .masks
            .iter()
            .map(|m| {
                (0..w * h)
                    .filter(|&i| r.contains(i % w + x0, i / w + y0))
                    .map(|i| m.data()[i] as f64)
                    .sum::<f64>()
                    / v.len() as f64
            })
            .collect();
        eprintln!(
            "place {k}: deghosted median {:.3}, kept per frame {kp:.2?}",
            percentile(v, 50.0)
        );
    }
    eprintln!(
        "hand-held: shifts {:?}, {}x{} kept, reference {}; object regions |log2| median plain {pm:.3}, deghosted {cm:.3}; static kept {:.3} %",
        aligned.shifts,
        w,
        h,
        g.reference,
        100.0 * kept(&g, w, |x, y| !near(x, y))
    );
    assert!(pm > 0.5 && cm < 0.1, "{pm} {cm}");
    assert!(kept(&g, w, |x, y| !near(x, y)) > 0.999);
}

/// Per channel scaled by the median ratio, the median and 95th percentile of |log2(map / ref)|
/// over the pixels where `ok` and both are positive (the figure of
/// `../shared/peers/memorial_reference.py`).
fn reference_figure(
    map: &Radiance,
    reference: &Radiance,
    ok: &dyn Fn(usize) -> bool,
) -> (f64, f64) {
    let n = map.pixel_count();
    let mut all = Vec::new();
    for c in 0..3 {
        let mut r: Vec<f64> = (0..n)
            .filter(|&i| ok(i) && reference.data()[i * 3 + c] > 0.0 && map.data()[i * 3 + c] > 0.0)
            .map(|i| {
                f64::from(map.data()[i * 3 + c]).log2()
                    - f64::from(reference.data()[i * 3 + c]).log2()
            })
            .collect();
        let med = percentile(r.clone(), 50.0);
        r.iter_mut().for_each(|v| *v = (*v - med).abs());
        all.extend(r);
    }
    (percentile(all.clone(), 50.0), percentile(all, 95.0))
}

#[test]
fn masks_bring_the_memorial_merge_closer_to_debevecs_map() {
    // Debevec's full 512 x 768 series (static, film scans) and his own radiance map. Tested at
    // face value, the short frames' black-pedestal codes (which disagree with the well-exposed
    // frames by up to several stops, yet carry hat weights up to 26/127) are left out.
    let Some(dir) = hdrkit_core::testdata::dir("debevec_memorial") else {
        return;
    };
    let list = hdrkit_io::read_exposure_list(&dir.join("exposures.txt")).unwrap();
    let stack = hdrkit_io::load_stack(&list).unwrap();
    let reference = hdrkit_io::read_radiance(&dir.join("memorial.hdr")).unwrap();
    let (response, _) = hdrkit_calibrate::calibrate_debevec(&stack, &Default::default()).unwrap();
    // Pure blue is the border fill of the scans.
    let fill: Vec<bool> = (0..stack.width() * stack.height())
        .map(|i| {
            stack.frames().iter().any(|f| {
                (f.image.code(i, 0), f.image.code(i, 1), f.image.code(i, 2)) == (0, 0, 255)
            })
        })
        .collect();
    let ok = |i: usize| !fill[i];
    let plain = reference_figure(&merge(&stack, &response, None), &reference, &ok);
    let mut figures = Vec::new();
    for face_value in [false, true] {
        let p = DeghostParams {
            face_value,
            ..DeghostParams::default()
        };
        let g = ghost_masks(&stack, &response, &p).unwrap();
        let f = reference_figure(&merge(&stack, &response, Some(&g.masks)), &reference, &ok);
        eprintln!(
            "memorial vs Debevec's map, face_value {face_value}: median {:.4} p95 {:.4} (plain merge {:.4} {:.4}); rejected {:?}",
            f.0, f.1, plain.0, plain.1, g.rejected_pixels
        );
        figures.push(f);
    }
    // As a pure ghost detector the masks change next to nothing; at face value they halve it.
    assert!(
        (figures[0].0 - plain.0).abs() < 0.01,
        "{figures:?} {plain:?}"
    );
    // (0.087 against 0.172 median, 0.43 against 1.32 p95 with calibrate's sampling as of this
    // writing; the bound leaves room for changes there.)
    assert!(
        figures[1].0 < 0.75 * plain.0 && figures[1].1 < 0.5 * plain.1,
        "{figures:?} {plain:?}"
    );
}
