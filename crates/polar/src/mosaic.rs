//! From a sensor mosaic to the four angle planes: super-pixel split, bilinear demosaicing, colour
//! polarization sensors (a Bayer CFA over the polarizer cells) and four per-angle files as a set.
//!
//! Values: codes stay codes ([`AngleCodes`]) when nothing is interpolated; interpolated planes are
//! `f32` code values (not normalised; 8-bit data stays in 0..=255) in an [`AngleRadiance`]. Apply
//! the inverse camera response before computing Stokes maps when the response is not linear
//! ([`codes_to_radiance`] takes a lookup table).
//!
//! **Borders** of every bilinear interpolation here: the mosaic is mirrored without repeating
//! the edge sample (`Reflect101`, OpenCV's `BORDER_REFLECT_101`). Mirroring keeps each sample on
//! its own sub-lattice (a row index `-1` maps to `1`, of the same parity), so an edge pixel gets
//! the mean of the same-angle (same-colour) neighbours that exist. OpenCV's Bayer code instead
//! copies the second row/column onto the first and the last-but-one onto the last, so its outer
//! one-pixel frame is shifted by one pixel; inside it the two agree (to OpenCV's integer rounding).

use crate::angles::{AngleCodes, AngleRadiance};
use crate::error::{PolarError, Result};
use crate::layout::MosaicLayout;
use hdrkit_core::{CodeData, CodeImage, Radiance, Response};
use rayon::prelude::*;
use std::fmt;
use std::str::FromStr;

/// A read-only view of one-channel mosaic samples, for the generic kernels.
trait Sample: Copy + Send + Sync {
    fn f(self) -> f32;
}
impl Sample for u8 {
    #[inline(always)]
    fn f(self) -> f32 {
        f32::from(self)
    }
}
impl Sample for u16 {
    #[inline(always)]
    fn f(self) -> f32 {
        f32::from(self)
    }
}
impl Sample for f32 {
    #[inline(always)]
    fn f(self) -> f32 {
        self
    }
}

fn need_mono(w: usize, h: usize, c: usize, what: &str) -> Result<()> {
    if c != 1 {
        return Err(PolarError::Mosaic(format!(
            "{what}: a sensor mosaic has one channel, this image has {c}"
        )));
    }
    if w < 2 || h < 2 {
        return Err(PolarError::Mosaic(format!(
            "{what}: a {w}x{h} mosaic holds no complete 2x2 cell"
        )));
    }
    Ok(())
}

fn need_even(w: usize, h: usize, what: &str) -> Result<()> {
    if w % 2 != 0 || h % 2 != 0 {
        return Err(PolarError::Mosaic(format!(
            "{what}: the mosaic is {w}x{h}; width and height must be even (whole 2x2 cells) — \
             crop the last {} first (crop_to_even)",
            match (w % 2, h % 2) {
                (1, 1) => "column and row",
                (1, _) => "column",
                _ => "row",
            }
        )));
    }
    Ok(())
}

/// The mosaic without its last column and/or row when the width and/or height is odd (the
/// incomplete 2×2 cells), so that [`split_superpixel`] accepts it; an even-sized mosaic is
/// returned unchanged.
pub fn crop_to_even(mosaic: &CodeImage) -> CodeImage {
    let (w, h, c) = (mosaic.width(), mosaic.height(), mosaic.channels());
    let (ew, eh) = (w & !1, h & !1);
    if (ew, eh) == (w, h) {
        return mosaic.clone();
    }
    fn crop<T: Copy>(v: &[T], w: usize, c: usize, ew: usize, eh: usize) -> Vec<T> {
        v.chunks(w * c)
            .take(eh)
            .flat_map(|r| r[..ew * c].iter().copied())
            .collect()
    }
    let data = match mosaic.data() {
        CodeData::U8(v) => CodeData::U8(crop(v, w, c, ew, eh)),
        CodeData::U16(v) => CodeData::U16(crop(v, w, c, ew, eh)),
    };
    CodeImage::new(ew, eh, c, mosaic.bits(), data).expect("a crop keeps sizes and codes valid")
}

