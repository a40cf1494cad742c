//! **hdrkit**: calibrated high-dynamic-range imaging, from the codes a camera records to radiance
//! maps and back to pictures.
//!
//! This crate gathers the pipeline's stages, each its own crate, re-exported as a module
//! (the radiometric benchmark `hdrkit-fidelity` is a tool, not a stage, and is left out):
//!
//! | stage | module | what it does |
//! |---|---|---|
//! | shared types | [`core`] | `Image`, `Radiance`, `CodeImage`, `ExposureStack`, `Response`, `Weight`, filters, statistics |
//! | I/O | [`io`] | PNG/TIFF/JPEG codes + EXIF, Radiance `.hdr`, OpenEXR, PFM, float TIFF, exposure lists, response CSV, atomic writes |
//! | calibrate | [`calibrate`] | Debevec–Malik, Robertson and Mitsunaga–Nayar response recovery behind one entry ([`calibrate::calibrate`]), the automatic choice by held-out prediction ([`calibrate::calibrate_auto`]), sample selection, physical validity |
//! | merge | [`merge`] | noise-optimal (the default), Debevec and Robertson merges behind one entry ([`merge::merge`]), fused passes with lookup tables; Mertens exposure fusion |
//! | align | [`align`] | median-threshold-bitmap alignment, ghost masks |
//! | camera RAW | [`raw`] | RAW files (feature `raw`: rawler, LGPL-2.1), the noise-optimal merge on the CFA, demosaicing, white balance and colour matrices, DNG output, exposure estimation |
//! | tone map | [`tonemap`] | nine operators — Reinhard 2002 global and local, Reinhard–Devlin 2005, Drago 2003, Mantiuk 2006, the retina model, CLAHE, plain exposure, min–max gamma — and sRGB/gamma encoding |
//! | evaluate | [`evaluate`] | re-exposure, leave-one-out exposure prediction, the image comparison protocol |
//! | photometric | [`photometric`] | sensor encodings, ND/mixed exposures, absolute cd/m² scale, log/linear/gamma fits, calibration files |
//! | polarization | [`polar`] | mosaics, Stokes/DoP/AoP, equivalent exposures, single-shot HDR, simulated mosaics |
//! | reproductions | [`repro`] | the polarization seed's sweep ground truth, model check and Table II scores |
//! | stereo HDR video | [`stereo`] | spatial mode (exposure-aware disparity, region classes, propagation into clipped regions, over-segmentation, hat-weighted merge), temporal mode (motion-compensated exposure cycles), the exposure-pair study |
//! | video | [`video`] | layered stereo scene with known depth, synchronised capture from virtual cameras, frame sequences, raw radiance video, ffmpeg previews |
//! | metrics | [`metrics`] | PSNR, SSIM, MS-SSIM, PU21, HDR errors, display models, dynamic range, ColorVideoVDP |
//! | virtual camera | [`simulate`] | scenes with known radiance, response curves, noise, quantisation |
//! | pictures | [`viz`] | response-curve and line plots, false-colour luminance maps, radiance histograms, contact sheets, heat maps |
//!
//! Runnable examples, each a few seconds at most in release, are in `crates/hdrkit/examples/`:
//! `01_calibrate_merge` (response recovery and merge against a virtual camera's truth),
//! `02_tonemap` (the nine operators, PNGs into a temporary folder or the one given),
//! `03_polar` (a simulated polarization mosaic: Stokes, DoP, AoP, single-shot HDR),
//! `04_photometric` (a log fit on a virtual HDR sensor's chart) and `05_stereo` (a virtual
//! stereo pair through the spatial mode); run one with
//! `cargo run --release -p hdrkit --example 01_calibrate_merge`.
//!
//! The whole pipeline on a virtual camera (no files needed):
//!
//! ```
//! use hdrkit::{calibrate, merge, simulate, tonemap};
//!
//! // A scene of known radiance, photographed 9 times by a noisy 8-bit sRGB camera.
//! let truth = simulate::Scene::Window.render(160, 120, 3)?;
//! let camera = simulate::Camera { seed: 1, ..Default::default() };
//! let times = simulate::auto_times(&truth, 9, &camera, &Default::default())?;
//! let stack = camera.stack(&truth, &times)?;
//!
//! // Recover the inverse response, merge, tone map.
//! let (response, _report) = calibrate::calibrate_debevec(&stack, &Default::default())?;
//! let (radiance, merged) = merge::merge_debevec(&stack, &response, &Default::default(), &hdrkit::core::no_progress)?;
//! let (display, _) = tonemap::reinhard_global(&radiance, &Default::default());
//! let png_bytes = tonemap::encode_u8(&display, tonemap::Encoding::Srgb);
//!
//! assert_eq!(png_bytes.len(), 160 * 120 * 3);
//! assert_eq!(merged.clipped_high + merged.clipped_low, 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub use hdrkit_align as align;
pub use hdrkit_calibrate as calibrate;
pub use hdrkit_core as core;
pub use hdrkit_evaluate as evaluate;
pub use hdrkit_io as io;
pub use hdrkit_merge as merge;
pub use hdrkit_metrics as metrics;
pub use hdrkit_photometric as photometric;
pub use hdrkit_polar as polar;
pub use hdrkit_raw as raw;
pub use hdrkit_repro as repro;
pub use hdrkit_simulate as simulate;
pub use hdrkit_stereo as stereo;
pub use hdrkit_tonemap as tonemap;
pub use hdrkit_video as video;
pub use hdrkit_viz as viz;
