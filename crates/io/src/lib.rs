//! hdrkit image I/O: camera codes (PNG, TIFF, JPEG) with their EXIF exposure, radiance maps
//! (Radiance `.hdr`, OpenEXR, PFM, float TIFF), and exposure lists.
//!
//! - [`read_codes`] / [`write_codes`] / [`write_png8`]: integer camera codes, 8 or 16 bits.
//! - [`read_exif`]: exposure time, f-number and ISO.
//! - [`read_radiance`] / [`write_radiance`] / [`write_radiance_with`]: float images by extension;
//!   [`ensure_finite`] rejects NaN/∞.
//! - [`exposures`]: `--times` lists, exposure list files, the precedence between them and EXIF,
//!   and [`load_stack`].
//! - [`read_response`] / [`write_response`]: inverse response curves as CSV (`code,r,g,b`).
//! - [`csv`]: the one reader of hdrkit's small CSV tables (response curves, measurement tables),
//!   with line numbers for errors that name the file and line.
//! - [`write_atomic`]: every file this crate writes goes through it — a temporary file in the same
//!   folder, renamed into place only when complete — after [`check_output`] (no devices, links,
//!   inputs or second writes); [`AtomicWriter`] is its streaming form, for output written piece
//!   by piece. [`OutputTransaction`] makes a command's outputs all-or-nothing.
//! - [`inputs`]: every file this crate reads is opened there: regular files only (a FIFO or a
//!   device would block or never end), within the memory limit, and remembered as an input.
//!
//! Every error ([`IoError`]) names the file and the problem; malformed input never panics.
//!
//! ```no_run
//! use std::path::Path;
//! let map = hdrkit_io::read_radiance(Path::new("memorial.hdr"))?;
//! hdrkit_io::ensure_finite(Path::new("memorial.hdr"), &map)?;
//! hdrkit_io::write_radiance(Path::new("memorial.exr"), &map)?;
//! # Ok::<(), hdrkit_io::IoError>(())
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod atomic;
pub mod brackets;
mod codes;
mod color;
pub mod csv;
mod error;
mod exif;
pub mod exposures;
pub mod inputs;
pub mod mono;
pub mod openexr;
mod outputs;
pub mod pfm;
mod radiance;
mod response_csv;
pub mod rgbe;
pub mod tiff_float;

pub use atomic::{write_atomic, write_atomic_bytes, AtomicWriter, TempFile};
pub use codes::{image_dimensions, read_codes, write_codes, write_png8};
pub use error::{catch_decoder_panic, quiet_decoder_panics, IoError, Result};
pub use exif::{exif_time_seconds, exif_time_text, read_exif, ExifExposure};
pub use exposures::{load_stack, parse_times, read_exposure_list, resolve_times};
pub use mono::{
    decode_raw, is_raw_path, raw_bytes_per_sample, read_angle_set, read_mosaic, read_raw,
    read_raw_with, write_raw, MosaicFormat,
};
pub use outputs::{
    abort_outputs, check_output, check_outputs, checkpoint_outputs, create_output_dir,
    discard_staged_outputs, OutputTransaction,
};
pub use radiance::{
    check_radiance_output, ensure_finite, read_radiance, write_radiance, write_radiance_with,
    WriteOptions,
};
pub use response_csv::{read_response, write_response};

/// The file extension in lower case ("" when none).
pub(crate) fn ext_lower(path: &std::path::Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}
