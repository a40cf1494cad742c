//! Linear Stokes parameters, degree and angle of polarization, per pixel (seed Eq. 3–4).
//!
//! From the four polarizer intensities of an ideal polarizer (Malus,
//! `I(α) = ½(S0 + S1 cos 2α + S2 sin 2α)`):
//!
//! - `S0 = ½(I0 + I45 + I90 + I135)`, `S1 = I0 − I90`, `S2 = I45 − I135` (the least-squares
//!   solution for the four angles, as polanalyser's `calcStokes`);
//! - `DoP = √(S1² + S2²) / S0`, clamped to [0, 1] (noise and the up-to-one-pixel misregistration
//!   of the four samples push it above 1; those values are counted and flagged);
//! - `AoP = ½·atan2(S2, S1)` wrapped to [0, π), in radians.
//!
//! **AoP convention**: the angle is in the frame of the polarizer labels, 0 at the 0° polarizer
//! and increasing towards the 45° one, i.e. `AoP = θ` when the intensities follow
//! `I(α) = ½ I (1 + d cos(2θ − 2α))` (seed Eq. 1). polanalyser states the labels in array
//! coordinates (x right, y down), so a positive angle turns from +x towards +y — clockwise on the
//! displayed image. Angles differing by π are the same; average angles through S1/S2, not AoP.
//!
//! **Defined behaviour**: where `S0 ≤ dark_floor` (default 0: no light, or negative noise) DoP is
//! 0 and AoP is set to 0 and flagged [`FLAG_DARK`] (undefined). Where any of the four samples is at or
//! above the clip level the pixel is flagged [`FLAG_CLIPPED`]: DoP/AoP are computed but unreliable (a
//! clipped sample under-reports its intensity). [`FLAG_DOP_CLAMPED`] marks DoP values that were above
//! 1 before clamping. The consistency residual `I0 + I90 − I45 − I135` (≈ 0 for an ideal sensor,
//! both pairs sum to S0) is kept per pixel as a quality measure.

use crate::angles::{AngleCodes, AngleRadiance};
use crate::error::{PolarError, Result};
use crate::layout::MosaicLayout;
use hdrkit_core::{CodeData, CodeImage, Radiance};
use rayon::prelude::*;
use std::f32::consts::{FRAC_PI_2, PI};

/// Flag: `S0 ≤ dark_floor`; DoP is 0 and AoP undefined (stored as 0).
pub const FLAG_DARK: u8 = hdrkit_core::pixel_flags::DARK;
/// Flag: at least one of the four samples is clipped; DoP and AoP are unreliable.
pub const FLAG_CLIPPED: u8 = hdrkit_core::pixel_flags::CLIPPED;
/// Flag: DoP was above 1 before clamping (noise, misregistration or clipping).
pub const FLAG_DOP_CLAMPED: u8 = 4;

/// Options of [`stokes`] and [`stokes_codes`].
#[derive(Clone, Debug, PartialEq)]
pub struct StokesParams {
    /// `S0` at or below this is dark ([`FLAG_DARK`]), in the units of the input (codes, or what the
    /// lookup table gives). Default 0.
    pub dark_floor: f32,
    /// For [`stokes`] (linear input): a sample at or above this value is clipped ([`FLAG_CLIPPED`]).
    /// Default `None`: no clipping check.
    pub clip_level: Option<f32>,
    /// For [`stokes_codes`]: a code at or above this is clipped. Default `None`: the largest code,
    /// `2^bits − 1`.
    pub clip_code: Option<u16>,
    /// Colour input: compute one set of maps from the Rec. 709 luminance
    /// (0.2126 R + 0.7152 G + 0.0722 B) of each angle plane instead of one per channel; a pixel
    /// is clipped when any channel of any angle is. Default false (per channel).
    pub luminance: bool,
}

impl Default for StokesParams {
    fn default() -> Self {
        StokesParams {
            dark_floor: 0.0,
            clip_level: None,
            clip_code: None,
            luminance: false,
        }
    }
}

