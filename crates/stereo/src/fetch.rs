//! Fetching from the other view (seed 002 §3.4.3): the image aligned to the current view, built
//! from the other view's codes at each region's offset, ready for the merge (§3.6).

use crate::classify::RegionClass;
use crate::error::{Result, StereoError};
use crate::lut::CodeLut;
use crate::regions::Regions;
use hdrkit_core::{CodeData, CodeImage, Image};
use rayon::prelude::*;

/// The other view aligned to the current one, with the per-pixel disparity and class.
#[derive(Clone, Debug, PartialEq)]
pub struct Fetched {
    /// Codes at the current view's pixels, full bit depth: pixel (x, y) of a region with offset
    /// (dx, dy) is the other view's (x + dx, y + dy); R₁ regions and positions outside the other
    /// view hold the current view re-exposed to the other's time, so the merge keeps the
    /// current data there.
    pub image: CodeImage,
    /// Horizontal disparity |dx| per pixel; NaN in R₁ regions (nothing fetched).
    pub disparity: Image<f32>,
    /// Region class per pixel: 1 = R₁ (clipped there), 2 = R₂ (clipped here), 3 = R₃ (matched).
    pub classes: Image<u8>,
}

/// The class number used in [`Fetched::classes`] (1, 2, 3 for R₁, R₂, R₃).
pub fn class_code(class: RegionClass) -> u8 {
    match class {
        RegionClass::ClippedThere => 1,
        RegionClass::ClippedHere => 2,
        RegionClass::Matchable => 3,
    }
}

/// Builds the other view aligned to `current`. `offsets[s]` is region `s`'s offset (ignored for
/// R₁), `to_other` re-exposes `current`'s codes to the other view's time at full depth
/// ([`CodeLut::reexpose`], not reduced to 8 bits).
pub fn fetch(
    regions: &Regions,
    classes: &[RegionClass],
    offsets: &[(i32, i32)],
    current: &CodeImage,
    other: &CodeImage,
    to_other: &CodeLut,
) -> Result<Fetched> {
    let (w, h, ch) = (current.width(), current.height(), current.channels());
    if other.width() != w || other.height() != h {
        return Err(StereoError::Mismatch(format!(
            "the other view is {}x{}, the current view {w}x{h}",
            other.width(),
            other.height()
        )));
    }
    if other.channels() != ch || other.bits() != current.bits() {
        return Err(StereoError::Mismatch(format!(
            "the other view has {}-bit codes with {} channels, the current view {}-bit codes with {ch}",
            other.bits(),
            other.channels(),
            current.bits()
        )));
    }
    if regions.width() != w || regions.height() != h {
        return Err(StereoError::Mismatch(format!(
            "regions are {}x{}, the views {w}x{h}",
            regions.width(),
            regions.height()
        )));
    }
    if classes.len() != regions.count() || offsets.len() != regions.count() {
        return Err(StereoError::Mismatch(format!(
            "{} classes and {} offsets for {} regions",
            classes.len(),
            offsets.len(),
            regions.count()
        )));
    }
    if to_other.out_max() as usize != current.levels() - 1 {
        return Err(StereoError::Parameter(format!(
            "the re-exposure table outputs codes up to {}, the views hold {}-bit codes",
            to_other.out_max(),
            current.bits()
        )));
    }
    // The table must be for these codes: it is looked up only where a pixel keeps its own data.
    if to_other.bits_in() != current.bits() || to_other.channels() != ch {
        return Err(StereoError::Mismatch(format!(
            "re-exposure table for {}-bit codes with {} channels, views of {}-bit codes with {ch}",
            to_other.bits_in(),
            to_other.channels(),
            current.bits()
        )));
    }
    // Per region: Some(offset) to fetch, None to keep the re-exposed current data.
    let plan: Vec<Option<(i32, i32)>> = classes
        .iter()
        .zip(offsets)
        .map(|(c, &o)| (*c != RegionClass::ClippedThere).then_some(o))
        .collect();
    let codes: Vec<u8> = classes.iter().map(|&c| class_code(c)).collect();
    let labels = regions.labels();
    let layout = Layout {
        w,
        h,
        ch,
        labels,
        plan: &plan,
    };
    let data = match (current.data(), other.data()) {
        (CodeData::U8(a), CodeData::U8(b)) => {
            CodeData::U8(layout.gather(a, b, to_other, |z| z as u8))
        }
        (CodeData::U16(a), CodeData::U16(b)) => CodeData::U16(layout.gather(a, b, to_other, |z| z)),
        _ => {
            return Err(StereoError::Mismatch(
                "the views store their codes in different widths (8 and 16 bits)".into(),
            ))
        }
    };
    let image = CodeImage::new(w, h, ch, current.bits(), data)?;
    let disparity = labels
        .iter()
        .map(|&l| match plan[l as usize] {
            Some((dx, _)) => dx.unsigned_abs() as f32,
            None => f32::NAN,
        })
        .collect();
    let class_map = labels.iter().map(|&l| codes[l as usize]).collect();
    Ok(Fetched {
        image,
        disparity: Image::from_vec(w, h, 1, disparity)?,
        classes: Image::from_vec(w, h, 1, class_map)?,
    })
}

