//! Radiance RGBE (`.hdr`, `.pic`): hdrkit's own reader and writer.
//!
//! # Reader
//! - Header: text lines up to the first empty line, in any order. The file must contain some line
//!   starting with `#?` (normally `#?RADIANCE` or `#?RGBE`, not necessarily the first line) or a
//!   `FORMAT=32-bit_rle_rgbe`/`FORMAT=32-bit_rle_xyze` line; otherwise it is "not a Radiance file".
//!   Other `FORMAT=` values are unsupported. A trailing `\r` on header lines is ignored.
//! - `FORMAT=32-bit_rle_xyze`: the CIE XYZ values are converted to linear RGB with Rec. 709/sRGB
//!   primaries and an **equal-energy white** (Radiance's own convention: XYZ = (1,1,1) ↔ RGB =
//!   (1,1,1)), so that a grey scene stays grey; no chromatic adaptation to D65 is made.
//! - `EXPOSURE=` lines (stored value = original × exposure) are **ignored**: pixel values are
//!   returned as stored, like OpenCV and image-rs do. Divide by the product of the EXPOSURE values
//!   yourself if you need the "original" values.
//! - Resolution line: all 8 orientations (`-Y H +X W` standard, `+Y`, `-X`, and the column-major
//!   `±X W ±Y H` forms) are accepted and reoriented to rows top→bottom, columns left→right
//!   (Radiance's Y axis points up, so `-Y` = first scanline at the top).
//! - Scanlines: new-style RLE (`2, 2, hi, lo` marker, four channel planes), flat RGBE, and
//!   old-style RLE (`1, 1, 1, n` repeats the previous pixel `n` times; consecutive repeat codes
//!   shift `n` left by 8 more bits each). Whether a scanline is new-style is decided per
//!   scanline, as Radiance does. Truncated or corrupt data is an error naming the file.
//! - Decoding: `c = M · 2^(E − 136)` (E = 0 → 0), **without** Ward's `+0.5`: this is what the
//!   image-rs reference decodings use, and values RGBE holds exactly (integers up to 255, …)
//!   round-trip exactly.
//!
//! # Writer
//! `#?RADIANCE`, `FORMAT=32-bit_rle_rgbe`, `SOFTWARE=hdrkit`, `-Y H +X W`; new-style RLE for
//! 8 ≤ W ≤ 32767, flat pixels otherwise. Grey images are written as R = G = B. Each component is
//! first made representable: negative values (−∞ included) are refused, since RGBE has no sign
//! and they would silently become 0; NaN becomes 0 (callers refuse non-finite maps unless asked
//! to keep them); values above the largest
//! RGBE value 255 · 2^119 ≈ 1.69e38, including +∞, become that value. Mantissas are rounded to
//! nearest (relative error ≤ half a step, i.e. ≤ 1/256 of the pixel's largest component) and kept
//! ≤ 255; a pixel whose largest component is below 1e-32 is stored as zero.

use std::path::Path;

use hdrkit_core::Radiance;

use crate::atomic::write_atomic_with;
use crate::error::{FormatError, IoError, Result};

/// Largest value an RGBE pixel can hold: mantissa 255, exponent byte 255.
pub const RGBE_MAX: f32 = 255.0 * (1u128 << 119) as f32;

/// Reads a Radiance RGBE file (see the [module docs](self) for what is accepted).
pub fn read_hdr(path: &Path) -> Result<Radiance> {
    let bytes = crate::inputs::read(path).map_err(|e| IoError::io(path, e))?;
    decode(&bytes).map_err(|e| e.at(path))
}

