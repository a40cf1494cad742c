//! Contrast-limited adaptive histogram equalisation (Zuiderveld 1994), computed exactly as
//! OpenCV's `createCLAHE(clipLimit, tileGridSize).apply()` (REFERENCE §5.5), plus two uses of it:
//! the lightness of an 8-bit colour picture ([`clahe_lightness_u8`]) and a tone mapper for
//! radiance maps ([`clahe_tonemap`]).
//!
//! The OpenCV algorithm, reproduced step by step:
//! 1. When the width or the height is not a multiple of the grid, the plane is padded right and
//!    bottom with `BORDER_REFLECT_101` by `tiles − size % tiles` in **both** directions (a full
//!    extra tile's worth in a direction that was divisible). Tiles are `padded / tiles` pixels.
//! 2. Per tile a histogram over all code values (256 bins for 8 bits, 65536 for 16 bits).
//! 3. Clip at `max(1, int(clip_limit · tile_area / bins))` counts (no clipping when
//!    `clip_limit <= 0`); the clipped excess is spread `excess / bins` to every bin and the
//!    remainder one count per bin at stride `max(bins / remainder, 1)` starting at bin 0.
//! 4. Tile LUT = `round(cumsum · (bins − 1) / tile_area)` in f32, rounded half to even
//!    (OpenCV's `saturate_cast`).
//! 5. Each pixel blends the LUTs of the four tiles whose centres surround it, with weights from
//!    `x / tile_w − 0.5` (tile indices clamped at the borders), in f32, rounded half to even.
//!
//! OpenCV vectorises step 5 for 8-bit input; its float evaluation order can differ from this
//! scalar one, so results agree within one code level (the parity test measures it).

use crate::{apply_luminance_saturated, Encoding};
use hdrkit_core::filter::Border;
use hdrkit_core::Radiance;
use rayon::prelude::*;

/// CLAHE parameters, with OpenCV's defaults (`createCLAHE()`: clip limit 40, 8 × 8 tiles).
#[derive(Clone, Debug, PartialEq)]
pub struct ClaheParams {
    /// Contrast limit, relative to a flat histogram: a bin holds at most
    /// `max(1, int(clip_limit · tile_area / bins))` counts. `<= 0` disables clipping (plain AHE).
    pub clip_limit: f64,
    /// Tile grid as (columns, rows), i.e. OpenCV's `tileGridSize = Size(width, height)`.
    pub tiles: (usize, usize),
}

impl Default for ClaheParams {
    fn default() -> Self {
        ClaheParams {
            clip_limit: 40.0,
            tiles: (8, 8),
        }
    }
}

/// Why a CLAHE call was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ClaheError {
    /// The buffer length does not match `width × height × channels`, or the image is empty.
    #[error("CLAHE needs a non-empty {width}x{height}x{channels} image ({expected} values), got {got} values")]
    Size {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// Channels per pixel.
        channels: usize,
        /// Expected number of values.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// A tile grid with zero columns or rows.
    #[error("CLAHE tile grid {0}x{1} must have at least one column and one row")]
    Tiles(usize, usize),
    /// A tile grid whose lookup tables exceed the resource limits.
    #[error("CLAHE tile grid {tiles_x}x{tiles_y} does not fit a {width}x{height} image: {why}")]
    TooManyTiles {
        /// Tile columns.
        tiles_x: usize,
        /// Tile rows.
        tiles_y: usize,
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
        /// Why.
        why: String,
    },
    /// A channel count the function does not handle.
    #[error("{0} channels: expected 1 (grey) or 3 (RGB)")]
    Channels(usize),
}

/// Applies CLAHE to a single-channel 8-bit plane (`w × h`, row-major), as OpenCV does.
pub fn clahe_u8(src: &[u8], w: usize, h: usize, p: &ClaheParams) -> Result<Vec<u8>, ClaheError> {
    clahe_plane(src, w, h, p)
}

/// Applies CLAHE to a single-channel 16-bit plane (65536-bin histograms), as OpenCV does.
pub fn clahe_u16(src: &[u16], w: usize, h: usize, p: &ClaheParams) -> Result<Vec<u16>, ClaheError> {
    clahe_plane(src, w, h, p)
}

