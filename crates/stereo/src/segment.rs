//! Edge-preserving over-segmentation (seed 002 §3.4.4): regions that follow object boundaries
//! instead of square blocks, so a region's pixels share one depth more often.
//!
//! The method in the spirit of the seed's region fitting with a majority filter between fitting
//! steps: start from a square grid of `cell` pixels; each fitting step moves boundary pixels to
//! the 4-adjacent region (their own or a neighbour's) whose mean colour is closest, plus a small
//! compactness term (distance to the region's centroid in cells, as in SLIC); a 3×3 majority
//! filter then removes thin strands, and the region statistics are refreshed. At the
//! end every region is split into its 4-connected pieces and pieces below `min_size` pixels are
//! merged into their most similar neighbour, so every region is one connected piece.
//!
//! Every pass reads the previous labels and writes new ones (rows in parallel) and the
//! statistics are integer sums, so the result does not depend on the thread count.

use crate::error::{Result, StereoError};
use crate::regions::Regions;
use hdrkit_core::Image;
use rayon::prelude::*;

/// Parameters of [`oversegment`].
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentParams {
    /// Side of the initial square grid cells in pixels (the seed: 15).
    pub cell: usize,
    /// Fitting steps, each followed by a majority filter. Default 4.
    pub iterations: usize,
    /// Weight of the spatial term: a pixel one cell away from a region's centroid costs as much
    /// as an RMS colour difference of `compactness` code values. Default 10.
    pub compactness: f32,
    /// Pieces smaller than this (pixels) are merged into a neighbour. Default `cell² / 4`
    /// when `None`.
    pub min_size: Option<usize>,
}

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams {
            cell: 15,
            iterations: 4,
            compactness: 10.0,
            min_size: None,
        }
    }
}

impl SegmentParams {
    /// The smallest region size kept (see [`SegmentParams::min_size`]).
    pub fn min_region(&self) -> usize {
        self.min_size.unwrap_or(self.cell * self.cell / 4).max(1)
    }
}

/// Over-segments an 8-bit image (any channel count) into connected, edge-following regions.
pub fn oversegment(image: &Image<u8>, params: &SegmentParams) -> Result<Regions> {
    let (w, h, ch) = (image.width(), image.height(), image.channels());
    if w == 0 || h == 0 || ch == 0 {
        return Err(StereoError::Parameter(format!(
            "cannot segment an empty {w}x{h} image with {ch} channels"
        )));
    }
    if params.cell == 0 {
        return Err(StereoError::Parameter(
            "segmentation cell size must be at least 1 pixel".into(),
        ));
    }
    if !(params.compactness.is_finite() && params.compactness >= 0.0) {
        return Err(StereoError::Parameter(format!(
            "compactness {} is not a finite number >= 0",
            params.compactness
        )));
    }
    let cell = params.cell;
    let grid = Regions::grid(w, h, cell)?;
    let n = grid.count();
    let mut labels = grid.labels().to_vec();
    let mut next = vec![0u32; w * h];
    let img = Plane {
        data: image.data(),
        w,
        h,
        ch,
    };
    let spatial = params.compactness * params.compactness / (cell * cell) as f32;
    for _ in 0..params.iterations {
        let stats = Stats::of(&img, &labels, n);
        assign_pass(&img, &labels, &mut next, &stats, spatial);
        std::mem::swap(&mut labels, &mut next);
        majority_pass(w, h, &labels, &mut next);
        std::mem::swap(&mut labels, &mut next);
    }
    let mut comps = connected_components(w, h, &labels);
    merge_small(&img, &mut comps, params.min_region());
    Regions::from_labels(w, h, comps)
}

struct Plane<'a> {
    data: &'a [u8],
    w: usize,
    h: usize,
    ch: usize,
}

/// Per-label mean colour and centroid.
struct Stats {
    ch: usize,
    mean: Vec<f32>,
    cx: Vec<f32>,
    cy: Vec<f32>,
}

