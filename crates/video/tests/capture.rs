//! Issue 7 acceptance for capture: two virtual cameras with a 4:1 exposure ratio, 200 frames,
//! lockstep (Fig. 2.8(b)) and free-running (Fig. 2.8(a)).

use std::sync::Arc;

use hdrkit_core::Radiance;
use hdrkit_simulate::{Camera, Curve, Scene};
use hdrkit_video::{
    capture, CaptureConfig, FrameSource, SyncMode, Timing, VideoError, VirtualCamera,
};

/// The seed's exposure times: Δt₁ = 6.71 ms, Δt₂ = 4·6.71 ms.
const SHORT: f64 = 6.71e-3;
const LONG: f64 = 4.0 * 6.71e-3;

fn timings() -> [Timing; 2] {
    [
        Timing {
            readout: 5e-3,
            clock_offset: 0.0,
            trigger_latency: 50e-6,
            jitter: 100e-6,
            seed: 1,
        },
        Timing {
            readout: 5e-3,
            clock_offset: 0.4e-3,
            trigger_latency: 80e-6,
            jitter: 100e-6,
            seed: 2,
        },
    ]
}

fn rig(scene: &Arc<Radiance>) -> Vec<VirtualCamera> {
    timings()
        .into_iter()
        .enumerate()
        .map(|(k, t)| {
            let mut c = VirtualCamera::new(
                k as u32,
                Camera::noiseless(Curve::Linear, 8),
                scene.clone(),
                t,
            )
            .unwrap();
            c.shift = 3.0 * k as f64; // known disparity of 3 px between the views
            c.pan = 100.0; // a moving scene
            c
        })
        .collect()
}

fn config(mode: SyncMode) -> CaptureConfig {
    CaptureConfig {
        frames: 200,
        exposures: vec![vec![SHORT], vec![LONG]],
        mode,
    }
}

fn scene() -> Arc<Radiance> {
    Arc::new(Scene::Window.render(16, 12, 1).unwrap())
}

#[test]
fn lockstep_start_times_match() {
    let scene = scene();
    let mut cams = rig(&scene);
    let log = capture(&mut cams, &config(SyncMode::Lockstep)).unwrap();
    assert_eq!(log.frames.len(), 2);
    assert!(log.frames.iter().all(|f| f.len() == 200));
    let [a, b] = timings();
    let tol = VirtualCamera::sync_tolerance(&a, &b);
    assert!((tol - 130e-6).abs() < 1e-12);
    let spread = log.start_spread();
    let worst = spread.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "lockstep: worst start difference {:.1} us (tolerance {:.1} us), periods {:.3} / {:.3} ms",
        worst * 1e6,
        tol * 1e6,
        log.mean_period(0) * 1e3,
        log.mean_period(1) * 1e3
    );
    assert!(worst <= tol + 1e-12, "worst {worst}");
    // No drift: the last frames are as close as the first.
    assert!(spread[199] <= tol + 1e-12);
    // The short-exposure camera slows down to the long one's frame period (Fig. 2.8(b)).
    assert!((log.mean_period(0) - log.mean_period(1)).abs() < 1e-5);
    assert!(log.mean_period(0) > LONG + 5e-3);
    // Frames are in order with their exposure and ids; views differ by the known disparity.
    for (k, frames) in log.frames.iter().enumerate() {
        for (i, f) in frames.iter().enumerate() {
            assert_eq!((f.camera_id, f.index), (k as u32, i as u64));
            assert_eq!(f.exposure, if k == 0 { SHORT } else { LONG });
        }
    }
    // Deterministic: the same rig gives the same log.
    let again = capture(&mut rig(&scene), &config(SyncMode::Lockstep)).unwrap();
    assert_eq!(again, log);
}

#[test]
fn free_running_cameras_drift() {
    let scene = scene();
    let mut cams = rig(&scene);
    let log = capture(&mut cams, &config(SyncMode::Free)).unwrap();
    let d: Vec<f64> = log
        .start_times(1)
        .iter()
        .zip(log.start_times(0))
        .map(|(b, a)| b - a)
        .collect();
    eprintln!(
        "free: start difference frame 0 {:.3} ms, 100 {:.1} ms, 199 {:.1} ms",
        d[0] * 1e3,
        d[100] * 1e3,
        d[199] * 1e3
    );
    // The difference grows with the frame index, by about the period difference per frame
    // (Δt₂ − Δt₁ = 20.1 ms), and is far outside the lockstep tolerance after a few frames.
    let [a, b] = timings();
    let tol = VirtualCamera::sync_tolerance(&a, &b);
    assert!(d[0].abs() < 1e-3);
    assert!(d[10] > 100.0 * tol);
    for w in d.windows(2) {
        assert!(w[1] > w[0]);
    }
    let slope = (d[199] - d[0]) / 199.0;
    assert!((slope - (LONG - SHORT)).abs() < 0.2e-3, "slope {slope}");
    // Each camera keeps its own period.
    assert!((log.mean_period(0) - (SHORT + 5e-3)).abs() < 0.2e-3);
    assert!((log.mean_period(1) - (LONG + 5e-3)).abs() < 0.2e-3);
}