/// A code type CLAHE works on.
trait Code: Copy + Default + Send + Sync {
    const BINS: usize;
    fn bin(self) -> usize;
    /// OpenCV's `saturate_cast<T>(float)`: round half to even, then clamp.
    fn saturate(v: f32) -> Self;
    fn to_f32(self) -> f32;
}

impl Code for u8 {
    const BINS: usize = 256;
    #[inline]
    fn bin(self) -> usize {
        self as usize
    }
    #[inline]
    fn saturate(v: f32) -> Self {
        v.round_ties_even().clamp(0.0, 255.0) as u8
    }
    #[inline]
    fn to_f32(self) -> f32 {
        self as f32
    }
}

impl Code for u16 {
    const BINS: usize = 65536;
    #[inline]
    fn bin(self) -> usize {
        self as usize
    }
    #[inline]
    fn saturate(v: f32) -> Self {
        v.round_ties_even().clamp(0.0, 65535.0) as u16
    }
    #[inline]
    fn to_f32(self) -> f32 {
        self as f32
    }
}

fn check_size(len: usize, w: usize, h: usize, c: usize) -> Result<(), ClaheError> {
    let expected = w * h * c;
    if w == 0 || h == 0 || len != expected {
        return Err(ClaheError::Size {
            width: w,
            height: h,
            channels: c,
            expected,
            got: len,
        });
    }
    Ok(())
}

/// The tile geometry OpenCV derives from the image size and grid.
struct Grid {
    tx: usize,
    ty: usize,
    tw: usize,
    th: usize,
}

impl Grid {
    fn new(w: usize, h: usize, (tx, ty): (usize, usize)) -> Self {
        let (pw, ph) = if w % tx == 0 && h % ty == 0 {
            (w, h)
        } else {
            // OpenCV pads both directions as soon as one is not divisible.
            (w + tx - w % tx, h + ty - h % ty)
        };
        Grid {
            tx,
            ty,
            tw: pw / tx,
            th: ph / ty,
        }
    }
}

