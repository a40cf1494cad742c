//! The fused path's neighbourhood fill ([module docs](super)). It costs in proportion to the
//! units that need it: it is skipped when no unit is a candidate or none is flagged; otherwise
//! the normalised convolution is computed on 64×64 tiles around the flagged units only (a tile
//! plus the blur radius reproduces the full-frame blur exactly inside the tile), and only the
//! units the σ-Gaussian does not reach with enough confidence consult the pull-push pyramid,
//! evaluated on their cones alone: a level-k value below the floor needs the 3×3 level-(k+1)
//! values `pyr_up` reads, each of those the 5×5 level-k values `pyr_down` reads, down to
//! level-0 tiles. Where the flagged units (or those out of the Gaussian's reach) exceed 1/32 of
//! the frame, their tiles and cones would cover most of it, and level 0 and the pyramid levels
//! are computed densely instead (the push still on the cones). Every value is the core crate's
//! arithmetic in the core crate's order (blur taps, `pyr_down`, `pyr_up`), so the fill equals
//! the reference's full-frame fill bit for bit.

use super::Mosaic;
use crate::hdr::kernel::{polarization_of, Kernel};
use crate::hdr::FillParams;
use hdrkit_core::filter::{
    convolve_row, gaussian_kernel, gaussian_radius, pyr_down, Border, BINOMIAL5,
};
use rayon::prelude::*;

/// Beyond one flagged unit (or one below the σ-Gaussian's floor) per this many units of the
/// frame, the fill is computed densely: the tiles and pyramid cones would cover most of it.
const DENSE_FILL_RATIO: usize = 32;

#[cfg(test)]
thread_local! {
    /// Tests: `Some(true)` forces the dense fill, `Some(false)` the tiles and cones.
    pub(super) static FORCE_FILL: std::cell::Cell<Option<bool>> = const { std::cell::Cell::new(None) };
}

/// The fill mode a test forces (never outside tests).
fn forced_fill_mode() -> Option<bool> {
    #[cfg(test)]
    {
        FORCE_FILL.with(|f| f.get())
    }
    #[cfg(not(test))]
    {
        None
    }
}

/// Side of the square tiles of units the fill's normalised convolution is computed on.
const FILL_TILE: usize = 64;

/// A rectangle of units `[x0, x1) × [y0, y1)`.
#[derive(Clone, Copy)]
struct Rect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

/// The fill's source on row `y`, columns `x0..x0 + n`, of the units: `(s₁, s₂, 1)` where the
/// unit is determined (`Kernel::determined`, same operations, branch-free), zeros elsewhere.
fn source_row<T: Copy + Into<u32>>(
    k: &Kernel,
    m: &Mosaic<T>,
    y: usize,
    x0: usize,
    [a, b, c]: [&mut [f32]; 3],
) {
    let n = a.len();
    let g = &k.g[0][..];
    let rows = [
        &m.data[2 * y * m.mw..][..m.mw],
        &m.data[(2 * y + 1) * m.mw..][..m.mw],
    ];
    let (lo, top) = (k.lo, k.top);
    // `lo..=hi` as one unsigned compare; an empty band (lo > hi, e.g. [0.5, 0.5] on 8 bits)
    // must match no code rather than wrap around to all of them.
    let (span, any) = (k.hi.wrapping_sub(k.lo), u32::from(k.lo <= k.hi));
    // Codes and g of the four planes (de-interleaved), then the branch-free determination.
    let mut z = [[0u32; 64]; 4];
    let mut gv = [[0f32; 64]; 4];
    for start in (0..n).step_by(64) {
        let len = (n - start).min(64);
        for (p, &(r, c)) in m.offs.iter().enumerate() {
            let src = &rows[r][2 * (x0 + start)..2 * (x0 + start + len)];
            for ((o, og), pair) in z[p][..len]
                .iter_mut()
                .zip(gv[p][..len].iter_mut())
                .zip(src.chunks_exact(2))
            {
                *o = pair[c].into();
                *og = g[*o as usize];
            }
        }
        for x in 0..len {
            let zz = [z[0][x], z[1][x], z[2][x], z[3][x]];
            let g4 = [gv[0][x], gv[1][x], gv[2][x], gv[3][x]];
            let well = zz.map(|c| u32::from(c.wrapping_sub(lo) <= span) & any);
            let n_well = well[0] + well[1] + well[2] + well[3];
            let mut gs = g4;
            let mut completed = false;
            for i in 0..4 {
                let model = g4[(i + 1) % 4] + g4[(i + 3) % 4] - g4[(i + 2) % 4];
                let ok = n_well == 3 && well[i] == 0 && k.reject && zz[i] == top && model > g4[i];
                gs[i] = if ok { model } else { gs[i] };
                completed |= ok;
            }
            let s0 = 0.5 * (gs[0] + gs[1] + gs[2] + gs[3]);
            let det = (n_well == 4 || completed) && s0 > 1e-12;
            let o = start + x;
            a[o] = if det { (gs[0] - gs[2]) / s0 } else { 0.0 };
            b[o] = if det { (gs[1] - gs[3]) / s0 } else { 0.0 };
            c[o] = if det { 1.0 } else { 0.0 };
        }
    }
}

