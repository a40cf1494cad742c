//! Synchronised multi-camera capture on simulated time (the seed's §2.5, Fig. 2.8–2.9).
//!
//! A [`FrameSource`] is a camera with its own clock: [`FrameSource::grab`] exposes a frame
//! starting at the camera's current time and advances the clock by the exposure plus the readout
//! (transfer and processing). [`VirtualCamera`] implements it over the `hdrkit-simulate` camera
//! model, with a per-camera clock offset, trigger latency and random jitter, and all times are
//! simulated seconds on a common time base: nothing sleeps, so captures are fast and deterministic.
//!
//! [`capture`] runs one thread per camera. In [`SyncMode::Free`] the threads run independently
//! (the seed's first attempt, Fig. 2.8(a)): a camera with a shorter frame period runs ahead and
//! the start times drift apart linearly with the frame index. In [`SyncMode::Lockstep`] the
//! threads meet before every frame (the seed's two semaphores, Fig. 2.9, here a
//! [`std::sync::Barrier`]): each publishes the time it is ready, all wait until the latest camera
//! is ready, and then all start the frame (Fig. 2.8(b)). The faster camera therefore slows down to
//! the slower one's frame period, and the start times differ only by the cameras' trigger latency
//! and jitter, at most [`VirtualCamera::sync_tolerance`].

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Barrier, Mutex};

use hdrkit_core::{CodeImage, Radiance};
use hdrkit_simulate::Camera;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::error::{Result, VideoError};
use crate::scene::{LayeredScene, View, ViewTruth};

/// One captured frame.
#[derive(Clone, Debug, PartialEq)]
pub struct CapturedFrame {
    /// Id of the camera.
    pub camera_id: u32,
    /// Frame index, from 0.
    pub index: u64,
    /// Start of the exposure, simulated seconds on the common time base (the time the seed
    /// records "before each capture").
    pub start: f64,
    /// Exposure time, seconds.
    pub exposure: f64,
    /// The frame's codes.
    pub codes: CodeImage,
}

/// A camera that grabs frames on its own (simulated or real) clock.
pub trait FrameSource: Send {
    /// The camera's id.
    fn id(&self) -> u32;
    /// The time the camera is ready for its next frame, seconds on the common time base.
    fn now(&self) -> f64;
    /// Idles until time `t` (no effect when the camera's clock is already later).
    fn wait_until(&mut self, t: f64);
    /// Grabs frame `index` with the given exposure time (seconds), starting at [`Self::now`]
    /// plus the camera's trigger latency, and reports its start time.
    fn grab(&mut self, exposure: f64, index: u64) -> Result<CapturedFrame>;
}

impl<T: FrameSource + ?Sized> FrameSource for Box<T> {
    fn id(&self) -> u32 {
        (**self).id()
    }
    fn now(&self) -> f64 {
        (**self).now()
    }
    fn wait_until(&mut self, t: f64) {
        (**self).wait_until(t)
    }
    fn grab(&mut self, exposure: f64, index: u64) -> Result<CapturedFrame> {
        (**self).grab(exposure, index)
    }
}

/// Simulated timing of a virtual camera, seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Time after each exposure before the camera is ready again (readout, transfer to the
    /// computer, processing). Default: 5 ms.
    pub readout: f64,
    /// When the camera's clock starts (the thread start), on the common time base. Default: 0.
    pub clock_offset: f64,
    /// Delay from the software trigger (the camera being released) to the exposure start.
    /// Default: 0.
    pub trigger_latency: f64,
    /// Largest random extra delay, drawn uniformly from `[0, jitter]` for the exposure start and
    /// again for the readout of every frame. Default: 0.
    pub jitter: f64,
    /// Seed of the jitter. Default: 0.
    pub seed: u64,
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            readout: 5e-3,
            clock_offset: 0.0,
            trigger_latency: 0.0,
            jitter: 0.0,
            seed: 0,
        }
    }
}

