//! The fused mosaic → HDR path for video ([`reconstruct_mosaic`], [`reconstruct_mosaic_into`]):
//! the same results as `split_superpixel` + [`reconstruct`], read straight from the mosaic.
//!
//! Per row of units, three passes over small row buffers:
//!
//! 1. **Gather** (scalar): the four codes of each unit from the two mosaic rows, their `g`, the
//!    Eq. 16 pair weights (and Eq. 13 base weights when the method needs them), and per-unit
//!    flags: any code black or saturated (rejected), which pairs / codes are well exposed,
//!    whether the unit is a fill candidate (two or more saturated or dim pixels).
//! 2. **Kernel** (branch-free, auto-vectorised): Stokes, the clamped `(d·cos 2θ, d·sin 2θ)`,
//!    d and θ (θ from the polynomial [`fast_atan2`], within 3.1e-7 rad of `atan2`, so AoP is
//!    within 1.6e-7 rad of the reference, modulo π), Eq. 16 and/or Eq. 13 with the Eq. 7
//!    exposures, the weight, and the "ordinary" mask: no code rejected and the estimate has a
//!    well-exposed sample. For an ordinary unit the reference ([`Kernel::unit`]) runs exactly
//!    these operations in this order, so value, weight and DoP are bit-identical to it.
//! 3. **Fix-up** (scalar): every other unit runs the reference kernel; those it leaves flagged
//!    are deferred to the neighbourhood fill.
//!
//! The **fill** (module `fill`) revisits the flagged units on tiles and pyramid cones around
//! them, bit for bit the reference's full-frame fill.
//!
//! SIMD: the kernels are written for LLVM's auto-vectoriser. The row passes are compiled twice,
//! at the baseline target (SSE2 on x86-64) and with AVX2, chosen at run time (the one `unsafe`
//! call of the crate, behind `is_x86_feature_detected!`; `HDRKIT_NO_AVX2` forces the baseline).
//! FMA is not enabled: it would change the rounding the bit-identity with the reference rests
//! on.

use super::kernel::{wrap_pi, Kernel, Unit, MIN_REL_EXPOSURE};
use super::params::check_fill;
use super::{Acc, HdrMethod, HdrParams, HdrReport, HdrResult, CLIPPED_HIGH, CLIPPED_LOW, VALID};
use crate::error::{PolarError, Result};
use crate::layout::MosaicLayout;
use crate::mosaic::split_superpixel;
use crate::stokes::fast_atan2;
use hdrkit_core::{CodeData, CodeImage, Image, Response};
use rayon::prelude::*;

mod fill;
use fill::fill_at;

/// [`reconstruct`](super::reconstruct) of a mono sensor mosaic's super-pixel units without the
/// split planes: the results of [`split_superpixel`] + `reconstruct` (values, DoP, weights,
/// flags and counts identical; AoP within 5e-7 rad modulo π, see the module docs), in fresh
/// output maps. 8-bit and 16-bit storage take the fused path; other mosaics go through
/// [`split_superpixel`] and fail as it does (more than one channel, odd size:
/// [`PolarError::Mosaic`]). A colour polarization sensor's mosaic (a Bayer CFA over the
/// cells) keeps the existing path: [`crate::split_colour_superpixel`], then `reconstruct`.
pub fn reconstruct_mosaic(
    mosaic: &CodeImage,
    layout: &MosaicLayout,
    t0: f64,
    response: &Response,
    params: &HdrParams,
) -> Result<HdrResult> {
    let mut out = HdrResult::empty();
    reconstruct_mosaic_into(mosaic, layout, t0, response, params, &mut out)?;
    Ok(out)
}

/// [`reconstruct_mosaic`] into caller-owned maps: `out` (e.g. [`HdrResult::empty`] or the
/// previous frame's result) is resized only when the units' size changes, so a video loop
/// writes into the same memory every frame. On error `out` is left unchanged or partly written.
pub fn reconstruct_mosaic_into(
    mosaic: &CodeImage,
    layout: &MosaicLayout,
    t0: f64,
    response: &Response,
    params: &HdrParams,
    out: &mut HdrResult,
) -> Result<()> {
    let (mw, mh) = (mosaic.width(), mosaic.height());
    if mosaic.channels() != 1 || mw < 2 || mh < 2 || mw % 2 != 0 || mh % 2 != 0 {
        let codes = split_superpixel(mosaic, layout)?;
        *out = super::reconstruct(&codes, t0, response, params)?;
        return Ok(());
    }
    if !(t0.is_finite() && t0 > 0.0) {
        return Err(PolarError::Parameter(format!(
            "exposure time t0 = {t0} is not a positive finite number"
        )));
    }
    let kernel = Kernel::new(mosaic.bits(), 1, response, params)?;
    if let Some(fp) = &params.fill_polarization {
        check_fill(fp)?;
    }
    let (w, h) = (mw / 2, mh / 2);
    out.prepare(w, h);
    let offs = layout.offsets();
    match mosaic.data() {
        CodeData::U8(v) => run_mosaic(&kernel, &Mosaic::new(v, mw, offs), t0, params, out),
        CodeData::U16(v) => run_mosaic(&kernel, &Mosaic::new(v, mw, offs), t0, params, out),
    }
    Ok(())
}

impl HdrResult {
    /// An empty result (0×0 maps) to pass to [`reconstruct_mosaic_into`] the first time.
    pub fn empty() -> HdrResult {
        let e = || Image::from_vec(0, 0, 1, Vec::new()).expect("empty image");
        HdrResult {
            radiance: e(),
            dop: e(),
            aop: e(),
            weight: e(),
            validity: Image::from_vec(0, 0, 1, Vec::new()).expect("empty image"),
            filled: Image::from_vec(0, 0, 1, Vec::new()).expect("empty image"),
            report: HdrReport {
                method: HdrMethod::default(),
                units: 0,
                channels: 1,
                t0: 0.0,
                valid: 0,
                clipped_high: 0,
                clipped_low: 0,
                eq13_values: 0,
                completed: 0,
                filled: 0,
                fill_low_confidence: 0,
                mean_dop: 0.0,
                radiance_range: (0.0, 0.0),
                written_range: (0.0, 0.0),
            },
        }
    }

