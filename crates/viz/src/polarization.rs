//! Pictures of polarization maps: DoP as grey or through a colour map, AoP as a hue wheel.
//!
//! Both take one-channel maps (DoP 0..=1, AoP in radians) and per-pixel flags with the bits of
//! [`hdrkit_core::pixel_flags`] (the polarization stage's Stokes maps carry them), and return an
//! sRGB [`RgbImage`].

use crate::colormap::ColourMap;
use crate::error::{Result, VizError};
use crate::raster::Rgb;
use hdrkit_core::pixel_flags::{CLIPPED, DARK};
use hdrkit_core::Image;
use image::RgbImage;
use rayon::prelude::*;

/// Options of [`dop_picture`].
#[derive(Clone, Debug, PartialEq)]
pub struct DopPictureOptions {
    /// `None` (default): grey, black = 0 to white = `max_dop`; or a colour map from 0 to
    /// `max_dop`.
    pub colour_map: Option<ColourMap>,
    /// DoP shown at full scale (default 1; natural scenes are mostly below 0.3, so 0.5 or less
    /// shows more).
    pub max_dop: f32,
    /// Colour of dark values (S0 at or below the floor: DoP undefined). Default black.
    pub dark: Rgb,
    /// Colour painted over clipped values, if any (default `None`: not marked).
    pub clipped: Option<Rgb>,
}

impl Default for DopPictureOptions {
    fn default() -> Self {
        DopPictureOptions {
            colour_map: None,
            max_dop: 1.0,
            dark: [0, 0, 0],
            clipped: None,
        }
    }
}

/// How [`aop_picture`] shows the DoP.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AopWeight {
    /// Value (brightness) = DoP / `max_dop`: unpolarized regions go dark, where the angle is
    /// meaningless (default; polanalyser's usual `applyColorToAoLP(aolp, value=dolp)`).
    #[default]
    Value,
    /// Saturation = DoP / `max_dop`: unpolarized regions go white.
    Saturation,
    /// Full saturation and value: the angle alone.
    None,
}

hdrkit_core::named_enum!(AopWeight, "AoP weight", {
    Value => "value",
    Saturation => "saturation",
    None => "none",
});

/// Options of [`aop_picture`].
#[derive(Clone, Debug, PartialEq)]
pub struct AopPictureOptions {
    /// How the DoP weights the hue (default [`AopWeight::Value`]).
    pub weight: AopWeight,
    /// DoP at which the weight reaches 1 (default 1).
    pub max_dop: f32,
    /// Colour of dark values (AoP undefined). Default black.
    pub dark: Rgb,
    /// Colour painted over clipped values, if any (default `None`).
    pub clipped: Option<Rgb>,
}

impl Default for AopPictureOptions {
    fn default() -> Self {
        AopPictureOptions {
            weight: AopWeight::Value,
            max_dop: 1.0,
            dark: [0, 0, 0],
            clipped: None,
        }
    }
}

/// The one-channel check and the flags' length check every polarization picture makes.
fn need_one(map: &Image<f32>, flags: &[u8], what: &str) -> Result<()> {
    if map.channels() != 1 {
        return Err(VizError::Parameter(format!(
            "a {what} picture shows one channel, this map has {} (select a channel or use \
             luminance Stokes maps)",
            map.channels()
        )));
    }
    if flags.len() != map.width() * map.height() {
        return Err(VizError::Parameter(format!(
            "a {what} picture needs one flag per pixel: {} flags for a {}x{} map",
            flags.len(),
            map.width(),
            map.height()
        )));
    }
    Ok(())
}

fn need_scale(max_dop: f32) -> Result<()> {
    if !(max_dop > 0.0 && max_dop.is_finite()) {
        return Err(VizError::Parameter(format!(
            "the full-scale DoP must be positive and finite, not {max_dop}"
        )));
    }
    Ok(())
}

