//! The inner loop of the noise-optimal merge: one frame's row added to the running sums.
//!
//! Two steps per row so that the expensive one vectorises: the table lookups (a gather, and the
//! branches of the taper and of unusable codes) fill three flat rows of `f⁻¹(z)`, quantisation
//! variance and taper, with an unusable or masked value given a taper of 0; then the weights
//! (two divisions per value, which dominated the scalar loop) run over those rows as straight-line
//! arithmetic the compiler turns into packed instructions. A value with a taper of 0 adds exactly
//! 0, so the sums are bit-for-bit those of the scalar reference that skips such values (`share`,
//! in the tests).

use crate::lut::Code;

/// `[f⁻¹, quantisation variance, taper]` of one code of one channel: the quantisation variance
/// is negative and the taper 0 for an unusable code.
pub(crate) type Entry = [f32; 3];

/// Per value of a row, the sums `Σ w·X`, `Σ w` and `Σ τ·w` over the frames added so far.
#[derive(Clone, Debug, Default)]
pub(crate) struct Sums {
    pub num: Vec<f32>,
    pub den: Vec<f32>,
    pub tden: Vec<f32>,
}

impl Sums {
    pub fn new(len: usize) -> Self {
        Sums {
            num: vec![0.0; len],
            den: vec![0.0; len],
            tden: vec![0.0; len],
        }
    }

    pub fn clear(&mut self) {
        self.num.fill(0.0);
        self.den.fill(0.0);
        self.tden.fill(0.0);
    }

    /// `self += other`.
    pub fn add(&mut self, other: &Sums) {
        for (a, b) in [
            (&mut self.num, &other.num),
            (&mut self.den, &other.den),
            (&mut self.tden, &other.tden),
        ] {
            for (a, b) in a.iter_mut().zip(b) {
                *a += b;
            }
        }
    }

    /// `self = other`.
    pub fn copy_from(&mut self, other: &Sums) {
        self.num.copy_from_slice(&other.num);
        self.den.copy_from_slice(&other.den);
        self.tden.copy_from_slice(&other.tden);
    }
}

/// The gathered row of one frame (see the module documentation), reused between frames.
#[derive(Clone, Debug, Default)]
pub(crate) struct Gathered {
    lin: Vec<f32>,
    quant: Vec<f32>,
    taper: Vec<f32>,
}

impl Gathered {
    pub fn new(len: usize) -> Self {
        Gathered {
            lin: vec![0.0; len],
            quant: vec![0.0; len],
            taper: vec![0.0; len],
        }
    }
}

/// One frame's row: its codes, the current estimate of the row, the frame's time, the noise
/// terms `[shot, read², ε²]` and an optional mask (0 = not this frame).
pub(crate) struct FrameRow<'a, T> {
    pub codes: &'a [T],
    pub estimate: &'a [f32],
    pub time: f32,
    pub noise: [f32; 3],
    pub mask: Option<&'a [u8]>,
}

/// One channel's taper given the pixel's shared one: the shared taper, but never quite 0 where
/// the channel itself is usable, so a channel that no other frame sees still has an estimate.
#[inline]
pub(crate) fn channel_taper(shared: f32, own: f32) -> f32 {
    if own <= 0.0 {
        0.0
    } else {
        shared.max(1e-3 * own)
    }
}

/// The weight arithmetic shared by the packed loop and the scalar reference (`share` in the tests) (one expression, so both give
/// the same bits).
#[inline(always)]
fn weigh(v: f32, q: f32, tau: f32, x: f32, time: f32, [shot, read2, eps2]: [f32; 3]) -> [f32; 3] {
    let p = (x * time).max(0.0);
    // A tiny relative floor keeps noise-free (synthetic) data finite.
    let var = (shot * p + read2 + eps2 * p * p + q).max(1e-12 * v * v + f32::MIN_POSITIVE);
    let wgt = tau * time * time / var;
    [wgt * (v / time), wgt, tau * wgt]
}