/// Per-pixel Stokes maps, interleaved like a [`Radiance`] (one value per pixel and channel).
#[derive(Clone, Debug, PartialEq)]
pub struct StokesMaps {
    /// `S0 = ½(I0 + I45 + I90 + I135)`, the total intensity.
    pub s0: Radiance,
    /// `S1 = I0 − I90`.
    pub s1: Radiance,
    /// `S2 = I45 − I135`.
    pub s2: Radiance,
    /// Degree of linear polarization in [0, 1] (0 where dark).
    pub dop: Radiance,
    /// Angle of linear polarization in radians, [0, π) (0 where dark; module docs: convention).
    pub aop: Radiance,
    /// Consistency residual `I0 + I90 − I45 − I135`.
    pub residual: Radiance,
    /// [`FLAG_DARK`] | [`FLAG_CLIPPED`] | [`FLAG_DOP_CLAMPED`] per value.
    pub flags: Vec<u8>,
}

/// Summary figures of a set of Stokes maps (what a CLI `--json` prints).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StokesReport {
    /// Width of the maps.
    pub width: usize,
    /// Height of the maps.
    pub height: usize,
    /// Channels of the maps.
    pub channels: usize,
    /// Values (pixels × channels).
    pub values: usize,
    /// Values flagged [`FLAG_DARK`].
    pub dark: usize,
    /// Values flagged [`FLAG_CLIPPED`].
    pub clipped: usize,
    /// Values whose DoP was above 1 before clamping.
    pub dop_clamped: usize,
    /// Values neither dark nor clipped.
    pub valid: usize,
    /// Mean DoP over valid values.
    pub mean_dop: f64,
    /// DoP-weighted circular mean AoP in radians over valid values, [0, π) (the angle of the
    /// summed S1, S2).
    pub mean_aop: f64,
    /// Mean S0 over valid values.
    pub mean_s0: f64,
    /// Mean |I0 + I90 − I45 − I135| over valid values.
    pub mean_abs_residual: f64,
    /// `mean_abs_residual / mean_s0` (0 when there is no valid value).
    pub relative_residual: f64,
}

impl StokesMaps {
    /// The AoP in degrees, [0, 180) (the library keeps radians).
    pub fn aop_degrees(&self) -> Radiance {
        self.aop.map(|v| v.to_degrees())
    }

