//! Separable filtering and image pyramids on single-channel f32 planes (row-major, `w × h`).
//!
//! One implementation of the blurs that tone mappers, metrics and fusion all need: Gaussian
//! blurs (Reinhard's dodging and burning, the retina model's adaptation, SSIM windows) and the
//! 5-tap `[1 4 6 4 1]/16` pyramid of Burt & Adelson (Mertens fusion, multi-scale metrics), with
//! the border rules of the references (OpenCV's default is [`Border::Reflect101`]).
//! Rows run in parallel; each output row is written once.

use rayon::prelude::*;

/// How samples outside the plane are defined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Border {
    /// Repeat the edge sample (`aaa|abcd|ddd`; MATLAB's `replicate`).
    Clamp,
    /// Mirror without repeating the edge (`dcb|abcd|cba`; OpenCV's `BORDER_REFLECT_101`).
    Reflect101,
    /// Mirror with the edge repeated (`cba|abcd|dcb`; OpenCV's `BORDER_REFLECT`, scipy's `reflect`).
    Reflect,
    /// Zeros outside.
    Zero,
}

impl Border {
    /// Index of sample `i` (possibly outside `0..n`) under this rule, or `None` for a zero sample.
    #[inline]
    pub fn index(self, i: isize, n: usize) -> Option<usize> {
        let n = n as isize;
        if (0..n).contains(&i) {
            return Some(i as usize);
        }
        if n == 1 {
            return if self == Border::Zero { None } else { Some(0) };
        }
        match self {
            Border::Clamp => Some(i.clamp(0, n - 1) as usize),
            Border::Zero => None,
            Border::Reflect101 => {
                let period = 2 * (n - 1);
                let m = i.rem_euclid(period);
                Some((if m < n { m } else { period - m }) as usize)
            }
            Border::Reflect => {
                let period = 2 * n;
                let m = i.rem_euclid(period);
                Some((if m < n { m } else { period - 1 - m }) as usize)
            }
        }
    }
}

/// A normalised 1-D Gaussian of standard deviation `sigma` sampled at integer offsets
/// `-radius..=radius` (sum 1). `sigma <= 0` gives the identity kernel `[1]`.
pub fn gaussian_kernel(sigma: f64, radius: usize) -> Vec<f32> {
    if sigma <= 0.0 {
        return vec![1.0];
    }
    let r = radius as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    k.iter().map(|v| (v / s) as f32).collect()
}

/// The usual truncation of a Gaussian: `ceil(3σ)` samples each side.
pub fn gaussian_radius(sigma: f64) -> usize {
    (3.0 * sigma).ceil().max(0.0) as usize
}

/// Convolves a `w × h` plane with the odd-length kernels `kx` (along rows) then `ky` (along
/// columns), centred, with `border` outside the plane. Same size out.
pub fn convolve_separable(
    src: &[f32],
    w: usize,
    h: usize,
    kx: &[f32],
    ky: &[f32],
    border: Border,
) -> Vec<f32> {
    assert_eq!(src.len(), w * h, "plane size");
    assert!(
        kx.len() % 2 == 1 && ky.len() % 2 == 1,
        "kernels must be odd"
    );
    if w == 0 || h == 0 {
        return Vec::new();
    }
    let tmp = horizontal(src, w, h, kx, border);
    vertical(&tmp, w, h, ky, border)
}

/// Gaussian blur of standard deviation `sigma` (truncated at 3σ) with `border`.
pub fn gaussian_blur(src: &[f32], w: usize, h: usize, sigma: f64, border: Border) -> Vec<f32> {
    let k = gaussian_kernel(sigma, gaussian_radius(sigma));
    convolve_separable(src, w, h, &k, &k, border)
}

fn horizontal(src: &[f32], w: usize, h: usize, k: &[f32], border: Border) -> Vec<f32> {
    let mut out = vec![0f32; w * h];
    out.par_chunks_mut(w)
        .zip(src.par_chunks(w))
        .take(h)
        .for_each(|(o, row)| convolve_row(k, row, o, border));
    out
}

