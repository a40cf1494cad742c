//! Region matching by winner-takes-all search (seed 002 §3.4.1–3.4.2, Eq. 3.4–3.6): for every
//! region of the current image, the offset into the other image with the lowest cost.
//!
//! This is the reference implementation: per region, per candidate offset, the cost is summed
//! over the region's runs (contiguous bytes, which the compiler vectorises). Pixels whose
//! offset position falls outside the other image are left out and the cost is the mean over
//! the rest, so border regions do not favour offsets that leave the image.

use crate::error::{Result, StereoError};
use crate::regions::Regions;
use hdrkit_core::Image;
use rayon::prelude::*;

/// The offsets searched: the other image is read at (x + dx, y + dy).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Search {
    /// Horizontal offsets, inclusive (the seed: −50..=0 from one view, 0..=50 from the other).
    pub dx: (i32, i32),
    /// Vertical offsets, inclusive (the seed's vertical tolerance: −2..=2).
    pub dy: (i32, i32),
}

impl Search {
    fn validate(&self) -> Result<()> {
        if self.dx.0 > self.dx.1 || self.dy.0 > self.dy.1 {
            return Err(StereoError::Parameter(format!(
                "empty search range dx {}..={}, dy {}..={}",
                self.dx.0, self.dx.1, self.dy.0, self.dy.1
            )));
        }
        Ok(())
    }
}

/// The similarity measure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Cost {
    /// Sum of absolute differences over the region's pixels and channels (Eq. 3.4), as a mean.
    #[default]
    Sad,
    /// Normalised cross-correlation; cost 1 − NCC, so 0 is a perfect match. Invariant to gain and
    /// offset, so it matches differently exposed images without re-exposure, at a higher cost.
    Ncc,
}

hdrkit_core::named_enum!(Cost, "matching cost", { Sad => "sad", Ncc => "ncc" });

/// The winning offset of one region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Match {
    /// Horizontal offset.
    pub dx: i32,
    /// Vertical offset.
    pub dy: i32,
    /// Its cost (mean absolute difference for SAD, 1 − NCC for NCC).
    pub cost: f32,
}

/// Finds the best offset of every region with `select[s]` true (all regions when `select` is
/// `None`); the others get `None`. Ties go to the smaller |dx| + |dy|. A candidate that keeps
/// less than half of the region inside the other image is skipped.
pub fn match_regions(
    regions: &Regions,
    current: &Image<u8>,
    other: &Image<u8>,
    search: &Search,
    cost: Cost,
    select: Option<&[bool]>,
) -> Result<Vec<Option<Match>>> {
    check_inputs(regions, current, other, search, select)?;
    Ok((0..regions.count())
        .into_par_iter()
        .map(|s| {
            if select.is_some_and(|sel| !sel[s]) {
                return None;
            }
            best_offset(regions, s, current, other, search, cost)
        })
        .collect())
}

/// The input checks shared by the matchers.
fn check_inputs(
    regions: &Regions,
    current: &Image<u8>,
    other: &Image<u8>,
    search: &Search,
    select: Option<&[bool]>,
) -> Result<()> {
    search.validate()?;
    let (w, h) = (regions.width(), regions.height());
    for (name, img) in [("current image", current), ("other image", other)] {
        if img.width() != w || img.height() != h {
            return Err(StereoError::Mismatch(format!(
                "{name} is {}x{}, the regions {w}x{h}",
                img.width(),
                img.height()
            )));
        }
    }
    if current.channels() != other.channels() {
        return Err(StereoError::Mismatch(format!(
            "images with {} and {} channels cannot be matched",
            current.channels(),
            other.channels()
        )));
    }
    if let Some(sel) = select {
        if sel.len() != regions.count() {
            return Err(StereoError::Mismatch(format!(
                "{} selection flags for {} regions",
                sel.len(),
                regions.count()
            )));
        }
    }
    Ok(())
}

