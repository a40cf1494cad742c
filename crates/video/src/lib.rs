//! hdrkit video groundwork (issue 7, items 4 and 5).
//!
//! - [`rawvideo`]: the raw radiance video storage of the seed's §3.9 (a small header per frame,
//!   then 32-bit float planes), written frame by frame to a temporary file that is renamed into
//!   place on [`RawVideoWriter::finish`], read back frame by frame.
//! - [`mod@capture`]: a camera interface ([`FrameSource`]), a virtual camera over `hdrkit-simulate`
//!   running on simulated time, and a capture driver with one thread per camera, kept in lockstep
//!   as in the seed's §2.5 (or left free running, to show the drift of Fig. 2.8(a)).
//! - [`scene`]: a layered stereo scene (background plane plus fronto-parallel layers with known
//!   disparity, HDR textures and a moving layer) rendered from the left or right view with its
//!   ground truth (disparity, visible layer, moving mask); [`VirtualCamera::stereo`] captures it.
//! - [`sequence`]: frame sequences in (a folder per camera or a file pattern, with an exposure
//!   times file or a repeated cycle, checked for gaps, count and cycle mismatches and frame format
//!   changes, loaded lazily) and HDR sequences out ([`HdrSink`]: EXR sequence or raw video).
//! - [`preview`]: a tone-mapped preview (RGB8 frames from the caller) as an H.264 video through
//!   ffmpeg when it is installed, or as a PNG sequence.
//! - [`sampling`]: the temporal/spatial sampling-rate ratio of the seed's Eq. 2.2 and Table 2.3.
//!
//! ```
//! use std::sync::Arc;
//! use hdrkit_simulate::{Camera, Scene};
//! use hdrkit_video::{capture, CaptureConfig, SyncMode, Timing, VirtualCamera};
//!
//! let scene = Arc::new(Scene::Chart.render(12, 8, 3).unwrap());
//! let mut rig: Vec<VirtualCamera> = (0..2)
//!     .map(|id| VirtualCamera::new(id, Camera::default(), scene.clone(), Timing::default()))
//!     .collect::<Result<_, _>>()
//!     .unwrap();
//! let config = CaptureConfig {
//!     frames: 10,
//!     exposures: vec![vec![6.71e-3], vec![26.84e-3]],
//!     mode: SyncMode::Lockstep,
//! };
//! let log = capture(&mut rig, &config).unwrap();
//! assert!(log.start_spread().iter().all(|&d| d == 0.0));
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod capture;
mod error;
pub mod preview;
pub mod rawvideo;
pub mod rig;
pub mod sampling;
pub mod scene;
pub mod sequence;

pub use capture::{
    capture, capture_with, CaptureConfig, CaptureLog, CaptureTimes, CapturedFrame, FrameSource,
    SceneKind, SyncMode, Timing, VirtualCamera,
};
pub use error::{Result, VideoError};
pub use preview::{
    open_preview, rgb8, PngSequenceWriter, PreviewSink, PreviewWriter, StereoPreview,
    DEFAULT_PREVIEW_FPS, FFMPEG_MISSING,
};
pub use rawvideo::{
    read_raw_video, FrameHeader, RawFrame, RawVideoInfo, RawVideoReader, RawVideoWriter,
};
pub use rig::{ExposureMode, RigOptions};
pub use sampling::{sampling_ratio, sampling_ratio_with_switch};
pub use scene::{Layer, LayeredScene, Mapping, Shape, View, ViewTruth};
pub use sequence::{
    list_frames, list_frames_with, open_sink, read_times_file, ExrSequenceWriter, FrameFormat,
    FrameSequence, FramesSpec, HdrSink, RawVideoSink, TimesSpec,
};
