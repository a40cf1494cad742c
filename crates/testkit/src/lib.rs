//! Test support shared by hdrkit's crates, a dev-dependency only (never shipped): synthetic
//! exposure stacks of noiseless cameras, whose codes a test states as a formula, and the shared
//! data's stacks.
//!
//! The builders only lay codes into frames; the formula (the camera) stays in the test that
//! relies on it, so a reader sees what is being checked.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use hdrkit_core::{CodeData, CodeImage, ExposureStack, Frame};
use std::path::{Path, PathBuf};

/// A `w × h × channels` code image of `bits` bits from codes in interleaved row-major order,
/// stored as `u8` up to 8 bits and `u16` above. Panics (it is for tests) when the codes do not
/// fit.
pub fn code_image(
    w: usize,
    h: usize,
    channels: usize,
    bits: u8,
    codes: impl IntoIterator<Item = u32>,
) -> CodeImage {
    let codes = codes.into_iter();
    let data = if bits <= 8 {
        CodeData::U8(
            codes
                .map(|z| u8::try_from(z).expect("an 8-bit code"))
                .collect(),
        )
    } else {
        CodeData::U16(
            codes
                .map(|z| u16::try_from(z).expect("a 16-bit code"))
                .collect(),
        )
    };
    CodeImage::new(w, h, channels, bits, data).expect("codes of the declared size and depth")
}

/// A stack of one-channel `w × h` frames of `bits` bits, one per time, named `t{time}`: pixel
/// `i` (row-major) of the frame of time `t` has the code `code(i, t)`.
pub fn stack_from_fn(
    w: usize,
    h: usize,
    bits: u8,
    times: &[f64],
    code: impl Fn(usize, f64) -> u32,
) -> ExposureStack {
    let frames = times
        .iter()
        .map(|&t| Frame {
            image: code_image(w, h, 1, bits, (0..w * h).map(|i| code(i, t))),
            time: t,
            name: format!("t{t}"),
        })
        .collect();
    ExposureStack::new(frames).expect("a valid stack")
}

/// The largest code of `bits` bits, as the float a camera formula scales by.
pub fn top_code(bits: u8) -> f64 {
    ((1u32 << bits) - 1) as f64
}

/// A smooth radiance field over `w × h` pixels spanning three decades left to right (and 0.3 of
/// one top to bottom): `10^(−2.5 + 3·x/w + 0.3·y/h)` at pixel `i` (row-major). Every code level
/// of a camera a few stops apart is seen, which response recovery needs.
pub fn log_ramp(i: usize, w: usize, h: usize) -> f64 {
    let (x, y) = ((i % w) as f64, (i / w) as f64);
    10f64.powf(-2.5 + 3.0 * x / w as f64 + 0.3 * y / h as f64)
}

/// The frames of OpenCV's HDR test stack in `dir` (`opencv_hdr_testdata`) with their exposure
/// times, in list order; its `exposures/list.txt` holds 1/t (see its SOURCE.md).
pub fn opencv_exposures(dir: &Path) -> Vec<(PathBuf, f64)> {
    let list = std::fs::read_to_string(dir.join("exposures/list.txt")).expect("list.txt");
    list.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let mut it = l.split_whitespace();
            let name = it.next().expect("a file name");
            let inv: f64 = it.next().expect("1/t").parse().expect("a number");
            (dir.join("exposures").join(name), 1.0 / inv)
        })
        .collect()
}

/// OpenCV's HDR test stack in `dir` (all of [`opencv_exposures`], or the frames `pick`).
pub fn opencv_stack(dir: &Path, pick: Option<&[usize]>) -> ExposureStack {
    let all = opencv_exposures(dir);
    let chosen: Vec<(PathBuf, f64)> = match pick {
        Some(idx) => idx.iter().map(|&i| all[i].clone()).collect(),
        None => all,
    };
    hdrkit_io::load_stack(&chosen).expect("OpenCV's stack loads")
}

/// OpenCV's HDR test stack (16 frames, 484 × 714, 8-bit RGB) from the shared data, or `None`
/// after the shared data's SKIPPED line when it is absent.
pub fn opencv_memorial() -> Option<ExposureStack> {
    let dir = hdrkit_core::testdata::dir("opencv_hdr_testdata")?;
    Some(opencv_stack(&dir, None))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builders_lay_the_codes_out_as_stated() {
        let s = stack_from_fn(3, 2, 10, &[0.5, 2.0], |i, t| (i as f64 * t * 100.0) as u32);
        assert_eq!((s.len(), s.bits(), s.width(), s.height()), (2, 10, 3, 2));
        assert_eq!(s.frames()[1].image.data().get(5), 1000);
        assert_eq!(s.frames()[0].name, "t0.5");
        assert!(matches!(
            code_image(1, 1, 1, 8, [7]).data(),
            CodeData::U8(_)
        ));
        assert_eq!(top_code(12), 4095.0);
        assert!((log_ramp(0, 10, 10) - 10f64.powf(-2.5)).abs() < 1e-15);
        assert!((log_ramp(15, 10, 10) - 10f64.powf(-2.5 + 1.5 + 0.03)).abs() < 1e-12);
    }
}
