//! The temporal stereo HDR mode on synthetic sequences with a known radiance: frame count and
//! order, motion compensation against the no-compensation baseline, clipped regions, bad input.

use hdrkit_core::{CodeData, CodeImage, Radiance, Response};
use hdrkit_simulate::texture::hash01;
use hdrkit_stereo::{
    temporal_hdr, MotionParams, StereoError, TemporalFrame, TemporalParams, TemporalStream,
};

/// A hash texture in [0, 1).
fn hash(x: usize, y: usize, c: usize) -> f64 {
    hash01(x as i64, y as i64, c as u64)
}

/// Linear 8-bit RGB camera (f⁻¹(z) = z/128, as `Response::linear`): z = round(E · t · 128).
fn capture(w: usize, h: usize, t: f64, e: &impl Fn(usize, usize, usize) -> f64) -> CodeImage {
    capture_noisy(w, h, t, e, 0.0, 0)
}

/// [`capture`] with additive noise of about `sigma` codes (a sum of four hashes), different in
/// every frame `seed`.
fn capture_noisy(
    w: usize,
    h: usize,
    t: f64,
    e: &impl Fn(usize, usize, usize) -> f64,
    sigma: f64,
    seed: usize,
) -> CodeImage {
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let n: f64 = (0..4).map(|k| hash(x + 7919 * seed, y, c + 3 * k)).sum();
                // Four uniforms: mean 2, standard deviation 1/√3.
                let noise = sigma * (n - 2.0) * 3f64.sqrt();
                data.push((e(x, y, c) * t * 128.0 + noise).round().clamp(0.0, 255.0) as u8);
            }
        }
    }
    CodeImage::from_u8(w, h, 3, data).unwrap()
}

fn response() -> Response {
    Response::linear(8, 1).unwrap()
}

/// Mean radiance of channel 0 over a block.
fn block_mean(r: &Radiance, x0: usize, y0: usize, size: usize) -> f64 {
    let mut sum = 0.0;
    for y in y0..y0 + size {
        for x in x0..x0 + size {
            sum += r.pixel(x, y)[0] as f64;
        }
    }
    sum / (size * size) as f64
}

/// A static background with a bright textured 16x16 marker at block column k in frame k.
fn marker_sequence(frames: usize, cycle: &[f64]) -> (Vec<CodeImage>, Vec<f64>) {
    let (w, h) = (16 * (frames + 2), 48);
    let mut seq = Vec::new();
    let mut times = Vec::new();
    for k in 0..frames {
        let t = cycle[k % cycle.len()];
        let e = move |x: usize, y: usize, c: usize| {
            if (16..32).contains(&y) && x / 16 == k {
                60.0 + 30.0 * hash(x - 16 * k + 101, y, c)
            } else {
                10.0 + 40.0 * hash(x, y, c)
            }
        };
        seq.push(capture(w, h, t, &e));
        times.push(t);
    }
    (seq, times)
}

fn check_order(out: &[TemporalFrame], frames: usize) {
    assert_eq!(out.len(), frames, "one HDR frame per input frame");
    for (f, hdr) in out.iter().enumerate() {
        assert_eq!(hdr.index, f);
        // The marker sits where the reference frame f has it, and nowhere else.
        let means: Vec<f64> = (0..frames)
            .map(|k| block_mean(&hdr.radiance, 16 * k, 16, 16))
            .collect();
        for (k, m) in means.iter().enumerate() {
            if k == f {
                assert!((60.0..90.0).contains(m), "frame {f}: marker mean {m}");
            } else {
                assert!(*m < 50.0, "frame {f}: block {k} has {m}, a ghost marker");
            }
        }
    }
}

