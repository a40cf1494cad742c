//! A layered stereo scene with known depth and motion: the ground truth of the stereo-HDR tests.
//!
//! A [`LayeredScene`] is a background plane plus fronto-parallel layers (rectangles and discs).
//! Every layer has a constant horizontal disparity in pixels (larger = nearer), an HDR texture
//! times a gain, and optionally a constant 2-D velocity (pixels per second). Layers are composited
//! far to near (painter's algorithm, ties broken by the order they were added), so nearer layers
//! occlude farther ones and half-occluded regions appear naturally in each view.
//!
//! # Geometry convention
//!
//! Layer shapes and positions are given in **left-view** pixel coordinates at time 0 (the pixel
//! `(x, y)` covers `[x, x + 1) × [y, y + 1)`; pixel centres are sampled). A scene point with
//! disparity `d` seen at left-view column `x` appears at right-view column `x − d` (same row).
//! So in a left view, a pixel with disparity `d` is seen by the right view at `x − d`; in a right
//! view, a pixel with disparity `d` is seen by the left view at `x + d`.
//!
//! Rendering is by inverse mapping: every output pixel asks which layer is visible there (the
//! nearest one that covers it), so there are no holes. Sub-pixel disparities and velocities are
//! allowed; textures are sampled bilinearly.
//!
//! ```
//! use hdrkit_video::scene::{LayeredScene, View};
//! let scene = LayeredScene::demo(256, 192, &[]).unwrap();
//! let left = scene.render(View::Left, 0.0).unwrap();
//! let right = scene.render(View::Right, 0.0).unwrap();
//! // The background sits at the left edge of both views.
//! assert_eq!(left.layer.pixel(0, 0)[0], 0);
//! assert_eq!(right.disparity.width(), 256);
//! ```

use std::sync::Arc;

use hdrkit_core::{Image, Radiance};

use crate::error::{Result, VideoError};

/// Which camera of the stereo pair looks at the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum View {
    /// The reference view: layer coordinates are left-view coordinates.
    Left,
    /// The other view: a point at left column `x` with disparity `d` is at right column `x − d`.
    Right,
}

/// The outline of a layer, in left-view pixels at time 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// The whole image plane (the background). Its texture spans the image.
    Full,
    /// An axis-aligned rectangle with top-left corner `(x, y)`.
    Rect {
        /// Left edge, pixels.
        x: f64,
        /// Top edge, pixels.
        y: f64,
        /// Width, pixels (> 0).
        width: f64,
        /// Height, pixels (> 0).
        height: f64,
    },
    /// A disc.
    Disc {
        /// Centre column, pixels.
        cx: f64,
        /// Centre row, pixels.
        cy: f64,
        /// Radius, pixels (> 0).
        radius: f64,
    },
}

/// How a layer's texture is laid on its shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mapping {
    /// The texture is scaled (keeping its aspect ratio) to cover the shape's bounding box and
    /// centred on it; what falls outside is cropped.
    Cover,
    /// The texture repeats; one texture pixel covers `scale` layer pixels.
    Tile {
        /// Layer pixels per texture pixel (> 0).
        scale: f64,
    },
}

/// One fronto-parallel layer of a [`LayeredScene`].
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Outline at time 0, left-view pixels.
    pub shape: Shape,
    /// Horizontal disparity, pixels (>= 0, larger = nearer).
    pub disparity: f64,
    /// The HDR texture (1 channel, or the scene's channel count).
    pub texture: Arc<Radiance>,
    /// How the texture is laid on the shape.
    pub mapping: Mapping,
    /// Radiance factor applied to the texture (>= 0).
    pub gain: f32,
    /// Velocity `(vx, vy)`, pixels per second: the layer is at `position(0) + velocity·t`.
    pub velocity: [f64; 2],
    /// When true the horizontal position wraps around, so a layer leaving one side of the image
    /// comes back from the other: the shape's left edge `x0(t)` is taken modulo
    /// `scene width + shape width` (offset so it stays in `[−shape width, scene width)`).
    pub wrap: bool,
}

impl Layer {
    /// A still layer with gain 1 and [`Mapping::Cover`].
    pub fn new(shape: Shape, disparity: f64, texture: Arc<Radiance>) -> Layer {
        Layer {
            shape,
            disparity,
            texture,
            mapping: Mapping::Cover,
            gain: 1.0,
            velocity: [0.0, 0.0],
            wrap: false,
        }
    }