    /// Gives every map `w × h × 1`, keeping the buffers whose size already fits.
    fn prepare(&mut self, w: usize, h: usize) {
        fn fit<T: Copy + Default>(m: &mut Image<T>, w: usize, h: usize) {
            if m.width() != w || m.height() != h || m.channels() != 1 {
                *m = Image::new(w, h, 1);
            }
        }
        fit(&mut self.radiance, w, h);
        fit(&mut self.dop, w, h);
        fit(&mut self.aop, w, h);
        fit(&mut self.weight, w, h);
        fit(&mut self.validity, w, h);
        fit(&mut self.filled, w, h);
    }
}

/// A one-channel mosaic of codes with the cell offsets of the four planes.
struct Mosaic<'a, T> {
    data: &'a [T],
    /// Mosaic width (samples per row).
    mw: usize,
    /// `(row, col)` in the cell of planes 0°, 45°, 90°, 135°.
    offs: [(usize, usize); 4],
}

impl<'a, T: Copy + Into<u32>> Mosaic<'a, T> {
    fn new(data: &'a [T], mw: usize, offs: [(usize, usize); 4]) -> Self {
        Mosaic { data, mw, offs }
    }
    /// Codes (0°, 45°, 90°, 135°) of unit `(x, y)`.
    #[inline]
    fn codes(&self, x: usize, y: usize) -> [u32; 4] {
        self.offs
            .map(|(r, c)| self.data[(2 * y + r) * self.mw + 2 * x + c].into())
    }
}

/// Per-unit flags of the gather pass.
const F_REJECT: u8 = 1;
const F_PAIR0: u8 = 2;
const F_PAIR1: u8 = 4;
const F_GOOD13: u8 = 8;
const F_ALL_WELL: u8 = 16;
/// A fill candidate: two or more saturated or dim pixels and not determined.
const F_CAND: u8 = 32;
/// Some code is the top code (rejected or not).
const F_TOP: u8 = 64;
/// No code in the well-exposed band and one above it, none at the top: bright, unclipped — a
/// measurement by its pair sums, never flagged dark.
const F_BRIGHT: u8 = 128;

/// [`RowBuf::ord`]: the vector kernel's result is final and valid (Eq. 16 / Eq. 13), or final
/// and dark ([`CLIPPED_LOW`], deferred to the fill when there is one); 0: run the reference.
const ORD_VALID16: u8 = 1;
const ORD_VALID13: u8 = 3;
const ORD_DARK: u8 = 2;

/// Row scratch of one worker.
struct RowBuf {
    z: [Vec<u16>; 4],
    g: [Vec<f32>; 4],
    /// Eq. 13 base weights `w13[z]` (Eq. 13 / hybrid only).
    w: [Vec<f32>; 4],
    /// Eq. 16 pair weights of (0°, 90°) and (45°, 135°).
    pw: [Vec<f32>; 2],
    flags: Vec<u8>,
    /// Packed class counters of the four codes (`Classes`).
    cnt: Vec<u16>,
    /// Well-exposed pair sums: bit 0 (0°, 90°), bit 1 (45°, 135°).
    pf: Vec<u8>,
    ord: Vec<u8>,
    /// DoP, radiance for the minimum and for the maximum where the unit is settled valid
    /// (0, ∞, 0 elsewhere): the row statistics as plain lane reductions.
    st: [Vec<f32>; 3],
}

impl RowBuf {
    fn new(n: usize) -> RowBuf {
        RowBuf {
            z: std::array::from_fn(|_| vec![0u16; n]),
            g: std::array::from_fn(|_| vec![0f32; n]),
            w: std::array::from_fn(|_| vec![0f32; n]),
            pw: std::array::from_fn(|_| vec![0f32; n]),
            flags: vec![0u8; n],
            cnt: vec![0u16; n],
            pf: vec![0u8; n],
            ord: vec![0u8; n],
            st: std::array::from_fn(|_| vec![0f32; n]),
        }
    }
}

