//! Homography alignment end to end: brackets from the virtual camera whose frames saw the scene
//! through known homographies (rotation up to 3°, scale up to 3 %, a perspective term, shifts up
//! to 60 px), with exposures 1 or 2 stops apart.
//!
//! Camera motion is simulated by rendering a larger canvas of radiance and sampling every frame
//! from it through its own map `G_i` (frame pixel → canvas pixel, bilinear on radiance) before
//! the camera exposes it; the reference frame's map is a plain translation by the margin. The
//! homography that aligns frame i (reference pixel → frame pixel) is then `G_i⁻¹ G_ref`.

use hdrkit_align::{
    align, align_homography, apply_homographies, apply_shifts, estimate_homographies,
    estimate_shifts, AlignError, Homography, HomographyParams, MtbParams,
};
use hdrkit_core::{no_progress, CodeImage, ExposureStack, Frame, Radiance, Response};
use hdrkit_merge::{merge_debevec, MergeParams};
use hdrkit_simulate::{auto_times, Bracketing, Camera, Scene};

const W: usize = 320;
const H: usize = 240;
/// Canvas margin around the reference view: room for 60 px shifts plus 3° and 3 % at the corners.
const MARGIN: usize = 90;

/// A frame's motion: rotation (degrees), scale, perspective (per pixel, about the frame's
/// centre) and translation (pixels), all applied about the frame's centre.
#[derive(Clone, Copy, Debug)]
struct Motion {
    degrees: f64,
    scale: f64,
    perspective: (f64, f64),
    shift: (f64, f64),
}

const STILL: Motion = Motion {
    degrees: 0.0,
    scale: 1.0,
    perspective: (0.0, 0.0),
    shift: (0.0, 0.0),
};

fn mat(h: [[f64; 3]; 3]) -> Homography {
    Homography(h)
}

impl Motion {
    /// Frame pixel → canvas pixel.
    fn canvas_map(&self) -> Homography {
        let (cx, cy) = ((W as f64 - 1.0) / 2.0, (H as f64 - 1.0) / 2.0);
        let (s, c) = self.degrees.to_radians().sin_cos();
        let k = self.scale;
        let (px, py) = self.perspective;
        let centred = mat([[1.0, 0.0, -cx], [0.0, 1.0, -cy], [0.0, 0.0, 1.0]]);
        let a = mat([[k * c, -k * s, 0.0], [k * s, k * c, 0.0], [px, py, 1.0]]);
        let back = mat([
            [1.0, 0.0, cx + MARGIN as f64 + self.shift.0],
            [0.0, 1.0, cy + MARGIN as f64 + self.shift.1],
            [0.0, 0.0, 1.0],
        ]);
        back.compose(&a).compose(&centred)
    }

    /// The true reference → frame homography.
    fn truth(&self) -> Homography {
        self.canvas_map()
            .inverse()
            .unwrap()
            .compose(&STILL.canvas_map())
    }
}

/// The `W × H` radiance a frame moved by `m` sees of `canvas` (bilinear).
fn view(canvas: &Radiance, m: &Motion) -> Radiance {
    let g = m.canvas_map();
    let (cw, ch) = (canvas.width(), canvas.height());
    let c = canvas.channels();
    let mut data = Vec::with_capacity(W * H * c);
    for y in 0..H {
        for x in 0..W {
            let (u, v) = g.map(x as f64, y as f64).unwrap();
            assert!(u >= 0.0 && v >= 0.0 && u < (cw - 1) as f64 && v < (ch - 1) as f64);
            let (x0, y0) = (u as usize, v as usize);
            let (fx, fy) = ((u - x0 as f64) as f32, (v - y0 as f64) as f32);
            let p = |xx: usize, yy: usize| canvas.pixel(xx, yy);
            let (a, b, cc, d) = (p(x0, y0), p(x0 + 1, y0), p(x0, y0 + 1), p(x0 + 1, y0 + 1));
            for k in 0..c {
                let top = a[k] + fx * (b[k] - a[k]);
                let bot = cc[k] + fx * (d[k] - cc[k]);
                data.push(top + fy * (bot - top));
            }
        }
    }
    Radiance::from_vec(W, H, c, data).unwrap()
}

