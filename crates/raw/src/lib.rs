//! hdrkit camera RAW: the sensor read as the linear, noisy device it is.
//!
//! - [`RawFrame`]: the visible CFA codes of one shot with its [`Bayer`] pattern, black and white
//!   levels, exposure and colour metadata ([`RawInfo`]).
//! - [`read_raw_file`]: any RAW format `rawler` decodes (CR2, CR3, NEF, ARW, RAF, ORF, RW2, PEF,
//!   DNG, ...; cargo feature `rawler`).
//! - [`dng`]: DNG files written by hdrkit — integer CFA frames (the virtual camera's) and the
//!   floating-point merged CFA, with the original metadata.
//!
//! A kernel here never touches files except through [`read_raw_file`] and [`dng`].
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod colour;
mod decode;
pub mod demosaic;
pub mod develop;
pub mod dng;
mod error;
mod frame;
pub mod merge;

pub use decode::{
    is_camera_raw, read_raw_file, read_raw_info, RawLayout, RawShotInfo, CAN_DECODE, RAW_EXTENSIONS,
};
pub use develop::{develop_bracket, develop_cfa, DevelopOptions, Developed, Order};
pub use error::{RawError, Result};
pub use frame::{Bayer, CfaColour, RawFrame, RawInfo};
pub use merge::{merge_raw, RawMergeOptions, RawMerged, RawNoise, RawNoiseSource};
