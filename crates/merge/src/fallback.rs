//! The policy for channels that no exposure saw usably (black or clipped in all of them), shared
//! by every merge. See [`crate::MergeReport`] for the rule.

use hdrkit_core::{CodeView, StackView};

/// What the policy needs: the shortest and longest exposures and the linear inverse response.
pub(crate) struct Fallback<'a> {
    /// Per channel f⁻¹(z) over the stack's codes.
    lin: &'a [Vec<f32>],
    levels: usize,
    short: CodeView<'a>,
    long: CodeView<'a>,
    t_short: f32,
    t_long: f32,
}

impl<'a> Fallback<'a> {
    /// The policy for `stack`, with `lin[c][z]` = f⁻¹ of code z in channel c.
    pub fn new(stack: &StackView<'a>, lin: &'a [Vec<f32>]) -> Self {
        Self::of_frames(stack, lin, None)
    }

    /// The policy for `stack` without frame `skip` (a leave-one-out merge).
    pub fn excluding(stack: &StackView<'a>, lin: &'a [Vec<f32>], skip: usize) -> Self {
        Self::of_frames(stack, lin, Some(skip))
    }

    fn of_frames(stack: &StackView<'a>, lin: &'a [Vec<f32>], skip: Option<usize>) -> Self {
        let t = stack.times();
        let kept = || (0..t.len()).filter(|&j| Some(j) != skip || t.len() == 1);
        let shortest = kept().min_by(|&a, &b| t[a].total_cmp(&t[b])).unwrap_or(0);
        let longest = kept().max_by(|&a, &b| t[a].total_cmp(&t[b])).unwrap_or(0);
        Fallback {
            lin,
            levels: stack.levels(),
            short: stack.frames()[shortest].image,
            long: stack.frames()[longest].image,
            t_short: t[shortest] as f32,
            t_long: t[longest] as f32,
        }
    }

    /// Replaces the values of row `y` for which `usable(k)` is false (k indexes `out`), and
    /// returns the (clipped high, clipped low) pixel counts of the row.
    pub fn apply(
        &self,
        out: &mut [f32],
        usable: impl Fn(usize) -> bool,
        ch: usize,
        y: usize,
    ) -> (usize, usize) {
        let (mut high, mut low) = (0, 0);
        let w = out.len() / ch;
        let l = self.levels;
        for x in 0..w {
            let px = x * ch..(x + 1) * ch;
            if px.clone().all(&usable) {
                continue;
            }
            let (mut high_mask, mut is_low) = (0u64, false);
            for c in 0..ch {
                let k = x * ch + c;
                if usable(k) {
                    continue;
                }
                let p = y * w + x;
                let zs = self.short.code(p, c) as usize;
                out[k] = if zs >= l / 2 {
                    high_mask |= 1 << c.min(63);
                    self.lin[c][zs] / self.t_short
                } else {
                    is_low = true;
                    self.lin[c][self.long.code(p, c) as usize] / self.t_long
                };
            }
            if high_mask != 0 {
                // A channel saturated even in the shortest exposure is at least as bright as its
                // bound and, in a highlight, at least as bright as the pixel's other channels:
                // raise it to the brightest one, so clipped highlights go white instead of taking
                // a false hue.
                let brightest = out[px.clone()].iter().cloned().fold(0.0f32, f32::max);
                for (c, v) in out[px].iter_mut().enumerate() {
                    if high_mask & (1 << c.min(63)) != 0 {
                        *v = v.max(brightest);
                    }
                }
                high += 1;
            } else if is_low {
                low += 1;
            }
        }
        (high, low)
    }
}

/// Where the clipped-everywhere policy applies, as a picture: 0 where every channel has a usable
/// exposure, 255 where some channel is clipped high in every exposure, 128 where some channel is
/// black in every exposure (and none clipped high). A code is unusable when it is 0, the largest
/// code, or maps to f⁻¹ = 0 — the rule every merge applies.
pub fn clipping_mask<'s>(
    stack: impl Into<StackView<'s>>,
    response: &hdrkit_core::Response,
) -> crate::Result<hdrkit_core::Image<u8>> {
    let stack = &stack.into();
    let r = response
        .resample(stack.bits())?
        .with_channels(stack.channels())?;
    let (n, ch, top) = (
        stack.width() * stack.height(),
        stack.channels(),
        stack.levels() - 1,
    );
    let t = stack.times();
    let shortest = (0..t.len())
        .min_by(|&a, &b| t[a].total_cmp(&t[b]))
        .unwrap_or(0);
    let usable = |c: usize, z: usize| z > 0 && z < top && r.channel(c)[z] > 0.0;
    let mut mask = hdrkit_core::Image::<u8>::new(stack.width(), stack.height(), 1);
    for (p, m) in mask.data_mut().iter_mut().enumerate().take(n) {
        let mut class = 0u8;
        for c in 0..ch {
            if stack
                .frames()
                .iter()
                .any(|f| usable(c, f.image.code(p, c) as usize))
            {
                continue;
            }
            if stack.frames()[shortest].image.code(p, c) as usize >= stack.levels() / 2 {
                class = 255;
            } else if class == 0 {
                class = 128;
            }
        }
        *m = class;
    }
    Ok(mask)
}
