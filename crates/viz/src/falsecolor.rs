//! False-colour luminance maps: log luminance through a colour map, with a labelled colour bar.

use crate::colormap::ColourMap;
use crate::error::{Result, VizError};
use crate::raster::{cap_height, line_height, text_width, title_text, Canvas, Rect, Rgb};
use hdrkit_core::filter::{gaussian_blur, Border};
use hdrkit_core::Radiance;
use image::RgbImage;
use rayon::prelude::*;

/// Tick marks of the colour bar.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BarTicks {
    /// At powers of ten, labelled `1e-2`, `0.1`, `1`, `10`, `1e2` (1-2-5 values when the range
    /// spans less than two decades).
    #[default]
    Decades,
    /// At every stop (power of two), labelled with log2 of the value (`-3`, `0`, `+4`: 0 is one
    /// unit).
    Stops,
}

/// Options of [`false_colour`].
#[derive(Clone, Debug, PartialEq)]
pub struct FalseColourOptions {
    /// Colour map. Default: viridis.
    pub map: ColourMap,
    /// Luminance mapped to the ends of the colour map (low, high), both positive. Luminances
    /// outside are drawn in the end colours. `None`: the `percentiles` of the positive finite
    /// luminances.
    pub range: Option<(f64, f64)>,
    /// Percentiles (0..=100) giving the automatic range. Default: (0.1, 99.9), robust against a
    /// few hot or dead pixels.
    pub percentiles: (f64, f64),
    /// Unit of the luminance, written above the colour bar. Default: `"relative"` (use
    /// `"cd/m2"` for calibrated images).
    pub unit: String,
    /// Colour bar ticks. Default: decades.
    pub ticks: BarTicks,
    /// Iso-luminance contours every this many stops (e.g. 1.0 or 2.0), drawn as dark lines where
    /// `floor(log2(L) / step)` changes between neighbouring pixels. Default: none.
    pub contour_stops: Option<f64>,
    /// Standard deviation in pixels of the Gaussian blur applied to log2 luminance before the
    /// contours are traced, so sensor noise and texture do not break them into specks.
    /// Default: 2.0; 0 traces the raw values.
    pub contour_smoothing: f64,
    /// Colour of pixels without a positive finite luminance (zero, negative, NaN, infinite).
    /// Default: magenta `[255, 0, 255]`, which neither colour map contains; a swatch labelled
    /// `0/NaN` under the bar explains it when such pixels exist.
    pub invalid: Rgb,
    /// Draw the colour bar (and title). Default: true; false returns the mapped pixels only,
    /// at the image's size.
    pub bar: bool,
    /// Title above the picture (empty for none).
    pub title: String,
}

impl Default for FalseColourOptions {
    fn default() -> Self {
        FalseColourOptions {
            map: ColourMap::Viridis,
            range: None,
            percentiles: (0.1, 99.9),
            unit: "relative".into(),
            ticks: BarTicks::Decades,
            contour_stops: None,
            contour_smoothing: 2.0,
            invalid: [255, 0, 255],
            bar: true,
            title: String::new(),
        }
    }
}

/// Where things went in a false-colour picture (for tests and callers that annotate it).
#[derive(Clone, Debug, PartialEq)]
pub struct FalseColourLayout {
    /// Luminance range mapped to the ends of the colour map.
    pub range: (f64, f64),
    /// Top-left corner of the mapped image in the picture.
    pub image_origin: (u32, u32),
    /// The colour bar's pixels `(x0, y0, x1, y1)` (exclusive ends): its top row is the map's
    /// high end, its bottom row the low end. `None` without a bar.
    pub bar: Option<(u32, u32, u32, u32)>,
    /// Colour-bar ticks: (luminance, row in the picture, label).
    pub ticks: Vec<(f64, u32, String)>,
    /// Pixels drawn in the invalid colour.
    pub invalid_pixels: usize,
}

/// Number of colour-map entries in the per-pixel lookup table (finer than 8-bit output needs).
const LUT: usize = 1024;

