//! The spatial stereo HDR mode (seed 002 §3.4): one camera takes the short exposure, the other
//! the long one, at the same instant; each view is enhanced with data fetched from the other at
//! its disparity and merged into an HDR view.
//!
//! For each view (the current one; the other view is the other camera):
//! 1. 8-bit matching images: the short view re-exposed to the long time (Eq. 3.6) when
//!    [`SpatialParams::reexpose`], both plain otherwise;
//! 2. regions: square blocks or an over-segmentation (§3.4.4) of the current view, the short
//!    view re-exposed to the long time so its soon-to-clip areas have no edges;
//! 3. classes (§3.4.3) from the current view and its re-exposure to the other's time;
//! 4. R₃ matched by winner-takes-all SAD/NCC (Eq. 3.5), then (ours) a neighbour consensus
//!    ([`Consensus`]) that settles ambiguous matches on their neighbours' offset; R₂ filled by
//!    iterative disparity propagation (Eq. 3.7) — or, without it, matched like R₃;
//! 5. fetch from the other view ([`fetch`]) and merge with the hat weight (Eq. 3.8).
//!
//! Disparity convention: a scene point with disparity d ≥ 0 at left column x is at right column
//! x − d, so the left view reads the right one at dx ∈ [−max, 0] and the right view reads the
//! left one at dx ∈ [0, max].

use crate::classify::{classify, ClipRule, Exposure, RegionClass};
use crate::error::{Result, StereoError};
use crate::fetch::{fetch, Fetched};
use crate::idp::propagate;
use crate::lut::CodeLut;
use crate::matching::{cost_at, match_regions, match_regions_coarse_to_fine, Cost, Match, Search};
use crate::merge::HatMerge;
use crate::regions::Regions;
use crate::segment::{oversegment, SegmentParams};
use hdrkit_core::{CodeData, CodeImage, Image, Radiance, Response, Weight};
use rayon::prelude::*;

/// How the current view is partitioned into regions.
#[derive(Clone, Debug, PartialEq)]
pub enum Segmentation {
    /// Square blocks of `block` pixels (the seed's traditional matcher uses 6).
    Grid {
        /// Block side in pixels.
        block: usize,
    },
    /// The edge-preserving over-segmentation of §3.4.4 (the seed starts from 15×15 cells).
    Oversegment(SegmentParams),
}

impl Default for Segmentation {
    fn default() -> Self {
        Segmentation::Oversegment(SegmentParams::default())
    }
}

/// Parameters of [`spatial_hdr`].
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialParams {
    /// Regions: over-segmentation (default, 15-pixel cells) or blocks.
    pub segmentation: Segmentation,
    /// Matching cost (default SAD).
    pub cost: Cost,
    /// Search coarse to fine ([`match_regions_coarse_to_fine`]: half resolution, then ±1 pixel)
    /// instead of exhaustively ([`match_regions`]). Default true (about 9× fewer cost
    /// evaluations, nearly the same offsets).
    pub coarse_to_fine: bool,
    /// Re-expose the short view to the long time before matching (Eq. 3.6). Default true.
    pub reexpose: bool,
    /// Classify regions (§3.4.3); without it every region is matched. Default true.
    pub classify: bool,
    /// Fill regions clipped in the current view by iterative disparity propagation (Eq. 3.7);
    /// without it they are matched like the others. Default true.
    pub propagate: bool,
    /// Neighbour consensus after matching (ours, not the seed's): a matched region whose
    /// neighbours' median offset costs it little more than its own best takes that offset.
    /// Default on; `None` keeps the winner-takes-all offsets.
    pub consensus: Option<Consensus>,
    /// Largest horizontal disparity searched, pixels (the seed: 50).
    pub max_disparity: u32,
    /// Vertical tolerance ±pixels (the seed: 2).
    pub vertical: u32,
    /// When matching values count as clipped.
    pub clip: ClipRule,
    /// Merge weight (the seed's hat).
    pub weight: Weight,
}

impl Default for SpatialParams {
    fn default() -> Self {
        SpatialParams {
            segmentation: Segmentation::default(),
            cost: Cost::Sad,
            coarse_to_fine: true,
            reexpose: true,
            classify: true,
            propagate: true,
            consensus: Some(Consensus::default()),
            max_disparity: 50,
            vertical: 2,
            clip: ClipRule::default(),
            weight: Weight::Hat,
        }
    }
}

/// The neighbour consensus of [`SpatialParams::consensus`]. Winner-takes-all picks, in weak or
/// repetitive texture, an offset that beats the true one by noise; the true one is usually what
/// the region's neighbours found. On the virtual rig (1024×768) it lowers the matched pixels'
/// disparity error from 0.39 to 0.30 px (docs/RESULTS.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Consensus {
    /// The median offset is taken when its cost is at most `(1 + tolerance)` times the region's
    /// best plus half a code value. Default 0.1.
    pub tolerance: f32,
    /// Passes over all regions (each sees the previous pass's offsets). Default 2.
    pub passes: usize,
}