fn clahe_plane<T: Code>(
    src: &[T],
    w: usize,
    h: usize,
    p: &ClaheParams,
) -> Result<Vec<T>, ClaheError> {
    check_size(src.len(), w, h, 1)?;
    if p.tiles.0 == 0 || p.tiles.1 == 0 {
        return Err(ClaheError::Tiles(p.tiles.0, p.tiles.1));
    }
    let too_many = |why: String| ClaheError::TooManyTiles {
        tiles_x: p.tiles.0,
        tiles_y: p.tiles.1,
        width: w,
        height: h,
        why,
    };
    // One histogram-equalisation table per tile (the padded image is never materialised).
    hdrkit_core::limits::check_image(p.tiles.0, p.tiles.1, T::BINS, 4, "the tile tables")
        .map_err(|e| too_many(e.to_string()))?;
    let g = Grid::new(w, h, p.tiles);
    let bins = T::BINS;
    let area = g.tw * g.th;
    let clip = if p.clip_limit > 0.0 {
        ((p.clip_limit * area as f64 / bins as f64) as u64).max(1)
    } else {
        0
    };
    let lut_scale = (bins - 1) as f32 / area as f32;
    // Padded coordinates → source coordinates (reflect-101), instead of a padded copy.
    let xs: Vec<usize> = (0..g.tx * g.tw)
        .map(|x| Border::Reflect101.index(x as isize, w).unwrap_or(0))
        .collect();
    let ys: Vec<usize> = (0..g.ty * g.th)
        .map(|y| Border::Reflect101.index(y as isize, h).unwrap_or(0))
        .collect();

    let mut luts = vec![T::default(); g.tx * g.ty * bins];
    luts.par_chunks_mut(bins).enumerate().for_each(|(k, lut)| {
        let (kx, ky) = (k % g.tx, k / g.tx);
        let mut hist = vec![0u64; bins];
        for &sy in &ys[ky * g.th..(ky + 1) * g.th] {
            let row = &src[sy * w..(sy + 1) * w];
            for &sx in &xs[kx * g.tw..(kx + 1) * g.tw] {
                hist[row[sx].bin()] += 1;
            }
        }
        if clip > 0 {
            let mut excess = 0u64;
            for v in hist.iter_mut() {
                if *v > clip {
                    excess += *v - clip;
                    *v = clip;
                }
            }
            let batch = excess / bins as u64;
            let mut residual = (excess % bins as u64) as usize;
            for v in hist.iter_mut() {
                *v += batch;
            }
            if let Some(stride) = bins.checked_div(residual) {
                let stride = stride.max(1);
                let mut i = 0;
                while i < bins && residual > 0 {
                    hist[i] += 1;
                    i += stride;
                    residual -= 1;
                }
            }
        }
        let mut sum = 0u64;
        for (l, &v) in lut.iter_mut().zip(&hist) {
            sum += v;
            *l = T::saturate(sum as f32 * lut_scale);
        }
    });

    // Per-column blend weights and LUT offsets (OpenCV's ind1/ind2/xa/xa1).
    let inv_tw = 1.0f32 / g.tw as f32;
    let cols: Vec<(usize, usize, f32, f32)> = (0..w)
        .map(|x| {
            let txf = x as f32 * inv_tw - 0.5;
            let t1 = txf.floor();
            let xa = txf - t1;
            let t1 = t1 as isize;
            let c1 = t1.max(0) as usize;
            let c2 = ((t1 + 1) as usize).min(g.tx - 1);
            (c1 * bins, c2 * bins, xa, 1.0 - xa)
        })
        .collect();
    let inv_th = 1.0f32 / g.th as f32;
    let mut out = vec![T::default(); w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, orow)| {
        let tyf = y as f32 * inv_th - 0.5;
        let t1 = tyf.floor();
        let ya = tyf - t1;
        let ya1 = 1.0 - ya;
        let t1 = t1 as isize;
        let r1 = t1.max(0) as usize;
        let r2 = ((t1 + 1) as usize).min(g.ty - 1);
        let plane1 = &luts[r1 * g.tx * bins..(r1 + 1) * g.tx * bins];
        let plane2 = &luts[r2 * g.tx * bins..(r2 + 1) * g.tx * bins];
        let srow = &src[y * w..(y + 1) * w];
        for ((o, &s), &(i1, i2, xa, xa1)) in orow.iter_mut().zip(srow).zip(&cols) {
            let v = s.bin();
            let res = (plane1[i1 + v].to_f32() * xa1 + plane1[i2 + v].to_f32() * xa) * ya1
                + (plane2[i1 + v].to_f32() * xa1 + plane2[i2 + v].to_f32() * xa) * ya;
            *o = T::saturate(res);
        }
    });
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Colour pictures: CLAHE on CIE L*.

/// `(6/29)^3`, the CIE L* linear-segment threshold on Y.
const LAB_EPS: f32 = 216.0 / 24389.0;
/// `(29/3)^3`, the slope of L* below the threshold.
const LAB_KAPPA: f32 = 24389.0 / 27.0;

/// CIE L* (0..100) of relative luminance `y` (white = 1).
#[inline]
fn lstar(y: f32) -> f32 {
    if y > LAB_EPS {
        116.0 * y.cbrt() - 16.0
    } else {
        LAB_KAPPA * y
    }
}

/// Relative luminance of CIE L* (inverse of [`lstar`]).
#[inline]
fn lstar_inv(l: f32) -> f32 {
    if l > 8.0 {
        ((l + 16.0) / 116.0).powi(3)
    } else {
        l / LAB_KAPPA
    }
}