/// The luminance of `img` on a log scale through a colour map, with a colour bar labelled in
/// luminance. See [`FalseColourOptions`] for the range, the unit and how zero and NaN pixels are
/// shown.
///
/// ```
/// use hdrkit_core::Radiance;
/// use hdrkit_viz::{false_colour, FalseColourOptions};
///
/// // A horizontal ramp over four decades.
/// let data: Vec<f32> = (0..64 * 48).map(|i| 10f32.powf((i % 64) as f32 / 16.0 - 2.0)).collect();
/// let img = Radiance::from_vec(64, 48, 1, data).unwrap();
/// let opts = FalseColourOptions { range: Some((0.01, 100.0)), ..Default::default() };
/// let pic = false_colour(&img, &opts).unwrap();
/// assert!(pic.width() > 64 && pic.height() >= 48);
/// ```
pub fn false_colour(img: &Radiance, opts: &FalseColourOptions) -> Result<RgbImage> {
    false_colour_with_layout(img, opts).map(|r| r.0)
}

/// [`false_colour`] and where its parts are.
pub fn false_colour_with_layout(
    img: &Radiance,
    opts: &FalseColourOptions,
) -> Result<(RgbImage, FalseColourLayout)> {
    let (w, h) = (img.width(), img.height());
    if w == 0 || h == 0 {
        return Err(VizError::Parameter("empty image".into()));
    }
    if let Some(s) = opts.contour_stops {
        if !(s.is_finite() && s > 0.0) {
            return Err(VizError::Parameter(format!(
                "contour step {s} is not positive"
            )));
        }
    }
    let lum = img.luminance();
    let (lo, hi) = luminance_range(&lum, opts)?;
    let (pixels, invalid_pixels) = map_pixels(&lum, w, h, lo, hi, opts);
    let mut layout = FalseColourLayout {
        range: (lo, hi),
        image_origin: (0, 0),
        bar: None,
        ticks: Vec::new(),
        invalid_pixels,
    };
    if !opts.bar {
        let out = RgbImage::from_raw(w as u32, h as u32, pixels).expect("w*h*3 bytes");
        return Ok((out, layout));
    }

    let s = if h >= 300 { 2 } else { 1 };
    let pad = 8 * s;
    let gap = 4 * s;
    let ts = s + 1;
    let top = pad
        + if opts.title.is_empty() {
            0
        } else {
            cap_height(ts) + 2 * pad
        };
    let header = match opts.ticks {
        BarTicks::Decades => opts.unit.clone(),
        BarTicks::Stops => format!("log2 {}", opts.unit),
    };
    let bar_w = 14 * s;
    let tick = 4 * s;
    // The bar runs beside the image, at least 120 pixels tall so it carries a few labels.
    let body_h = h.max(120 * s);
    let bar_x = pad + w + 3 * pad;
    let bar_y0 = top + line_height(s) + gap;
    let swatch = if invalid_pixels > 0 {
        bar_w + 2 * gap
    } else {
        0
    };
    let bar_y1 = top + body_h - swatch;
    let ticks = bar_ticks(lo, hi, opts.ticks, bar_y0, bar_y1, cap_height(s) * 2 + gap);
    let label_w = ticks
        .iter()
        .map(|t| text_width(&t.2, s))
        .chain([text_width("0/NaN", s) * usize::from(invalid_pixels > 0)])
        .max()
        .unwrap_or(0);
    let width = (bar_x + bar_w + tick + gap + label_w + pad)
        .max(bar_x + text_width(&header, s) + pad)
        .max(pad + text_width(&title_text(&opts.title), ts) + pad);
    let height = top + body_h + pad;

    let mut c = Canvas::new(width, height, [255, 255, 255]);
    let ink = [33, 33, 33];
    let table = opts.map.table(LUT);
    let span = (bar_y1 - 1 - bar_y0).max(1) as f64;
    for y in bar_y0..bar_y1 {
        let t = (bar_y1 - 1 - y) as f64 / span;
        c.fill_rect(
            Rect {
                x0: bar_x as i64,
                y0: y as i64,
                x1: (bar_x + bar_w) as i64,
                y1: y as i64 + 1,
            },
            table[(t * (LUT - 1) as f64).round() as usize],
            1.0,
        );
    }
    let frame = |c: &mut Canvas, x0: usize, y0: usize, x1: usize, y1: usize| {
        c.stroke_rect(
            Rect {
                x0: x0 as i64 - 1,
                y0: y0 as i64 - 1,
                x1: x1 as i64 + 1,
                y1: y1 as i64 + 1,
            },
            [85, 85, 85],
        )
    };
    frame(&mut c, bar_x, bar_y0, bar_x + bar_w, bar_y1);
    let lx = (bar_x + bar_w + tick + gap) as i64;
    for (_, y, label) in &ticks {
        let y = *y as i64;
        c.fill_rect(
            Rect {
                x0: (bar_x + bar_w) as i64,
                y0: y,
                x1: (bar_x + bar_w + tick) as i64,
                y1: y + 1,
            },
            [85, 85, 85],
            1.0,
        );
        c.text(lx, y - cap_height(s) as i64 / 2, label, s, ink);
    }
    c.text(bar_x as i64, top as i64, &header, s, ink);
    if invalid_pixels > 0 {
        let y0 = bar_y1 + 2 * gap;
        c.fill_rect(
            Rect {
                x0: bar_x as i64,
                y0: y0 as i64,
                x1: (bar_x + bar_w) as i64,
                y1: (y0 + bar_w) as i64,
            },
            opts.invalid,
            1.0,
        );
        frame(&mut c, bar_x, y0, bar_x + bar_w, y0 + bar_w);
        let ty = (y0 + bar_w / 2) as i64 - cap_height(s) as i64 / 2;
        c.text(lx, ty, "0/NaN", s, ink);
    }
    if !opts.title.is_empty() {
        c.text(
            pad as i64,
            (pad + pad / 2) as i64,
            &title_text(&opts.title),
            ts,
            ink,
        );
    }
    let mut out = c.into_image();
    let (ox, oy) = (pad, top);
    for (y, row) in pixels.chunks_exact(w * 3).enumerate() {
        let start = ((oy + y) * width + ox) * 3;
        out.as_mut()[start..start + w * 3].copy_from_slice(row);
    }
    layout.image_origin = (ox as u32, oy as u32);
    layout.bar = Some((
        bar_x as u32,
        bar_y0 as u32,
        (bar_x + bar_w) as u32,
        bar_y1 as u32,
    ));
    layout.ticks = ticks;
    Ok((out, layout))
}

