//! Mertens, Kautz & Van Reeth 2007 exposure fusion (REFERENCE §2.4): blend the display-referred
//! frames themselves, no response or exposure times needed.
//!
//! Per frame k, with codes scaled to `[0, 1]` by the code range `2^bits − 1`:
//! contrast `C = |Laplacian(grey)|` (3×3 kernel 0,1,0 / 1,−4,1 / 0,1,0, reflect-101 border as
//! OpenCV's `Laplacian`), saturation `S = sqrt(Σ_c (I_c − μ)²)`, well-exposedness
//! `E = Π_c exp(−(I_c − 0.5)²/(2σ²))`, weight `W_k = C^ωc · S^ωs · E^ωe + 1e-12`, normalised over
//! the frames. The Laplacian pyramid of each frame is blended with the Gaussian pyramid of its
//! normalised weight and the blend is collapsed.
//!
//! Differences from the references, on purpose:
//! - `S` is OpenCV's form, √3 × the paper's standard deviation. The factor is the same for every
//!   frame, so it cancels in the normalisation `W_k / Σ W`; only against the 1e-12 floor (pixels
//!   where every weight is ~0) does it matter, and there OpenCV's form keeps parity.
//! - Codes are divided by `2^bits − 1`, so 16-bit frames fuse like their 8-bit originals; OpenCV
//!   divides by 255 whatever the depth (16-bit input there gives values far outside `[0, 1]`).
//! - The default exposure weight is the paper's ω_e = 1; OpenCV's `createMergeMertens` defaults
//!   it to 0 (kept for ABI compatibility). [`MertensParams::opencv`] gives OpenCV's defaults.
//! - The grey image for the contrast uses Rec.709 weights by default; OpenCV applies its
//!   `RGB2GRAY` weights to BGR data ([`MertensParams::OPENCV_GREY`] reproduces that).
//!
//! Memory and passes: one interleaved output pyramid is accumulated frame by frame, and one
//! interleaved Gaussian pyramid (colours and the normalised weight together, so one `pyr_down`
//! per level serves both) is rebuilt in the same buffers for every frame; each Laplacian level is
//! consumed row by row as `pyr_up_map` expands the next level, never stored. Weights are computed
//! twice (once for the normalising sum, once for the blend) rather than holding one plane per
//! frame: about 1.5 full-size planes per colour channel, whatever the number of frames.

use crate::error::Result;
use hdrkit_core::filter::{pyr_down_into, pyr_up_map, Border};
use hdrkit_core::{CodeData, CodeImage, CoreError, ExposureStack, Progress, Radiance};
use rayon::prelude::*;

/// Parameters of [`fuse_mertens`]. The default is the paper's: all exponents 1, σ = 0.2.
#[derive(Clone, Debug, PartialEq)]
pub struct MertensParams {
    /// Exponent ω_c of the contrast measure. Default 1.
    pub contrast: f32,
    /// Exponent ω_s of the saturation measure (ignored for one-channel frames). Default 1.
    pub saturation: f32,
    /// Exponent ω_e of the well-exposedness measure. Default 1 (the paper's; OpenCV uses 0).
    pub exposure: f32,
    /// Width σ of the well-exposedness Gaussian around 0.5, on the `[0, 1]` scale. Default 0.2.
    pub sigma: f32,
    /// Pyramid depth: number of halvings, the pyramid holding `levels + 1` images. `None`
    /// (default) = `floor(log2(min(width, height)))`, as OpenCV.
    pub levels: Option<usize>,
    /// Weights of R, G, B in the grey image whose Laplacian is the contrast measure.
    /// Default [`MertensParams::REC709_GREY`].
    pub grey: [f32; 3],
}

impl Default for MertensParams {
    fn default() -> Self {
        MertensParams {
            contrast: 1.0,
            saturation: 1.0,
            exposure: 1.0,
            sigma: 0.2,
            levels: None,
            grey: Self::REC709_GREY,
        }
    }
}

impl MertensParams {
    /// Rec.709 luminance weights (R, G, B).
    pub const REC709_GREY: [f32; 3] = hdrkit_core::REC709;
    /// What OpenCV's `MergeMertens` effectively uses on images read by `imread`: its `RGB2GRAY`
    /// weights (0.299, 0.587, 0.114) applied to BGR data, i.e. (0.114, 0.587, 0.299) on R, G, B.
    pub const OPENCV_GREY: [f32; 3] = [0.114, 0.587, 0.299];

