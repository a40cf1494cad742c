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
    let pieces = connected_pieces(&img, &labels, params.min_region());
    Regions::from_labels(w, h, pieces)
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
                let mut acc = vec![0u64; ch];
                for (r, row) in chunk.chunks_exact(w).enumerate() {
                    let y = (k * rows_per_chunk + r) as u64;
                    let px = &img.data[(k * rows_per_chunk + r) * w * ch..][..w * ch];
                    // One update per run of equal labels.
                    let mut x0 = 0;
                    for x in 1..=w {
                        if x < w && row[x] == row[x0] {
                            continue;
                        }
                        let l = row[x0] as usize;
                        acc.fill(0);
                        for p in px[x0 * ch..x * ch].chunks_exact(ch) {
                            for (a, &v) in acc.iter_mut().zip(p) {
                                *a += v as u64;
                            }
                        }
                        let e = &mut s[l * stride..(l + 1) * stride];
                        for (e, a) in e.iter_mut().zip(&acc) {
                            *e += a;
                        }
                        let len = (x - x0) as u64;
                        e[ch] += len;
                        e[ch + 1] += (x0 + x - 1) as u64 * len / 2;
                        e[ch + 2] += y * len;
                        x0 = x;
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
    let init = || (vec![0u8; w], vec![0u8; w + 1]);
    out.par_chunks_mut(w)
        .enumerate()
        .for_each_init(init, |(v, e), (y, row)| {
            let cur = &labels[y * w..(y + 1) * w];
            row.copy_from_slice(cur);
            uniform(labels, w, h, y, v, e);
            for x in 0..w {
                // Interior pixels (all 4-neighbours in the same region) stay.
                if v[x] & e[x] & e[x + 1] != 0 {
                    continue;
                }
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

/// Row `y`'s uniformity flags, branch-free over whole rows: `v[x]` = 1 when the pixels above and
/// below have its label, `e[x]` = 1 when pixel x − 1 has the label of pixel x (`e[0] = e[w] =
/// 1`: the border counts as the same region).
fn uniform(labels: &[u32], w: usize, h: usize, y: usize, v: &mut [u8], e: &mut [u8]) {
    let cur = &labels[y * w..(y + 1) * w];
    let up = if y > 0 {
        &labels[(y - 1) * w..y * w]
    } else {
        cur
    };
    let dn = if y + 1 < h {
        &labels[(y + 1) * w..(y + 2) * w]
    } else {
        cur
    };
    for (((v, &c), &u), &d) in v.iter_mut().zip(cur).zip(up).zip(dn) {
        *v = ((c == u) & (c == d)) as u8;
    }
    e[0] = 1;
    e[w] = 1;
    for (e, p) in e[1..w].iter_mut().zip(cur.windows(2)) {
        *e = (p[0] == p[1]) as u8;
    }
}

/// 3×3 majority (mode) filter on labels; ties keep the pixel's own label, otherwise the first
/// in scan order.
fn majority_pass(w: usize, h: usize, labels: &[u32], out: &mut [u32]) {
    let init = || (vec![0u8; w], vec![0u8; w + 1]);
    out.par_chunks_mut(w)
        .enumerate()
        .for_each_init(init, |(v, e), (y, row)| {
            let ys = y.saturating_sub(1)..(y + 2).min(h);
            row.copy_from_slice(&labels[y * w..(y + 1) * w]);
            uniform(labels, w, h, y, v, e);
            for (x, o) in row.iter_mut().enumerate() {
                // A uniform 3×3 window keeps its label.
                let left = if x > 0 { v[x - 1] } else { 1 };
                let right = if x + 1 < w { v[x + 1] } else { 1 };
                if v[x] & e[x] & e[x + 1] & left & right != 0 {
                    continue;
                }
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

/// A horizontal run of equal labels.
#[derive(Clone, Copy)]
struct LabelRun {
    x0: u32,
    x1: u32,
    label: u32,
}

/// The label runs of every row, with the index of each row's first run (`h + 1` entries).
fn label_runs(w: usize, h: usize, labels: &[u32]) -> (Vec<LabelRun>, Vec<usize>) {
    let mut runs = Vec::with_capacity(w * h / 4);
    let mut starts = Vec::with_capacity(h + 1);
    for row in labels.chunks_exact(w) {
        starts.push(runs.len());
        let mut x0 = 0;
        for x in 1..=w {
            if x == w || row[x] != row[x0] {
                runs.push(LabelRun {
                    x0: x0 as u32,
                    x1: x as u32,
                    label: row[x0],
                });
                x0 = x;
            }
        }
    }
    starts.push(runs.len());
    (runs, starts)
}

/// Calls `f(i, j)` for every pair of runs on rows `y − 1` (i) and `y` (j) that touch vertically.
fn overlaps(runs: &[LabelRun], starts: &[usize], y: usize, mut f: impl FnMut(usize, usize)) {
    let (mut i, mut j) = (starts[y - 1], starts[y]);
    let (ie, je) = (starts[y], starts[y + 1]);
    while i < ie && j < je {
        if runs[i].x0 < runs[j].x1 && runs[j].x0 < runs[i].x1 {
            f(i, j);
        }
        if runs[i].x1 <= runs[j].x1 {
            i += 1;
        } else {
            j += 1;
        }
    }
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let p = parent[parent[a as usize] as usize];
        parent[a as usize] = p;
        a = p;
    }
    a
}

/// Joins the sets of `a` and `b` under the smaller root; returns false when already joined.
fn union(parent: &mut [u32], a: u32, b: u32) -> bool {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra == rb {
        return false;
    }
    parent[ra.max(rb) as usize] = ra.min(rb);
    true
}

/// Splits every label into its 4-connected pieces and merges pieces smaller than `min` pixels
/// into the adjacent piece with the closest mean colour (repeatedly, as merged pieces may still
/// be small). Only adjacent pieces are joined, so every result is connected. Works on runs:
/// union-find over runs for the pieces, then over pieces for the merging.
fn connected_pieces(img: &Plane, labels: &[u32], min: usize) -> Vec<u32> {
    let (w, h, ch) = (img.w, img.h, img.ch);
    let (runs, starts) = label_runs(w, h, labels);
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for y in 1..h {
        overlaps(&runs, &starts, y, |i, j| {
            if runs[i].label == runs[j].label {
                union(&mut parent, i as u32, j as u32);
            }
        });
    }
    // Compact piece ids per run.
    let mut piece_of_root = vec![u32::MAX; runs.len()];
    let mut piece = vec![0u32; runs.len()];
    let mut n = 0u32;
    for (r, p) in piece.iter_mut().enumerate() {
        let root = find(&mut parent, r as u32) as usize;
        if piece_of_root[root] == u32::MAX {
            piece_of_root[root] = n;
            n += 1;
        }
        *p = piece_of_root[root];
    }
    let n = n as usize;
    // Sizes and colour sums per piece.
    let mut size = vec![0u64; n];
    let mut sum = vec![0u64; n * ch];
    for y in 0..h {
        for r in starts[y]..starts[y + 1] {
            let p = piece[r] as usize;
            let run = runs[r];
            size[p] += (run.x1 - run.x0) as u64;
            let px = &img.data[(y * w + run.x0 as usize) * ch..(y * w + run.x1 as usize) * ch];
            for v in px.chunks_exact(ch) {
                for (s, &v) in sum[p * ch..(p + 1) * ch].iter_mut().zip(v) {
                    *s += v as u64;
                }
            }
        }
    }
    if size.iter().any(|&s| (s as usize) < min) {
        // Adjacent piece pairs: neighbouring runs of a row, touching runs of consecutive rows.
        let mut pairs = Vec::new();
        for y in 0..h {
            for r in starts[y] + 1..starts[y + 1] {
                pairs.push((piece[r - 1], piece[r]));
            }
            if y > 0 {
                overlaps(&runs, &starts, y, |i, j| {
                    if piece[i] != piece[j] {
                        pairs.push((piece[i], piece[j]));
                    }
                });
            }
        }
        for p in &mut pairs {
            *p = (p.0.min(p.1), p.0.max(p.1));
        }
        pairs.sort_unstable();
        pairs.dedup();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let mut best = vec![(f64::INFINITY, u32::MAX); n];
        for _ in 0..8 {
            best.fill((f64::INFINITY, u32::MAX));
            let small = |r: u32, size: &[u64]| (size[r as usize] as usize) < min;
            for &(a, b) in &pairs {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                if ra == rb {
                    continue;
                }
                let d = colour_distance(&sum, &size, ch, ra, rb);
                for (x, y) in [(ra, rb), (rb, ra)] {
                    if small(x, &size) && d < best[x as usize].0 {
                        best[x as usize] = (d, y);
                    }
                }
            }
            let mut merged = false;
            for a in 0..n as u32 {
                let b = best[a as usize].1;
                if b == u32::MAX {
                    continue;
                }
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                if union(&mut parent, ra, rb) {
                    let (keep, gone) = (ra.min(rb) as usize, ra.max(rb) as usize);
                    size[keep] += size[gone];
                    for c in 0..ch {
                        sum[keep * ch + c] += sum[gone * ch + c];
                    }
                    merged = true;
                }
            }
            if !merged {
                break;
            }
        }
        for p in piece.iter_mut() {
            *p = find(&mut parent, *p);
        }
    }
    let mut out = vec![0u32; w * h];
    for y in 0..h {
        for r in starts[y]..starts[y + 1] {
            let run = runs[r];
            out[y * w + run.x0 as usize..y * w + run.x1 as usize].fill(piece[r]);
        }
    }
    out
}

fn colour_distance(sum: &[u64], size: &[u64], ch: usize, a: u32, b: u32) -> f64 {
    let (a, b) = (a as usize, b as usize);
    let (na, nb) = (size[a] as f64, size[b] as f64);
    (0..ch)
        .map(|c| (sum[a * ch + c] as f64 / na - sum[b * ch + c] as f64 / nb).powi(2))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_split_disconnected_labels_and_merge_small_ones() {
        let data = vec![10u8, 200, 10, 10, 200, 10];
        let img = Plane {
            data: &data,
            w: 3,
            h: 2,
            ch: 1,
        };
        let labels = vec![0, 1, 0, 0, 1, 0];
        assert_eq!(connected_pieces(&img, &labels, 1), vec![0, 1, 2, 0, 1, 2]);
        // Pieces of 2 pixels below 3: the middle one joins the first, then both the third.
        assert_eq!(connected_pieces(&img, &labels, 3), vec![0; 6]);
        // A U shape of label 0 around label 1 is one piece.
        let u = vec![0, 1, 0, 0, 0, 0];
        assert_eq!(connected_pieces(&img, &u, 1), vec![0, 1, 0, 0, 0, 0]);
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