/// Renders per-value colours in parallel over rows.
fn render(map: &Image<f32>, colour: impl Fn(usize) -> Rgb + Sync) -> RgbImage {
    let (w, h) = (map.width(), map.height());
    let mut buf = vec![0u8; w * h * 3];
    buf.par_chunks_mut((w * 3).max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, px) in row.chunks_exact_mut(3).enumerate() {
                px.copy_from_slice(&colour(y * w + x));
            }
        });
    RgbImage::from_raw(w as u32, h as u32, buf).expect("buffer sized to the image")
}

/// DoP as grey (`255 · DoP / max_dop` rounded, clamped) or through a colour map (a 256-entry
/// table of [`ColourMap::at`]); dark values (`flags` has [`DARK`]) in `opts.dark`, clipped ones
/// ([`CLIPPED`]) optionally marked. `dop` has one channel, `flags` one entry per pixel.
pub fn dop_picture(dop: &Image<f32>, flags: &[u8], opts: &DopPictureOptions) -> Result<RgbImage> {
    need_one(dop, flags, "DoP")?;
    need_scale(opts.max_dop)?;
    let table: Vec<Rgb> = match opts.colour_map {
        Some(m) => m.table(256),
        None => (0..=255u8).map(|v| [v, v, v]).collect(),
    };
    let (map, dop) = (dop, dop.data());
    let k = 255.0 / opts.max_dop;
    Ok(render(map, |i| {
        let f = flags[i];
        match (f & DARK != 0, f & CLIPPED != 0, opts.clipped) {
            (true, _, _) => opts.dark,
            (_, true, Some(c)) => c,
            _ => table[(dop[i] * k + 0.5).clamp(0.0, 255.0) as usize],
        }
    }))
}

/// HSV to 8-bit sRGB values (`hue_deg` any real, wrapped to [0, 360); `s`, `v` clamped to
/// [0, 1]), the hexcone model of OpenCV's `COLOR_HSV2RGB`: red at 0°, green at 120°, blue at
/// 240°, each channel rounded.
#[inline]
pub fn hsv_to_rgb(hue_deg: f32, s: f32, v: f32) -> Rgb {
    let s = s.clamp(0.0, 1.0);
    let v = v.clamp(0.0, 1.0);
    // Hue in sixths, wrapped to [0, 6) with a truncating cast: `floor`, `rem_euclid`, `%` and
    // `round` are libm calls on baseline x86-64 and would dominate a per-pixel loop.
    let h6 = hue_deg / 60.0;
    let turns = h6 / 6.0;
    let mut q = turns as i32 as f32;
    if q > turns {
        q -= 1.0;
    }
    let h = h6 - 6.0 * q;
    // The sector formula without branches: channel n ∈ {R 5, G 3, B 1} is
    // v − v·s·clamp(min(k, 4 − k), 0, 1) with k = (n + h) mod 6.
    let c = |n: f32| {
        let mut k = n + h;
        while k >= 6.0 {
            k -= 6.0;
        }
        v - v * s * k.min(4.0 - k).clamp(0.0, 1.0)
    };
    [c(5.0), c(3.0), c(1.0)].map(to_u8)
}

/// `[0, 1]` to 0..=255, rounded half up (non-negative input, so `+ ½` and truncate).
#[inline(always)]
fn to_u8(x: f32) -> u8 {
    (x * 255.0 + 0.5) as u8
}

/// The hue-wheel colour of one angle: hue = 2·AoP (AoP in radians, period π, so 0 and π are
/// the same red; 45° yellow-green at hue 90°, 90° cyan, 135° violet), saturation `s` and value
/// `v`.
#[inline]
pub fn aop_colour(aop: f32, s: f32, v: f32) -> Rgb {
    hsv_to_rgb(2.0 * aop.to_degrees(), s, v)
}