    /// OpenCV's `createMergeMertens()` defaults: exponents (1, 1, 0) and its grey weights.
    pub fn opencv() -> Self {
        MertensParams {
            exposure: 0.0,
            grey: Self::OPENCV_GREY,
            ..Self::default()
        }
    }
}

/// Fuses the frames of `stack` (exposure times are ignored). Returns display-referred values,
/// nominally in `[0, 1]` but not clipped, as OpenCV's: the pyramid blend over- and undershoots
/// where the weights change abruptly (up to 1.78 on the 16-frame memorial stacks, in OpenCV too).
/// Clip or tone-encode before display. `progress` receives (steps done, 2 × frames).
pub fn fuse_mertens(
    stack: &ExposureStack,
    params: &MertensParams,
    progress: Progress<'_>,
) -> Result<Radiance> {
    let images: Vec<&CodeImage> = stack.frames().iter().map(|f| &f.image).collect();
    fuse(&images, params, progress)
}

/// [`fuse_mertens`] on bare images: at least one, all of the same size, channels (1 or 3) and
/// bit depth. Useful where there are no exposure times.
pub fn fuse_mertens_images(
    images: &[CodeImage],
    params: &MertensParams,
    progress: Progress<'_>,
) -> Result<Radiance> {
    let images: Vec<&CodeImage> = images.iter().collect();
    fuse(&images, params, progress)
}

/// The normalised weight maps `Ŵ_k` (one `w × h` plane per frame, summing to 1 at every pixel)
/// that [`fuse_mertens_images`] blends with; for inspection and figures.
pub fn mertens_weights(images: &[CodeImage], params: &MertensParams) -> Result<Vec<Vec<f32>>> {
    let images: Vec<&CodeImage> = images.iter().collect();
    check(&images)?;
    let lut = Lut::new(images[0].bits(), params);
    let mut planes: Vec<Vec<f32>> = images
        .iter()
        .map(|im| frame_weights(im, &lut, params))
        .collect();
    let sum = weight_sum(&planes.iter().collect::<Vec<_>>());
    for p in &mut planes {
        p.par_iter_mut().zip(&sum).for_each(|(v, s)| *v /= s);
    }
    Ok(planes)
}

/// Default pyramid depth for a `w × h` image: `floor(log2(min(w, h)))`.
fn default_levels(w: usize, h: usize) -> usize {
    let m = w.min(h).max(1);
    (usize::BITS - 1 - m.leading_zeros()) as usize
}

fn check(images: &[&CodeImage]) -> Result<()> {
    let Some(first) = images.first() else {
        return Err(CoreError::Stack("exposure fusion needs at least one image".into()).into());
    };
    if first.pixel_count() == 0 {
        return Err(CoreError::Stack("exposure fusion needs non-empty images".into()).into());
    }
    if !matches!(first.channels(), 1 | 3) {
        return Err(CoreError::Channels(first.channels()).into());
    }
    for (i, im) in images.iter().enumerate() {
        if (im.width(), im.height(), im.channels(), im.bits())
            != (
                first.width(),
                first.height(),
                first.channels(),
                first.bits(),
            )
        {
            return Err(CoreError::Stack(format!(
                "image {i} is {}x{}x{} at {} bits, but image 0 is {}x{}x{} at {} bits",
                im.width(),
                im.height(),
                im.channels(),
                im.bits(),
                first.width(),
                first.height(),
                first.channels(),
                first.bits()
            ))
            .into());
        }
    }
    Ok(())
}

/// Per code: the value on the `[0, 1]` scale and its well-exposedness factor raised to ω_e, so the
/// per-pixel work has no division and no `exp`. Padded to the code storage's whole range (256
/// or 65536 entries, beyond `2^bits − 1` never read) so that indexing by a `u8`/`u16` code needs
/// no bounds check.
struct Lut {
    /// (value, well-exposedness) per code.
    pair: Vec<[f32; 2]>,
}

impl Lut {
    fn new(bits: u8, params: &MertensParams) -> Self {
        let n = 1usize << bits;
        let range = (n - 1) as f64;
        let two_s2 = 2.0 * f64::from(params.sigma).powi(2);
        let len = if bits > 8 { 1 << 16 } else { 1 << 8 };
        let pair = (0..len)
            .map(|z| {
                let v = (z.min(n - 1) as f64 / range) as f32;
                let e = (-(f64::from(v) - 0.5).powi(2) / two_s2).exp();
                [v, pow_weight(e as f32, params.exposure)]
            })
            .collect();
        Lut { pair }
    }