fn srgb_decode(x: f32) -> f32 {
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// The CIE L* plane of an 8-bit sRGB picture (3 interleaved channels) as OpenCV stores 8-bit Lab:
/// `round(L* · 255/100)`, with `L*` from the Rec. 709 / sRGB luminance of the decoded linear
/// values (D65 white). This is the plane [`clahe_lightness_u8`] equalises.
pub fn lightness_u8(src: &[u8], w: usize, h: usize) -> Result<Vec<u8>, ClaheError> {
    check_size(src.len(), w, h, 3)?;
    let decode = srgb_table();
    Ok(src
        .par_chunks(3)
        .map(|px| {
            (lstar(rgb_luminance(&decode, px)) * 2.55)
                .round()
                .clamp(0.0, 255.0) as u8
        })
        .collect())
}

fn srgb_table() -> Vec<f32> {
    (0..256).map(|i| srgb_decode(i as f32 / 255.0)).collect()
}

#[inline]
fn rgb_luminance(decode: &[f32], px: &[u8]) -> f32 {
    let [r, g, b] = hdrkit_core::REC709;
    r * decode[px[0] as usize] + g * decode[px[1] as usize] + b * decode[px[2] as usize]
}

/// CLAHE on the lightness of an 8-bit picture (1 or 3 interleaved channels, sRGB-encoded).
///
/// Grey input is [`clahe_u8`] itself. For RGB the plane equalised is [`lightness_u8`] (the `L`
/// plane OpenCV users equalise with `cvtColor(RGB2Lab)` → CLAHE → `Lab2RGB`). The new lightness
/// is re-applied by scaling the pixel's *linear* RGB by `Y_new / Y` (chromaticity kept; OpenCV's
/// recipe keeps a*, b* instead, which changes saturation as the lightness moves) and re-encoding
/// to sRGB. Channels that would exceed white are clipped, so bright saturated colours land
/// slightly darker than the target L*. A black pixel whose lightness is raised becomes grey.
pub fn clahe_lightness_u8(
    src: &[u8],
    w: usize,
    h: usize,
    channels: usize,
    p: &ClaheParams,
) -> Result<Vec<u8>, ClaheError> {
    match channels {
        1 => return clahe_u8(src, w, h, p),
        3 => {}
        c => return Err(ClaheError::Channels(c)),
    }
    let l_codes = lightness_u8(src, w, h)?;
    let decode = srgb_table();
    let eq = clahe_u8(&l_codes, w, h, p)?;
    let y_of_code: Vec<f32> = (0..256).map(|i| lstar_inv(i as f32 / 2.55)).collect();
    // 4096-step sRGB encoding table over [0, 1], as `encode_u8` does.
    const N: usize = 4096;
    let encode: Vec<u8> = (0..=N)
        .map(|i| (Encoding::Srgb.apply(i as f32 / N as f32) * 255.0).round() as u8)
        .collect();
    let enc = |v: f32| encode[(v.clamp(0.0, 1.0) * N as f32).round() as usize];
    let mut out = vec![0u8; src.len()];
    out.par_chunks_mut(3)
        .zip(src.par_chunks(3))
        .zip(eq.par_iter())
        .for_each(|((o, px), &e)| {
            let y_new = y_of_code[e as usize];
            let y = rgb_luminance(&decode, px);
            if y > 0.0 {
                let k = y_new / y;
                for (oc, &c) in o.iter_mut().zip(px) {
                    *oc = enc(decode[c as usize] * k);
                }
            } else {
                o.fill(enc(y_new));
            }
        });
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Radiance maps.

/// Code depth of the log-luminance plane [`clahe_tonemap`] equalises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClaheDepth {
    /// 256 levels (OpenCV's 8-bit CLAHE).
    Bits8,
    /// 65536 levels (OpenCV's 16-bit CLAHE): no visible quantisation of the log range.
    Bits16,
}

/// How [`clahe_tonemap`] encodes the radiance map before CLAHE and reads the result back.
#[derive(Clone, Debug, PartialEq)]
pub struct ClaheTonemapParams {
    /// Code depth of the equalised plane. Default 16 bits. Note OpenCV's clip count is
    /// `max(1, int(clip · area / 65536))` at 16 bits: coarser steps of the limit for small tiles.
    pub depth: ClaheDepth,
    /// Percentiles (0..100) of the positive luminances that become code 0 and the top code of the
    /// log encoding; values outside are clipped. Default (0.01, 99.99): robust to a few hot or dead
    /// pixels while keeping nearly all of the range.
    pub range_pct: (f64, f64),
    /// The display encoding the caller will apply to the returned display-linear values (e.g.
    /// with [`crate::encode_u8`]). The equalised codes are read as values *in that encoding* and
    /// decoded, so encoding the output again gives back the equalised histogram. Default sRGB.
    pub display: Encoding,
    /// Colour saturation `s` of the re-application `C = (C_in/L_in)^s · L_out`. Default 1.
    pub saturation: f32,
}

impl Default for ClaheTonemapParams {
    fn default() -> Self {
        ClaheTonemapParams {
            depth: ClaheDepth::Bits16,
            range_pct: (0.01, 99.99),
            display: Encoding::Srgb,
            saturation: 1.0,
        }
    }
}

/// Figures of one [`clahe_tonemap`] call.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ClaheTonemapReport {
    /// Luminance mapped to code 0 (the low percentile).
    pub black: f64,
    /// Luminance mapped to the top code (the high percentile).
    pub white: f64,
    /// `log2(white / black)`: the range the codes span.
    pub stops: f64,
    /// Number of code levels used (256 or 65536).
    pub levels: usize,
}