/// Convolves one row with the odd-length kernel `k` (centred, `border` outside the row) into
/// `out`, the row pass of [`convolve_separable`] and [`gaussian_blur`]: per sample the taps are
/// summed in order from the first, starting from 0, so the result is the same bits whichever
/// caller runs it (the interior columns are computed tap by tap across the row, which
/// vectorises; the `k.len() / 2` columns at each end sample by sample through `border`).
#[inline]
pub fn convolve_row(k: &[f32], row: &[f32], out: &mut [f32], border: Border) {
    assert_eq!(row.len(), out.len(), "row and output lengths");
    assert!(k.len() % 2 == 1, "kernels must be odd");
    let (w, r) = (row.len(), k.len() / 2);
    let edge = |out: &mut [f32], x: usize| {
        let mut acc = 0f32;
        for (j, kv) in k.iter().enumerate() {
            if let Some(sx) = border.index(x as isize + j as isize - r as isize, w) {
                acc += kv * row[sx];
            }
        }
        out[x] = acc;
    };
    if w > 2 * r {
        let inner = w - 2 * r;
        let oi = &mut out[r..r + inner];
        oi.fill(0.0);
        for (j, &kv) in k.iter().enumerate() {
            for (ov, &sv) in oi.iter_mut().zip(&row[j..j + inner]) {
                *ov += kv * sv;
            }
        }
        for x in (0..r).chain(w - r..w) {
            edge(out, x);
        }
    } else {
        for x in 0..w {
            edge(out, x);
        }
    }
}

fn vertical(src: &[f32], w: usize, h: usize, k: &[f32], border: Border) -> Vec<f32> {
    let r = (k.len() / 2) as isize;
    let mut out = vec![0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        for (j, kv) in k.iter().enumerate() {
            if let Some(sy) = border.index(y as isize + j as isize - r, h) {
                let row = &src[sy * w..(sy + 1) * w];
                for (ov, sv) in o.iter_mut().zip(row) {
                    *ov += kv * sv;
                }
            }
        }
    });
    out
}

/// Burt–Adelson 5-tap binomial kernel `[1 4 6 4 1]/16` (OpenCV `pyrDown`/`pyrUp`).
pub const BINOMIAL5: [f32; 5] = [0.0625, 0.25, 0.375, 0.25, 0.0625];

/// Rows of a pyramid pass handed to one rayon task at least (small levels are one task).
const PYR_MIN_ROWS: usize = 8;

/// One pyramid level down, as OpenCV's `pyrDown`: blur with [`BINOMIAL5`] (reflect-101 border),
/// keep even rows and columns. Output `((w+1)/2) × ((h+1)/2)`.
pub fn pyr_down(src: &[f32], w: usize, h: usize) -> (Vec<f32>, usize, usize) {
    let (dw, dh) = (w.div_ceil(2), h.div_ceil(2));
    let mut out = vec![0f32; dw * dh];
    pyr_down_into(src, w, h, 1, &mut out);
    (out, dw, dh)
}

/// [`pyr_down`] of an interleaved `w × h × c` image into `dst` (`⌈w/2⌉ × ⌈h/2⌉ × c`), all
/// channels in one pass. Each output row blurs its five source rows vertically into a row
/// buffer, then filters that row horizontally at the even columns only: a quarter of the work of
/// blurring everything and decimating.
pub fn pyr_down_into(src: &[f32], w: usize, h: usize, c: usize, dst: &mut [f32]) {
    let (dw, dh) = (w.div_ceil(2), h.div_ceil(2));
    assert_eq!(src.len(), w * h * c, "plane size");
    assert_eq!(dst.len(), dw * dh * c, "pyr_down output size");
    if dst.is_empty() {
        return;
    }
    let [k0, k1, k2, _, _] = BINOMIAL5;
    let b = Border::Reflect101;
    let row = |y: isize| {
        let r = b.index(y, h).expect("reflect-101 always has a sample");
        &src[r * w * c..(r + 1) * w * c]
    };
    dst.par_chunks_mut(dw * c)
        .enumerate()
        .with_min_len(PYR_MIN_ROWS)
        .for_each_init(
            || vec![0f32; w * c],
            |t, (y, o)| {
                let y = 2 * y as isize;
                let (r0, r1, r2, r3, r4) = (row(y - 2), row(y - 1), row(y), row(y + 1), row(y + 2));
                // Zipped (no bounds checks), so the loop vectorises.
                for (((((tv, &a), &bb), &m), &d), &e) in
                    t.iter_mut().zip(r0).zip(r1).zip(r2).zip(r3).zip(r4)
                {
                    *tv = k0 * (a + e) + k1 * (bb + d) + k2 * m;
                }
                match c {
                    1 => decimate_row::<1>(t, w, o),
                    2 => decimate_row::<2>(t, w, o),
                    3 => decimate_row::<3>(t, w, o),
                    4 => decimate_row::<4>(t, w, o),
                    _ => decimate_row_any(t, w, c, o),
                }
            },
        );
}