    /// The table as a fixed-size array for 8-bit codes (`None` for a 16-bit table).
    fn for_u8(&self) -> Option<&[[f32; 2]; 256]> {
        self.pair.as_slice().try_into().ok()
    }

    /// The table as a fixed-size array for 16-bit codes (`None` for an 8-bit table).
    fn for_u16(&self) -> Option<&[[f32; 2]; 65536]> {
        self.pair.as_slice().try_into().ok()
    }
}

/// `x^ω` with ω = 0 → 1 (also for x = 0) and ω = 1 → x exactly, as OpenCV's `pow`.
#[inline]
fn pow_weight(x: f32, w: f32) -> f32 {
    if w == 1.0 {
        x
    } else if w == 0.0 {
        1.0
    } else {
        x.powf(w)
    }
}

/// The unnormalised weight `W` of every pixel of `im`.
fn frame_weights(im: &CodeImage, lut: &Lut, params: &MertensParams) -> Vec<f32> {
    let (w, h) = (im.width(), im.height());
    let mut grey = vec![0f32; w * h];
    let mut out = vec![0f32; w * h];
    frame_pass(im, lut, params, &mut grey, &mut out, w, |_, wrow, _, o| {
        o.copy_from_slice(wrow)
    });
    out
}

/// Rows per rayon task at least.
const MIN_ROWS: usize = 8;

/// Where a frame pass hands its rows: `(y, weights, values, out_row)` with the row's weights
/// `W`, its values on the `[0, 1]` scale (`ch` per pixel, then `E`: `ch + 1` lanes) and row `y`
/// of the output.
trait RowSink: Fn(usize, &[f32], &[f32], &mut [f32]) + Sync {}
impl<F: Fn(usize, &[f32], &[f32], &mut [f32]) + Sync> RowSink for F {}