/// Adds one frame's row to `sums` (`ch` channels per pixel; the lookups in `tables[c]`).
pub(crate) fn accumulate<T: Code>(
    frame: &FrameRow<'_, T>,
    ch: usize,
    tables: &[Vec<Entry>],
    scratch: &mut Gathered,
    sums: &mut Sums,
) {
    match ch {
        1 => gather::<T, 1>(frame, tables, scratch),
        3 => gather::<T, 3>(frame, tables, scratch),
        _ => gather_any(frame, ch, tables, scratch),
    }
    let (time, noise) = (frame.time, frame.noise);
    let n = frame.codes.len();
    let g = (&scratch.lin[..n], &scratch.quant[..n], &scratch.taper[..n]);
    let est = &frame.estimate[..n];
    let (num, den, tden) = (&mut sums.num[..n], &mut sums.den[..n], &mut sums.tden[..n]);
    for i in 0..n {
        let [a, b, c] = weigh(g.0[i], g.1[i], g.2[i], est[i], time, noise);
        num[i] += a;
        den[i] += b;
        tden[i] += c;
    }
}

/// One value's gathered entry `[f⁻¹, quantisation variance, taper]`: itself, or zeros (adding
/// exactly nothing) where unusable. Branch-free (a bit mask), because whether a value is usable
/// changes unpredictably along clip contours. The tables give an unusable code a taper of 0 (see
/// `NoiseTables`), so a positive own taper means a usable code and a positive channel taper.
#[inline(always)]
fn kept([v, q, own]: Entry, shared: f32, usable: bool) -> Entry {
    let tau = shared.max(1e-3 * own);
    let mask = 0u32.wrapping_sub((usable && own > 0.0) as u32);
    [v, q, tau].map(|x| f32::from_bits(x.to_bits() & mask))
}

/// The lookups for `N` channels known at compile time. A frame's pixel shares the smallest taper
/// of its channels: the frame fades out of the whole pixel as soon as one channel nears clipping,
/// so the channels change frames together and no colour fringe follows the clip contour
/// (OpenCV's MergeDebevec shares its weights for the same reason).
fn gather<T: Code, const N: usize>(
    frame: &FrameRow<'_, T>,
    tables: &[Vec<Entry>],
    scratch: &mut Gathered,
) {
    let tables: [&[Entry]; N] = std::array::from_fn(|c| &tables[c][..]);
    let n = frame.codes.len();
    let out = scratch.lin[..n]
        .chunks_exact_mut(N)
        .zip(scratch.quant[..n].chunks_exact_mut(N))
        .zip(scratch.taper[..n].chunks_exact_mut(N));
    match frame.mask {
        None => {
            for (px, o) in frame.codes.chunks_exact(N).zip(out) {
                gather_pixel(px, o, &tables, true);
            }
        }
        Some(m) => {
            for ((px, o), &m) in frame.codes.chunks_exact(N).zip(out).zip(m) {
                gather_pixel(px, o, &tables, m != 0);
            }
        }
    }
}

/// One pixel of [`gather`].
#[inline(always)]
fn gather_pixel<T: Code, const N: usize>(
    px: &[T],
    ((lin, quant), taper): ((&mut [f32], &mut [f32]), &mut [f32]),
    tables: &[&[Entry]; N],
    usable: bool,
) {
    let e: [Entry; N] = std::array::from_fn(|c| tables[c][px[c].index()]);
    let shared = e.iter().map(|e| e[2]).fold(1.0, f32::min);
    for c in 0..N {
        [lin[c], quant[c], taper[c]] = kept(e[c], shared, usable);
    }
}

