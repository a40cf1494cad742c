//! The layered stereo scene: view consistency through the disparity map, occlusion, motion,
//! the demo scene's dynamic range, and stereo capture whose truth re-renders at frame times.

use std::path::PathBuf;
use std::sync::Arc;

use hdrkit_core::{CodeImage, Radiance};
use hdrkit_simulate::{Camera, Curve};
use hdrkit_video::{
    capture, CaptureConfig, Layer, LayeredScene, Shape, SyncMode, Timing, VideoError, View,
    ViewTruth, VirtualCamera,
};

/// The seed's exposure times: 6.71 ms and 4·6.71 ms.
const SHORT: f64 = 6.71e-3;
const LONG: f64 = 4.0 * 6.71e-3;

/// Real radiance maps from `../shared/data` (memorial, OpenCV's tone-mapping image, the colour
/// HDRI blend), or an empty list with a message when the data is absent.
fn real_textures() -> Vec<Radiance> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let files = [
        "debevec_memorial/memorial.hdr",
        "opencv_hdr_testdata/tonemap/image.hdr",
        "colour_hdri_tests_datasets/colour_hdri/recovery/IMG_2601_Blend.exr",
    ];
    let mut out = Vec::new();
    for f in files {
        let p = root.join(f);
        if !p.exists() {
            eprintln!("skipping real texture {}: not found", p.display());
            continue;
        }
        match hdrkit_io::read_radiance(&p) {
            Ok(t) => out.push(t),
            Err(e) => eprintln!("skipping real texture {}: {e}", p.display()),
        }
    }
    if out.is_empty() {
        eprintln!("no real textures under {}: procedural ones", root.display());
    }
    out
}

fn at<T: Copy>(img: &hdrkit_core::Image<T>, x: usize, y: usize) -> T {
    img.pixel(x, y)[0]
}

/// Counts of (left pixels whose right-view match shows the same layer with equal radiance,
/// left pixels whose match shows another layer).
fn cross_check(l: &ViewTruth, r: &ViewTruth) -> (usize, usize, f32) {
    let (w, h) = (l.radiance.width(), l.radiance.height());
    let (mut same, mut occluded, mut worst) = (0, 0, 0f32);
    for y in 0..h {
        for x in 0..w {
            let d = at(&l.disparity, x, y);
            assert_eq!(d, d.round(), "the demo's disparities are whole pixels");
            let xr = x as i64 - d as i64;
            if xr < 0 {
                continue;
            }
            let xr = xr as usize;
            if at(&r.layer, xr, y) == at(&l.layer, x, y) {
                assert_eq!(at(&r.disparity, xr, y), d);
                for (a, b) in l.radiance.pixel(x, y).iter().zip(r.radiance.pixel(xr, y)) {
                    worst = worst.max((a - b).abs() / a.abs().max(1e-6));
                }
                same += 1;
            } else {
                occluded += 1;
            }
        }
    }
    (same, occluded, worst)
}

#[test]
fn still_views_agree_through_the_disparity_map() {
    for textures in [Vec::new(), real_textures()] {
        let scene = LayeredScene::demo(640, 480, &textures).unwrap();
        for t in [0.0, 0.1] {
            let l = scene.render(View::Left, t).unwrap();
            let r = scene.render(View::Right, t).unwrap();
            let (same, occluded, worst) = cross_check(&l, &r);
            assert!(worst < 1e-5, "radiance differs by {worst} (relative)");
            assert!(same > 640 * 480 * 9 / 10, "{same} matched pixels");
            assert!(occluded > 0);
            // And from the right view: x + d in the left view.
            let mut back = 0;
            for y in 0..480 {
                for x in 0..640 {
                    let xl = x + at(&r.disparity, x, y) as usize;
                    if xl < 640 && at(&l.layer, xl, y) == at(&r.layer, x, y) {
                        assert_eq!(l.radiance.pixel(xl, y), r.radiance.pixel(x, y));
                        back += 1;
                    }
                }
            }
            assert!(back > 640 * 480 * 9 / 10);
        }
    }
}