/// Writes a 1- or 3-channel image as a Radiance RGBE file, atomically (see the
/// [module docs](self) for the encoding and its treatment of negative and non-finite values).
pub fn write_hdr(path: &Path, img: &Radiance) -> Result<()> {
    crate::check_output(path)?;
    let bytes = encode(img).map_err(|m| IoError::encode(path, m))?;
    write_atomic_with(path, |w| {
        w.write_all(&bytes).map_err(|e| IoError::io(path, e))
    })
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum PixelFormat {
    Rgbe,
    Xyze,
}

/// One axis of the resolution line: which axis, and whether it runs in the negative direction.
#[derive(Clone, Copy)]
struct Axis {
    is_y: bool,
    negative: bool,
    len: usize,
}

fn corrupt(msg: impl Into<String>) -> FormatError {
    FormatError::Corrupt(msg.into())
}

/// Splits off one `\n`-terminated line starting at `*pos` (without the `\n` or a trailing `\r`).
fn next_line<'a>(data: &'a [u8], pos: &mut usize) -> Option<&'a [u8]> {
    let rest = &data[*pos..];
    let end = rest.iter().position(|&b| b == b'\n')?;
    *pos += end + 1;
    let line = &rest[..end];
    Some(line.strip_suffix(b"\r").unwrap_or(line))
}

fn parse_axis(sign_axis: &str, len: &str) -> Option<Axis> {
    let b = sign_axis.as_bytes();
    if b.len() != 2 {
        return None;
    }
    let negative = match b[0] {
        b'-' => true,
        b'+' => false,
        _ => return None,
    };
    let is_y = match b[1] {
        b'Y' => true,
        b'X' => false,
        _ => return None,
    };
    let len: usize = len.parse().ok()?;
    Some(Axis {
        is_y,
        negative,
        len,
    })
}

/// Decodes a whole Radiance file held in memory.
pub(crate) fn decode(data: &[u8]) -> std::result::Result<Radiance, FormatError> {
    const MAX_HEADER: usize = 1 << 20;
    let mut pos = 0;
    let mut signature = false;
    let mut format = None;
    loop {
        if pos > MAX_HEADER {
            return Err(corrupt(
                "not a Radiance file (no end of header in the first MiB)",
            ));
        }
        let line = next_line(data, &mut pos).ok_or_else(|| {
            corrupt("not a Radiance file, or truncated header (no empty line ends it)")
        })?;
        if line.is_empty() {
            break;
        }
        if line.starts_with(b"#?") {
            signature = true;
        } else if let Some(v) = line.strip_prefix(b"FORMAT=") {
            let v = String::from_utf8_lossy(v);
            format = Some(match v.trim() {
                "32-bit_rle_rgbe" => PixelFormat::Rgbe,
                "32-bit_rle_xyze" => PixelFormat::Xyze,
                other => {
                    return Err(FormatError::Unsupported(format!(
                        "unsupported Radiance pixel format {other:?}"
                    )))
                }
            });
        }
    }
    if !signature && format.is_none() {
        return Err(corrupt(
            "not a Radiance file (no '#?' signature line and no FORMAT=32-bit_rle_rgbe line)",
        ));
    }
    let format = format.unwrap_or(PixelFormat::Rgbe);
    let res = next_line(data, &mut pos).ok_or_else(|| corrupt("truncated: no resolution line"))?;
    let res = String::from_utf8_lossy(res);
    let tok: Vec<&str> = res.split_whitespace().collect();
    let bad_res = || corrupt(format!("bad resolution line {:?}", res.trim()));
    if tok.len() != 4 {
        return Err(bad_res());
    }
    let major = parse_axis(tok[0], tok[1]).ok_or_else(bad_res)?;
    let minor = parse_axis(tok[2], tok[3]).ok_or_else(bad_res)?;
    if major.is_y == minor.is_y {
        return Err(bad_res());
    }
    const MAX_SIDE: usize = 1 << 24;
    if major.len == 0 || minor.len == 0 || major.len > MAX_SIDE || minor.len > MAX_SIDE {
        return Err(corrupt(format!(
            "unreasonable image size in resolution line {:?}",
            res.trim()
        )));
    }
    let (width, height) = if major.is_y {
        (minor.len, major.len)
    } else {
        (major.len, minor.len)
    };
    hdrkit_core::limits::check_image(width, height, 3, 4, "the resolution line")
        .map_err(|e| corrupt(e.to_string()))?;
    let pixels = width * height;
    let standard = major.is_y && major.negative && !minor.negative;

    // Scanlines are decoded in file order into a buffer that grows with the data actually
    // decoded — reserved up front only when the declared size is plausible for the bytes at
    // hand — so a corrupt or hostile header cannot take gigabytes for a tiny file.
    let body = &data[pos..];
    let (nscan, slen) = (major.len, minor.len);
    let mut decoded: Vec<f32> = Vec::with_capacity(if pixels <= body.len().saturating_mul(64) {
        pixels * 3
    } else {
        0
    });
    let table = exponent_table();
    let mut scan = vec![0u8; slen * 4];
    let mut dec = ScanDecoder {
        data: body,
        pos: 0,
        prev: None,
    };
    for s in 0..nscan {
        dec.scanline(&mut scan)
            .map_err(|m| corrupt(format!("{m} (scanline {} of {nscan})", s + 1)))?;
        decoded.extend(scan.chunks_exact(4).flat_map(|p| rgbe_to_f32(p, &table)));
    }
    let mut out = if standard {
        decoded
    } else {
        // Reorient to rows top→bottom, columns left→right.
        let mut out = vec![0.0; pixels * 3];
        for (s, line) in decoded.chunks_exact(slen * 3).enumerate() {
            for (p, px) in line.chunks_exact(3).enumerate() {
                let (x, y) = if major.is_y {
                    let y = if major.negative { s } else { height - 1 - s };
                    let x = if minor.negative { width - 1 - p } else { p };
                    (x, y)
                } else {
                    let x = if major.negative { width - 1 - s } else { s };
                    let y = if minor.negative { p } else { height - 1 - p };
                    (x, y)
                };
                let i = (y * width + x) * 3;
                out[i..i + 3].copy_from_slice(px);
            }
        }
        out
    };
    if format == PixelFormat::Xyze {
        let m = xyz_to_rgb_equal_energy();
        for p in out.chunks_exact_mut(3) {
            let (x, y, z) = (p[0], p[1], p[2]);
            for (c, row) in p.iter_mut().zip(m.iter()) {
                *c = row[0] * x + row[1] * y + row[2] * z;
            }
        }
    }
    Radiance::from_vec(width, height, 3, out).map_err(|e| corrupt(e.to_string()))
}