impl Timing {
    fn validate(&self) -> Result<()> {
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        if !(ok(self.readout) && ok(self.trigger_latency) && ok(self.jitter)) {
            return Err(VideoError::Parameter(format!(
                "readout {} s, trigger latency {} s and jitter {} s must be finite and >= 0",
                self.readout, self.trigger_latency, self.jitter
            )));
        }
        if !self.clock_offset.is_finite() {
            return Err(VideoError::Parameter(format!(
                "clock offset {} s is not finite",
                self.clock_offset
            )));
        }
        Ok(())
    }
}

/// What a [`VirtualCamera`] looks at.
#[derive(Clone, Debug)]
pub enum SceneKind {
    /// A radiance map, shifted circularly (see [`VirtualCamera::new`]).
    Shifted(Arc<Radiance>),
    /// One view of a layered stereo scene, rendered at the exposure start time (see
    /// [`VirtualCamera::stereo`]).
    Layered {
        /// The scene.
        scene: Arc<LayeredScene>,
        /// The view the camera renders.
        view: View,
    },
}

/// A virtual camera: the `hdrkit-simulate` sensor model looking at a scene, on a simulated
/// clock.
///
/// Two kinds of scene ([`SceneKind`]):
///
/// - a radiance map ([`VirtualCamera::new`]): the view is the map shifted circularly to the right
///   by `shift + pan·t` pixels (rounded) at the exposure start `t`: `shift` is the viewpoint (two
///   cameras with shifts differing by `d` see the scene with a known disparity of `d` pixels) and
///   `pan` a horizontal motion in pixels per second (a moving scene);
/// - one view of a [`LayeredScene`] ([`VirtualCamera::stereo`]), rendered at the exposure start
///   `t`, so moving layers move between frames; the truth of a captured frame is
///   [`VirtualCamera::truth`] at its start time. `shift` and `pan` are ignored.
#[derive(Debug)]
pub struct VirtualCamera {
    id: u32,
    camera: Camera,
    scene: SceneKind,
    timing: Timing,
    /// Viewpoint shift, pixels (radiance-map scenes only).
    pub shift: f64,
    /// Scene motion, pixels per second (radiance-map scenes only).
    pub pan: f64,
    clock: f64,
    rng: Pcg64Mcg,
}

impl VirtualCamera {
    /// A virtual camera with id `id`, sensor `camera`, looking at `scene` with the given timing.
    pub fn new(id: u32, camera: Camera, scene: Arc<Radiance>, timing: Timing) -> Result<Self> {
        Self::with_scene(id, camera, SceneKind::Shifted(scene), timing)
    }

    /// A virtual camera with id `id` and sensor `camera` looking at `scene` from `view`.
    pub fn stereo(
        id: u32,
        camera: Camera,
        scene: Arc<LayeredScene>,
        view: View,
        timing: Timing,
    ) -> Result<Self> {
        Self::with_scene(id, camera, SceneKind::Layered { scene, view }, timing)
    }

    /// A virtual camera with id `id` and sensor `camera` looking at any [`SceneKind`].
    pub fn with_scene(id: u32, camera: Camera, scene: SceneKind, timing: Timing) -> Result<Self> {
        timing.validate()?;
        camera
            .validate()
            .map_err(|source| VideoError::Camera { camera: id, source })?;
        Ok(VirtualCamera {
            id,
            camera,
            scene,
            timing,
            shift: 0.0,
            pan: 0.0,
            clock: timing.clock_offset,
            rng: Pcg64Mcg::seed_from_u64(timing.seed),
        })
    }

    /// The camera's timing.
    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// What the camera looks at.
    pub fn scene(&self) -> &SceneKind {
        &self.scene
    }

