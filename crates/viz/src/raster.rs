//! A small deterministic rasterizer: filled rectangles, anti-aliased thick polylines with dash
//! patterns, and bitmap text.

use crate::font::{self, ADVANCE, CAP_H, GLYPH_H, GLYPH_W};
use image::RgbImage;

/// An RGB colour, 8 bits per channel (sRGB-encoded, as stored in the PNG).
pub type Rgb = [u8; 3];

/// An axis-aligned pixel rectangle `x0..x1 × y0..y1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Rect {
    pub x0: i64,
    pub y0: i64,
    pub x1: i64,
    pub y1: i64,
}

impl Rect {
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 as f64 && x < self.x1 as f64 && y >= self.y0 as f64 && y < self.y1 as f64
    }
}

/// Floating-point RGB canvas; blending is done in the stored (sRGB-encoded) values, as most
/// plotting tools do.
pub(crate) struct Canvas {
    w: usize,
    h: usize,
    px: Vec<[f32; 3]>,
    mask: Vec<f32>,
}

impl Canvas {
    pub fn new(w: usize, h: usize, bg: Rgb) -> Canvas {
        let c = bg.map(f32::from);
        Canvas {
            w,
            h,
            px: vec![c; w * h],
            mask: vec![0.0; w * h],
        }
    }

    pub fn bounds(&self) -> Rect {
        Rect {
            x0: 0,
            y0: 0,
            x1: self.w as i64,
            y1: self.h as i64,
        }
    }

    #[inline]
    pub fn blend(&mut self, x: i64, y: i64, c: Rgb, a: f32) {
        if x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 || a <= 0.0 {
            return;
        }
        let p = &mut self.px[y as usize * self.w + x as usize];
        let a = a.min(1.0);
        for k in 0..3 {
            p[k] = p[k] * (1.0 - a) + f32::from(c[k]) * a;
        }
    }

    pub fn fill_rect(&mut self, r: Rect, c: Rgb, a: f32) {
        for y in r.y0.max(0)..r.y1.min(self.h as i64) {
            for x in r.x0.max(0)..r.x1.min(self.w as i64) {
                self.blend(x, y, c, a);
            }
        }
    }

    /// Outline of `r`, 1 pixel wide, inside the rectangle.
    pub fn stroke_rect(&mut self, r: Rect, c: Rgb) {
        self.fill_rect(Rect { y1: r.y0 + 1, ..r }, c, 1.0);
        self.fill_rect(Rect { y0: r.y1 - 1, ..r }, c, 1.0);
        self.fill_rect(Rect { x1: r.x0 + 1, ..r }, c, 1.0);
        self.fill_rect(Rect { x0: r.x1 - 1, ..r }, c, 1.0);
    }

    /// An anti-aliased polyline of `width` pixels (round joins and caps), optionally dashed with
    /// alternating on/off lengths in pixels, clipped to `clip`. Overlapping parts of one polyline
    /// are not blended twice.
    pub fn polyline(&mut self, pts: &[(f64, f64)], width: f64, c: Rgb, dash: &[f64], clip: Rect) {
        if pts.is_empty() {
            return;
        }
        let clip = Rect {
            x0: clip.x0.max(0),
            y0: clip.y0.max(0),
            x1: clip.x1.min(self.w as i64),
            y1: clip.y1.min(self.h as i64),
        };
        if clip.x0 >= clip.x1 || clip.y0 >= clip.y1 {
            return;
        }
        let hw = 0.5 * width.max(0.5);
        let mut touched = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        let mut segments = Vec::new();
        if pts.len() == 1 {
            segments.push((pts[0], pts[0]));
        } else if dash.is_empty() {
            segments.extend(pts.windows(2).map(|p| (p[0], p[1])));
        } else {
            dashes(pts, dash, &mut segments);
        }
        for (a, b) in segments {
            let x0 = ((a.0.min(b.0) - hw - 1.0).floor() as i64).max(clip.x0);
            let x1 = ((a.0.max(b.0) + hw + 1.0).ceil() as i64).min(clip.x1 - 1);
            let y0 = ((a.1.min(b.1) - hw - 1.0).floor() as i64).max(clip.y0);
            let y1 = ((a.1.max(b.1) + hw + 1.0).ceil() as i64).min(clip.y1 - 1);
            if x0 > x1 || y0 > y1 {
                continue;
            }
            touched = (
                touched.0.min(x0),
                touched.1.min(y0),
                touched.2.max(x1),
                touched.3.max(y1),
            );
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                    let t = if len2 > 0.0 {
                        (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let (qx, qy) = (a.0 + t * dx - px, a.1 + t * dy - py);
                    let d = (qx * qx + qy * qy).sqrt();
                    let cov = (hw + 0.5 - d).clamp(0.0, 1.0) as f32;
                    let m = &mut self.mask[y as usize * self.w + x as usize];
                    if cov > *m {
                        *m = cov;
                    }
                }
            }
        }
        if touched.0 > touched.2 {
            return;
        }
        for y in touched.1..=touched.3 {
            for x in touched.0..=touched.2 {
                let i = y as usize * self.w + x as usize;
                let a = std::mem::take(&mut self.mask[i]);
                if a > 0.0 {
                    self.blend(x, y, c, a);
                }
            }
        }
    }