impl Stats {
    fn of(img: &Plane, labels: &[u32], n: usize) -> Stats {
        let (w, ch) = (img.w, img.ch);
        let stride = ch + 3;
        let rows_per_chunk = 32;
        let sums = labels
            .par_chunks(w * rows_per_chunk)
            .enumerate()
            .map(|(k, chunk)| {
                let mut s = vec![0u64; n * stride];
                for (r, row) in chunk.chunks_exact(w).enumerate() {
                    let y = (k * rows_per_chunk + r) as u64;
                    let px = &img.data[(k * rows_per_chunk + r) * w * ch..][..w * ch];
                    for (x, (&l, p)) in row.iter().zip(px.chunks_exact(ch)).enumerate() {
                        let e = &mut s[l as usize * stride..(l as usize + 1) * stride];
                        for (e, &v) in e.iter_mut().zip(p) {
                            *e += v as u64;
                        }
                        e[ch] += 1;
                        e[ch + 1] += x as u64;
                        e[ch + 2] += y;
                    }
                }
                s
            })
            .reduce(
                || vec![0u64; n * stride],
                |mut a, b| {
                    for (a, b) in a.iter_mut().zip(&b) {
                        *a += b;
                    }
                    a
                },
            );
        let mut mean = vec![0f32; n * ch];
        let mut cx = vec![0f32; n];
        let mut cy = vec![0f32; n];
        for l in 0..n {
            let e = &sums[l * stride..(l + 1) * stride];
            let cnt = e[ch].max(1) as f64;
            for c in 0..ch {
                mean[l * ch + c] = (e[c] as f64 / cnt) as f32;
            }
            cx[l] = (e[ch + 1] as f64 / cnt) as f32;
            cy[l] = (e[ch + 2] as f64 / cnt) as f32;
        }
        Stats { ch, mean, cx, cy }
    }

    #[inline]
    fn cost(&self, l: u32, px: &[u8], x: f32, y: f32, spatial: f32) -> f32 {
        let l = l as usize;
        let m = &self.mean[l * self.ch..(l + 1) * self.ch];
        let colour: f32 = px
            .iter()
            .zip(m)
            .map(|(&v, &m)| (v as f32 - m) * (v as f32 - m))
            .sum::<f32>()
            / self.ch as f32;
        let (dx, dy) = (x - self.cx[l], y - self.cy[l]);
        colour + spatial * (dx * dx + dy * dy)
    }
}

/// One fitting pass: every pixel on a region boundary takes the cheapest of its own and its
/// 4-neighbours' labels.
fn assign_pass(img: &Plane, labels: &[u32], out: &mut [u32], stats: &Stats, spatial: f32) {
    let (w, h, ch) = (img.w, img.h, img.ch);
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let cur = &labels[y * w..(y + 1) * w];
        for x in 0..w {
            let own = cur[x];
            let mut cand = [own; 4];
            let mut k = 0;
            let mut push = |l: u32| {
                if l != own && !cand[..k].contains(&l) {
                    cand[k] = l;
                    k += 1;
                }
            };
            if x > 0 {
                push(cur[x - 1]);
            }
            if x + 1 < w {
                push(cur[x + 1]);
            }
            if y > 0 {
                push(labels[(y - 1) * w + x]);
            }
            if y + 1 < h {
                push(labels[(y + 1) * w + x]);
            }
            if k == 0 {
                row[x] = own;
                continue;
            }
            let px = &img.data[(y * w + x) * ch..(y * w + x + 1) * ch];
            let (fx, fy) = (x as f32, y as f32);
            let mut best = own;
            let mut best_cost = stats.cost(own, px, fx, fy, spatial);
            for &l in &cand[..k] {
                let c = stats.cost(l, px, fx, fy, spatial);
                if c < best_cost {
                    best = l;
                    best_cost = c;
                }
            }
            row[x] = best;
        }
    });
}

/// 3×3 majority (mode) filter on labels; ties keep the pixel's own label, otherwise the first
/// in scan order.
fn majority_pass(w: usize, h: usize, labels: &[u32], out: &mut [u32]) {
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let ys = y.saturating_sub(1)..(y + 2).min(h);
        for (x, o) in row.iter_mut().enumerate() {
            let own = labels[y * w + x];
            let xs = x.saturating_sub(1)..(x + 2).min(w);
            let mut vals = [own; 9];
            let mut k = 0;
            let mut n_own = 0;
            for yy in ys.clone() {
                for &l in &labels[yy * w + xs.start..yy * w + xs.end] {
                    n_own += (l == own) as usize;
                    vals[k] = l;
                    k += 1;
                }
            }
            // No other label can outnumber one that holds half the window.
            if 2 * n_own >= k {
                *o = own;
                continue;
            }
            // Distinct labels with their counts (own first, so it wins ties).
            let mut distinct = [(own, n_own); 9];
            let mut m = 1;
            for &l in &vals[..k] {
                if l == own {
                    continue;
                }
                match distinct[1..m].iter_mut().find(|d| d.0 == l) {
                    Some(d) => d.1 += 1,
                    None => {
                        distinct[m] = (l, 1);
                        m += 1;
                    }
                }
            }
            let mut best = distinct[0];
            for &d in &distinct[1..m] {
                if d.1 > best.1 {
                    best = d;
                }
            }
            *o = best.0;
        }
    });
}