fn split_slice<T: Copy + Send + Sync + Default>(
    src: &[T],
    w: usize,
    h: usize,
    layout: &MosaicLayout,
) -> [Vec<T>; 4] {
    let (pw, ph) = (w / 2, h / 2);
    let mut out: [Vec<T>; 4] = std::array::from_fn(|_| vec![T::default(); pw * ph]);
    let offs = layout.offsets();
    // One pass over each cell row pair fills the four plane rows.
    let [o0, o1, o2, o3] = &mut out;
    o0.par_chunks_mut(pw)
        .zip(o1.par_chunks_mut(pw))
        .zip(o2.par_chunks_mut(pw).zip(o3.par_chunks_mut(pw)))
        .enumerate()
        .for_each(|(cy, ((a, b), (c, d)))| {
            let rows = [&src[2 * cy * w..][..w], &src[(2 * cy + 1) * w..][..w]];
            for (plane, dst) in [a, b, c, d].into_iter().enumerate() {
                let (r, cx0) = offs[plane];
                let row = rows[r];
                for (x, v) in dst.iter_mut().enumerate() {
                    *v = row[2 * x + cx0];
                }
            }
        });
    out
}

/// Super-pixel split: one sample per angle from every 2×2 cell (no interpolation), giving four
/// `W/2 × H/2` planes at the mosaic's depth. Plane pixel `(x, y)` is cell `(x, y)`, i.e. mosaic
/// pixels `2x..2x+1, 2y..2y+1`; the four samples of a cell are up to one pixel apart, which shows
/// as false DoP/AoP at edges.
///
/// Fails for a mosaic with more than one channel or an odd width or height (see
/// [`crop_to_even`]). For a colour polarization sensor each plane is still a Bayer mosaic
/// (see [`split_colour_superpixel`]).
pub fn split_superpixel(mosaic: &CodeImage, layout: &MosaicLayout) -> Result<AngleCodes> {
    let (w, h) = (mosaic.width(), mosaic.height());
    need_mono(w, h, mosaic.channels(), "super-pixel split")?;
    need_even(w, h, "super-pixel split")?;
    let (pw, ph, bits) = (w / 2, h / 2, mosaic.bits());
    let planes: [CodeImage; 4] = match mosaic.data() {
        CodeData::U8(v) => split_slice(v, w, h, layout)
            .map(|p| CodeImage::new(pw, ph, 1, bits, CodeData::U8(p)).expect("valid split")),
        CodeData::U16(v) => split_slice(v, w, h, layout)
            .map(|p| CodeImage::new(pw, ph, 1, bits, CodeData::U16(p)).expect("valid split")),
    };
    AngleCodes::new(planes)
}

/// [`split_superpixel`] for a mosaic of linear `f32` values (e.g. codes already through the
/// inverse response).
pub fn split_superpixel_radiance(
    mosaic: &Radiance,
    layout: &MosaicLayout,
) -> Result<AngleRadiance> {
    let (w, h) = (mosaic.width(), mosaic.height());
    need_mono(w, h, mosaic.channels(), "super-pixel split")?;
    need_even(w, h, "super-pixel split")?;
    let planes = split_slice(mosaic.data(), w, h, layout)
        .map(|p| Radiance::from_vec(w / 2, h / 2, 1, p).expect("valid split"));
    AngleRadiance::new(planes)
}

/// `Reflect101` index for `i` in `-1..=n` (n ≥ 2).
#[inline(always)]
fn refl(i: isize, n: usize) -> usize {
    if i < 0 {
        (-i) as usize
    } else if i as usize >= n {
        2 * (n - 1) - i as usize
    } else {
        i as usize
    }
}

/// Fills `o[x * cs + c]` for one output row of a rectangular sub-lattice (period 2, column
/// offset `ox`): `get(x)` is the row's value at a lattice column (already averaged vertically
/// on rows between lattice rows), and columns between lattice columns average their two
/// neighbours. Together with the vertical step this is the zero-filled sub-lattice convolved
/// with `[1 2 1; 2 4 2; 1 2 1] / 4`.
#[inline(always)]
fn lattice_row(
    w: usize,
    ox: usize,
    o: &mut [f32],
    cs: usize,
    c: usize,
    get: impl Fn(usize) -> f32,
) {
    for x in 0..w {
        o[x * cs + c] = if (x ^ ox) & 1 == 0 {
            get(x)
        } else {
            let xm = refl(x as isize - 1, w);
            let xp = refl(x as isize + 1, w);
            (get(xm) + get(xp)) * 0.5
        };
    }
}