    /// Empty (0×0) maps, to pass to [`stokes_mosaic_into`] the first time.
    pub fn empty() -> StokesMaps {
        let e = || Radiance::from_vec(0, 0, 1, Vec::new()).expect("empty image");
        StokesMaps {
            s0: e(),
            s1: e(),
            s2: e(),
            dop: e(),
            aop: e(),
            residual: e(),
            flags: Vec::new(),
        }
    }
    /// Gives every map `w × h × c`, keeping buffers whose size already fits.
    fn prepare(&mut self, w: usize, h: usize, c: usize) {
        for m in [
            &mut self.s0,
            &mut self.s1,
            &mut self.s2,
            &mut self.dop,
            &mut self.aop,
            &mut self.residual,
        ] {
            if m.width() != w || m.height() != h || m.channels() != c {
                *m = Radiance::new(w, h, c);
            }
        }
        self.flags.resize(w * h * c, 0);
    }
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.s0.width()
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.s0.height()
    }
    /// Channels (1, or 3 for per-channel colour maps).
    pub fn channels(&self) -> usize {
        self.s0.channels()
    }
    /// Whether value `i` (pixel × channels + channel) is neither dark nor clipped.
    #[inline]
    pub fn is_valid(&self, i: usize) -> bool {
        self.flags[i] & (FLAG_DARK | FLAG_CLIPPED) == 0
    }
    /// `Imax = ½(S0 + √(S1² + S2²))` and `Imin = ½(S0 − √(S1² + S2²))`: the largest and smallest
    /// intensity a rotating linear polarizer would pass.
    pub fn imax_imin(&self) -> (Radiance, Radiance) {
        let (w, h, c) = (self.width(), self.height(), self.channels());
        let n = w * h * c;
        let mut hi = vec![0f32; n];
        let mut lo = vec![0f32; n];
        let (s0, s1, s2) = (self.s0.data(), self.s1.data(), self.s2.data());
        hi.par_iter_mut()
            .zip(lo.par_iter_mut())
            .enumerate()
            .for_each(|(i, (a, b))| {
                let m = s1[i].hypot(s2[i]);
                *a = 0.5 * (s0[i] + m);
                *b = 0.5 * (s0[i] - m);
            });
        (
            Radiance::from_vec(w, h, c, hi).expect("same size"),
            Radiance::from_vec(w, h, c, lo).expect("same size"),
        )
    }
    /// The maps a picture shows: these, or the green (most sensitive) channel of per-channel
    /// colour maps.
    pub fn pictured(&self) -> Result<StokesMaps> {
        if self.channels() == 1 {
            Ok(self.clone())
        } else {
            self.select_channel(1)
        }
    }
    /// The maps of one channel (`c < channels()`), e.g. for a picture of colour maps.
    pub fn select_channel(&self, c: usize) -> Result<StokesMaps> {
        let ch = self.channels();
        if c >= ch {
            return Err(PolarError::Parameter(format!(
                "channel {c} of {ch}-channel Stokes maps"
            )));
        }
        let pick = |r: &Radiance| {
            let v: Vec<f32> = r.data().iter().skip(c).step_by(ch).copied().collect();
            Radiance::from_vec(r.width(), r.height(), 1, v).expect("one channel")
        };
        Ok(StokesMaps {
            s0: pick(&self.s0),
            s1: pick(&self.s1),
            s2: pick(&self.s2),
            dop: pick(&self.dop),
            aop: pick(&self.aop),
            residual: pick(&self.residual),
            flags: self.flags.iter().skip(c).step_by(ch).copied().collect(),
        })
    }
    /// Summary figures (counts, means over valid values).
    pub fn report(&self) -> StokesReport {
        let n = self.flags.len();
        let (s0, s1, s2) = (self.s0.data(), self.s1.data(), self.s2.data());
        let (dop, res) = (self.dop.data(), self.residual.data());
        // Per-row partial sums in f64, reduced in parallel.
        let row = (self.width() * self.channels()).max(1);
        let z = [0f64; 10];
        let t = (0..n.div_ceil(row))
            .into_par_iter()
            .map(|r| {
                let mut a = z;
                for i in r * row..((r + 1) * row).min(n) {
                    let f = self.flags[i];
                    a[0] += f64::from(f & FLAG_DARK != 0);
                    a[1] += f64::from(f & FLAG_CLIPPED != 0);
                    a[2] += f64::from(f & FLAG_DOP_CLAMPED != 0);
                    if f & (FLAG_DARK | FLAG_CLIPPED) == 0 {
                        a[3] += 1.0;
                        a[4] += f64::from(dop[i]);
                        a[5] += f64::from(s0[i]);
                        a[6] += f64::from(res[i].abs());
                        a[7] += f64::from(s1[i]);
                        a[8] += f64::from(s2[i]);
                    }
                }
                a
            })
            .reduce(|| z, |a, b| std::array::from_fn(|k| a[k] + b[k]));
        let valid = t[3];
        let mean = |s: f64| if valid > 0.0 { s / valid } else { 0.0 };
        let mean_s0 = mean(t[5]);
        let mean_abs_residual = mean(t[6]);
        let mut mean_aop = 0.5 * t[8].atan2(t[7]);
        if mean_aop < 0.0 {
            mean_aop += std::f64::consts::PI;
        }
        StokesReport {
            width: self.width(),
            height: self.height(),
            channels: self.channels(),
            values: n,
            dark: t[0] as usize,
            clipped: t[1] as usize,
            dop_clamped: t[2] as usize,
            valid: valid as usize,
            mean_dop: mean(t[4]),
            mean_aop,
            mean_s0,
            mean_abs_residual,
            relative_residual: if mean_s0 > 0.0 {
                mean_abs_residual / mean_s0
            } else {
                0.0
            },
        }
    }
}

/// `atan(t)` for `t` in [0, 1]: `t·P(t²)` with `P` of degree 7, coefficients fitted for this
/// crate (least squares reweighted towards the minimax); max error 1.1e-7 rad in f32.
#[inline(always)]
fn atan01(t: f32) -> f32 {
    const C: [f32; 8] = [
        0.999_999_34,
        -0.333_298_62,
        0.199_465_74,
        -0.139_086_74,
        0.096_423_14,
        -0.055_913_985,
        0.021_864_144,
        -0.004_054_904_4,
    ];
    let s = t * t;
    let mut p = C[7];
    for &c in C[..7].iter().rev() {
        p = p * s + c;
    }
    p * t
}