/// The range mapped to the colour map's ends: the user's, or the percentiles of the positive
/// finite luminances (widened to a factor of 2 when they coincide).
fn luminance_range(lum: &[f32], opts: &FalseColourOptions) -> Result<(f64, f64)> {
    if let Some((lo, hi)) = opts.range {
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
            return Err(VizError::Parameter(format!(
                "luminance range {lo}..{hi} is not positive and increasing"
            )));
        }
        return Ok((lo, hi));
    }
    let (p0, p1) = opts.percentiles;
    if !(0.0..=100.0).contains(&p0) || !(0.0..=100.0).contains(&p1) || p0 >= p1 {
        return Err(VizError::Parameter(format!(
            "percentiles {p0}, {p1} are not increasing within 0..=100"
        )));
    }
    let (lo, hi, _) = hdrkit_core::stats::dynamic_range(lum, p0, p1).ok_or_else(|| {
        VizError::Parameter("the image has no positive finite luminance to scale by".into())
    })?;
    Ok(if hi > lo {
        (lo, hi)
    } else {
        (lo / 2f64.sqrt(), lo * 2f64.sqrt())
    })
}

/// Interleaved RGB of the mapped luminances and the number of invalid pixels; rows in parallel.
fn map_pixels(
    lum: &[f32],
    w: usize,
    h: usize,
    lo: f64,
    hi: f64,
    opts: &FalseColourOptions,
) -> (Vec<u8>, usize) {
    let table = opts.map.table(LUT);
    let (a, scale) = (lo.log10(), (LUT - 1) as f64 / (hi.log10() - lo.log10()));
    let valid = |l: f32| l.is_finite() && l > 0.0;
    // Contour levels once per pixel (i32::MIN: no level), so neighbours need no second log.
    let levels: Option<Vec<i32>> = opts.contour_stops.map(|step| {
        // Invalid pixels enter the blur at the range's low end and get no level afterwards.
        let floor = lo.log2() as f32;
        let mut log2: Vec<f32> = lum
            .par_iter()
            .map(|&l| if valid(l) { l.log2() } else { floor })
            .collect();
        if opts.contour_smoothing > 0.0 {
            log2 = gaussian_blur(&log2, w, h, opts.contour_smoothing, Border::Reflect101);
        }
        log2.par_iter()
            .zip(lum)
            .map(|(&v, &l)| {
                if valid(l) {
                    (f64::from(v) / step).floor() as i32
                } else {
                    i32::MIN
                }
            })
            .collect()
    });
    let mut out = vec![0u8; w * h * 3];
    let invalid = out
        .par_chunks_mut(w * 3)
        .enumerate()
        .map(|(y, row)| {
            let mut bad = 0usize;
            for x in 0..w {
                let l = lum[y * w + x];
                let mut c = if valid(l) {
                    let t = ((l as f64).log10() - a) * scale;
                    table[t.round().clamp(0.0, (LUT - 1) as f64) as usize]
                } else {
                    bad += 1;
                    opts.invalid
                };
                if let Some(lv) = &levels {
                    let me = lv[y * w + x];
                    let edge = |o: i32| me != i32::MIN && o != i32::MIN && o != me;
                    let right = x + 1 < w && edge(lv[y * w + x + 1]);
                    let below = y + 1 < h && edge(lv[(y + 1) * w + x]);
                    if right || below {
                        // Darken rather than paint black, so the colour underneath still reads.
                        c = c.map(|v| (f32::from(v) * 0.25).round() as u8);
                    }
                }
                row[x * 3..x * 3 + 3].copy_from_slice(&c);
            }
            bad
        })
        .sum();
    (out, invalid)
}

