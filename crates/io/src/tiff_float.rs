//! Floating-point TIFF: 32-bit float RGB/grey in and out (also 64-bit float and 8/16-bit
//! integer TIFF in, integers mapped to [0, 1]).

use std::io::{BufReader, Cursor};
use std::path::Path;

use hdrkit_core::Radiance;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::{ColorType, TiffError};

use crate::atomic::write_atomic_with;
use crate::codes::dims_u32;
use crate::error::{no_panic, IoError, Result};

/// Reads the first image of a TIFF as radiance: 32- or 64-bit float samples as they are, 8- and
/// 16-bit unsigned integers divided by 255 or 65535 (no transfer curve is undone). Grey, grey+alpha,
/// RGB and RGBA are accepted; alpha is dropped. Compression and predictors (including the
/// floating-point predictor) are those of the `tiff` crate.
pub fn read_tiff_float(path: &Path) -> Result<Radiance> {
    let file = crate::inputs::open(path).map_err(|e| IoError::io(path, e))?;
    no_panic(path, "TIFF", || {
        let err = |e| tiff_error(path, e);
        let max = hdrkit_core::limits::Limits::current().max_bytes;
        let mut limits = Limits::default();
        limits.decoding_buffer_size = usize::try_from(max).unwrap_or(usize::MAX);
        limits.intermediate_buffer_size = usize::try_from(max).unwrap_or(usize::MAX);
        let mut dec = Decoder::new(BufReader::new(file))
            .map_err(err)?
            .with_limits(limits);
        let (w, h) = dec.dimensions().map_err(err)?;
        let (w, h) = (w as usize, h as usize);
        let (stored, keep) = match dec.colortype().map_err(err)? {
            ColorType::Gray(_) => (1, 1),
            ColorType::GrayA(_) => (2, 1),
            ColorType::RGB(_) => (3, 3),
            ColorType::RGBA(_) => (4, 3),
            other => {
                return Err(IoError::unsupported(
                    path,
                    format!("unsupported TIFF colour type {other:?}"),
                ))
            }
        };
        hdrkit_core::limits::check_image(w, h, stored, 4, "the image")
            .map_err(|e| IoError::decode(path, e.to_string()))?;
        let values: Vec<f32> = match dec.read_image().map_err(err)? {
            DecodingResult::F32(v) => v,
            DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
            DecodingResult::U8(v) => v.into_iter().map(|x| f32::from(x) / 255.0).collect(),
            DecodingResult::U16(v) => v.into_iter().map(|x| f32::from(x) / 65535.0).collect(),
            _ => {
                return Err(IoError::unsupported(
                    path,
                    "unsupported TIFF sample type (float, u8 or u16 expected)",
                ))
            }
        };
        if values.len() < w * h * stored {
            return Err(IoError::decode(
                path,
                "TIFF holds fewer samples than its size needs",
            ));
        }
        let data = if stored == keep {
            let mut v = values;
            v.truncate(w * h * keep);
            v
        } else {
            values
                .chunks_exact(stored)
                .take(w * h)
                .flat_map(|p| p[..keep].iter().copied())
                .collect()
        };
        Radiance::from_vec(w, h, keep, data).map_err(|e| IoError::decode(path, e.to_string()))
    })
}

fn tiff_error(path: &Path, e: TiffError) -> IoError {
    match e {
        TiffError::UnsupportedError(u) => {
            IoError::unsupported(path, format!("unsupported TIFF feature: {u}"))
        }
        TiffError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            IoError::decode(path, "the file is truncated")
        }
        TiffError::IoError(io) => IoError::decode(path, io.to_string()),
        TiffError::LimitsExceeded => {
            IoError::unsupported(path, "TIFF image too large (unsupported size)")
        }
        other => IoError::decode(path, other.to_string()),
    }
}

/// Writes a 1- or 3-channel image as an uncompressed 32-bit float TIFF (values as they are,
/// non-finite included), atomically.
pub fn write_tiff_float(path: &Path, img: &Radiance) -> Result<()> {
    use tiff::encoder::{colortype, TiffEncoder};
    let (w, h) = dims_u32(path, img.width(), img.height())?;
    let mut cur = Cursor::new(Vec::new());
    let err = |e: TiffError| IoError::encode(path, e.to_string());
    let mut enc = TiffEncoder::new(&mut cur).map_err(err)?;
    match img.channels() {
        1 => enc.write_image::<colortype::Gray32Float>(w, h, img.data()),
        3 => enc.write_image::<colortype::RGB32Float>(w, h, img.data()),
        c => {
            return Err(IoError::encode(
                path,
                format!("float TIFF output holds 1 or 3 channels, not {c}"),
            ))
        }
    }
    .map_err(err)?;
    let bytes = cur.into_inner();
    write_atomic_with(path, |out| {
        out.write_all(&bytes).map_err(|e| IoError::io(path, e))
    })
}