    /// The ground truth the camera sees at time `t` (for a frame: its [`CapturedFrame::start`]);
    /// `None` for a radiance-map scene.
    pub fn truth(&self, t: f64) -> Option<Result<ViewTruth>> {
        match &self.scene {
            SceneKind::Shifted(_) => None,
            SceneKind::Layered { scene, view } => Some(scene.render(*view, t)),
        }
    }

    /// The radiance the camera sees at time `t`.
    pub fn radiance_at(&self, t: f64) -> Result<Radiance> {
        self.view(t).map(|v| v.into_owned())
    }

    /// The largest start-time difference two cameras can have when captured in
    /// [`SyncMode::Lockstep`]: the difference of their trigger latencies plus the larger jitter
    /// (both start from the same release time).
    pub fn sync_tolerance(a: &Timing, b: &Timing) -> f64 {
        (a.trigger_latency - b.trigger_latency).abs() + a.jitter.max(b.jitter)
    }

    fn view(&self, t: f64) -> Result<std::borrow::Cow<'_, Radiance>> {
        let map = match &self.scene {
            SceneKind::Shifted(map) => map,
            SceneKind::Layered { scene, view } => {
                return scene.radiance(*view, t).map(std::borrow::Cow::Owned)
            }
        };
        let s = self.shift + self.pan * t;
        if !s.is_finite() {
            return Err(VideoError::Parameter(format!(
                "camera {}: view shift {s} px is not finite",
                self.id
            )));
        }
        let (w, h, ch) = (map.width(), map.height(), map.channels());
        if w == 0 {
            return Ok(std::borrow::Cow::Borrowed(&**map));
        }
        let k = (s.round() % w as f64 + w as f64) as usize % w;
        if k == 0 {
            return Ok(std::borrow::Cow::Borrowed(&**map));
        }
        let mut data = Vec::with_capacity(w * h * ch);
        for y in 0..h {
            let row = map.row(y);
            // Output column x shows scene column x - k (mod w).
            data.extend_from_slice(&row[(w - k) * ch..]);
            data.extend_from_slice(&row[..(w - k) * ch]);
        }
        let img =
            Radiance::from_vec(w, h, ch, data).map_err(|e| VideoError::Parameter(e.to_string()))?;
        Ok(std::borrow::Cow::Owned(img))
    }

    fn draw_jitter(&mut self) -> f64 {
        if self.timing.jitter > 0.0 {
            self.rng.random::<f64>() * self.timing.jitter
        } else {
            0.0
        }
    }
}

impl FrameSource for VirtualCamera {
    fn id(&self) -> u32 {
        self.id
    }

    fn now(&self) -> f64 {
        self.clock
    }

    fn wait_until(&mut self, t: f64) {
        if t > self.clock {
            self.clock = t;
        }
    }

    fn grab(&mut self, exposure: f64, index: u64) -> Result<CapturedFrame> {
        if !(exposure.is_finite() && exposure > 0.0) {
            return Err(VideoError::Parameter(format!(
                "camera {}: exposure time {exposure} s is not a positive finite number",
                self.id
            )));
        }
        let start = self.clock + self.timing.trigger_latency + self.draw_jitter();
        let codes = {
            let view = self.view(start)?;
            self.camera
                .expose(&view, exposure, index)
                .map_err(|source| VideoError::Camera {
                    camera: self.id,
                    source,
                })?
        };
        self.clock = start + exposure + self.timing.readout + self.draw_jitter();
        Ok(CapturedFrame {
            camera_id: self.id,
            index,
            start,
            exposure,
            codes,
        })
    }
}

/// How the camera threads are coordinated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SyncMode {
    /// Independent threads (Fig. 2.8(a)): the cameras drift apart.
    Free,
    /// Threads meet before every frame and start it together (Fig. 2.8(b)).
    Lockstep,
}

hdrkit_core::named_enum!(SyncMode, "synchronisation", { Free => "free", Lockstep => "lockstep" });