/// One output row of the bilinear interpolation of the sub-lattice at `(oy, ox)` of `src`
/// (`w × h`, one channel), written to channel `c` of `o` (pixel stride `cs`).
#[inline(always)]
fn lattice_interp_row<T: Sample>(
    src: &[T],
    w: usize,
    h: usize,
    y: usize,
    (oy, ox): (usize, usize),
    o: &mut [f32],
    (cs, c): (usize, usize),
) {
    if (y ^ oy) & 1 == 0 {
        let r = &src[y * w..][..w];
        lattice_row(w, ox, o, cs, c, |x| r[x].f());
    } else {
        let a = &src[refl(y as isize - 1, h) * w..][..w];
        let b = &src[refl(y as isize + 1, h) * w..][..w];
        lattice_row(w, ox, o, cs, c, |x| (a[x].f() + b[x].f()) * 0.5);
    }
}

/// [`lattice_interp_row`] for one-channel output, in two vectorisable passes: the row (or the
/// mean of the rows above and below) into `o`, then the columns between lattice columns as the
/// mean of their two neighbours, which are lattice columns and so already final.
#[inline(always)]
fn lattice_row_mono<T: Sample>(
    src: &[T],
    w: usize,
    h: usize,
    y: usize,
    (oy, ox): (usize, usize),
    o: &mut [f32],
) {
    let o = &mut o[..w];
    if (y ^ oy) & 1 == 0 {
        for (o, &v) in o.iter_mut().zip(&src[y * w..][..w]) {
            *o = v.f();
        }
    } else {
        let a = &src[refl(y as isize - 1, h) * w..][..w];
        let b = &src[refl(y as isize + 1, h) * w..][..w];
        for ((o, &p), &q) in o.iter_mut().zip(a).zip(b) {
            *o = (p.f() + q.f()) * 0.5;
        }
    }
    let mut x = 1 - ox;
    while x < w {
        // Reflect101 at both ends: −1 → 1, w → w − 2.
        let xm = if x == 0 { 1 } else { x - 1 };
        let xp = if x + 1 == w { x - 1 } else { x + 1 };
        o[x] = (o[xm] + o[xp]) * 0.5;
        x += 2;
    }
}

fn bilinear_planes<T: Sample>(
    src: &[T],
    w: usize,
    h: usize,
    layout: &MosaicLayout,
) -> [Vec<f32>; 4] {
    let offs = layout.offsets();
    std::array::from_fn(|plane| {
        let mut out = vec![0f32; w * h];
        out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
            lattice_row_mono(src, w, h, y, offs[plane], o);
        });
        out
    })
}

/// Bilinear demosaicing to full resolution: each angle plane is a rectangular sub-lattice of the
/// mosaic (every other row and column), filled in as the zero-filled sub-lattice convolved with
/// `[1 2 1; 2 4 2; 1 2 1] / 4` — the sample itself on its own sites, the mean of the two
/// horizontal or vertical neighbours, or of the four diagonal ones, elsewhere. This is what
/// polanalyser's `COLOR_PolarMono` computes through OpenCV's Bayer bilinear code, except that
/// OpenCV rounds to integers and treats the outer one-pixel frame differently (module docs:
/// borders mirror here).
///
/// Output: four `W × H` planes of `f32` code values. Odd sizes are fine (mirroring keeps the
/// lattice); fails for a multi-channel image or one smaller than 2×2.
pub fn demosaic_bilinear(mosaic: &CodeImage, layout: &MosaicLayout) -> Result<AngleRadiance> {
    let (w, h) = (mosaic.width(), mosaic.height());
    need_mono(w, h, mosaic.channels(), "bilinear demosaicing")?;
    let planes = match mosaic.data() {
        CodeData::U8(v) => bilinear_planes(v, w, h, layout),
        CodeData::U16(v) => bilinear_planes(v, w, h, layout),
    };
    AngleRadiance::new(planes.map(|p| Radiance::from_vec(w, h, 1, p).expect("valid planes")))
}