#[test]
fn occlusion_gives_pixels_seen_in_one_view_only() {
    let grey = |v: f32| Arc::new(Radiance::from_vec(1, 1, 1, vec![v]).unwrap());
    let mut scene = LayeredScene::new(100, 20, 1, Layer::new(Shape::Full, 2.0, grey(1.0))).unwrap();
    let near = scene
        .add_layer(Layer::new(
            Shape::Rect {
                x: 40.0,
                y: 0.0,
                width: 20.0,
                height: 20.0,
            },
            10.0,
            grey(5.0),
        ))
        .unwrap();
    let l = scene.render(View::Left, 0.0).unwrap();
    let r = scene.render(View::Right, 0.0).unwrap();
    // Left view: the box covers columns 40..60; right view: 30..50.
    assert_eq!(at(&l.layer, 40, 5), near);
    assert_eq!(at(&l.layer, 39, 5), 0);
    assert_eq!(at(&r.layer, 30, 5), near);
    assert_eq!(at(&r.layer, 50, 5), 0);
    assert_eq!(at(&r.radiance, 30, 5), 5.0);
    // Left background columns 32..40 (d = 2) map to right columns 30..38, which show the box.
    let (same, occluded, _) = cross_check(&l, &r);
    assert_eq!(
        occluded,
        8 * 20,
        "left columns 32..40 are hidden in the right view"
    );
    assert_eq!(same + occluded, (100 - 2) * 20);
    // The right view's columns 50..58 show background that the left view's box hides.
    for x in 50..58 {
        let xl = x + at(&r.disparity, x, 5) as usize;
        assert_eq!(at(&l.layer, xl, 5), near, "right column {x}");
    }
    assert_eq!(at(&r.layer, 58, 5), 0);
    assert_eq!(at(&l.layer, 60, 5), 0);
}

#[test]
fn moving_mask_moves_by_velocity_times_dt() {
    let scene = LayeredScene::demo(1024, 768, &[]).unwrap();
    let moving: Vec<&Layer> = scene.layers().iter().filter(|l| l.is_moving()).collect();
    assert_eq!(moving.len(), 1);
    let v = moving[0].velocity;
    assert_eq!(v, [300.0, 0.0]);
    let dt = 0.05; // 15 px
    for view in [View::Left, View::Right] {
        let a = scene.render(view, 0.02).unwrap();
        let b = scene.render(view, 0.02 + dt).unwrap();
        let shift = (v[0] * dt).round() as usize;
        let (mut n, mut bad) = (0, 0);
        for y in 0..768 {
            for x in 0..1024 - shift {
                let ma = *a.moving.pixel(x, y).first().unwrap();
                let mb = *b.moving.pixel(x + shift, y).first().unwrap();
                n += ma as usize;
                bad += (ma != mb) as usize;
            }
        }
        assert!(n > 1000, "{n} moving pixels");
        assert_eq!(bad, 0, "{view:?}: mask not shifted by {shift} px");
        // The radiance moves with it.
        for y in 0..768 {
            for x in 0..1024 - shift {
                if a.moving.pixel(x, y)[0] {
                    assert_eq!(a.radiance.pixel(x, y), b.radiance.pixel(x + shift, y));
                }
            }
        }
    }
    // Wrapping: after (width + diameter) / v seconds the disc is back.
    let period = (1024.0 + 2.0 * 0.09 * 768.0) / 300.0;
    let a = scene.render(View::Left, 0.0).unwrap();
    let b = scene.render(View::Left, period).unwrap();
    let diff = a
        .moving
        .data()
        .iter()
        .zip(b.moving.data())
        .filter(|(p, q)| p != q)
        .count();
    assert!(diff < 20, "{diff} pixels differ after one wrap period");
}

fn fraction(codes: &CodeImage, value: u16) -> f64 {
    let c = codes.channels();
    let n = (0..codes.pixel_count())
        .filter(|&p| (0..c).all(|k| codes.code(p, k) == value))
        .count();
    n as f64 / codes.pixel_count() as f64
}