fn decode_display(enc: Encoding, x: f32) -> f32 {
    match enc {
        Encoding::Srgb => srgb_decode(x),
        Encoding::Gamma(g) => x.powf(g),
        Encoding::Linear => x,
    }
}

/// Tone maps a radiance map with CLAHE on its log-luminance.
///
/// 1. Luminance `L` (Rec. 709); non-finite or negative values count as 0.
/// 2. `code = round((ln clamp(L, black, white) − ln black) / (ln white − ln black) · (levels − 1))`
///    with black/white the [`ClaheTonemapParams::range_pct`] percentiles of the positive
///    luminances (`L = 0` gives code 0). The log encoding makes equal ratios equal code steps,
///    so the histogram the tiles equalise is one of stops, not of linear radiance.
/// 3. CLAHE ([`clahe_u8`] or [`clahe_u16`]) with `p`.
/// 4. The equalised code divided by the top code is taken as the display-*encoded* luminance,
///    decoded through [`ClaheTonemapParams::display`] to a display-linear `L_out`, and colour is
///    re-applied with `C = (C_in/L_in)^s · L_out`.
///
/// The result is display-linear like the crate's other operators: write it with the same
/// encoding as `display` (sRGB by default). A map with no positive luminance comes back black.
pub fn clahe_tonemap(
    img: &Radiance,
    p: &ClaheParams,
    t: &ClaheTonemapParams,
) -> Result<(Radiance, ClaheTonemapReport), ClaheError> {
    let (w, h) = (img.width(), img.height());
    check_size(img.pixel_count(), w, h, 1)?;
    let lum: Vec<f32> = img
        .luminance()
        .into_iter()
        .map(|l| if l.is_finite() { l.max(0.0) } else { 0.0 })
        .collect();
    let levels = match t.depth {
        ClaheDepth::Bits8 => 256usize,
        ClaheDepth::Bits16 => 65536,
    };
    let Some((black, white, _)) =
        hdrkit_core::stats::dynamic_range(&lum, t.range_pct.0, t.range_pct.1)
    else {
        let zeros = vec![0.0; lum.len()];
        let report = ClaheTonemapReport {
            black: 0.0,
            white: 0.0,
            stops: 0.0,
            levels,
        };
        return Ok((apply_luminance_saturated(img, &lum, &zeros, 1.0), report));
    };
    let (lb, lw) = (black.ln(), white.ln());
    let span = (lw - lb).max(f64::MIN_POSITIVE);
    let top = (levels - 1) as f64;
    let code = |l: f32| -> f64 {
        if l <= 0.0 {
            0.0
        } else {
            (((l as f64).ln() - lb) / span).clamp(0.0, 1.0) * top
        }
    };
    let l_out: Vec<f32> = match t.depth {
        ClaheDepth::Bits8 => {
            let codes: Vec<u8> = lum.par_iter().map(|&l| code(l).round() as u8).collect();
            let eq = clahe_u8(&codes, w, h, p)?;
            let table: Vec<f32> = (0..levels)
                .map(|i| decode_display(t.display, i as f32 / top as f32))
                .collect();
            eq.par_iter().map(|&c| table[c as usize]).collect()
        }
        ClaheDepth::Bits16 => {
            let codes: Vec<u16> = lum.par_iter().map(|&l| code(l).round() as u16).collect();
            let eq = clahe_u16(&codes, w, h, p)?;
            let table: Vec<f32> = (0..levels)
                .map(|i| decode_display(t.display, i as f32 / top as f32))
                .collect();
            eq.par_iter().map(|&c| table[c as usize]).collect()
        }
    };
    let report = ClaheTonemapReport {
        black,
        white,
        stops: (white / black).log2(),
        levels,
    };
    Ok((
        apply_luminance_saturated(img, &lum, &l_out, t.saturation),
        report,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_image_gets_one_hand_computed_level() {
        // 64×64 at 100, 8×8 tiles of 8×8 = 64 pixels. Clip = max(1, int(40·64/256)) = 10: bin 100
        // keeps 10, excess 54 < 256 bins, so no batch and a remainder of 54 at stride
        // 256/54 = 4: bins 0, 4, …, 212 get +1 (bin 100 among them). cumsum(100) = 25 + 11 = 36;
        // LUT = round(36 · 255/64) = round(143.44) = 143 in every tile.
        let src = vec![100u8; 64 * 64];
        let out = clahe_u8(&src, 64, 64, &ClaheParams::default()).unwrap();
        assert!(out.iter().all(|&v| v == 143), "{:?}", &out[..8]);
    }

    #[test]
    fn single_tile_without_clipping_is_global_equalisation_rounded_half_to_even() {
        // 3×2, one tile, six distinct codes: LUT(k-th) = k · 255/6 = 42.5 k.
        // 42.5 → 42 and 212.5 → 212 (half to even, like OpenCV); 127.5 → 128.
        let src = [0u8, 10, 20, 30, 40, 50];
        let p = ClaheParams {
            clip_limit: 0.0,
            tiles: (1, 1),
        };
        let out = clahe_u8(&src, 3, 2, &p).unwrap();
        assert_eq!(out, vec![42, 85, 128, 170, 212, 255]);
    }

    #[test]
    fn two_tiles_blend_between_tile_centres() {
        // 4×1, tiles (2, 1) of 2 px: tile 0 = {10, 20}, tile 1 = {30, 40}; LUT step 127.5.
        // x=0: before the first centre → LUT0(10) = 128; x=1: at centre 0 → LUT0(20) = 255;
        // x=2: halfway → (LUT0(30) = 255 + LUT1(30) = 128)/2 = 191.5 → 192; x=3 → LUT1(40) = 255.
        let p = ClaheParams {
            clip_limit: 0.0,
            tiles: (2, 1),
        };
        let out = clahe_u8(&[10, 20, 30, 40], 4, 1, &p).unwrap();
        assert_eq!(out, vec![128, 255, 192, 255]);
    }

    #[test]
    fn sixteen_bit_constant_and_errors() {
        // 16×16 at 1000, 1 tile: clip = max(1, int(40·256/65536)) = 1; excess 255 spread at stride
        // 65536/255 = 257 over bins 0, 257, …; cumsum(1000) = 4 (bins 0, 257, 514, 771) + 1 = 5;
        // LUT = round(5 · 65535/256) = round(1279.98) = 1280.
        let p = ClaheParams {
            clip_limit: 40.0,
            tiles: (1, 1),
        };
        let out = clahe_u16(&vec![1000u16; 256], 16, 16, &p).unwrap();
        assert!(out.iter().all(|&v| v == 1280), "{}", out[0]);
        assert!(matches!(
            clahe_u8(&[0; 5], 2, 2, &p),
            Err(ClaheError::Size { .. })
        ));
        let bad = ClaheParams { tiles: (0, 3), ..p };
        assert_eq!(clahe_u8(&[0; 4], 2, 2, &bad), Err(ClaheError::Tiles(0, 3)));
        let fine = ClaheParams {
            tiles: (100_000, 100_000),
            ..ClaheParams::default()
        };
        assert!(matches!(
            clahe_u8(&[0; 4], 2, 2, &fine),
            Err(ClaheError::TooManyTiles { .. })
        ));
    }

    #[test]
    fn padding_is_reflect_101_for_sizes_not_divisible() {
        // 3×1 with 2 column tiles: padded to 4 (tiles × 1 row: also +1 row, reflect-101 of 1 row
        // repeats it). Column 3 mirrors column 1, so tile 1 = {c2, c1} = {30, 20}.
        let p = ClaheParams {
            clip_limit: 0.0,
            tiles: (2, 1),
        };
        let g = Grid::new(3, 1, p.tiles);
        assert_eq!((g.tw, g.th), (2, 2));
        // Tile area 4 (2×2, the padded row repeats): LUT step 63.75.
        // Tile 0 = {10, 20, 10, 20}: LUT0(10) = 2·63.75 = 127.5 → 128, LUT0(20) = 255, LUT0(30) = 255.
        // Tile 1 = {30, 20, 30, 20}: LUT1(20) = 128, LUT1(30) = 255.
        // x=0 → LUT0(10) = 128; x=1 → LUT0(20) = 255; x=2: (LUT0(30) + LUT1(30))/2 = 255.
        let out = clahe_u8(&[10, 20, 30], 3, 1, &p).unwrap();
        assert_eq!(out, vec![128, 255, 255]);
    }

    #[test]
    fn lightness_round_trip_keeps_grey_and_chromaticity() {
        assert!((lstar(1.0) - 100.0).abs() < 1e-4);
        assert!((lstar_inv(lstar(0.18)) - 0.18).abs() < 1e-6);
        assert!((lstar_inv(lstar(0.001)) - 0.001).abs() < 1e-8);
        // Without clipping and one tile, equalisation of one colour is a single new lightness;
        // its channels keep their linear ratios.
        let src = [200u8, 100, 50].repeat(4);
        let p = ClaheParams {
            clip_limit: 0.0,
            tiles: (1, 1),
        };
        let out = clahe_lightness_u8(&src, 2, 2, 3, &p).unwrap();
        // L code becomes 255 (the whole tile at one value) → Y 1 → clipped at white for R.
        assert!(out.chunks(3).all(|px| px == &out[..3]));
        assert_eq!(out[0], 255);
        assert!(out[1] > 100 && out[2] > 50);
        assert_eq!(
            clahe_lightness_u8(&src[..8], 2, 2, 2, &p),
            Err(ClaheError::Channels(2))
        );
    }

    #[test]
    fn tonemap_of_a_two_level_map() {
        // Left half 0.01, right half 100 (13.3 stops): log codes 0 and 65535. Single tile,
        // no clipping: LUT(0) = half the pixels → 32767.5 → 32768; LUT(65535) = 65535.
        let (w, h) = (4, 2);
        let data: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 2 { 0.01 } else { 100.0 })
            .collect();
        let img = Radiance::from_vec(w, h, 1, data).unwrap();
        let p = ClaheParams {
            clip_limit: 0.0,
            tiles: (1, 1),
        };
        let t = ClaheTonemapParams {
            range_pct: (0.0, 100.0),
            display: Encoding::Linear,
            ..Default::default()
        };
        let (out, rep) = clahe_tonemap(&img, &p, &t).unwrap();
        assert!((rep.stops - (1e4f64).log2()).abs() < 1e-4);
        assert!((out.data()[0] - 32768.0 / 65535.0).abs() < 1e-6);
        assert!((out.data()[3] - 1.0).abs() < 1e-6);
        let black = Radiance::from_vec(2, 1, 1, vec![0.0, 0.0]).unwrap();
        let (out, _) = clahe_tonemap(&black, &p, &t).unwrap();
        assert_eq!(out.data(), &[0.0, 0.0]);
    }
}