/// [`demosaic_bilinear`] for a mosaic of linear `f32` values.
pub fn demosaic_bilinear_radiance(
    mosaic: &Radiance,
    layout: &MosaicLayout,
) -> Result<AngleRadiance> {
    let (w, h) = (mosaic.width(), mosaic.height());
    need_mono(w, h, mosaic.channels(), "bilinear demosaicing")?;
    let planes = bilinear_planes(mosaic.data(), w, h, layout);
    AngleRadiance::new(planes.map(|p| Radiance::from_vec(w, h, 1, p).expect("valid planes")))
}

/// A Bayer colour filter array, named by the physical colours at (0,0), (0,1), (1,0), (1,1) of
/// the image (rows down, columns right).
///
/// **OpenCV's names are different**: OpenCV names a pattern after the second and third pixels
/// of the second row, so `cv2.COLOR_BayerBG2RGB` is [`BayerPattern::Rggb`] (red at (0,0)),
/// `BayerGB` is [`BayerPattern::Grbg`], `BayerRG` is [`BayerPattern::Bggr`] and `BayerGR` is
/// [`BayerPattern::Gbrg`] (checked: a flat RGGB field through `COLOR_BayerBG2RGB` returns its
/// red at the (0,0) sites as R). See [`BayerPattern::from_opencv`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum BayerPattern {
    /// R G / G B: red at (0,0). OpenCV `BayerBG`. The IMX250MYR angle planes and the
    /// `polarization_hdr_xie2023` per-angle files.
    #[default]
    Rggb,
    /// B G / G R: blue at (0,0). OpenCV `BayerRG`.
    Bggr,
    /// G R / B G. OpenCV `BayerGB`.
    Grbg,
    /// G B / R G. OpenCV `BayerGR`.
    Gbrg,
}

impl BayerPattern {
    /// All patterns.
    pub const ALL: [BayerPattern; 4] = [
        BayerPattern::Rggb,
        BayerPattern::Bggr,
        BayerPattern::Grbg,
        BayerPattern::Gbrg,
    ];

    /// Colour index (0 R, 1 G, 2 B) at `(row, col)`, both taken modulo 2.
    #[inline]
    pub fn colour_at(&self, row: usize, col: usize) -> usize {
        let k = (row & 1) * 2 + (col & 1);
        let cells: [usize; 4] = match self {
            BayerPattern::Rggb => [0, 1, 1, 2],
            BayerPattern::Bggr => [2, 1, 1, 0],
            BayerPattern::Grbg => [1, 0, 2, 1],
            BayerPattern::Gbrg => [1, 2, 0, 1],
        };
        cells[k]
    }

    /// `(row, col)` of the red and of the blue sample in the 2×2 cell.
    pub fn red_blue_offsets(&self) -> ((usize, usize), (usize, usize)) {
        let find = |c| {
            [(0, 0), (0, 1), (1, 0), (1, 1)]
                .into_iter()
                .find(|&(r, k)| self.colour_at(r, k) == c)
                .expect("every pattern has one red and one blue")
        };
        (find(0), find(2))
    }