/// A bracket of `motions.len()` frames `stops` apart around the scene's middle exposure.
struct Bracket {
    /// The moved frames.
    stack: ExposureStack,
    /// The same exposures without motion (every frame as the reference sees the scene).
    still: ExposureStack,
    truths: Vec<Homography>,
    response: Response,
}

fn bracket(scene: Scene, camera: &Camera, motions: &[Motion], stops: f64) -> Bracket {
    let canvas = scene
        .render(W + 2 * MARGIN, H + 2 * MARGIN, camera_channels(camera))
        .unwrap();
    let reference_view = view(&canvas, &STILL);
    let mid = auto_times(&reference_view, 7, camera, &Bracketing::default()).unwrap()[3];
    let n = motions.len();
    let times: Vec<f64> = (0..n)
        .map(|i| mid * (stops * (i as f64 - (n / 2) as f64)).exp2())
        .collect();
    let frames = |moved: bool| {
        let f = motions
            .iter()
            .zip(&times)
            .enumerate()
            .map(|(i, (m, &t))| {
                let r = view(&canvas, if moved { m } else { &STILL });
                Frame {
                    image: camera.expose(&r, t, i as u64).unwrap(),
                    time: t,
                    name: format!("frame{i}"),
                }
            })
            .collect();
        ExposureStack::new(f).unwrap()
    };
    Bracket {
        stack: frames(true),
        still: frames(false),
        truths: motions.iter().map(Motion::truth).collect(),
        response: camera.inverse_response(camera_channels(camera)).unwrap(),
    }
}

fn camera_channels(camera: &Camera) -> usize {
    // 12-bit cameras of these tests are grey.
    if camera.bits > 8 {
        1
    } else {
        3
    }
}

/// Five motions, the middle one still: every kind of motion at its largest.
fn five_motions() -> Vec<Motion> {
    vec![
        Motion {
            degrees: 2.0,
            scale: 1.02,
            perspective: (8e-5, -5e-5),
            shift: (45.0, -30.0),
        },
        Motion {
            degrees: -3.0,
            scale: 0.97,
            perspective: (-6e-5, 1e-4),
            shift: (-60.0, 20.0),
        },
        STILL,
        Motion {
            degrees: 1.5,
            scale: 1.03,
            perspective: (1e-4, 6e-5),
            shift: (25.0, 55.0),
        },
        Motion {
            degrees: -2.5,
            scale: 0.98,
            perspective: (-1e-4, -8e-5),
            shift: (-30.0, -50.0),
        },
    ]
}

fn three_motions() -> Vec<Motion> {
    vec![
        Motion {
            degrees: -3.0,
            scale: 1.03,
            perspective: (1e-4, -1e-4),
            shift: (-58.0, 31.0),
        },
        STILL,
        Motion {
            degrees: 2.5,
            scale: 0.97,
            perspective: (-8e-5, 6e-5),
            shift: (60.0, -42.0),
        },
    ]
}

/// RMS distance between where the estimated and the true homography put a 9 × 7 grid over the
/// rectangle `(x0, y0, w, h)` of the reference frame.
fn grid_rms(
    est: &Homography,
    truth: &Homography,
    (x0, y0, w, h): (usize, usize, usize, usize),
) -> f64 {
    let mut sum = 0.0;
    let mut n = 0;
    for j in 0..7 {
        for i in 0..9 {
            let x = x0 as f64 + (w - 1) as f64 * i as f64 / 8.0;
            let y = y0 as f64 + (h - 1) as f64 * j as f64 / 6.0;
            let (a, b) = est.map(x, y).unwrap();
            let (c, d) = truth.map(x, y).unwrap();
            sum += (a - c).powi(2) + (b - d).powi(2);
            n += 1;
        }
    }
    (sum / n as f64).sqrt()
}