/// `atan2(y, x)` in [−π, π] without branches, so the row loop vectorises (libm's `atan2f` is
/// the bulk of the time otherwise); within 3.1e-7 rad of the exact angle (about one f32 ulp at
/// π, as `atan2f`); `(0, 0)` gives 0.
#[inline(always)]
pub(crate) fn fast_atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (mn, mx) = (ax.min(ay), ax.max(ay));
    let t = if mx > 0.0 { mn / mx } else { 0.0 };
    let mut r = atan01(t);
    r = if ay > ax { FRAC_PI_2 - r } else { r };
    r = if x < 0.0 { PI - r } else { r };
    if y < 0.0 {
        -r
    } else {
        r
    }
}

/// One row of output maps.
struct RowOut<'a> {
    s0: &'a mut [f32],
    s1: &'a mut [f32],
    s2: &'a mut [f32],
    dop: &'a mut [f32],
    aop: &'a mut [f32],
    res: &'a mut [f32],
    flags: &'a mut [u8],
}

/// One row of inputs: the four intensities and 1 where any of them is clipped. Scratch reused
/// per thread.
struct RowIn {
    v: [Vec<f32>; 4],
    clip: Vec<u8>,
}

/// S0..residual, DoP, AoP and flags for one row (module docs: the definitions).
#[inline(always)]
fn row_kernel(inp: &RowIn, floor: f32, o: RowOut) {
    let n = o.s0.len();
    let [i0, i1, i2, i3] = inp.v.each_ref().map(|v| &v[..n]);
    let clip = &inp.clip[..n];
    let (s0o, s1o, s2o) = (&mut o.s0[..n], &mut o.s1[..n], &mut o.s2[..n]);
    let (dopo, aopo, reso, flo) = (
        &mut o.dop[..n],
        &mut o.aop[..n],
        &mut o.res[..n],
        &mut o.flags[..n],
    );
    for k in 0..n {
        let (a, b, c, d) = (i0[k], i1[k], i2[k], i3[k]);
        let s0 = 0.5 * (a + b + c + d);
        let s1 = a - c;
        let s2 = b - d;
        // NaN S0 counts as dark.
        let dark = s0.is_nan() || s0 <= floor;
        let raw = (s1 * s1 + s2 * s2).sqrt() / s0;
        let clamped = !dark && raw > 1.0;
        let mut th = 0.5 * fast_atan2(s2, s1);
        th = if th < 0.0 { th + PI } else { th };
        // −tiny + π rounds to π in f32: keep [0, π).
        th = if th >= PI { 0.0 } else { th };
        s0o[k] = s0;
        s1o[k] = s1;
        s2o[k] = s2;
        reso[k] = a + c - b - d;
        dopo[k] = if dark { 0.0 } else { raw.min(1.0) };
        aopo[k] = if dark { 0.0 } else { th };
        flo[k] = (clip[k] * FLAG_CLIPPED)
            | (u8::from(dark) * FLAG_DARK)
            | (u8::from(clamped) * FLAG_DOP_CLAMPED);
    }
}

/// Runs [`row_kernel`] over rows in parallel; `fill(y, scratch)` puts row `y`'s four
/// intensities and clip marks (`w·c` values) into the scratch.
fn compute<F>(w: usize, h: usize, c: usize, floor: f32, fill: F) -> StokesMaps
where
    F: Fn(usize, &mut RowIn) + Sync,
{
    let mut maps = StokesMaps::empty();
    compute_into(w, h, c, floor, fill, &mut maps);
    maps
}

/// [`compute`] into `maps`, whose buffers are kept when their size fits.
fn compute_into<F>(w: usize, h: usize, c: usize, floor: f32, fill: F, maps: &mut StokesMaps)
where
    F: Fn(usize, &mut RowIn) + Sync,
{
    let n = w * h * c;
    let row = (w * c).max(1);
    maps.prepare(w, h, c);
    let StokesMaps {
        s0: a,
        s1: b,
        s2: cc,
        dop: d,
        aop: e,
        residual: f,
        flags,
    } = maps;
    a.data_mut()
        .par_chunks_mut(row)
        .zip(b.data_mut().par_chunks_mut(row))
        .zip(cc.data_mut().par_chunks_mut(row))
        .zip(d.data_mut().par_chunks_mut(row))
        .zip(e.data_mut().par_chunks_mut(row))
        .zip(f.data_mut().par_chunks_mut(row))
        .zip(flags[..n].par_chunks_mut(row))
        .enumerate()
        .for_each_init(
            || RowIn {
                v: std::array::from_fn(|_| vec![0f32; row]),
                clip: vec![0u8; row],
            },
            |buf, (y, ((((((s0, s1), s2), dop), aop), res), flags))| {
                fill(y, buf);
                let o = RowOut {
                    s0,
                    s1,
                    s2,
                    dop,
                    aop,
                    res,
                    flags,
                };
                row_kernel(buf, floor, o);
            },
        );
}

