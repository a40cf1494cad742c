//! Lookup tables of the merge kernels and the code-row access they share.

use crate::error::Result;
use hdrkit_core::{CodeSlice, CodeView, Response, StackView, Weight};

/// One table entry: `[w(z)·(ln f⁻¹(z) − ln t), w(z)]` for per-frame tables, or
/// `[w(z)·ln f⁻¹(z), w(z)]` for the shared 16-bit tables. Adding entries gives the numerator and
/// the denominator of the weighted mean at once.
pub(crate) type Pair = [f32; 2];

/// Per-channel tables over the codes of a stack.
pub(crate) struct Tables {
    pub levels: usize,
    /// Per channel: merge weight of every code; 0 for black (0) and clipped (max) codes and where
    /// f⁻¹(z) = 0.
    pub weight: Vec<Vec<f32>>,
    /// Per channel: ln f⁻¹(z), 0 where the weight is 0.
    pub ln_f: Vec<Vec<f32>>,
    /// Per channel: f⁻¹(z), for the fallback of pixels without any usable exposure.
    pub lin: Vec<Vec<f32>>,
}

impl Tables {
    pub fn new(stack: &StackView<'_>, response: &Response, weight: Weight) -> Result<Tables> {
        response.check_increasing()?;
        let r = response
            .resample(stack.bits())?
            .with_channels(stack.channels())?;
        let levels = stack.levels();
        let w = weight.table(levels);
        let (mut weights, mut ln_f, mut lin) = (vec![], vec![], vec![]);
        for table in r.tables() {
            let usable = |z: usize| table[z] > 0.0 && z > 0 && z < levels - 1;
            weights.push(
                (0..levels)
                    .map(|z| if usable(z) { w[z] as f32 } else { 0.0 })
                    .collect(),
            );
            ln_f.push(
                (0..levels)
                    .map(|z| if usable(z) { table[z].ln() as f32 } else { 0.0 })
                    .collect(),
            );
            lin.push(table.iter().map(|&v| v as f32).collect());
        }
        Ok(Tables {
            levels,
            weight: weights,
            ln_f,
            lin,
        })
    }

    /// Per channel, for every 8-bit code: `[w·(ln f⁻¹ − ln t), w]` of a frame with time `e^ln_t`.
    /// Fixed-size arrays indexed by a `u8` need no bounds checks.
    pub fn frame_u8(&self, ln_t: f32) -> Vec<[Pair; 256]> {
        (0..self.weight.len())
            .map(|c| {
                let mut t = [[0f32; 2]; 256];
                for (z, e) in t.iter_mut().enumerate().take(self.levels) {
                    let w = self.weight[c][z];
                    *e = [w * (self.ln_f[c][z] - ln_t), w];
                }
                t
            })
            .collect()
    }

    /// Per channel, for every 16-bit code: `[w·ln f⁻¹, w]`, shared by all frames (per-frame
    /// tables of 65536 entries would not stay in cache).
    pub fn shared_u16(&self) -> Vec<Box<[Pair; 65536]>> {
        (0..self.weight.len())
            .map(|c| {
                let mut t: Box<[Pair; 65536]> = vec![[0f32; 2]; 65536]
                    .into_boxed_slice()
                    .try_into()
                    .expect("65536 entries");
                for (z, e) in t.iter_mut().enumerate().take(self.levels) {
                    let w = self.weight[c][z];
                    *e = [w * self.ln_f[c][z], w];
                }
                t
            })
            .collect()
    }
}

/// Integer code storage the kernels accept.
pub(crate) trait Code: Copy + Send + Sync {
    fn index(self) -> usize;
}
impl Code for u8 {
    #[inline(always)]
    fn index(self) -> usize {
        self as usize
    }
}
impl Code for u16 {
    #[inline(always)]
    fn index(self) -> usize {
        self as usize
    }
}

/// One row of codes in its native storage.
pub(crate) enum RowRef<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
}

/// Row `y` of `img`.
#[inline]
pub(crate) fn row<'a>(img: &CodeView<'a>, y: usize) -> RowRef<'a> {
    let n = img.width() * img.channels();
    match img.data() {
        CodeSlice::U8(v) => RowRef::U8(&v[y * n..(y + 1) * n]),
        CodeSlice::U16(v) => RowRef::U16(&v[y * n..(y + 1) * n]),
    }
}