struct Layout<'a> {
    w: usize,
    h: usize,
    ch: usize,
    labels: &'a [u32],
    plan: &'a [Option<(i32, i32)>],
}

impl Layout<'_> {
    /// Rows in parallel: each pixel copies its channels from `other` at its region's offset, or
    /// takes its own codes in `current` re-exposed by `lut`.
    fn gather<T: Copy + Default + Send + Sync + Into<u16>>(
        &self,
        current: &[T],
        other: &[T],
        lut: &CodeLut,
        from: impl Fn(u16) -> T + Sync,
    ) -> Vec<T> {
        let (w, h, ch) = (self.w, self.h, self.ch);
        let mut out = vec![T::default(); w * h * ch];
        out.par_chunks_mut(w * ch).enumerate().for_each(|(y, row)| {
            for (x, px) in row.chunks_exact_mut(ch).enumerate() {
                let i = y * w + x;
                let at = self.plan[self.labels[i] as usize].and_then(|(dx, dy)| {
                    let (xo, yo) = (x as i64 + dx as i64, y as i64 + dy as i64);
                    (xo >= 0 && yo >= 0 && (xo as usize) < w && (yo as usize) < h)
                        .then(|| yo as usize * w + xo as usize)
                });
                match at {
                    Some(j) => px.copy_from_slice(&other[j * ch..(j + 1) * ch]),
                    None => {
                        for (c, (o, &z)) in px.iter_mut().zip(&current[i * ch..]).enumerate() {
                            *o = from(lut.get(z.into(), c));
                        }
                    }
                }
            }
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::Response;

    #[test]
    fn fetches_at_offsets_and_keeps_clipped_there_regions() {
        // 6x1, one channel, three 2-pixel regions: R3 at dx −1, R1, R2 at dx +1 (leaves the image
        // at the last pixel).
        let r = Regions::grid(6, 1, 2).unwrap();
        let cur = CodeImage::from_u8(6, 1, 1, vec![10, 20, 30, 40, 50, 60]).unwrap();
        let oth = CodeImage::from_u8(6, 1, 1, vec![1, 2, 3, 4, 5, 6]).unwrap();
        let resp = Response::linear(8, 1).unwrap();
        let lut = CodeLut::reexpose(&resp, 8, 1, 1.0, 0.5).unwrap();
        use RegionClass::*;
        let f = fetch(
            &r,
            &[Matchable, ClippedThere, ClippedHere],
            &[(-1, 0), (3, 0), (1, 0)],
            &cur,
            &oth,
            &lut,
        )
        .unwrap();
        // Pixel 0 at dx −1 is outside: own re-exposed (10 → 5).
        assert_eq!(f.image.data(), &CodeData::U8(vec![5, 1, 15, 20, 6, 30]));
        assert_eq!(f.classes.data(), &[3, 3, 1, 1, 2, 2]);
        let d = f.disparity.data();
        assert_eq!((d[0], d[4]), (1.0, 1.0));
        assert!(d[2].is_nan());
        let small = CodeImage::from_u8(5, 1, 1, vec![0; 5]).unwrap();
        let e = fetch(&r, &[Matchable; 3], &[(0, 0); 3], &cur, &small, &lut).unwrap_err();
        assert!(e.to_string().contains("5x1") && e.to_string().contains("6x1"));
        assert!(fetch(&r, &[Matchable; 2], &[(0, 0); 3], &cur, &oth, &lut).is_err());
        let rgb_table = CodeLut::identity(8, 3).unwrap();
        let e = fetch(&r, &[Matchable; 3], &[(0, 0); 3], &cur, &oth, &rgb_table).unwrap_err();
        assert!(e.to_string().contains("3 channels"), "{e}");
        assert!(fetch(&r, &[Matchable; 3], &[(0, 0); 3], &cur, &oth, &lut.to_u8()).is_ok());
    }
}