/// One pyramid level up to `dw × dh` (each at most twice the source size), as OpenCV's `pyrUp`:
/// insert zeros between samples on the full `2w × 2h` grid, blur with `2·`[`BINOMIAL5`] per axis
/// (reflect-101 border of that grid), so a constant plane stays constant, then keep the top-left
/// `dw × dh`. Expanding on the full grid first is what OpenCV does for odd targets: mirroring about
/// the odd grid's own edge would weight the last row (2·s[w−2] + 6·s[w−1])/8 instead of
/// (s[w−2] + 7·s[w−1])/8.
pub fn pyr_up(src: &[f32], w: usize, h: usize, dw: usize, dh: usize) -> Vec<f32> {
    let mut out = vec![0f32; dw * dh];
    pyr_up_map(src, w, h, 1, dw, dh, &mut out, |_, up, o| {
        o.copy_from_slice(up)
    });
    out
}

/// [`pyr_up`] of an interleaved `w × h × c` image, row by row: for each output row `y` (in
/// parallel) `f(y, up, dst_row)` receives the expanded row `up` (`dw × c` values) and row `y` of
/// `dst` (whose rows are `dst.len() / dh` long, any layout), so that a consumer (a Laplacian
/// level, an accumulation) needs no full-size expanded image.
///
/// The zeros of the expanded grid are never multiplied: an even output sample is
/// `(s[i−1] + 6 s[i] + s[i+1])/8`, an odd one `(s[i] + s[i+1])/2` per axis, with the reflect-101
/// border of the `2w × 2h` grid (`s[−1] = s[1]`, `s[w] = s[w−1]`).
#[allow(clippy::too_many_arguments)]
pub fn pyr_up_map<F>(
    src: &[f32],
    w: usize,
    h: usize,
    c: usize,
    dw: usize,
    dh: usize,
    dst: &mut [f32],
    f: F,
) where
    F: Fn(usize, &[f32], &mut [f32]) + Sync,
{
    assert!(dw <= 2 * w && dh <= 2 * h && w > 0 && h > 0, "pyr_up size");
    assert_eq!(src.len(), w * h * c, "plane size");
    if dh == 0 || dw == 0 {
        return;
    }
    assert_eq!(dst.len() % dh, 0, "pyr_up_map destination rows");
    let dst_row = dst.len() / dh;
    let row = |y: usize| &src[y * w * c..(y + 1) * w * c];
    // Source index of s[i−1] and s[i+1] under the expanded grid's reflect-101 rule.
    let prev = |i: usize, n: usize| if i > 0 { i - 1 } else { n.min(2) - 1 };
    let next = |i: usize, n: usize| (i + 1).min(n - 1);
    dst.par_chunks_mut(dst_row.max(1))
        .enumerate()
        .with_min_len(PYR_MIN_ROWS)
        .for_each_init(
            || (vec![0f32; w * c], vec![0f32; dw * c]),
            |(t, up), (y, o)| {
                let i = y / 2;
                if y % 2 == 0 {
                    let (a, m, b) = (row(prev(i, h)), row(i), row(next(i, h)));
                    for (((tv, &av), &bv), &mv) in t.iter_mut().zip(a).zip(b).zip(m) {
                        *tv = 0.125 * (av + bv) + 0.75 * mv;
                    }
                } else {
                    let (m, b) = (row(i), row(next(i, h)));
                    for ((tv, &mv), &bv) in t.iter_mut().zip(m).zip(b) {
                        *tv = 0.5 * (mv + bv);
                    }
                }
                match c {
                    1 => expand_row::<1>(t, w, up),
                    2 => expand_row::<2>(t, w, up),
                    3 => expand_row::<3>(t, w, up),
                    4 => expand_row::<4>(t, w, up),
                    _ => expand_row_any(t, w, c, up),
                }
                f(y, up, o);
            },
        );
}

