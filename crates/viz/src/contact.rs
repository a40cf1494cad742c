//! Contact sheets: an exposure stack as labelled thumbnails, with the result beside it, larger.

use crate::error::{Result, VizError};
use crate::raster::{line_height, text_width, title_text, Canvas, Rgb};
use image::RgbImage;
use rayon::prelude::*;

/// Camera codes as an 8-bit RGB thumbnail source: codes deeper than 8 bits keep their top 8
/// bits; grey is repeated into R, G and B, a fourth (alpha) channel dropped.
pub fn rgb8_of_codes(codes: &hdrkit_core::CodeImage) -> Result<RgbImage> {
    let shift = codes.bits().saturating_sub(8);
    let d = codes.data();
    rgb8_from(codes.width(), codes.height(), codes.channels(), |i| {
        (d.get(i) >> shift).min(255) as u8
    })
}

/// A picture decoded to values in 0..=1 as an 8-bit RGB thumbnail source (rounded codes;
/// channels as in [`rgb8_of_codes`]).
pub fn rgb8_of_unit(img: &hdrkit_core::Image<f32>) -> Result<RgbImage> {
    let d = img.data();
    rgb8_from(img.width(), img.height(), img.channels(), |i| {
        (d[i] * 255.0).round() as u8
    })
}

fn rgb8_from(w: usize, h: usize, ch: usize, value: impl Fn(usize) -> u8) -> Result<RgbImage> {
    let mut out = Vec::with_capacity(w * h * 3);
    for p in 0..w * h {
        for k in 0..3 {
            out.push(value(p * ch + if ch >= 3 { k } else { 0 }));
        }
    }
    let (wu, hu) = (u32::try_from(w), u32::try_from(h));
    match (wu, hu) {
        (Ok(wu), Ok(hu)) => RgbImage::from_raw(wu, hu, out),
        _ => None,
    }
    .ok_or_else(|| VizError::Parameter(format!("cannot hold a {w}x{h} picture")))
}

/// Options of [`contact_sheet`].
#[derive(Clone, Debug, PartialEq)]
pub struct ContactOptions {
    /// Longest side of a thumbnail in pixels (16..=2048). Default: 160.
    pub thumb: u32,
    /// Thumbnails per row; `None`: ⌈√n⌉.
    pub columns: Option<u32>,
    /// Height of the result picture; `None`: the height of the thumbnail grid (at least two
    /// thumbnails tall). The result is never enlarged beyond its own size.
    pub result_height: Option<u32>,
    /// Space between thumbnails and around the sheet, in pixels. Default: 8.
    pub gap: u32,
    /// Title above the sheet (empty for none).
    pub title: String,
    /// Background colour. Default: dark grey, as on a light table's mask.
    pub background: Rgb,
    /// Label colour. Default: near white.
    pub ink: Rgb,
}

impl Default for ContactOptions {
    fn default() -> Self {
        ContactOptions {
            thumb: 160,
            columns: None,
            result_height: None,
            gap: 8,
            title: String::new(),
            background: [40, 40, 40],
            ink: [235, 235, 235],
        }
    }
}