#[test]
fn views_have_the_known_disparity() {
    let scene = scene();
    let mut cams = rig(&scene);
    for c in &mut cams {
        c.pan = 0.0;
    }
    let f0 = cams[0].grab(LONG, 0).unwrap();
    let f1 = cams[1].grab(LONG, 0).unwrap();
    let (w, h) = (16, 12);
    for y in 0..h {
        for x in 0..w {
            let p0 = f0.codes.code(y * w + (x + w - 3) % w, 0);
            let p1 = f1.codes.code(y * w + x, 0);
            assert_eq!(p0, p1);
        }
    }
}

/// A source that fails at a given frame.
struct Failing {
    clock: f64,
    fail_at: u64,
    panic: bool,
}

impl FrameSource for Failing {
    fn id(&self) -> u32 {
        9
    }
    fn now(&self) -> f64 {
        self.clock
    }
    fn wait_until(&mut self, t: f64) {
        self.clock = self.clock.max(t);
    }
    fn grab(
        &mut self,
        exposure: f64,
        index: u64,
    ) -> hdrkit_video::Result<hdrkit_video::CapturedFrame> {
        if index == self.fail_at {
            if self.panic {
                panic!("sensor gone");
            }
            return Err(VideoError::Parameter("sensor gone".into()));
        }
        self.clock += exposure;
        Ok(hdrkit_video::CapturedFrame {
            camera_id: 9,
            index,
            start: self.clock,
            exposure,
            codes: hdrkit_core::CodeImage::from_u8(1, 1, 1, vec![0]).unwrap(),
        })
    }
}

#[test]
fn a_failing_camera_stops_the_capture_without_deadlock() {
    let scene = scene();
    for mode in [SyncMode::Lockstep, SyncMode::Free] {
        for panic in [false, true] {
            let mut cams: Vec<Box<dyn FrameSource>> = rig(&scene)
                .into_iter()
                .map(|c| Box::new(c) as Box<dyn FrameSource>)
                .collect();
            cams.push(Box::new(Failing {
                clock: 0.0,
                fail_at: 7,
                panic,
            }));
            let cfg = CaptureConfig {
                frames: 20,
                exposures: vec![vec![SHORT], vec![LONG], vec![SHORT, LONG]],
                mode,
            };
            let err = capture(&mut cams, &cfg).unwrap_err();
            assert!(
                matches!(err, VideoError::Parameter(_) | VideoError::Capture { .. }),
                "{err}"
            );
        }
    }
}

#[test]
fn bad_configuration() {
    let scene = scene();
    let mut cams = rig(&scene);
    for cfg in [
        CaptureConfig {
            frames: 0,
            ..config(SyncMode::Lockstep)
        },
        CaptureConfig {
            exposures: vec![vec![SHORT]],
            ..config(SyncMode::Lockstep)
        },
        CaptureConfig {
            exposures: vec![vec![], vec![LONG]],
            ..config(SyncMode::Lockstep)
        },
        CaptureConfig {
            exposures: vec![vec![SHORT], vec![-1.0]],
            ..config(SyncMode::Free)
        },
    ] {
        assert!(matches!(
            capture(&mut cams, &cfg),
            Err(VideoError::Parameter(_))
        ));
    }
    let mut none: Vec<VirtualCamera> = Vec::new();
    assert!(capture(&mut none, &config(SyncMode::Free)).is_err());
    let bad = Timing {
        readout: f64::NAN,
        ..Timing::default()
    };
    assert!(VirtualCamera::new(0, Camera::default(), scene.clone(), bad).is_err());
    assert!(cams[0].grab(0.0, 0).is_err());
}

#[test]
fn streamed_capture_hands_every_frame_to_the_sink_with_the_same_times() {
    use std::sync::atomic::{AtomicU64, Ordering};
    let scene = scene();
    let kept = capture(&mut rig(&scene), &config(SyncMode::Lockstep)).unwrap();
    let seen = [AtomicU64::new(0), AtomicU64::new(0)];
    let times =
        hdrkit_video::capture_with(&mut rig(&scene), &config(SyncMode::Lockstep), &|k, f| {
            // Frames arrive in order on their camera's thread.
            assert_eq!(f.index, seen[k].fetch_add(1, Ordering::SeqCst));
            Ok(())
        })
        .unwrap();
    assert!(seen.iter().all(|n| n.load(Ordering::SeqCst) == 200));
    assert_eq!(times.starts, vec![kept.start_times(0), kept.start_times(1)]);
    assert_eq!(times.start_spread(), kept.start_spread());
    // A sink error stops the capture and is returned.
    let err = hdrkit_video::capture_with(&mut rig(&scene), &config(SyncMode::Lockstep), &|_, f| {
        if f.index == 5 {
            Err(VideoError::Parameter("disk full".into()))
        } else {
            Ok(())
        }
    });
    assert!(matches!(err, Err(VideoError::Parameter(m)) if m == "disk full"));
}
