//! Bit-packed bitmaps and the grey pyramids they are computed from (internal).
//!
//! Pixel `x` of a row lives in word `x / 64`, bit `x % 64` (least significant first); the bits
//! past the width in a row's last word are always zero, so shifts never bring in garbage.

use hdrkit_core::{CodeData, CodeImage};

/// A grey image of integer values `0..levels` (the codes' depth), one `u16` per pixel.
#[derive(Clone, Debug)]
pub(crate) struct Grey {
    pub w: usize,
    pub h: usize,
    pub levels: usize,
    pub data: Vec<u16>,
}

/// Ward's grey value of a pixel, `(54 R + 183 G + 19 B) / 256` for three channels (the weights
/// sum to 256, so the result stays within the codes' range); the code itself for one channel and
/// the channel mean for any other count.
pub(crate) fn grey(img: &CodeImage) -> Grey {
    let (w, h, ch) = (img.width(), img.height(), img.channels());
    let data = match (img.data(), ch) {
        (CodeData::U8(v), 3) => v.chunks_exact(3).map(ward3).collect(),
        (CodeData::U16(v), 3) => v.chunks_exact(3).map(ward3).collect(),
        (CodeData::U8(v), 1) => v.iter().map(|&z| u16::from(z)).collect(),
        (CodeData::U16(v), 1) => v.clone(),
        (CodeData::U8(v), _) => v.chunks_exact(ch).map(mean).collect(),
        (CodeData::U16(v), _) => v.chunks_exact(ch).map(mean).collect(),
    };
    Grey {
        w,
        h,
        levels: img.levels(),
        data,
    }
}

#[inline]
fn ward3<T: Copy + Into<u32>>(p: &[T]) -> u16 {
    ((54 * p[0].into() + 183 * p[1].into() + 19 * p[2].into()) >> 8) as u16
}

#[inline]
fn mean<T: Copy + Into<u32>>(p: &[T]) -> u16 {
    (p.iter().map(|&v| v.into()).sum::<u32>() / p.len() as u32) as u16
}

/// How a pyramid level is made from the one below.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Pyramid {
    /// Mean of each 2 × 2 block (rounded), as Ward's `ImageShrink2`: less aliasing and noise at the
    /// coarse levels. The default.
    #[default]
    Average,
    /// Every other pixel of every other row, OpenCV's `AlignMTB` downsampling.
    Decimate,
}

hdrkit_core::named_enum!(Pyramid, "pyramid", {
    Average => "average",
    Decimate => "decimate",
});

impl Grey {
    /// The next pyramid level, `⌊w/2⌋ × ⌊h/2⌋`.
    pub fn half(&self, how: Pyramid) -> Grey {
        let (w2, h2) = (self.w / 2, self.h / 2);
        let mut data = Vec::with_capacity(w2 * h2);
        for y in 0..h2 {
            let r0 = &self.data[2 * y * self.w..(2 * y + 1) * self.w];
            match how {
                Pyramid::Decimate => data.extend(r0.iter().step_by(2).take(w2)),
                Pyramid::Average => {
                    let r1 = &self.data[(2 * y + 1) * self.w..(2 * y + 2) * self.w];
                    data.extend(r0.chunks_exact(2).zip(r1.chunks_exact(2)).take(w2).map(
                        |(a, b)| {
                            let s = u32::from(a[0])
                                + u32::from(a[1])
                                + u32::from(b[0])
                                + u32::from(b[1]);
                            ((s + 2) / 4) as u16
                        },
                    ));
                }
            }
        }
        Grey {
            w: w2,
            h: h2,
            levels: self.levels,
            data,
        }
    }

    /// The lower median: the smallest value `m` with at least half of the pixels `≤ m`.
    #[cfg(test)]
    pub fn median(&self) -> u16 {
        self.histogram().percentile(50.0)
    }

    /// Histogram over all levels.
    #[cfg(test)]
    pub fn histogram(&self) -> Histogram {
        self.histogram_of(0, 0, self.w, self.h, 1)
    }

    /// Histogram of the rectangle `x0..x0 + w`, `y0..y0 + h`, every `step`-th pixel of every
    /// `step`-th row.
    pub fn histogram_of(&self, x0: usize, y0: usize, w: usize, h: usize, step: usize) -> Histogram {
        // Four interleaved counters avoid the store-to-load stall of runs of equal values.
        let mut sub = vec![[0u32; 4]; self.levels];
        for y in (y0..y0 + h).step_by(step) {
            let row = &self.data[y * self.w + x0..y * self.w + x0 + w];
            for (k, g) in row.iter().step_by(step).enumerate() {
                sub[usize::from(*g)][k & 3] += 1;
            }
        }
        let counts: Vec<u32> = sub.iter().map(|c| c.iter().sum()).collect();
        let mut cum = Vec::with_capacity(self.levels);
        let mut acc = 0u64;
        for &n in &counts {
            acc += u64::from(n);
            cum.push(acc);
        }
        Histogram { cum }
    }
}