/// Output rows per task of [`fill_planes`].
const BLUR_BAND: usize = 32;

/// The fill's level 0, `(G⊗(w·s₁), G⊗(w·s₂), G⊗w)`, on the crop `rect`: the core crate's
/// `gaussian_blur(…, Reflect101)` of the source planes bit for bit (same taps, same order per
/// sample; exact inside the crop farther than the blur radius from a crop edge that is not a
/// frame edge). Bands of rows in parallel, each computing its source and horizontal pass
/// (plus the radius) in scratch, so only the three output planes are allocated.
fn fill_planes<T: Copy + Into<u32> + Sync>(
    k: &Kernel,
    m: &Mosaic<T>,
    rect: Rect,
    sigma: f64,
) -> [Vec<f32>; 3] {
    let (cw, ch) = (rect.x1 - rect.x0, rect.y1 - rect.y0);
    let kern = gaussian_kernel(sigma, gaussian_radius(sigma));
    let r = kern.len() / 2;
    let mut out: [Vec<f32>; 3] = std::array::from_fn(|_| take_zeroed(cw * ch));
    if cw == 0 || ch == 0 {
        return out;
    }
    let [o0, o1, o2] = &mut out;
    o0.par_chunks_mut(cw * BLUR_BAND)
        .zip(o1.par_chunks_mut(cw * BLUR_BAND))
        .zip(o2.par_chunks_mut(cw * BLUR_BAND))
        .enumerate()
        .for_each_init(
            || (vec![0f32; cw], vec![0f32; cw], vec![0f32; cw], Vec::new()),
            |(s0, s1, s2, hz): &mut (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>), (bi, ((a, b), c))| {
                let y0 = bi * BLUR_BAND;
                let y1 = (y0 + BLUR_BAND).min(ch);
                let (h0, h1) = (y0.saturating_sub(r), (y1 + r).min(ch));
                // Horizontal pass of rows h0..h1, three planes interleaved by row.
                hz.resize(3 * cw * (h1 - h0), 0.0);
                for y in h0..h1 {
                    source_row(
                        k,
                        m,
                        rect.y0 + y,
                        rect.x0,
                        [&mut s0[..], &mut s1[..], &mut s2[..]],
                    );
                    let base = 3 * cw * (y - h0);
                    for (i, src) in [&s0[..], &s1[..], &s2[..]].into_iter().enumerate() {
                        convolve_row(
                            &kern,
                            src,
                            &mut hz[base + i * cw..base + (i + 1) * cw],
                            Border::Reflect101,
                        );
                    }
                }
                // Vertical pass: output rows start at 0 and add the taps in order.
                for (i, o) in [a, b, c].into_iter().enumerate() {
                    for y in y0..y1 {
                        let orow = &mut o[(y - y0) * cw..(y - y0 + 1) * cw];
                        for (j, &kv) in kern.iter().enumerate() {
                            let sy = refl(y as isize + j as isize - r as isize, ch);
                            let base = 3 * cw * (sy - h0) + i * cw;
                            for (ov, &sv) in orow.iter_mut().zip(&hz[base..base + cw]) {
                                *ov += kv * sv;
                            }
                        }
                    }
                }
            },
        );
    out
}

