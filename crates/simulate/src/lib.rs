//! The virtual camera of hdrkit: synthetic HDR scenes with known radiance, camera response
//! curves, sensor noise and quantisation, so calibration and merging can be tested against ground
//! truth.
//!
//! - [`Scene`]: built-in scenes (`ramp`, `window`, `chart`), each spanning more than 5 decades.
//! - [`Curve`]: forward response curves (linear, gamma, sRGB, filmic S-curve, measured table) and
//!   their true inverse response in hdrkit's gauge ([`Curve::inverse_response`]).
//! - [`Camera`]: exposure → shot and read noise → curve → quantisation, deterministic per seed and
//!   independent of the thread count.
//! - [`RawCamera`]: the camera as a Bayer RAW sensor — a linear-sRGB scene through colour
//!   filters into [`hdrkit_raw::RawFrame`]s with their black and white levels, colour matrix and
//!   exposure, and the true noise ([`RawNoise`]).
//! - [`auto_times`]: exposure times that bracket a scene.
//!
//! This crate does no file I/O; the CLI reads and writes files.
//!
//! ```
//! use hdrkit_simulate::{auto_times, Bracketing, Camera, Scene};
//!
//! let radiance = Scene::Window.render(160, 120, 3).unwrap();
//! let camera = Camera::default(); // sRGB, 8 bits, 20 000 e- full well, 5 e- read noise
//! let times = auto_times(&radiance, 5, &camera, &Bracketing::default()).unwrap();
//! let frames = camera.render_stack(&radiance, &times).unwrap();
//! assert_eq!(frames.len(), 5);
//! let truth = camera.inverse_response(3).unwrap(); // what a calibration should recover
//! assert_eq!(truth.levels(), 256);
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod bracket;
mod camera;
mod curve;
mod error;
mod raw;
mod scene;
pub mod texture;

pub use bracket::{auto_times, Bracketing, DEFAULT_EXPOSURES};
pub use camera::{Camera, MAX_FULL_WELL};
pub use curve::{Curve, FILMIC_DEFAULT_CONTRAST, FILMIC_GAMMA};
pub use error::{Result, SimError};
pub use raw::{RawCamera, RawNoise};
pub use scene::{chart_patches, Patch, RenderSize, Scene, CHART_BACKGROUND};