impl Default for Consensus {
    fn default() -> Self {
        Consensus {
            tolerance: 0.1,
            passes: 2,
        }
    }
}

impl SpatialParams {
    /// The seed's "traditional" block matcher (§3.4.1): 6×6 blocks, exhaustive SAD on the plain
    /// images, no re-exposure, no classification, no propagation.
    pub fn naive() -> SpatialParams {
        SpatialParams {
            segmentation: Segmentation::Grid { block: 6 },
            cost: Cost::Sad,
            coarse_to_fine: false,
            reexpose: false,
            classify: false,
            propagate: false,
            consensus: None,
            ..SpatialParams::default()
        }
    }
}

/// One of the two views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// The left camera.
    Left,
    /// The right camera.
    Right,
}

/// What happened in one view.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ViewReport {
    /// Regions of the partition.
    pub regions: usize,
    /// R₁ regions (predicted clipped in the other view: kept).
    pub clipped_there: usize,
    /// R₂ regions (clipped in this view: propagated, or matched without propagation).
    pub clipped_here: usize,
    /// R₃ regions (matched).
    pub matchable: usize,
    /// Propagation iterations that filled something.
    pub idp_iterations: usize,
    /// Regions left without an offset (propagation could not reach them, or no candidate
    /// offset overlapped the other view); they fetch at offset (0, 0).
    pub unfilled: usize,
}

/// Both enhanced views of a spatial-mode stereo frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialHdr {
    /// HDR left view (radiance, the response's units per second).
    pub left: Radiance,
    /// HDR right view.
    pub right: Radiance,
    /// Horizontal disparity |dx| per left pixel (NaN in R₁ regions).
    pub left_disparity: Image<f32>,
    /// Horizontal disparity per right pixel (NaN in R₁ regions).
    pub right_disparity: Image<f32>,
    /// Region class per left pixel: 1 = R₁, 2 = R₂, 3 = R₃.
    pub left_classes: Image<u8>,
    /// Region class per right pixel.
    pub right_classes: Image<u8>,
    /// The right view's codes aligned to the left view (what was merged with it).
    pub left_fetched: CodeImage,
    /// The left view's codes aligned to the right view.
    pub right_fetched: CodeImage,
    /// Region counts and propagation figures per view.
    pub report: SpatialReport,
}

/// Region counts and propagation figures of both views.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SpatialReport {
    /// The left view.
    pub left: ViewReport,
    /// The right view.
    pub right: ViewReport,
}

/// The 8-bit images shared by both views.
struct Prepared<'a> {
    left: &'a CodeImage,
    right: &'a CodeImage,
    t_left: f64,
    t_right: f64,
    left_is_long: bool,
    /// Plain 8-bit long view.
    long_u8: Image<u8>,
    /// Plain 8-bit short view.
    short_u8: Image<u8>,
    /// Short view re-exposed to the long time.
    short_as_long: Image<u8>,
    /// Long view re-exposed to the short time.
    long_as_short: Image<u8>,
}

/// The spatial stereo HDR mode: enhances both views of a stereo pair taken at `t_left` and
/// `t_right` seconds (distinct; either may be the short one) through the inverse `response`.
/// The views must have the same size, channel count and bit depth.
pub fn spatial_hdr(
    left: &CodeImage,
    t_left: f64,
    right: &CodeImage,
    t_right: f64,
    response: &Response,
    params: &SpatialParams,
) -> Result<SpatialHdr> {
    let prep = prepare(left, t_left, right, t_right, response, params)?;
    let (l, r) = rayon::join(
        || enhance(&prep, View::Left, response, params),
        || enhance(&prep, View::Right, response, params),
    );
    let (l, r) = (l?, r?);
    Ok(SpatialHdr {
        left: l.radiance,
        right: r.radiance,
        left_disparity: l.fetched.disparity,
        right_disparity: r.fetched.disparity,
        left_classes: l.fetched.classes,
        right_classes: r.fetched.classes,
        left_fetched: l.fetched.image,
        right_fetched: r.fetched.image,
        report: SpatialReport {
            left: l.report,
            right: r.report,
        },
    })
}