/// Aligns the bracket, checks every frame converged and every homography is within `limit` px
/// RMS of the truth over the common area; returns the RMS per frame.
fn check_recovered(b: &Bracket, what: &str, limit: f64) -> Vec<f64> {
    let t = std::time::Instant::now();
    let params = HomographyParams {
        require_convergence: false,
        ..HomographyParams::default()
    };
    let aligned = align_homography(&b.stack, &params).unwrap();
    let ms = t.elapsed().as_secs_f64() * 1e3;
    assert_eq!(aligned.reference, b.stack.len() / 2);
    let (x0, y0) = aligned.origin;
    let area = (x0, y0, aligned.stack.width(), aligned.stack.height());
    let rms: Vec<f64> = aligned
        .homographies
        .iter()
        .zip(&b.truths)
        .map(|(e, t)| grid_rms(e, t, area))
        .collect();
    for (i, r) in aligned.reports.iter().enumerate() {
        eprintln!(
            "{what}: frame {i}: rms {:.3} px, correlation {:.4}, {} iterations ({} at full size), \
             {} px, MTB start {:?} {:?}",
            rms[i],
            r.correlation,
            r.iterations,
            r.final_iterations,
            r.pixels,
            r.initial_shift,
            r.failure
        );
    }
    for (i, r) in aligned.reports.iter().enumerate() {
        assert!(r.converged, "{what}: frame {i}: {:?}", r.failure);
    }
    eprintln!(
        "{what}: common area {}x{} at {:?}; {ms:.0} ms for {} frames",
        area.2,
        area.3,
        aligned.origin,
        b.stack.len()
    );
    for (i, r) in rms.iter().enumerate() {
        assert!(
            *r < limit,
            "{what}: frame {i}: {r:.3} px RMS from the truth"
        );
    }
    rms
}

#[test]
fn window_five_frames_one_stop_apart() {
    let b = bracket(Scene::Window, &Camera::default(), &five_motions(), 1.0);
    check_recovered(&b, "window, 5 frames 1 stop apart", 0.5);
}

#[test]
fn window_three_frames_two_stops_apart() {
    let b = bracket(Scene::Window, &Camera::default(), &three_motions(), 2.0);
    check_recovered(&b, "window, 3 frames 2 stops apart", 0.5);
}

#[test]
fn chart_five_frames_one_stop_apart() {
    let b = bracket(Scene::Chart, &Camera::default(), &five_motions(), 1.0);
    check_recovered(&b, "chart, 5 frames 1 stop apart", 0.5);
}

#[test]
fn twelve_bit_grey_frames_two_stops_apart() {
    let camera = Camera {
        bits: 12,
        ..Camera::default()
    };
    let b = bracket(Scene::Window, &camera, &three_motions(), 2.0);
    assert_eq!(b.stack.bits(), 12);
    check_recovered(&b, "window, 12-bit grey, 3 frames 2 stops apart", 0.5);
}

/// A map and where it sits: its stack (to know which samples were measured) and the top-left
/// corner in reference coordinates.
struct Placed<'a> {
    map: &'a Radiance,
    stack: &'a ExposureStack,
    origin: (usize, usize),
}

impl Placed<'_> {
    /// Whether channel `c` at reference pixel (x, y) has a well-exposed sample (code within
    /// the middle 7/8 of the range) in some frame: where the merge measured rather than filled
    /// in or guessed from a code or two above black (a factor 2 apart).
    fn measured(&self, x: usize, y: usize, c: usize) -> bool {
        let (w, top) = (self.stack.width(), (self.stack.levels() - 1) as u16);
        let p = (y - self.origin.1) * w + x - self.origin.0;
        self.stack.frames().iter().any(|f| {
            let z = f.image.code(p, c);
            z >= top / 16 && z <= top - top / 16
        })
    }

    fn value(&self, x: usize, y: usize, c: usize) -> f64 {
        f64::from(self.map.pixel(x - self.origin.0, y - self.origin.1)[c])
    }
}