/// Relabels every 4-connected piece of equal labels with its own label.
fn connected_components(w: usize, h: usize, labels: &[u32]) -> Vec<u32> {
    let mut comp = vec![u32::MAX; w * h];
    let mut stack = Vec::new();
    let mut next = 0u32;
    for start in 0..w * h {
        if comp[start] != u32::MAX {
            continue;
        }
        let l = labels[start];
        comp[start] = next;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            let mut visit = |j: usize| {
                if comp[j] == u32::MAX && labels[j] == l {
                    comp[j] = next;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < h {
                visit(i + w);
            }
        }
        next += 1;
    }
    comp
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let p = parent[a as usize];
        parent[a as usize] = parent[p as usize];
        a = p;
    }
    a
}

/// Merges connected pieces smaller than `min` pixels into the adjacent piece with the closest
/// mean colour, until none is left (or none can merge). Pieces stay connected: only adjacent
/// pieces are joined.
fn merge_small(img: &Plane, comps: &mut [u32], min: usize) {
    let (w, h, ch) = (img.w, img.h, img.ch);
    for _ in 0..8 {
        let n = comps.iter().max().map_or(0, |&m| m as usize + 1);
        let mut size = vec![0usize; n];
        let mut sum = vec![0u64; n * ch];
        for (i, &l) in comps.iter().enumerate() {
            size[l as usize] += 1;
            for c in 0..ch {
                sum[l as usize * ch + c] += img.data[i * ch + c] as u64;
            }
        }
        let small: Vec<bool> = size.iter().map(|&s| s > 0 && s < min).collect();
        if !small.contains(&true) {
            return;
        }
        // (small piece, neighbour) pairs along every boundary.
        let mut pairs = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let a = comps[y * w + x];
                let mut edge = |b: u32| {
                    if a != b {
                        if small[a as usize] {
                            pairs.push((a, b));
                        }
                        if small[b as usize] {
                            pairs.push((b, a));
                        }
                    }
                };
                if x + 1 < w {
                    edge(comps[y * w + x + 1]);
                }
                if y + 1 < h {
                    edge(comps[(y + 1) * w + x]);
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let mean = |l: u32, c: usize| sum[l as usize * ch + c] as f64 / size[l as usize] as f64;
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let mut merged = false;
        let mut i = 0;
        while i < pairs.len() {
            let a = pairs[i].0;
            let mut best = (f64::INFINITY, u32::MAX);
            while i < pairs.len() && pairs[i].0 == a {
                let b = pairs[i].1;
                let d: f64 = (0..ch).map(|c| (mean(a, c) - mean(b, c)).powi(2)).sum();
                if d < best.0 {
                    best = (d, b);
                }
                i += 1;
            }
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, best.1));
            if ra != rb {
                parent[ra.max(rb) as usize] = ra.min(rb);
                merged = true;
            }
        }
        if !merged {
            return;
        }
        for l in comps.iter_mut() {
            *l = find(&mut parent, *l);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_split_disconnected_labels() {
        let labels = vec![0, 1, 0, 0, 1, 0];
        let c = connected_components(3, 2, &labels);
        assert_eq!(c, vec![0, 1, 2, 0, 1, 2]);
    }

    #[test]
    fn majority_filter_removes_a_single_pixel() {
        let mut labels = vec![0u32; 25];
        labels[12] = 7;
        let mut out = vec![0u32; 25];
        majority_pass(5, 5, &labels, &mut out);
        assert!(out.iter().all(|&l| l == 0));
    }

    #[test]
    fn rejects_bad_parameters() {
        let img = Image::from_vec(4, 4, 1, vec![0u8; 16]).unwrap();
        let p = SegmentParams {
            cell: 0,
            ..SegmentParams::default()
        };
        assert!(oversegment(&img, &p).is_err());
        let r = oversegment(&img, &SegmentParams::default()).unwrap();
        assert_eq!(r.count(), 1);
    }
}