/// A contact sheet: `frames` as thumbnails (longest side [`ContactOptions::thumb`], aspect kept,
/// downscaled by area averaging) in a grid, row by row, each labelled underneath, and `result`
/// to their right, larger, with its label.
///
/// ```
/// use hdrkit_viz::{contact_sheet, exposure_label, ContactOptions};
/// use image::RgbImage;
///
/// let frames: Vec<(String, RgbImage)> = [1.0 / 30.0, 1.0 / 8.0, 0.5, 2.0]
///     .iter()
///     .map(|&t| (exposure_label(t), RgbImage::new(300, 200)))
///     .collect();
/// let result = RgbImage::new(300, 200);
/// let opts = ContactOptions::default();
/// let sheet = contact_sheet(&frames, Some(("merged", &result)), &opts).unwrap();
/// assert!(sheet.width() > 2 * 160 && sheet.height() > 2 * 107);
/// ```
pub fn contact_sheet<S: AsRef<str>>(
    frames: &[(S, RgbImage)],
    result: Option<(&str, &RgbImage)>,
    opts: &ContactOptions,
) -> Result<RgbImage> {
    if !(16..=2048).contains(&opts.thumb) {
        return Err(VizError::Parameter(format!(
            "thumbnail size {} is outside 16..=2048",
            opts.thumb
        )));
    }
    if frames.is_empty() && result.is_none() {
        return Err(VizError::Parameter("nothing to put on the sheet".into()));
    }
    let all = frames.iter().map(|f| &f.1).chain(result.map(|r| r.1));
    if all.clone().any(|i| i.width() == 0 || i.height() == 0) {
        return Err(VizError::Parameter("an empty image".into()));
    }
    let t = opts.thumb as usize;
    let gap = opts.gap as usize;
    let s = if t >= 128 { 2 } else { 1 };
    let label_h = gap + line_height(s);
    let thumbs: Vec<(usize, usize)> = frames
        .iter()
        .map(|(_, f)| fit(f.width() as usize, f.height() as usize, t, t))
        .collect();
    let cell_w = thumbs.iter().map(|d| d.0).max().unwrap_or(0);
    let cell_h = thumbs.iter().map(|d| d.1).max().unwrap_or(0);
    let n = frames.len();
    let cols = match opts.columns {
        Some(c) => (c as usize).clamp(1, n.max(1)),
        None => (n as f64).sqrt().ceil().max(1.0) as usize,
    };
    let rows = n.div_ceil(cols);
    let grid_w = if n > 0 {
        cols * cell_w + (cols - 1) * gap
    } else {
        0
    };
    let grid_h = if n > 0 {
        rows * (cell_h + label_h) + (rows - 1) * gap
    } else {
        0
    };
    let title_h = if opts.title.is_empty() {
        0
    } else {
        line_height(s + 1) + gap
    };
    let res_dims = result.map(|(_, r)| {
        let want = opts
            .result_height
            .map(|v| v as usize)
            .unwrap_or_else(|| (grid_h.saturating_sub(label_h)).max(2 * t));
        let (rw, rh) = (r.width() as usize, r.height() as usize);
        let h = want.min(rh).max(1);
        fit(rw, rh, usize::MAX, h)
    });
    let res_x = gap + grid_w + if n > 0 { 2 * gap } else { 0 };
    let width = match res_dims {
        Some((rw, _)) => res_x + rw + gap,
        None => gap + grid_w + gap,
    }
    .max(2 * gap + text_width(&title_text(&opts.title), s + 1));
    let body_h = grid_h.max(res_dims.map_or(0, |d| d.1 + label_h));
    let height = gap + title_h + body_h + gap;
    let top = gap + title_h;

    let mut c = Canvas::new(width, height, opts.background);
    if !opts.title.is_empty() {
        c.text(
            gap as i64,
            gap as i64,
            &title_text(&opts.title),
            s + 1,
            opts.ink,
        );
    }
    // Placement of each picture: (x, y, w, h) of the thumbnail, and its label under the cell.
    let mut placed: Vec<(usize, usize, usize, usize)> = Vec::with_capacity(n + 1);
    for (i, ((label, _), &(tw, th))) in frames.iter().zip(&thumbs).enumerate() {
        let (col, row) = (i % cols, i / cols);
        let cx = gap + col * (cell_w + gap);
        let cy = top + row * (cell_h + label_h + gap);
        // Centred in the cell horizontally, bottom-aligned so labels line up.
        placed.push((cx + (cell_w - tw) / 2, cy + cell_h - th, tw, th));
        label_under(
            &mut c,
            label.as_ref(),
            cx,
            cell_w,
            cy + cell_h + gap,
            s,
            opts.ink,
        );
    }
    if let (Some((label, _)), Some((rw, rh))) = (result, res_dims) {
        placed.push((res_x, top, rw, rh));
        label_under(&mut c, label, res_x, rw, top + rh + gap, s, opts.ink);
    }
    let mut out = c.into_image();
    let sources = frames.iter().map(|f| &f.1).chain(result.map(|r| r.1));
    for (src, &(x, y, w, h)) in sources.zip(&placed) {
        let small = box_resize(src, w as u32, h as u32);
        for (row, line) in small.as_raw().chunks_exact(w * 3).enumerate() {
            let start = ((y + row) * width + x) * 3;
            out.as_mut()[start..start + w * 3].copy_from_slice(line);
        }
    }
    Ok(out)
}