    /// The same layer with another gain.
    pub fn with_gain(mut self, gain: f32) -> Layer {
        self.gain = gain;
        self
    }

    /// The same layer with the gain that makes its mean texture luminance `mean` (gain 1 for a
    /// black texture).
    pub fn with_mean(mut self, mean: f32) -> Layer {
        let m = mean_luminance(&self.texture);
        self.gain = if m > 0.0 { mean / m } else { 1.0 };
        self
    }

    /// The same layer with another texture mapping.
    pub fn with_mapping(mut self, mapping: Mapping) -> Layer {
        self.mapping = mapping;
        self
    }

    /// The same layer moving at `velocity` pixels per second, wrapping horizontally or not.
    pub fn with_velocity(mut self, velocity: [f64; 2], wrap: bool) -> Layer {
        self.velocity = velocity;
        self.wrap = wrap;
        self
    }

    /// Whether the layer moves.
    pub fn is_moving(&self) -> bool {
        self.velocity != [0.0, 0.0]
    }
}

/// What a view of the scene shows at one instant, with its ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewTruth {
    /// The radiance the camera sees.
    pub radiance: Radiance,
    /// Per pixel, the disparity `d` of the visible surface: the other view sees that point at
    /// `x − d` (from a left view) or `x + d` (from a right view), same row.
    pub disparity: Image<f32>,
    /// Per pixel, the id of the visible layer (0 = background, then the order of
    /// [`LayeredScene::add_layer`]).
    pub layer: Image<u16>,
    /// Per pixel, whether a moving layer is visible there.
    pub moving: Image<bool>,
}

/// A background plane plus fronto-parallel layers with known disparity and motion (see the
/// [module documentation](self) for the geometry convention).
#[derive(Clone, Debug, PartialEq)]
pub struct LayeredScene {
    width: usize,
    height: usize,
    channels: usize,
    layers: Vec<Layer>,
    /// Layer ids, nearest first (disparity descending, later layers first on ties).
    near_first: Vec<u16>,
}

fn param(msg: String) -> VideoError {
    VideoError::Parameter(msg)
}

fn check_layer(layer: &Layer, id: usize, channels: usize) -> Result<()> {
    let fin = |v: f64| v.is_finite();
    let t = &layer.texture;
    if t.width() == 0 || t.height() == 0 {
        return Err(param(format!("layer {id}: empty texture")));
    }
    if t.channels() != 1 && t.channels() != channels {
        return Err(param(format!(
            "layer {id}: texture has {} channels, the scene {channels}",
            t.channels()
        )));
    }
    if let Some((x, y, v)) = t.first_non_finite() {
        return Err(param(format!(
            "layer {id}: texture value {v} at ({x}, {y}) is not finite"
        )));
    }
    if !(fin(layer.disparity) && layer.disparity >= 0.0) {
        return Err(param(format!(
            "layer {id}: disparity {} px must be finite and >= 0",
            layer.disparity
        )));
    }
    if !(layer.gain.is_finite() && layer.gain >= 0.0) {
        return Err(param(format!(
            "layer {id}: gain {} must be finite and >= 0",
            layer.gain
        )));
    }
    if !layer.velocity.iter().all(|v| fin(*v)) {
        return Err(param(format!(
            "layer {id}: velocity {:?} px/s is not finite",
            layer.velocity
        )));
    }
    let ok = match layer.shape {
        Shape::Full => true,
        Shape::Rect {
            x,
            y,
            width,
            height,
        } => fin(x) && fin(y) && fin(width) && fin(height) && width > 0.0 && height > 0.0,
        Shape::Disc { cx, cy, radius } => fin(cx) && fin(cy) && fin(radius) && radius > 0.0,
    };
    if !ok {
        return Err(param(format!(
            "layer {id}: shape {:?} needs finite coordinates and positive sizes",
            layer.shape
        )));
    }
    if let Mapping::Tile { scale } = layer.mapping {
        if !(fin(scale) && scale > 0.0) {
            return Err(param(format!(
                "layer {id}: tile scale {scale} must be finite and > 0"
            )));
        }
    }
    Ok(())
}

/// Mean luminance of a texture (0 for an empty one).
fn mean_luminance(t: &Radiance) -> f32 {
    let l = t.luminance();
    if l.is_empty() {
        return 0.0;
    }
    (l.iter().map(|&v| v as f64).sum::<f64>() / l.len() as f64) as f32
}