/// `|log2(a/b)|` of every channel over the reference-frame rectangle `rect`, where both merges
/// measured it.
fn log_errors(a: &Placed, b: &Placed, rect: (usize, usize, usize, usize)) -> Vec<f64> {
    let (x0, y0, w, h) = rect;
    let mut out = Vec::with_capacity(w * h * 3);
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            for c in 0..a.map.channels() {
                if a.measured(x, y, c) && b.measured(x, y, c) {
                    out.push((a.value(x, y, c) / b.value(x, y, c)).log2().abs());
                }
            }
        }
    }
    out
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p / 100.0).round() as usize]
}

fn merged(stack: &ExposureStack, response: &Response) -> Radiance {
    merge_debevec(stack, response, &MergeParams::default(), &no_progress)
        .unwrap()
        .0
}

#[test]
fn merge_of_the_aligned_stack_has_no_ghost() {
    let b = bracket(Scene::Window, &Camera::default(), &five_motions(), 1.0);
    let homography = align_homography(&b.stack, &HomographyParams::default()).unwrap();
    let mtb = align(&b.stack, &MtbParams::default()).unwrap();
    // The moved frames resampled through the true homographies (the same interpolation, no
    // registration error), and the frames as the reference saw them (no motion at all).
    let (ideal, _) = apply_homographies(&b.stack, &b.truths, false).unwrap();
    let ideal_map = merged(&ideal, &b.response);
    let still_map = merged(&b.still, &b.response);
    let hom_map = merged(&homography.stack, &b.response);
    let mtb_map = merged(&mtb.stack, &b.response);
    // The rectangle both crops share, in reference coordinates.
    let (ho, mo) = (homography.origin, mtb.origin);
    let x0 = ho.0.max(mo.0);
    let y0 = ho.1.max(mo.1);
    let x1 = (ho.0 + homography.stack.width()).min(mo.0 + mtb.stack.width());
    let y1 = (ho.1 + homography.stack.height()).min(mo.1 + mtb.stack.height());
    assert!(
        x1 > x0 + 100 && y1 > y0 + 60,
        "common area {x0}..{x1} x {y0}..{y1}"
    );
    let rect = (x0, y0, x1 - x0, y1 - y0);
    let place = |map, stack, origin| Placed { map, stack, origin };
    let ideal = place(&ideal_map, &ideal, (0, 0));
    let still = place(&still_map, &b.still, (0, 0));
    let hom = place(&hom_map, &homography.stack, ho);
    let trans = place(&mtb_map, &mtb.stack, mo);
    // Median, 99th percentile, mean, and the share of samples off by more than a quarter stop.
    let stats = |a: &Placed, t: &Placed| {
        let v = log_errors(a, t, rect);
        let n = v.len() as f64;
        let over = v.iter().filter(|&&e| e > 0.25).count() as f64 / n;
        let mean = v.iter().sum::<f64>() / n;
        (percentile(v.clone(), 50.0), percentile(v, 99.0), mean, over)
    };
    let show = |(a, b, c, d): (f64, f64, f64, f64)| {
        format!("{a:.4} / {b:.3} / {c:.4} / {:.2} %", 100.0 * d)
    };
    let (hom_ideal, mtb_ideal) = (stats(&hom, &ideal), stats(&trans, &ideal));
    eprintln!(
        "|log2 ratio| over {}x{} (samples well exposed in some frame of both stacks), median / \
         p99 / mean / share over 0.25:\n  against the truth-warped stack's merge: homography {}; \
         MTB translation only (shifts {:?}) {}\n  against the motionless frames' merge (the \
         simulation's own resampling included): homography {}; MTB {}; the truth-warped stack {}",
        rect.2,
        rect.3,
        show(hom_ideal),
        mtb.shifts,
        show(mtb_ideal),
        show(stats(&hom, &still)),
        show(stats(&trans, &still)),
        show(stats(&ideal, &still)),
    );
    let ((_, h99, hmean, hover), (_, t99, tmean, tover)) = (hom_ideal, mtb_ideal);
    assert!(
        h99 < 1.0 && hmean < 0.05,
        "homography p99 {h99}, mean {hmean}"
    );
    assert!(h99 < 0.2 * t99, "homography p99 {h99} vs MTB {t99}");
    assert!(
        hmean < 0.2 * tmean,
        "homography mean {hmean} vs MTB {tmean}"
    );
    assert!(
        hover < 0.2 * tover,
        "over a quarter stop: homography {hover} vs MTB {tover}"
    );
}