/// `2^(e − 136)` for each exponent byte (0 for e = 0).
fn exponent_table() -> [f32; 256] {
    let mut t = [0f32; 256];
    for (e, v) in t.iter_mut().enumerate().skip(1) {
        *v = (2f64).powi(e as i32 - 136) as f32;
    }
    t
}

#[inline]
fn rgbe_to_f32(p: &[u8], table: &[f32; 256]) -> [f32; 3] {
    let f = table[p[3] as usize];
    [p[0] as f32 * f, p[1] as f32 * f, p[2] as f32 * f]
}

struct ScanDecoder<'a> {
    data: &'a [u8],
    pos: usize,
    /// Last pixel decoded, the source of old-style repeat codes.
    prev: Option<[u8; 4]>,
}

impl ScanDecoder<'_> {
    fn byte(&mut self) -> std::result::Result<u8, String> {
        let b = *self
            .data
            .get(self.pos)
            .ok_or("truncated: the pixel data ends early")?;
        self.pos += 1;
        Ok(b)
    }

    /// Decodes one scanline of `scan.len() / 4` RGBE pixels.
    fn scanline(&mut self, scan: &mut [u8]) -> std::result::Result<(), String> {
        let len = scan.len() / 4;
        let d = &self.data[self.pos.min(self.data.len())..];
        if (8..=0x7fff).contains(&len) && d.len() >= 4 && d[0] == 2 && d[1] == 2 && d[2] & 0x80 == 0
        {
            let marked = (d[2] as usize) << 8 | d[3] as usize;
            if marked != len {
                return Err(format!(
                    "RLE scanline length {marked} does not match the width {len}"
                ));
            }
            self.pos += 4;
            for c in 0..4 {
                let mut x = 0;
                while x < len {
                    let n = self.byte()? as usize;
                    if n > 128 {
                        let n = n - 128;
                        let v = self.byte()?;
                        if x + n > len {
                            return Err("corrupt RLE run overruns the scanline".into());
                        }
                        for px in scan[x * 4..(x + n) * 4].chunks_exact_mut(4) {
                            px[c] = v;
                        }
                        x += n;
                    } else {
                        if n == 0 || x + n > len {
                            return Err("corrupt RLE literal count".into());
                        }
                        let src = self
                            .data
                            .get(self.pos..self.pos + n)
                            .ok_or("truncated: the pixel data ends early")?;
                        for (px, &v) in scan[x * 4..(x + n) * 4].chunks_exact_mut(4).zip(src) {
                            px[c] = v;
                        }
                        self.pos += n;
                        x += n;
                    }
                }
            }
            let last = &scan[(len - 1) * 4..];
            self.prev = Some([last[0], last[1], last[2], last[3]]);
            return Ok(());
        }
        // Flat pixels, possibly with old-style repeat codes.
        let mut x = 0;
        let mut shift = 0u32;
        while x < len {
            let px: [u8; 4] = self
                .data
                .get(self.pos..self.pos + 4)
                .ok_or("truncated: the pixel data ends early")?
                .try_into()
                .expect("4 bytes");
            self.pos += 4;
            if px[0] == 1 && px[1] == 1 && px[2] == 1 {
                if shift > 24 {
                    return Err("corrupt old-style RLE: too many consecutive repeat codes".into());
                }
                let n = (px[3] as usize) << shift;
                let prev = self
                    .prev
                    .ok_or("corrupt old-style RLE: repeat code before any pixel")?;
                if x + n > len {
                    return Err("corrupt old-style RLE run overruns the scanline".into());
                }
                for q in scan[x * 4..(x + n) * 4].chunks_exact_mut(4) {
                    q.copy_from_slice(&prev);
                }
                x += n;
                shift += 8;
            } else {
                scan[x * 4..x * 4 + 4].copy_from_slice(&px);
                self.prev = Some(px);
                x += 1;
                shift = 0;
            }
        }
        Ok(())
    }
}