    /// The upper-case physical name, `"RGGB"`.
    pub fn name(&self) -> &'static str {
        match self {
            BayerPattern::Rggb => "RGGB",
            BayerPattern::Bggr => "BGGR",
            BayerPattern::Grbg => "GRBG",
            BayerPattern::Gbrg => "GBRG",
        }
    }

    /// The pattern OpenCV calls `Bayer<name>` (`"BG"`, `"GB"`, `"RG"`, `"GR"`, any case).
    pub fn from_opencv(name: &str) -> Result<Self> {
        match name.to_ascii_uppercase().as_str() {
            "BG" => Ok(BayerPattern::Rggb),
            "RG" => Ok(BayerPattern::Bggr),
            "GB" => Ok(BayerPattern::Grbg),
            "GR" => Ok(BayerPattern::Gbrg),
            _ => Err(PolarError::Parameter(format!(
                "unknown OpenCV Bayer name {name:?} (BG, GB, RG, GR)"
            ))),
        }
    }

    /// Parses a physical name (`rggb`, `bggr`, `grbg`, `gbrg`, any case) or an OpenCV name
    /// written `cv:BG` (see [`BayerPattern::from_opencv`]).
    pub fn parse(s: &str) -> Result<Self> {
        let t = s.trim();
        if let Some(cv) = t.strip_prefix("cv:").or_else(|| t.strip_prefix("CV:")) {
            return BayerPattern::from_opencv(cv);
        }
        BayerPattern::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(t))
            .ok_or_else(|| {
                PolarError::Parameter(format!(
                    "unknown Bayer pattern {s:?}: rggb, bggr, grbg, gbrg (physical colours at \
                     (0,0),(0,1),(1,0),(1,1)) or cv:BG/cv:GB/cv:RG/cv:GR (OpenCV's names)"
                ))
            })
    }
}

impl fmt::Display for BayerPattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name().to_ascii_lowercase())
    }
}

impl FromStr for BayerPattern {
    type Err = PolarError;
    fn from_str(s: &str) -> Result<Self> {
        BayerPattern::parse(s)
    }
}

fn bayer_rgb<T: Sample>(src: &[T], w: usize, h: usize, pattern: BayerPattern) -> Vec<f32> {
    let (ro, bo) = pattern.red_blue_offsets();
    // Green sites: the checkerboard whose parity differs from the red site's.
    let gpar = (ro.0 + ro.1 + 1) & 1;
    let mut out = vec![0f32; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, o)| {
        lattice_interp_row(src, w, h, y, ro, o, (3, 0));
        lattice_interp_row(src, w, h, y, bo, o, (3, 2));
        let r = &src[y * w..][..w];
        let a = &src[refl(y as isize - 1, h) * w..][..w];
        let b = &src[refl(y as isize + 1, h) * w..][..w];
        for x in 0..w {
            o[x * 3 + 1] = if (x + y) & 1 == gpar {
                r[x].f()
            } else {
                let xm = refl(x as isize - 1, w);
                let xp = refl(x as isize + 1, w);
                (r[xm].f() + r[xp].f() + a[x].f() + b[x].f()) * 0.25
            };
        }
    });
    out
}

/// Bilinear Bayer demosaicing of a one-channel CFA image to interleaved RGB `f32` code values:
/// red and blue as the sub-lattice interpolation of [`demosaic_bilinear`] (2 or 4 neighbours),
/// green at red/blue sites as the mean of its four edge neighbours. Equal to OpenCV's bilinear
/// `cvtColor(raw, COLOR_Bayer**2RGB)` inside its one-pixel frame, up to its integer rounding
/// (see [`BayerPattern`] for OpenCV's names); borders mirror (module docs).
pub fn demosaic_bayer(cfa: &CodeImage, pattern: BayerPattern) -> Result<Radiance> {
    let (w, h) = (cfa.width(), cfa.height());
    need_mono(w, h, cfa.channels(), "Bayer demosaicing")?;
    let rgb = match cfa.data() {
        CodeData::U8(v) => bayer_rgb(v, w, h, pattern),
        CodeData::U16(v) => bayer_rgb(v, w, h, pattern),
    };
    Ok(Radiance::from_vec(w, h, 3, rgb)?)
}

/// [`demosaic_bayer`] for a CFA image of linear `f32` values.
pub fn demosaic_bayer_radiance(cfa: &Radiance, pattern: BayerPattern) -> Result<Radiance> {
    let (w, h) = (cfa.width(), cfa.height());
    need_mono(w, h, cfa.channels(), "Bayer demosaicing")?;
    Ok(Radiance::from_vec(
        w,
        h,
        3,
        bayer_rgb(cfa.data(), w, h, pattern),
    )?)
}