#[test]
fn translation_only_brackets_still_align_exactly_with_mtb() {
    // Integer shifts only: MTB is exact and unchanged, and the homography found is the same
    // translation to a small fraction of a pixel.
    let motions: Vec<Motion> = [
        (12.0, -7.0),
        (-31.0, 20.0),
        (0.0, 0.0),
        (25.0, 31.0),
        (-3.0, -30.0),
    ]
    .iter()
    .map(|&shift| Motion { shift, ..STILL })
    .collect();
    let b = bracket(Scene::Window, &Camera::default(), &motions, 1.0);
    let shifts = estimate_shifts(&b.stack, &MtbParams::default()).unwrap();
    let want: Vec<(i32, i32)> = motions
        .iter()
        .map(|m| (m.shift.0 as i32, m.shift.1 as i32))
        .collect();
    assert_eq!(shifts, want);
    let (homs, reports) = estimate_homographies(&b.stack, &HomographyParams::default()).unwrap();
    for (i, (hm, r)) in homs.iter().zip(&reports).enumerate() {
        assert!(r.converged, "frame {i}: {:?}", r.failure);
        assert_eq!(r.initial_shift, want[i]);
        let rms = grid_rms(hm, &b.truths[i], (60, 60, 200, 120));
        eprintln!("translation only: frame {i}: rms {rms:.4} px");
        assert!(rms < 0.1, "frame {i}: {rms}");
    }
}

#[test]
fn whole_pixel_shifts_warp_exactly_as_mtb_shifts_them() {
    let b = bracket(Scene::Window, &Camera::default(), &three_motions(), 2.0);
    let shifts = [(12, -7), (0, 0), (-31, 20)];
    for crop in [false, true] {
        let want = apply_shifts(&b.stack, &shifts, crop).unwrap();
        // Exact shifts, and (uncropped: the crop loses the edge column) shifts a hair off: the
        // bilinear path, its smallest taps left out.
        let hairs: &[f64] = if crop { &[0.0] } else { &[0.0, 1e-4] };
        for &eps in hairs {
            let homs: Vec<Homography> = shifts
                .iter()
                .map(|&(dx, dy)| {
                    let mut h = Homography::translation(-f64::from(dx), -f64::from(dy));
                    h.0[0][1] = eps / W as f64;
                    h
                })
                .collect();
            let (got, origin) = apply_homographies(&b.stack, &homs, crop).unwrap();
            if eps == 0.0 {
                assert_eq!(origin, if crop { (12, 20) } else { (0, 0) });
            }
            for (g, w) in got.frames().iter().zip(want.frames()) {
                if eps == 0.0 {
                    assert_eq!(g.image, w.image, "crop {crop}");
                    continue;
                }
                // A hair off, the column at the frame's edge may fall just outside it (black);
                // nothing else differs.
                assert_eq!(
                    (g.image.width(), g.image.height()),
                    (w.image.width(), w.image.height())
                );
                let n = g.image.pixel_count() * 3;
                let differ: Vec<usize> = (0..n)
                    .filter(|&k| g.image.code(k / 3, k % 3) != w.image.code(k / 3, k % 3))
                    .collect();
                assert!(
                    differ.len() <= 3 * H
                        && differ.iter().all(|&k| g.image.code(k / 3, k % 3) == 0),
                    "crop {crop}: {} samples differ",
                    differ.len()
                );
            }
        }
    }
}

