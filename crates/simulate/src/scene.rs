//! Built-in synthetic scenes with known radiance (ground truth for calibration and merging).

use crate::error::{Result, SimError};
use crate::texture::{hash01, value_noise};
use hdrkit_core::Radiance;
use rayon::prelude::*;

/// How big a built-in scene is rendered when the caller does not say: VGA, linear RGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderSize {
    /// Width in pixels. Default 640.
    pub width: usize,
    /// Height in pixels. Default 480.
    pub height: usize,
    /// 1 (luminance) or 3 (linear RGB). Default 3.
    pub channels: usize,
}

impl Default for RenderSize {
    fn default() -> Self {
        RenderSize {
            width: 640,
            height: 480,
            channels: 3,
        }
    }
}

/// A built-in high-dynamic-range scene. Radiance is relative (linear, arbitrary units), rendered
/// deterministically at any size; every scene spans more than 5 orders of magnitude, with smooth
/// regions, sharp edges and varied colours.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Scene {
    /// Horizontal log-luminance ramp over 6 decades, luminance `10⁻³` at the left column to `10³`
    /// at the right, in 8 horizontal bands: a neutral wedge stepped every half decade (13 steps,
    /// sharp edges), a smooth neutral ramp, then smooth red, yellow, green, cyan, blue and magenta
    /// ramps of the same luminance. Channel values span ≈ 2·10⁻⁴ … 7·10³.
    Ramp,
    /// An interior with a window: a dim room (textured wall, wooden floor, a bookshelf whose
    /// bottom shelf lies in deep shadow at ≈ 10⁻³, a small picture, a table lamp whose bulb is
    /// ≈ 2·10³), a sunlit patch on the floor (≈ 5–10) and, through the window, a blue sky with
    /// clouds (≈ 20–150), green hills (≈ 5–20) and a sun disc at ≈ 6·10⁴ with a glow around it.
    /// About 7.5 decades from the darkest to the brightest value. Rendered with 2×2 supersampling
    /// (anti-aliased edges). The default.
    #[default]
    Window,
    /// A test chart on a uniform dark background (3·10⁻⁴): a 6 × 4 grid of uniform patches, the
    /// first 18 (row by row) neutral with luminance log-spaced from `10⁻³` to `10³` (a factor
    /// `10^(6/17)` ≈ 2.25 apart), the last row red, green, blue, cyan, magenta and yellow at
    /// luminance 1. Patch rectangles are in [`chart_patches`], for photometric measurements.
    Chart,
}

impl Scene {
    /// Every built-in scene.
    pub const ALL: [Scene; 3] = [Scene::Ramp, Scene::Window, Scene::Chart];

    /// Parses a scene name (`ramp`, `window`, `chart`), case-insensitively.
    pub fn parse(name: &str) -> Result<Scene> {
        let n = name.trim().to_ascii_lowercase();
        Scene::ALL
            .into_iter()
            .find(|s| s.name() == n)
            .ok_or_else(|| {
                SimError::UnknownScene(name.to_string(), Scene::ALL.map(|s| s.name()).join(", "))
            })
    }