/// A layer's shape placed at time `t`: its bounding box origin and size, scene pixels.
#[derive(Clone, Copy)]
struct Placed {
    ox: f64,
    oy: f64,
    bw: f64,
    bh: f64,
    disc: bool,
    full: bool,
}

impl Placed {
    fn contains(&self, u: f64, v: f64) -> bool {
        if self.full {
            return true;
        }
        if self.disc {
            let r = self.bw * 0.5;
            let (du, dv) = (u - r, v - r);
            du * du + dv * dv < r * r
        } else {
            (0.0..self.bw).contains(&u) && (0.0..self.bh).contains(&v)
        }
    }
}

impl LayeredScene {
    /// A scene of `width × height` pixels with `channels` radiance channels and the given
    /// background, which must be [`Shape::Full`] (it gets id 0).
    pub fn new(
        width: usize,
        height: usize,
        channels: usize,
        background: Layer,
    ) -> Result<LayeredScene> {
        if width == 0 || height == 0 || channels == 0 {
            return Err(param(format!(
                "scene size {width}x{height} with {channels} channels must be non-empty"
            )));
        }
        hdrkit_core::limits::check_image(width, height, channels, 4, "the scene")
            .map_err(|e| param(e.to_string()))?;
        if width
            .checked_mul(height)
            .and_then(|p| p.checked_mul(channels))
            .is_none()
        {
            return Err(param(format!("scene size {width}x{height} is too large")));
        }
        if background.shape != Shape::Full {
            return Err(param(format!(
                "the background must be Shape::Full, not {:?}",
                background.shape
            )));
        }
        check_layer(&background, 0, channels)?;
        let mut s = LayeredScene {
            width,
            height,
            channels,
            layers: vec![background],
            near_first: Vec::new(),
        };
        s.sort();
        Ok(s)
    }

    fn sort(&mut self) {
        let mut ids: Vec<u16> = (0..self.layers.len() as u16).collect();
        ids.sort_by(|&a, &b| {
            let (da, db) = (
                self.layers[a as usize].disparity,
                self.layers[b as usize].disparity,
            );
            db.total_cmp(&da).then(b.cmp(&a))
        });
        self.near_first = ids;
    }

    /// Adds a layer in front of the layers with a smaller disparity (and of those with the same
    /// disparity added before it) and returns its id.
    pub fn add_layer(&mut self, layer: Layer) -> Result<u16> {
        let id = self.layers.len();
        if id > u16::MAX as usize {
            return Err(param(format!("too many layers (at most {})", u16::MAX)));
        }
        check_layer(&layer, id, self.channels)?;
        self.layers.push(layer);
        self.sort();
        Ok(id as u16)
    }

    /// Width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Radiance channels.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// The layers, by id.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// The largest disparity of any layer, pixels.
    pub fn max_disparity(&self) -> f64 {
        self.layers.iter().map(|l| l.disparity).fold(0.0, f64::max)
    }

    fn place(&self, layer: &Layer, t: f64) -> Placed {
        let (w, h) = (self.width as f64, self.height as f64);
        let (mut ox, oy, bw, bh, disc, full) = match layer.shape {
            Shape::Full => (0.0, 0.0, w, h, false, true),
            Shape::Rect {
                x,
                y,
                width,
                height,
            } => (x, y, width, height, false, false),
            Shape::Disc { cx, cy, radius } => (
                cx - radius,
                cy - radius,
                2.0 * radius,
                2.0 * radius,
                true,
                false,
            ),
        };
        ox += layer.velocity[0] * t;
        let oy = oy + layer.velocity[1] * t;
        if layer.wrap && !full {
            ox = (ox + bw).rem_euclid(w + bw) - bw;
        }
        Placed {
            ox,
            oy,
            bw,
            bh,
            disc,
            full,
        }
    }

