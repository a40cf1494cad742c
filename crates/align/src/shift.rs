//! Applying integer shifts to the frames of a stack.

use crate::error::{AlignError, Result};
use hdrkit_core::{CodeData, CodeImage, ExposureStack, Frame};
use rayon::prelude::*;

/// The region of the output that every shifted frame covers, as ((x0, y0), (width, height)) in
/// the frames' coordinates: `x0 = max(0, max dx)`, `width = W − (max(0, max dx) − min(0, min dx))`
/// (OpenCV's `cut`, which always includes the reference's zero shift).
pub fn common_region(
    width: usize,
    height: usize,
    shifts: &[(i32, i32)],
) -> Result<((usize, usize), (usize, usize))> {
    let span = |pick: fn(&(i32, i32)) -> i32, size: usize, axis: &str| -> Result<(usize, usize)> {
        let hi = shifts.iter().map(pick).max().unwrap_or(0).max(0) as i64;
        let lo = shifts.iter().map(pick).min().unwrap_or(0).min(0) as i64;
        let len = size as i64 - (hi - lo);
        if len <= 0 {
            return Err(AlignError::Shifts(format!(
                "shifts from {lo} to {hi} px in {axis} leave no region common to all frames \
                 ({size} px wide)"
            )));
        }
        Ok((hi as usize, len as usize))
    };
    let (x0, w) = span(|s| s.0, width, "x")?;
    let (y0, h) = span(|s| s.1, height, "y")?;
    Ok(((x0, y0), (w, h)))
}

/// Moves every frame's content by its shift, `out(x, y) = frame(x − dx, y − dy)` (the shifts of
/// [`crate::estimate_shifts`]). With `crop`, every frame is cut to [`common_region`], so no
/// output pixel comes from outside a frame; without it the size is kept and pixels shifted in
/// from outside are code 0 (black, which merging never uses). Times and names are kept.
pub fn apply_shifts(
    stack: &ExposureStack,
    shifts: &[(i32, i32)],
    crop: bool,
) -> Result<ExposureStack> {
    if shifts.len() != stack.len() {
        return Err(AlignError::Shifts(format!(
            "{} shifts for {} frames",
            shifts.len(),
            stack.len()
        )));
    }
    let (w, h) = (stack.width(), stack.height());
    for (f, &(dx, dy)) in stack.frames().iter().zip(shifts) {
        if dx.unsigned_abs() as usize >= w || dy.unsigned_abs() as usize >= h {
            return Err(AlignError::Shifts(format!(
                "{}: shift ({dx}, {dy}) moves the frame out of its {w}x{h} area",
                f.name
            )));
        }
    }
    let ((x0, y0), (ow, oh)) = if crop {
        common_region(w, h, shifts)?
    } else {
        ((0, 0), (w, h))
    };
    let frames: Vec<Result<Frame>> = stack
        .frames()
        .par_iter()
        .zip(shifts)
        .map(|(f, &s)| {
            let img = &f.image;
            let geo = Geometry {
                w,
                h,
                ch: img.channels(),
                origin: (x0, y0),
                out: (ow, oh),
                shift: s,
            };
            let data = match img.data() {
                CodeData::U8(v) => CodeData::U8(geo.shift(v)),
                CodeData::U16(v) => CodeData::U16(geo.shift(v)),
            };
            Ok(Frame {
                image: CodeImage::new(ow, oh, img.channels(), img.bits(), data)?,
                time: f.time,
                name: f.name.clone(),
            })
        })
        .collect();
    Ok(ExposureStack::new(
        frames.into_iter().collect::<Result<_>>()?,
    )?)
}

struct Geometry {
    w: usize,
    h: usize,
    ch: usize,
    origin: (usize, usize),
    out: (usize, usize),
    shift: (i32, i32),
}

impl Geometry {
    /// Output pixel (x, y) is input pixel (x + x0 − dx, y + y0 − dy), zero where outside.
    fn shift<T: Copy + Default>(&self, src: &[T]) -> Vec<T> {
        let (ow, oh) = self.out;
        let ch = self.ch;
        let mut out = vec![T::default(); ow * oh * ch];
        let ox = self.origin.0 as i64 - i64::from(self.shift.0);
        let oy = self.origin.1 as i64 - i64::from(self.shift.1);
        // Columns x with 0 <= x + ox < w.
        let xa = (-ox).clamp(0, ow as i64) as usize;
        let xb = (self.w as i64 - ox).clamp(0, ow as i64) as usize;
        for (y, row) in out.chunks_exact_mut(ow * ch).enumerate() {
            let ys = y as i64 + oy;
            if !(0..self.h as i64).contains(&ys) || xa >= xb {
                continue;
            }
            let sx = (xa as i64 + ox) as usize;
            let srow = &src[ys as usize * self.w * ch..];
            row[xa * ch..xb * ch].copy_from_slice(&srow[sx * ch..(sx + xb - xa) * ch]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stack(w: usize, h: usize) -> ExposureStack {
        let frames = (0..3)
            .map(|i| Frame {
                image: CodeImage::from_u8(
                    w,
                    h,
                    1,
                    (0..w * h).map(|v| (v % 250) as u8 + 1).collect(),
                )
                .unwrap(),
                time: 1.0 + i as f64,
                name: format!("f{i}"),
            })
            .collect();
        ExposureStack::new(frames).unwrap()
    }

    #[test]
    fn shifted_pixels_land_where_expected() {
        let s = stack(7, 5);
        let shifts = [(0, 0), (2, -1), (-3, 1)];
        let out = apply_shifts(&s, &shifts, false).unwrap();
        let src = &s.frames()[1].image;
        let dst = &out.frames()[1].image;
        for y in 0..5i32 {
            for x in 0..7i32 {
                let (xs, ys) = (x - 2, y + 1);
                let want = if (0..7).contains(&xs) && (0..5).contains(&ys) {
                    src.code((ys * 7 + xs) as usize, 0)
                } else {
                    0
                };
                assert_eq!(dst.code((y * 7 + x) as usize, 0), want, "({x}, {y})");
            }
        }
        let cut = apply_shifts(&s, &shifts, true).unwrap();
        // x: max 2, min −3 → width 7 − 5 = 2 from x0 = 2; y: max 1, min −1 → height 3 from y0 = 1.
        assert_eq!((cut.width(), cut.height()), (2, 3));
        for f in 0..3 {
            let img = &cut.frames()[f].image;
            assert!((0..6).all(|p| img.code(p, 0) != 0), "frame {f} has fill");
        }
        // The reference (shift 0) is cut, not moved.
        assert_eq!(
            cut.frames()[0].image.code(0, 0),
            s.frames()[0].image.code(7 + 2, 0)
        );
    }

    #[test]
    fn bad_shifts_are_refused() {
        let s = stack(7, 5);
        assert!(apply_shifts(&s, &[(0, 0)], true).is_err());
        assert!(apply_shifts(&s, &[(0, 0), (7, 0), (0, 0)], false).is_err());
        let e = apply_shifts(&s, &[(0, 0), (4, 0), (-3, 0)], true).unwrap_err();
        assert!(e.to_string().contains("no region"), "{e}");
    }
}
