//! Helpers shared by the integration tests: deterministic random numbers, crops of radiance and
//! code images (to simulate camera motion), and the memorial stack.
#![allow(dead_code)]

use hdrkit_core::{CodeData, CodeImage, ExposureStack, Frame, Radiance};

/// SplitMix64: a tiny deterministic generator, so the tests need no `rand`.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `lo..=hi`.
    pub fn range(&mut self, lo: i32, hi: i32) -> i32 {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as i32
    }
}

/// The `w × h` window of `src` whose top-left corner is (x0, y0).
pub fn crop_radiance(src: &Radiance, x0: usize, y0: usize, w: usize, h: usize) -> Radiance {
    let ch = src.channels();
    let mut data = Vec::with_capacity(w * h * ch);
    for y in y0..y0 + h {
        data.extend_from_slice(&src.row(y)[x0 * ch..(x0 + w) * ch]);
    }
    Radiance::from_vec(w, h, ch, data).unwrap()
}

/// The `w × h` window of `src` whose top-left corner is (x0, y0).
pub fn crop_codes(src: &CodeImage, x0: usize, y0: usize, w: usize, h: usize) -> CodeImage {
    let (sw, ch) = (src.width(), src.channels());
    let pick = |y: usize| (y * sw + x0) * ch..(y * sw + x0 + w) * ch;
    let data = match src.data() {
        CodeData::U8(v) => CodeData::U8((y0..y0 + h).flat_map(|y| v[pick(y)].to_vec()).collect()),
        CodeData::U16(v) => CodeData::U16((y0..y0 + h).flat_map(|y| v[pick(y)].to_vec()).collect()),
    };
    CodeImage::new(w, h, ch, src.bits(), data).unwrap()
}

/// Random camera offsets in `-max..=max` (both signs), one per frame, the reference's zero.
pub fn offsets(rng: &mut Rng, n: usize, reference: usize, max: i32) -> Vec<(i32, i32)> {
    (0..n)
        .map(|i| {
            if i == reference {
                (0, 0)
            } else {
                (rng.range(-max, max), rng.range(-max, max))
            }
        })
        .collect()
}

/// Frames cut from bigger `frames` at `margin + offset`: frame i is the reference view moved by
/// `−offset[i]` (the camera moved by `offset[i]`), so aligning it takes the shift `offset[i]`.
pub fn moved_stack(
    frames: &[CodeImage],
    times: &[f64],
    offsets: &[(i32, i32)],
    margin: usize,
) -> ExposureStack {
    let (w, h) = (
        frames[0].width() - 2 * margin,
        frames[0].height() - 2 * margin,
    );
    let frames = frames
        .iter()
        .zip(times)
        .zip(offsets)
        .enumerate()
        .map(|(i, ((img, &t), &(ox, oy)))| Frame {
            image: crop_codes(
                img,
                (margin as i32 + ox) as usize,
                (margin as i32 + oy) as usize,
                w,
                h,
            ),
            time: t,
            name: format!("frame{i}"),
        })
        .collect();
    ExposureStack::new(frames).unwrap()
}

/// Debevec's memorial series as OpenCV ships it (16 frames, 484 × 714, 8-bit RGB), or `None`
/// (with a SKIPPED message) when the shared data is absent.
pub use hdrkit_testkit::opencv_memorial as memorial;