    /// Renders view `view` at time `t` seconds, with its ground truth.
    pub fn render(&self, view: View, t: f64) -> Result<ViewTruth> {
        if !t.is_finite() {
            return Err(param(format!("render time {t} s is not finite")));
        }
        let (w, h, ch) = (self.width, self.height, self.channels);
        let placed: Vec<Placed> = self.layers.iter().map(|l| self.place(l, t)).collect();
        let mut rad = vec![0f32; w * h * ch];
        let mut disp = vec![0f32; w * h];
        let mut ids = vec![0u16; w * h];
        let mut moving = vec![false; w * h];
        let mut px = vec![0f32; ch];
        let mut row_layers = Vec::with_capacity(self.near_first.len());
        for y in 0..h {
            let yc = y as f64 + 0.5;
            // The layers that reach this row, nearest first.
            row_layers.clear();
            row_layers.extend(self.near_first.iter().copied().filter(|&id| {
                let p = &placed[id as usize];
                p.full || (yc >= p.oy && yc < p.oy + p.bh)
            }));
            for x in 0..w {
                let xc = x as f64 + 0.5;
                let mut hit = None;
                for &id in &row_layers {
                    let layer = &self.layers[id as usize];
                    let p = &placed[id as usize];
                    let xl = match view {
                        View::Left => xc,
                        View::Right => xc + layer.disparity,
                    };
                    let (u, v) = (xl - p.ox, yc - p.oy);
                    if p.contains(u, v) {
                        hit = Some((id, u, v));
                        break;
                    }
                }
                // The background covers everything, so a hit always exists; fall back to it.
                let (id, u, v) = hit.unwrap_or((0, xc - placed[0].ox, yc - placed[0].oy));
                let layer = &self.layers[id as usize];
                sample(layer, &placed[id as usize], u, v, &mut px);
                let i = y * w + x;
                rad[i * ch..(i + 1) * ch].copy_from_slice(&px);
                disp[i] = layer.disparity as f32;
                ids[i] = id;
                moving[i] = layer.is_moving();
            }
        }
        let err = |e: hdrkit_core::CoreError| param(e.to_string());
        Ok(ViewTruth {
            radiance: Radiance::from_vec(w, h, ch, rad).map_err(err)?,
            disparity: Image::from_vec(w, h, 1, disp).map_err(err)?,
            layer: Image::from_vec(w, h, 1, ids).map_err(err)?,
            moving: Image::from_vec(w, h, 1, moving).map_err(err)?,
        })
    }

    /// The radiance of view `view` at time `t` (the radiance of [`Self::render`]).
    pub fn radiance(&self, view: View, t: f64) -> Result<Radiance> {
        self.render(view, t).map(|v| v.radiance)
    }

    /// A deterministic default scene of `width × height` pixels meant to need HDR, for exposure
    /// times around the seed's 6.71 ms (short) and 26.84 ms (long), 4:1:
    ///
    /// | id | layer | disparity at 1024 px | mean radiance |
    /// |----|-------|----------------------|---------------|
    /// | 0 | background plane, `textures[0]` covering the image | 2 | 1.5 |
    /// | 1 | bright window/lamp (rectangle, smooth procedural texture) | 6 | 100 (≈ 67× the background: clipped in the long exposure, kept in the short) |
    /// | 2 | dark doorway (rectangle, procedural noise) | 10 | 0.008 (black in the short exposure) |
    /// | 3 | mid panel (rectangle, `textures[1]`) | 14 | 1.8 |
    /// | 4 | mid disc (`textures[2]`) | 20 | 1.2 |
    /// | 5 | moving disc (procedural stripes), 300 px/s to the right at 1024 px, wrapping | 26 | 4.5 |
    /// | 6 | near box, strong checker times `textures[0]` | 36 | 3 |
    ///
    /// Disparities, sizes, positions and the velocity scale with `width / 1024` (disparities
    /// rounded to whole pixels, at least 1; all ≤ 50 px up to 1400 px wide); vertical positions
    /// scale with the height. Textures are used in turn (`textures[i % len]`); with no textures,
    /// deterministic procedural ones (log-normal noise, gradients, checkers) are used instead.
    /// The radiance has 3 channels (1-channel textures are used as grey).
    pub fn demo(width: usize, height: usize, textures: &[Radiance]) -> Result<LayeredScene> {
        if width < 16 || height < 16 {
            return Err(param(format!(
                "demo scene size {width}x{height} is below 16x16"
            )));
        }
        let (wf, hf) = (width as f64, height as f64);
        let s = wf / 1024.0;
        let d = |k: f64| (k * s).round().max(1.0);
        let tex = |i: usize, fallback: fn() -> Radiance| -> Arc<Radiance> {
            if textures.is_empty() {
                Arc::new(fallback())
            } else {
                Arc::new(textures[i % textures.len()].clone())
            }
        };
        let rect = |x: f64, y: f64, w: f64, h: f64| Shape::Rect {
            x: x * wf,
            y: y * hf,
            width: w * wf,
            height: h * hf,
        };
        let bg =
            Layer::new(Shape::Full, d(2.0), tex(0, || lognormal_noise(256, 192, 1))).with_mean(1.5);
        let mut scene = LayeredScene::new(width, height, 3, bg)?;
        // Window / lamp: smooth, 0.75..1.25 of its mean.
        scene.add_layer(
            Layer::new(
                rect(0.06, 0.08, 0.20, 0.24),
                d(6.0),
                Arc::new(gradient(64, 64, [1.0, 0.95, 0.85])),
            )
            .with_mean(100.0),
        )?;
        // Dark doorway.
        scene.add_layer(
            Layer::new(
                rect(0.66, 0.50, 0.18, 0.45),
                d(10.0),
                Arc::new(value_noise(64, 64, 7, 8.0, 0.6, 1.4)),
            )
            .with_mapping(Mapping::Tile { scale: 2.0 * s })
            .with_mean(0.008),
        )?;
        scene.add_layer(
            Layer::new(
                rect(0.30, 0.12, 0.24, 0.40),
                d(14.0),
                tex(1, || value_noise(128, 128, 3, 12.0, 0.3, 1.7)),
            )
            .with_mean(1.8),
        )?;
        scene.add_layer(
            Layer::new(
                Shape::Disc {
                    cx: 0.82 * wf,
                    cy: 0.25 * hf,
                    radius: 0.13 * hf,
                },
                d(20.0),
                tex(2, || gradient(96, 96, [0.7, 1.0, 0.8])),
            )
            .with_mean(1.2),
        )?;
        scene.add_layer(
            Layer::new(
                Shape::Disc {
                    cx: 0.15 * wf,
                    cy: 0.72 * hf,
                    radius: 0.09 * hf,
                },
                d(26.0),
                Arc::new(stripes(64, 64, 8)),
            )
            .with_velocity([300.0 * s, 0.0], true)
            .with_mean(4.5),
        )?;
        let near = checker_times(&tex(0, || lognormal_noise(128, 128, 5)), 16, 0.15);
        scene.add_layer(
            Layer::new(rect(0.40, 0.58, 0.18, 0.32), d(36.0), Arc::new(near)).with_mean(3.0),
        )?;
        Ok(scene)
    }
}