/// The lookups for any channel count.
fn gather_any<T: Code>(
    frame: &FrameRow<'_, T>,
    ch: usize,
    tables: &[Vec<Entry>],
    scratch: &mut Gathered,
) {
    for (p, px) in frame.codes.chunks_exact(ch).enumerate() {
        let usable = frame.mask.is_none_or(|m| m[p] != 0);
        let shared = px
            .iter()
            .zip(tables)
            .map(|(z, t)| t[z.index()][2])
            .fold(1.0, f32::min);
        for (c, (z, t)) in px.iter().zip(tables).enumerate() {
            let i = p * ch + c;
            [scratch.lin[i], scratch.quant[i], scratch.taper[i]] =
                kept(t[z.index()], shared, usable);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (no dependency for a test's noise).
    fn lcg(state: &mut u64) -> f32 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    /// The scalar reference: one value's share `[w·X, w, τ·w]` with `w = τ·t²/σ²(x̂·t, z)` and
    /// `X = f⁻¹(z)/t`, or `None` where the code is unusable or tapered out.
    fn share(
        [v, q, own]: Entry,
        shared: f32,
        x: f32,
        time: f32,
        noise: [f32; 3],
    ) -> Option<[f32; 3]> {
        let tau = channel_taper(shared, own);
        (q >= 0.0 && tau > 0.0).then(|| weigh(v, q, tau, x, time, noise))
    }

    /// The sums of the scalar reference, value by value.
    fn reference(frame: &FrameRow<'_, u16>, ch: usize, tables: &[Vec<Entry>], sums: &mut Sums) {
        for (p, px) in frame.codes.chunks_exact(ch).enumerate() {
            if frame.mask.is_some_and(|m| m[p] == 0) {
                continue;
            }
            let shared = px
                .iter()
                .zip(tables)
                .map(|(z, t)| t[z.index()][2])
                .fold(1.0, f32::min);
            for (c, (z, t)) in px.iter().zip(tables).enumerate() {
                let i = p * ch + c;
                let x = frame.estimate[i];
                if let Some([a, b, d]) = share(t[z.index()], shared, x, frame.time, frame.noise) {
                    sums.num[i] += a;
                    sums.den[i] += b;
                    sums.tden[i] += d;
                }
            }
        }
    }

    #[test]
    fn the_packed_loop_gives_the_scalar_reference_bits() {
        let mut s = 7u64;
        let levels = 1024;
        for ch in [1usize, 2, 3, 4] {
            // Tables with unusable codes (negative quantisation), tapers at both ends and zeros.
            let tables: Vec<Vec<Entry>> = (0..ch)
                .map(|_| {
                    (0..levels)
                        .map(|z| {
                            let u = lcg(&mut s);
                            let q = if u < 0.1 { -1.0 } else { 1e-6 * u };
                            let taper = if z < 40 || z > levels - 40 { u } else { 1.0 };
                            // As `NoiseTables` builds them: an unusable code has a taper of 0.
                            let taper = if q < 0.0 || u > 0.95 { 0.0 } else { taper };
                            [z as f32 / 100.0, q, taper]
                        })
                        .collect()
                })
                .collect();
            let n = 97 * ch;
            let codes: Vec<u16> = (0..n)
                .map(|_| (lcg(&mut s) * levels as f32) as u16)
                .collect();
            let estimate: Vec<f32> = (0..n)
                .map(|i| match i % 11 {
                    0 => f32::NAN,
                    1 => -1.0,
                    _ => lcg(&mut s) * 50.0,
                })
                .collect();
            let mask: Vec<u8> = (0..n / ch).map(|p| (p % 5 != 0) as u8).collect();
            for masked in [false, true] {
                let (mut fast, mut slow) = (Sums::new(n), Sums::new(n));
                let mut scratch = Gathered::new(n);
                for time in [0.01f32, 0.7, 30.0] {
                    let frame = FrameRow {
                        codes: &codes,
                        estimate: &estimate,
                        time,
                        noise: [3e-4, 1e-6, 4e-5],
                        mask: masked.then_some(&mask[..]),
                    };
                    accumulate(&frame, ch, &tables, &mut scratch, &mut fast);
                    reference(&frame, ch, &tables, &mut slow);
                }
                for (f, r) in [
                    (&fast.num, &slow.num),
                    (&fast.den, &slow.den),
                    (&fast.tden, &slow.tden),
                ] {
                    let fb: Vec<u32> = f.iter().map(|x| x.to_bits()).collect();
                    let rb: Vec<u32> = r.iter().map(|x| x.to_bits()).collect();
                    assert_eq!(fb, rb, "{ch} channels, masked {masked}");
                }
                assert!(slow.den.iter().any(|&d| d > 0.0) && slow.den.contains(&0.0));
            }
        }
    }
}