/// Pass 1 of row `y`: codes → `g`, weights, flags. Returns the fill candidates of the row.
#[inline(always)]
fn gather<T: Copy + Into<u32>>(
    k: &Kernel,
    k_cls: &Classes,
    m: &Mosaic<T>,
    y: usize,
    b: &mut RowBuf,
) -> usize {
    let n = b.flags.len();
    let g = &k.g[0][..];
    let rows = [
        &m.data[2 * y * m.mw..][..m.mw],
        &m.data[(2 * y + 1) * m.mw..][..m.mw],
    ];
    // De-interleave the four planes' codes, then look them up plane by plane: g, and the
    // packed per-code class counters (see `Classes`).
    let cls = &k_cls.code[..];
    for (p, &(r, c)) in m.offs.iter().enumerate() {
        let src = &rows[r][..2 * n];
        if c == 0 {
            for (o, pair) in b.z[p][..n].iter_mut().zip(src.chunks_exact(2)) {
                *o = pair[0].into() as u16;
            }
        } else {
            for (o, pair) in b.z[p][..n].iter_mut().zip(src.chunks_exact(2)) {
                *o = pair[1].into() as u16;
            }
        }
        for (o, &z) in b.g[p][..n].iter_mut().zip(&b.z[p][..n]) {
            *o = g[usize::from(z)];
        }
        let cnt = &mut b.cnt[..n];
        if p == 0 {
            for (o, &z) in cnt.iter_mut().zip(&b.z[p][..n]) {
                *o = cls[usize::from(z)];
            }
        } else {
            for (o, &z) in cnt.iter_mut().zip(&b.z[p][..n]) {
                *o += cls[usize::from(z)];
            }
        }
    }
    if k.method != HdrMethod::Eq16 {
        let w13 = &k.w13[0][..];
        for p in 0..4 {
            for (o, &z) in b.w[p][..n].iter_mut().zip(&b.z[p][..n]) {
                *o = w13[usize::from(z)];
            }
        }
    }
    let [z0, z1, z2, z3] = b.z.each_ref().map(|v| &v[..n]);
    let [p0, p1] = &mut b.pw;
    let pf = &mut b.pf[..n];
    let pair = &k_cls.pair[..];
    match k.var.first() {
        Some(v) => {
            for x in 0..n {
                let z = [z0[x], z1[x], z2[x], z3[x]].map(usize::from);
                p0[x] = (v[z[0]] + v[z[2]]).recip();
                p1[x] = (v[z[1]] + v[z[3]]).recip();
                pf[x] = pair[z[0] + z[2]] | (pair[z[1] + z[3]] << 1);
            }
        }
        None => {
            for x in 0..n {
                let (s0, s1) = (
                    usize::from(z0[x]) + usize::from(z2[x]),
                    usize::from(z1[x]) + usize::from(z3[x]),
                );
                p0[x] = k.wp[s0];
                p1[x] = k.wp[s1];
                pf[x] = pair[s0] | (pair[s1] << 1);
            }
        }
    }
    // Flags from the counters, branch-free.
    let reject = u16::from(k.reject);
    let flags = &mut b.flags[..n];
    let (mut cand, mut check) = (0usize, 0usize);
    for ((f, &c), &pp) in flags.iter_mut().zip(&b.cnt[..n]).zip(pf.iter()) {
        let n_well = c & 15;
        let n_top = (c >> 4) & 15;
        let n_dim = (c >> 8) & 15;
        let any_black = u16::from(c >> 12 != 0);
        let cd = u16::from(reject * n_top >= 2) | u16::from(n_dim >= 2);
        cand += usize::from(cd);
        // Only a unit with three or more well-exposed codes can be determined.
        check += usize::from(cd != 0 && n_well >= 3);
        let bit = |on: bool, f: u8| u16::from(on) * u16::from(f);
        let v = ((reject & (u16::from(n_top > 0) | any_black)) * u16::from(F_REJECT))
            | (u16::from(pp) << 1)
            | bit(n_well > 0, F_GOOD13)
            | bit(n_well == 4, F_ALL_WELL)
            | (cd * u16::from(F_CAND))
            | bit(n_top > 0, F_TOP)
            | bit(n_well == 0 && n_top == 0 && n_dim < 4, F_BRIGHT);
        *f = v as u8;
    }
    if check == 0 {
        return cand;
    }
    // A candidate of the reference is under-determined as well (`Kernel::determined` is
    // `None`), which only the exact test tells where the well-exposed band reaches the top code
    // or g vanishes; the pre-candidates are few.
    let mut exact = 0;
    for x in 0..n {
        if b.flags[x] & F_CAND != 0 {
            let z = [z0[x], z1[x], z2[x], z3[x]].map(u32::from);
            if k.determined(z, g).is_none() {
                exact += 1;
            } else {
                b.flags[x] &= !F_CAND;
            }
        }
    }
    exact
}

/// Per-code lookup tables of the gather pass: `code[z]` packs four 4-bit counters (well
/// exposed, top code, below the well-exposed band, black) so that the sum over a unit's four
/// codes counts each class; `pair[s]` is 1 when a pair sum `s` is well exposed.
struct Classes {
    code: Vec<u16>,
    pair: Vec<u8>,
}

impl Classes {
    fn new(k: &Kernel) -> Classes {
        let levels = k.g[0].len();
        let code = (0..levels as u32)
            .map(|z| {
                u16::from(z >= k.lo && z <= k.hi)
                    | (u16::from(z == k.top) << 4)
                    | (u16::from(z < k.lo) << 8)
                    | (u16::from(z == 0) << 12)
            })
            .collect();
        let pair = (0..2 * levels as u32 - 1)
            .map(|s| u8::from(s >= k.plo && s <= k.phi))
            .collect();
        Classes { code, pair }
    }
}

/// Output row slices of one row of units.
struct RowOut<'a> {
    r: &'a mut [f32],
    d: &'a mut [f32],
    a: &'a mut [f32],
    wt: &'a mut [f32],
    v: &'a mut [u8],
    fl: &'a mut [u8],
}

/// Eq. 16 / Eq. 13 / hybrid as the `M` of [`kernel_row`].
const M16: u8 = 0;
const M13: u8 = 1;
const MHYB: u8 = 2;