fn check_params(p: &StokesParams) -> Result<()> {
    if !p.dark_floor.is_finite() {
        return Err(PolarError::Parameter(format!(
            "the dark floor must be finite, not {}",
            p.dark_floor
        )));
    }
    if let Some(c) = p.clip_level {
        if c.is_nan() {
            return Err(PolarError::Parameter("the clip level is NaN".into()));
        }
    }
    Ok(())
}

/// Rec. 709 luminance weights.
use hdrkit_core::REC709 as LUMA;

/// Stokes maps of four linear angle planes (radiance, or codes of a linear camera), per channel
/// or, with `params.luminance`, on luminance (3-channel input). Parallel over rows.
pub fn stokes(planes: &AngleRadiance, params: &StokesParams) -> Result<StokesMaps> {
    check_params(params)?;
    let (w, h, ch) = (planes.width(), planes.height(), planes.channels());
    let p = planes.planes().each_ref().map(|r| r.data());
    let clip = params.clip_level.unwrap_or(f32::INFINITY);
    if params.luminance && ch != 3 && ch != 1 {
        return Err(PolarError::Parameter(format!(
            "luminance Stokes maps need 1 or 3 channels, not {ch}"
        )));
    }
    Ok(if params.luminance && ch == 3 {
        compute(w, h, 1, params.dark_floor, |y, buf| {
            buf.clip.fill(0);
            for (k, pl) in p.iter().enumerate() {
                let src = &pl[y * w * 3..][..w * 3];
                for ((v, cl), px) in buf.v[k]
                    .iter_mut()
                    .zip(&mut buf.clip)
                    .zip(src.chunks_exact(3))
                {
                    *cl |= u8::from(px[0] >= clip || px[1] >= clip || px[2] >= clip);
                    *v = LUMA[0] * px[0] + LUMA[1] * px[1] + LUMA[2] * px[2];
                }
            }
        })
    } else {
        let row = w * ch;
        compute(w, h, ch, params.dark_floor, |y, buf| {
            buf.clip.fill(0);
            for (k, pl) in p.iter().enumerate() {
                let src = &pl[y * row..][..row];
                buf.v[k].copy_from_slice(src);
                for (cl, &v) in buf.clip.iter_mut().zip(src) {
                    *cl |= u8::from(v >= clip);
                }
            }
        })
    })
}

/// Row `src` of codes through `table` into `out`, OR-ing `code ≥ clip` into `cl`.
#[inline(always)]
fn codes_row<T: Copy + Into<usize>>(
    src: &[T],
    table: &[f32],
    clip: usize,
    out: &mut [f32],
    cl: &mut [u8],
) {
    for ((o, c), &s) in out.iter_mut().zip(cl.iter_mut()).zip(src) {
        let s: usize = s.into();
        *o = table[s];
        *c |= u8::from(s >= clip);
    }
}