/// Demosaics the Bayer pattern of each of four one-channel angle planes to RGB (e.g. the
/// super-pixel planes of a colour polarization sensor, or four per-angle files as in
/// `polarization_hdr_xie2023`, whose planes are [`BayerPattern::Rggb`] = OpenCV `BayerBG`).
pub fn demosaic_angle_bayer(planes: &AngleCodes, pattern: BayerPattern) -> Result<AngleRadiance> {
    let p = planes.planes();
    let rgb = [
        demosaic_bayer(&p[0], pattern)?,
        demosaic_bayer(&p[1], pattern)?,
        demosaic_bayer(&p[2], pattern)?,
        demosaic_bayer(&p[3], pattern)?,
    ];
    AngleRadiance::new(rgb)
}

/// A colour polarization mosaic (Sony IMX250MYR) to four RGB angle planes at half resolution.
///
/// The sensor's 4×4 cell is a Bayer CFA whose "pixels" are 2×2 polarizer cells: in raw
/// coordinates, rows/columns 0–1 red, 0–1 × 2–3 and 2–3 × 0–1 green, 2–3 × 2–3 blue for RGGB.
/// The super-pixel split ([`split_superpixel`] with `layout`) gives four `W/2 × H/2` planes,
/// each an ordinary Bayer image with `pattern` (the colour of the first polarizer cell first;
/// IMX250MYR: [`BayerPattern::Rggb`], which polanalyser demosaics as OpenCV `BayerBG`), then each
/// plane is demosaiced by [`demosaic_bayer`]. Width and height must be even (multiples of 4 for
/// whole colour cells).
pub fn split_colour_superpixel(
    mosaic: &CodeImage,
    layout: &MosaicLayout,
    pattern: BayerPattern,
) -> Result<AngleRadiance> {
    demosaic_angle_bayer(&split_superpixel(mosaic, layout)?, pattern)
}

/// Angle planes of codes as `f32` values, through `lut` when given (an inverse response table
/// indexed by code, at least `2^bits` entries) or as the code values themselves.
pub fn codes_to_radiance(planes: &AngleCodes, lut: Option<&[f32]>) -> Result<AngleRadiance> {
    if let Some(t) = lut {
        if t.len() < 1 << planes.bits() {
            return Err(PolarError::Parameter(format!(
                "the lookup table has {} entries, {}-bit codes need {}",
                t.len(),
                planes.bits(),
                1usize << planes.bits()
            )));
        }
    }
    let conv = |p: &CodeImage| -> Radiance {
        let n = p.pixel_count() * p.channels();
        let mut v = vec![0f32; n];
        let d = p.data();
        v.par_chunks_mut(4096).enumerate().for_each(|(k, o)| {
            let base = k * 4096;
            for (i, x) in o.iter_mut().enumerate() {
                let c = d.get(base + i);
                *x = match lut {
                    Some(t) => t[c as usize],
                    None => f32::from(c),
                };
            }
        });
        Radiance::from_vec(p.width(), p.height(), p.channels(), v).expect("same size")
    };
    let p = planes.planes();
    AngleRadiance::new([conv(&p[0]), conv(&p[1]), conv(&p[2]), conv(&p[3])])
}