/// Coarse-to-fine variant of [`match_regions`], same inputs and output: a full search at half
/// resolution (2×2 means; regions sampled at even rows and columns; offsets of even size), then
/// the reference search at full resolution within ±1 pixel of the doubled coarse winner. About
/// 9× fewer cost evaluations than the exhaustive search; the winner is the reference one unless
/// the exhaustive minimum lies outside the refined window (a region that vanishes at half
/// resolution, or whose coarse search finds nothing, gets the full search).
pub fn match_regions_coarse_to_fine(
    regions: &Regions,
    current: &Image<u8>,
    other: &Image<u8>,
    search: &Search,
    cost: Cost,
    select: Option<&[bool]>,
) -> Result<Vec<Option<Match>>> {
    check_inputs(regions, current, other, search, select)?;
    let (w, h) = (regions.width(), regions.height());
    let coarse_search = Search {
        dx: (
            search.dx.0.div_euclid(2) + (search.dx.0.rem_euclid(2) != 0) as i32,
            search.dx.1.div_euclid(2),
        ),
        dy: (
            search.dy.0.div_euclid(2) + (search.dy.0.rem_euclid(2) != 0) as i32,
            search.dy.1.div_euclid(2),
        ),
    };
    let usable = w >= 2 && h >= 2 && coarse_search.validate().is_ok();
    let coarse = if usable {
        let (hw, hh) = (w / 2, h / 2);
        let labels: Vec<u32> = (0..hh)
            .flat_map(|y| (0..hw).map(move |x| regions.label(2 * x, 2 * y)))
            .collect();
        let half = Regions::from_labels(hw, hh, labels)?;
        // The half-resolution region of every full-resolution one (where it survives).
        let mut half_of = vec![u32::MAX; regions.count()];
        for y in 0..hh {
            for x in 0..hw {
                half_of[regions.label(2 * x, 2 * y) as usize] = half.label(x, y);
            }
        }
        Some((half, half_of, halve(current)?, halve(other)?))
    } else {
        None
    };
    Ok((0..regions.count())
        .into_par_iter()
        .map(|s| {
            if select.is_some_and(|sel| !sel[s]) {
                return None;
            }
            let start = coarse.as_ref().and_then(|(half, half_of, a, b)| {
                let hs = half_of[s];
                (hs != u32::MAX)
                    .then(|| best_offset(half, hs as usize, a, b, &coarse_search, cost))
                    .flatten()
            });
            match start {
                Some(m) => {
                    let window = Search {
                        dx: (
                            (2 * m.dx - 1).max(search.dx.0),
                            (2 * m.dx + 1).min(search.dx.1),
                        ),
                        dy: (
                            (2 * m.dy - 1).max(search.dy.0),
                            (2 * m.dy + 1).min(search.dy.1),
                        ),
                    };
                    best_offset(regions, s, current, other, &window, cost)
                        .or_else(|| best_offset(regions, s, current, other, search, cost))
                }
                None => best_offset(regions, s, current, other, search, cost),
            }
        })
        .collect())
}

/// 2×2 means (rounded), odd last row/column dropped.
fn halve(img: &Image<u8>) -> Result<Image<u8>> {
    let (hw, hh, ch) = (img.width() / 2, img.height() / 2, img.channels());
    let mut data = vec![0u8; hw * hh * ch];
    data.par_chunks_mut(hw * ch)
        .enumerate()
        .for_each(|(y, row)| {
            let (r0, r1) = (img.row(2 * y), img.row(2 * y + 1));
            for x in 0..hw {
                for c in 0..ch {
                    let (i, j) = (2 * x * ch + c, (2 * x + 1) * ch + c);
                    let sum = r0[i] as u32 + r0[j] as u32 + r1[i] as u32 + r1[j] as u32;
                    row[x * ch + c] = ((sum + 2) / 4) as u8;
                }
            }
        });
    Ok(Image::from_vec(hw, hh, ch, data)?)
}

fn best_offset(
    regions: &Regions,
    s: usize,
    current: &Image<u8>,
    other: &Image<u8>,
    search: &Search,
    cost: Cost,
) -> Option<Match> {
    let mut best: Option<Match> = None;
    let need = regions.size(s).div_ceil(2);
    for dy in search.dy.0..=search.dy.1 {
        for dx in search.dx.0..=search.dx.1 {
            let c = match (cost, best) {
                // SAD stops summing once the candidate cannot win (same winner, fewer sums).
                (Cost::Sad, Some(b)) => {
                    sad_bounded(regions, s, current, other, dx, dy, need, b.cost)
                }
                _ => region_cost(regions, s, current, other, dx, dy, cost, need),
            };
            let Some(c) = c else {
                continue;
            };
            let better = match best {
                None => true,
                Some(b) => {
                    c < b.cost || (c == b.cost && dx.abs() + dy.abs() < b.dx.abs() + b.dy.abs())
                }
            };
            if better {
                best = Some(Match { dx, dy, cost: c });
            }
        }
    }
    best
}

