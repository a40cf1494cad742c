//! Iterative disparity propagation (IDP, seed 002 §3.4.3.1, Eq. 3.7): regions that cannot be
//! matched (clipped in the current view, R₂) take the mean offset of their adjacent regions with
//! a valid offset, filling clipped areas from the outside in.

use crate::error::{Result, StereoError};

/// The outcome of [`propagate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Propagation {
    /// Offset (dx, dy) of every region: the given one for valid regions, the propagated mean for
    /// filled ones, (0, 0) for regions that were neither valid nor filled.
    pub offsets: Vec<(f32, f32)>,
    /// The iteration (1-based) in which each region was filled; 0 for regions valid from the
    /// start and for those never filled.
    pub filled_at: Vec<u32>,
    /// Iterations that filled at least one region.
    pub iterations: usize,
    /// Regions to fill that no valid region could reach (their component has no valid region);
    /// they keep offset (0, 0).
    pub unfilled: Vec<u32>,
}

impl Propagation {
    /// The offsets rounded to whole pixels, for fetching.
    pub fn rounded(&self) -> Vec<(i32, i32)> {
        self.offsets
            .iter()
            .map(|&(dx, dy)| (dx.round() as i32, dy.round() as i32))
            .collect()
    }
}

/// Propagates offsets over a region adjacency graph (as from
/// [`Regions::adjacency`](crate::Regions::adjacency)). `valid[s]` is the offset of a region with
/// a valid one (R₃, matched), `fill[s]` marks the regions to fill (R₂). In every iteration each
/// unfilled region adjacent to at least one valid region gets the mean of those neighbours'
/// offsets (Eq. 3.7); all of them become valid after the iteration. Regions neither valid nor
/// to be filled (R₁) neither receive nor pass on offsets. Stops when nothing is left to fill or
/// an iteration fills nothing.
pub fn propagate(
    adjacency: &[Vec<u32>],
    valid: &[Option<(f32, f32)>],
    fill: &[bool],
) -> Result<Propagation> {
    let n = adjacency.len();
    if valid.len() != n || fill.len() != n {
        return Err(StereoError::Mismatch(format!(
            "{} offsets and {} fill flags for {n} regions",
            valid.len(),
            fill.len()
        )));
    }
    if let Some((s, l)) = adjacency
        .iter()
        .enumerate()
        .find_map(|(s, a)| a.iter().find(|&&l| l as usize >= n).map(|&l| (s, l)))
    {
        return Err(StereoError::Mismatch(format!(
            "region {s} is adjacent to region {l}, but there are only {n}"
        )));
    }
    let mut offsets: Vec<(f32, f32)> = valid.iter().map(|v| v.unwrap_or((0.0, 0.0))).collect();
    let mut is_valid: Vec<bool> = valid.iter().map(Option::is_some).collect();
    let mut filled_at = vec![0u32; n];
    let mut todo: Vec<u32> = (0..n as u32)
        .filter(|&s| fill[s as usize] && !is_valid[s as usize])
        .collect();
    let mut iterations = 0;
    let mut newly = Vec::new();
    while !todo.is_empty() {
        newly.clear();
        todo.retain(|&s| {
            let (mut sx, mut sy, mut k) = (0f64, 0f64, 0usize);
            for &t in &adjacency[s as usize] {
                if is_valid[t as usize] {
                    sx += offsets[t as usize].0 as f64;
                    sy += offsets[t as usize].1 as f64;
                    k += 1;
                }
            }
            if k == 0 {
                return true;
            }
            newly.push((s, ((sx / k as f64) as f32, (sy / k as f64) as f32)));
            false
        });
        if newly.is_empty() {
            break;
        }
        iterations += 1;
        for &(s, o) in &newly {
            offsets[s as usize] = o;
            is_valid[s as usize] = true;
            filled_at[s as usize] = iterations as u32;
        }
    }
    Ok(Propagation {
        offsets,
        filled_at,
        iterations,
        unfilled: todo,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Regions;

    #[test]
    fn fills_a_hole_from_the_outside_in() {
        // A 5x5 grid of 1-pixel regions; the centre 3x3 is the hole, the ring has offset −4
        // on the left half and −6 on the right half.
        let r = Regions::grid(5, 5, 1).unwrap();
        let adj = r.adjacency();
        let hole = |s: usize| (1..4).contains(&(s % 5)) && (1..4).contains(&(s / 5));
        let valid: Vec<Option<(f32, f32)>> = (0..25)
            .map(|s| {
                if hole(s) {
                    None
                } else if s % 5 < 3 {
                    Some((-4.0, 0.0))
                } else {
                    Some((-6.0, 1.0))
                }
            })
            .collect();
        let fill: Vec<bool> = (0..25).map(hole).collect();
        let p = propagate(&adj, &valid, &fill).unwrap();
        assert_eq!(p.iterations, 2, "ring first, then the centre");
        assert!(p.unfilled.is_empty());
        assert_eq!(p.filled_at[12], 2);
        assert_eq!(p.filled_at[6], 1);
        // Region 6 (x 1, y 1) touches 1 (−4) and 5 (−4); region 8 touches 3 (−6) and 9 (−6).
        assert_eq!(p.offsets[6], (-4.0, 0.0));
        assert_eq!(p.offsets[8], (-6.0, 1.0));
        // Region 7 (x 2, y 1) touches only 2 (−4) in the first iteration.
        assert_eq!(p.offsets[7], (-4.0, 0.0));
        // The centre averages 7 (−4, 0), 11 (−4, 0), 13 (−6, 1), 17 (−4, 0) of the first
        // iteration.
        assert_eq!(p.offsets[12], (-4.5, 0.25));
        assert_eq!(p.rounded()[12], (-5, 0));
    }

    #[test]
    fn isolated_regions_are_reported() {
        // Regions 0-1 valid/fill, 2-3 a separate component with nothing valid, 4 is R1 between.
        let adj = vec![vec![1], vec![0, 4], vec![3, 4], vec![2], vec![1, 2]];
        let valid = vec![Some((2.0, 0.0)), None, None, None, None];
        let fill = vec![false, true, true, true, false];
        let p = propagate(&adj, &valid, &fill).unwrap();
        assert_eq!(p.offsets[1], (2.0, 0.0));
        assert_eq!(p.unfilled, vec![2, 3]);
        assert_eq!(p.offsets[2], (0.0, 0.0));
        assert_eq!(p.iterations, 1);
        assert!(propagate(&adj, &valid[..2], &fill).is_err());
        assert!(propagate(&[vec![3]], &[None], &[true]).is_err());
    }
}