/// Angle planes of `bits`-bit code values (interpolated ones too: demosaicing interpolates
/// codes) through the inverse response `response` (resampled to `bits`, its first channel),
/// interpolating linearly between table entries. Also returns the clip level: the response at
/// the top code.
pub fn linearise_planes(
    planes: &AngleRadiance,
    bits: u8,
    response: &Response,
) -> Result<(AngleRadiance, f32)> {
    let table = response.resample(bits)?;
    let lut: Vec<f32> = table.channel(0).iter().map(|&v| v as f32).collect();
    let top = ((1u32 << bits) - 1) as f32;
    let last = lut.len() - 1;
    let lin = |img: &Radiance| {
        img.map(|&v| {
            let x = v.clamp(0.0, top);
            let (i, f) = (x.floor() as usize, x - x.floor());
            let j = (i + 1).min(last);
            lut[i] + f * (lut[j] - lut[i])
        })
    };
    let p = planes.planes();
    let planes = AngleRadiance::new([lin(&p[0]), lin(&p[1]), lin(&p[2]), lin(&p[3])])?;
    Ok((planes, lut[last]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linearised_planes_interpolate_the_table_and_clip_at_its_top() {
        // f⁻¹(z) = z² on 2-bit codes: 0, 1, 4, 9.
        let r = Response::new(2, vec![vec![0.0, 1.0, 4.0, 9.0]]).unwrap();
        let plane = Radiance::from_vec(4, 1, 1, vec![0.5, 1.0, 2.5, 7.0]).unwrap();
        let planes = AngleRadiance::new([0, 1, 2, 3].map(|_| plane.clone())).unwrap();
        let (lin, clip) = linearise_planes(&planes, 2, &r).unwrap();
        assert_eq!(lin.planes()[2].data(), &[0.5, 1.0, 6.5, 9.0]);
        assert_eq!(clip, 9.0);
    }

    fn mono(w: usize, h: usize, f: impl Fn(usize, usize) -> u16, bits: u8) -> CodeImage {
        let v: Vec<u16> = (0..w * h).map(|i| f(i % w, i / w)).collect();
        CodeImage::new(w, h, 1, bits, CodeData::U16(v)).unwrap()
    }

    /// The definition: zero-filled sub-lattice convolved with [1 2 1; 2 4 2; 1 2 1]/4, with
    /// Reflect101 borders, computed directly.
    fn reference(m: &CodeImage, off: (usize, usize)) -> Vec<f32> {
        let (w, h) = (m.width(), m.height());
        let k = [[1.0, 2.0, 1.0], [2.0, 4.0, 2.0], [1.0, 2.0, 1.0]];
        let mut out = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut s = 0.0;
                for (dy, kr) in k.iter().enumerate() {
                    for (dx, kv) in kr.iter().enumerate() {
                        let yy = refl(y as isize + dy as isize - 1, h);
                        let xx = refl(x as isize + dx as isize - 1, w);
                        if yy % 2 == off.0 && xx % 2 == off.1 {
                            s += kv * f32::from(m.code(yy * w + xx, 0));
                        }
                    }
                }
                out[y * w + x] = s / 4.0;
            }
        }
        out
    }

    #[test]
    fn superpixel_takes_the_layout_sites() {
        let m = mono(6, 4, |x, y| (y * 10 + x) as u16, 8);
        let a = split_superpixel(&m, &MosaicLayout::default()).unwrap();
        assert_eq!((a.width(), a.height(), a.bits()), (3, 2, 8));
        // 0° at (1,1) of each cell, 45° (0,1), 90° (0,0), 135° (1,0).
        let p = a.planes();
        assert_eq!(p[0].code(0, 0), 11);
        assert_eq!(p[1].code(1, 0), 3);
        assert_eq!(p[2].code(4, 0), 22);
        assert_eq!(p[3].code(5, 0), 34);
        let f = Radiance::from_vec(6, 4, 1, (0..24).map(|i| i as f32).collect()).unwrap();
        let r = split_superpixel_radiance(&f, &MosaicLayout::default()).unwrap();
        assert_eq!(r.planes()[0].data()[5], 23.0); // cell (2,1): mosaic (5,3) = 3·6+5
    }

    #[test]
    fn odd_sizes_error_or_crop() {
        let m = mono(5, 4, |x, _| x as u16, 8);
        let e = split_superpixel(&m, &MosaicLayout::default()).unwrap_err();
        assert!(
            e.to_string().contains("5x4") && e.to_string().contains("column"),
            "{e}"
        );
        let c = crop_to_even(&mono(5, 3, |x, y| (x + 10 * y) as u16, 8));
        assert_eq!((c.width(), c.height(), c.code(5, 0)), (4, 2, 11));
        assert!(split_superpixel(&c, &MosaicLayout::default()).is_ok());
        let rgb = CodeImage::from_u8(2, 2, 3, vec![0; 12]).unwrap();
        assert!(split_superpixel(&rgb, &MosaicLayout::default())
            .unwrap_err()
            .to_string()
            .contains("one channel"));
    }

    #[test]
    fn bilinear_is_the_lattice_convolution() {
        for (w, h) in [(8, 6), (7, 5), (2, 2), (3, 4)] {
            let m = mono(
                w,
                h,
                |x, y| ((x * 37 + y * 91 + x * y * 13) % 4096) as u16,
                12,
            );
            let l: MosaicLayout = "0,45,90,135".parse().unwrap();
            let d = demosaic_bilinear(&m, &l).unwrap();
            for plane in 0..4 {
                let r = reference(&m, l.offset(plane));
                assert_eq!(d.planes()[plane].data(), &r[..], "{w}x{h} plane {plane}");
            }
        }
    }

    #[test]
    fn bayer_patterns_and_names() {
        assert_eq!(BayerPattern::from_opencv("bg").unwrap(), BayerPattern::Rggb);
        assert_eq!(BayerPattern::parse("cv:GR").unwrap(), BayerPattern::Gbrg);
        assert_eq!(BayerPattern::parse("BGGR").unwrap(), BayerPattern::Bggr);
        assert!(BayerPattern::parse("rgbg").is_err());
        for p in BayerPattern::ALL {
            let (r, b) = p.red_blue_offsets();
            assert_eq!(p.colour_at(r.0, r.1), 0);
            assert_eq!(p.colour_at(b.0, b.1), 2);
            assert_eq!(p.colour_at(r.0, 1 - r.1), 1);
            assert_eq!(p.colour_at(1 - r.0, r.1), 1);
            assert_eq!(BayerPattern::parse(&p.to_string()).unwrap(), p);
            // A flat colour field sampled through the pattern comes back flat, everywhere.
            let rgb = [200u16, 120, 40];
            let m = mono(7, 6, |x, y| rgb[p.colour_at(y, x)], 8);
            let d = demosaic_bayer(&m, p).unwrap();
            for px in d.data().chunks(3) {
                assert_eq!(px, [200.0, 120.0, 40.0], "{p}");
            }
        }
    }

    #[test]
    fn bayer_green_is_the_cross_mean() {
        let m = mono(6, 6, |x, y| (x * 7 + y * y * 3) as u16, 8);
        let d = demosaic_bayer(&m, BayerPattern::Rggb).unwrap();
        let g = |x: usize, y: usize| f32::from(m.code(y * 6 + x, 0));
        // (2,2) is red in RGGB: green is the mean of the four edge neighbours.
        let want = (g(1, 2) + g(3, 2) + g(2, 1) + g(2, 3)) / 4.0;
        assert_eq!(d.pixel(2, 2)[1], want);
        assert_eq!(d.pixel(2, 2)[0], g(2, 2));
        // Blue at red: four diagonals.
        let bd = (g(1, 1) + g(3, 1) + g(1, 3) + g(3, 3)) / 4.0;
        assert_eq!(d.pixel(2, 2)[2], bd);
    }

    #[test]
    fn colour_superpixel_planes() {
        // 8x8 IMX250MYR-like mosaic: colour from the 4x4 cell, polarizer from the 2x2 cell.
        let rgb = [[100u16, 60, 20], [90, 50, 10], [80, 40, 5], [70, 30, 1]];
        let l = MosaicLayout::default();
        let m = mono(
            8,
            8,
            |x, y| rgb[l.plane_at(y, x)][BayerPattern::Rggb.colour_at(y / 2, x / 2)],
            8,
        );
        let a = split_colour_superpixel(&m, &l, BayerPattern::Rggb).unwrap();
        assert_eq!((a.width(), a.height(), a.channels()), (4, 4, 3));
        for (plane, want) in a.planes().iter().zip(rgb) {
            for px in plane.data().chunks(3) {
                assert_eq!(px, want.map(f32::from));
            }
        }
    }

    #[test]
    fn lut_conversion() {
        let m = mono(4, 2, |x, _| x as u16, 2);
        let a = split_superpixel(&m, &MosaicLayout::default()).unwrap();
        let lut = [0.0, 0.5, 2.0, 9.0];
        let r = codes_to_radiance(&a, Some(&lut)).unwrap();
        assert_eq!(r.planes()[0].data(), &[0.5, 9.0]);
        assert_eq!(
            codes_to_radiance(&a, None).unwrap().planes()[2].data(),
            &[0.0, 2.0]
        );
        assert!(codes_to_radiance(&a, Some(&lut[..3])).is_err());
    }
}