/// The horizontal half of [`pyr_down_into`] for `C` interleaved channels (a constant, so the
/// channel loop unrolls and vectorises): `o[x] = Σ BINOMIAL5 · t[2x−2 ..= 2x+2]`, reflect-101.
#[inline(always)]
fn decimate_row<const C: usize>(t: &[f32], w: usize, o: &mut [f32]) {
    let [k0, k1, k2, _, _] = BINOMIAL5;
    let dw = o.len() / C;
    let b = Border::Reflect101;
    let px = |x: isize| b.index(x, w).expect("reflect-101 always has a sample") * C;
    let tap = |o: &mut [f32], x: usize, [a, bb, m, d, e]: [usize; 5]| {
        for k in 0..C {
            o[x * C + k] = k0 * (t[a + k] + t[e + k]) + k1 * (t[bb + k] + t[d + k]) + k2 * t[m + k];
        }
    };
    // Interior columns need no border rule: 2x − 2 ≥ 0 and 2x + 2 ≤ w − 1.
    let end = (w.saturating_sub(1) / 2).clamp(1, dw.max(1));
    for x in (0..1.min(dw)).chain(end..dw) {
        let xi = 2 * x as isize;
        tap(
            o,
            x,
            [px(xi - 2), px(xi - 1), px(xi), px(xi + 1), px(xi + 2)],
        );
    }
    for x in 1..end {
        // Fixed-size views: one bounds check per pixel, none per tap, so the lanes vectorise.
        let s: &[f32] = &t[(2 * x - 2) * C..(2 * x + 3) * C];
        let d: &mut [f32] = &mut o[x * C..(x + 1) * C];
        for k in 0..C {
            d[k] = k0 * (s[k] + s[4 * C + k]) + k1 * (s[C + k] + s[3 * C + k]) + k2 * s[2 * C + k];
        }
    }
}

/// [`decimate_row`] for any channel count.
fn decimate_row_any(t: &[f32], w: usize, c: usize, o: &mut [f32]) {
    let [k0, k1, k2, _, _] = BINOMIAL5;
    let b = Border::Reflect101;
    let px = |x: isize| b.index(x, w).expect("reflect-101 always has a sample") * c;
    for x in 0..o.len() / c {
        let xi = 2 * x as isize;
        let (a, bb, m, d, e) = (px(xi - 2), px(xi - 1), px(xi), px(xi + 1), px(xi + 2));
        for k in 0..c {
            o[x * c + k] = k0 * (t[a + k] + t[e + k]) + k1 * (t[bb + k] + t[d + k]) + k2 * t[m + k];
        }
    }
}

/// The horizontal half of [`pyr_up_map`] for `C` interleaved channels: source pixel `j` gives
/// output pixels `2j` (`(t[j−1] + 6t[j] + t[j+1])/8`) and `2j+1` (`(t[j] + t[j+1])/2`), with
/// `t[−1] = t[1]` and `t[w] = t[w−1]`; the output may stop one pixel short of `2w`.
#[inline(always)]
fn expand_row<const C: usize>(t: &[f32], w: usize, up: &mut [f32]) {
    let dw = up.len() / C;
    let pair = |up: &mut [f32], j: usize, a: usize, b: usize| {
        let (m, a, b) = (j * C, a * C, b * C);
        for k in 0..C {
            up[2 * j * C + k] = 0.125 * (t[a + k] + t[b + k]) + 0.75 * t[m + k];
            if 2 * j + 1 < dw {
                up[(2 * j + 1) * C + k] = 0.5 * (t[m + k] + t[b + k]);
            }
        }
    };
    let last = w - 1;
    pair(up, 0, 1.min(last), 1.min(last));
    // Interior pixels: both outputs exist and both neighbours are inside.
    for j in 1..last.min(dw / 2) {
        // Fixed-length views: one bounds check per pixel, none per lane.
        let s = &t[(j - 1) * C..(j + 2) * C];
        let o = &mut up[2 * j * C..(2 * j + 2) * C];
        for k in 0..C {
            o[k] = 0.125 * (s[k] + s[2 * C + k]) + 0.75 * s[C + k];
            o[C + k] = 0.5 * (s[C + k] + s[2 * C + k]);
        }
    }
    for j in last.min(dw / 2).max(1)..dw.div_ceil(2) {
        pair(up, j, j - 1, (j + 1).min(last));
    }
}