/// What to capture.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptureConfig {
    /// Frames per camera.
    pub frames: u64,
    /// Per camera, the exposure cycle in seconds: frame `i` uses `cycle[i % cycle.len()]` (one
    /// time for the spatial mode, the short and long times for the temporal mode).
    pub exposures: Vec<Vec<f64>>,
    /// Thread coordination.
    pub mode: SyncMode,
}

/// The frames of every camera, in camera order and frame order.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptureLog {
    /// `frames[k][i]`: frame `i` of camera `k`.
    pub frames: Vec<Vec<CapturedFrame>>,
}

impl CaptureLog {
    /// Start times of camera `k`'s frames.
    pub fn start_times(&self, k: usize) -> Vec<f64> {
        self.frames
            .get(k)
            .map(|f| f.iter().map(|f| f.start).collect())
            .unwrap_or_default()
    }

    /// Per frame, the spread of the start times over the cameras (latest minus earliest).
    pub fn start_spread(&self) -> Vec<f64> {
        let starts: Vec<Vec<f64>> = (0..self.frames.len())
            .map(|k| self.start_times(k))
            .collect();
        start_spread(&starts)
    }

    /// Mean time between consecutive frame starts of camera `k` (0 with fewer than 2 frames).
    pub fn mean_period(&self, k: usize) -> f64 {
        mean_period(&self.start_times(k))
    }
}

fn check_config(cameras: usize, config: &CaptureConfig) -> Result<()> {
    if cameras == 0 {
        return Err(VideoError::Parameter("no cameras to capture from".into()));
    }
    if config.frames == 0 {
        return Err(VideoError::Parameter("0 frames requested".into()));
    }
    if config.exposures.len() != cameras {
        return Err(VideoError::Parameter(format!(
            "{} exposure cycles for {cameras} cameras",
            config.exposures.len()
        )));
    }
    for (k, cycle) in config.exposures.iter().enumerate() {
        if cycle.is_empty() {
            return Err(VideoError::Parameter(format!(
                "camera {k}: empty exposure cycle"
            )));
        }
        if let Some(t) = cycle.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
            return Err(VideoError::Parameter(format!(
                "camera {k}: exposure time {t} s is not a positive finite number"
            )));
        }
    }
    Ok(())
}

/// Grabs one frame, turning a panic of the source into an error (so no thread is left waiting).
fn grab_guarded<S: FrameSource>(src: &mut S, exposure: f64, index: u64) -> Result<CapturedFrame> {
    let id = src.id();
    match catch_unwind(AssertUnwindSafe(|| src.grab(exposure, index))) {
        Ok(r) => r,
        Err(_) => Err(VideoError::Capture {
            camera: id,
            frame: index,
            message: "the camera panicked".into(),
        }),
    }
}

/// Captures `config.frames` frames from every source, one thread per source. On an error of any
/// camera every thread stops (in lockstep mode at the next frame) and the first error by camera
/// order is returned.
pub fn capture<S: FrameSource>(sources: &mut [S], config: &CaptureConfig) -> Result<CaptureLog> {
    let kept: Vec<Mutex<Vec<CapturedFrame>>> =
        (0..sources.len()).map(|_| Mutex::new(Vec::new())).collect();
    capture_with(sources, config, &|k, f| {
        kept[k]
            .lock()
            .map_err(|_| VideoError::Parameter("a capture sink panicked".into()))?
            .push(f);
        Ok(())
    })?;
    let frames = kept
        .into_iter()
        .map(|m| m.into_inner().unwrap_or_default())
        .collect();
    Ok(CaptureLog { frames })
}

/// The start times and exposures of a capture whose frames went to a sink.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptureTimes {
    /// `starts[k][i]`: start of frame `i` of camera `k`, seconds on the common time base.
    pub starts: Vec<Vec<f64>>,
}

impl CaptureTimes {
    /// Per frame, the spread of the start times over the cameras (latest minus earliest).
    pub fn start_spread(&self) -> Vec<f64> {
        start_spread(&self.starts)
    }

