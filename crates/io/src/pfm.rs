//! PFM (Portable Float Map): `PF` (RGB) and `Pf` (grey) float32 images.
//!
//! Reader: the header tokens (`PF`/`Pf`, width, height, scale) may be separated by any
//! whitespace; exactly one whitespace byte follows the scale. A negative scale means
//! little-endian data, a positive one big-endian; its magnitude is ignored (values are returned as
//! stored, as most readers do). Scanlines are stored bottom-to-top and returned top-down.
//! Non-finite values are legal and returned as they are. Truncated data is an error.
//!
//! Writer: `PF`/`Pf`, `W H`, scale `-1.0` (little-endian), rows bottom-to-top, every value as is
//! (NaN and ±∞ included; use [`crate::ensure_finite`] first if they must not occur).

use std::path::Path;

use hdrkit_core::Radiance;

use crate::atomic::write_atomic_with;
use crate::error::{FormatError, IoError, Result};

/// Reads a PFM file (see the [module docs](self)).
pub fn read_pfm(path: &Path) -> Result<Radiance> {
    let bytes = crate::inputs::read(path).map_err(|e| IoError::io(path, e))?;
    decode(&bytes).map_err(|e| e.at(path))
}

/// Writes a 1- or 3-channel image as PFM, little-endian, atomically.
pub fn write_pfm(path: &Path, img: &Radiance) -> Result<()> {
    let bytes = encode(img).map_err(|m| IoError::encode(path, m))?;
    write_atomic_with(path, |w| {
        w.write_all(&bytes).map_err(|e| IoError::io(path, e))
    })
}

fn corrupt(msg: impl Into<String>) -> FormatError {
    FormatError::Corrupt(msg.into())
}

/// Next whitespace-separated token at or after `*pos`.
fn token<'a>(data: &'a [u8], pos: &mut usize) -> Option<&'a str> {
    while *pos < data.len() && data[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    let start = *pos;
    while *pos < data.len() && !data[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    if start == *pos || *pos - start > 64 {
        return None;
    }
    std::str::from_utf8(&data[start..*pos]).ok()
}

pub(crate) fn decode(data: &[u8]) -> std::result::Result<Radiance, FormatError> {
    let channels = match data.get(..2) {
        Some(b"PF") => 3,
        Some(b"Pf") => 1,
        _ => return Err(corrupt("not a PFM file (no 'PF' or 'Pf' signature)")),
    };
    if !data.get(2).is_some_and(|b| b.is_ascii_whitespace()) {
        return Err(corrupt(
            "not a PFM file (no whitespace after the signature)",
        ));
    }
    let mut pos = 2;
    let mut num = |what: &str| {
        token(data, &mut pos)
            .ok_or_else(|| corrupt(format!("truncated or bad PFM header: no {what}")))
    };
    let w = num("width")?;
    let h = num("height")?;
    let s = num("scale")?;
    let width: usize = w
        .parse()
        .map_err(|_| corrupt(format!("bad PFM width {w:?}")))?;
    let height: usize = h
        .parse()
        .map_err(|_| corrupt(format!("bad PFM height {h:?}")))?;
    let scale: f64 = s
        .parse()
        .map_err(|_| corrupt(format!("bad PFM scale {s:?}")))?;
    if width == 0 || height == 0 {
        return Err(corrupt(format!("bad PFM size {width}x{height}")));
    }
    if scale == 0.0 || !scale.is_finite() {
        return Err(corrupt(format!(
            "bad PFM scale {s:?} (must be non-zero and finite)"
        )));
    }
    let little = scale < 0.0;
    if !data.get(pos).is_some_and(|b| b.is_ascii_whitespace()) {
        return Err(corrupt(
            "truncated PFM header (no whitespace after the scale)",
        ));
    }
    pos += 1;
    let row_len = width
        .checked_mul(channels)
        .ok_or_else(|| corrupt("PFM size overflows"))?;
    let need = row_len
        .checked_mul(height)
        .and_then(|n| n.checked_mul(4))
        .ok_or_else(|| corrupt("PFM size overflows"))?;
    let body = &data[pos..];
    if body.len() < need {
        return Err(corrupt(format!(
            "truncated: {width}x{height} PFM needs {need} data bytes, the file has {}",
            body.len()
        )));
    }
    hdrkit_core::limits::check_image(width, height, channels, 4, "the header")
        .map_err(|e| corrupt(e.to_string()))?;
    let mut out = vec![0f32; row_len * height];
    for (i, src) in body[..need].chunks_exact(row_len * 4).enumerate() {
        let dst = &mut out[(height - 1 - i) * row_len..(height - i) * row_len];
        for (d, b) in dst.iter_mut().zip(src.chunks_exact(4)) {
            let b = [b[0], b[1], b[2], b[3]];
            *d = if little {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            };
        }
    }
    Radiance::from_vec(width, height, channels, out).map_err(|e| corrupt(e.to_string()))
}

pub(crate) fn encode(img: &Radiance) -> std::result::Result<Vec<u8>, String> {
    let (w, h, c) = (img.width(), img.height(), img.channels());
    let magic = match c {
        3 => "PF",
        1 => "Pf",
        _ => return Err(format!("PFM holds 1 (grey) or 3 channels, not {c}")),
    };
    if w == 0 || h == 0 {
        return Err(format!("cannot store a {w}x{h} image"));
    }
    let mut out = Vec::with_capacity(32 + img.data().len() * 4);
    out.extend_from_slice(format!("{magic}\n{w} {h}\n-1.0\n").as_bytes());
    for y in (0..h).rev() {
        for v in img.row(y) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn big_endian_and_odd_whitespace() {
        let mut f = b"Pf\t2\r\n\n 2   \n1.0\n".to_vec();
        for v in [1.0f32, 2.0, 3.0, 4.0] {
            f.extend_from_slice(&v.to_be_bytes());
        }
        let img = decode(&f).unwrap();
        assert_eq!(img.data(), &[3.0, 4.0, 1.0, 2.0]);
        assert!(decode(&f[..f.len() - 1]).is_err());
        assert!(decode(b"PF 2 2 0\n").is_err());
        assert!(decode(b"P6 2 2 255\n").is_err());
    }

    #[test]
    fn mutated_files_never_panic() {
        let img = Radiance::from_vec(5, 4, 3, (0..60).map(|i| i as f32).collect()).unwrap();
        let base = encode(&img).unwrap();
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..3000 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let mut f = base.clone();
            let i = (seed as usize) % 16;
            f[i] = (seed >> 32) as u8;
            if seed % 3 == 0 {
                f.truncate((seed >> 40) as usize % f.len());
            }
            let _ = decode(&f);
        }
    }
}