/// AoP as a hue wheel (hue = 2·AoP, [`aop_colour`]) with saturation or value weighted by
/// `DoP / max_dop` ([`AopWeight`]); dark values in `opts.dark`, clipped ones optionally marked
/// (`flags` as for [`dop_picture`]; `aop` in radians, one channel, `dop` its size).
///
/// polanalyser's `applyColorToAoLP` is the same wheel quantised through OpenCV's 8-bit HSV
/// (hue stored as `⌊AoP/π · 179⌋` in 0..179, so its angles are compressed by 179/180 and
/// floored to 2°); this one keeps the exact angle.
pub fn aop_picture(
    aop: &Image<f32>,
    dop: &Image<f32>,
    flags: &[u8],
    opts: &AopPictureOptions,
) -> Result<RgbImage> {
    need_one(aop, flags, "AoP")?;
    if (dop.width(), dop.height(), dop.channels()) != (aop.width(), aop.height(), 1) {
        return Err(VizError::Parameter(format!(
            "an AoP picture's DoP must be its size with one channel: AoP {}x{}, DoP {}x{}x{}",
            aop.width(),
            aop.height(),
            dop.width(),
            dop.height(),
            dop.channels()
        )));
    }
    need_scale(opts.max_dop)?;
    let map = aop;
    let (dop, aop) = (dop.data(), aop.data());
    let inv = 1.0 / opts.max_dop;
    Ok(render(map, |i| {
        let f = flags[i];
        if f & DARK != 0 {
            return opts.dark;
        }
        if let (true, Some(c)) = (f & CLIPPED != 0, opts.clipped) {
            return c;
        }
        let wgt = (dop[i] * inv).clamp(0.0, 1.0);
        let (s, v) = match opts.weight {
            AopWeight::Value => (1.0, wgt),
            AopWeight::Saturation => (wgt, 1.0),
            AopWeight::None => (1.0, 1.0),
        };
        aop_colour(aop[i], s, v)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    /// A strip of polarized light at the given (AoP, DoP) as AoP, DoP and flag maps, plus one
    /// dark pixel.
    fn maps(cells: &[(f32, f32)]) -> (Image<f32>, Image<f32>, Vec<u8>) {
        let w = cells.len() + 1;
        let mut aop: Vec<f32> = cells.iter().map(|c| c.0).collect();
        let mut dop: Vec<f32> = cells.iter().map(|c| c.1).collect();
        let mut flags = vec![0; cells.len()];
        aop.push(0.0);
        dop.push(0.0);
        flags.push(DARK);
        (
            Image::from_vec(w, 1, 1, aop).unwrap(),
            Image::from_vec(w, 1, 1, dop).unwrap(),
            flags,
        )
    }

    #[test]
    fn hue_wheel_primaries() {
        assert_eq!(hsv_to_rgb(0.0, 1.0, 1.0), [255, 0, 0]);
        assert_eq!(hsv_to_rgb(120.0, 1.0, 1.0), [0, 255, 0]);
        assert_eq!(hsv_to_rgb(240.0, 1.0, 1.0), [0, 0, 255]);
        assert_eq!(hsv_to_rgb(60.0, 1.0, 1.0), [255, 255, 0]);
        assert_eq!(hsv_to_rgb(-60.0, 1.0, 1.0), [255, 0, 255]);
        assert_eq!(hsv_to_rgb(200.0, 0.0, 0.5), [128, 128, 128]);
        // Period π in AoP.
        assert_eq!(aop_colour(0.1, 1.0, 1.0), aop_colour(0.1 + PI, 1.0, 1.0));
        assert_eq!(aop_colour(PI / 2.0, 1.0, 1.0), [0, 255, 255]);
    }

    #[test]
    fn hsv_matches_the_sector_formula() {
        // The textbook hexcone (Smith 1978), by sector, in f64.
        let sector = |h: f64, s: f64, v: f64| {
            let h = h.rem_euclid(360.0) / 60.0;
            let i = h.floor() as usize % 6;
            let f = h - h.floor();
            let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
            let c = [
                (v, t, p),
                (q, v, p),
                (p, v, t),
                (p, q, v),
                (t, p, v),
                (v, p, q),
            ][i];
            [c.0, c.1, c.2].map(|x| x * 255.0)
        };
        for i in 0..3600 {
            let h = i as f32 * 0.1 - 90.0;
            for (s, v) in [(1.0, 1.0), (0.3, 0.8), (1.0, 0.37)] {
                let got = hsv_to_rgb(h, s, v);
                let want = sector(f64::from(h), f64::from(s), f64::from(v));
                for k in 0..3 {
                    assert!(
                        (f64::from(got[k]) - want[k]).abs() <= 0.5 + 1e-4,
                        "{h} {s} {v}"
                    );
                }
            }
        }
    }

    #[test]
    fn aop_picture_weights() {
        let (aop, dop, flags) = maps(&[(0.0, 1.0), (PI / 3.0, 0.5), (PI / 2.0, 0.0)]);
        let picture = |o: &AopPictureOptions| aop_picture(&aop, &dop, &flags, o);
        let img = picture(&AopPictureOptions::default()).unwrap();
        assert_eq!(img.get_pixel(0, 0).0, [255, 0, 0]);
        assert_eq!(img.get_pixel(1, 0).0, [0, 128, 0]); // hue 120°, value 0.5
        assert_eq!(img.get_pixel(2, 0).0, [0, 0, 0]); // unpolarized: black
        assert_eq!(img.get_pixel(3, 0).0, [0, 0, 0]); // dark
        let sat = AopPictureOptions {
            weight: AopWeight::Saturation,
            dark: [9, 9, 9],
            ..Default::default()
        };
        let img = picture(&sat).unwrap();
        assert_eq!(img.get_pixel(1, 0).0, [128, 255, 128]);
        assert_eq!(img.get_pixel(2, 0).0, [255, 255, 255]);
        assert_eq!(img.get_pixel(3, 0).0, [9, 9, 9]);
        let bad = AopPictureOptions {
            max_dop: 0.0,
            ..Default::default()
        };
        assert!(picture(&bad).is_err());
    }

    #[test]
    fn dop_picture_grey_and_map() {
        let (_, dop, flags) = maps(&[(0.3, 1.0), (0.3, 0.2), (1.0, 0.0)]);
        let g = dop_picture(&dop, &flags, &DopPictureOptions::default()).unwrap();
        assert_eq!(g.get_pixel(0, 0).0, [255; 3]);
        assert_eq!(g.get_pixel(1, 0).0, [51; 3]);
        assert_eq!(g.get_pixel(2, 0).0, [0; 3]);
        let half = DopPictureOptions {
            max_dop: 0.5,
            colour_map: Some(ColourMap::Viridis),
            dark: [1, 2, 3],
            ..Default::default()
        };
        let c = dop_picture(&dop, &flags, &half).unwrap();
        assert_eq!(c.get_pixel(0, 0).0, ColourMap::Viridis.at(1.0));
        assert_eq!(c.get_pixel(1, 0).0, ColourMap::Viridis.table(256)[102]);
        assert_eq!(c.get_pixel(3, 0).0, [1, 2, 3]);
    }

    #[test]
    fn pictures_need_one_channel_and_a_flag_per_pixel() {
        let rgb = Image::from_vec(1, 1, 3, vec![0.5f32; 3]).unwrap();
        let e = dop_picture(&rgb, &[0], &DopPictureOptions::default()).unwrap_err();
        assert!(e.to_string().contains("one channel"), "{e}");
        let (aop, dop, _) = maps(&[(0.3, 0.5)]);
        let e = dop_picture(&dop, &[0], &DopPictureOptions::default()).unwrap_err();
        assert!(e.to_string().contains("one flag per pixel"), "{e}");
        let e = aop_picture(&aop, &rgb, &[0, 0], &AopPictureOptions::default()).unwrap_err();
        assert!(e.to_string().contains("its size with one channel"), "{e}");
    }
}