/// Pass 2: the branch-free kernel over the row buffers (module docs), method `M`, weight
/// exposure power `TP`. Writes every unit's estimate and validity, and `b.ord`.
#[inline(always)]
fn kernel_row<const M: u8, const TP: u8>(b: &mut RowBuf, inv_t0: f32, o: &mut RowOut) {
    let n = b.flags.len();
    let (r, dd, aa, wt) = (&mut o.r[..n], &mut o.d[..n], &mut o.a[..n], &mut o.wt[..n]);
    let (vv, fl) = (&mut o.v[..n], &mut o.fl[..n]);
    let [g0, g1, g2, g3] = b.g.each_ref().map(|v| &v[..n]);
    let [w0, w1, w2, w3] = b.w.each_ref().map(|v| &v[..n]);
    let [p0, p1] = b.pw.each_ref().map(|v| &v[..n]);
    let flags = &b.flags[..n];
    let ord = &mut b.ord[..n];
    let [sd, smn, smx] = &mut b.st;
    let (sd, smn, smx) = (&mut sd[..n], &mut smn[..n], &mut smx[..n]);
    for x in 0..n {
        let gv = [g0[x], g1[x], g2[x], g3[x]];
        let f = flags[x];
        let s0 = 0.5 * (gv[0] + gv[1] + gv[2] + gv[3]);
        let s1 = gv[0] - gv[2];
        let s2 = gv[1] - gv[3];
        let pos = s0 > 1e-12;
        let (dc0, ds0) = (s1 / s0, s2 / s0);
        let n2 = dc0 * dc0 + ds0 * ds0;
        let kk = if n2 > 1.0 { n2.sqrt().recip() } else { 1.0 };
        let (dc1, ds1) = (dc0 * kk, ds0 * kk);
        let d1 = (dc1 * dc1 + ds1 * ds1).sqrt();
        let th1 = wrap_pi(0.5 * fast_atan2(ds1, dc1));
        let (dc, ds, d, th) = if pos {
            (dc1, ds1, d1, th1)
        } else {
            (0.0, 0.0, 0.0, 0.0)
        };
        // Eq. 16, both pairs (an ordinary unit rejects none).
        let num16 = p0[x] * (gv[0] + gv[2]) + p1[x] * (gv[1] + gv[3]);
        let den16 = p0[x] + p1[x];
        let ok16 = den16 > 0.0 && f & (F_PAIR0 | F_PAIR1) != 0;
        let (v, den, ok, used13) = if M == M16 {
            (num16 / den16, den16, ok16, false)
        } else {
            let e = [
                0.5 * (1.0 + dc),
                0.5 * (1.0 + ds),
                0.5 * (1.0 - dc),
                0.5 * (1.0 - ds),
            ];
            let wb = [w0[x], w1[x], w2[x], w3[x]];
            let (mut num, mut den) = (0f32, 0f32);
            for i in 0..4 {
                let use_it = e[i] >= MIN_REL_EXPOSURE;
                let ei = if use_it { e[i] } else { 1.0 };
                let wi = match TP {
                    0 => wb[i],
                    1 => wb[i] * ei,
                    _ => wb[i] * ei * ei,
                };
                num += if use_it { wi * gv[i] / ei } else { 0.0 };
                den += if use_it { wi } else { 0.0 };
            }
            let ok13 = den > 0.0 && f & F_GOOD13 != 0;
            let pick13 = M == M13 || f & F_ALL_WELL != 0 || !ok16;
            if pick13 {
                (num / den, den, ok13, true)
            } else {
                (num16 / den16, den16, ok16, false)
            }
        };
        let valid = ok && f & F_REJECT == 0;
        // Not determined and nothing clipped: dark, unless bright beyond the band (the
        // reference makes that valid by its pair sums).
        let dark = !ok && f & (F_REJECT | F_TOP | F_BRIGHT) == 0;
        ord[x] = if valid {
            if used13 {
                ORD_VALID13
            } else {
                ORD_VALID16
            }
        } else if dark {
            ORD_DARK
        } else {
            0
        };
        let bound = (gv[0] + gv[2]).max(gv[1] + gv[3]);
        let rv = (if ok { v } else { bound }) * inv_t0;
        r[x] = rv;
        sd[x] = if valid { d } else { 0.0 };
        smn[x] = if valid { rv } else { f32::INFINITY };
        smx[x] = if valid { rv } else { 0.0 };
        dd[x] = d;
        aa[x] = th;
        wt[x] = den;
        vv[x] = if dark { CLIPPED_LOW } else { VALID };
        fl[x] = 0;
    }
}

/// `(Σ DoP, min, max, valid, eq13, dark)` over the settled units of a row, from the masked
/// buffers of [`kernel_row`]: eight independent lanes so the loops vectorise, DoP summed in f32
/// over blocks of 128 units and the blocks in f64.
#[inline(always)]
fn row_stats(b: &RowBuf) -> (f64, f32, f32, usize, usize, usize) {
    const L: usize = 8;
    let [sd, smn, smx] = &b.st;
    let mut total = 0f64;
    for blk in sd.chunks(128) {
        let mut s = [0f32; L];
        let mut it = blk.chunks_exact(L);
        for c in &mut it {
            for l in 0..L {
                s[l] += c[l];
            }
        }
        for (l, &v) in it.remainder().iter().enumerate() {
            s[l] += v;
        }
        total += s.iter().map(|&v| f64::from(v)).sum::<f64>();
    }
    let (mut mn, mut mx) = ([f32::INFINITY; L], [0f32; L]);
    let (mut a, mut c) = (smn.chunks_exact(L), smx.chunks_exact(L));
    for (p, q) in (&mut a).zip(&mut c) {
        for l in 0..L {
            mn[l] = mn[l].min(p[l]);
            mx[l] = mx[l].max(q[l]);
        }
    }
    let mn = a
        .remainder()
        .iter()
        .chain(&mn)
        .copied()
        .fold(f32::INFINITY, f32::min);
    let mx = c
        .remainder()
        .iter()
        .chain(&mx)
        .copied()
        .fold(0f32, f32::max);
    let (mut nv, mut n13, mut nd) = (0u32, 0u32, 0u32);
    for &o in &b.ord {
        nv += u32::from(o & 1);
        n13 += u32::from(o == ORD_VALID13);
        nd += u32::from(o == ORD_DARK);
    }
    (total, mn, mx, nv as usize, n13 as usize, nd as usize)
}