/// `text` centred under a cell `x0..x0+w`, at the largest scale up to `s` that fits, cut short
/// with `~` when even the smallest does not.
fn label_under(c: &mut Canvas, text: &str, x0: usize, w: usize, y: usize, s: usize, ink: Rgb) {
    let mut s = s;
    while s > 1 && text_width(text, s) > w {
        s -= 1;
    }
    let mut t: String = text.to_string();
    while text_width(&t, s) > w && t.chars().count() > 1 {
        t.pop();
        t.pop();
        t.push('~');
    }
    let tw = text_width(&t, s);
    c.text((x0 + w.saturating_sub(tw) / 2) as i64, y as i64, &t, s, ink);
}

/// The largest size of aspect `w:h` within `bw × bh` (at least 1 × 1).
fn fit(w: usize, h: usize, bw: usize, bh: usize) -> (usize, usize) {
    let k = (bw as f64 / w as f64).min(bh as f64 / h as f64);
    (
        ((w as f64 * k).round() as usize).max(1),
        ((h as f64 * k).round() as usize).max(1),
    )
}

/// `img` resized to `w × h` by area averaging (each output pixel is the mean of the source area
/// it covers, partial pixels weighted by coverage), in linear light: averaging the sRGB-encoded
/// values would darken fine bright detail such as lit windows. Rows in parallel.
pub fn box_resize(img: &RgbImage, w: u32, h: u32) -> RgbImage {
    let (sw, sh) = (img.width() as usize, img.height() as usize);
    let (w, h) = (w.max(1) as usize, h.max(1) as usize);
    if sw == 0 || sh == 0 {
        return RgbImage::new(w as u32, h as u32);
    }
    let to_lin: Vec<f32> = (0..256)
        .map(|v| {
            let x = v as f32 / 255.0;
            if x <= 0.04045 {
                x / 12.92
            } else {
                ((x + 0.055) / 1.055).powf(2.4)
            }
        })
        .collect();
    // Linear → sRGB code: a fine table (16384 steps keeps the dark end within a code).
    const N: usize = 16384;
    let to_code: Vec<u8> = (0..=N)
        .map(|i| {
            let x = i as f32 / N as f32;
            let e = if x <= 0.003_130_8 {
                12.92 * x
            } else {
                1.055 * x.powf(1.0 / 2.4) - 0.055
            };
            (e * 255.0).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    let xw = area_weights(sw, w);
    let yw = area_weights(sh, h);
    let src = img.as_raw();
    // Horizontal pass over every source row, in linear light.
    let mut tmp = vec![0f32; sh * w * 3];
    tmp.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        let s = &src[y * sw * 3..(y + 1) * sw * 3];
        for (x, taps) in xw.iter().enumerate() {
            let mut acc = [0f32; 3];
            for &(j, wt) in taps {
                for k in 0..3 {
                    acc[k] += wt * to_lin[s[j * 3 + k] as usize];
                }
            }
            row[x * 3..x * 3 + 3].copy_from_slice(&acc);
        }
    });
    let mut out = vec![0u8; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for (x, px) in row.chunks_exact_mut(3).enumerate() {
            let mut acc = [0f32; 3];
            for &(j, wt) in &yw[y] {
                let t = &tmp[(j * w + x) * 3..(j * w + x) * 3 + 3];
                for k in 0..3 {
                    acc[k] += wt * t[k];
                }
            }
            for k in 0..3 {
                px[k] = to_code[(acc[k].clamp(0.0, 1.0) * N as f32).round() as usize];
            }
        }
    });
    RgbImage::from_raw(w as u32, h as u32, out).expect("w*h*3 bytes")
}

/// For each of `dst` output samples, the source samples it covers and their weights (summing
/// to 1): output i covers source `[i·r, (i+1)·r)` with r = src/dst.
fn area_weights(src: usize, dst: usize) -> Vec<Vec<(usize, f32)>> {
    let r = src as f64 / dst as f64;
    (0..dst)
        .map(|i| {
            let (a, b) = (i as f64 * r, ((i + 1) as f64 * r).min(src as f64));
            let mut taps = Vec::new();
            let mut j = a.floor() as usize;
            while (j as f64) < b && j < src {
                let cover = (b.min(j as f64 + 1.0) - a.max(j as f64)).max(0.0);
                if cover > 1e-12 {
                    taps.push((j, (cover / (b - a)) as f32));
                }
                j += 1;
            }
            taps
        })
        .collect()
}