#[test]
fn without_cropping_the_size_is_kept_and_the_outside_is_black() {
    let b = bracket(Scene::Window, &Camera::default(), &three_motions(), 2.0);
    let params = HomographyParams {
        crop: false,
        ..HomographyParams::default()
    };
    let a = align_homography(&b.stack, &params).unwrap();
    assert_eq!((a.stack.width(), a.stack.height()), (W, H));
    assert_eq!(a.origin, (0, 0));
    // The reference is copied exactly.
    assert_eq!(a.stack.frames()[1].image, b.stack.frames()[1].image);
    // Frame 2 moved by (60, −42): the reference's top-left corner is outside it.
    let f2 = &a.stack.frames()[2].image;
    assert!((0..3).all(|c| f2.code(0, c) == 0));
    // With cropping, no pixel is the fill.
    let cropped = align_homography(&b.stack, &HomographyParams::default()).unwrap();
    let (ox, oy) = cropped.origin;
    let (cw, chh) = (cropped.stack.width(), cropped.stack.height());
    for (f, full) in cropped.stack.frames().iter().zip(a.stack.frames()) {
        // The crop is the same warp, cut.
        for (y, x) in [(0, 0), (chh - 1, cw - 1), (chh / 2, cw / 3)] {
            for c in 0..3 {
                assert_eq!(
                    f.image.code(y * cw + x, c),
                    full.image.code((y + oy) * W + x + ox, c)
                );
            }
        }
    }
    assert_eq!(cropped.stack.frames()[0].time, b.stack.frames()[0].time);
}

fn flat_stack(size: (usize, usize), codes: [u8; 3]) -> ExposureStack {
    let (w, h) = size;
    let frames = codes
        .iter()
        .enumerate()
        .map(|(i, &z)| Frame {
            image: CodeImage::from_u8(w, h, 3, vec![z; w * h * 3]).unwrap(),
            time: (1 << (2 * i)) as f64,
            name: format!("flat{i}.png"),
        })
        .collect();
    ExposureStack::new(frames).unwrap()
}

#[test]
fn featureless_frames_do_not_converge() {
    let stack = flat_stack((W, H), [30, 90, 200]);
    let e = align_homography(&stack, &HomographyParams::default()).unwrap_err();
    assert!(matches!(e, AlignError::NotConverged { .. }), "{e:?}");
    let msg = e.to_string();
    eprintln!("flat frames: {msg}");
    assert!(
        msg.contains("flat0.png") && msg.contains("did not converge"),
        "{msg}"
    );
    // Asked to go on, it reports the same and warps by the MTB start (no motion).
    let params = HomographyParams {
        require_convergence: false,
        ..HomographyParams::default()
    };
    let a = align_homography(&stack, &params).unwrap();
    assert!(!a.reports[0].converged && !a.reports[2].converged);
    assert!(a.reports[1].converged); // the reference
    assert_eq!(a.homographies[0], Homography::IDENTITY);
    assert_eq!(a.stack.frames()[0].image, stack.frames()[0].image);
    // A frame black everywhere shares no exposed grey level with any other.
    let dark = flat_stack((W, H), [0, 90, 200]);
    let e = align_homography(&dark, &HomographyParams::default()).unwrap_err();
    eprintln!("black frame: {e}");
    assert!(
        e.to_string().contains("no grey level is exposed in both"),
        "{e}"
    );
}

#[test]
fn frames_of_different_scenes_do_not_converge() {
    let camera = Camera::default();
    let window = bracket(Scene::Window, &camera, &[STILL, STILL, STILL], 1.0);
    let chart = bracket(Scene::Chart, &camera, &[STILL, STILL, STILL], 1.0);
    let mut frames = window.stack.frames().to_vec();
    frames[0] = chart.stack.frames()[0].clone();
    let stack = ExposureStack::new(frames).unwrap();
    let params = HomographyParams {
        require_convergence: false,
        ..HomographyParams::default()
    };
    let (_, reports) = estimate_homographies(&stack, &params).unwrap();
    eprintln!("different scenes: {:?}", reports[0]);
    assert!(!reports[0].converged, "{:?}", reports[0]);
    assert!(reports[2].converged, "{:?}", reports[2]);
    let e = align_homography(&stack, &HomographyParams::default()).unwrap_err();
    assert!(e.to_string().contains("frame0"), "{e}");
}