/// Samples `layer`'s texture at layer-local `(u, v)` (bounding-box pixels) into `out`.
fn sample(layer: &Layer, p: &Placed, u: f64, v: f64, out: &mut [f32]) {
    let t = &layer.texture;
    let (tw, th) = (t.width() as f64, t.height() as f64);
    let (tx, ty, wrap) = match layer.mapping {
        Mapping::Tile { scale } => (u / scale - 0.5, v / scale - 0.5, true),
        Mapping::Cover => {
            let k = (p.bw / tw).max(p.bh / th);
            (
                (u - p.bw * 0.5) / k + tw * 0.5 - 0.5,
                (v - p.bh * 0.5) / k + th * 0.5 - 0.5,
                false,
            )
        }
    };
    bilinear(t, tx, ty, wrap, out);
    for o in out.iter_mut() {
        *o *= layer.gain;
    }
}

/// Bilinear sample at texture coordinates `(x, y)` (pixel centres at integers), wrapping or
/// clamping at the edges; 1-channel textures fill every output channel.
fn bilinear(t: &Radiance, x: f64, y: f64, wrap: bool, out: &mut [f32]) {
    let (w, h, c) = (t.width() as i64, t.height() as i64, t.channels());
    let idx = |i: i64, n: i64| -> usize {
        if wrap {
            i.rem_euclid(n) as usize
        } else {
            i.clamp(0, n - 1) as usize
        }
    };
    let (x0, y0) = (x.floor(), y.floor());
    let frac = |v: f64| if v.is_finite() { v as f32 } else { 0.0 };
    let (fx, fy) = (frac(x - x0), frac(y - y0));
    // Far-away (or non-finite) coordinates saturate; no overflow.
    let (x0, y0) = (x0 as i64, y0 as i64);
    let (xa, xb) = (idx(x0, w), idx(x0.saturating_add(1), w));
    let (ya, yb) = (idx(y0, h), idx(y0.saturating_add(1), h));
    let d = t.data();
    let tw = t.width();
    for (k, o) in out.iter_mut().enumerate() {
        let kc = if c == 1 { 0 } else { k };
        let at = |xx: usize, yy: usize| d[(yy * tw + xx) * c + kc];
        let top = at(xa, ya) * (1.0 - fx) + at(xb, ya) * fx;
        let bot = at(xa, yb) * (1.0 - fx) + at(xb, yb) * fx;
        *o = top * (1.0 - fy) + bot * fy;
    }
}