/// [`expand_row`] for any channel count.
fn expand_row_any(t: &[f32], w: usize, c: usize, up: &mut [f32]) {
    let prev = |j: usize| if j > 0 { j - 1 } else { w.min(2) - 1 };
    let next = |j: usize| (j + 1).min(w - 1);
    for (x, u) in up.chunks_exact_mut(c).enumerate() {
        let j = x / 2;
        let (m, b) = (j * c, next(j) * c);
        if x % 2 == 0 {
            let a = prev(j) * c;
            for k in 0..c {
                u[k] = 0.125 * (t[a + k] + t[b + k]) + 0.75 * t[m + k];
            }
        } else {
            for k in 0..c {
                u[k] = 0.5 * (t[m + k] + t[b + k]);
            }
        }
    }
}

/// A box mean over `(2r+1)²` windows with `border` (a cheap local mean).
pub fn box_blur(src: &[f32], w: usize, h: usize, r: usize, border: Border) -> Vec<f32> {
    let k = vec![1.0 / (2 * r + 1) as f32; 2 * r + 1];
    convolve_separable(src, w, h, &k, &k, border)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn border_rules_match_opencv_names() {
        let n = 4;
        let idx = |b: Border, i| b.index(i, n);
        assert_eq!(idx(Border::Reflect101, -1), Some(1));
        assert_eq!(idx(Border::Reflect101, 4), Some(2));
        assert_eq!(idx(Border::Reflect, -1), Some(0));
        assert_eq!(idx(Border::Reflect, 4), Some(3));
        assert_eq!(idx(Border::Clamp, -5), Some(0));
        assert_eq!(idx(Border::Zero, 7), None);
        assert_eq!(Border::Reflect101.index(-3, 1), Some(0));
    }

    #[test]
    fn gaussian_blur_keeps_constants_and_mass() {
        let (w, h) = (17, 9);
        let flat = vec![2.5f32; w * h];
        for b in [Border::Clamp, Border::Reflect101, Border::Reflect] {
            let out = gaussian_blur(&flat, w, h, 2.0, b);
            assert!(out.iter().all(|v| (v - 2.5).abs() < 1e-5));
        }
        // An impulse in the middle spreads with unit mass and the right variance.
        let mut imp = vec![0f32; 41 * 41];
        imp[20 * 41 + 20] = 1.0;
        let out = gaussian_blur(&imp, 41, 41, 3.0, Border::Zero);
        let mass: f32 = out.iter().sum();
        assert!((mass - 1.0).abs() < 1e-5);
        let var: f32 = out
            .iter()
            .enumerate()
            .map(|(i, v)| v * ((i % 41) as f32 - 20.0).powi(2))
            .sum();
        // Truncation at 3σ removes about 2% of the variance.
        assert!((var - 9.0).abs() < 0.25 && var < 9.0, "variance {var}");
    }

    #[test]
    fn pyramid_round_trip_of_a_constant_and_sizes() {
        let (w, h) = (13, 7);
        let flat = vec![1.0f32; w * h];
        let (d, dw, dh) = pyr_down(&flat, w, h);
        assert_eq!((dw, dh), (7, 4));
        assert!(d.iter().all(|v| (v - 1.0).abs() < 1e-6));
        let u = pyr_up(&d, dw, dh, w, h);
        assert!(u.iter().all(|v| (v - 1.0).abs() < 1e-5), "{u:?}");
        // Odd target, OpenCV's rule: row [0, 8] to 3 columns gives (6a+2b, 4(a+b), a+7b)/8.
        let u = pyr_up(&[0.0, 8.0], 2, 1, 3, 1);
        for (o, want) in u.iter().zip([2.0, 4.0, 7.0]) {
            assert!((o - want).abs() < 1e-6, "{u:?}");
        }
    }

    #[test]
    fn pyr_down_of_a_ramp_matches_hand_values() {
        // Row 0..8 ramp: the blur of a linear ramp is the ramp itself away from the borders.
        let w = 8;
        let row: Vec<f32> = (0..w).map(|x| x as f32).collect();
        let (d, dw, _) = pyr_down(&row, w, 1);
        assert_eq!(dw, 4);
        // x=0 under reflect-101: (6*0 + 4*1*2 + 1*2*2)/16 = 0.75.
        assert!((d[0] - 0.75).abs() < 1e-6);
        assert!((d[1] - 2.0).abs() < 1e-6 && (d[2] - 4.0).abs() < 1e-6);
    }

    /// The definitions the pyramids implement, by the generic separable filter: blur then
    /// decimate; zero-insert on the 2w × 2h grid, blur with 2·BINOMIAL5, crop.
    fn pyr_down_ref(src: &[f32], w: usize, h: usize) -> Vec<f32> {
        let b = convolve_separable(src, w, h, &BINOMIAL5, &BINOMIAL5, Border::Reflect101);
        let (dw, dh) = (w.div_ceil(2), h.div_ceil(2));
        (0..dw * dh)
            .map(|i| b[2 * (i / dw) * w + 2 * (i % dw)])
            .collect()
    }

    fn pyr_up_ref(src: &[f32], w: usize, h: usize, dw: usize, dh: usize) -> Vec<f32> {
        let (fw, fh) = (2 * w, 2 * h);
        let mut up = vec![0f32; fw * fh];
        for y in 0..h {
            for x in 0..w {
                up[2 * y * fw + 2 * x] = src[y * w + x];
            }
        }
        let k: Vec<f32> = BINOMIAL5.iter().map(|v| v * 2.0).collect();
        let full = convolve_separable(&up, fw, fh, &k, &k, Border::Reflect101);
        (0..dw * dh).map(|i| full[(i / dw) * fw + i % dw]).collect()
    }

    #[test]
    fn pyramids_match_their_definitions_for_any_size_and_channels() {
        let mut s = 7u64;
        for (w, h, c) in [
            (1usize, 1usize, 1usize),
            (2, 3, 1),
            (5, 1, 3),
            (13, 7, 3),
            (16, 9, 4),
            (31, 18, 2),
        ] {
            let v: Vec<f32> = (0..w * h * c)
                .map(|_| {
                    s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                    (s >> 40) as f32 / (1u64 << 24) as f32
                })
                .collect();
            let (dw, dh) = (w.div_ceil(2), h.div_ceil(2));
            let mut down = vec![0f32; dw * dh * c];
            pyr_down_into(&v, w, h, c, &mut down);
            let (uw, uh) = (2 * w - (w % 2), 2 * h - (h % 2));
            let mut up = vec![0f32; uw * uh * c];
            pyr_up_map(&v, w, h, c, uw, uh, &mut up, |_, u, o| o.copy_from_slice(u));
            for k in 0..c {
                let plane: Vec<f32> = v.iter().skip(k).step_by(c).copied().collect();
                let want = pyr_down_ref(&plane, w, h);
                for (a, b) in down.iter().skip(k).step_by(c).zip(&want) {
                    assert!((a - b).abs() < 1e-6, "down {w}x{h}x{c}: {a} vs {b}");
                }
                let want = pyr_up_ref(&plane, w, h, uw, uh);
                for (a, b) in up.iter().skip(k).step_by(c).zip(&want) {
                    assert!((a - b).abs() < 1e-6, "up {w}x{h}x{c}: {a} vs {b}");
                }
            }
        }
    }
}