/// Stokes maps straight from four angle planes of codes (e.g. [`crate::split_superpixel`]'s
/// output): each code through `lut` (an inverse response indexed by code, at least `2^bits`
/// entries) or as its value when `None`; clipped where a code is at or above
/// `params.clip_code` (default `2^bits − 1`). The fast path for video: one pass, no
/// intermediate planes.
pub fn stokes_codes(
    planes: &AngleCodes,
    lut: Option<&[f32]>,
    params: &StokesParams,
) -> Result<StokesMaps> {
    check_params(params)?;
    let (w, h, ch, bits) = (
        planes.width(),
        planes.height(),
        planes.channels(),
        planes.bits(),
    );
    let levels = 1usize << bits;
    if let Some(t) = lut {
        if t.len() < levels {
            return Err(PolarError::Parameter(format!(
                "the lookup table has {} entries, {bits}-bit codes need {levels}",
                t.len()
            )));
        }
    }
    if params.luminance && ch != 3 && ch != 1 {
        return Err(PolarError::Parameter(format!(
            "luminance Stokes maps need 1 or 3 channels, not {ch}"
        )));
    }
    let clip = params.clip_code.map_or(levels - 1, usize::from);
    let table: Vec<f32> = (0..levels)
        .map(|c| lut.map_or(c as f32, |t| t[c]))
        .collect();
    let d = planes.planes().each_ref().map(|p| p.data());
    if params.luminance && ch == 3 {
        return Ok(compute(w, h, 1, params.dark_floor, |y, buf| {
            buf.clip.fill(0);
            for (k, pl) in d.iter().enumerate() {
                for x in 0..w {
                    let mut s = 0.0;
                    for (c, wt) in LUMA.iter().enumerate() {
                        let code = usize::from(pl.get((y * w + x) * 3 + c));
                        buf.clip[x] |= u8::from(code >= clip);
                        s += wt * table[code];
                    }
                    buf.v[k][x] = s;
                }
            }
        }));
    }
    let row = w * ch;
    Ok(compute(w, h, ch, params.dark_floor, |y, buf| {
        buf.clip.fill(0);
        for (k, pl) in d.iter().enumerate() {
            match pl {
                CodeData::U8(v) => codes_row(
                    &v[y * row..][..row],
                    &table,
                    clip,
                    &mut buf.v[k],
                    &mut buf.clip,
                ),
                CodeData::U16(v) => codes_row(
                    &v[y * row..][..row],
                    &table,
                    clip,
                    &mut buf.v[k],
                    &mut buf.clip,
                ),
            }
        }
    }))
}

/// Super-pixel Stokes maps straight from a one-channel sensor mosaic: the same maps as
/// [`crate::split_superpixel`] + [`stokes_codes`] (one unit per 2×2 cell, `layout` placing the
/// angles), without the split planes. Fails as the split does on a mosaic with more than one
/// channel or an odd size ([`PolarError::Mosaic`]), and as [`stokes_codes`] on a short `lut`.
pub fn stokes_mosaic(
    mosaic: &CodeImage,
    layout: &MosaicLayout,
    lut: Option<&[f32]>,
    params: &StokesParams,
) -> Result<StokesMaps> {
    let mut maps = StokesMaps::empty();
    stokes_mosaic_into(mosaic, layout, lut, params, &mut maps)?;
    Ok(maps)
}

/// [`stokes_mosaic`] into caller-owned maps (e.g. [`StokesMaps::empty`] or the previous
/// frame's), resized only when the size changes: a video loop reuses the same memory.
/// `params.luminance` has no effect (a mono mosaic has one channel).
pub fn stokes_mosaic_into(
    mosaic: &CodeImage,
    layout: &MosaicLayout,
    lut: Option<&[f32]>,
    params: &StokesParams,
    maps: &mut StokesMaps,
) -> Result<()> {
    check_params(params)?;
    let (mw, mh) = (mosaic.width(), mosaic.height());
    if mosaic.channels() != 1 || mw < 2 || mh < 2 || mw % 2 != 0 || mh % 2 != 0 {
        return Err(crate::split_superpixel(mosaic, layout)
            .err()
            .unwrap_or_else(|| PolarError::Mosaic("not a mono mosaic of 2x2 cells".into())));
    }
    let bits = mosaic.bits();
    let levels = 1usize << bits;
    if let Some(t) = lut {
        if t.len() < levels {
            return Err(PolarError::Parameter(format!(
                "the lookup table has {} entries, {bits}-bit codes need {levels}",
                t.len()
            )));
        }
    }
    let clip = params.clip_code.map_or(levels - 1, usize::from);
    let table: Vec<f32> = (0..levels)
        .map(|c| lut.map_or(c as f32, |t| t[c]))
        .collect();
    let (w, h) = (mw / 2, mh / 2);
    let offs = layout.offsets();
    match mosaic.data() {
        CodeData::U8(v) => compute_into(
            w,
            h,
            1,
            params.dark_floor,
            |y, buf| mosaic_row(v, mw, y, &offs, &table, clip, buf),
            maps,
        ),
        CodeData::U16(v) => compute_into(
            w,
            h,
            1,
            params.dark_floor,
            |y, buf| mosaic_row(v, mw, y, &offs, &table, clip, buf),
            maps,
        ),
    }
    Ok(())
}