#[test]
fn demo_scene_needs_hdr() {
    for (name, textures) in [("procedural", Vec::new()), ("real", real_textures())] {
        if name == "real" && textures.is_empty() {
            continue;
        }
        let scene = LayeredScene::demo(1024, 768, &textures).unwrap();
        let lamp = scene.layers()[1].clone();
        let mut cam = Camera::noiseless(Curve::Srgb, 8);
        for noisy in [false, true] {
            if noisy {
                cam = Camera::default();
            }
            for view in [View::Left, View::Right] {
                let truth = scene.render(view, 0.0).unwrap();
                let long = cam.expose(&truth.radiance, LONG, 0).unwrap();
                let short = cam.expose(&truth.radiance, SHORT, 0).unwrap();
                let white = fraction(&long, 255);
                let black = fraction(&short, 0);
                eprintln!(
                    "demo {name} {view:?} noisy={noisy}: long {LONG} s clips {:.1}% white \
                     (short {:.1}%), short {SHORT} s clips {:.1}% black (long {:.1}%)",
                    100.0 * white,
                    100.0 * fraction(&short, 255),
                    100.0 * black,
                    100.0 * fraction(&long, 0)
                );
                if noisy {
                    // Read noise lifts part of the dark region above code 0 (reported only).
                    continue;
                }
                assert!(white >= 0.03, "{name}: long exposure clips {white} white");
                assert!(black >= 0.03, "{name}: short exposure clips {black} black");
                // The lamp clips in the long exposure and is kept in the short one.
                let lamp_px: Vec<usize> = (0..1024 * 768)
                    .filter(|&p| truth.layer.data()[p] == 1)
                    .collect();
                assert!(lamp_px.len() > 1024 * 768 / 30);
                assert!(lamp_px.iter().all(|&p| long.code(p, 1) == 255));
                assert!(lamp_px.iter().all(|&p| short.code(p, 1) < 250));
            }
        }
        assert!(lamp.gain > 0.0);
    }
}

#[test]
fn disparities_stay_in_the_search_range() {
    for w in [640, 800, 1024] {
        let scene = LayeredScene::demo(w, w * 3 / 4, &[]).unwrap();
        let d: Vec<f64> = scene.layers().iter().map(|l| l.disparity).collect();
        assert!(scene.max_disparity() <= 50.0, "{w}: {d:?}");
        assert!(d.iter().all(|&v| v >= 1.0 && v == v.round()), "{w}: {d:?}");
        let mut sorted = d.clone();
        sorted.dedup();
        assert_eq!(sorted.len(), d.len(), "{w}: distinct depths {d:?}");
        eprintln!("demo {w} px: disparities {d:?}");
    }
    let d: Vec<f64> = LayeredScene::demo(1024, 768, &[])
        .unwrap()
        .layers()
        .iter()
        .map(|l| l.disparity)
        .collect();
    assert_eq!(d, vec![2.0, 6.0, 10.0, 14.0, 20.0, 26.0, 36.0]);
}