    /// The name [`Scene::parse`] accepts.
    pub fn name(&self) -> &'static str {
        match self {
            Scene::Ramp => "ramp",
            Scene::Window => "window",
            Scene::Chart => "chart",
        }
    }

    /// A one-line description for help texts.
    pub fn description(&self) -> &'static str {
        match self {
            Scene::Ramp => "log-luminance ramp 1e-3..1e3 in coloured bands, with a stepped wedge",
            Scene::Window => "dim room with a bright window, sky, lamp and sun (about 1e-3..6e4)",
            Scene::Chart => "6x4 chart: 18 log-spaced grey patches 1e-3..1e3 and 6 colour patches",
        }
    }

    /// Renders the scene at `width × height` with 1 (luminance) or 3 (linear RGB) channels.
    pub fn render(&self, width: usize, height: usize, channels: usize) -> Result<Radiance> {
        if channels != 1 && channels != 3 {
            return Err(SimError::Channels(format!(
                "scenes render 1 or 3 channels, not {channels}"
            )));
        }
        if width == 0 || height == 0 {
            return Err(SimError::Parameter(format!(
                "scene size {width}x{height} is empty"
            )));
        }
        hdrkit_core::limits::check_image(width, height, channels, 4, "the scene")
            .map_err(|e| SimError::Parameter(e.to_string()))?;
        let mut data = vec![0f32; width * height * channels];
        let patches = if *self == Scene::Chart {
            chart_patches(width, height)
        } else {
            Vec::new()
        };
        data.par_chunks_mut(width * channels)
            .enumerate()
            .for_each(|(y, row)| {
                for x in 0..width {
                    let rgb = match self {
                        Scene::Ramp => ramp(x, y, width, height),
                        Scene::Window => {
                            let mut acc = [0.0f64; 3];
                            for (sx, sy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)]
                            {
                                let v = window(
                                    x as f64 + sx,
                                    y as f64 + sy,
                                    width as f64,
                                    height as f64,
                                );
                                (0..3).for_each(|c| acc[c] += 0.25 * v[c]);
                            }
                            acc
                        }
                        Scene::Chart => patches
                            .iter()
                            .find(|p| (p.x0..p.x1).contains(&x) && (p.y0..p.y1).contains(&y))
                            .map_or([CHART_BACKGROUND; 3], |p| p.rgb.map(f64::from)),
                    };
                    let out = &mut row[x * channels..(x + 1) * channels];
                    if channels == 1 {
                        out[0] = luminance(rgb) as f32;
                    } else {
                        (0..3).for_each(|c| out[c] = rgb[c] as f32);
                    }
                }
            });
        Ok(Radiance::from_vec(width, height, channels, data)?)
    }
}

impl std::fmt::Display for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Scene {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Scene> {
        Scene::parse(s)
    }
}

/// One uniform patch of [`Scene::Chart`]: pixels `x0..x1 × y0..y1` (may be empty at tiny sizes).
#[derive(Clone, Debug, PartialEq)]
pub struct Patch {
    /// First column.
    pub x0: usize,
    /// First row.
    pub y0: usize,
    /// One past the last column.
    pub x1: usize,
    /// One past the last row.
    pub y1: usize,
    /// Linear RGB radiance of the patch.
    pub rgb: [f32; 3],
    /// Rec. 709 luminance of `rgb`.
    pub luminance: f32,
}

/// Radiance of the chart's background.
pub const CHART_BACKGROUND: f64 = 3e-4;

/// The 24 patches of [`Scene::Chart`] at `width × height`, row by row (18 greys, then 6 colours).
pub fn chart_patches(width: usize, height: usize) -> Vec<Patch> {
    const COLS: usize = 6;
    const ROWS: usize = 4;
    let margin = 0.04 * width.min(height) as f64;
    let cw = (width as f64 - 2.0 * margin) / COLS as f64;
    let chh = (height as f64 - 2.0 * margin) / ROWS as f64;
    let gap = 0.12 * cw.min(chh);
    let colours = [RED, GREEN, BLUE, CYAN, MAGENTA, YELLOW];
    (0..ROWS * COLS)
        .map(|k| {
            let (r, c) = (k / COLS, k % COLS);
            let edge = |start: f64, i: usize, size: f64, n: usize| {
                let a = start + i as f64 * size + 0.5 * gap;
                let b = start + (i + 1) as f64 * size - 0.5 * gap;
                (
                    (a.round().max(0.0) as usize).min(n),
                    (b.round().max(0.0) as usize).min(n),
                )
            };
            let (x0, x1) = edge(margin, c, cw, width);
            let (y0, y1) = edge(margin, r, chh, height);
            let rgb = if k < 18 {
                [10f64.powf(-3.0 + 6.0 * k as f64 / 17.0); 3]
            } else {
                chroma(colours[k - 18])
            };
            let rgb = rgb.map(|v| v as f32);
            let luminance = luminance(rgb.map(f64::from)) as f32;
            Patch {
                x0,
                y0,
                x1: x1.max(x0),
                y1: y1.max(y0),
                rgb,
                luminance,
            }
        })
        .collect()
}

