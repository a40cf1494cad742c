//! Mono sensor frames: headerless `.raw` files and PNG/TIFF, with a declared code depth.
//!
//! A headerless frame is `height` rows of `width` samples, top row first, no padding: 1 byte per
//! sample for depths up to 8 bits, 2 bytes (little-endian unless `big_endian`) for 9 to 16 bits,
//! the code in the low bits (LSB-aligned, as machine-vision SDKs write Mono10/Mono12/Mono16
//! unpacked). Packed formats (Mono12p) are not read.
//!
//! Every error names the file (these functions return [`IoError`], whose variants all
//! carry the path).

use crate::IoError;
use hdrkit_core::{CodeData, CodeImage};
use std::path::Path;

/// How to read a mosaic file: the CLI's `--width/--height/--bits/--big-endian`.
///
/// `width`/`height` are required for headerless `.raw` files and, when given for PNG/TIFF,
/// checked against the file. `bits` is the declared code depth: `None` means 8 for `.raw` and the
/// container depth (8 or 16) for PNG/TIFF; a 12-bit sensor stored in a 16-bit PNG is read with
/// `bits: Some(12)` so that calibration tables and clipping use 4096 levels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MosaicFormat {
    /// Samples per row (required for `.raw`).
    pub width: Option<usize>,
    /// Rows (required for `.raw`).
    pub height: Option<usize>,
    /// Declared code depth, 1..=16 (default: 8 for `.raw`, the container's for PNG/TIFF).
    pub bits: Option<u8>,
    /// Two-byte `.raw` samples are big-endian (default little-endian).
    pub big_endian: bool,
}

fn decode_err(path: &Path, msg: impl Into<String>) -> IoError {
    IoError::Decode {
        path: path.to_path_buf(),
        msg: msg.into(),
    }
}

/// Bytes per sample of a headerless frame at `bits` (1 up to 8 bits, 2 for 9..=16).
pub fn raw_bytes_per_sample(bits: u8) -> usize {
    if bits <= 8 {
        1
    } else {
        2
    }
}

/// Reads a headerless little-endian mono frame of `width × height` samples at `bits` (1..=16)
/// bits: 1 byte per sample up to 8 bits, 2 bytes for 9..=16.
///
/// Fails, naming the file, when it cannot be read, when its size is not
/// `width · height · bytes_per_sample` (the message says which depth or width the size would fit,
/// when one does), or when a code exceeds `2^bits − 1` (the message gives the first such pixel).
pub fn read_raw(path: &Path, width: usize, height: usize, bits: u8) -> crate::Result<CodeImage> {
    read_raw_with(path, width, height, bits, false)
}