/// The SAD cost of region `s` at (dx, dy) exactly as [`region_cost`] computes it, except that
/// it returns `f32::INFINITY` as soon as the partial sum proves the mean exceeds `bound` (with a
/// margin far above f32 rounding, so a candidate that could tie or win is always finished).
#[allow(clippy::too_many_arguments)]
fn sad_bounded(
    regions: &Regions,
    s: usize,
    current: &Image<u8>,
    other: &Image<u8>,
    dx: i32,
    dy: i32,
    need: usize,
    bound: f32,
) -> Option<f32> {
    let (w, h) = (regions.width() as i64, regions.height() as i64);
    let ch = current.channels();
    let span = |run: &crate::regions::Run| {
        let yo = run.y as i64 + dy as i64;
        let xa = (run.x0 as i64).max(-(dx as i64));
        let xb = (run.x1 as i64).min(w - dx as i64);
        (yo >= 0 && yo < h && xa < xb).then_some((yo as usize, xa, xb))
    };
    let n: usize = regions
        .runs(s)
        .iter()
        .filter_map(|r| span(r).map(|(_, xa, xb)| (xb - xa) as usize))
        .sum();
    if n < need || n == 0 {
        return None;
    }
    let values = (n * ch) as f64;
    let limit = (bound as f64 * (1.0 + 1e-5) * values).ceil() as u64;
    let mut sad = 0u64;
    for run in regions.runs(s) {
        let Some((yo, xa, xb)) = span(run) else {
            continue;
        };
        let a = &current.row(run.y as usize)[xa as usize * ch..xb as usize * ch];
        let b = &other.row(yo)[(xa + dx as i64) as usize * ch..(xb + dx as i64) as usize * ch];
        sad += a
            .iter()
            .zip(b)
            .map(|(&p, &q)| p.abs_diff(q) as u32)
            .sum::<u32>() as u64;
        if sad > limit {
            return Some(f32::INFINITY);
        }
    }
    Some((sad as f64 / values) as f32)
}

/// The cost of region `s` of `current` against `other` at one offset (the measure
/// [`match_regions`] minimises), or `None` when less than half the region overlaps the other
/// image.
pub fn cost_at(
    regions: &Regions,
    s: usize,
    current: &Image<u8>,
    other: &Image<u8>,
    (dx, dy): (i32, i32),
    cost: Cost,
) -> Option<f32> {
    let need = regions.size(s).div_ceil(2);
    region_cost(regions, s, current, other, dx, dy, cost, need)
}