fn prepare<'a>(
    left: &'a CodeImage,
    t_left: f64,
    right: &'a CodeImage,
    t_right: f64,
    response: &Response,
    params: &SpatialParams,
) -> Result<Prepared<'a>> {
    if left.width() != right.width() || left.height() != right.height() {
        return Err(StereoError::Mismatch(format!(
            "the left view is {}x{}, the right view {}x{}",
            left.width(),
            left.height(),
            right.width(),
            right.height()
        )));
    }
    if left.channels() != right.channels() || left.bits() != right.bits() {
        return Err(StereoError::Mismatch(format!(
            "the left view has {}-bit codes with {} channels, the right view {}-bit codes with {}",
            left.bits(),
            left.channels(),
            right.bits(),
            right.channels()
        )));
    }
    if left.width() == 0 || left.height() == 0 {
        return Err(StereoError::Parameter("the views are empty".into()));
    }
    for (name, t) in [("left", t_left), ("right", t_right)] {
        if !(t.is_finite() && t > 0.0) {
            return Err(StereoError::Parameter(format!(
                "{name} exposure time {t} s is not a positive finite number"
            )));
        }
    }
    if t_left == t_right {
        return Err(StereoError::Parameter(format!(
            "both views are exposed {t_left} s; the spatial mode needs a short and a long exposure"
        )));
    }
    if let Segmentation::Grid { block: 0 } = params.segmentation {
        return Err(StereoError::Parameter("block size 0".into()));
    }
    let (bits, ch) = (left.bits(), left.channels());
    let left_is_long = t_left > t_right;
    let (long, t_long, short, t_short) = if left_is_long {
        (left, t_left, right, t_right)
    } else {
        (right, t_right, left, t_left)
    };
    let up = CodeLut::reexpose(response, bits, ch, t_short, t_long)?.to_u8();
    let down = CodeLut::reexpose(response, bits, ch, t_long, t_short)?.to_u8();
    Ok(Prepared {
        left,
        right,
        t_left,
        t_right,
        left_is_long,
        long_u8: to_u8(None, long)?,
        short_u8: to_u8(None, short)?,
        short_as_long: to_u8(Some(&up), short)?,
        long_as_short: to_u8(Some(&down), long)?,
    })
}

/// `lut` (built for `codes`' depth and channels, output reduced to 8 bits) applied to every
/// value; `None` is the plain reduction to 8 bits, a copy for 8-bit codes.
fn to_u8(lut: Option<&CodeLut>, codes: &CodeImage) -> Result<Image<u8>> {
    match (lut, codes.data()) {
        (None, CodeData::U8(v)) if codes.bits() == 8 => Ok(Image::from_vec(
            codes.width(),
            codes.height(),
            codes.channels(),
            v.clone(),
        )?),
        (None, _) => CodeLut::identity(codes.bits(), codes.channels())?
            .to_u8()
            .apply_u8(codes),
        (Some(l), _) => l.apply_u8(codes),
    }
}

/// One pass of the neighbour consensus: every matched region compares its offset with the
/// median of its matched neighbours' (from before the pass) and takes it when that costs at most
/// `(1 + tolerance)` times its own best plus half a code value.
fn consensus_pass(
    regions: &Regions,
    adjacency: &[Vec<u32>],
    matches: &mut [Option<Match>],
    images: (&Image<u8>, &Image<u8>),
    cost: Cost,
    tolerance: f32,
) {
    let before = matches.to_vec();
    matches.par_iter_mut().enumerate().for_each(|(s, m)| {
        let Some(own) = *m else { return };
        let neighbours = || adjacency[s].iter().filter_map(|&n| before[n as usize]);
        let (mut dx, mut dy): (Vec<i32>, Vec<i32>) = neighbours().map(|m| (m.dx, m.dy)).unzip();
        if dx.len() < 2 {
            return;
        }
        dx.sort_unstable();
        dy.sort_unstable();
        let median = (dx[dx.len() / 2], dy[dy.len() / 2]);
        if median == (own.dx, own.dy) {
            return;
        }
        if let Some(c) = cost_at(regions, s, images.0, images.1, median, cost) {
            if c <= own.cost * (1.0 + tolerance) + 0.5 {
                *m = Some(Match {
                    dx: median.0,
                    dy: median.1,
                    cost: c,
                });
            }
        }
    });
}

struct Enhanced {
    radiance: Radiance,
    fetched: Fetched,
    report: ViewReport,
}