/// Cumulative histogram of a grey image.
pub(crate) struct Histogram {
    /// `cum[v]` = number of pixels `≤ v`.
    cum: Vec<u64>,
}

impl Histogram {
    /// The lower `p`-th percentile (0 < p ≤ 100): the smallest value `m` with at least
    /// `⌈p·n/100⌉` pixels `≤ m` (p = 50: the lower median).
    pub fn percentile(&self, p: f64) -> u16 {
        let n = *self.cum.last().unwrap_or(&0);
        let need = ((p / 100.0 * n as f64).ceil() as u64).clamp(1, n.max(1));
        self.cum
            .partition_point(|&c| c < need)
            .min(self.cum.len() - 1) as u16
    }
}

/// A packed bitmap, `h` rows of `words` u64 each.
#[derive(Clone, Debug)]
pub(crate) struct Bitmap {
    pub w: usize,
    pub h: usize,
    pub words: usize,
    pub data: Vec<u64>,
}

impl Bitmap {
    fn zeros(w: usize, h: usize) -> Bitmap {
        let words = w.div_ceil(64);
        Bitmap {
            w,
            h,
            words,
            data: vec![0; words * h],
        }
    }

    /// Row `y`.
    #[inline]
    pub fn row(&self, y: usize) -> &[u64] {
        &self.data[y * self.words..(y + 1) * self.words]
    }

    /// Number of set bits.
    #[cfg(test)]
    pub fn count(&self) -> u64 {
        self.data.iter().map(|w| u64::from(w.count_ones())).sum()
    }

    /// Bit of pixel (x, y).
    #[cfg(test)]
    pub fn get(&self, x: usize, y: usize) -> bool {
        self.row(y)[x / 64] >> (x % 64) & 1 == 1
    }

    /// This bitmap with every row shifted by `dx` pixels: `out(x, y) = self(x − dx, y)`, zero where
    /// `x − dx` falls outside.
    pub fn shifted_x(&self, dx: i32) -> Bitmap {
        let mut out = Bitmap::zeros(self.w, self.h);
        let mask = last_word_mask(self.w);
        for y in 0..self.h {
            let dst = &mut out.data[y * self.words..(y + 1) * self.words];
            shift_row(self.row(y), dx, dst);
            if let Some(last) = dst.last_mut() {
                *last &= mask;
            }
        }
        out
    }
}

/// Mask of the valid bits in a row's last word.
fn last_word_mask(w: usize) -> u64 {
    match w % 64 {
        0 => u64::MAX,
        r => (1u64 << r) - 1,
    }
}

/// `dst[x] = src[x − dx]` bit by bit, zero outside `src`. `dst` and `src` have the same length.
fn shift_row(src: &[u64], dx: i32, dst: &mut [u64]) {
    let n = src.len() as i64;
    let d = i64::from(dx);
    let (q, r) = (d.unsigned_abs() / 64, (d.unsigned_abs() % 64) as u32);
    let q = q as i64;
    let at = |k: i64| -> u64 {
        if (0..n).contains(&k) {
            src[k as usize]
        } else {
            0
        }
    };
    for (k, out) in dst.iter_mut().enumerate() {
        let k = k as i64;
        *out = if d >= 0 {
            // Bits move towards higher indices.
            let hi = at(k - q) << r;
            let lo = if r == 0 { 0 } else { at(k - q - 1) >> (64 - r) };
            hi | lo
        } else {
            let lo = at(k + q) >> r;
            let hi = if r == 0 { 0 } else { at(k + q + 1) << (64 - r) };
            hi | lo
        };
    }
}

/// The threshold bitmap (`grey > median`) and the exclusion bitmap (`|grey − median| > exclude`)
/// of one pyramid level.
#[derive(Clone, Debug)]
pub(crate) struct Bitmaps {
    pub tb: Bitmap,
    pub eb: Bitmap,
}

/// Computes both bitmaps of `g` for the threshold `m`, with the exclusion half-width `exclude`
/// in `g`'s units.
pub(crate) fn bitmaps(g: &Grey, m: u16, exclude: u32) -> Bitmaps {
    let ex = u16::try_from(exclude).unwrap_or(u16::MAX);
    // v < lo or v > hi; saturation makes the test empty on that side, as it should be.
    let (lo, hi) = (m.saturating_sub(ex), m.saturating_add(ex));
    let mut tb = Bitmap::zeros(g.w, g.h);
    let mut eb = Bitmap::zeros(g.w, g.h);
    let words = tb.words;
    for y in 0..g.h {
        let row = &g.data[y * g.w..(y + 1) * g.w];
        let trow = &mut tb.data[y * words..(y + 1) * words];
        let erow = &mut eb.data[y * words..(y + 1) * words];
        let pack = |chunk: &[u16]| {
            let (mut tw, mut ew) = (0u64, 0u64);
            for (i, &v) in chunk.iter().enumerate() {
                tw |= u64::from(v > m) << i;
                ew |= u64::from((v < lo) | (v > hi)) << i;
            }
            (tw, ew)
        };
        let mut full = row.chunks_exact(64);
        for ((chunk, t), e) in (&mut full).zip(trow.iter_mut()).zip(erow.iter_mut()) {
            // A fixed-size chunk: the compiler unrolls and vectorises the comparisons.
            let chunk: &[u16; 64] = chunk.try_into().expect("64 values");
            (*t, *e) = pack(chunk);
        }
        if !full.remainder().is_empty() {
            (trow[words - 1], erow[words - 1]) = pack(full.remainder());
        }
    }
    Bitmaps { tb, eb }
}