/// Ticks between rows `y0` (value `hi`) and `y1 - 1` (value `lo`), at least `min_gap` pixels
/// apart.
fn bar_ticks(
    lo: f64,
    hi: f64,
    kind: BarTicks,
    y0: usize,
    y1: usize,
    min_gap: usize,
) -> Vec<(f64, u32, String)> {
    let (a, b) = (lo.log10(), hi.log10());
    let row = |v: f64| {
        let t = (v.log10() - a) / (b - a);
        ((y1 - 1) as f64 - t * (y1 - 1 - y0) as f64).round() as u32
    };
    let per_unit_px = |unit_log10: f64| unit_log10 / (b - a) * (y1 - y0) as f64;
    let mut values: Vec<(f64, String)> = match kind {
        BarTicks::Decades => {
            let (k0, k1) = ((a - 1e-9).ceil() as i32, (b + 1e-9).floor() as i32);
            if k1 - k0 >= 1 {
                let stride = (min_gap as f64 / per_unit_px(1.0)).ceil().max(1.0) as i32;
                (k0..=k1)
                    .filter(|k| k.rem_euclid(stride) == 0)
                    .map(|k| (10f64.powi(k), fmt_value(1, k)))
                    .collect()
            } else {
                // Less than two decades: 1-2-5 values.
                (k0 - 1..=k1)
                    .flat_map(|k| [1, 2, 5].map(|m| (m, k)))
                    .map(|(m, k)| (m as f64 * 10f64.powi(k), fmt_value(m, k)))
                    .collect()
            }
        }
        BarTicks::Stops => {
            let (k0, k1) = (
                (lo.log2() - 1e-9).ceil() as i32,
                (hi.log2() + 1e-9).floor() as i32,
            );
            let stride = (min_gap as f64 / per_unit_px(2f64.log10())).ceil().max(1.0) as i32;
            (k0..=k1)
                .filter(|k| k.rem_euclid(stride) == 0)
                .map(|k| {
                    let label = if k > 0 {
                        format!("+{k}")
                    } else {
                        k.to_string()
                    };
                    (2f64.powi(k), label)
                })
                .collect()
        }
    };
    values.retain(|(v, _)| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9));
    let mut out: Vec<(f64, u32, String)> = Vec::new();
    for (v, l) in values {
        let y = row(v);
        if out
            .last()
            .is_none_or(|p| p.1 as usize >= y as usize + min_gap)
        {
            out.push((v, y, l));
        }
    }
    out
}

/// `m × 10^k` as `0.2`, `5`, `20` for k in -1..=1 and `2e-3`, `1e2` otherwise (`1` for 10⁰).
fn fmt_value(m: i32, k: i32) -> String {
    match k {
        -1 => format!("0.{m}"),
        0 => format!("{m}"),
        1 => format!("{m}0"),
        _ => format!("{m}e{k}"),
    }
}

/// The scale of [`disparity_picture`] for a map: its largest disparity, at least 1 pixel (use
/// the first frame's for a whole sequence, so that colours mean the same in every frame).
pub fn disparity_scale(d: &hdrkit_core::Image<f32>) -> f32 {
    d.data().iter().copied().fold(1.0, f32::max)
}