    /// Mean time between consecutive frame starts of camera `k` (0 with fewer than 2 frames).
    pub fn mean_period(&self, k: usize) -> f64 {
        self.starts.get(k).map_or(0.0, |t| mean_period(t))
    }
}

fn start_spread(starts: &[Vec<f64>]) -> Vec<f64> {
    let n = starts.iter().map(Vec::len).min().unwrap_or(0);
    (0..n)
        .map(|i| {
            let (lo, hi) = starts
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, t| {
                    (a.0.min(t[i]), a.1.max(t[i]))
                });
            hi - lo
        })
        .collect()
}

fn mean_period(t: &[f64]) -> f64 {
    if t.len() < 2 {
        return 0.0;
    }
    (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64
}

/// [`capture`] without keeping the frames: each is handed to `sink(camera index, frame)` on its
/// camera's thread as soon as it is grabbed (write it to disk, encode it, process it), so a
/// long capture needs memory for one frame per camera. A sink error stops the capture like a
/// camera error does.
pub fn capture_with<S: FrameSource>(
    sources: &mut [S],
    config: &CaptureConfig,
    sink: &(dyn Fn(usize, CapturedFrame) -> Result<()> + Sync),
) -> Result<CaptureTimes> {
    check_config(sources.len(), config)?;
    let n = sources.len();
    let barrier = Barrier::new(n);
    let ready = Mutex::new(vec![f64::NEG_INFINITY; n]);
    let abort = AtomicBool::new(false);
    let frames = config.frames;
    let mode = config.mode;
    let results: Vec<Result<Vec<f64>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = sources
            .iter_mut()
            .zip(&config.exposures)
            .enumerate()
            .map(|(k, (src, cycle))| {
                let (barrier, ready, abort) = (&barrier, &ready, &abort);
                scope.spawn(move || -> Result<Vec<f64>> {
                    let mut out = Vec::with_capacity(frames.min(1 << 16) as usize);
                    let mut failure = None;
                    for i in 0..frames {
                        if mode == SyncMode::Lockstep {
                            // Signal "ready for frame i" (the seed's release of its semaphore).
                            if let Ok(mut r) = ready.lock() {
                                r[k] = src.now();
                            }
                            barrier.wait();
                            if abort.load(Ordering::SeqCst) {
                                break;
                            }
                            let release = ready
                                .lock()
                                .map(|r| r.iter().copied().fold(f64::NEG_INFINITY, f64::max))
                                .unwrap_or(f64::NEG_INFINITY);
                            src.wait_until(release);
                            // Nobody overwrites `ready` before everyone has read it.
                            barrier.wait();
                        } else if failure.is_some() || abort.load(Ordering::SeqCst) {
                            break;
                        }
                        if failure.is_some() {
                            continue;
                        }
                        let t = cycle[(i % cycle.len() as u64) as usize];
                        match grab_guarded(src, t, i).and_then(|f| {
                            let start = f.start;
                            sink(k, f).map(|()| start)
                        }) {
                            Ok(start) => out.push(start),
                            Err(e) => {
                                abort.store(true, Ordering::SeqCst);
                                failure = Some(e);
                            }
                        }
                    }
                    match failure {
                        Some(e) => Err(e),
                        None => Ok(out),
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .enumerate()
            .map(|(k, h)| {
                h.join().unwrap_or_else(|_| {
                    Err(VideoError::Capture {
                        camera: k as u32,
                        frame: 0,
                        message: "the capture thread panicked".into(),
                    })
                })
            })
            .collect()
    });
    let mut log = Vec::with_capacity(n);
    for r in results {
        log.push(r?);
    }
    if log.iter().any(|f| f.len() as u64 != frames) {
        return Err(VideoError::Capture {
            camera: 0,
            frame: 0,
            message: "a camera stopped early".into(),
        });
    }
    Ok(CaptureTimes { starts: log })
}