/// One pass over a frame: its grey image into `grey` (scratch, `w × h`), then per row (in
/// parallel) the weights `W = C^ωc · S^ωs · E + 1e-12` and the values, handed to `sink` with the
/// matching row (`out_row` values long) of `out`. Codes are looked up once per pass in the
/// (value, well-exposedness) table.
fn frame_pass(
    im: &CodeImage,
    lut: &Lut,
    params: &MertensParams,
    grey: &mut [f32],
    out: &mut [f32],
    out_row: usize,
    sink: impl RowSink,
) {
    match im.data() {
        CodeData::U8(d) => {
            let t = lut.for_u8().expect("8-bit table for 8-bit storage");
            frame_pass_of(d, |z| t[z as usize], im, params, grey, out, out_row, sink)
        }
        CodeData::U16(d) => {
            let t = lut.for_u16().expect("16-bit table for 16-bit storage");
            frame_pass_of(d, |z| t[z as usize], im, params, grey, out, out_row, sink)
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn frame_pass_of<T: Copy + Sync>(
    codes: &[T],
    look: impl Fn(T) -> [f32; 2] + Sync,
    im: &CodeImage,
    params: &MertensParams,
    grey: &mut [f32],
    out: &mut [f32],
    out_row: usize,
    sink: impl RowSink,
) {
    let (w, h, ch) = (im.width(), im.height(), im.channels());
    grey.par_chunks_mut(w)
        .zip(codes.par_chunks(w * ch))
        .with_min_len(MIN_ROWS)
        .for_each(|(g, c)| {
            if ch == 3 {
                let [ga, gb, gc] = params.grey;
                for (gv, z) in g.iter_mut().zip(c.chunks_exact(3)) {
                    *gv = ga * look(z[0])[0] + gb * look(z[1])[0] + gc * look(z[2])[0];
                }
            } else {
                for (gv, &z) in g.iter_mut().zip(c) {
                    *gv = look(z)[0];
                }
            }
        });
    let grey = &*grey;
    let cg = ch + 1;
    out.par_chunks_mut(out_row)
        .zip(codes.par_chunks(w * ch))
        .enumerate()
        .with_min_len(MIN_ROWS)
        .for_each_init(
            || (vec![0f32; w], vec![0f32; w * cg]),
            |(wrow, vals), (y, (o, c))| {
                // Gather (scalar: table look-ups) into the row's values with E in the last lane,
                // then the weights in loops over whole pixels (vectorised).
                if ch == 3 {
                    for (v, z) in vals.chunks_exact_mut(4).zip(c.chunks_exact(3)) {
                        let ([a, ea], [b, eb], [cc, ec]) = (look(z[0]), look(z[1]), look(z[2]));
                        v.copy_from_slice(&[a, b, cc, ea * eb * ec]);
                    }
                } else {
                    for (v, &z) in vals.chunks_exact_mut(2).zip(c) {
                        v.copy_from_slice(&look(z));
                    }
                }
                contrast_row(grey, w, h, y, params, wrow);
                // The floor keeps flat or fully clipped areas (all weights 0) an equal blend.
                if ch == 3 {
                    let ws = params.saturation;
                    let sat = |px: &[f32]| {
                        let (a, b, c) = (px[0], px[1], px[2]);
                        let mu = (a + b + c) / 3.0;
                        ((a - mu).powi(2) + (b - mu).powi(2) + (c - mu).powi(2)).sqrt()
                    };
                    // The exponent is tested outside the loops: inside, the compiler
                    // if-converts and calls powf for every value even at ω = 1.
                    if ws == 1.0 {
                        for (o, px) in wrow.iter_mut().zip(vals.chunks_exact(4)) {
                            *o = *o * sat(px) * px[3] + 1e-12;
                        }
                    } else {
                        for (o, px) in wrow.iter_mut().zip(vals.chunks_exact(4)) {
                            *o = *o * pow_weight(sat(px), ws) * px[3] + 1e-12;
                        }
                    }
                } else {
                    for (o, px) in wrow.iter_mut().zip(vals.chunks_exact(2)) {
                        *o = *o * px[1] + 1e-12;
                    }
                }
                sink(y, wrow, vals, o);
            },
        );
}

/// The contrast factor `|Laplacian(grey)|^ωc` of row `y` (3×3 kernel, reflect-101) into `out`.
fn contrast_row(
    grey: &[f32],
    w: usize,
    h: usize,
    y: usize,
    params: &MertensParams,
    out: &mut [f32],
) {
    let b = Border::Reflect101;
    let up = &grey[b.index(y as isize - 1, h).unwrap_or(y) * w..][..w];
    let down = &grey[b.index(y as isize + 1, h).unwrap_or(y) * w..][..w];
    let mid = &grey[y * w..(y + 1) * w];
    let lap = |x: usize, l: usize, r: usize| up[x] + down[x] + mid[l] + mid[r] - 4.0 * mid[x];
    // Reflect-101 columns: only the first and last need the rule.
    let last = w - 1;
    out[0] = lap(0, 1.min(last), 1.min(last)).abs();
    if last > 1 {
        // Equal-length zipped slices (no bounds checks), so the loop vectorises.
        let inner = 1..last;
        for ((((o, &u), &d), (&l, &r)), &m) in out[inner.clone()]
            .iter_mut()
            .zip(&up[inner.clone()])
            .zip(&down[inner.clone()])
            .zip(mid[..last - 1].iter().zip(&mid[2..]))
            .zip(&mid[inner])
        {
            *o = (u + d + l + r - 4.0 * m).abs();
        }
    }
    if last > 0 {
        out[last] = lap(last, last - 1, last - 1).abs();
    }
    if params.contrast != 1.0 {
        out.iter_mut()
            .for_each(|v| *v = pow_weight(*v, params.contrast));
    }
}

fn weight_sum(planes: &[&Vec<f32>]) -> Vec<f32> {
    let mut sum = vec![0f32; planes[0].len()];
    for p in planes {
        sum.par_iter_mut()
            .zip(p.par_iter())
            .for_each(|(s, v)| *s += v);
    }
    sum
}

/// Sizes of the pyramid levels 0..=levels.
fn level_sizes(w: usize, h: usize, levels: usize) -> Vec<(usize, usize)> {
    let mut s = vec![(w, h)];
    for _ in 0..levels {
        let (pw, ph) = *s.last().expect("non-empty");
        s.push((pw.div_ceil(2), ph.div_ceil(2)));
    }
    s
}

/// `acc += Ŵ · (G − U)` over one row, all three with `C` values per pixel whose last is the
/// weight: the weight lane of `acc` receives a meaningless value (never read), which keeps the
/// loop a plain `C`-lane one that vectorises.
#[inline(always)]
fn blend_row<const C: usize>(acc: &mut [f32], g: &[f32], u: &[f32]) {
    for ((a, gv), uv) in acc
        .chunks_exact_mut(C)
        .zip(g.chunks_exact(C))
        .zip(u.chunks_exact(C))
    {
        let wt = gv[C - 1];
        for c in 0..C {
            a[c] += wt * (gv[c] - uv[c]);
        }
    }
}

fn fuse(images: &[&CodeImage], params: &MertensParams, progress: Progress<'_>) -> Result<Radiance> {
    check(images)?;
    let first = images[0];
    let (w, h, ch) = (first.width(), first.height(), first.channels());
    let n = images.len() as u64;
    let levels = params.levels.unwrap_or_else(|| default_levels(w, h));
    let sizes = level_sizes(w, h, levels);
    let lut = Lut::new(first.bits(), params);
    let cg = ch + 1;

    // gp[l]: the frame's Gaussian pyramid with its colour channels and normalised weight
    // interleaved (cg = ch + 1 values per pixel), so one pyr_down per level serves both; the
    // buffers are reused for every frame (gp[0] also holds E while the weights are computed).
    // acc[l]: the blended Laplacian pyramid, in the same layout (the weight lane unused) so
    // every loop runs over whole pixels of cg lanes.
    let mut gp: Vec<Vec<f32>> = sizes.iter().map(|&(a, b)| vec![0f32; a * b * cg]).collect();
    let mut acc: Vec<Vec<f32>> = sizes.iter().map(|&(a, b)| vec![0f32; a * b * cg]).collect();
    let mut grey = vec![0f32; w * h];
    let mut sum = vec![0f32; w * h];
    for (k, im) in images.iter().enumerate() {
        frame_pass(im, &lut, params, &mut grey, &mut sum, w, |_, wrow, _, s| {
            s.iter_mut().zip(wrow).for_each(|(s, v)| *s += v)
        });
        progress(k as u64 + 1, 2 * n);
    }

    for (k, im) in images.iter().enumerate() {
        let sum = &sum;
        frame_pass(
            im,
            &lut,
            params,
            &mut grey,
            &mut gp[0],
            w * cg,
            |y, wrow, vals, o| {
                let s = &sum[y * w..(y + 1) * w];
                o.copy_from_slice(vals);
                for ((px, &wv), &sv) in o.chunks_exact_mut(cg).zip(wrow).zip(s) {
                    px[ch] = wv / sv;
                }
            },
        );
        for l in 0..levels {
            let (lw, lh) = sizes[l];
            let (lo, hi) = gp.split_at_mut(l + 1);
            pyr_down_into(&lo[l], lw, lh, cg, &mut hi[0]);
        }
        for l in 0..levels {
            let ((lw, lh), (nw, nh)) = (sizes[l], sizes[l + 1]);
            let g = &gp[l];
            // acc += Ŵ · (G_l − expand(G_{l+1})), the expansion consumed row by row.
            pyr_up_map(&gp[l + 1], nw, nh, cg, lw, lh, &mut acc[l], |y, up, a| {
                let grow = &g[y * lw * cg..(y + 1) * lw * cg];
                match cg {
                    4 => blend_row::<4>(a, grow, up),
                    _ => blend_row::<2>(a, grow, up),
                }
            });
        }
        acc[levels]
            .chunks_exact_mut(cg)
            .zip(gp[levels].chunks_exact(cg))
            .for_each(|(a, g)| {
                for c in 0..ch {
                    a[c] += g[ch] * g[c];
                }
            });
        progress(n + k as u64 + 1, 2 * n);
    }

    // Collapse, coarse to fine: acc[l−1] += expand(acc[l]).
    for l in (1..=levels).rev() {
        let ((lw, lh), (uw, uh)) = (sizes[l], sizes[l - 1]);
        let (lo, hi) = acc.split_at_mut(l);
        pyr_up_map(&hi[0], lw, lh, cg, uw, uh, &mut lo[l - 1], |_, up, a| {
            a.iter_mut().zip(up).for_each(|(a, u)| *a += u)
        });
    }
    let mut out = vec![0f32; w * h * ch];
    out.par_chunks_mut(w * ch)
        .zip(acc[0].par_chunks(w * cg))
        .with_min_len(MIN_ROWS)
        .for_each(|(o, a)| {
            for (op, ap) in o.chunks_exact_mut(ch).zip(a.chunks_exact(cg)) {
                op.copy_from_slice(&ap[..ch]);
            }
        });
    Ok(Radiance::from_vec(w, h, ch, out)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rgb(w: usize, h: usize, data: Vec<u8>) -> CodeImage {
        CodeImage::from_u8(w, h, 3, data).unwrap()
    }

    #[test]
    fn weight_of_one_pixel_by_hand() {
        // 3×1 RGB row; the centre pixel (255, 0, 0) between two (0, 0, 0) pixels.
        let im = rgb(3, 1, vec![0, 0, 0, 255, 0, 0, 0, 0, 0]);
        let p = MertensParams::default();
        let w = frame_weights(&im, &Lut::new(8, &p), &p);
        // grey: 0, 0.2126, 0; Laplacian at the centre (rows mirror onto themselves for h = 1):
        // 0.2126 + 0.2126 + 0 + 0 − 4·0.2126 = −2·0.2126.
        let c = 2.0 * 0.2126f64;
        // saturation: values 1, 0, 0, mean 1/3: sqrt(4/9 + 1/9 + 1/9) = sqrt(6)/3.
        let s = 6f64.sqrt() / 3.0;
        // well-exposedness: exp(−0.25/0.08) per channel, three channels.
        let e = (-3.0 * 0.25 / 0.08f64).exp();
        let want = c * s * e + 1e-12;
        assert!(
            ((w[1] as f64) - want).abs() < 1e-6 * want,
            "{} vs {want}",
            w[1]
        );
        // Left pixel: grey 0, neighbours 0.2126 (mirrored, reflect-101) both sides: C = 2·0.2126,
        // S = 0 (grey pixel), so only the floor remains.
        assert!((w[0] as f64 - 1e-12).abs() < 1e-18, "{}", w[0]);
    }

    #[test]
    fn exponents_zero_give_equal_weights() {
        let a = rgb(2, 2, vec![10, 200, 30, 0, 0, 0, 255, 255, 255, 90, 128, 77]);
        let b = rgb(2, 2, vec![128; 12]);
        let p = MertensParams {
            contrast: 0.0,
            saturation: 0.0,
            exposure: 0.0,
            ..Default::default()
        };
        let ws = mertens_weights(&[a, b], &p).unwrap();
        for v in ws.iter().flatten() {
            assert!((v - 0.5).abs() < 1e-6);
        }
    }

    #[test]
    fn exposure_only_weights_match_the_gaussian() {
        // Flat grey frames: with ω_c = ω_s = 0 only E remains, E ∝ exp(−3(v − 0.5)²/0.08).
        let grey = |z: u8| CodeImage::from_u8(1, 1, 1, vec![z]).unwrap();
        let p = MertensParams {
            contrast: 0.0,
            saturation: 0.0,
            ..Default::default()
        };
        let ws = mertens_weights(&[grey(128), grey(51)], &p).unwrap();
        let e = |v: f64| (-(v - 0.5).powi(2) / 0.08).exp();
        let (ea, eb) = (e(128.0 / 255.0), e(51.0 / 255.0));
        assert!((ws[0][0] as f64 - ea / (ea + eb)).abs() < 1e-6);
    }

    #[test]
    fn default_levels_are_floor_log2_of_the_short_side() {
        assert_eq!(default_levels(484, 714), 8);
        assert_eq!(default_levels(512, 768), 9);
        assert_eq!(default_levels(1, 5), 0);
        assert_eq!(
            level_sizes(484, 714, 8).last(),
            Some(&(2, 3)),
            "484/2^8 and 714/2^8 rounded up"
        );
    }

    #[test]
    fn single_frame_and_mismatches() {
        let a = rgb(5, 3, (0..45).map(|i| (i * 5) as u8).collect());
        let out = fuse_mertens_images(
            std::slice::from_ref(&a),
            &MertensParams::default(),
            &hdrkit_core::no_progress,
        )
        .unwrap();
        for (o, z) in out.data().iter().zip(0..45) {
            assert!((o - (z * 5) as f32 / 255.0).abs() < 1e-5);
        }
        let b = rgb(3, 5, vec![0; 45]);
        let e = fuse_mertens_images(
            &[a, b],
            &MertensParams::default(),
            &hdrkit_core::no_progress,
        )
        .unwrap_err();
        assert!(e.to_string().contains("image 1"), "{e}");
        let two = CodeImage::from_u8(1, 1, 2, vec![0, 0]).unwrap();
        assert!(mertens_weights(&[two], &MertensParams::default()).is_err());
    }
}
