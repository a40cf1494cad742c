//! Per-channel lookup tables shared by the merge kernels.

use crate::error::Result;
use hdrkit_core::{CodeData, CodeImage, ExposureStack, Response, Weight};

/// Tables over `levels` codes for each channel, laid out `c * levels + z`.
pub(crate) struct Tables {
    pub levels: usize,
    /// ln f⁻¹(z); finite everywhere (codes with f⁻¹ = 0 carry weight 0 and a placeholder).
    pub ln_f: Vec<f32>,
    /// f⁻¹(z), for the fallback of pixels without any usable exposure.
    pub lin: Vec<f32>,
    /// Merge weight of code z; 0 for black (0) and clipped (max) codes and where f⁻¹(z) = 0.
    pub weight: Vec<f32>,
}

impl Tables {
    pub fn new(stack: &ExposureStack, response: &Response, weight: Weight) -> Result<Tables> {
        let r = response
            .resample(stack.bits())?
            .with_channels(stack.channels())?;
        let levels = stack.levels();
        let w = weight.table(levels);
        let (mut ln_f, mut lin, mut wt) = (vec![], vec![], vec![]);
        for table in r.tables() {
            for (z, &v) in table.iter().enumerate() {
                let usable = v > 0.0 && z > 0 && z < levels - 1;
                lin.push(v as f32);
                ln_f.push(if v > 0.0 { v.ln() as f32 } else { 0.0 });
                wt.push(if usable { w[z] as f32 } else { 0.0 });
            }
        }
        Ok(Tables {
            levels,
            ln_f,
            lin,
            weight: wt,
        })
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

/// Calls `f` with row `y` of `img` in its native storage.
#[inline]
pub(crate) fn with_row<R>(img: &CodeImage, y: usize, f: impl FnOnce(RowRef<'_>) -> R) -> R {
    let n = img.width() * img.channels();
    match img.data() {
        CodeData::U8(v) => f(RowRef::U8(&v[y * n..(y + 1) * n])),
        CodeData::U16(v) => f(RowRef::U16(&v[y * n..(y + 1) * n])),
    }
}

/// One row of codes.
pub(crate) enum RowRef<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
}