    /// Draws `text` with its top-left corner at (x, y), each font pixel `scale` × `scale`.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: usize, c: Rgb) {
        let (gw, gh) = (GLYPH_W * scale, GLYPH_H * scale);
        for (i, ch) in text.chars().enumerate() {
            let mask = glyph_mask(ch, scale);
            let ox = x + (i * ADVANCE * scale) as i64;
            for v in 0..gh {
                for u in 0..gw {
                    self.blend(ox + u as i64, y + v as i64, c, mask[v * gw + u]);
                }
            }
        }
    }

    /// Draws `text` rotated 90° counter-clockwise (reading upwards); (x, y) is the bottom-left
    /// corner of the rotated text's box, i.e. where the text starts.
    pub fn text_up(&mut self, x: i64, y: i64, text: &str, scale: usize, c: Rgb) {
        let (gw, gh) = (GLYPH_W * scale, GLYPH_H * scale);
        for (i, ch) in text.chars().enumerate() {
            let mask = glyph_mask(ch, scale);
            let along = (i * ADVANCE * scale) as i64;
            for v in 0..gh {
                for u in 0..gw {
                    // Glyph columns run upwards, glyph rows rightwards.
                    self.blend(x + v as i64, y - along - u as i64 - 1, c, mask[v * gw + u]);
                }
            }
        }
    }

    pub fn into_image(self) -> RgbImage {
        let mut img = RgbImage::new(self.w as u32, self.h as u32);
        for (dst, src) in img.pixels_mut().zip(&self.px) {
            dst.0 = src.map(|v| v.round().clamp(0.0, 255.0) as u8);
        }
        img
    }
}

/// Coverage of glyph `ch` at `scale`, `(GLYPH_W·scale) × (GLYPH_H·scale)` values row by row.
///
/// At scale 2 and above, stair steps are smoothed the way the EPX/Scale2x pixel-art filters do:
/// an empty font pixel whose two neighbours on one corner are set (and the opposite two are not)
/// gets that corner filled with an anti-aliased triangle, so diagonals read as lines rather than
/// staircases.
fn glyph_mask(ch: char, scale: usize) -> Vec<f32> {
    let rows = font::glyph(ch);
    let on = |r: i64, c: i64| {
        r >= 0
            && c >= 0
            && (r as usize) < GLYPH_H
            && (c as usize) < GLYPH_W
            && rows[r as usize] & (1 << (GLYPH_W - 1 - c as usize)) != 0
    };
    let gw = GLYPH_W * scale;
    let mut mask = vec![0f32; gw * GLYPH_H * scale];
    let s = scale as f64;
    for r in 0..GLYPH_H as i64 {
        for c in 0..GLYPH_W as i64 {
            let block = |mask: &mut Vec<f32>, f: &dyn Fn(f64, f64) -> f32| {
                for v in 0..scale {
                    for u in 0..scale {
                        let i = (r as usize * scale + v) * gw + c as usize * scale + u;
                        mask[i] = mask[i].max(f(u as f64 + 0.5, v as f64 + 0.5));
                    }
                }
            };
            if on(r, c) {
                block(&mut mask, &|_, _| 1.0);
                continue;
            }
            if scale < 2 {
                continue;
            }
            for (dx, dy) in [(-1i64, -1i64), (1, -1), (-1, 1), (1, 1)] {
                if on(r, c + dx) && on(r + dy, c) && !on(r, c - dx) && !on(r - dy, c) {
                    // Distance from the corner (dx, dy) of this block, measured along both axes.
                    block(&mut mask, &|u, v| {
                        let du = if dx < 0 { u } else { s - u };
                        let dv = if dy < 0 { v } else { s - v };
                        let d = (s - du - dv) / std::f64::consts::SQRT_2;
                        (d + 0.5).clamp(0.0, 1.0) as f32
                    });
                }
            }
        }
    }
    mask
}

/// Most characters of a picture's title: a longer one would set the picture's width (a
/// 10 000-character title made a 180 000-pixel-wide PNG), so it is cut with `...`.
pub const MAX_TITLE_CHARS: usize = 120;

/// `title`, cut to [`MAX_TITLE_CHARS`] characters.
pub(crate) fn title_text(title: &str) -> std::borrow::Cow<'_, str> {
    if title.chars().count() <= MAX_TITLE_CHARS {
        title.into()
    } else {
        let mut t: String = title.chars().take(MAX_TITLE_CHARS - 3).collect();
        t.push_str("...");
        t.into()
    }
}

/// Width in pixels of `text` at `scale` (no trailing gap).
pub(crate) fn text_width(text: &str, scale: usize) -> usize {
    let n = text.chars().count();
    if n == 0 {
        0
    } else {
        (n * ADVANCE - (ADVANCE - GLYPH_W)) * scale
    }
}

/// Height of capitals at `scale`.
pub(crate) fn cap_height(scale: usize) -> usize {
    CAP_H * scale
}

/// Full line height (descenders included) at `scale`.
pub(crate) fn line_height(scale: usize) -> usize {
    GLYPH_H * scale
}

/// A line segment between two points in pixel coordinates.
type Segment = ((f64, f64), (f64, f64));

/// Splits a polyline into the "on" pieces of a dash pattern (alternating on/off lengths in
/// pixels, even count, all positive) measured along its length.
fn dashes(pts: &[(f64, f64)], pattern: &[f64], out: &mut Vec<Segment>) {
    let mut k = 0usize;
    let mut left = pattern[0];
    for p in pts.windows(2) {
        let (a, b) = (p[0], p[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut pos = 0.0;
        while pos < len {
            let step = left.min(len - pos);
            if k % 2 == 0 {
                out.push((lerp(a, b, pos / len), lerp(a, b, (pos + step) / len)));
            }
            pos += step;
            left -= step;
            if left <= 1e-9 {
                k = (k + 1) % pattern.len();
                left = pattern[k];
            }
        }
    }
}

fn lerp(a: (f64, f64), b: (f64, f64), t: f64) -> (f64, f64) {
    (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t)
}