/// Row `y` of units of a mosaic (`mw` samples a row) through `table` into the scratch.
#[inline(always)]
fn mosaic_row<T: Copy + Into<usize>>(
    v: &[T],
    mw: usize,
    y: usize,
    offs: &[(usize, usize); 4],
    table: &[f32],
    clip: usize,
    buf: &mut RowIn,
) {
    let rows = [&v[2 * y * mw..][..mw], &v[(2 * y + 1) * mw..][..mw]];
    buf.clip.fill(0);
    for (k, &(r, c)) in offs.iter().enumerate() {
        let src = &rows[r][c..];
        for ((o, cl), pair) in buf.v[k]
            .iter_mut()
            .zip(buf.clip.iter_mut())
            .zip(src.chunks(2))
        {
            let s: usize = pair[0].into();
            *o = table[s];
            *cl |= u8::from(s >= clip);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::CodeImage;

    fn planes1(v: [f32; 4]) -> AngleRadiance {
        AngleRadiance::new(v.map(|x| Radiance::from_vec(1, 1, 1, vec![x]).unwrap())).unwrap()
    }

    #[test]
    fn malus_gives_dop_and_aop() {
        let (i0, d) = (10.0f32, 0.6f32);
        for deg in [0.0f32, 20.0, 45.0, 89.0, 90.0, 135.0, 179.0, -30.0, 200.0] {
            let th = deg.to_radians();
            let i = [0.0f32, 45.0, 90.0, 135.0]
                .map(|a| 0.5 * i0 * (1.0 + d * (2.0 * th - 2.0 * a.to_radians()).cos()));
            let m = stokes(&planes1(i), &StokesParams::default()).unwrap();
            let want = th.rem_euclid(PI);
            let diff = (m.aop.data()[0] - want).rem_euclid(PI);
            assert!(diff.min(PI - diff) < 1e-5, "θ {deg}: {}", m.aop.data()[0]);
            assert!((m.dop.data()[0] - d).abs() < 1e-5);
            assert!((m.s0.data()[0] - i0).abs() < 1e-4);
            assert!(m.residual.data()[0].abs() < 1e-4);
            assert_eq!(m.flags[0], 0);
            assert!((0.0..PI).contains(&m.aop.data()[0]));
        }
    }

    #[test]
    fn fast_atan2_matches_libm() {
        let mut worst = 0f64;
        for i in 0..20000 {
            let a = i as f64 / 20000.0 * std::f64::consts::TAU;
            for r in [1e-3, 1.0, 300.0] {
                let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
                let want = f64::from(y).atan2(f64::from(x));
                let d = (f64::from(fast_atan2(y, x)) - want).abs();
                // ±π are the same angle.
                worst = worst.max(d.min((d - std::f64::consts::TAU).abs()));
            }
        }
        assert!(worst < 4e-7, "{worst}"); // measured 3.1e-7: ~1 f32 ulp at π
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
        assert_eq!(fast_atan2(0.0, -1.0), PI);
        assert_eq!(fast_atan2(1.0, 0.0), FRAC_PI_2);
    }

    #[test]
    fn dark_clipped_and_clamped() {
        let p = StokesParams {
            clip_level: Some(100.0),
            dark_floor: 0.5,
            ..Default::default()
        };
        let m = stokes(&planes1([0.2, 0.1, 0.0, 0.3]), &p).unwrap();
        assert_eq!(
            (m.flags[0], m.dop.data()[0], m.aop.data()[0]),
            (FLAG_DARK, 0.0, 0.0)
        );
        let m = stokes(&planes1([100.0, 50.0, 10.0, 50.0]), &p).unwrap();
        assert_eq!(m.flags[0], FLAG_CLIPPED);
        // I0 = 10, I90 = 0, I45 = I135 = 0: S0 = 5, S1 = 10 → DoP 2 before clamping.
        let m = stokes(&planes1([10.0, 0.0, 0.0, 0.0]), &p).unwrap();
        assert_eq!((m.flags[0], m.dop.data()[0]), (FLAG_DOP_CLAMPED, 1.0));
        assert_eq!(m.residual.data()[0], 10.0);
        let r = m.report();
        assert_eq!((r.values, r.dop_clamped, r.valid, r.dark), (1, 1, 1, 0));
        assert!(stokes(
            &planes1([1.0; 4]),
            &StokesParams {
                dark_floor: f32::NAN,
                ..p
            }
        )
        .is_err());
    }

    #[test]
    fn codes_path_equals_radiance_path() {
        let v: [Vec<u16>; 4] = std::array::from_fn(|k| {
            (0..24u16)
                .map(|i| (i * 37 + k as u16 * 101) % 1024)
                .collect()
        });
        let codes = AngleCodes::new(
            v.clone()
                .map(|x| CodeImage::new(4, 2, 3, 10, CodeData::U16(x)).unwrap()),
        )
        .unwrap();
        let rad = crate::codes_to_radiance(&codes, None).unwrap();
        for luminance in [false, true] {
            let p = StokesParams {
                luminance,
                clip_level: Some(1023.0),
                ..Default::default()
            };
            let a = stokes(&rad, &p).unwrap();
            let b = stokes_codes(&codes, None, &p).unwrap();
            assert_eq!(a, b);
            assert_eq!(a.channels(), if luminance { 1 } else { 3 });
        }
        let lut: Vec<f32> = (0..1024).map(|c| (c as f32 / 1023.0).powf(2.2)).collect();
        let a = stokes_codes(&codes, Some(&lut), &StokesParams::default()).unwrap();
        let r = crate::codes_to_radiance(&codes, Some(&lut)).unwrap();
        let b = stokes(&r, &StokesParams::default()).unwrap();
        assert_eq!(a.dop, b.dop);
        assert!(stokes_codes(&codes, Some(&lut[..10]), &StokesParams::default()).is_err());
    }

    #[test]
    fn channel_selection_and_imax() {
        let planes = AngleRadiance::new(
            [4.0f32, 3.0, 2.0, 1.0].map(|x| Radiance::from_vec(1, 1, 2, vec![x, 2.0 * x]).unwrap()),
        )
        .unwrap();
        let m = stokes(&planes, &StokesParams::default()).unwrap();
        let c1 = m.select_channel(1).unwrap();
        assert_eq!(c1.s0.data(), &[10.0]);
        assert_eq!(c1.s1.data(), &[4.0]);
        assert!(m.select_channel(2).is_err());
        let (hi, lo) = c1.imax_imin();
        // Imax + Imin = S0, Imax − Imin = |(S1, S2)| = |(4, 4)|.
        assert!((hi.data()[0] + lo.data()[0] - 10.0).abs() < 1e-6);
        assert!((hi.data()[0] - lo.data()[0] - 32f32.sqrt()).abs() < 1e-5);
    }

    #[test]
    fn mosaic_path_equals_split_then_codes() {
        let layout = MosaicLayout::default();
        let v: Vec<u16> = (0..12 * 8u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 20) as u16 % 4096)
            .collect();
        let m16 = CodeImage::new(12, 8, 1, 12, CodeData::U16(v)).unwrap();
        let v8: Vec<u8> = (0..12 * 8u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 24) as u8)
            .collect();
        let m8 = CodeImage::from_u8(12, 8, 1, v8).unwrap();
        let lut: Vec<f32> = (0..4096).map(|c| (c as f32 / 4095.0).powf(2.2)).collect();
        let mut reused = StokesMaps::empty();
        for (m, lut) in [(&m16, Some(&lut[..])), (&m8, None), (&m16, None)] {
            let sp = crate::split_superpixel(m, &layout).unwrap();
            for p in [
                StokesParams::default(),
                StokesParams {
                    clip_code: Some(200),
                    dark_floor: 3.0,
                    ..Default::default()
                },
            ] {
                let want = stokes_codes(&sp, lut, &p).unwrap();
                assert_eq!(stokes_mosaic(m, &layout, lut, &p).unwrap(), want);
                stokes_mosaic_into(m, &layout, lut, &p, &mut reused).unwrap();
                assert_eq!(reused, want);
            }
        }
        let odd = CodeImage::from_u8(3, 2, 1, vec![1; 6]).unwrap();
        assert!(matches!(
            stokes_mosaic(&odd, &layout, None, &StokesParams::default()),
            Err(PolarError::Mosaic(_))
        ));
        assert!(stokes_mosaic(&m16, &layout, Some(&lut[..10]), &StokesParams::default()).is_err());
    }
}