#[test]
fn frame_count_and_order_are_kept_for_two_and_three_exposures() {
    let p = TemporalParams::default();
    for cycle in [vec![0.02, 0.005], vec![0.005, 0.01, 0.02]] {
        let n = cycle.len();
        for frames in [n, 6] {
            let (seq, times) = marker_sequence(frames, &cycle);
            let out = temporal_hdr(&seq, &times, n, &response(), &p).unwrap();
            check_order(&out, frames);
            // Windows: f..f+N, the last N where fewer follow.
            for (f, hdr) in out.iter().enumerate() {
                assert_eq!(hdr.report.window_start, f.min(frames - n));
                assert_eq!(hdr.report.window_len, n);
                assert_eq!(hdr.report.motion.len(), n - 1);
            }
            // The stream gives the same frames, popped as they are ready.
            let mut stream = TemporalStream::new(&cycle, &response(), &p).unwrap();
            let mut streamed = Vec::new();
            for (k, (frame, t)) in seq.iter().zip(&times).enumerate() {
                stream.push(frame.clone(), *t).unwrap();
                while let Some(h) = stream.pop() {
                    streamed.push(h);
                }
                assert_eq!(streamed.len(), (k + 2).saturating_sub(n));
            }
            streamed.extend(stream.finish().unwrap());
            assert_eq!(streamed, out, "cycle {cycle:?}, {frames} frames");
        }
    }
}

#[test]
fn twelve_bit_codes_in_sixteen_bit_storage_take_the_same_path() {
    // The marker sequence through a linear 12-bit camera: z = round(E · t · 2048).
    let cycle = [0.02, 0.005];
    let (seq8, times) = marker_sequence(5, &cycle);
    let (w, h) = (seq8[0].width(), seq8[0].height());
    let seq: Vec<CodeImage> = (0..5)
        .map(|k| {
            let t = times[k];
            let data = (0..w * h * 3)
                .map(|i| {
                    let (x, y, c) = ((i / 3) % w, i / 3 / w, i % 3);
                    let e = if (16..32).contains(&y) && x / 16 == k {
                        60.0 + 30.0 * hash(x - 16 * k + 101, y, c)
                    } else {
                        10.0 + 40.0 * hash(x, y, c)
                    };
                    (e * t * 2048.0).round().min(4095.0) as u16
                })
                .collect();
            CodeImage::new(w, h, 3, 12, CodeData::U16(data)).unwrap()
        })
        .collect();
    let r = Response::linear(12, 1).unwrap();
    let out = temporal_hdr(&seq, &times, 2, &r, &TemporalParams::default()).unwrap();
    check_order(&out, 5);
    // 12-bit codes of an unclipped static background: the merge is within 1 % of the truth.
    let e = out[0].radiance.pixel(5, 40)[0] as f64;
    let truth = 10.0 + 40.0 * hash(5, 40, 0);
    assert!((e - truth).abs() < 0.01 * truth, "{e} vs {truth}");
}

/// The moving-object scene: truth radiance of frame k.
struct Scene {
    w: usize,
    h: usize,
    /// Object position in frame 0 and velocity (px/frame).
    start: (usize, usize),
    velocity: (usize, usize),
    size: usize,
}

impl Scene {
    fn object_at(&self, k: usize) -> (usize, usize) {
        (
            self.start.0 + self.velocity.0 * k,
            self.start.1 + self.velocity.1 * k,
        )
    }

    fn in_object(&self, k: usize, x: usize, y: usize) -> bool {
        let (ox, oy) = self.object_at(k);
        (ox..ox + self.size).contains(&x) && (oy..oy + self.size).contains(&y)
    }

    fn in_bright(x: usize, y: usize) -> bool {
        (100..150).contains(&x) && (12..60).contains(&y)
    }

    /// Radiance: a textured background (long codes 26..128, short 6..32), a bright region that
    /// clips in the long exposure (long 640 → 255, short 160) and a textured moving square.
    fn radiance(&self, k: usize, x: usize, y: usize, c: usize) -> f64 {
        if self.in_object(k, x, y) {
            let (ox, oy) = self.object_at(k);
            20.0 + 70.0 * hash(x - ox + 500, y - oy + 300, c)
        } else if Scene::in_bright(x, y) {
            240.0 + 20.0 * hash(x, y, c)
        } else {
            10.0 + 40.0 * hash(x, y, c)
        }
    }
}