/// Ward's error of one candidate shift: `(differing, counted)` where `counted` is the number of
/// pixels outside both exclusion bitmaps (inside the overlap of the two images) and `differing`
/// those among them whose threshold bits differ. `stb`/`seb` are the image's bitmaps already
/// shifted by the candidate's `dx`; `dy` shifts rows: shifted(x, y) = image(x − dx, y − dy).
pub(crate) fn shift_error(r: &Bitmaps, stb: &Bitmap, seb: &Bitmap, dy: i32) -> (u64, u64) {
    let (h, words) = (r.tb.h as i64, r.tb.words);
    let dy = i64::from(dy);
    let (y0, y1) = (dy.max(0), (h + dy).min(h));
    if y0 >= y1 {
        return (0, 0);
    }
    // Rows y0..y1 of the reference meet rows y0 − dy..y1 − dy of the image: both are contiguous.
    let a = y0 as usize * words..y1 as usize * words;
    let b = (y0 - dy) as usize * words..(y1 - dy) as usize * words;
    let (mut err, mut counted) = (0u64, 0u64);
    for (((&t1, &e1), &t2), &e2) in r.tb.data[a.clone()]
        .iter()
        .zip(&r.eb.data[a])
        .zip(&stb.data[b.clone()])
        .zip(&seb.data[b])
    {
        let both = e1 & e2;
        err += u64::from(((t1 ^ t2) & both).count_ones());
        counted += u64::from(both.count_ones());
    }
    (err, counted)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_bitmap(w: usize, h: usize, seed: u64) -> Bitmap {
        let mut b = Bitmap::zeros(w, h);
        let mut s = seed;
        for y in 0..h {
            for x in 0..w {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                if s >> 63 == 1 {
                    b.data[y * b.words + x / 64] |= 1 << (x % 64);
                }
            }
        }
        b
    }

    #[test]
    fn row_shifts_match_a_per_pixel_shift() {
        for w in [1usize, 5, 63, 64, 65, 130, 200] {
            let b = random_bitmap(w, 3, w as u64);
            for dx in [-140i32, -65, -64, -63, -7, -1, 0, 1, 7, 63, 64, 65, 140] {
                let s = b.shifted_x(dx);
                for y in 0..3 {
                    for x in 0..w {
                        let src = x as i64 - i64::from(dx);
                        let want = (0..w as i64).contains(&src) && b.get(src as usize, y);
                        assert_eq!(s.get(x, y), want, "w {w} dx {dx} x {x}");
                    }
                    // No bits past the width.
                    let last = *s.row(y).last().unwrap();
                    assert_eq!(last & !last_word_mask(w), 0, "w {w} dx {dx}");
                }
            }
        }
    }

    #[test]
    fn median_and_bitmaps() {
        let g = Grey {
            w: 5,
            h: 1,
            levels: 256,
            data: vec![10, 20, 30, 40, 200],
        };
        assert_eq!(g.median(), 30);
        let b = bitmaps(&g, g.median(), 4);
        assert_eq!(
            (0..5).map(|x| b.tb.get(x, 0)).collect::<Vec<_>>(),
            [false, false, false, true, true]
        );
        assert_eq!(
            (0..5).map(|x| b.eb.get(x, 0)).collect::<Vec<_>>(),
            [true, true, false, true, true]
        );
        assert_eq!(b.tb.count(), 2);
    }

    #[test]
    fn pyramid_halves() {
        let g = Grey {
            w: 5,
            h: 3,
            levels: 256,
            data: (0..15).map(|v| v * 10).collect(),
        };
        let a = g.half(Pyramid::Average);
        assert_eq!((a.w, a.h), (2, 1));
        // (0 + 10 + 50 + 60) / 4 = 30, (20 + 30 + 70 + 80) / 4 = 50.
        assert_eq!(a.data, [30, 50]);
        let d = g.half(Pyramid::Decimate);
        assert_eq!(d.data, [0, 20]);
    }

    #[test]
    fn ward_grey_of_white_stays_in_range() {
        let img = CodeImage::from_u8(1, 1, 3, vec![255, 255, 255]).unwrap();
        assert_eq!(grey(&img).data, [255]);
        let img = CodeImage::new(1, 1, 3, 16, CodeData::U16(vec![65535; 3])).unwrap();
        assert_eq!(grey(&img).data, [65535]);
    }
}