// Colours (linear RGB before normalisation to unit luminance).
const RED: [f64; 3] = [1.0, 0.06, 0.04];
const YELLOW: [f64; 3] = [1.0, 0.8, 0.05];
const GREEN: [f64; 3] = [0.08, 1.0, 0.1];
const CYAN: [f64; 3] = [0.05, 0.8, 1.0];
const BLUE: [f64; 3] = [0.06, 0.1, 1.0];
const MAGENTA: [f64; 3] = [1.0, 0.08, 0.8];

fn luminance(c: [f64; 3]) -> f64 {
    let [r, g, b] = hdrkit_core::REC709_F64;
    r * c[0] + g * c[1] + b * c[2]
}

/// `c` scaled to luminance 1.
fn chroma(c: [f64; 3]) -> [f64; 3] {
    let l = luminance(c);
    c.map(|v| v / l)
}

fn ramp(x: usize, y: usize, w: usize, h: usize) -> [f64; 3] {
    let u = if w > 1 {
        x as f64 / (w - 1) as f64
    } else {
        0.5
    };
    let band = (y * 8 / h).min(7);
    if band == 0 {
        let step = (u * 12.0).round();
        return [10f64.powf(-3.0 + 0.5 * step); 3];
    }
    let l = 10f64.powf(-3.0 + 6.0 * u);
    let c = match band {
        1 => [1.0; 3],
        2 => chroma(RED),
        3 => chroma(YELLOW),
        4 => chroma(GREEN),
        5 => chroma(CYAN),
        6 => chroma(BLUE),
        _ => chroma(MAGENTA),
    };
    c.map(|v| v * l)
}

// ---- procedural texture helpers ----