/// Writes a reference unit's result at row position `x` and counts it.
#[inline]
fn put(u: &Unit, x: usize, inv_t0: f32, o: &mut RowOut, acc: &mut Acc) {
    let r = u.value * inv_t0;
    o.r[x] = r;
    o.d[x] = u.dop;
    o.a[x] = u.aop;
    o.wt[x] = u.weight;
    o.fl[x] = u8::from(u.filled);
    acc.eq13 += usize::from(u.eq13);
    acc.completed += usize::from(u.completed);
    acc.filled += usize::from(u.filled);
    match u.status {
        0 => {
            o.v[x] = VALID;
            acc.valid += 1;
            acc.dop_sum += f64::from(u.dop);
            acc.min = acc.min.min(r);
            acc.max = acc.max.max(r);
        }
        1 => {
            o.v[x] = CLIPPED_HIGH;
            acc.high += 1;
        }
        _ => {
            o.v[x] = CLIPPED_LOW;
            acc.low += 1;
        }
    }
}

/// [`row`] compiled with AVX2 enabled: the auto-vectorised passes run 8 lanes wide instead of
/// the baseline's 4. The same operations in the same order (Rust never contracts `a·b + c`
/// into an FMA by itself), so the same bits as the baseline and the reference.
///
/// # Safety
/// The CPU must support AVX2 ([`avx2`]). That is the only obligation: the body is the safe
/// [`row`] (bounds-checked slices, no raw pointers, no intrinsics); `unsafe` is there only
/// because executing AVX2 instructions on a CPU without them is undefined behaviour.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(unsafe_code)]
unsafe fn row_avx2<T: Copy + Into<u32>>(
    kernel: &Kernel,
    cls: &Classes,
    m: &Mosaic<T>,
    y: usize,
    b: &mut RowBuf,
    inv_t0: f32,
    o: &mut RowOut,
) -> (Acc, Acc, usize) {
    row(kernel, cls, m, y, b, inv_t0, o)
}

/// Whether the row kernel may run its AVX2 build: the CPU has it and `HDRKIT_NO_AVX2` is not
/// set (to measure or test the baseline build on the same machine).
fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::env::var_os("HDRKIT_NO_AVX2").is_none() && std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Passes 1–3 of one row: returns the counts of its settled units, those of its flagged units
/// (final unless the fill revisits them), its fill candidates, and the flagged units' indices.
#[inline(always)]
fn row<T: Copy + Into<u32>>(
    kernel: &Kernel,
    cls: &Classes,
    m: &Mosaic<T>,
    y: usize,
    b: &mut RowBuf,
    inv_t0: f32,
    o: &mut RowOut,
) -> (Acc, Acc, usize) {
    let w = b.flags.len();
    let cand = gather(kernel, cls, m, y, b);
    match (kernel.method, kernel.tpow) {
        (HdrMethod::Eq16, _) => kernel_row::<M16, 0>(b, inv_t0, o),
        (HdrMethod::Eq13, 0) => kernel_row::<M13, 0>(b, inv_t0, o),
        (HdrMethod::Eq13, 1) => kernel_row::<M13, 1>(b, inv_t0, o),
        (HdrMethod::Eq13, _) => kernel_row::<M13, 2>(b, inv_t0, o),
        (HdrMethod::Hybrid, 0) => kernel_row::<MHYB, 0>(b, inv_t0, o),
        (HdrMethod::Hybrid, 1) => kernel_row::<MHYB, 1>(b, inv_t0, o),
        (HdrMethod::Hybrid, _) => kernel_row::<MHYB, 2>(b, inv_t0, o),
    }
    let (dsum, mn, mx, nv, n13, nd) = row_stats(b);
    let mut acc = Acc {
        valid: nv,
        eq13: n13,
        dop_sum: dsum,
        min: mn,
        max: mx,
        ..Acc::ZERO
    };
    let mut flagged = Acc {
        low: nd,
        ..Acc::ZERO
    };
    for x in 0..w {
        if b.ord[x] == 0 {
            let u = kernel.unit(m.codes(x, y), 0, None, kernel.method);
            if u.status == 0 {
                put(&u, x, inv_t0, o, &mut acc);
            } else {
                put(&u, x, inv_t0, o, &mut flagged);
            }
        }
    }
    (acc, flagged, cand)
}

/// What the fill does to a flagged unit.
enum Change {
    /// Below the confidence floor with a well-exposed pixel: counted, the first result stands.
    LowConfidence,
    /// Still dark; the filled exposures give the better value (flag and counts unchanged).
    Value(f32),
    /// Made valid by the filled polarization.
    Filled(Unit),
}

/// Whether the reference kernel, with d and θ from the unit itself, completes a saturated pixel
/// of codes `z` (`Kernel::unit`'s rule: exactly one saturated, the model above its value).
fn completed_alone(k: &Kernel, z: [u32; 4]) -> bool {
    let g = &k.g[0];
    let gv = z.map(|c| g[c as usize]);
    let sat = z.map(|c| k.reject && c == k.top);
    if sat.iter().filter(|&&v| v).count() != 1 {
        return false;
    }
    let i = sat.iter().position(|&v| v).unwrap_or(0);
    gv[(i + 1) % 4] + gv[(i + 3) % 4] - gv[(i + 2) % 4] > gv[i]
}

