//! Region classification (seed 002 §3.4.3): which regions can be matched in the other image,
//! which are clipped here, and which are predicted to be clipped there.

use crate::error::{Result, StereoError};
use crate::regions::Regions;
use hdrkit_core::Image;
use rayon::prelude::*;

/// The three disjoint classes of §3.4.3.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RegionClass {
    /// R₁: predicted to be clipped in the other image (re-exposed to the other's time it is black
    /// when this is the long exposure, white when it is the short one). Nothing useful can be
    /// fetched; the region keeps its own data.
    ClippedThere,
    /// R₂: clipped in this image (white in the long exposure, black in the short one). It cannot
    /// be matched; its offset comes from its neighbours (propagation) or from a still frame.
    ClippedHere,
    /// R₃: neither: matched by the cost search.
    Matchable,
}

/// Which exposure the image being enhanced is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exposure {
    /// The shorter exposure of the pair (it clips in the dark).
    Short,
    /// The longer exposure (it clips in the bright).
    Long,
}

/// When an 8-bit matching value counts as clipped, and how much of a region must be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipRule {
    /// Values at or below this are black. Default 2 (the seed uses 0; a little margin absorbs
    /// sensor noise and black-level offsets).
    pub black: u8,
    /// Values at or above this are white. Default 253 (the seed uses 255).
    pub white: u8,
    /// A region is clipped when more than this fraction of its pixels are clipped in every
    /// channel. Default 0.5, as in the seed.
    pub fraction: f64,
}

impl Default for ClipRule {
    fn default() -> Self {
        ClipRule {
            black: 2,
            white: 253,
            fraction: 0.5,
        }
    }
}

impl ClipRule {
    /// Pixels (x, y) of an 8-bit image clipped white (`white == true`) or black in every channel,
    /// one byte per pixel (1 = clipped).
    pub fn mask(&self, image: &Image<u8>, white: bool) -> Vec<u8> {
        let ch = image.channels();
        image
            .data()
            .par_chunks(ch)
            .map(|px| {
                let clipped = if white {
                    px.iter().all(|&v| v >= self.white)
                } else {
                    px.iter().all(|&v| v <= self.black)
                };
                clipped as u8
            })
            .collect()
    }
}

/// Classifies every region of `current` (the image being enhanced, as 8-bit matching values).
/// `predicted` is `current` re-exposed to the other image's time (same size). R₂ is tested before
/// R₁; per pixel the two are exclusive anyway (a white long pixel re-exposes to a grey short one,
/// a black short pixel to a black long one).
pub fn classify(
    regions: &Regions,
    current: &Image<u8>,
    predicted: &Image<u8>,
    exposure: Exposure,
    rule: &ClipRule,
) -> Result<Vec<RegionClass>> {
    let (w, h) = (regions.width(), regions.height());
    for (name, img) in [("image", current), ("re-exposed image", predicted)] {
        if img.width() != w || img.height() != h {
            return Err(StereoError::Mismatch(format!(
                "{name} is {}x{}, the regions {w}x{h}",
                img.width(),
                img.height()
            )));
        }
    }
    if !(0.0..1.0).contains(&rule.fraction) {
        return Err(StereoError::Parameter(format!(
            "clipped fraction {} is outside [0, 1)",
            rule.fraction
        )));
    }
    let (here_white, there_white) = match exposure {
        Exposure::Long => (true, false),
        Exposure::Short => (false, true),
    };
    let here = rule.mask(current, here_white);
    let there = rule.mask(predicted, there_white);
    Ok((0..regions.count())
        .into_par_iter()
        .map(|s| {
            let (mut n_here, mut n_there) = (0usize, 0usize);
            for run in regions.runs(s) {
                let i = run.y as usize * w + run.x0 as usize;
                let n = run.len();
                n_here += here[i..i + n].iter().map(|&v| v as usize).sum::<usize>();
                n_there += there[i..i + n].iter().map(|&v| v as usize).sum::<usize>();
            }
            let limit = rule.fraction * regions.size(s) as f64;
            if n_here as f64 > limit {
                RegionClass::ClippedHere
            } else if n_there as f64 > limit {
                RegionClass::ClippedThere
            } else {
                RegionClass::Matchable
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_follow_the_clipping_of_each_block() {
        // Four 2x2 blocks of a long exposure: white (R2), dark enough to vanish in the short one
        // (R1), mid grey (R3), and a block only half white (R3: not more than half).
        let long = Image::from_vec(
            8,
            2,
            1,
            vec![
                255, 255, 3, 3, 120, 120, 255, 10, 255, 255, 3, 3, 120, 120, 255, 10,
            ],
        )
        .unwrap();
        let short = Image::from_vec(
            8,
            2,
            1,
            vec![90, 90, 0, 0, 30, 30, 90, 2, 90, 90, 0, 0, 30, 30, 90, 2],
        )
        .unwrap();
        let regions = Regions::grid(8, 2, 2).unwrap();
        let rule = ClipRule::default();
        let classes = classify(&regions, &long, &short, Exposure::Long, &rule).unwrap();
        use RegionClass::*;
        assert_eq!(
            classes,
            vec![ClippedHere, ClippedThere, Matchable, Matchable]
        );
        // The short exposure seen from the other side: its black block is clipped here; the
        // long re-exposure of the first block is white, so it is clipped there.
        let classes = classify(&regions, &short, &long, Exposure::Short, &rule).unwrap();
        assert_eq!(
            classes,
            vec![ClippedThere, ClippedHere, Matchable, Matchable]
        );
        let small = Image::from_vec(2, 2, 1, vec![0u8; 4]).unwrap();
        assert!(classify(&regions, &small, &short, Exposure::Long, &rule).is_err());
    }

    #[test]
    fn a_pixel_is_clipped_only_when_every_channel_is() {
        let img = Image::from_vec(2, 1, 3, vec![255, 255, 255, 255, 200, 255]).unwrap();
        assert_eq!(ClipRule::default().mask(&img, true), vec![1, 0]);
    }
}