/// Fractal noise, 4 octaves, in [0, 1).
fn fbm(x: f64, y: f64, salt: u64) -> f64 {
    let (mut sum, mut amp, mut f, mut norm) = (0.0, 0.5, 1.0, 0.0);
    for o in 0..4 {
        sum += amp * value_noise(x * f, y * f, salt + o);
        norm += amp;
        amp *= 0.5;
        f *= 2.03;
    }
    sum / norm
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn lerp3(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

fn scale3(a: [f64; 3], k: f64) -> [f64; 3] {
    a.map(|v| v * k)
}

fn mul3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

// ---- the window scene ----

const WIN: (f64, f64, f64, f64) = (0.42, 0.88, 0.10, 0.58); // u0, u1, v0, v1
const SUN: (f64, f64, f64) = (0.74, 0.20, 0.022); // u, v, radius (height units)
const SUN_RADIANCE: [f64; 3] = [6.0e4, 5.6e4, 4.8e4];
const BULB: (f64, f64, f64) = (0.17, 0.175, 0.013);
const LAMP_COLOUR: [f64; 3] = [1.0, 0.8, 0.55];

/// Radiance at sample point (px, py) in pixels of a w × h image.
fn window(px: f64, py: f64, w: f64, h: f64) -> [f64; 3] {
    let aspect = w / h;
    let (u, v) = (px / w, py / h);
    // Distances in height units.
    let dist = |cu: f64, cv: f64| (((u - cu) * aspect).powi(2) + (v - cv).powi(2)).sqrt();

    // Table lamp on top of the bookshelf: bulb, shade, stem.
    let d_bulb = dist(BULB.0, BULB.1);
    if d_bulb < BULB.2 {
        return scale3(LAMP_COLOUR, 2000.0);
    }
    let shade_top = 0.105;
    let shade_bot = 0.165;
    if (shade_top..shade_bot).contains(&v) {
        let t = (v - shade_top) / (shade_bot - shade_top);
        let half = (0.028 + 0.022 * t) / aspect;
        if (u - BULB.0).abs() < half {
            // Translucent shade lit from inside: brighter at the bottom rim.
            return scale3([1.0, 0.72, 0.42], 20.0 + 35.0 * t);
        }
    }
    if (0.165..0.22).contains(&v) && (u - BULB.0).abs() * aspect < 0.004 {
        return [0.02, 0.015, 0.01];
    }
    let lamp_glow = 0.5 * (-d_bulb / 0.07).exp();

    // Bookshelf.
    let (s0, s1, t0, t1) = (0.04, 0.30, 0.22, 0.86);
    if (s0..s1).contains(&u) && (t0..t1).contains(&v) {
        return bookshelf(u, v, (s0, s1, t0, t1), aspect, lamp_glow);
    }

    // Window and the view outside.
    let (w0, w1, h0, h1) = WIN;
    if (w0..w1).contains(&u) && (h0..h1).contains(&v) {
        let frame = 0.018;
        let fu = frame / aspect;
        let mid_u = 0.5 * (w0 + w1);
        let mid_v = 0.34;
        let on_frame = u < w0 + fu
            || u > w1 - fu
            || v < h0 + frame
            || v > h1 - frame
            || (u - mid_u).abs() < 0.5 * fu
            || (v - mid_v).abs() < 0.5 * frame;
        if on_frame {
            // Painted frame, back-lit: dim, a little brighter toward the glass edges.
            let grain = 0.9 + 0.2 * value_noise(u * 300.0, v * 40.0, 7);
            return scale3([0.9, 0.86, 0.8], 0.08 * grain);
        }
        return outside(u, v, aspect, dist(SUN.0, SUN.1));
    }

    // Picture on the wall.
    let (p0, p1, q0, q1) = (0.32, 0.395, 0.25, 0.37);
    let wall_light = interior_light(u, v, aspect) + lamp_glow;
    if (p0..p1).contains(&u) && (q0..q1).contains(&v) {
        let border = 0.008;
        if u < p0 + border / aspect
            || u > p1 - border / aspect
            || v < q0 + border
            || v > q1 - border
        {
            return scale3([0.35, 0.22, 0.08], wall_light);
        }
        let a = (u - p0) / (p1 - p0);
        let b = (v - q0) / (q1 - q0);
        let art = lerp3(
            lerp3([0.7, 0.1, 0.1], [0.1, 0.2, 0.7], a),
            [0.9, 0.8, 0.2],
            (1.0 - b) * 0.6,
        );
        return scale3(art, wall_light);
    }

    let floor_v = 0.72;
    if v >= floor_v {
        // Wooden planks with grain and seams; a sunlit patch with the window's cross in shadow.
        let row = ((v - floor_v) / 0.045).floor();
        let offset = hash01(row as i64, 0, 11) * 0.3;
        let plank_u = (u * aspect / 0.3 + offset).fract();
        let seam = (v - floor_v) / 0.045 - row;
        let edge = smoothstep(0.0, 0.06, seam)
            * smoothstep(0.0, 0.02, plank_u)
            * smoothstep(1.0, 0.98, plank_u);
        let grain = 0.7 + 0.6 * fbm(u * aspect * 3.0, v * 60.0 + row * 17.0, 13);
        let albedo = scale3([0.42, 0.26, 0.13], grain * (0.35 + 0.65 * edge));
        let mut light =
            0.05 + 0.08 * (-(((u - 0.65) * aspect).powi(2)) / 0.3).exp() + lamp_glow * 0.3;
        // Sun patch: the window rectangle sheared onto the floor.
        let wv = (v - 0.76) / 0.2;
        let wu = (u - 0.12 + 0.10 * wv) / 0.34;
        let inside = smoothstep(-0.02, 0.02, wu)
            * smoothstep(1.02, 0.98, wu)
            * smoothstep(-0.03, 0.03, wv)
            * smoothstep(1.03, 0.97, wv);
        let mullion =
            smoothstep(0.025, 0.045, (wu - 0.5).abs()) * smoothstep(0.03, 0.05, (wv - 0.5).abs());
        light += 25.0 * inside * mullion;
        return mul3(albedo, [light, light * 0.97, light * 0.9]);
    }

    // Back wall: beige with faint vertical stripes and fine texture.
    let stripes = 0.92 + 0.08 * (u * aspect * 70.0).sin().powi(2);
    let texture = 0.9 + 0.2 * fbm(u * aspect * 40.0, v * 40.0, 3);
    let albedo = scale3([0.75, 0.62, 0.48], stripes * texture);
    mul3(albedo, [wall_light, wall_light * 0.98, wall_light * 0.95])
}

/// Light falling on the wall: ambient, window bounce, darker corners.
fn interior_light(u: f64, v: f64, aspect: f64) -> f64 {
    let (w0, w1, h0, h1) = WIN;
    let du = ((w0 - u).max(u - w1).max(0.0)) * aspect;
    let dv = (h0 - v).max(v - h1).max(0.0);
    let d = (du * du + dv * dv).sqrt();
    let bounce = 0.45 * (-d / 0.12).exp();
    let corner =
        0.55 + 0.45 * smoothstep(0.0, 0.25, u) * smoothstep(1.0, 0.8, u) * smoothstep(0.0, 0.2, v);
    (0.06 + bounce) * corner
}

fn bookshelf(u: f64, v: f64, r: (f64, f64, f64, f64), aspect: f64, glow: f64) -> [f64; 3] {
    let (s0, s1, t0, t1) = r;
    let wood = [0.30, 0.17, 0.08];
    let side = 0.012 / aspect;
    let board = 0.014;
    let light = 0.06 + 0.3 * glow;
    if u < s0 + side || u > s1 - side || v < t0 + board || v > t1 - board {
        let g = 0.8 + 0.4 * fbm(u * 200.0, v * 20.0, 21);
        return scale3(wood, light * g);
    }
    // Three compartments separated by shelf boards.
    let inner = (v - t0 - board) / (t1 - t0 - 2.0 * board);
    let k = (inner * 3.0).floor().min(2.0);
    let within = inner * 3.0 - k;
    if within > 0.94 {
        return scale3(wood, light * 0.9);
    }
    // Deeper shelves are darker; the bottom one is in deep shadow.
    let shade = [0.5, 0.18, 0.025][k as usize];
    // Books: widths and colours from a hash, height 60–95 % of the compartment.
    let x = (u - s0 - side) * aspect / 0.018;
    let i = x.floor() as i64;
    let fx = x - i as f64;
    let height = 0.6 + 0.35 * hash01(i, k as i64, 31);
    let palette = [
        [0.55, 0.08, 0.06],
        [0.10, 0.35, 0.12],
        [0.08, 0.12, 0.45],
        [0.70, 0.55, 0.12],
        [0.75, 0.70, 0.60],
        [0.12, 0.10, 0.09],
        [0.45, 0.12, 0.40],
    ];
    let colour = palette[(hash01(i, k as i64, 37) * palette.len() as f64) as usize % palette.len()];
    let back = light * shade;
    if 0.94 - within < height * 0.94 && fx > 0.08 && hash01(i, k as i64, 41) > 0.12 {
        let spine = 0.85 + 0.3 * (1.0 - (2.0 * fx - 1.0).powi(2));
        return scale3(colour, back * spine * 0.9);
    }
    scale3(wood, back * 0.35)
}

/// The view through the window: sky with clouds and the sun, hills below a tree line.
fn outside(u: f64, v: f64, aspect: f64, d_sun: f64) -> [f64; 3] {
    let (_, _, h0, _) = WIN;
    let horizon = 0.47
        - 0.035 * fbm(u * aspect * 6.0, 0.5, 51)
        - 0.01 * value_noise(u * aspect * 60.0, 1.5, 52);
    if v > horizon {
        let t = ((v - horizon) / 0.1).clamp(0.0, 1.0);
        let hills = lerp3([5.0, 11.0, 4.0], [9.0, 17.0, 6.0], t);
        return scale3(hills, 0.7 + 0.6 * fbm(u * aspect * 25.0, v * 25.0, 53));
    }
    if d_sun < SUN.2 {
        return SUN_RADIANCE;
    }
    let t = ((v - h0) / (0.47 - h0)).clamp(0.0, 1.0);
    let mut sky = lerp3([16.0, 30.0, 85.0], [85.0, 105.0, 135.0], t * t);
    let cloud = smoothstep(0.52, 0.7, fbm(u * aspect * 5.0, v * 12.0, 57));
    sky = lerp3(sky, [130.0, 130.0, 135.0], cloud * 0.85);
    let glow = 900.0 * (-(d_sun - SUN.2) / 0.02).exp() + 120.0 * (-(d_sun - SUN.2) / 0.1).exp();
    [sky[0] + glow, sky[1] + glow * 0.93, sky[2] + glow * 0.8]
}