fn run_mosaic<T: Copy + Into<u32> + Sync>(
    kernel: &Kernel,
    m: &Mosaic<T>,
    t0: f64,
    params: &HdrParams,
    out: &mut HdrResult,
) {
    let (w, h) = (out.validity.width(), out.validity.height());
    let inv_t0 = (1.0 / t0) as f32;
    let cls = Classes::new(kernel);
    let wide = avx2();
    let (mut acc, flagged, cand) = out
        .radiance
        .data_mut()
        .par_chunks_mut(w)
        .zip(out.dop.data_mut().par_chunks_mut(w))
        .zip(out.aop.data_mut().par_chunks_mut(w))
        .zip(out.weight.data_mut().par_chunks_mut(w))
        .zip(
            out.validity
                .data_mut()
                .par_chunks_mut(w)
                .zip(out.filled.data_mut().par_chunks_mut(w)),
        )
        .enumerate()
        .map_init(
            || RowBuf::new(w),
            |b, (y, ((((r, d), a), wt), (v, fl)))| {
                let mut o = RowOut { r, d, a, wt, v, fl };
                #[cfg(target_arch = "x86_64")]
                if wide {
                    // SAFETY: `wide` is `avx2()`, which returned true only after
                    // `is_x86_feature_detected!("avx2")` did, so this CPU executes the AVX2
                    // instructions `row_avx2` is compiled with; its body is the safe `row`.
                    #[allow(unsafe_code)]
                    return unsafe { row_avx2(kernel, &cls, m, y, b, inv_t0, &mut o) };
                }
                let _ = wide;
                row(kernel, &cls, m, y, b, inv_t0, &mut o)
            },
        )
        .reduce(
            || (Acc::ZERO, Acc::ZERO, 0usize),
            |(a, fa, ca), (b, fb, cb)| (Acc::merge(a, b), Acc::merge(fa, fb), ca + cb),
        );
    // The fill exists whenever a unit is a candidate (as in the reference); it revisits the
    // flagged units (status ≠ 0: those not VALID). Without it their first results are final.
    let deferred: Vec<usize> = match &params.fill_polarization {
        Some(_) if cand > 0 => out
            .validity
            .data()
            .par_iter()
            .enumerate()
            .filter(|&(_, &v)| v != VALID)
            .map(|(k, _)| k)
            .collect(),
        _ => Vec::new(),
    };
    let fill_on = params
        .fill_polarization
        .as_ref()
        .filter(|_| !deferred.is_empty());
    if let Some(fp) = fill_on {
        let fills = fill_at(kernel, m, (w, h), fp, &deferred);
        // The flagged units' first results are written and counted (`flagged`); the fill
        // changes those it makes valid (or, dark, gives a better value).
        let vmap = out.validity.data();
        let changes: Vec<(usize, Change)> = deferred
            .par_iter()
            .zip(fills.par_iter())
            .filter_map(|(&k, fill)| {
                let z = m.codes(k % w, k / w);
                let c = match *fill {
                    Some(p) => {
                        let mut e = kernel.unit(z, 0, Some(p), HdrMethod::Eq13);
                        if e.status == 0 {
                            e.filled = true;
                            e.completed = completed_alone(kernel, z);
                            Change::Filled(e)
                        } else if e.status == 2 && vmap[k] == CLIPPED_LOW && kernel.tpow > 0 {
                            Change::Value(e.value)
                        } else {
                            return None;
                        }
                    }
                    None if z
                        .iter()
                        .any(|&c| (kernel.lo..=kernel.hi).contains(&c) && c != kernel.top) =>
                    {
                        Change::LowConfidence
                    }
                    None => return None,
                };
                Some((k, c))
            })
            .collect();
        acc = Acc::merge(acc, flagged);
        let HdrResult {
            radiance,
            dop,
            aop,
            weight,
            validity,
            filled,
            ..
        } = out;
        let mut o = RowOut {
            r: radiance.data_mut(),
            d: dop.data_mut(),
            a: aop.data_mut(),
            wt: weight.data_mut(),
            v: validity.data_mut(),
            fl: filled.data_mut(),
        };
        for &(k, ref c) in &changes {
            match c {
                Change::LowConfidence => acc.low_conf += 1,
                Change::Value(v) => o.r[k] = v * inv_t0,
                Change::Filled(u) => {
                    // Replace the first result's counts (flag, completion) by the filled one's.
                    if o.v[k] == CLIPPED_HIGH {
                        acc.high -= 1;
                    } else {
                        acc.low -= 1;
                    }
                    acc.completed -= usize::from(u.completed);
                    put(u, k, inv_t0, &mut o, &mut acc);
                }
            }
        }
    } else {
        acc = Acc::merge(acc, flagged);
    }
    out.report = acc.report(params.method, w * h, 1, t0, out.radiance.data());
}
#[cfg(test)]
mod tests {
    use super::super::{reconstruct, FillParams, NoiseModel, Weighting};
    use super::fill::FORCE_FILL;
    use super::*;
    use crate::exposure::equivalent_exposures;
    use hdrkit_core::testdata;
    use std::f32::consts::PI;

    /// The seed-like inverse response `g(L) = 0.002 + 0.5278 L + 0.4702 L²`, L = z/top.
    pub(crate) fn seed_response(bits: u8) -> Response {
        let top = ((1u32 << bits) - 1) as f64;
        let t = (0..1usize << bits)
            .map(|z| {
                let l = z as f64 / top;
                0.002 + 0.5278 * l + 0.4702 * l * l
            })
            .collect();
        Response::new(bits, vec![t]).unwrap()
    }

    /// Inverse of [`seed_response`] on [0, 1.0]: L for g.
    fn seed_forward(g: f64) -> f64 {
        let (a, b, c) = (0.4702, 0.5278, 0.002 - g);
        ((-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)).max(0.0)
    }