/// Mean relative error of channel values against the truth over the pixels in `mask`.
fn rel_error(r: &Radiance, truth: impl Fn(usize, usize, usize) -> f64, mask: &[bool]) -> f64 {
    let (w, mut sum, mut n) = (r.width(), 0.0, 0usize);
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let (x, y) = (i % w, i / w);
        for c in 0..3 {
            let e = truth(x, y, c);
            sum += (r.pixel(x, y)[c] as f64 - e).abs() / e;
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

/// Errors of the moving-object scene with and without compensation.
#[derive(Debug)]
struct Errors {
    /// Mean relative error in the moving region, compensated and not.
    moving: (f64, f64),
    /// Largest per-frame mean relative error in the static region, compensated and not.
    still: (f64, f64),
    /// Largest per-frame mean relative error in the region clipped in the long exposure, for
    /// long and short reference frames.
    bright: (f64, f64),
    /// Fraction of the matchable regions searched (not kept by the zero-vector test).
    searched: f64,
}

fn scene_errors(sigma: f64) -> Errors {
    let scene = Scene {
        w: 176,
        h: 128,
        start: (24, 40),
        velocity: (3, 2),
        size: 24,
    };
    let (w, h) = (scene.w, scene.h);
    let cycle = [0.02, 0.005];
    let frames = 8;
    let times: Vec<f64> = (0..frames).map(|k| cycle[k % 2]).collect();
    let seq: Vec<CodeImage> = (0..frames)
        .map(|k| {
            let e = |x, y, c| scene.radiance(k, x, y, c);
            capture_noisy(w, h, times[k], &e, sigma, k)
        })
        .collect();
    let compensated =
        temporal_hdr(&seq, &times, 2, &response(), &TemporalParams::default()).unwrap();
    let baseline = TemporalParams {
        motion: MotionParams {
            compensate: false,
            ..MotionParams::default()
        },
        ..TemporalParams::default()
    };
    let plain = temporal_hdr(&seq, &times, 2, &response(), &baseline).unwrap();

    let mut err = Errors {
        moving: (0.0, 0.0),
        still: (0.0, 0.0),
        bright: (0.0, 0.0),
        searched: 0.0,
    };
    for f in 0..frames {
        let start = f.min(frames - 2);
        let window = start..start + 2;
        // Moving region: the object's footprint in any frame of the window.
        let moving: Vec<bool> = (0..w * h)
            .map(|i| window.clone().any(|k| scene.in_object(k, i % w, i / w)))
            .collect();
        // Static region: pixels of 16x16 blocks the object never touches in the window.
        let bw = w.div_ceil(16);
        let mut touched = vec![false; bw * h.div_ceil(16)];
        for (i, _) in moving.iter().enumerate().filter(|(_, m)| **m) {
            touched[(i / w / 16) * bw + (i % w) / 16] = true;
        }
        let static_px: Vec<bool> = (0..w * h)
            .map(|i| !touched[(i / w / 16) * bw + (i % w) / 16])
            .collect();
        let bright: Vec<bool> = (0..w * h)
            .map(|i| Scene::in_bright(i % w, i / w) && static_px[i])
            .collect();
        let truth = |x, y, c| scene.radiance(f, x, y, c);
        err.moving.0 += rel_error(&compensated[f].radiance, truth, &moving) / frames as f64;
        err.moving.1 += rel_error(&plain[f].radiance, truth, &moving) / frames as f64;
        let s = (
            rel_error(&compensated[f].radiance, truth, &static_px),
            rel_error(&plain[f].radiance, truth, &static_px),
        );
        err.still = (err.still.0.max(s.0), err.still.1.max(s.1));
        let b = rel_error(&compensated[f].radiance, truth, &bright);
        if times[f] > 0.01 {
            err.bright.0 = err.bright.0.max(b);
        } else {
            err.bright.1 = err.bright.1.max(b);
        }
        let m = &compensated[f].report.motion[0];
        err.searched += m.searched as f64 / m.matchable as f64 / frames as f64;
        assert!(compensated[f].report.moving_pixels > 0, "frame {f}");
        assert_eq!(plain[f].report.moving_pixels, 0);
    }
    println!("noise {sigma} codes: {err:?}");
    err
}

#[test]
fn motion_compensation_beats_the_baseline_and_keeps_static_and_clipped_regions() {
    let e = scene_errors(0.0);
    assert!(
        e.moving.0 < 0.5 * e.moving.1,
        "moving region: compensation {} vs baseline {}",
        e.moving.0,
        e.moving.1
    );
    // Static blocks are the other frame as it is: the same merge with or without compensation.
    assert_eq!(e.still.0, e.still.1);
    assert!(e.still.0 < 0.01, "{e:?}");
    // Clipped in the long exposure: from the short frame (R2 when the reference is long, R1
    // own data when it is short).
    assert!(e.bright.0 < 0.01 && e.bright.1 < 0.01, "{e:?}");
}

#[test]
fn with_sensor_noise_the_zero_vector_test_still_keeps_the_background() {
    let e = scene_errors(1.5);
    assert!(e.moving.0 < 0.5 * e.moving.1, "{e:?}");
    assert!(e.still.0 < 0.03 && e.still.0 < 1.5 * e.still.1, "{e:?}");
    assert!(e.bright.0 < 0.02 && e.bright.1 < 0.02, "{e:?}");
    assert!(e.searched < 0.25, "static background searched: {e:?}");
}

#[test]
fn bad_sequences_are_refused_with_the_frame_named() {
    let r = response();
    let p = TemporalParams::default();
    let cycle = [0.02, 0.005];
    let (seq, mut times) = marker_sequence(4, &cycle);
    let msg = |e: StereoError| e.to_string();

    times[3] = 0.02;
    let e = msg(temporal_hdr(&seq, &times, 2, &r, &p).unwrap_err());
    assert!(e.contains("frame 3"), "{e}");
    times[3] = 0.005;
    times[2] = -1.0;
    let e = msg(temporal_hdr(&seq, &times, 2, &r, &p).unwrap_err());
    assert!(e.contains("frame 2"), "{e}");
    times[2] = 0.02;

    let mut other = seq.clone();
    other[2] = CodeImage::from_u8(8, 8, 3, vec![50; 192]).unwrap();
    let e = msg(temporal_hdr(&other, &times, 2, &r, &p).unwrap_err());
    assert!(e.contains("frame 2") && e.contains("8x8"), "{e}");

    let e = msg(temporal_hdr(&seq[..2], &times[..2], 3, &r, &p).unwrap_err());
    assert!(e.contains("2 frames") && e.contains("3 exposures"), "{e}");
    assert!(temporal_hdr(&seq, &times, 1, &r, &p).is_err(), "cycle of 1");
    assert!(
        temporal_hdr(&seq, &times[..3], 2, &r, &p).is_err(),
        "3 times"
    );
    assert!(temporal_hdr(&[], &[], 2, &r, &p).is_err(), "no frames");
    let bad = TemporalParams {
        motion: MotionParams {
            block: 0,
            ..MotionParams::default()
        },
        ..p.clone()
    };
    assert!(temporal_hdr(&seq, &times, 2, &r, &bad).is_err());

    // The stream refuses a frame without losing its state.
    let mut s = TemporalStream::new(&cycle, &r, &p).unwrap();
    s.push(seq[0].clone(), 0.02).unwrap();
    let e = msg(s.push(seq[1].clone(), 0.02).unwrap_err());
    assert!(e.contains("frame 1"), "{e}");
    assert!(s.push(other[2].clone(), 0.005).is_err(), "another size");
    assert_eq!(s.pushed(), 1);
    s.push(seq[1].clone(), 0.005).unwrap();
    assert!(s.pop().is_some());
    assert_eq!(s.finish().unwrap().len(), 1);
    let mut short = TemporalStream::new(&[0.01, 0.02, 0.04], &r, &p).unwrap();
    short.push(seq[0].clone(), 0.01).unwrap();
    let e = msg(short.finish().unwrap_err());
    assert!(e.contains("1 frame for"), "{e}");
    assert!(TemporalStream::new(&[0.01], &r, &p).is_err());
    assert!(TemporalStream::new(&[0.01, f64::NAN], &r, &p).is_err());
}