/// An exposure time as photographers write it: `1/30 s` below 0.3 s, `0.5 s`, `2 s`, `2.5 s`.
///
/// ```
/// assert_eq!(hdrkit_viz::exposure_label(1.0 / 1024.0), "1/1024 s");
/// assert_eq!(hdrkit_viz::exposure_label(32.0), "32 s");
/// ```
pub fn exposure_label(seconds: f64) -> String {
    if !(seconds.is_finite() && seconds > 0.0) {
        return format!("{seconds} s");
    }
    if seconds < 0.3 {
        return format!("1/{} s", (1.0 / seconds).round());
    }
    let s = format!("{seconds:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s} s")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_of_exposure_times() {
        assert_eq!(exposure_label(1.0 / 30.0), "1/30 s");
        assert_eq!(exposure_label(0.25), "1/4 s");
        assert_eq!(exposure_label(0.5), "0.5 s");
        assert_eq!(exposure_label(2.5), "2.5 s");
        assert_eq!(exposure_label(16.0), "16 s");
    }

    #[test]
    fn area_average_keeps_the_mean_and_aspect() {
        // A 2x2 checker of 0 and 255 at 1/3 size steps: each output pixel covers whole cells
        // in proportion, so a 6x6 → 2x2 resize of 3x3 blocks returns the blocks' values exactly.
        let mut img = RgbImage::new(6, 6);
        for (x, y, p) in img.enumerate_pixels_mut() {
            let v = if (x / 3 + y / 3) % 2 == 0 { 200 } else { 30 };
            p.0 = [v, v / 2, 255 - v];
        }
        let small = box_resize(&img, 2, 2);
        assert_eq!(small.get_pixel(0, 0).0, [200, 100, 55]);
        assert_eq!(small.get_pixel(1, 0).0, [30, 15, 225]);
        // Black and white pixel stripes average to half the light (sRGB 188), not code 128.
        let mut stripes = RgbImage::new(8, 2);
        for (x, _, p) in stripes.enumerate_pixels_mut() {
            p.0 = [255 * (x % 2) as u8; 3];
        }
        assert_eq!(box_resize(&stripes, 4, 1).get_pixel(2, 0).0, [188; 3]);
        // Fractional coverage: 5 → 2 weights sum to one.
        for taps in area_weights(5, 2) {
            let s: f32 = taps.iter().map(|t| t.1).sum();
            assert!((s - 1.0).abs() < 1e-6);
        }
        assert_eq!(fit(512, 768, 160, 160), (107, 160));
    }

    #[test]
    fn sheet_layout_sizes() {
        let frames: Vec<(String, RgbImage)> = (0..5)
            .map(|i| {
                (
                    format!("f{i}"),
                    RgbImage::from_pixel(400, 200, image::Rgb([i * 50; 3])),
                )
            })
            .collect();
        let result = RgbImage::from_pixel(800, 400, image::Rgb([255, 0, 0]));
        let o = ContactOptions {
            thumb: 100,
            gap: 10,
            ..Default::default()
        };
        let sheet = contact_sheet(&frames, Some(("out", &result)), &o).unwrap();
        // 5 frames → 3 columns × 2 rows of 100x50 cells with a 1-scale label (9 px + gap).
        let label_h = 10 + 9u32;
        let grid_w = 3 * 100 + 2 * 10;
        let grid_h = 2 * (50 + label_h) + 10;
        // The result is 2 thumbnails tall at least: 200, so 400 wide.
        let (rw, rh) = (400, 200);
        assert_eq!(
            sheet.dimensions(),
            (
                10 + grid_w + 20 + rw + 10,
                10 + grid_h.max(rh + label_h) + 10
            )
        );
        // Thumbnail 4 (row 1, column 1) is where the layout puts it, in its own grey.
        let (x, y) = (10 + 110 + 50, 10 + 50 + label_h + 10 + 25);
        assert_eq!(sheet.get_pixel(x, y).0, [200; 3]);
        // The result sits right of the grid, red.
        assert_eq!(sheet.get_pixel(10 + grid_w + 20 + 5, 15).0, [255, 0, 0]);
        // Without a result, the sheet is the grid.
        let grid = contact_sheet(&frames, None, &o).unwrap();
        assert_eq!(grid.dimensions(), (20 + grid_w, 20 + grid_h));
        assert!(contact_sheet::<&str>(&[], None, &o).is_err());
    }
}