#[test]
fn bad_input_gives_clear_errors() {
    let stack = flat_stack((100, 200), [30, 90, 200]);
    // Too small for the MTB start's 63 px: MTB's own error.
    let e = align_homography(&stack, &HomographyParams::default()).unwrap_err();
    assert!(matches!(e, AlignError::TooSmall { .. }), "{e:?}");
    for (p, needle) in [
        (
            HomographyParams {
                levels: 9,
                ..Default::default()
            },
            "levels 9",
        ),
        (
            HomographyParams {
                epsilon: -1.0,
                ..Default::default()
            },
            "epsilon",
        ),
        (
            HomographyParams {
                min_correlation: 2.0,
                ..Default::default()
            },
            "min_correlation",
        ),
    ] {
        let e = align_homography(&stack, &p).unwrap_err();
        assert!(e.to_string().contains(needle), "{e}");
    }
    assert!(apply_homographies(&stack, &[Homography::IDENTITY], true).is_err());
    let away = [
        Homography::IDENTITY,
        Homography::translation(150.0, 0.0),
        Homography::IDENTITY,
    ];
    let e = apply_homographies(&stack, &away, true).unwrap_err();
    assert!(e.to_string().contains("no region"), "{e}");
}

#[test]
fn timing() {
    // Speed note (not a limit): one 320 x 240 pair, and (HDRKIT_ALIGN_BIG=1) a 2000 x 1500 pair.
    let b = bracket(
        Scene::Window,
        &Camera::default(),
        &three_motions()[..2],
        2.0,
    );
    let params = HomographyParams::default();
    let _ = estimate_homographies(&b.stack, &params).unwrap();
    let runs = 5;
    let t = std::time::Instant::now();
    for _ in 0..runs {
        std::hint::black_box(align_homography(&b.stack, &params).unwrap());
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / runs as f64;
    eprintln!(
        "homography alignment of a 320x240 pair: {ms:.1} ms ({} threads)",
        rayon::current_num_threads()
    );
    if std::env::var_os("HDRKIT_ALIGN_BIG").is_none() {
        return;
    }
    let camera = Camera::default();
    let (bw, bh) = (2000, 1500);
    let canvas = Scene::Window.render(bw + 200, bh + 200, 3).unwrap();
    let cut = |r: &Radiance, g: Homography| {
        let mut data = Vec::with_capacity(bw * bh * 3);
        for y in 0..bh {
            for x in 0..bw {
                let (u, v) = g.map(x as f64, y as f64).unwrap();
                data.extend_from_slice(r.pixel(u.round() as usize, v.round() as usize));
            }
        }
        Radiance::from_vec(bw, bh, 3, data).unwrap()
    };
    let (s, c) = 2f64.to_radians().sin_cos();
    let (cx, cy) = (bw as f64 / 2.0, bh as f64 / 2.0);
    let rot = Homography([
        [
            1.01 * c,
            -1.01 * s,
            cx + 100.0 - 1.01 * (c * cx - s * cy) + 40.0,
        ],
        [
            1.01 * s,
            1.01 * c,
            cy + 100.0 - 1.01 * (s * cx + c * cy) - 30.0,
        ],
        [0.0, 0.0, 1.0],
    ]);
    let mid = auto_times(&canvas, 7, &camera, &Bracketing::default()).unwrap()[3];
    let frames = [Homography::translation(100.0, 100.0), rot]
        .iter()
        .enumerate()
        .map(|(i, g)| Frame {
            image: camera
                .expose(&cut(&canvas, *g), mid * 4f64.powi(i as i32), i as u64)
                .unwrap(),
            time: mid * 4f64.powi(i as i32),
            name: format!("big{i}"),
        })
        .collect();
    let stack = ExposureStack::new(frames).unwrap();
    let t = std::time::Instant::now();
    let a = align_homography(&stack, &params).unwrap();
    eprintln!(
        "homography alignment of a 2000x1500 pair: {:.0} ms; {:?}",
        t.elapsed().as_secs_f64() * 1e3,
        a.reports[0]
    );
}