/// The cost of region `s` at offset (dx, dy), or `None` when fewer than `need` pixels overlap.
#[allow(clippy::too_many_arguments)]
fn region_cost(
    regions: &Regions,
    s: usize,
    current: &Image<u8>,
    other: &Image<u8>,
    dx: i32,
    dy: i32,
    cost: Cost,
    need: usize,
) -> Option<f32> {
    let (w, h) = (regions.width() as i64, regions.height() as i64);
    let ch = current.channels();
    let mut n = 0usize;
    let mut sad = 0u64;
    let (mut sa, mut sb, mut saa, mut sbb, mut sab) = (0u64, 0u64, 0u64, 0u64, 0u64);
    for run in regions.runs(s) {
        let yo = run.y as i64 + dy as i64;
        if yo < 0 || yo >= h {
            continue;
        }
        let xa = (run.x0 as i64).max(-(dx as i64));
        let xb = (run.x1 as i64).min(w - dx as i64);
        if xa >= xb {
            continue;
        }
        let a = &current.row(run.y as usize)[xa as usize * ch..xb as usize * ch];
        let b =
            &other.row(yo as usize)[(xa + dx as i64) as usize * ch..(xb + dx as i64) as usize * ch];
        n += (xb - xa) as usize;
        match cost {
            Cost::Sad => {
                sad += a
                    .iter()
                    .zip(b)
                    .map(|(&p, &q)| p.abs_diff(q) as u32)
                    .sum::<u32>() as u64;
            }
            Cost::Ncc => {
                for (&p, &q) in a.iter().zip(b) {
                    let (p, q) = (p as u64, q as u64);
                    sa += p;
                    sb += q;
                    saa += p * p;
                    sbb += q * q;
                    sab += p * q;
                }
            }
        }
    }
    if n < need || n == 0 {
        return None;
    }
    let values = (n * ch) as f64;
    Some(match cost {
        Cost::Sad => (sad as f64 / values) as f32,
        Cost::Ncc => {
            let (ma, mb) = (sa as f64 / values, sb as f64 / values);
            let va = saa as f64 / values - ma * ma;
            let vb = sbb as f64 / values - mb * mb;
            let cov = sab as f64 / values - ma * mb;
            // A flat region correlates with nothing: the worst cost, so texture decides.
            let denom = (va * vb).sqrt();
            if denom < 1e-6 {
                1.0
            } else {
                (1.0 - cov / denom) as f32
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured 8-bit image: a hash of the coordinates.
    fn texture(w: usize, h: usize, ch: usize) -> Image<u8> {
        let data = (0..w * h * ch)
            .map(|i| ((i as u32).wrapping_mul(2654435761) >> 24) as u8)
            .collect();
        Image::from_vec(w, h, ch, data).unwrap()
    }

    /// `img` moved by (sx, sy): out(x, y) = img(x − sx, y − sy), edges repeated.
    fn shifted(img: &Image<u8>, sx: i32, sy: i32) -> Image<u8> {
        let (w, h, ch) = (img.width(), img.height(), img.channels());
        let mut out = Image::new(w, h, ch);
        for y in 0..h {
            for x in 0..w {
                let xs = (x as i32 - sx).clamp(0, w as i32 - 1) as usize;
                let ys = (y as i32 - sy).clamp(0, h as i32 - 1) as usize;
                for c in 0..ch {
                    out.data_mut()[(y * w + x) * ch + c] = img.data()[(ys * w + xs) * ch + c];
                }
            }
        }
        out
    }

    #[test]
    fn finds_a_known_shift_with_both_costs() {
        let left = texture(64, 32, 3);
        let right = shifted(&left, -7, 1);
        let regions = Regions::grid(64, 32, 8).unwrap();
        let search = Search {
            dx: (-12, 0),
            dy: (-2, 2),
        };
        for cost in [Cost::Sad, Cost::Ncc] {
            let m = match_regions(&regions, &left, &right, &search, cost, None).unwrap();
            // Blocks whose shifted copy stays inside the image see the exact shift.
            for (s, m) in m.iter().enumerate() {
                let m = m.unwrap();
                if s % 8 > 0 && s / 8 < 3 {
                    assert_eq!((m.dx, m.dy), (-7, 1), "{cost:?} block {s}");
                    assert!(m.cost.abs() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn bounded_sad_picks_the_same_winner_as_the_plain_sum() {
        // The search without the bound, for comparison.
        fn plain(r: &Regions, s: usize, a: &Image<u8>, b: &Image<u8>, q: &Search) -> Option<Match> {
            let need = r.size(s).div_ceil(2);
            let mut best: Option<Match> = None;
            for dy in q.dy.0..=q.dy.1 {
                for dx in q.dx.0..=q.dx.1 {
                    let Some(c) = region_cost(r, s, a, b, dx, dy, Cost::Sad, need) else {
                        continue;
                    };
                    if best.is_none_or(|b| {
                        c < b.cost || (c == b.cost && dx.abs() + dy.abs() < b.dx.abs() + b.dy.abs())
                    }) {
                        best = Some(Match { dx, dy, cost: c });
                    }
                }
            }
            best
        }
        let left = texture(60, 30, 3);
        // A noisy, shifted, partly flat copy: many near-ties and partial overlaps.
        let mut right = shifted(&left, -4, 1);
        for (i, v) in right.data_mut().iter_mut().enumerate() {
            if i % 7 == 0 {
                *v = v.wrapping_add(9);
            }
            if (i / 3) % 60 < 12 {
                *v = 128;
            }
        }
        let search = Search {
            dx: (-9, 2),
            dy: (-2, 2),
        };
        for block in [3, 5, 8] {
            let regions = Regions::grid(60, 30, block).unwrap();
            for s in 0..regions.count() {
                let fast = best_offset(&regions, s, &left, &right, &search, Cost::Sad);
                assert_eq!(
                    fast,
                    plain(&regions, s, &left, &right, &search),
                    "block {block} region {s}"
                );
            }
        }
    }

    #[test]
    fn ncc_matches_across_a_gain_that_defeats_sad() {
        let left = texture(48, 16, 1);
        let dark =
            Image::from_vec(48, 16, 1, left.data().iter().map(|&v| v / 4).collect()).unwrap();
        let right = shifted(&dark, -5, 0);
        let regions = Regions::grid(48, 16, 8).unwrap();
        let search = Search {
            dx: (-8, 0),
            dy: (0, 0),
        };
        let ncc = match_regions(&regions, &left, &right, &search, Cost::Ncc, None).unwrap();
        assert!(ncc.iter().skip(1).take(4).all(|m| m.unwrap().dx == -5));
        let sel: Vec<bool> = (0..regions.count()).map(|s| s == 2).collect();
        let only = match_regions(&regions, &left, &right, &search, Cost::Sad, Some(&sel)).unwrap();
        assert!(only[0].is_none() && only[2].is_some());
        let bad = Search {
            dx: (1, 0),
            dy: (0, 0),
        };
        assert!(match_regions(&regions, &left, &right, &bad, Cost::Sad, None).is_err());
    }
}