/// XYZ → linear RGB for Rec. 709 primaries with an equal-energy white point (x = y = 1/3).
fn xyz_to_rgb_equal_energy() -> [[f32; 3]; 3] {
    let m = crate::color::rgb_to_xyz(
        [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]],
        [1.0 / 3.0, 1.0 / 3.0],
    );
    let inv = crate::color::invert3(m).expect("Rec. 709 primaries are independent");
    inv.map(|r| r.map(|v| v as f32))
}

/// Encodes an image as a complete Radiance file.
pub(crate) fn encode(img: &Radiance) -> std::result::Result<Vec<u8>, String> {
    let (w, h, c) = (img.width(), img.height(), img.channels());
    if c != 1 && c != 3 {
        return Err(format!(
            "Radiance RGBE holds 1 (grey) or 3 channels, not {c}"
        ));
    }
    if w == 0 || h == 0 {
        return Err(format!("cannot store a {w}x{h} image"));
    }
    // RGBE has no sign: a negative value would silently become 0.
    if let Some(i) = img.data().iter().position(|&v| v < 0.0) {
        let px = i / c;
        return Err(format!(
            "Radiance RGBE cannot store the negative value {} at pixel ({}, {}); clamp the map \
             or write .exr, .pfm or .tif",
            img.data()[i],
            px % w,
            px / w
        ));
    }
    let mut out = Vec::with_capacity(64 + w * h * 4);
    out.extend_from_slice(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nSOFTWARE=hdrkit\n\n");
    out.extend_from_slice(format!("-Y {h} +X {w}\n").as_bytes());
    let rle = (8..=0x7fff).contains(&w);
    let mut planes = vec![0u8; 4 * w];
    for y in 0..h {
        let row = img.row(y);
        if rle {
            let (pr, rest) = planes.split_at_mut(w);
            let (pg, rest) = rest.split_at_mut(w);
            let (pb, pe) = rest.split_at_mut(w);
            for x in 0..w {
                let p = if c == 3 {
                    [row[3 * x], row[3 * x + 1], row[3 * x + 2]]
                } else {
                    [row[x]; 3]
                };
                let q = float_to_rgbe(p);
                (pr[x], pg[x], pb[x], pe[x]) = (q[0], q[1], q[2], q[3]);
            }
            out.extend_from_slice(&[2, 2, (w >> 8) as u8, (w & 0xff) as u8]);
            for plane in planes.chunks_exact(w) {
                rle_plane(plane, &mut out);
            }
        } else {
            for x in 0..w {
                let p = if c == 3 {
                    [row[3 * x], row[3 * x + 1], row[3 * x + 2]]
                } else {
                    [row[x]; 3]
                };
                out.extend_from_slice(&float_to_rgbe(p));
            }
        }
    }
    Ok(out)
}

/// One pixel to RGBE (see the module docs for clamping and rounding).
pub(crate) fn float_to_rgbe(p: [f32; 3]) -> [u8; 4] {
    let c = p.map(|v| {
        if v > 0.0 {
            f64::from(v.min(RGBE_MAX))
        } else {
            0.0
        }
    }); // NaN → 0
    let v = c[0].max(c[1]).max(c[2]);
    if v < 1e-32 {
        return [0; 4];
    }
    // v = m · 2^e with m in [0.5, 1): e = unbiased exponent of v + 1 (v is a normal f64).
    let mut e = ((v.to_bits() >> 52) & 0x7ff) as i32 - 1022;
    let mut scale = (2f64).powi(8 - e);
    if (v * scale).round() >= 256.0 {
        e += 1;
        scale *= 0.5;
    }
    // Clamping to RGBE_MAX < 2^127 keeps e ≤ 127, so the exponent byte is at most 255.
    let e8 = (e + 128).clamp(1, 255) as u8;
    let m = c.map(|x| (x * scale).round().min(255.0) as u8);
    [m[0], m[1], m[2], e8]
}

/// Run-length encodes one channel plane of a new-style scanline: runs of ≥ 4 equal bytes (at
/// most 127) as `128 + n, byte`, everything else as literal packets of at most 128 bytes.
fn rle_plane(src: &[u8], out: &mut Vec<u8>) {
    let n = src.len();
    let mut i = 0;
    while i < n {
        // Find the next run of at least 4 equal bytes at or after i.
        let mut start = i;
        let mut run = 0;
        while start < n {
            let b = src[start];
            let mut j = start + 1;
            while j < n && src[j] == b && j - start < 127 {
                j += 1;
            }
            if j - start >= 4 {
                run = j - start;
                break;
            }
            start = j;
        }
        let lit_end = if run > 0 { start } else { n };
        while i < lit_end {
            let k = (lit_end - i).min(128);
            out.push(k as u8);
            out.extend_from_slice(&src[i..i + k]);
            i += k;
        }
        if run > 0 {
            out.push((128 + run) as u8);
            out.push(src[start]);
            i = start + run;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode_px(q: [u8; 4]) -> [f32; 3] {
        rgbe_to_f32(&q, &exponent_table())
    }

    #[test]
    fn pixel_round_trip_and_limits() {
        assert_eq!(float_to_rgbe([1.0, 0.5, 0.0]), [128, 64, 0, 129]);
        assert_eq!(decode_px([128, 64, 0, 129]), [1.0, 0.5, 0.0]);
        assert_eq!(float_to_rgbe([0.0; 3]), [0; 4]);
        assert_eq!(float_to_rgbe([f32::NAN, -1.0, f32::NEG_INFINITY]), [0; 4]);
        assert_eq!(float_to_rgbe([f32::INFINITY, 0.0, 0.0]), [255, 0, 0, 255]);
        assert_eq!(decode_px([255, 0, 0, 255])[0], RGBE_MAX);
        assert_eq!(float_to_rgbe([f32::MAX; 3]), [255, 255, 255, 255]);
        // 255.9 would round to a mantissa of 256: the exponent is bumped instead of wrapping.
        let q = float_to_rgbe([255.9, 1.0, 0.0]);
        assert_eq!(q, [128, 1, 0, 137]);
        for v in [1e-30f32, 3.7e-5, 0.123, 1.0, 7.77, 1234.5, 6.0e37] {
            let d = decode_px(float_to_rgbe([v, v / 3.0, v / 100.0]));
            assert!((d[0] - v).abs() <= v / 256.0 * 1.0001, "{v} -> {d:?}");
            assert!((d[1] - v / 3.0).abs() <= v / 256.0 * 1.0001, "{v} -> {d:?}");
        }
    }

    #[test]
    fn rle_plane_packets() {
        let mut out = Vec::new();
        rle_plane(&[5; 300], &mut out);
        assert_eq!(out, vec![255, 5, 255, 5, 128 + 46, 5]);
        out.clear();
        rle_plane(&[1, 2, 3, 3, 3, 3, 3, 4, 4], &mut out);
        assert_eq!(out, vec![2, 1, 2, 128 + 5, 3, 2, 4, 4]);
        out.clear();
        let lit: Vec<u8> = (0..200).map(|i| i as u8).collect();
        rle_plane(&lit, &mut out);
        assert_eq!(out[0], 128);
        assert_eq!(out[129], 72);
        assert_eq!(out.len(), 202);
    }

    /// Deterministic mutation fuzzing: decoding damaged files returns, never panics.
    #[test]
    fn declared_sizes_take_no_memory_until_the_data_is_there() {
        // Every orientation: a tiny file claiming 10⁵ × 10⁵ pixels, or 4112 × 4112 (within the
        // limits), is an error after reading the few bytes it has, not an allocation abort.
        for res in [
            "+Y 100000 +X 100000",
            "-Y 100000 +X 100000",
            "+X 100000 -Y 100000",
        ] {
            let f = format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n{res}\n\x02\x02\x00\x10");
            let e = decode(f.as_bytes())
                .unwrap_err()
                .at(Path::new("t.hdr"))
                .to_string();
            assert!(e.contains("limit"), "{res}: {e}");
        }
        for res in ["+Y 4112 -X 4112", "-X 4112 +Y 4112"] {
            let f = format!("#?RADIANCE\n\n{res}\n\x02\x02\x10\x10");
            let e = decode(f.as_bytes())
                .unwrap_err()
                .at(Path::new("t.hdr"))
                .to_string();
            assert!(e.contains("truncated"), "{res}: {e}");
        }
    }

    #[test]
    fn mutated_files_never_panic() {
        let img = Radiance::from_vec(
            20,
            6,
            3,
            (0..360)
                .map(|i| (i as f32 * 0.1).sin().abs() * 50.0)
                .collect(),
        )
        .unwrap();
        let mut flat = b"#?RADIANCE\n\n-Y 3 +X 4\n".to_vec();
        for k in 0..12u8 {
            let px = if k % 3 == 1 {
                [1, 1, 1, 2]
            } else {
                [k, 7, 9, 130]
            };
            flat.extend_from_slice(&px);
        }
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for base in [encode(&img).unwrap(), flat] {
            for _ in 0..3000 {
                let mut f = base.clone();
                for _ in 0..1 + rnd() % 4 {
                    let i = (rnd() as usize) % f.len();
                    f[i] = rnd() as u8;
                }
                if rnd() % 4 == 0 {
                    f.truncate((rnd() as usize) % f.len());
                }
                let _ = decode(&f);
            }
        }
    }
}