#[test]
fn bad_scenes_are_errors() {
    let tex = Arc::new(Radiance::from_vec(2, 1, 3, vec![1.0; 6]).unwrap());
    let rect = Shape::Rect {
        x: 0.0,
        y: 0.0,
        width: 4.0,
        height: 4.0,
    };
    let bad = |r: hdrkit_video::Result<LayeredScene>| matches!(r, Err(VideoError::Parameter(_)));
    assert!(bad(LayeredScene::new(
        0,
        4,
        3,
        Layer::new(Shape::Full, 1.0, tex.clone())
    )));
    assert!(bad(LayeredScene::new(
        4,
        4,
        3,
        Layer::new(rect, 1.0, tex.clone())
    )));
    assert!(bad(LayeredScene::new(
        4,
        4,
        3,
        Layer::new(Shape::Full, f64::NAN, tex.clone())
    )));
    assert!(bad(LayeredScene::new(
        4,
        4,
        1,
        Layer::new(Shape::Full, 1.0, tex.clone())
    )));
    let empty = Arc::new(Radiance::new(0, 0, 3));
    assert!(bad(LayeredScene::new(
        4,
        4,
        3,
        Layer::new(Shape::Full, 1.0, empty)
    )));
    let mut s = LayeredScene::new(4, 4, 3, Layer::new(Shape::Full, 1.0, tex.clone())).unwrap();
    let disc = Shape::Disc {
        cx: 1.0,
        cy: 1.0,
        radius: -1.0,
    };
    assert!(s.add_layer(Layer::new(disc, 3.0, tex.clone())).is_err());
    assert!(s
        .add_layer(Layer::new(rect, 3.0, tex.clone()).with_velocity([f64::INFINITY, 0.0], false))
        .is_err());
    assert!(s
        .add_layer(Layer::new(rect, 3.0, tex.clone()).with_gain(-1.0))
        .is_err());
    assert!(s.render(View::Left, f64::NAN).is_err());
    // Extreme motion and times render without overflow (the texture clamps or wraps).
    let bg = Layer::new(Shape::Full, 1.0, tex.clone()).with_velocity([1e6, -1e6], false);
    let mut far = LayeredScene::new(8, 8, 3, bg).unwrap();
    far.add_layer(Layer::new(rect, 2.0, tex.clone()).with_velocity([1e300, 0.0], true))
        .unwrap();
    for t in [1e300, -1e300, 1e12, 0.5] {
        let v = far.render(View::Right, t).unwrap();
        assert!(v.radiance.first_non_finite().is_none(), "t = {t}");
    }
    assert!(LayeredScene::demo(8, 8, &[]).is_err());
    let two = Radiance::from_vec(1, 1, 2, vec![1.0, 1.0]).unwrap();
    assert!(LayeredScene::demo(64, 48, &[two]).is_err());
}

#[test]
fn stereo_capture_truth_rerenders_at_frame_start() {
    let scene = Arc::new(LayeredScene::demo(320, 240, &[]).unwrap());
    let cam = Camera::noiseless(Curve::Srgb, 8);
    let timing = |seed| Timing {
        trigger_latency: 50e-6,
        jitter: 100e-6,
        seed,
        ..Timing::default()
    };
    let mut rig = vec![
        VirtualCamera::stereo(0, cam.clone(), scene.clone(), View::Left, timing(1)).unwrap(),
        VirtualCamera::stereo(1, cam.clone(), scene.clone(), View::Right, timing(2)).unwrap(),
    ];
    let config = CaptureConfig {
        frames: 6,
        exposures: vec![vec![LONG], vec![SHORT]],
        mode: SyncMode::Lockstep,
    };
    let log = capture(&mut rig, &config).unwrap();
    let v = scene.layers()[5].velocity[0];
    let mut centroids = Vec::new();
    for (k, frames) in log.frames.iter().enumerate() {
        for f in frames {
            let truth = rig[k].truth(f.start).unwrap().unwrap();
            let codes = cam.expose(&truth.radiance, f.exposure, f.index).unwrap();
            assert_eq!(codes, f.codes, "camera {k} frame {}", f.index);
            let (mut sx, mut n) = (0.0, 0.0);
            for y in 0..240 {
                for x in 0..320 {
                    if truth.moving.pixel(x, y)[0] {
                        sx += x as f64;
                        n += 1.0;
                    }
                }
            }
            centroids.push((k, f.start, sx / n));
        }
    }
    // The moving disc advances by v·Δt between frames (to within a pixel of rasterisation).
    for k in 0..2 {
        let c: Vec<_> = centroids.iter().filter(|c| c.0 == k).collect();
        for w in c.windows(2) {
            let expect = v * (w[1].1 - w[0].1);
            assert!(expect > 2.0);
            assert!(
                (w[1].2 - w[0].2 - expect).abs() < 1.0,
                "{expect} vs {}",
                w[1].2 - w[0].2
            );
        }
    }
    // A radiance-map camera has no truth.
    let map = Arc::new(Radiance::new(4, 4, 1));
    let plain = VirtualCamera::new(2, cam, map, Timing::default()).unwrap();
    assert!(plain.truth(0.0).is_none());
}