    /// A `2w × 2h` mosaic (default layout) of a scene with a saturating blob of radius
    /// `blob` units, a dark corner, smooth d/θ, ±`noise` codes and scattered black pixels.
    fn scene(w: usize, h: usize, bits: u8, blob: f64, noise: u32, seed: u64) -> CodeImage {
        let top = (1u32 << bits) - 1;
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as u32
        };
        let layout = MosaicLayout::default();
        let mut data = vec![0u16; 4 * w * h];
        let (cx, cy) = (0.6 * w as f64, 0.4 * h as f64);
        for y in 0..h {
            for x in 0..w {
                let r = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
                let base = 0.02 + 1.2 * (x as f64 / w as f64) * (y as f64 / h as f64);
                let i0 = if r < blob {
                    3.0 + 2.0 * (1.0 - r / blob)
                } else {
                    base
                };
                let d = 0.1 + 0.8 * (y as f64 / h as f64);
                let th = 3.0 * x as f64 / w as f64;
                let t = equivalent_exposures(1.0, d, th);
                for (p, (rr, cc)) in layout.offsets().iter().enumerate() {
                    let l = seed_forward(i0 * t[p]).min(1.0);
                    let mut z = (l * top as f64).round() as i64;
                    if noise > 0 {
                        z += i64::from(rnd() % (2 * noise + 1)) - i64::from(noise);
                    }
                    if rnd() % 97 == 0 {
                        z = 0;
                    }
                    data[(2 * y + rr) * 2 * w + 2 * x + cc] = z.clamp(0, i64::from(top)) as u16;
                }
            }
        }
        if bits <= 8 {
            let v = data.iter().map(|&c| c as u8).collect();
            CodeImage::new(2 * w, 2 * h, 1, bits, CodeData::U8(v)).unwrap()
        } else {
            CodeImage::new(2 * w, 2 * h, 1, bits, CodeData::U16(data)).unwrap()
        }
    }

    /// Largest AoP difference modulo π.
    fn aop_diff(a: f32, b: f32) -> f32 {
        let d = (a - b).rem_euclid(PI);
        d.min(PI - d)
    }

    /// The fast path against split + reference on one mosaic: values and DoP bit-identical
    /// (asserted ≤ 1e-6 relative), AoP within 5e-7 rad modulo π (2 f32 ulp at π), identical flags and counts.
    fn check(mosaic: &CodeImage, resp: &Response, p: &HdrParams, what: &str) -> HdrResult {
        let layout = MosaicLayout::default();
        let codes = split_superpixel(mosaic, &layout).unwrap();
        let want = reconstruct(&codes, 0.5, resp, p).unwrap();
        let mut got = reconstruct_mosaic(mosaic, &layout, 0.5, resp, p).unwrap();
        for force in [Some(false), Some(true), None] {
            FORCE_FILL.with(|f| f.set(force));
            got = reconstruct_mosaic(mosaic, &layout, 0.5, resp, p).unwrap();
            check_one(&got, &want, &format!("{what} (fill forced {force:?})"));
        }
        got
    }

    fn check_one(got: &HdrResult, want: &HdrResult, what: &str) {
        assert_eq!(
            got.validity.data(),
            want.validity.data(),
            "{what}: validity"
        );
        assert_eq!(got.filled.data(), want.filled.data(), "{what}: filled");
        let rel = |a: f32, b: f32| (a - b).abs() / b.abs().max(1e-30);
        let mut worst = [0f32; 4];
        for k in 0..want.validity.data().len() {
            let (a, b) = (got.radiance.data()[k], want.radiance.data()[k]);
            worst[0] = worst[0].max(rel(a, b));
            worst[1] = worst[1].max((got.dop.data()[k] - want.dop.data()[k]).abs());
            worst[2] = worst[2].max(aop_diff(got.aop.data()[k], want.aop.data()[k]));
            worst[3] = worst[3].max(rel(got.weight.data()[k], want.weight.data()[k]));
        }
        assert!(
            worst[0] <= 1e-6 && worst[1] <= 1e-6 && worst[2] <= 5e-7 && worst[3] <= 1e-6,
            "{what}: worst value/DoP/AoP/weight {worst:?}"
        );
        let (a, b) = (&got.report, &want.report);
        assert_eq!(
            (
                a.valid,
                a.clipped_high,
                a.clipped_low,
                a.eq13_values,
                a.completed
            ),
            (
                b.valid,
                b.clipped_high,
                b.clipped_low,
                b.eq13_values,
                b.completed
            ),
            "{what}"
        );
        assert_eq!(
            (a.filled, a.fill_low_confidence, a.units, a.method),
            (b.filled, b.fill_low_confidence, b.units, b.method),
            "{what}"
        );
        assert!(
            (a.mean_dop - b.mean_dop).abs() <= 1e-7 * b.mean_dop.max(1e-3),
            "{what}"
        );
        assert_eq!(a.radiance_range, b.radiance_range, "{what}");
        assert_eq!(a.written_range, b.written_range, "{what}");
    }

    fn all_params() -> Vec<(String, HdrParams)> {
        let mut v = Vec::new();
        for m in [HdrMethod::Eq16, HdrMethod::Eq13, HdrMethod::Hybrid] {
            for wt in [
                Weighting::Seed,
                Weighting::Exposure,
                Weighting::NoiseOptimal(NoiseModel::default()),
            ] {
                for fill in [true, false] {
                    for reject in [true, false] {
                        let p = HdrParams {
                            method: m,
                            weighting: wt,
                            reject_clipped: reject,
                            fill_polarization: fill.then(FillParams::default),
                            ..HdrParams::default()
                        };
                        v.push((format!("{m:?} {wt:?} fill {fill} reject {reject}"), p));
                    }
                }
            }
        }
        v
    }

    #[test]
    fn fast_path_equals_the_reference_on_synthetic_mosaics() {
        for (bits, noise) in [(8u8, 0u32), (8, 3), (12, 20), (16, 0)] {
            let m = scene(90, 70, bits, 16.0, noise, u64::from(bits) + 7);
            let resp = seed_response(bits);
            for (name, p) in all_params() {
                let out = check(&m, &resp, &p, &format!("{bits}-bit noise {noise}: {name}"));
                if p.fill_polarization.is_some() && p.reject_clipped {
                    assert!(out.report.filled > 50, "{name}: {:?}", out.report);
                }
            }
        }
    }

    #[test]
    fn edge_parameters_match_the_reference() {
        // Well-exposed bands that round to nothing (lo > hi) or to everything, a wide weight.
        let m = scene(60, 40, 8, 10.0, 2, 5);
        let resp = seed_response(8);
        for band in [[0.5, 0.5], [0.0, 1.0], [0.3, 0.31]] {
            for sigma in [0.2, 5.0] {
                let p = HdrParams {
                    well_exposed: band,
                    sigma,
                    ..HdrParams::default()
                };
                check(&m, &resp, &p, &format!("band {band:?} sigma {sigma}"));
            }
        }
        let lin = Response::linear(8, 1).unwrap();
        check(&m, &lin, &HdrParams::default(), "linear response");
    }

    #[test]
    fn fill_on_tiles_and_crops_equals_the_full_frame_fill() {
        // A frame larger than the tiles and the crop, with a blob deeper than the σ-Gaussian
        // reaches (pull-push needed) and a shallow one, at several pyramid depths.
        let m = scene(300, 200, 8, 22.0, 2, 3);
        let resp = seed_response(8);
        for (sigma, levels) in [(2.0, 0usize), (2.0, 1), (1.0, 2), (2.0, 3), (2.0, 8)] {
            let p = HdrParams {
                fill_polarization: Some(FillParams {
                    sigma,
                    levels,
                    ..FillParams::default()
                }),
                ..HdrParams::default()
            };
            let out = check(&m, &resp, &p, &format!("σ {sigma} levels {levels}"));
            assert!(out.report.filled > 100, "{levels}: {:?}", out.report);
        }
    }

    #[test]
    fn well_exposed_frames_skip_the_fill_and_buffers_are_reused() {
        let resp = seed_response(8);
        let layout = MosaicLayout::default();
        // No unit near saturation: no candidate, nothing filled, the same as without the fill.
        let v: Vec<u8> = (0..64 * 48).map(|i| 60 + (i * 7 % 90) as u8).collect();
        let calm = CodeImage::from_u8(64, 48, 1, v).unwrap();
        let out = check(&calm, &resp, &HdrParams::default(), "calm");
        assert_eq!(out.report.filled, 0);
        // The _into form: one result reused across frames of two sizes.
        let mut buf = HdrResult::empty();
        let busy = scene(40, 30, 8, 8.0, 2, 1);
        for m in [&busy, &calm, &calm, &busy] {
            reconstruct_mosaic_into(m, &layout, 0.5, &resp, &HdrParams::default(), &mut buf)
                .unwrap();
            let fresh = reconstruct_mosaic(m, &layout, 0.5, &resp, &HdrParams::default()).unwrap();
            assert_eq!(buf.radiance, fresh.radiance);
            assert_eq!(buf.validity, fresh.validity);
            assert_eq!(buf.filled, fresh.filled);
            assert_eq!(buf.report, fresh.report);
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let resp = seed_response(8);
        let l = MosaicLayout::default();
        let p = HdrParams::default();
        let odd = CodeImage::from_u8(5, 4, 1, vec![9; 20]).unwrap();
        assert!(matches!(
            reconstruct_mosaic(&odd, &l, 1.0, &resp, &p),
            Err(PolarError::Mosaic(_))
        ));
        let tiny = CodeImage::from_u8(1, 1, 1, vec![9]).unwrap();
        assert!(matches!(
            reconstruct_mosaic(&tiny, &l, 1.0, &resp, &p),
            Err(PolarError::Mosaic(_))
        ));
        let rgb = CodeImage::from_u8(4, 4, 3, vec![9; 48]).unwrap();
        assert!(matches!(
            reconstruct_mosaic(&rgb, &l, 1.0, &resp, &p),
            Err(PolarError::Mosaic(_))
        ));
        let ok = CodeImage::from_u8(4, 4, 1, vec![9; 16]).unwrap();
        assert!(reconstruct_mosaic(&ok, &l, 0.0, &resp, &p).is_err());
        assert!(reconstruct_mosaic(&ok, &l, f64::NAN, &resp, &p).is_err());
        let bad_fill = HdrParams {
            fill_polarization: Some(FillParams {
                min_confidence: 0.0,
                ..FillParams::default()
            }),
            ..HdrParams::default()
        };
        assert!(reconstruct_mosaic(&ok, &l, 1.0, &resp, &bad_fill).is_err());
        let bad_sigma = HdrParams {
            sigma: -1.0,
            ..HdrParams::default()
        };
        assert!(reconstruct_mosaic(&ok, &l, 1.0, &resp, &bad_sigma).is_err());
    }

    #[test]
    fn fast_path_equals_the_reference_on_the_real_frames() {
        let Some(dir) = testdata::dir("polanalyser") else {
            return;
        };
        let resp = seed_response(8);
        for name in [
            "camera_IMX250MZR.png",
            "carps_IMX250MZR.png",
            "fruits_IMX250MZR.png",
            "polarizer_IMX250MZR.png",
        ] {
            let m = hdrkit_io::read_mosaic(&dir.join(name), &Default::default()).unwrap();
            for (what, p) in [
                ("default", HdrParams::default()),
                (
                    "no fill",
                    HdrParams {
                        fill_polarization: None,
                        ..HdrParams::default()
                    },
                ),
                (
                    "eq13",
                    HdrParams {
                        method: HdrMethod::Eq13,
                        ..HdrParams::default()
                    },
                ),
            ] {
                let out = check(&m, &resp, &p, &format!("{name} {what}"));
                eprintln!("{name} {what}: {:?}", out.report);
            }
        }
    }
}