/// Large fill planes freed by one call and reused by the next on the same thread, so a video
/// loop does not map, fault in and unmap tens of MB per frame (on a VM each unmap also costs a
/// TLB-shootdown interrupt on the other cores). At most [`POOL_MAX`] buffers are kept.
const POOL_MAX: usize = 12;

/// Planes smaller than this are allocated normally.
const POOL_MIN: usize = 1 << 16;

thread_local! {
    static POOL: std::cell::RefCell<Vec<Vec<f32>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// `n` zeros, in a pooled buffer when one fits.
fn take_zeroed(n: usize) -> Vec<f32> {
    if n >= POOL_MIN {
        let got = POOL.with(|p| {
            let mut p = p.borrow_mut();
            let i = p.iter().position(|v| v.capacity() >= n)?;
            Some(p.swap_remove(i))
        });
        if let Some(mut v) = got {
            v.clear();
            v.resize(n, 0.0);
            return v;
        }
    }
    vec![0f32; n]
}

/// Returns a plane to the pool (dropped when small or the pool is full).
fn give_back(v: Vec<f32>) {
    if v.capacity() >= POOL_MIN {
        POOL.with(|p| {
            let mut p = p.borrow_mut();
            if p.len() < POOL_MAX {
                p.push(v);
            }
        });
    }
}

/// One level of the lazily evaluated pull-push pyramid: the three planes where computed.
struct Level {
    w: usize,
    h: usize,
    p: [Vec<f32>; 3],
    have: Vec<bool>,
}

impl Level {
    fn new(w: usize, h: usize) -> Level {
        Level {
            w,
            h,
            p: std::array::from_fn(|_| take_zeroed(w * h)),
            have: vec![false; w * h],
        }
    }
}

/// `Reflect101` index (as the core crate's pyramids).
#[inline]
fn refl(i: isize, n: usize) -> usize {
    Border::Reflect101
        .index(i, n)
        .expect("reflect-101 always has a sample")
}

/// The fill's level 0 (σ-Gaussian of the determined units' `(s₁, s₂, 1)`) at `pixels`: each
/// missing 64×64 tile is computed on the tile plus the blur radius, which reproduces the
/// full-frame blur exactly inside the tile.
fn ensure_level0<T: Copy + Into<u32> + Sync>(
    k: &Kernel,
    m: &Mosaic<T>,
    sigma: f64,
    lv: &mut Level,
    pixels: &[usize],
) {
    let (w, h) = (lv.w, lv.h);
    let r = gaussian_radius(sigma);
    let tw = w.div_ceil(FILL_TILE);
    let mut tiles: Vec<usize> = pixels
        .iter()
        .filter(|&&p| !lv.have[p])
        .map(|&p| (p / w / FILL_TILE) * tw + (p % w) / FILL_TILE)
        .collect();
    tiles.sort_unstable();
    tiles.dedup();
    let done: Vec<(Rect, [Vec<f32>; 3], Rect)> = tiles
        .par_iter()
        .map(|&t| {
            let (tx, ty) = (t % tw, t / tw);
            let tile = Rect {
                x0: tx * FILL_TILE,
                y0: ty * FILL_TILE,
                x1: ((tx + 1) * FILL_TILE).min(w),
                y1: ((ty + 1) * FILL_TILE).min(h),
            };
            let crop = Rect {
                x0: tile.x0.saturating_sub(r),
                y0: tile.y0.saturating_sub(r),
                x1: (tile.x1 + r).min(w),
                y1: (tile.y1 + r).min(h),
            };
            (tile, fill_planes(k, m, crop, sigma), crop)
        })
        .collect();
    for (tile, planes, crop) in done {
        let cw = crop.x1 - crop.x0;
        for y in tile.y0..tile.y1 {
            let (src, dst) = ((y - crop.y0) * cw + tile.x0 - crop.x0, y * w + tile.x0);
            let n = tile.x1 - tile.x0;
            for (d, s) in lv.p.iter_mut().zip(&planes) {
                d[dst..dst + n].copy_from_slice(&s[src..src + n]);
            }
            lv.have[dst..dst + n].fill(true);
        }
        planes.into_iter().for_each(give_back);
    }
}

/// Pre-push values of pyramid level `k ≥ 1` at `pixels`: `pyr_down` of level `k − 1` (which is
/// made available on the 5×5 footprints first), the core crate's arithmetic per sample.
fn ensure_level<T: Copy + Into<u32> + Sync>(
    kr: &Kernel,
    m: &Mosaic<T>,
    sigma: f64,
    lv: &mut [Level],
    k: usize,
    pixels: &[usize],
) {
    if k == 0 {
        return ensure_level0(kr, m, sigma, &mut lv[0], pixels);
    }
    let missing: Vec<usize> = pixels.iter().copied().filter(|&p| !lv[k].have[p]).collect();
    if missing.is_empty() {
        return;
    }
    let (fw, fh, cw) = (lv[k - 1].w, lv[k - 1].h, lv[k].w);
    let mut want = vec![false; fw * fh];
    let mut foot = Vec::new();
    for &p in &missing {
        let (x, y) = ((p % cw) as isize, (p / cw) as isize);
        for dy in -2..=2 {
            let sy = refl(2 * y + dy, fh);
            for dx in -2..=2 {
                let q = sy * fw + refl(2 * x + dx, fw);
                if !want[q] {
                    want[q] = true;
                    foot.push(q);
                }
            }
        }
    }
    ensure_level(kr, m, sigma, lv, k - 1, &foot);
    let [k0, k1, k2, _, _] = BINOMIAL5;
    let fine = &lv[k - 1];
    let vals: Vec<[f32; 3]> = missing
        .par_iter()
        .map(|&p| {
            let (x, y) = ((p % cw) as isize, (p / cw) as isize);
            let rows = [-2, -1, 0, 1, 2].map(|d| refl(2 * y + d, fh) * fw);
            let cols = [-2, -1, 0, 1, 2].map(|d| refl(2 * x + d, fw));
            std::array::from_fn(|i| {
                let pl = &fine.p[i];
                let t = cols.map(|c| {
                    let r = rows.map(|r| pl[r + c]);
                    k0 * (r[0] + r[4]) + k1 * (r[1] + r[3]) + k2 * r[2]
                });
                k0 * (t[0] + t[4]) + k1 * (t[1] + t[3]) + k2 * t[2]
            })
        })
        .collect();
    let lk = &mut lv[k];
    for (&p, v) in missing.iter().zip(&vals) {
        for (pl, &x) in lk.p.iter_mut().zip(v) {
            pl[p] = x;
        }
        lk.have[p] = true;
    }
}

/// `(d·cos 2θ, d·sin 2θ, d, θ)` from the neighbourhood for each unit of `units` (indices into
/// the `w × h` units), `None` below the confidence floor: the reference's `Fill::at` over its
/// full-frame blur and pull-push, evaluated only where the units need it (module docs).
pub(super) fn fill_at<T: Copy + Into<u32> + Sync>(
    k: &Kernel,
    m: &Mosaic<T>,
    (w, h): (usize, usize),
    fp: &FillParams,
    units: &[usize],
) -> Vec<Option<[f32; 4]>> {
    let floor = fp.min_confidence as f32;
    let at = |p: [&[f32]; 3], i: usize| {
        let d = p[2][i];
        (d > 0.0 && d >= floor).then(|| polarization_of(p[0][i] / d, p[1][i] / d))
    };
    // Dense: level 0 on the whole frame and each pyramid level by `pyr_down` of the whole
    // level below (as the reference builds them), cheaper than tiles and cones when those would
    // cover most of the frame; the push is evaluated on the cones either way.
    let full = || Level {
        w,
        h,
        p: fill_planes(
            k,
            m,
            Rect {
                x0: 0,
                y0: 0,
                x1: w,
                y1: h,
            },
            fp.sigma,
        ),
        have: Vec::new(),
    };
    let force = forced_fill_mode();
    let mut dense = force.unwrap_or(units.len() * DENSE_FILL_RATIO > w * h);
    let mut lv = vec![if dense { full() } else { Level::new(w, h) }];
    if !dense {
        ensure_level(k, m, fp.sigma, &mut lv, 0, units);
        if fp.levels > 0 && force.is_none() {
            let l0 = &lv[0];
            let deep = units.iter().filter(|&&p| l0.p[2][p] < floor).count();
            if deep * DENSE_FILL_RATIO > w * h {
                dense = true;
                let lazy = std::mem::replace(&mut lv[0], full());
                lazy.p.into_iter().for_each(give_back);
            }
        }
    }
    // Pull: the units below the floor at level k need level k + 1 around them (pyr_up's 3×3).
    let mut need: Vec<Vec<usize>> = vec![units.to_vec()];
    loop {
        let top = need.len() - 1;
        let l = &lv[top];
        if top >= fp.levels || (l.w <= 1 && l.h <= 1) {
            break;
        }
        let deep: Vec<usize> = need[top]
            .iter()
            .copied()
            .filter(|&p| l.p[2][p] < floor)
            .collect();
        if deep.is_empty() {
            break;
        }
        let (cw, ch) = (l.w.div_ceil(2), l.h.div_ceil(2));
        let prev = |i: usize, n: usize| if i > 0 { i - 1 } else { n.min(2) - 1 };
        let next = |i: usize, n: usize| (i + 1).min(n - 1);
        let mut want = vec![false; cw * ch];
        let mut next_need = Vec::new();
        for p in deep {
            let (i, j) = (p / l.w / 2, (p % l.w) / 2);
            for y in [prev(i, ch), i, next(i, ch)] {
                for x in [prev(j, cw), j, next(j, cw)] {
                    let q = y * cw + x;
                    if !want[q] {
                        want[q] = true;
                        next_need.push(q);
                    }
                }
            }
        }
        if dense {
            let p = lv[top]
                .p
                .each_ref()
                .map(|pl| pyr_down(pl, lv[top].w, lv[top].h).0);
            lv.push(Level {
                w: cw,
                h: ch,
                p,
                have: Vec::new(),
            });
        } else {
            lv.push(Level::new(cw, ch));
            ensure_level(k, m, fp.sigma, &mut lv, top + 1, &next_need);
        }
        need.push(next_need);
    }
    // Push, coarsest first: below the floor a value becomes pyr_up of the level above.
    for kk in (0..need.len() - 1).rev() {
        let (lo, hi) = lv.split_at_mut(kk + 1);
        let (fine, coarse) = (&mut lo[kk], &hi[0]);
        let (cw, ch) = (coarse.w, coarse.h);
        let prev = |i: usize, n: usize| if i > 0 { i - 1 } else { n.min(2) - 1 };
        let next = |i: usize, n: usize| (i + 1).min(n - 1);
        let fw = fine.w;
        let up: Vec<(usize, [f32; 3])> = need[kk]
            .par_iter()
            .filter(|&&p| fine.p[2][p] < floor)
            .map(|&p| {
                let (y, x) = (p / fw, p % fw);
                let (i, j) = (y / 2, x / 2);
                let v = std::array::from_fn(|c| {
                    let pl = &coarse.p[c];
                    let col = |cx: usize| {
                        let at = |ry: usize| pl[ry * cw + cx];
                        if y % 2 == 0 {
                            0.125 * (at(prev(i, ch)) + at(next(i, ch))) + 0.75 * at(i)
                        } else {
                            0.5 * (at(i) + at(next(i, ch)))
                        }
                    };
                    if x % 2 == 0 {
                        0.125 * (col(prev(j, cw)) + col(next(j, cw))) + 0.75 * col(j)
                    } else {
                        0.5 * (col(j) + col(next(j, cw)))
                    }
                });
                (p, v)
            })
            .collect();
        for (p, v) in up {
            for (pl, x) in fine.p.iter_mut().zip(v) {
                pl[p] = x;
            }
        }
    }
    let l0 = &lv[0];
    let p = [&l0.p[0][..], &l0.p[1][..], &l0.p[2][..]];
    let res = units.par_iter().map(|&u| at(p, u)).collect();
    for l in lv {
        l.p.into_iter().for_each(give_back);
    }
    res
}