/// A disparity map in false colour — viridis from 0 to `max` pixels (at least 1) — as 8-bit
/// RGB codes; pixels without a disparity (NaN: regions that keep their own data) are mid grey,
/// which viridis does not contain.
pub fn disparity_picture(d: &hdrkit_core::Image<f32>, max: f32) -> Result<hdrkit_core::CodeImage> {
    let map = ColourMap::Viridis.table(256);
    let data = d
        .data()
        .iter()
        .flat_map(|&v| {
            if v.is_finite() {
                map[((v / max.max(1.0)).clamp(0.0, 1.0) * 255.0).round() as usize]
            } else {
                [128, 128, 128]
            }
        })
        .collect();
    hdrkit_core::CodeImage::from_u8(d.width(), d.height(), 3, data)
        .map_err(|e| VizError::Parameter(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: usize, h: usize, lo: f32, hi: f32) -> Radiance {
        let data = (0..w * h)
            .map(|i| lo * (hi / lo).powf((i % w) as f32 / (w - 1) as f32))
            .collect();
        Radiance::from_vec(w, h, 1, data).unwrap()
    }

    #[test]
    fn a_long_title_does_not_widen_the_picture() {
        let img = ramp(64, 16, 0.01, 100.0);
        let width = |title: String| {
            false_colour(
                &img,
                &FalseColourOptions {
                    title,
                    ..Default::default()
                },
            )
            .unwrap()
            .width()
        };
        let at_limit = width("x".repeat(crate::MAX_TITLE_CHARS));
        assert_eq!(width("x".repeat(10_000)), at_limit);
        assert!(at_limit > width("x".into()));
    }

    #[test]
    fn labels() {
        assert_eq!(fmt_value(1, -2), "1e-2");
        assert_eq!(fmt_value(1, -1), "0.1");
        assert_eq!(fmt_value(1, 0), "1");
        assert_eq!(fmt_value(5, 1), "50");
        assert_eq!(fmt_value(1, 2), "1e2");
    }

    #[test]
    fn ramp_maps_to_the_colour_map_in_order_and_the_ends_clamp() {
        let img = ramp(101, 4, 0.01, 100.0);
        let opts = FalseColourOptions {
            range: Some((0.1, 10.0)),
            bar: false,
            ..Default::default()
        };
        let (pic, lay) = false_colour_with_layout(&img, &opts).unwrap();
        assert_eq!(pic.dimensions(), (101, 4));
        let map = ColourMap::Viridis;
        // Column x has log10 L = -2 + x/25: the range -1..1 is x = 25..75.
        for x in 0..101u32 {
            let t = ((x as f64 - 25.0) / 50.0).clamp(0.0, 1.0);
            let want = map.at(t);
            let got = pic.get_pixel(x, 2).0;
            let d = (0..3)
                .map(|k| (i32::from(got[k]) - i32::from(want[k])).abs())
                .max();
            assert!(d.unwrap() <= 1, "x {x}: {got:?} vs {want:?}");
        }
        assert_eq!(lay.invalid_pixels, 0);
    }

    #[test]
    fn automatic_range_is_the_percentiles_and_invalid_pixels_stand_out() {
        let mut img = ramp(100, 10, 1.0, 1024.0);
        img.data_mut()[0] = 0.0;
        img.data_mut()[1] = f32::NAN;
        img.data_mut()[2] = -1.0;
        let opts = FalseColourOptions {
            percentiles: (0.0, 100.0),
            ..Default::default()
        };
        let (pic, lay) = false_colour_with_layout(&img, &opts).unwrap();
        assert_eq!(lay.invalid_pixels, 3);
        let (lo, hi) = lay.range;
        // The first row's three darkest pixels are invalid; the other rows still start at 1.
        assert!(
            (lo - 1.0).abs() < 1e-6 && (hi - 1024.0).abs() < 1e-3,
            "{lo} {hi}"
        );
        let (ox, oy) = lay.image_origin;
        for x in 0..3 {
            assert_eq!(pic.get_pixel(ox + x, oy).0, [255, 0, 255]);
        }
        // Bar: top row is the high end, bottom row the low end; ticks at 1, 10, 100, 1000.
        let (x0, y0, x1, y1) = lay.bar.unwrap();
        let xc = (x0 + x1) / 2;
        assert_eq!(pic.get_pixel(xc, y0).0, ColourMap::Viridis.at(1.0));
        assert_eq!(pic.get_pixel(xc, y1 - 1).0, ColourMap::Viridis.at(0.0));
        let labels: Vec<&str> = lay.ticks.iter().map(|t| t.2.as_str()).collect();
        assert_eq!(labels, ["1", "10", "1e2", "1e3"]);
        // Ticks sit where their value's colour is.
        for (v, y, _) in &lay.ticks {
            let t = (v.log10() - lo.log10()) / (hi.log10() - lo.log10());
            let want = ColourMap::Viridis.at(t);
            let got = pic.get_pixel(xc, *y).0;
            let d = (0..3)
                .map(|k| (i32::from(got[k]) - i32::from(want[k])).abs())
                .max();
            assert!(d.unwrap() <= 3, "{v}: {got:?} vs {want:?}");
        }
    }

    #[test]
    fn contours_fall_where_a_stop_is_crossed() {
        // log2 L = (x + ½) / 8: a contour every stop lies between x = 8k - 1 and 8k (no pixel
        // sits on a level, where the blur's rounding would decide).
        let data = (0..64 * 3)
            .map(|i| 2f32.powf(((i % 64) as f32 + 0.5) / 8.0))
            .collect();
        let img = Radiance::from_vec(64, 3, 1, data).unwrap();
        let opts = FalseColourOptions {
            range: Some((1.0, 256.0)),
            contour_stops: Some(1.0),
            contour_smoothing: 0.0,
            bar: false,
            ..Default::default()
        };
        let pic = false_colour(&img, &opts).unwrap();
        let dark: Vec<u32> = (0..64)
            .filter(|&x| {
                let p = pic.get_pixel(x, 1).0;
                let want = ColourMap::Viridis.at((x as f64 + 0.5) / 64.0);
                crate::cie_lightness(p) < 0.6 * crate::cie_lightness(want)
            })
            .collect();
        assert_eq!(dark, [7, 15, 23, 31, 39, 47, 55]);
        // Smoothing keeps contours of a smooth gradient where they were.
        let smooth = false_colour(
            &img,
            &FalseColourOptions {
                contour_smoothing: 2.0,
                ..opts.clone()
            },
        )
        .unwrap();
        assert_eq!(smooth, pic);
    }

    #[test]
    fn smoothing_removes_contour_specks_from_noise() {
        // A checkerboard at log2 L = 1.02 ± 0.05 straddles the level boundary at 1 stop.
        let (w, h) = (32, 32);
        let data = (0..w * h)
            .map(|i| {
                2f32.powf(
                    1.02 + if (i % w + i / w) % 2 == 0 {
                        0.05
                    } else {
                        -0.05
                    },
                )
            })
            .collect();
        let img = Radiance::from_vec(w, h, 1, data).unwrap();
        let count_dark = |sigma: f64| {
            let opts = FalseColourOptions {
                range: Some((1.0, 4.0)),
                contour_stops: Some(1.0),
                contour_smoothing: sigma,
                bar: false,
                ..Default::default()
            };
            let plain = false_colour(
                &img,
                &FalseColourOptions {
                    contour_stops: None,
                    ..opts.clone()
                },
            )
            .unwrap();
            let pic = false_colour(&img, &opts).unwrap();
            pic.pixels()
                .zip(plain.pixels())
                .filter(|(a, b)| a != b)
                .count()
        };
        assert!(count_dark(0.0) > w * h / 2);
        assert_eq!(count_dark(1.5), 0);
    }

    #[test]
    fn stop_ticks_and_bad_ranges() {
        let img = ramp(50, 200, 0.25, 64.0);
        let opts = FalseColourOptions {
            range: Some((0.25, 64.0)),
            ticks: BarTicks::Stops,
            ..Default::default()
        };
        let (_, lay) = false_colour_with_layout(&img, &opts).unwrap();
        let labels: Vec<&str> = lay.ticks.iter().map(|t| t.2.as_str()).collect();
        assert_eq!(
            labels,
            ["-2", "-1", "0", "+1", "+2", "+3", "+4", "+5", "+6"]
        );
        for bad in [(0.0, 1.0), (2.0, 1.0), (1.0, f64::NAN)] {
            let o = FalseColourOptions {
                range: Some(bad),
                ..Default::default()
            };
            assert!(false_colour(&img, &o).is_err());
        }
        let zeros = Radiance::from_vec(4, 4, 1, vec![0.0; 16]).unwrap();
        assert!(false_colour(&zeros, &FalseColourOptions::default()).is_err());
    }
}
