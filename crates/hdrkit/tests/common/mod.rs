//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod hdr;
pub mod peer;

use hdrkit::core::{ExposureStack, Frame, Radiance, Response};
use std::path::PathBuf;

// Not every test uses them.
#[allow(unused_imports)]
pub use hdrkit_testkit::{opencv_exposures, opencv_stack};

/// Debevec's Memorial Church exposures (`debevec_memorial/exposures.txt`: 16 frames, 32 s to
/// 1/1024 s) as (file, seconds), in list order; `None` after testdata's SKIPPED line when absent.
pub fn memorial_exposures() -> Option<Vec<(PathBuf, f64)>> {
    let dir = hdrkit::core::testdata::dir("debevec_memorial")?;
    Some(hdrkit::io::read_exposure_list(&dir.join("exposures.txt")).unwrap())
}

/// The same stack with every code widened to 16 bits (× 257), as OpenCV's depth test does.
pub fn widen_to_16(stack: &ExposureStack) -> ExposureStack {
    let frames = stack
        .frames()
        .iter()
        .map(|f| {
            let im = &f.image;
            let data: Vec<u16> = (0..im.data().len())
                .map(|i| im.data().get(i) * 257)
                .collect();
            let image = hdrkit::core::CodeImage::new(
                im.width(),
                im.height(),
                im.channels(),
                16,
                hdrkit::core::CodeData::U16(data),
            )
            .unwrap();
            Frame {
                image,
                time: f.time,
                name: f.name.clone(),
            }
        })
        .collect();
    ExposureStack::new(frames).unwrap()
}

/// Median of `values`.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Largest relative deviation of `got` from `truth` over codes `lo..=hi` of each channel, after
/// the one scale (per response) that best fits in the log domain (median log ratio).
pub fn response_rel_error(got: &Response, truth: &Response, lo: usize, hi: usize) -> f64 {
    let mut logs = vec![];
    for c in 0..got.channels() {
        for z in lo..=hi {
            logs.push((got.channel(c)[z] / truth.channel(c)[z]).ln());
        }
    }
    let s = median(logs).exp();
    let mut worst: f64 = 0.0;
    for c in 0..got.channels() {
        for z in lo..=hi {
            worst = worst.max((got.channel(c)[z] / (s * truth.channel(c)[z]) - 1.0).abs());
        }
    }
    worst
}

/// Median relative error of `got` against `truth` after one best-fit scale (median ratio), over
/// values where `mask` holds.
pub fn median_rel_error(got: &Radiance, truth: &Radiance, mask: impl Fn(usize) -> bool) -> f64 {
    let idx: Vec<usize> = (0..got.data().len())
        .filter(|&i| mask(i) && truth.data()[i] > 0.0)
        .collect();
    let s = median(
        idx.iter()
            .map(|&i| (got.data()[i] / truth.data()[i]) as f64)
            .collect(),
    );
    median(
        idx.iter()
            .map(|&i| (got.data()[i] as f64 / (s * truth.data()[i] as f64) - 1.0).abs())
            .collect(),
    )
}

/// An RGBE-decoded image re-expressed with Ward's centred decoding `(m + 0.5)·2^(e−136)`, the
/// convention of `../shared/peers/hdrio.py` (hdrkit's reader omits the +0.5, as image-rs does).
/// The shared exponent is recovered from the largest component, whose mantissa is in 128..=255.
pub fn rgbe_centred(img: &Radiance) -> Radiance {
    let mut out = img.clone();
    for px in out.data_mut().chunks_exact_mut(3) {
        let max = px.iter().cloned().fold(0.0f32, f32::max);
        if max > 0.0 {
            let step = 2f32.powi(max.log2().floor() as i32 - 7);
            px.iter_mut().for_each(|v| *v += 0.5 * step);
        }
    }
    out
}

/// Debevec's memorial figure (as ../shared/peers/memorial_reference.py): per channel, scale by the
/// median ratio, then the median |log2(map/ref)| over pixels with ref > 0 and no pure-blue border
/// fill in any exposure.
pub fn memorial_figure(map: &Radiance, reference: &Radiance, stack: &ExposureStack) -> f64 {
    let n = map.pixel_count();
    let border: Vec<bool> = (0..n)
        .map(|p| {
            stack.frames().iter().any(|f| {
                f.image.code(p, 0) == 0 && f.image.code(p, 1) == 0 && f.image.code(p, 2) == 255
            })
        })
        .collect();
    let mut all = vec![];
    for c in 0..3 {
        let mut r: Vec<f64> = (0..n)
            .filter(|&p| {
                !border[p] && reference.data()[p * 3 + c] > 0.0 && map.data()[p * 3 + c] > 0.0
            })
            .map(|p| {
                (map.data()[p * 3 + c] as f64).log2() - (reference.data()[p * 3 + c] as f64).log2()
            })
            .collect();
        let m = median(r.clone());
        r.iter_mut().for_each(|v| *v = (*v - m).abs());
        all.extend(r);
    }
    median(all)
}

/// The stack with frame `index` moved by `(dx, dy)` pixels (content shifted right/down for
/// positive values), the uncovered border repeating the nearest edge pixel: a small camera shake
/// between exposures.
pub fn shift_frame(stack: &ExposureStack, index: usize, dx: isize, dy: isize) -> ExposureStack {
    let frames = stack
        .frames()
        .iter()
        .enumerate()
        .map(|(j, f)| {
            if j != index {
                return f.clone();
            }
            let im = &f.image;
            let (w, h, ch) = (im.width() as isize, im.height() as isize, im.channels());
            let data: Vec<u16> = (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .flat_map(|(x, y)| {
                    let sx = (x - dx).clamp(0, w - 1);
                    let sy = (y - dy).clamp(0, h - 1);
                    let p = (sy * w + sx) as usize;
                    (0..ch).map(move |c| im.code(p, c))
                })
                .collect();
            let codes = if im.bits() <= 8 {
                hdrkit::core::CodeData::U8(data.into_iter().map(|v| v as u8).collect())
            } else {
                hdrkit::core::CodeData::U16(data)
            };
            Frame {
                image: hdrkit::core::CodeImage::new(im.width(), im.height(), ch, im.bits(), codes)
                    .unwrap(),
                time: f.time,
                name: f.name.clone(),
            }
        })
        .collect();
    ExposureStack::new(frames).unwrap()
}