/// A 64-bit integer hash (a fixed sequence of multiply–xor–shift steps).
fn hash(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Uniform value in [0, 1) at lattice point `(i, j)` of `seed`.
fn lattice(seed: u64, i: i64, j: i64) -> f64 {
    let h = hash(seed ^ hash((i as u64).wrapping_mul(0x1000_0001) ^ hash(j as u64)));
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1): two octaves of bilinearly interpolated lattice values.
fn smooth_noise(seed: u64, x: f64, y: f64, cell: f64) -> f64 {
    let one = |s: u64, cell: f64| {
        let (gx, gy) = (x / cell, y / cell);
        let (i, j) = (gx.floor(), gy.floor());
        let (fx, fy) = (gx - i, gy - j);
        let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
        let (i, j) = (i as i64, j as i64);
        let a = lattice(s, i, j) * (1.0 - sx) + lattice(s, i + 1, j) * sx;
        let b = lattice(s, i, j + 1) * (1.0 - sx) + lattice(s, i + 1, j + 1) * sx;
        a * (1.0 - sy) + b * sy
    };
    (2.0 * one(seed, cell) + one(seed.wrapping_add(1), cell / 3.0)) / 3.0
}

/// Grey-ish value noise between `lo` and `hi` (3 channels, slightly tinted).
fn value_noise(w: usize, h: usize, seed: u64, cell: f64, lo: f32, hi: f32) -> Radiance {
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let n = smooth_noise(seed, x as f64, y as f64, cell) as f32;
            let v = lo + (hi - lo) * n;
            data.extend_from_slice(&[v * 1.05, v, v * 0.9]);
        }
    }
    Radiance::from_vec(w, h, 3, data).unwrap_or_else(|_| Radiance::new(1, 1, 3))
}

/// High-dynamic-range noise: `exp(4·(n − 0.5))` (about 1:50 from darkest to brightest) with
/// colour variation.
fn lognormal_noise(w: usize, h: usize, seed: u64) -> Radiance {
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let (xf, yf) = (x as f64, y as f64);
            let n = smooth_noise(seed, xf, yf, 24.0);
            let c = smooth_noise(seed.wrapping_add(9), xf, yf, 40.0);
            let v = (4.0 * (n - 0.5)).exp();
            data.extend_from_slice(&[
                (v * (0.8 + 0.4 * c)) as f32,
                v as f32,
                (v * (1.2 - 0.4 * c)) as f32,
            ]);
        }
    }
    Radiance::from_vec(w, h, 3, data).unwrap_or_else(|_| Radiance::new(1, 1, 3))
}

/// A diagonal gradient from 0.75 to 1.25 times `tint`.
fn gradient(w: usize, h: usize, tint: [f32; 3]) -> Radiance {
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let g = 0.75 + 0.5 * (x + y) as f32 / (w + h).max(1) as f32;
            data.extend_from_slice(&[g * tint[0], g * tint[1], g * tint[2]]);
        }
    }
    Radiance::from_vec(w, h, 3, data).unwrap_or_else(|_| Radiance::new(1, 1, 3))
}

/// Vertical stripes of `period` pixels, 1:4 contrast, warm/cool.
fn stripes(w: usize, h: usize, period: usize) -> Radiance {
    let mut data = Vec::with_capacity(w * h * 3);
    for _ in 0..h {
        for x in 0..w {
            if (x / period.max(1)) % 2 == 0 {
                data.extend_from_slice(&[1.6, 1.2, 0.6]);
            } else {
                data.extend_from_slice(&[0.3, 0.4, 0.5]);
            }
        }
    }
    Radiance::from_vec(w, h, 3, data).unwrap_or_else(|_| Radiance::new(1, 1, 3))
}

/// `t` times a checkerboard of `cell`-pixel squares (values `dark` and 1): strong texture.
fn checker_times(t: &Radiance, cell: usize, dark: f32) -> Radiance {
    let (w, h, c) = (t.width(), t.height(), t.channels());
    let cell = cell.max(1);
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let k = if (x / cell + y / cell) % 2 == 0 {
                1.0
            } else {
                dark
            };
            let p = t.pixel(x, y);
            for ch in 0..3 {
                data.push(p[if c == 1 { 0 } else { ch.min(c - 1) }] * k);
            }
        }
    }
    Radiance::from_vec(w, h, 3, data).unwrap_or_else(|_| Radiance::new(1, 1, 3))
}