/// [`read_raw`] with the byte order of 2-byte samples chosen (`big_endian`).
pub fn read_raw_with(
    path: &Path,
    width: usize,
    height: usize,
    bits: u8,
    big_endian: bool,
) -> crate::Result<CodeImage> {
    let bytes = crate::inputs::read(path).map_err(|e| IoError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    decode_raw(&bytes, width, height, bits, big_endian).map_err(|m| decode_err(path, m))
}

/// Decodes a headerless frame held in memory (the rules of [`read_raw`]); the error is a message
/// without a file name.
pub fn decode_raw(
    bytes: &[u8],
    width: usize,
    height: usize,
    bits: u8,
    big_endian: bool,
) -> std::result::Result<CodeImage, String> {
    if !(1..=16).contains(&bits) {
        return Err(format!("raw bit depth {bits} is outside 1..=16"));
    }
    if width == 0 || height == 0 {
        return Err(format!("raw frame size {width}x{height} is empty"));
    }
    let bps = raw_bytes_per_sample(bits);
    // Checked: the size comes from the command line, and a wrapped product could match the file
    // (or, as `height × bps`, be a zero divisor below).
    let Some(size) = width.checked_mul(height).and_then(|n| n.checked_mul(bps)) else {
        return Err(format!(
            "a {width}x{height} {bits}-bit raw frame is more than {} bytes, the file has {}",
            usize::MAX,
            bytes.len()
        ));
    };
    let n = width * height;
    if bytes.len() != size {
        let mut msg = format!(
            "a {width}x{height} {bits}-bit raw frame is {} bytes ({bps} byte{} per sample), the file has {}",
            size,
            if bps == 1 { "" } else { "s" },
            bytes.len()
        );
        // Point at the likely mistake.
        let other = if bps == 1 { 2 } else { 1 };
        if n.checked_mul(other) == Some(bytes.len()) {
            msg += &format!(
                " — that is the size at {}",
                if other == 2 { "9..16 bits" } else { "8 bits" }
            );
        } else if bytes.len() % (height * bps) == 0 {
            msg += &format!(
                " — that would be {} samples per row",
                bytes.len() / (height * bps)
            );
        }
        return Err(msg);
    }
    let limit = (1u32 << bits) - 1;
    let data = if bps == 1 {
        CodeData::U8(bytes.to_vec())
    } else {
        let v: Vec<u16> = bytes
            .chunks_exact(2)
            .map(|b| {
                if big_endian {
                    u16::from_be_bytes([b[0], b[1]])
                } else {
                    u16::from_le_bytes([b[0], b[1]])
                }
            })
            .collect();
        CodeData::U16(v)
    };
    if u32::from(data.max()) > limit {
        let i = (0..n)
            .find(|&i| u32::from(data.get(i)) > limit)
            .unwrap_or(0);
        return Err(format!(
            "code {} at pixel ({}, {}) is above the declared {bits}-bit range (max {limit}){}",
            data.get(i),
            i % width,
            i / width,
            if bps == 2 && !big_endian {
                "; wrong depth, or big-endian samples?"
            } else {
                "; wrong depth?"
            }
        ));
    }
    CodeImage::new(width, height, 1, bits, data).map_err(|e| e.to_string())
}

/// Writes `img` (one channel) as a headerless frame with the layout [`read_raw_with`] reads:
/// 1 byte per sample up to 8 bits, 2 bytes (little- or big-endian) above.
pub fn write_raw(path: &Path, img: &CodeImage, big_endian: bool) -> crate::Result<()> {
    if img.channels() != 1 {
        return Err(IoError::Encode {
            path: path.to_path_buf(),
            msg: format!("a raw frame has one channel, this image {}", img.channels()),
        });
    }
    let bytes: Vec<u8> = match (img.data(), raw_bytes_per_sample(img.bits())) {
        (CodeData::U8(v), 1) => v.clone(),
        (d, 1) => (0..d.len()).map(|i| d.get(i) as u8).collect(),
        (d, _) => (0..d.len())
            .flat_map(|i| {
                let c = d.get(i);
                if big_endian {
                    c.to_be_bytes()
                } else {
                    c.to_le_bytes()
                }
            })
            .collect(),
    };
    crate::write_atomic_bytes(path, &bytes)
}

/// Whether `path` names a headerless frame (`.raw` or `.bin`, any case).
pub fn is_raw_path(path: &Path) -> bool {
    path.extension()
        .map(|e| e.eq_ignore_ascii_case("raw") || e.eq_ignore_ascii_case("bin"))
        .unwrap_or(false)
}

/// Reads a one-channel sensor frame (a polarization mosaic, or one angle file of a set): a
/// headerless `.raw`/`.bin` with `fmt`'s size, depth and byte order, or a PNG/TIFF through
/// [`read_codes`](crate::read_codes) whose codes are then declared at `fmt.bits`.
///
/// Fails, naming the file, for a `.raw` without width and height, an image with more than one
/// channel (a mosaic is a single plane of sensor samples), a size that differs from a given
/// width/height, or codes above the declared depth.
pub fn read_mosaic(path: &Path, fmt: &MosaicFormat) -> crate::Result<CodeImage> {
    if is_raw_path(path) {
        let (Some(w), Some(h)) = (fmt.width, fmt.height) else {
            return Err(IoError::Unsupported {
                path: path.to_path_buf(),
                msg: "a headerless raw frame needs its width and height (--width, --height)".into(),
            });
        };
        return read_raw_with(path, w, h, fmt.bits.unwrap_or(8), fmt.big_endian);
    }
    let img = crate::read_codes(path)?;
    if img.channels() != 1 {
        return Err(decode_err(
            path,
            format!(
                "a sensor mosaic has one channel, this image has {} (save the raw frame, not a \
                 demosaiced picture)",
                img.channels()
            ),
        ));
    }
    for (given, got, what) in [
        (fmt.width, img.width(), "width"),
        (fmt.height, img.height(), "height"),
    ] {
        if let Some(g) = given {
            if g != got {
                return Err(decode_err(
                    path,
                    format!("the image {what} is {got}, {g} was given"),
                ));
            }
        }
    }
    match fmt.bits {
        Some(b) if b != img.bits() => {
            if b > img.bits() {
                return Err(decode_err(
                    path,
                    format!(
                        "{b}-bit codes do not fit this {}-bit image container",
                        img.bits()
                    ),
                ));
            }
            img.with_bits(b)
                .map_err(|e| decode_err(path, e.to_string()))
        }
        _ => Ok(img),
    }
}

/// The polarization angles of a per-angle frame set, in the order [`read_angle_set`] takes them.
pub const ANGLE_SET_DEG: [u32; 4] = [0, 45, 90, 135];

/// Reads four per-angle frames (0°, 45°, 90°, 135°, in that order) as one set: each file is
/// already one angle plane (e.g. `polarization_hdr_xie2023/window/<µs>_<angle>.raw`, 1224×1024
/// 8-bit, still Bayer RGGB). Each is read by [`read_mosaic`] with `fmt`; fails, naming the file,
/// when one cannot be read or differs from the 0° frame in size or depth.
pub fn read_angle_set(paths: [&Path; 4], fmt: &MosaicFormat) -> crate::Result<[CodeImage; 4]> {
    let planes = [
        read_mosaic(paths[0], fmt)?,
        read_mosaic(paths[1], fmt)?,
        read_mosaic(paths[2], fmt)?,
        read_mosaic(paths[3], fmt)?,
    ];
    for (i, p) in planes.iter().enumerate().skip(1) {
        let a = &planes[0];
        if (p.width(), p.height(), p.bits()) != (a.width(), a.height(), a.bits()) {
            return Err(decode_err(
                paths[i],
                format!(
                    "this {}° frame is {}x{} at {} bits, the 0° frame {} is {}x{} at {} bits",
                    ANGLE_SET_DEG[i],
                    p.width(),
                    p.height(),
                    p.bits(),
                    paths[0].display(),
                    a.width(),
                    a.height(),
                    a.bits()
                ),
            ));
        }
    }
    Ok(planes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_whose_byte_count_overflows_are_refused() {
        // Found by the fuzz harness (crates/fuzz/regressions/polar_raw): height × 2 bytes
        // wrapped to 0 and the size hint divided by it.
        let e = decode_raw(&[0; 4], 1, 1 << (usize::BITS - 1), 12, false).unwrap_err();
        assert!(
            e.contains("more than") && e.contains("the file has 4"),
            "{e}"
        );
        let e = decode_raw(&[0; 4], usize::MAX, 3, 8, false).unwrap_err();
        assert!(e.contains("more than"), "{e}");
        // A product that fits still gets the usual size message.
        let e = decode_raw(&[0; 4], 1 << 20, 1 << 20, 8, false).unwrap_err();
        assert!(e.contains("the file has 4"), "{e}");
    }

    #[test]
    fn decodes_both_byte_orders() {
        let le = [0x34, 0x12, 0xff, 0x0f];
        let a = decode_raw(&le, 2, 1, 13, false).unwrap();
        assert_eq!((a.code(0, 0), a.code(1, 0), a.bits()), (0x1234, 0x0fff, 13));
        let b = decode_raw(&[0x12, 0x34, 0x0f, 0xff], 2, 1, 16, true).unwrap();
        assert_eq!((b.code(0, 0), b.code(1, 0)), (0x1234, 0x0fff));
        let c = decode_raw(&[1, 2, 3, 4, 5, 6], 3, 2, 8, false).unwrap();
        assert_eq!((c.width(), c.height(), c.code(4, 0)), (3, 2, 5));
        assert!(matches!(c.data(), CodeData::U8(_)));
    }

    #[test]
    fn size_and_depth_errors_explain() {
        let e = decode_raw(&[0; 8], 2, 2, 8, false).unwrap_err();
        assert!(
            e.contains("4 bytes") && e.contains("has 8") && e.contains("9..16 bits"),
            "{e}"
        );
        let e = decode_raw(&[0; 6], 3, 2, 12, false).unwrap_err();
        assert!(e.contains("12 bytes") && e.contains("8 bits"), "{e}");
        let e = decode_raw(&[0; 15], 2, 5, 8, false).unwrap_err();
        assert!(e.contains("would be 3 samples per row"), "{e}");
        let e = decode_raw(&[0, 0, 0, 0x10], 2, 1, 12, false).unwrap_err();
        assert!(
            e.contains("code 4096 at pixel (1, 0)") && e.contains("12-bit"),
            "{e}"
        );
        let e = decode_raw(&[200, 0], 2, 1, 7, false).unwrap_err();
        assert!(e.contains("code 200 at pixel (0, 0)"), "{e}");
        assert!(decode_raw(&[0; 2], 1, 1, 17, false)
            .unwrap_err()
            .contains("1..=16"));
        assert!(decode_raw(&[], 0, 1, 8, false)
            .unwrap_err()
            .contains("empty"));
    }
}