fn enhance(
    prep: &Prepared,
    view: View,
    response: &Response,
    params: &SpatialParams,
) -> Result<Enhanced> {
    let (current, t_cur, other, t_oth) = match view {
        View::Left => (prep.left, prep.t_left, prep.right, prep.t_right),
        View::Right => (prep.right, prep.t_right, prep.left, prep.t_left),
    };
    let is_long = (view == View::Left) == prep.left_is_long;
    let short_match = if params.reexpose {
        &prep.short_as_long
    } else {
        &prep.short_u8
    };
    let (m_cur, m_oth) = if is_long {
        (&prep.long_u8, short_match)
    } else {
        (short_match, &prep.long_u8)
    };
    let (w, h) = (current.width(), current.height());
    let regions = match &params.segmentation {
        Segmentation::Grid { block } => Regions::grid(w, h, *block)?,
        Segmentation::Oversegment(p) => {
            let img = if is_long {
                &prep.long_u8
            } else {
                &prep.short_as_long
            };
            oversegment(img, p)?
        }
    };
    let n = regions.count();
    let classes = if params.classify {
        let (plain, predicted, exposure) = if is_long {
            (&prep.long_u8, &prep.long_as_short, Exposure::Long)
        } else {
            (&prep.short_u8, &prep.short_as_long, Exposure::Short)
        };
        classify(&regions, plain, predicted, exposure, &params.clip)?
    } else {
        vec![RegionClass::Matchable; n]
    };
    let use_idp = params.classify && params.propagate;
    let select: Vec<bool> = classes
        .iter()
        .map(|&c| match c {
            RegionClass::Matchable => true,
            RegionClass::ClippedHere => !use_idp,
            RegionClass::ClippedThere => false,
        })
        .collect();
    // Offsets beyond the image cannot overlap it.
    let max = params.max_disparity.min(w as u32 - 1) as i32;
    let v = params.vertical.min(h as u32 - 1) as i32;
    let search = Search {
        dx: match view {
            View::Left => (-max, 0),
            View::Right => (0, max),
        },
        dy: (-v, v),
    };
    let matcher = if params.coarse_to_fine {
        match_regions_coarse_to_fine
    } else {
        match_regions
    };
    let mut matches = matcher(&regions, m_cur, m_oth, &search, params.cost, Some(&select))?;
    let adjacency = regions.adjacency();
    if let Some(c) = params.consensus {
        for _ in 0..c.passes {
            consensus_pass(
                &regions,
                &adjacency,
                &mut matches,
                (m_cur, m_oth),
                params.cost,
                c.tolerance,
            );
        }
    }
    let mut report = ViewReport {
        regions: n,
        ..ViewReport::default()
    };
    for c in &classes {
        match c {
            RegionClass::ClippedThere => report.clipped_there += 1,
            RegionClass::ClippedHere => report.clipped_here += 1,
            RegionClass::Matchable => report.matchable += 1,
        }
    }
    let offsets: Vec<(i32, i32)> = if use_idp {
        let valid: Vec<Option<(f32, f32)>> = matches
            .iter()
            .map(|m| m.map(|m| (m.dx as f32, m.dy as f32)))
            .collect();
        let fill: Vec<bool> = select
            .iter()
            .zip(&classes)
            .zip(&valid)
            .map(|((&s, &c), v)| (c == RegionClass::ClippedHere || s) && v.is_none())
            .collect();
        let p = propagate(&adjacency, &valid, &fill)?;
        report.idp_iterations = p.iterations;
        report.unfilled = p.unfilled.len();
        p.rounded()
    } else {
        report.unfilled = matches
            .iter()
            .zip(&select)
            .filter(|(m, &s)| s && m.is_none())
            .count();
        matches
            .iter()
            .map(|m| m.map_or((0, 0), |m| (m.dx, m.dy)))
            .collect()
    };
    let (bits, ch) = (current.bits(), current.channels());
    let to_other = CodeLut::reexpose(response, bits, ch, t_cur, t_oth)?;
    let fetched = fetch(&regions, &classes, &offsets, current, other, &to_other)?;
    let merge = HatMerge::new(response, bits, ch, &[t_cur, t_oth], params.weight)?;
    let radiance = merge.merge(&[current, &fetched.image])?;
    Ok(Enhanced {
        radiance,
        fetched,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matching_images_equal_the_shared_table_lookup() {
        let r = Response::linear(12, 3).unwrap();
        let data: Vec<u16> = (0..5 * 3 * 3).map(|i| (i * 97 % 4096) as u16).collect();
        let codes = CodeImage::new(5, 3, 3, 12, CodeData::U16(data)).unwrap();
        let lut = CodeLut::reexpose(&r, 12, 3, 0.01, 0.04).unwrap().to_u8();
        assert_eq!(
            to_u8(Some(&lut), &codes).unwrap(),
            lut.apply_u8(&codes).unwrap()
        );
        let plain = CodeLut::identity(12, 3).unwrap().to_u8();
        assert_eq!(
            to_u8(None, &codes).unwrap(),
            plain.apply_u8(&codes).unwrap()
        );
        let eight = CodeImage::from_u8(2, 1, 3, vec![0, 1, 2, 253, 254, 255]).unwrap();
        assert_eq!(
            to_u8(None, &eight).unwrap().data(),
            &[0, 1, 2, 253, 254, 255]
        );
    }
}
